"""Reading an experiment file (docs/experiments.md) into an ``Experiment``: its base world,
conditions and sweep, controllers (the registry's ``"*"`` for every sweeping baseline that
applies), seeds, duration and measures, each refusal one line naming the file and the key;
and the shipped experiment files, read on the caller's base and genomes.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from physfield import streams
from physfield.compare import (
    METRICS,
    ControllerSpec,
    baseline_specs,
    field_spec,
    replanning_spec,
)
from physfield.config import Config, presets
from physfield.errors import ArgumentError, PhysFieldError
from physfield.files import FileFormatError, read_text
from physfield.genomes import GenomeSource, parse_source
from physfield.registry import applies, controller, controllers, kinds

KEYS = ("base", "seeds", "stream", "duration", "controllers", "conditions", "sweep")
MORE_KEYS = ("measures", "against", "with_failures", "seed_stream", "benchmark")
DEFAULT_MEASURES = ("coverage_fraction", "time_to_90")
#: Measures a file may ask for beyond the comparison metrics: the time to 99% (never
#: reached: twice the duration), which ranks methods that all cover everything.
MORE_MEASURES = ("time_to_99",)
#: A controllers entry standing for every registered baseline that applies to the world.
EVERY_BASELINE = "*"
#: The seed streams a file may draw its held-out seeds from (``seed_stream``).
SEED_STREAMS = {
    "experiment-file": streams.EXPERIMENT_FILE,
    "failures": streams.FAILURES,
    "maps": streams.MAPS,
    "comms": streams.COMMS,
    "rooms": streams.ROOMS,
    "targets": streams.TARGETS,
    "benchmark": streams.BENCHMARK,
}


@dataclass(frozen=True)
class Experiment:
    """An experiment file, read and checked: every condition's config already valid."""

    path: Path
    text: str
    base: Config
    seeds: list[int]
    controllers: list[ControllerSpec]
    #: Condition name → its overrides, in the file's order (the sweep's grid last; with
    #: ``with_failures``, each without and with failures).
    conditions: dict[str, dict[str, Any]]
    measures: tuple[str, ...]
    #: The controller every other one is compared with, per condition and measure.
    against: str | None
    #: Condition name → its config, ready to run.
    configs: dict[str, Config]
    #: Condition name → its parts: the file's condition, then (``with_failures``) the
    #: failure condition's name.
    parts: dict[str, tuple[str, ...]]
    #: How it was run, for the report page.
    command: str = ""


def load_experiment(
    path: str | Path,
    base: Config | None = None,
    fields: list[ControllerSpec] | None = None,
    seeds: int | None = None,
    stream: int | None = None,
    text: str | None = None,
) -> Experiment:
    """Reads and checks an experiment file: a bad one is a ``FileFormatError`` of one
    line naming the file and the key, before any episode runs. ``base`` stands in for the
    file's own, ``fields`` (evolved fields) run first, ``seeds`` and ``stream`` replace the
    file's, and ``text`` is the file's text when it is not on disk (a shipped file)."""
    path = Path(path)
    text = read_text(path, "experiment file") if text is None else text

    def bad(problem: str) -> FileFormatError:
        return FileFormatError(f"experiment file {path}: {problem}")

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise bad(f"is not TOML ({err})") from None
    unknown = sorted(set(data) - set(KEYS) - set(MORE_KEYS))
    if unknown:
        raise bad(f"unknown key {unknown[0]!r}, choose from {[*KEYS, *MORE_KEYS]}")
    base = base if base is not None else _base(data.get("base"), path.parent, bad)
    seeds = data.get("seeds", 10) if seeds is None else seeds
    if not isinstance(seeds, int) or isinstance(seeds, bool) or not 2 <= seeds <= 10_000:
        raise bad(f"seeds: must be an integer in [2, 10000], got {seeds!r}")
    stream = data.get("stream", 0) if stream is None else stream
    if not isinstance(stream, int) or isinstance(stream, bool) or stream < 0:
        raise bad(f"stream: must be an integer >= 0, got {stream!r}")
    tag = SEED_STREAMS.get(data.get("seed_stream", "experiment-file"))
    if tag is None:
        raise bad(f"seed_stream: must be one of {list(SEED_STREAMS)}, got {data['seed_stream']!r}")
    if "duration" in data:
        duration = data["duration"]
        if not isinstance(duration, int | float) or isinstance(duration, bool):
            raise bad(f"duration: must be a number of seconds, got {duration!r}")
        base = _overridden(base, {"episode.duration": float(duration)}, "duration", bad)
    controllers = [*(fields or []), *_controllers(data.get("controllers"), base, path.parent, bad)]
    labels = [spec.label for spec in controllers]
    if len(set(labels)) < len(labels):
        raise bad(f"controllers: each may appear once, got {labels}")
    named = _conditions(data.get("conditions", {}), data.get("sweep", {}), bad)
    with_failures = data.get("with_failures", False)
    if not isinstance(with_failures, bool):
        raise bad(f"with_failures: must be true or false, got {with_failures!r}")
    conditions: dict[str, dict[str, Any]] = {}
    configs: dict[str, Config] = {}
    parts: dict[str, tuple[str, ...]] = {}
    for name, overrides in named.items():
        cfg = _condition(base, overrides, f"condition {name!r}", bad)
        crossed = failure_conditions(cfg) if with_failures else {"": cfg}
        for failing, ccfg in crossed.items():
            key = ", ".join(filter(None, [name if len(named) > 1 or not failing else "", failing]))
            extra = _failure_overrides(ccfg) if failing else {}
            conditions[key] = {**overrides, **extra}
            configs[key] = ccfg
            parts[key] = (name, failing) if with_failures else (name,)
    measures = data.get("measures", list(DEFAULT_MEASURES))
    allowed = [*METRICS, *MORE_MEASURES]
    if not isinstance(measures, list) or not measures or not set(measures) <= set(allowed):
        raise bad(f"measures: must be a list from {allowed}, got {measures!r}")
    if not isinstance(data.get("benchmark", {}), dict):
        raise bad("benchmark: must be a table (read by physfield benchmark)")
    against = data.get("against")
    if against is not None and against not in labels:
        raise bad(f"against: {against!r} is not one of the controllers {labels}")
    test = [int(s) for s in streams.seeds(stream, tag, seeds)]
    return Experiment(
        path, text, base, test, controllers, conditions, tuple(measures), against, configs, parts
    )


