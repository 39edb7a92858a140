"""What a long verb prints while it runs, and how it stops on Ctrl-C."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import click

from physfield.config import Config
from physfield.episode import WRITING
from physfield.evolve import FITNESS_UNITS, GenerationRecord

__all__ = ["EvolveProgress", "run_interruptibly"]

T = TypeVar("T")


class EvolveProgress:
    """What ``evolve`` prints as it runs. On a terminal: a tqdm bar counting finished
    episodes (so long episodes and big populations, here or on a cluster, do not sit
    silent for a generation), with the last generation's statistics. Elsewhere (a log
    file, CI): one plain line per generation."""

    def __init__(self, cfg: Config, quiet: bool, on_terminal: bool) -> None:
        e = cfg.evolution
        # With a budget in episodes the generations' count is not known ahead.
        self.generations = "" if e.budget else f"/{e.generations}"
        self.total = (
            e.budget // max(1, len(e.worlds))
            if e.budget
            else e.generations * e.population * e.episodes_per_eval
        )
        self.quiet, self.on_terminal = quiet, on_terminal
        self.unit = FITNESS_UNITS[e.fitness][1]
        self.bar: Any = None

    def __enter__(self) -> EvolveProgress:
        if self.on_terminal and not self.quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="ep", dynamic_ncols=True, leave=True)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()

    def episodes(self, done: int) -> None:
        if self.bar is not None:
            # On resume the first count jumps over the generations already done.
            self.bar.update(done - self.bar.n)

    def generation(self, r: GenerationRecord) -> None:
        if self.quiet:
            return
        done = r.generation + 1
        u = self.unit
        stats = f"mean {r.mean:6.1f} {u}  max {r.max:6.1f} {u}  best {r.best_so_far:6.1f} {u}"
        if self.bar is not None:
            self.bar.set_description(f"generation {done}{self.generations}")
            self.bar.set_postfix_str(stats, refresh=True)
        else:
            line = f"generation {done:>3}{self.generations}  {stats}  {r.wall_seconds:6.1f} s"
            click.echo(line if self.generations else f"{line}  {r.evaluations} episodes")


#: Printed (to stderr) once the first Ctrl-C is seen: a test waits for this line.
STOPPING = "stopping after this generation (Ctrl-C again to stop now)"


def run_interruptibly(work: Callable[[Callable[[], bool]], T]) -> T:
    """Runs ``work(should_stop)`` in a worker thread, so Ctrl-C is seen at once even while
    the core computes with the GIL released. The first Ctrl-C asks ``work`` to stop after
    its current whole generation (it then raises ``Interrupted``); a second one exits
    at once with 130, the last whole checkpoint on disk (files are replaced atomically)."""
    stop = threading.Event()
    outcome: dict[str, Any] = {}

    def target() -> None:
        try:
            outcome["value"] = work(stop.is_set)
        except BaseException as err:  # handed to the main thread below
            outcome["error"] = err

    def on_sigint(signum: int, frame: object) -> None:
        if stop.is_set():
            # At once, but never in the middle of a file: the write in hand finishes first.
            WRITING.acquire()
            click.echo("\nstopped; the last whole generation's checkpoint is kept", err=True)
            os._exit(130)
        stop.set()
        click.echo(f"\n{STOPPING}", err=True)

    worker = threading.Thread(target=target, daemon=True)
    # Kept until the process ends: a second Ctrl-C while the command winds up still exits
    # at once with 130 instead of a traceback.
    signal.signal(signal.SIGINT, on_sigint)
    worker.start()
    while worker.is_alive():
        worker.join(timeout=0.1)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]  # type: ignore[no-any-return]
