"""``report.html``: one self-contained page to look at, for an experiment file's results or
an evolution run: the figures embedded, the tables, and the config and command behind them.
It needs nothing but a browser, and reads on a laptop and on a phone."""

from __future__ import annotations

import base64
import html
import json
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from physfield.episode import atomic_write

__all__ = ["Part", "figure", "page", "preformatted", "run_report", "table", "write_page"]

#: A heading and its HTML.
Part = tuple[str, str]

STYLE = """
body { font: 16px/1.5 system-ui, sans-serif; margin: 0 auto; max-width: 62rem;
       padding: 0 1rem 3rem; color: #1b1b1b; }
h1 { font-size: 1.5rem; } h2 { font-size: 1.2rem; margin-top: 2rem; }
img { max-width: 100%; height: auto; display: block; margin: 0.5rem 0; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: left; }
th { background: #f2f2f2; }
pre { background: #f6f6f6; padding: 0.75rem; overflow-x: auto; font-size: 0.85rem; }
"""


def figure(png: Path, alt: str) -> str:
    """A PNG, embedded: the page carries it."""
    data = base64.b64encode(png.read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A table that scrolls sideways on a narrow screen instead of overflowing it."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f'<div class="scroll"><table><tr>{head}</tr>{body}</table></div>'


def preformatted(text: str) -> str:
    return f"<pre>{html.escape(text)}</pre>"


def page(title: str, parts: Sequence[Part]) -> str:
    sections = "".join(f"<h2>{html.escape(h)}</h2>{body}" for h, body in parts)
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>"
        f"<body><h1>{html.escape(title)}</h1>{sections}</body></html>\n"
    )


def write_page(path: Path, title: str, parts: Sequence[Part]) -> Path:
    text = page(title, parts).encode()
    atomic_write(path, lambda f: f.write(text))
    return path


def _summary_rows(summary: dict[str, Any]) -> list[list[object]]:
    rows = []
    for name in ("best", "random_genomes", "static_field"):
        s = summary.get(name)
        if isinstance(s, dict) and "mean" in s:
            lo, hi = s.get("ci95", [float("nan")] * 2)
            rows.append(
                [name.replace("_", " "), s["n"], f"{s['mean']:.1f}", f"[{lo:.1f}, {hi:.1f}]"]
            )
    return rows


def run_report(run: Path, out: Path | None = None) -> Path:
    """``report.html`` of an evolution run: its learning curve, its best genome's figures,
    its summary against random genomes and the static field, and its config. Written into
    the run directory unless ``out`` names another file."""
    from physfield.evolve import FITNESS_UNITS
    from physfield.figures import run_figures
    from physfield.rundir import RunDir

    cfg = RunDir(run).config()
    captions = {
        "learning_curve": "Best and mean fitness per generation",
        "best_heatmap": "Visits of one test episode of the best genome",
        "best_trajectories": "The team's paths in that episode",
        "best_field": "The field during that episode",
        "best_response": "The best genome's weight against its input",
        "coverage_over_time": "Coverage over time: best genome, random genomes, static field",
    }
    with tempfile.TemporaryDirectory() as scratch:  # the page carries its figures
        files = run_figures([run], Path(scratch))
        figures = [
            (png.stem, figure(png, captions.get(png.stem, png.stem)))
            for png in files
            if png.suffix == ".png"
        ]
    parts: list[Part] = []
    summary_file = run / "summary.json"
    if summary_file.exists():
        summary = json.loads(summary_file.read_text())
        name, unit = FITNESS_UNITS[cfg.evolution.fitness]
        rows = _summary_rows(summary)
        parts.append(
            (
                f"{name.capitalize()} on held-out seeds ({unit}, mean and 95% CI)",
                table(["genomes", "n", "mean", "95% CI"], rows),
            )
        )
    for stem, body in figures:
        parts.append((captions.get(stem, stem.replace("_", " ")), body))
    parts.append(("Config", preformatted(cfg.to_toml())))
    commands = (
        f"physfield evolve --config {run}/config.toml --out {run}-again  # the same results\n"
        f"physfield report {run}  # this page"
    )
    parts.append(("Commands", preformatted(commands)))
    return write_page(out or run / "report.html", f"Evolution run {run.name}", parts)
