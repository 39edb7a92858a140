"""The leaderboard: each world's controllers ranked by its measure, with intervals.

A controller's cell holds the mean of the world's measure over the held-out seeds, its
Student-t 95% interval, a rank and a normalised score. Ranks know the intervals: sorted by
mean, the best and every controller whose interval overlaps the best's share first place;
of the rest, the best and those overlapping it share the next place (counted as in a
competition: two tied first make the next third), and so on. Where a world names a measure
that breaks ties (``then``), the controllers sharing a place are ranked again among
themselves by it, the same way. The normalised score is the mean over the best mean, or
the best over the mean where less is better: 1 for the best, less for the rest.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from physfield.benchmark.suite import World, higher_is_better
from physfield.compare import csv_bytes
from physfield.stats import describe

__all__ = ["Cell", "Interval", "Leaderboard", "Summary", "cells_of", "rank", "scores"]


@dataclass(frozen=True)
class Interval:
    """A mean and its 95% interval (both ends the mean when there is no spread to tell)."""

    mean: float
    lo: float
    hi: float

    @classmethod
    def of(cls, values: Sequence[float] | np.ndarray) -> Interval:
        s = describe(np.asarray(values, dtype=np.float64))
        lo, hi = s.get("ci95", [math.nan, math.nan])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            lo = hi = s["mean"]
        return cls(float(s["mean"]), float(lo), float(hi))

    def overlaps(self, other: Interval) -> bool:
        return self.lo <= other.hi and other.lo <= self.hi


def rank(
    intervals: dict[str, Interval],
    higher: bool,
    then: dict[str, Interval] | None = None,
    then_higher: bool = True,
) -> dict[str, int]:
    """Each label's place (1 is first) by the intervals, as the module says; ``then``
    breaks the ties of a shared place. A mean that is not a number ranks last."""

    def key(k: str) -> tuple[bool, float]:
        m = intervals[k].mean
        return (math.isnan(m), -m if higher else m)

    remaining = sorted(intervals, key=key)
    places: dict[str, int] = {}
    placed = 0
    while remaining:
        first = remaining[0]
        lead = intervals[first]
        group = [first, *(k for k in remaining[1:] if intervals[k].overlaps(lead))]
        if then is not None and len(group) > 1:
            inner = rank({k: then[k] for k in group}, then_higher)
            places |= {k: placed + inner[k] for k in group}
        else:
            places |= dict.fromkeys(group, placed + 1)
        placed += len(group)
        remaining = [k for k in remaining if k not in group]
    return places


def scores(intervals: dict[str, Interval], higher: bool) -> dict[str, float]:
    """Each label's mean over the best mean (higher is better), or the best over it."""
    means = {k: v.mean for k, v in intervals.items()}
    best = max(means.values()) if higher else min(means.values())
    out = {}
    for k, m in means.items():
        if m == best:
            out[k] = 1.0
        elif higher:
            out[k] = m / best if best > 0 else 0.0
        else:
            out[k] = best / m if m > 0 else 0.0
    return out


@dataclass(frozen=True)
class Cell:
    """One controller in one world."""

    interval: Interval
    n: int
    rank: int
    score: float
    #: The means of the world's other measures.
    beside: dict[str, float]


def cells_of(world: World, values: dict[str, dict[str, np.ndarray]]) -> dict[str, Cell]:
    """The cells of ``world`` from each controller's per-episode values of each measure
    (controller → measure → values)."""
    primary = {k: Interval.of(v[world.measure]) for k, v in values.items()}
    higher = higher_is_better(world.measure)
    then = (
        None if world.then is None else {k: Interval.of(v[world.then]) for k, v in values.items()}
    )
    places = rank(primary, higher, then, higher_is_better(world.then or world.measure))
    score = scores(primary, higher)
    return {
        k: Cell(
            primary[k],
            len(v[world.measure]),
            places[k],
            score[k],
            {m: float(np.mean(v[m])) for m in world.beside},
        )
        for k, v in values.items()
    }


@dataclass(frozen=True)
class Summary:
    """A controller's record over the worlds it ran in."""

    wins: int
    ties: int
    losses: int
    mean_score: float


@dataclass
class Leaderboard:
    """Every world's cells, in the suite's order."""

    worlds: list[World]
    cells: dict[str, dict[str, Cell]]

    def controllers(self) -> list[str]:
        """Every controller, in the order they first appear."""
        return list(dict.fromkeys(k for w in self.worlds for k in self.cells.get(w.name, {})))

    def done(self) -> list[World]:
        return [w for w in self.worlds if w.name in self.cells]

    def summary(self) -> dict[str, Summary]:
        """Wins (first alone), ties (first, shared) and losses per controller, with its mean
        normalised score."""
        out = {}
        for label in self.controllers():
            mine = [c for w in self.done() if (c := self.cells[w.name].get(label))]
            firsts = {
                w.name: sum(c.rank == 1 for c in self.cells[w.name].values()) for w in self.done()
            }
            wins = sum(
                1
                for w in self.done()
                if (c := self.cells[w.name].get(label)) and c.rank == 1 and firsts[w.name] == 1
            )
            ties = sum(1 for c in mine if c.rank == 1) - wins
            out[label] = Summary(
                wins, ties, len(mine) - wins - ties, float(np.mean([c.score for c in mine]))
            )
        return out

    def csv(self) -> bytes:
        """leaderboard.csv: a row per world and controller."""
        header = ["world", "measure", "controller", "n", "mean", "ci_lo", "ci_hi", "rank", "score"]
        beside = sorted({m for w in self.done() for m in w.beside})
        rows: list[list[object]] = []
        for w in self.done():
            for label, c in self.cells[w.name].items():
                i = c.interval
                row: list[object] = [w.name, w.measure, label, c.n, i.mean, i.lo, i.hi, c.rank]
                row += [c.score, *(c.beside.get(m, math.nan) for m in beside)]
                rows.append(row)
        return csv_bytes(header + [f"{m}_mean" for m in beside], rows)

    def markdown(self, preamble: Iterable[str] = ()) -> str:
        """leaderboard.md: a row per world, a column per controller, each cell its mean
        [95% CI] and (rank); first places in bold; then the wins, ties and losses."""
        labels = self.controllers()
        lines = [*preamble]
        lines += ["| world | measure | " + " | ".join(labels) + " |"]
        lines.append("|" + "---|" * (len(labels) + 2))
        for w in self.done():
            row = [w.title, w.describe()]
            for label in labels:
                c = self.cells[w.name].get(label)
                row.append("—" if c is None else cell_text(c, w.measure))
            lines.append("| " + " | ".join(row) + " |")
        summary = self.summary()
        record = [
            f"{s.wins} / {s.ties} / {s.losses} ({s.mean_score:.2f})"
            for s in (summary[k] for k in labels)
        ]
        lines.append("| **wins / ties / losses (mean score)** | | " + " | ".join(record) + " |")
        return "\n".join(lines) + "\n"


def number(value: float, measure: str) -> str:
    """A measure's value as a table shows it: fractions to 3 places, seconds to 3 figures."""
    if measure.endswith("_fraction"):
        return f"{value:.3f}"
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def cell_text(c: Cell, measure: str) -> str:
    i = c.interval
    text = (
        f"{number(i.mean, measure)} [{number(i.lo, measure)}, {number(i.hi, measure)}] ({c.rank})"
    )
    return f"**{text}**" if c.rank == 1 else text
