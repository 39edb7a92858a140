"""Config: presets, TOML round trip, and clear refusals of unknown or out-of-range keys."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import physfield as pf


def test_presets_hold_the_spec_defaults() -> None:
    assert set(pf.presets()) >= {"paper", "paper-30s"}
    paper = pf.Config.preset("paper")
    assert paper == pf.Config()
    assert paper.agents.count == 5
    assert paper.episode.duration == 120.0
    assert pf.Config.preset("paper-30s").episode.duration == 30.0


def test_toml_round_trip(tmp_path: Path) -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {
            "area.obstacles": [
                {"kind": "box", "center": [5, 5], "size": [2, 3]},
                {"kind": "circle", "center": [14, 12], "radius": 1.5},
            ],
            "agents.count": 3,
        }
    )
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert pf.Config.from_toml(path) == cfg


def test_unknown_keys_are_named() -> None:
    with pytest.raises(pf.ConfigError, match=r"agents\.cuont: unknown key"):
        pf.Config.from_dict({"agents": {"cuont": 3}})
    with pytest.raises(pf.ConfigError, match=r"nonsense: unknown key"):
        pf.Config.from_dict({"nonsense": {}})


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("agents.count", 0, r"agents\.count: must be in \[1, 10000\], got 0"),
        ("agents.max_speed", -1.0, r"agents\.max_speed: must be in \(0, 1000\]"),
        ("episode.physics_dt", 1.0, r"episode\.physics_dt: must be in \[0\.0001, 0\.1\]"),
        ("coverage.sensor_radius", -2.0, r"coverage\.sensor_radius"),
        ("policy.hidden", [3, 0], r"policy\.hidden\[1\]"),
        ("area.width", float("nan"), r"area\.width"),
    ],
)
def test_out_of_range_values_name_key_and_range(key: str, value: object, message: str) -> None:
    with pytest.raises(pf.ConfigError, match=message):
        pf.Config.preset("paper").with_overrides({key: value})


def test_wrong_type_is_named() -> None:
    with pytest.raises(pf.ConfigError, match=r"agents\.count"):
        pf.Config.from_dict({"agents": {"count": "many"}})


def test_obstacle_outside_area_is_refused() -> None:
    obstacle = {"kind": "circle", "center": [50, 5], "radius": 1}
    with pytest.raises(pf.ConfigError, match=r"area\.obstacles\[0\]\.center\[0\]"):
        pf.Config.preset("paper").with_overrides({"area.obstacles": [obstacle]})


def test_unknown_preset_lists_the_known_ones() -> None:
    with pytest.raises(pf.ConfigError, match="paper-30s"):
        pf.Config.preset("nope")


def test_python_defaults_are_the_cores() -> None:
    import json

    from physfield import _core

    assert json.loads(pf.Config().core_json()) == json.loads(_core.default_config())


def test_the_config_reference_page_is_generated_from_the_core() -> None:
    from pathlib import Path

    from physfield.config import reference_markdown

    page = Path(__file__).resolve().parent.parent / "docs" / "configuration.md"
    assert reference_markdown() in page.read_text()


def _field(key: str):  # type: ignore[no-untyped-def]
    """The pydantic field behind a dotted config key."""
    import typing

    from pydantic import BaseModel

    model: type[BaseModel] = pf.Config
    *sections, name = key.split(".")
    for section in sections:
        annotation = model.model_fields[section].annotation
        candidates = [annotation, *typing.get_args(annotation)]
        model = next(c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel))
    return model.model_fields[name]


def _literals(annotation: object) -> set[object]:
    import typing

    if typing.get_origin(annotation) is typing.Literal:
        return set(typing.get_args(annotation))
    return set().union(*(_literals(a) for a in typing.get_args(annotation)))


def test_pydantic_enums_are_the_cores_and_it_repeats_no_range() -> None:
    from physfield.core_schema import schema

    core = schema()
    for key, variants in core.enums.items():
        assert _literals(_field(key).annotation) == set(variants), key
    # Every range is the core's alone: pydantic bounds only what Python alone reads.
    python_only = {"area.scale"}

    def bounded(model: type, prefix: str) -> list[str]:
        from pydantic import BaseModel

        found = []
        for name, field in model.model_fields.items():  # type: ignore[attr-defined]
            key = f"{prefix}{name}"
            nested = [a for a in (field.annotation, *getattr(field.annotation, "__args__", ()))]
            for sub in nested:
                if isinstance(sub, type) and issubclass(sub, BaseModel):
                    found += bounded(sub, f"{key}.")
            scalar = getattr(field.annotation, "__metadata__", ())
            if any(
                type(m).__name__ in {"Ge", "Gt", "Le", "Lt"} for m in (*field.metadata, *scalar)
            ):
                found.append(key)
        return found

    core_sections = [s for s in pf.Config.model_fields if s != "evolution"]
    keys = [k for s in core_sections for k in bounded(_field(s).annotation, f"{s}.")]
    assert set(keys) == python_only, keys
    # And the core's ranges are what it enforces, named in its error.
    for key in core.ranges:
        if "[" not in key:  # (every range tops out below 1e12)
            too_big = 10**12 if isinstance(_field(key).default, int) else 1.0e12
            with pytest.raises(pf.ConfigError, match=re.escape(f"config {key}: must be in")):
                pf.Config.from_dict(_nested(key, too_big))
    assert core.ranges["agents.max_speed"][0] == "(0, 1000]"


def _nested(key: str, value: object) -> dict[str, object]:
    """``{"a": {"b": value}}`` for ``a.b``."""
    *sections, name = key.split(".")
    tree: dict[str, object] = {name: value}
    for section in reversed(sections):
        tree = {section: tree}
    return tree
