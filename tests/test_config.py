"""Config: presets, TOML round trip, and clear refusals of unknown or out-of-range keys."""

from __future__ import annotations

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
