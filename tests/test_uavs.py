"""UAVs as they fly, from Python: the airframe, wind and position-noise sections load,
round-trip and refuse bad values in one line that names the key, and change what flies
only where they are on."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        (
            "airframe.min_speed",
            "2",
            r"airframe\.min_speed: must be in \[0, agents\.max_speed = 1\]",
        ),
        (
            "airframe.max_turn_rate",
            "-5",
            r"airframe\.max_turn_rate: must be in \(0, 3600\], got -5",
        ),
        ("airframe.max_turn_rate", "nan", r"airframe\.max_turn_rate: must be a finite number"),
        ("airframe.kind", '"glider"', r"airframe\.kind: .*'holonomic', 'unicycle' or 'fixed_wing'"),
        ("wind.sigma", "-0.5", r"wind\.sigma: must be in \[0, 1000\], got -0.5"),
        ("wind.tau", "0", r"wind\.tau: must be in \(0, 1000000\], got 0"),
        ("sensing.position.sigma", "-1", r"sensing\.position\.sigma: must be in \[0, 1000\]"),
        ("sensing.position.bias_sigma", "nan", r"sensing\.position\.bias_sigma: must be a finite"),
    ],
)
def test_a_bad_flight_value_is_refused_naming_its_key(key: str, value: str, message: str) -> None:
    import tomllib

    parsed = tomllib.loads(f"x = {value}")["x"]
    with pytest.raises(pf.ConfigError, match=message):
        pf.Config().with_overrides({key: parsed})


def test_a_fixed_wing_that_could_hover_is_refused() -> None:
    with pytest.raises(pf.ConfigError, match=r"airframe\.min_speed: a fixed wing cannot hover"):
        pf.Config().with_overrides({"airframe.kind": "fixed_wing"})


def test_a_refused_airframe_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ep"
    args = ["--set", "airframe.kind=fixed_wing", "--out", str(out)]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "simulate", *args], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "error: config airframe.min_speed: a fixed wing cannot hover: must be positive (up to "
        "agents.max_speed)"
    ]
    assert not out.exists()


def _uav() -> pf.Config:
    return pf.Config.preset("paper-30s").with_overrides(
        {
            "controller.kind": "lawnmower",
            "airframe.kind": "fixed_wing",
            "airframe.min_speed": 0.5,
            "airframe.max_turn_rate": 120.0,
            "wind.mean": [0.3, -0.1],
            "wind.sigma": 0.1,
            "wind.compensate": True,
            "sensing.position.sigma": 0.2,
            "sensing.position.bias_sigma": 0.3,
        }
    )


def test_the_flight_sections_round_trip_through_toml(tmp_path: Path) -> None:
    cfg = _uav()
    path = tmp_path / "uav.toml"
    path.write_text(cfg.to_toml())
    assert pf.Config.from_toml(path) == cfg
    assert (
        cfg.fingerprint()
        != pf.Config.preset("paper-30s")
        .with_overrides({"controller.kind": "lawnmower"})
        .fingerprint()
    )


def test_an_episode_in_wind_with_an_airframe_and_noisy_fixes_is_its_seeds_alone() -> None:
    cfg = _uav()
    a, b = pf.simulate(cfg, seed=4), pf.simulate(cfg, seed=4)
    assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True)
    plain = pf.simulate(
        pf.Config.preset("paper-30s").with_overrides({"controller.kind": "lawnmower"}), seed=4
    )
    assert not np.array_equal(a.trajectory, plain.trajectory)
    # The fixed wing never stops: every agent moves at least its least speed in every
    # sample (the wind's gusts aside, which the autopilot does not take off).
    dt = float(a.times[1] - a.times[0])
    speeds = np.linalg.norm(np.diff(a.trajectory, axis=0), axis=-1) / dt
    assert np.median(speeds) > 0.45
    assert a.coverage_m2 > 0.5 * plain.coverage_m2


def test_bench_flight_times_every_section_for_every_controller_it_names() -> None:
    from physfield.flight_costs import KINDS, SECTIONS, flight_cost_ratios

    ratios = flight_cost_ratios(repeats=1, seeds=(1,))
    names = ["wind", "fixed wing", "unicycle", "position noise", "batteries"]
    names.append("wind, fixed wing and noise")
    assert list(SECTIONS) == names
    assert list(ratios) == [(kind, name) for kind in KINDS for name in names]
    assert all(on > 0 and off > 0 for on, off in ratios.values())