def shipped(
    name: str,
    base: Config,
    fields: list[ControllerSpec],
    seeds: int,
    stream: int = 0,
    drop: tuple[str, ...] = (),
    more: dict[str, dict[str, Any]] | None = None,
) -> Experiment:
    """The shipped experiment ``name`` (``experiments/files/NAME.toml``) on ``base``, the
    evolved ``fields`` first, ``seeds`` held-out seeds of ``stream``; without the
    conditions named in ``drop``, with ``more`` conditions after the file's."""
    text = shipped_text(name)
    if drop or more:
        data = tomllib.loads(text)
        conditions = {k: v for k, v in data.get("conditions", {}).items() if k not in drop}
        data["conditions"] = conditions | (more or {})
        text = tomli_w.dumps(data)
    exp = load_experiment(f"{name}.toml", base, fields, seeds, stream, text)
    command = f"physfield experiment {name} --seeds {seeds} (its base config below)"
    return dataclasses.replace(exp, command=command)


def failure_conditions(cfg: Config) -> dict[str, Config]:
    """``cfg`` without failures, and with them: its own, or 2 agents in [20, 60] s when it
    has none; keyed by how they read in a report."""
    with_failures = cfg
    if cfg.agents.failures == 0:
        with_failures = cfg.with_overrides(
            {"agents.failures": 2, "agents.failure_window": [20, 60]}
        )
    return {
        "no failures": with_failures.with_overrides({"agents.failures": 0}),
        f"{with_failures.agents.failures} of {cfg.agents.count} agents fail": with_failures,
    }


def shipped_text(name: str) -> str:
    """The text of the shipped experiment file ``name``."""
    file = resources.files("physfield").joinpath("experiments", "files", f"{name}.toml")
    return file.read_text()


def _failure_overrides(cfg: Config) -> dict[str, Any]:
    a = cfg.agents
    return {"agents.failures": a.failures, "agents.failure_window": list(a.failure_window)}


def _condition(
    base: Config, overrides: dict[str, Any], what: str, bad: Callable[[str], FileFormatError]
) -> Config:
    """``base`` with a condition's overrides; ``area = "PRESET"`` puts the world on that
    preset's area (its map), keeping everything else."""
    overrides = dict(overrides)
    area = overrides.pop("area", None)
    if area is not None:
        if area not in presets():
            raise bad(f"{what}: area must name a preset {presets()}, got {area!r}")
        base = base.model_copy(update={"area": Config.preset(area).area})
    return _overridden(base, overrides, what, bad)


def _base(value: object, folder: Path, bad: Callable[[str], FileFormatError]) -> Config:
    if not isinstance(value, str):
        raise bad(f"base: must name a preset {presets()} or a config file, got {value!r}")
    if value in presets():
        return Config.preset(value)
    file = folder / value
    if not file.is_file():
        raise bad(f"base: {value!r} is neither a preset {presets()} nor a config file")
    return Config.from_toml(file)


def _overridden(
    cfg: Config, overrides: dict[str, Any], what: str, bad: Callable[[str], FileFormatError]
) -> Config:
    try:
        return cfg.with_overrides(overrides)
    except PhysFieldError as err:
        raise bad(f"{what}: {err}") from None


