"""One recorded episode: NumPy arrays, and a lossless ``.npz`` file format."""

from __future__ import annotations

import json
import math
import os
import tempfile
import threading
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import TypeAdapter

from physfield import _core
from physfield.config import Config, Obstacle

__all__ = [
    "DETECTION_METRICS",
    "NO_COMMS",
    "WRITING",
    "Episode",
    "atomic_write",
    "coverage_curves",
    "found_curves",
    "parse_obstacles",
]

#: An episode's battery metrics (``Episode.energy_metrics``).
ENERGY_METRICS = ("sorties", "ran_dry", "transit_share")

#: An episode's target metrics (``Episode.detection_metrics``).
DETECTION_METRICS = ("found_fraction", "time_to_first", "time_to_all", "detection_mean")

_ARRAYS = (
    "times",
    "coverage_curve",
    "trajectory",
    "field_times",
    "field_weights",
    "generators",
    "visits",
    "coverable",
)


#: What ``Episode.from_core`` takes from the core's record as it is, besides the arrays.
_FROM_RECORD = (
    *_ARRAYS,
    "coverage_m2",
    "coverage_fraction",
    "distance_flown",
    "idleness_mean",
    "idleness_worst",
    "detection_times",
    "detection_cost",
    "ended_at",
    "idleness_curve",
    "known_curve",
    "known_fraction",
    "failure_times",
)
#: Batteries (docs/uavs.md#endurance): what ``Episode.energy`` holds (sorties, agents run
#: dry, agent-seconds to and from the bases, on the ground and in the air).
ENERGY_STATS = ("sorties", "ran_dry", "to_base_s", "from_base_s", "ground_s", "airborne_s")
_CONTACTS = ("agent_wall", "agent_obstacle", "agent_agent", "agent_moving")
#: Arrays files from before targets and sensed maps lack: empty when read from one.
_LATER_ARRAYS = ("detection_times", "idleness_curve", "known_curve")
_CONTROLLER_STATS = ("reversals", "pheromones", "replans")

#: Held while ``atomic_write`` writes: an immediate exit (a second Ctrl-C) takes it first,
#: so it waits for the file in hand and leaves no temporary file behind.
WRITING = threading.Lock()


def atomic_write(path: Path, write: Any) -> None:
    """Calls ``write(file)`` on a temporary file beside ``path``, then renames it into
    place, so a failed run never leaves a half-written file or clobbers a good one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with WRITING:
        _write_then_rename(path, write)


def new_file_mode() -> int:
    """The mode ``open()`` gives a new file: 0o666 less the process's umask (``mkstemp``
    makes 0o600, which would hide results from a collaborator in the same group)."""
    mask = os.umask(0o077)  # read it the only portable way: set, then restore
    os.umask(mask)
    return 0o666 & ~mask


def _write_then_rename(path: Path, write: Any) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, new_file_mode())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


_OBSTACLES: TypeAdapter[tuple[Obstacle, ...]] = TypeAdapter(tuple[Obstacle, ...])


def parse_obstacles(text: str) -> tuple[Obstacle, ...]:
    """An episode's map as the core writes it (JSON), as config obstacles."""
    return _OBSTACLES.validate_json(text)


def coverage_curves(
    episodes: list[Episode], curve: str = "coverage_curve"
) -> tuple[np.ndarray, np.ndarray]:
    """The sample times of the longest of ``episodes`` and every episode's ``curve`` (a
    per-sample array: ``coverage_curve``, ``idleness_curve``) on them (episodes × samples):
    one that ended sooner (every target found) holds its last value from its end on."""
    longest = max(episodes, key=lambda e: len(e.times))
    n = len(longest.times)
    values = [getattr(e, curve) for e in episodes]
    return longest.times, np.array([np.pad(v, (0, n - len(v)), "edge") for v in values])


def found_curves(episodes: list[Episode]) -> tuple[np.ndarray, np.ndarray]:
    """The sample times of the longest of ``episodes`` and, per episode, the fraction of
    its targets found by each (episodes × samples)."""
    times = max(episodes, key=lambda e: len(e.times)).times
    return times, np.array([e.found_by(times) / len(e.detection_times) for e in episodes])


#: An episode's comms figures under global comms (and in files from before local comms).
NO_COMMS: dict[str, float] = {
    "messages": 0,
    "message_bytes": 0,
    "messages_delivered": 0,
    "belief_staleness": 0.0,
    "belief_known": 1.0,
    "stale_redundant_m2": 0.0,
}


