"""The benchmark's ``report.html``: the leaderboard coloured by normalised score, each
world's figure and table, and the command, commit and machine behind them, in one
self-contained page (``physfield.report``'s)."""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

from physfield import report
from physfield.benchmark.leaderboard import Leaderboard, cell_text

if TYPE_CHECKING:
    from pathlib import Path

    from physfield.benchmark.provenance import Provenance
    from physfield.experiments.runner import Experiment

__all__ = ["colour", "write_page"]


def colour(score: float) -> str:
    """A cell's background: green at the best, through yellow, to red at half of it."""
    hue = 120.0 * min(1.0, max(0.0, (score - 0.5) / 0.5))
    return f"hsl({hue:.0f}, 70%, 85%)"


def _board(board: Leaderboard) -> str:
    labels = board.controllers()
    head = "".join(f"<th>{html.escape(h)}</th>" for h in ["world", "measure", *labels])
    rows = []
    for w in board.done():
        cells = [f"<th>{html.escape(w.title)}</th>", f"<td>{html.escape(w.describe())}</td>"]
        for label in labels:
            c = board.cells[w.name].get(label)
            if c is None:
                cells.append("<td>—</td>")
                continue
            text = html.escape(cell_text(c, w.measure).strip("*"))
            text = f"<b>{text}</b>" if c.rank == 1 else text
            title = f"normalised score {c.score:.2f}"
            cells.append(f'<td style="background:{colour(c.score)}" title="{title}">{text}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    summary = board.summary()
    record = "".join(
        f"<td>{s.wins} / {s.ties} / {s.losses} ({s.mean_score:.2f})</td>"
        for s in (summary[k] for k in labels)
    )
    rows.append(f"<tr><th>wins / ties / losses</th><td>(mean score)</td>{record}</tr>")
    return f'<div class="scroll"><table><tr>{head}</tr>{"".join(rows)}</table></div>'


def write_page(
    board: Leaderboard, out: Path, provenance: Provenance, experiments: list[Experiment]
) -> Path:
    """``out/report.html`` for the worlds done so far."""
    by_name = {e.path.stem: e for e in experiments}
    n = sorted({len(e.seeds) for e in experiments})
    intro = (
        f"<p>{', '.join(map(str, n))} held-out seeds per world and controller; each cell the "
        "mean [95% CI] (rank), coloured by its normalised score (the mean over the best, or "
        "the best over the mean where less is better). Controllers whose intervals overlap "
        "the best share first place, in bold.</p>"
    )
    parts: list[report.Part] = [("Leaderboard", intro + _board(board))]
    for w in board.done():
        folder = out / "worlds" / w.name
        body = f"<p>Ranked by {html.escape(w.describe())}.</p>"
        png = folder / "results.png"
        if png.exists():
            body += report.figure(png, f"{w.title}: {w.measure}")
        labels = list(board.cells[w.name])
        measures = [w.measure, *w.beside]
        rows = [
            [
                label,
                board.cells[w.name][label].rank,
                *(
                    f"{board.cells[w.name][label].interval.mean:.4g}"
                    if m == w.measure
                    else f"{board.cells[w.name][label].beside[m]:.4g}"
                    for m in measures
                ),
            ]
            for label in sorted(labels, key=lambda k: board.cells[w.name][k].rank)
        ]
        body += report.table(["controller", "rank", *measures], rows)
        exp = by_name.get(w.name)
        if exp is not None:
            body += report.preformatted(exp.text)
        parts.append((w.title, body))
    made = (
        f"{provenance.command}\n# commit {provenance.commit}; {provenance.machine}\n"
        "# each world's own files and page: worlds/NAME/"
    )
    parts.append(("Command, commit and machine", report.preformatted(made)))
    title = f"PhysField benchmark: {len(board.done())} worlds"
    return report.write_page(out / "report.html", title, parts)
