"""``fiberdem compare`` after a chaotic scene's divergence time: the statistical comparison of each
observable's time average (docs/many-fibers.md, "After the divergence").

The scene (tests/data/fiber-gas.toml) is a conservative gas of short fibers in a box: stationary after
its start, so a time average over one run estimates the same mean in every correct engine. Each engine
against native, and native's perturbed run against native (the control), must be consistent on every
observable at the family-wise 99 % level: with K comparisons, each |z| <= t_(1 - 0.01 / (2K)) at its
degrees of freedom (Bonferroni), so correct engines fail the test in at most 1 % of scenes."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from fiberdem import compare, observables, scenefile
from fiberdem.engines.base import RunResult

ROOT = Path(__file__).resolve().parent.parent
GAS = ROOT / "tests" / "data" / "fiber-gas.toml"


def test_a_scene_that_does_not_diverge_has_no_statistics():
    sf = scenefile.load(ROOT / "examples" / "two-spheres.toml", [])
    rows = compare.compare(sf, ["native"], tolerance=1e-9)
    assert not rows[0]["chaotic"] and "statistics" not in rows[0]
    assert "after the divergence" not in compare.format_table(sf, rows)


def test_too_few_records_after_the_divergence_are_named():
    s = scenefile.load(ROOT / "examples" / "two-spheres.toml", []).scene
    t = np.linspace(0.0, 1.0, 11)
    x = np.repeat(s.spheres.position[None], 11, 0)
    res = RunResult("native", "-", "symplectic-euler", 0.1, 10, t, x, np.zeros_like(x), np.zeros(x.shape[:2]))
    out = compare.after_divergence(s, res, res, t_div=0.75)
    assert out["observables"] == {} and "3 records after the divergence time" in out["note"]


@pytest.mark.lammps
def test_fiber_gas_after_divergence_is_consistent_in_native_and_lammps():
    sf = scenefile.load(GAS, [])
    rows = compare.compare(sf, ["native", "lammps"], conventions="engine")
    native, lammps = rows
    assert lammps["status"] == "ok", lammps["reason"]
    t_end = sf.plan()["steps"] * sf.plan()["dt"]
    assert native["chaotic"] and 0 < native["divergence_time"] < t_end / 2
    made = native["statistics"]["comparisons"]
    assert made == 2 * len(observables.SERIES)
    for r in rows:
        st = r["statistics"]
        assert st["from_time"] == r["divergence_time"] and st["level"] == compare.LEVEL
        assert set(st["observables"]) == set(observables.SERIES)
        for q, o in st["observables"].items():
            assert o["start_time"] >= st["from_time"] and o["native"]["start_time"] >= st["from_time"]
            assert o["n_effective"] > 5, (r["engine"], q, o)  # the window holds several correlation times
            bound = stats.t.ppf(1 - 0.01 / (2 * made), o["df"])
            assert abs(o["z"]) <= bound, (r["engine"], q, o["z"], bound)
            assert o["consistent"] == (abs(o["z"]) <= stats.t.ppf(0.5 + compare.LEVEL / 2, o["df"]))
            assert o["control_consistent"] == native["statistics"]["observables"][q]["consistent"]
    # the native row's mean is its perturbed run's, its difference against the native reference
    o = native["statistics"]["observables"]["kinetic_energy"]
    assert o["difference"] == pytest.approx(o["mean"] - o["native"]["mean"], rel=1e-12)


def test_statistics_are_printed_and_the_exit_code_is_the_trajectories():
    # native only: the control row; the printed table names the comparisons made
    cmd = [sys.executable, "-m", "fiberdem.cli", "compare", str(GAS), "--engines", "native", "--set",
           "run.duration=0.4"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "after the divergence time" in out.stdout and f"{len(observables.SERIES)} comparisons" in out.stdout
    for q in observables.SERIES:
        assert f"{q} (" in out.stdout
