"""Small statistics for reporting coverage: mean, std and a Student-t 95% interval."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["describe", "t_critical_95", "verdict"]

# Two-sided 95% critical values of Student's t for 1..30 degrees of freedom.
_T95 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip


def t_critical_95(dof: int) -> float:
    """The two-sided 95% t quantile; beyond 30 degrees of freedom, a close fit to it."""
    if dof < 1:
        return math.nan
    if dof <= len(_T95):
        return _T95[dof - 1]
    return 1.959964 + 2.4 / dof


def describe(values: np.ndarray) -> dict[str, Any]:
    """n, mean, sample std and the 95% confidence interval of the mean."""
    v = np.asarray(values, dtype=np.float64).ravel()
    n = len(v)
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if n > 1 else math.nan
    half = t_critical_95(n - 1) * std / math.sqrt(n) if n > 1 else math.nan
    return {"n": n, "mean": mean, "std": std, "ci95": [mean - half, mean + half]}


def interval(s: dict[str, Any], spec: str = ".3f") -> str:
    """A ``describe`` summary as a table shows it: ``mean [low, high]``, each as ``spec``
    formats it (``.1f``, ``.3g``, …)."""
    lo, hi = s["ci95"]
    return f"{s['mean']:{spec}} [{lo:{spec}}, {hi:{spec}}]"


def verdict(a: dict[str, Any], b: dict[str, Any]) -> str:
    """How mean ``a`` stands against ``b`` (two ``describe`` summaries): above or below
    with the 95% intervals apart, or overlapping."""
    (alo, ahi), (blo, bhi) = a["ci95"], b["ci95"]
    if alo > bhi:
        return "above, intervals apart"
    if ahi < blo:
        return "below, intervals apart"
    return "intervals overlap"
