"""The controller registry, as the core declares it: one record per controller kind (its
name, label, config section and capabilities). `compare`, the experiments, the CLI's help
and the docs read it here, so a controller added in Rust needs no list in Python."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

from physfield import _core

__all__ = ["ControllerInfo", "applies", "controller", "controllers", "kinds", "markdown_table"]


@dataclass(frozen=True)
class ControllerInfo:
    """One controller kind: what ``controller.kind`` names, and what the tools know of it."""

    kind: str
    label: str
    summary: str
    #: Its own config section (``controller.<section>``), or None.
    section: str | None
    needs_genome: bool
    #: False for references that settle or barely move (their rows carry ``note``).
    sweeps: bool
    drops_marks: bool
    #: Hands a failed agent's work to the others when ``replan_key`` is true.
    replans: bool
    #: Steers by the target belief: it needs ``targets.count > 0``.
    needs_targets: bool
    #: Plans on the map known in advance: refused where obstacles are sensed in flight.
    known_map: bool
    #: Reads the coverage of each generator's own square (the map keeps its cells).
    reads_squares: bool
    note: str | None

    @property
    def replan_key(self) -> str | None:
        """The config key that turns replanning on, for a controller that replans."""
        return f"controller.{self.section}.replan" if self.replans else None


@functools.cache
def controllers() -> tuple[ControllerInfo, ...]:
    """Every registered controller, in the core's declaration order."""
    return tuple(ControllerInfo(**record) for record in json.loads(_core.controller_registry()))


def kinds() -> tuple[str, ...]:
    """Every registered ``controller.kind``, in declaration order."""
    return tuple(c.kind for c in controllers())


def controller(kind: str) -> ControllerInfo:
    """The registry entry of ``kind`` (a ``KeyError`` naming the known kinds otherwise)."""
    for info in controllers():
        if info.kind == kind:
            return info
    raise KeyError(f"{kind!r} is not a controller kind; choose from {list(kinds())}")


def applies(info: ControllerInfo, has_targets: bool, senses_obstacles: bool) -> bool:
    """Whether kind ``info`` runs in a world with (or without) targets and obstacles sensed
    in flight: a target searcher needs targets, a planner on the known map a known map."""
    return (has_targets or not info.needs_targets) and not (info.known_map and senses_obstacles)


def markdown_table() -> str:
    """The registry as a markdown table (docs/baselines.md holds exactly this)."""
    lines = [
        "| kind | what it is | section | genome | sweeps | marks | replans | targets | known map |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    yes = {True: "yes", False: "—"}
    for c in controllers():
        section = f"`[controller.{c.section}]`" if c.section else "—"
        lines.append(
            f"| `{c.kind}` | {c.summary} | {section} | {yes[c.needs_genome]} | {yes[c.sweeps]} "
            f"| {yes[c.drops_marks]} | {yes[c.replans]} | {yes[c.needs_targets]} "
            f"| {yes[c.known_map]} |"
        )
    return "\n".join(lines) + "\n"