def _controllers(
    value: object, base: Config, folder: Path, bad: Callable[[str], FileFormatError]
) -> list[ControllerSpec]:
    """Each entry: a kind; ``KIND (replan)``, for a controller that replans; ``KIND:RUN``,
    a genome; a table ``{label, kind, set = {key = value}}``; or ``"*"``, every baseline
    that applies to the world and is not named otherwise (``every_baseline``)."""
    if not isinstance(value, list) or not value:
        raise bad("controllers: must be a list of kinds, or physfield:RUN for a genome")
    specs = []
    for item in value:
        if item == EVERY_BASELINE:
            continue
        if isinstance(item, dict):
            specs.append(_controller_table(item, base, folder, bad))
            continue
        if not isinstance(item, str):
            raise bad(f"controllers: {item!r} is neither a kind nor a table")
        kind, _, source = item.partition(":")
        replan = kind.endswith(" (replan)")
        kind = kind.removesuffix(" (replan)")
        if kind not in kinds():
            raise bad(f"controllers: {kind!r} is unknown, choose from {list(kinds())}")
        info = controller(kind)
        if info.needs_genome and not source:
            raise bad(f"controllers: {kind} needs a genome: {kind}:RUN_OR_FILE")
        if replan and info.replan_key is None:
            raise bad(f"controllers: {kind} does not replan")
        if source:
            specs.append(field_spec(item, _genome_source(source, folder, bad), base))
        elif replan:
            specs.append(replanning_spec(kind))
        else:
            specs.append(ControllerSpec(item, kind))
    if EVERY_BASELINE in value:
        named = {spec.label for spec in specs}
        specs += [spec for spec in every_baseline(base) if spec.label not in named]
    return specs


def every_baseline(cfg: Config) -> list[ControllerSpec]:
    """Every registered kind that sweeps, runs without a genome and applies to world ``cfg``
    (the registry's capabilities), in the registry's order; a kind that replans also with
    replanning, where agents fail."""
    kinds = [
        info.kind
        for info in controllers()
        if info.sweeps
        and not info.needs_genome
        and applies(info, cfg.targets.count > 0, cfg.sensing.obstacles == "sensed")
    ]
    specs = baseline_specs(kinds)
    if cfg.agents.failures == 0:
        specs = [spec for spec in specs if not spec.overrides]
    return specs


def _genome_source(
    source: str, folder: Path, bad: Callable[[str], FileFormatError]
) -> GenomeSource:
    """``shipped:RECIPE``, or a genome file or run directory beside the experiment file."""
    if not source.startswith("shipped:"):
        return folder / source
    try:
        return parse_source(source)
    except ArgumentError as err:
        raise bad(f"controllers: {err.value}: {err.problem}") from None


def _controller_table(
    item: dict[str, Any], base: Config, folder: Path, bad: Callable[[str], FileFormatError]
) -> ControllerSpec:
    """``{label, kind, set}``: a baseline with overrides of its own; ``{label, kind =
    "physfield", genome, set}``: a genome's field."""
    label, kind, overrides = item.get("label"), item.get("kind"), item.get("set", {})
    genome = item.get("genome")
    if set(item) - {"label", "kind", "set", "genome"} or not isinstance(label, str):
        raise bad(f"controllers: a table holds label, kind, genome and set, got {item!r}")
    if kind not in kinds():
        raise bad(f"controllers: {label}: kind {kind!r} is unknown, choose from {list(kinds())}")
    if controller(kind).needs_genome != isinstance(genome, str):
        raise bad(f"controllers: {label}: a genome (genome = FILE_OR_RUN) for {kind} alone")
    if not isinstance(overrides, dict):
        raise bad(f"controllers: {label}: set must be a table of overrides")
    if isinstance(genome, str):
        field = field_spec(label, _genome_source(genome, folder, bad), base)
        return dataclasses.replace(field, overrides=(*field.overrides, *overrides.items()))
    return ControllerSpec(label, kind, None, tuple(overrides.items()))


def _conditions(
    named: object, sweep: object, bad: Callable[[str], FileFormatError]
) -> dict[str, dict[str, Any]]:
    """Each named condition × each point of the sweep's grid (either may be absent)."""
    if not isinstance(named, dict) or not all(isinstance(v, dict) for v in named.values()):
        raise bad("conditions: must be tables of overrides, [conditions.NAME]")
    if not isinstance(sweep, dict) or not all(isinstance(v, list) and v for v in sweep.values()):
        raise bad('sweep: must map each key to a list of values, "comms.range" = [1.0, 5.0]')
    points = [
        dict(zip(sweep, values, strict=True)) for values in itertools.product(*sweep.values())
    ]
    grid = {", ".join(f"{k}={_shown(v)}" for k, v in point.items()): point for point in points}
    if not named:
        return grid if sweep else {"base": {}}
    if not sweep:
        return {name: dict(o) for name, o in named.items()}
    return {
        f"{name}, {point}": {**named[name], **overrides}
        for name in named
        for point, overrides in grid.items()
    }


def _shown(value: object) -> str:
    return value if isinstance(value, str) else json.dumps(value)