@dataclass(frozen=True, eq=False)
class Episode:
    """The outcome and recording of one episode (the Python API (docs/api.md)).

    ``times``, ``coverage_curve`` and ``trajectory`` are sampled every control interval.
    ``field_weights`` row 0 is the initial random field; each further row is one policy
    update (the first at t = 0), at ``field_times``. ``visits`` counts, per cell, how
    often a cell entered an agent's sensor footprint.
    """

    config: Config
    seed: int
    genome: np.ndarray | None
    coverage_m2: float
    coverage_fraction: float
    times: np.ndarray
    coverage_curve: np.ndarray
    trajectory: np.ndarray
    field_times: np.ndarray
    field_weights: np.ndarray
    generators: np.ndarray
    visits: np.ndarray
    coverable: np.ndarray
    contacts: dict[str, int]
    distance_flown: float
    # Idleness (the time a coverable cell has gone unsensed), sampled every second: its
    # mean over cells and samples, and the worst any cell reached, s (NaN in older files).
    idleness_mean: float = float("nan")
    idleness_worst: float = float("nan")
    # Targets (docs/targets.md): when each was found, seconds (NaN: never; empty without
    # targets); the mean time to detection with a never-found target counting the end plus
    # ``targets.miss_penalty``; and when the episode ended (sooner than its duration with
    # ``episode.stop = "all_found"``), seconds.
    detection_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # Mean idleness at each sample time, seconds (empty in older files).
    idleness_curve: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # With sensed obstacles (docs/maps.md#unknown-maps), the fraction of the map the team
    # knows at each sample and at the end (1 with known obstacles; empty in older files).
    known_curve: np.ndarray = field(default_factory=lambda: np.zeros(0))
    known_fraction: float = 1.0
    detection_cost: float = 0.0
    ended_at: float = float("nan")
    controller_stats: dict[str, int] = field(default_factory=dict)
    wall_seconds: float = field(default=float("nan"))
    # When each agent failed, seconds (NaN: it worked to the end); the trajectory is NaN
    # for a failed agent from then on.
    failure_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # The episode's map: every obstacle, the config's fixed ones first, then those drawn
    # for this seed (``area.random_obstacles``). ``coverable`` is its grid.
    obstacles: tuple[Obstacle, ...] = ()
    # Local comms (docs/comms.md; all zero with global comms): ``messages`` broadcast,
    # ``message_bytes``, ``messages_delivered``, ``belief_staleness`` (s), ``belief_known``
    # (fraction) and ``stale_redundant_m2``.
    comms: dict[str, float] = field(default_factory=lambda: dict(NO_COMMS))
    # Batteries (docs/uavs.md#endurance; empty in older files): ``ENERGY_STATS``, and each
    # battery's charge as a share of a full one at each sample (T, agents; no rows without
    # ``[energy]``).
    energy: dict[str, float] = field(default_factory=dict)
    energy_curve: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def working(self, t: float) -> int:
        """How many agents still work at time ``t``."""
        failed = np.nan_to_num(self.failure_times, nan=np.inf) <= t
        return int(self.config.agents.count - failed.sum())

    @property
    def collisions(self) -> int:
        """Contact starts of all kinds (agent–wall, agent–obstacle, agent–agent)."""
        return sum(self.contacts.values())

    @property
    def moving_contacts_per_agent_minute(self) -> float:
        """Contacts with moving obstacles per agent-minute (NaN without any)."""
        if not self.config.area.moving_obstacles:
            return float("nan")
        return self.contacts.get("agent_moving", 0) / self.agent_minutes

    @property
    def obstacle_contacts_per_agent_minute(self) -> float:
        """Contacts with walls and fixed obstacles per agent-minute."""
        return (self.contacts["agent_wall"] + self.contacts["agent_obstacle"]) / self.agent_minutes

    @property
    def agent_minutes(self) -> float:
        """The team's flying time: agents × the episode's length, minutes."""
        return self.config.agents.count * self.ended_at_or_duration / 60.0

    @property
    def ended_at_or_duration(self) -> float:
        """When the episode ended, seconds (its duration in files from before targets)."""
        return self.ended_at if math.isfinite(self.ended_at) else self.config.episode.duration

    @property
    def coverable_m2(self) -> float:
        return float(self.coverable.sum()) * self.config.coverage.cell**2

    def time_to(self, fraction: float) -> float:
        """First sample time at which ``fraction`` of the coverable area is covered (NaN if
        never)."""
        reached = np.nonzero(self.coverage_curve >= fraction * self.coverable_m2 - 1e-9)[0]
        return float(self.times[reached[0]]) if len(reached) else float("nan")

    @property
    def time_to_99(self) -> float:
        """The time to 99% of the coverable area, seconds; an episode that never gets
        there counts as twice its duration (a measure that ranks full coverage by speed)."""
        t = self.time_to(0.99)
        return t if math.isfinite(t) else 2.0 * self.config.episode.duration

    def targets_found(self, t: float) -> int:
        """How many targets have been found by time ``t``."""
        return int(self.found_by(np.array([t]))[0])

    def found_by(self, times: np.ndarray) -> np.ndarray:
        """How many targets have been found by each of ``times``."""
        found = np.nan_to_num(self.detection_times, nan=np.inf)
        return (found[None, :] <= np.asarray(times)[:, None]).sum(axis=1)

    def detection_metrics(self) -> dict[str, float]:
        """Targets found (fraction), the time to the first and to the last detection, and
        the mean time to detection, seconds. A target never found counts as found at the
        episode's end plus ``targets.miss_penalty`` in the last two, so every mean is
        defined; NaN for all four without targets."""
        times = self.detection_times
        if len(times) == 0:
            return dict.fromkeys(DETECTION_METRICS, float("nan"))
        end = self.ended_at_or_duration
        censored = np.where(np.isnan(times), end + self.config.targets.miss_penalty, times)
        return {
            "found_fraction": float(np.mean(~np.isnan(times))),
            "time_to_first": float(censored.min()),
            "time_to_all": float(censored.max()),
            "detection_mean": float(censored.mean()),
        }

    @property
    def redundancy(self) -> float:
        """Visits per covered cell: 1 means no cell was entered twice."""
        covered = int((self.visits > 0).sum())
        return float(self.visits.sum()) / covered if covered else float("nan")

    def metrics(self) -> dict[str, float]:
        """The comparison metrics of one episode."""
        return {
            "coverage_m2": self.coverage_m2,
            "coverage_fraction": self.coverage_fraction,
            "time_to_50": self.time_to(0.5),
            "time_to_90": self.time_to(0.9),
            "time_to_99": self.time_to_99,
            "redundancy": self.redundancy,
            "contacts": float(self.collisions),
            "moving_contacts": self.moving_contacts_per_agent_minute,
            "known_fraction": self.known_fraction,
            "obstacle_contacts": self.obstacle_contacts_per_agent_minute,
            "replans": float(self.controller_stats.get("replans", 0)),
            "distance_flown": self.distance_flown,
            "idleness_mean": self.idleness_mean,
            "idleness_worst": self.idleness_worst,
            "messages": float(self.comms["messages"]),
            "message_bytes": float(self.comms["message_bytes"]),
            "belief_staleness": float(self.comms["belief_staleness"]),
            "stale_redundant_m2": float(self.comms["stale_redundant_m2"]),
            **self.detection_metrics(),
            **self.energy_metrics(),
        }

    def energy_metrics(self) -> dict[str, float]:
        """Sorties, agents run dry and the transit share (the time flying to and from the
        bases over the time in the air); NaN for all three without ``[energy]``."""
        if not self.config.energy.capacity > 0 or not self.energy:
            return dict.fromkeys(ENERGY_METRICS, float("nan"))
        e = self.energy
        airborne = e["airborne_s"]
        transit = (e["to_base_s"] + e["from_base_s"]) / airborne if airborne else float("nan")
        return {
            "sorties": float(e["sorties"]),
            "ran_dry": float(e["ran_dry"]),
            "transit_share": transit,
        }

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.config.episode.duration / self.wall_seconds

    @classmethod
    def from_core(
        cls,
        record: _core.EpisodeRecord,
        config: Config,
        genome: np.ndarray | None,
        seed: int,
        wall_seconds: float,
    ) -> Episode:
        """The ``Episode`` of the core's record of one ``simulate``."""
        r = record
        return cls(
            config=config,
            seed=seed,
            genome=genome,
            contacts={name: getattr(r, name) for name in _CONTACTS},
            controller_stats={name: getattr(r, name) for name in _CONTROLLER_STATS},
            comms=(
                {name: getattr(r, name) for name in NO_COMMS}
                if config.comms.mode == "local"
                else dict(NO_COMMS)
            ),
            wall_seconds=wall_seconds,
            obstacles=parse_obstacles(r.obstacles),
            energy={name: getattr(r, name) for name in ENERGY_STATS},
            energy_curve=r.energy_curve,
            **{name: getattr(r, name) for name in _FROM_RECORD},
        )

    def save(self, path: str | Path) -> Path:
        """Writes every array, the config and the scalars to one ``.npz``, atomically."""
        path = Path(path)
        meta = {
            "seed": self.seed,
            "coverage_m2": self.coverage_m2,
            "coverage_fraction": self.coverage_fraction,
            "contacts": self.contacts,
            "controller_stats": self.controller_stats,
            "distance_flown": self.distance_flown,
            "idleness_mean": self.idleness_mean,
            "idleness_worst": self.idleness_worst,
            "detection_cost": self.detection_cost,
            "known_fraction": self.known_fraction,
            "ended_at": self.ended_at,
            "wall_seconds": self.wall_seconds,
            "comms": self.comms,
            "energy": self.energy,
            "obstacles": _OBSTACLES.dump_python(self.obstacles, mode="json"),
        }
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        if self.genome is not None:
            arrays["genome"] = self.genome
        arrays["failure_times"] = self.failure_times
        arrays["energy_curve"] = self.energy_curve
        arrays |= {name: getattr(self, name) for name in _LATER_ARRAYS}
        arrays["config_toml"] = np.array(self.config.to_toml())
        arrays["meta_json"] = np.array(json.dumps(meta))
        atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Episode:
        """Reads a file written by ``save`` (or the ``episode.npz`` in a directory that
        ``physfield simulate --out`` wrote); any fault raises ``FileFormatError``."""
        from physfield.errors import ConfigError
        from physfield.files import FileFormatError, read_npz

        path = Path(path)
        if path.is_dir():
            path = path / "episode.npz"
        what = "episode file"
        dtypes = {name: "f" for name in _ARRAYS if name not in ("visits", "coverable")}
        dtypes |= {"visits": "i", "coverable": "b", "config_toml": "U", "meta_json": "U"}
        dtypes |= dict.fromkeys(_LATER_ARRAYS, "f")
        dtypes["energy_curve"] = "f"
        data = read_npz(path, what, [*_ARRAYS, "config_toml", "meta_json"], dtypes)
        try:
            meta = json.loads(str(data["meta_json"]))
            config = Config.from_dict(tomllib.loads(str(data["config_toml"])))
            keys = {"seed", "coverage_m2", "coverage_fraction", "contacts", "distance_flown"}
            if not isinstance(meta, dict) or not keys <= set(meta):
                raise ValueError("its meta_json lacks the episode's scalars")
            meta.setdefault("comms", dict(NO_COMMS))
            if not isinstance(meta["comms"], dict) or set(meta["comms"]) != set(NO_COMMS):
                raise ValueError("its meta_json comms figures are malformed")
            failures = data.get("failure_times", np.full(config.agents.count, np.nan))
            meta.setdefault("energy", {})
            energy = meta["energy"]
            if not isinstance(energy, dict) or not set(energy) <= set(ENERGY_STATS):
                raise ValueError("its meta_json energy figures are malformed")
            charge = data.get("energy_curve", np.zeros((0, config.agents.count)))
            later = {
                name: np.asarray(data.get(name, np.zeros(0)), dtype=np.float64)
                for name in _LATER_ARRAYS
            }
            # Files from before maps were drawn per episode hold the config's obstacles.
            meta["obstacles"] = _OBSTACLES.validate_python(
                meta.get("obstacles", _OBSTACLES.dump_python(config.area.obstacles))
            )
            episode = cls(
                config=config,
                genome=data.get("genome"),
                failure_times=np.asarray(failures, dtype=np.float64),
                energy_curve=np.asarray(charge, dtype=np.float64),
                **later,
                **{name: data[name] for name in _ARRAYS},
                **meta,
            )
            agents, cells = config.agents.count, episode.visits.shape
            if episode.trajectory.ndim != 3 or episode.trajectory.shape[1:] != (agents, 2):
                raise ValueError(f"its trajectory does not have shape (T, {agents}, 2)")
            if episode.coverable.shape != cells or len(episode.times) != len(episode.trajectory):
                raise ValueError("its arrays disagree in shape")
        except ConfigError as err:
            raise FileFormatError(f"{what} {path}: {err}") from None
        except (ValueError, TypeError, tomllib.TOMLDecodeError) as err:
            raise FileFormatError(f"{what} {path}: {err}") from None
        return episode
