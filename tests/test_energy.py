"""Battery endurance from Python: the ``[energy]`` section refuses bad bases and batteries
in one line that names the key (and the CLI writes nothing), an episode's sorties and
charge curve survive a save and a load, and no controller runs dry in any shipped world."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.backend import LocalBackend
from physfield.benchmark.suite import load_world, worlds

BATTERIES = {"energy.capacity": 90.0, "energy.reserve": 10.0, "energy.swap_time": 10.0}


def _with_batteries(cfg: pf.Config, **more: object) -> pf.Config:
    return cfg.with_overrides({**BATTERIES, "energy.bases": [[2.0, 2.0]], **more})


@pytest.mark.parametrize(
    ("more", "message"),
    [
        ({"energy.capacity": -1.0}, r"energy\.capacity: must be in \[0, 10000000\], got -1"),
        ({"energy.bases": []}, r"energy\.bases: name at least one base"),
        ({"energy.bases": [[30.0, 2.0]]}, r"energy\.bases\[0\]\[0\]: must be in \[0\.25, 19\.75\]"),
        (
            {"area.obstacles": [{"kind": "circle", "center": [2.0, 2.5], "radius": 1.0}]},
            r"energy\.bases\[0\]: lies in area\.obstacles\[0\]",
        ),
        ({"energy.capacity": 40.0}, r"energy\.capacity: 40 s cannot reach .* needs at least"),
        ({"comms.mode": "local"}, r"energy\.capacity: batteries need comms\.mode = \"global\""),
        ({"energy.induced": 1.5}, r"energy\.induced: must be in \[0, 1\], got 1\.5"),
    ],
)
def test_bad_batteries_are_refused_naming_their_key(more: dict, message: str) -> None:
    with pytest.raises(pf.ConfigError, match=message):
        _with_batteries(pf.Config(), **more)


def test_batteries_too_small_for_the_map_write_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ep"
    sets = ["energy.capacity=40", "energy.bases=[[2.0, 2.0]]"]
    args = [a for s in sets for a in ("--set", s)] + ["--out", str(out)]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "simulate", *args], capture_output=True, text=True
    )
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: config energy.capacity: 40 s cannot")
    assert not out.exists()


def test_an_episodes_sorties_and_charge_survive_a_save_and_a_load(tmp_path: Path) -> None:
    cfg = _with_batteries(pf.Config(), **{"episode.duration": 200.0})
    ep = pf.simulate(cfg.with_overrides({"controller.kind": "frontier"}), seed=1)
    assert ep.energy["sorties"] > cfg.agents.count and ep.energy["ran_dry"] == 0
    assert ep.energy_curve.shape == (len(ep.times), cfg.agents.count)
    assert ep.energy_curve.min() > 0 and ep.energy_curve.max() == 1.0
    metrics = ep.metrics()
    assert metrics["ran_dry"] == 0 and 0 < metrics["transit_share"] < 1
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    assert back.energy == ep.energy
    np.testing.assert_array_equal(back.energy_curve, ep.energy_curve)
    # Without batteries: one sortie each, no charge, and the battery metrics are NaN.
    free = pf.simulate(pf.Config().with_overrides({"episode.duration": 5.0}), seed=1)
    assert free.energy["sorties"] == free.config.agents.count
    assert free.energy_curve.shape == (0, free.config.agents.count)
    assert np.isnan(free.metrics()["transit_share"])


def _base_and_batteries(cfg: pf.Config, seed: int) -> pf.Config:
    """``cfg`` with a base at the free cell nearest the lower-left corner (on this seed's
    map, with room round it to land: an agent's radius and half a cell) and batteries of
    about twice the farthest flight there and back, a fifth of it in reserve."""
    probe = pf.simulate(cfg.with_overrides({"episode.duration": cfg.episode.control_interval}))
    free = probe.coverable
    cell = cfg.coverage.cell
    k = int(np.ceil((cfg.agents.radius + 0.5 * cell) / cell)) + 1
    clear = np.zeros_like(free)
    inner = (slice(k, -k), slice(k, -k))
    around = range(-k, k + 1)
    shifted = [np.roll(np.roll(free, dx, 0), dy, 1)[inner] for dx in around for dy in around]
    clear[inner] = np.all(shifted, axis=0)
    ix, iy = np.argwhere(clear)[np.argmin(np.argwhere(clear).sum(axis=1))]
    base = [(ix + 0.5) * cell, (iy + 0.5) * cell]
    capacity = 2.0 * (cfg.area.width + cfg.area.height) / cfg.agents.max_speed
    while True:
        batteries = {
            "energy.capacity": capacity,
            "energy.reserve": 0.2 * capacity,
            "energy.swap_time": 0.1 * capacity,
            "energy.bases": [base],
            "episode.duration": 2.5 * capacity,
            "episode.stop": "duration",
        }
        try:
            with_them = cfg.with_overrides(batteries)
            pf.simulate(with_them.with_overrides({"episode.duration": 0.1}), seed=seed)
            return with_them
        except pf.ConfigError as err:
            assert "energy.capacity" in str(err), err
            capacity *= 2.0


def test_no_controller_runs_dry_in_any_shipped_world() -> None:
    """Every shipped benchmark world with global radios (batteries refuse local ones),
    every controller it compares, one seed, batteries of about a third of the run. The
    swarm's 320 agents take 90 s alone: it has its own check (``make endurance``)."""
    jobs, names = [], []
    for world in worlds():
        exp = load_world(world, 2, True, [])
        cfg = next(iter(exp.configs.values()))
        if cfg.comms.mode == "local" or world.name == "swarm":
            continue
        seed = exp.seeds[0]
        with_batteries = _base_and_batteries(cfg, seed)
        for spec in exp.controllers:
            own = with_batteries.with_overrides(
                {"controller.kind": spec.kind, **dict(spec.overrides)}
            )
            jobs.append((own, spec.genome, seed))
            names.append(f"{world.name}: {spec.label}")
    assert len(names) >= 80
    episodes = LocalBackend().simulate_many(jobs)
    by_name = dict(zip(names, episodes, strict=True))
    dry = {n: ep.energy for n, ep in by_name.items() if ep.energy["ran_dry"] > 0}
    assert not dry
    grounded = [n for n, ep in by_name.items() if ep.energy["sorties"] <= ep.config.agents.count]
    assert not grounded, "every team swapped at least once"


def test_the_endurance_experiment_writes_its_tables_and_sortie_figures(tmp_path: Path) -> None:
    """The sar mission cut to 12 minutes on 5-minute batteries (the multirotors keep
    their 25): the table names every controller with its sorties, and no one runs dry."""
    pytest.importorskip("matplotlib")
    from physfield.compare import ControllerSpec
    from physfield.experiments.endurance import run_endurance

    sets = {"episode.duration": 720.0, "energy.capacity": 300.0, "energy.swap_time": 60.0}
    cfg = pf.Config.preset("sar").with_overrides(sets)
    field = ControllerSpec("evolved field", "coverage-field")
    results = run_endurance(cfg, field, 2, tmp_path)
    assert list(results) == ["fixed wing", "multirotor"]
    fixed = results["fixed wing"]
    assert {ep.energy["ran_dry"] for eps in fixed.values() for ep in eps} == {0}
    assert all(ep.energy["sorties"] > 8 for eps in fixed.values() for ep in eps)
    table = (tmp_path / "results.md").read_text()
    assert "sorties" in table and "| frontier |" in table
    for name in ("coverage_fixed_wing", "airborne_fixed_wing", "airborne_multirotor"):
        assert (tmp_path / f"endurance_{name}.png").stat().st_size > 10_000


def test_flying_real_vehicles_on_modelled_batteries_is_refused_before_any_link() -> None:
    sets = ["energy.capacity=90", "energy.bases=[[2.0, 2.0]]"]
    args = [a for s in sets for a in ("--set", s)]
    link = ["--mavlink", "udpin:127.0.0.1:9"]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "fly", *args, *link],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "energy.capacity: batteries are simulated only" in result.stderr
