"""Stability at the extremes, the largest stable dt, and the speed/accuracy tables.

Native engine only, except the marked tests. Each extreme's expected native outcome is "correct"
(within the tolerance of fiberdem.stability, whose measured figures are written beside it) or
"clear error"; the references are exact for the discrete model (see fiberdem.stability). The
extremes and grids are the data of fiberdem/sweeps/stability/ and fiberdem/sweeps/tradeoff/.
"""

import csv
import math

import pytest

from fiberdem import stability, tradeoff
from fiberdem.benchmarks import run_case
from fiberdem.engines import native
from fiberdem.errors import InstabilityError, ParameterError, SceneError

SLOW = {"string-N1000", "chain-N193", "string-1e7-steps"}
STRING = stability.load("taut-string")["stable"]["params"]
CHAIN = stability.load("hanging-chain")["stable"]["params"]


def _expected(spec):
    return "clear error" if spec["ref"] == "error" else "correct"


@pytest.mark.parametrize("variant", ["native", "native-vv"])
@pytest.mark.parametrize("spec", [pytest.param(e, id=e["id"], marks=[pytest.mark.slow] if e["id"] in SLOW else [])
                                  for e in stability.extremes()])
def test_native_extreme_is_correct_or_a_clear_error(spec, variant):
    row = stability.run_extreme(spec, variant)
    assert row["outcome"] == _expected(spec), row
    if row["outcome"] == "correct":
        assert math.isfinite(row["error"]) and abs(row["error"]) <= row["tolerance"], row
    else:  # a clear error names the parameter, its allowed range, and what was received
        assert "is not allowed: expected" in row["message"], row


def test_n2_string_and_chain_are_refused_before_the_run():
    for bench in ("taut-string", "hanging-chain"):
        with pytest.raises(ParameterError) as info:
            run_case(bench, n_particles=2)
        assert info.value.name == "n_particles" and ">= 3" in str(info.value)


def test_two_spheres_touching_at_once_is_a_clear_error_and_a_smaller_overlap_fixes_it():
    # beta = 89.9 deg: the gap d cos(beta) = 1.85e-5 m of the next sphere is within a 1 % overlap
    # (5.3e-5 m), so Eq. 14-15 (one contact point) do not apply; at 0.01 % overlap they do
    with pytest.raises(ParameterError) as info:
        run_case("rigid-impact", angle_deg=89.9, damping_mass="effective", max_overlap=0.01)
    assert info.value.name == "angle_deg" and "max_overlap" in str(info.value)
    c = run_case("rigid-impact", angle_deg=89.9, damping_mass="effective", max_overlap=1e-4, dt_fraction=1e-3)
    # measured 4.4e-5 (omega+); TOL_IMPACT's origin is in fiberdem.stability
    assert max(abs(v) for v in c["rel_error"].values()) < stability.TOLERANCE["eq14-15"]


@pytest.mark.parametrize("integrator", ["symplectic-euler", "velocity-verlet"])
def test_beyond_the_limit_the_native_engine_refuses_or_stops_with_a_stable_dt(integrator):
    from fiberdem.benchmarks import get_benchmark

    b = get_benchmark("taut-string")
    s = b.build(b.resolve({}))
    limit = s.stable_dt()
    with pytest.raises(SceneError, match="dt <="):
        native.run(s, dt=1.01 * limit, steps=10, integrator=integrator)
    with pytest.raises(InstabilityError) as info:
        native.run(s, dt=1.01 * limit, steps=5000, integrator=integrator, check_stability=False)
    assert info.value.dt_stable <= limit


@pytest.mark.parametrize("variant", ["native", "native-vv"])
@pytest.mark.parametrize("benchmark, params", [
    ("taut-string", STRING),
    ("taut-string", {**STRING, "axial_stiffness": 10.0}),   # EA/T0 = 1
    ("taut-string", {**STRING, "axial_stiffness": 1e7}),    # EA/T0 = 1e6
    ("hanging-chain", CHAIN),
])
def test_measured_stable_dt_agrees_with_the_prediction_within_5_percent(benchmark, params, variant):
    # the acceptance is 5 %; measured here: 1.00005 +- 5e-5 for every case (omega_max dt = 2 is
    # the exact limit of both integrators for the linearised chain)
    r = stability.stable_fraction(benchmark, params, variant)
    assert r["lo_stable"] and r["hi_unstable"], r
    assert r["fraction"] == pytest.approx(1.0, abs=0.05)


def test_leapfrog_period_is_the_exact_discrete_time_period():
    # a single linear oscillator, x_{n+1} - 2 x_n + x_{n-1} = -(w dt)^2 x_n, counted directly
    w, dt = 2 * math.pi, 0.05
    x_prev, x = 1.0, math.cos(w * dt)
    crossings = []
    for n in range(1, 4000):
        x_next = 2 * x - x_prev - (w * dt) ** 2 * x
        if x > 0 >= x_next:
            crossings.append((n + x / (x - x_next)) * dt)
        x_prev, x = x, x_next
    measured = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert measured == pytest.approx(stability.leapfrog_period(1.0, dt), rel=1e-6)
    assert math.isnan(stability.leapfrog_period(1.0, 1.01 / math.pi))


def _cells(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_tables_hold_no_nan(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path))
    tradeoff.run(engines=["native"], quick=True, jobs=1)
    tradeoff.cheapest(tradeoff.table(quick=True), quick=True)
    assert stability.run_all(["native", "native-vv"], quick=True, jobs=1)["errors"] == 0
    stability.tables(["native", "native-vv"], quick=True)
    root = tmp_path / "quick" / "tables"
    names = ["tradeoff", "tradeoff_cheapest", "stability", "stable_dt", "stability_map"]
    for name in names:
        rows = _cells(root / f"{name}.csv")
        for row in rows:
            for k, v in row.items():
                assert v.strip().lower() not in ("nan", "inf", "-inf", "none"), (name, k, row)
    trade = _cells(root / "tradeoff.csv")
    assert trade and all(r["status"] == "ok" and math.isfinite(float(r["error"])) and float(r["cpu_s"]) >= 0
                         for r in trade)
    assert all(r["outcome"] in ("correct", "clear error") for r in _cells(root / "stability.csv"))


@pytest.mark.liggghts
def test_liggghts_stable_dt_and_extremes():
    # velocity Verlet in LIGGGHTS: the same limit omega_max dt = 2 (measured: see docs/speed.md)
    # (measured in the study: 1.00005 +- 5e-5, the same as native velocity Verlet)
    r = stability.stable_fraction("taut-string", STRING, "liggghts", lo=0.9, hi=1.1, iterations=5)
    assert r["fraction"] == pytest.approx(1.0, abs=0.05)
    for e in stability.extremes():
        if e["id"] in ("string-N2", "string-N3", "impact-beta0", "impact-beta89.9"):
            row = stability.run_extreme(e, "liggghts")
            assert row["outcome"] in ("correct", "clear error"), row


@pytest.mark.yade
def test_yade_stable_dt():
    # YADE's leapfrog is symplectic Euler: the same limit (measured in the study: 1.003 +- 0.003,
    # the bisection's resolution for YADE)
    r = stability.stable_fraction("taut-string", STRING, "yade", lo=0.9, hi=1.1, iterations=5,
                                  steps=2000)
    assert r["fraction"] == pytest.approx(1.0, abs=0.05)


def test_variants_follow_the_integrators_each_engine_declares():
    from fiberdem.engines import ENGINES, get_engine

    table = stability.variants()
    for name in ENGINES:
        eng = get_engine(name)
        mine = {integ for engine, integ in table.values() if engine == name}
        assert mine == set(eng.supported_integrators), name
        assert table[name] == (name, eng.default_integrator)
    assert table["native-vv"] == ("native", "velocity-verlet")  # the label the tradeoff sweeps use


def test_a_variant_no_stability_file_names_gets_the_whole_grid_and_the_default_bisection():
    # a new engine needs no edit: every point of [stable.grid] and [map.grid], the default bisection
    data = stability.load("taut-string")
    grid = stability.block_points(data["stable"], "newengine")
    assert [p["axial_stiffness"] for p in grid] == data["stable"]["grid"]["axial_stiffness"]
    assert stability.bisect_settings(data["stable"], "newengine") == stability.BISECT
    assert len(stability.block_points(data["map"], "newengine")) == 7 * 6
    assert stability.block_points(data["map"], "newengine", quick=True) == []  # the map is not in QUICK
    # a variant's own table: its subset and its own bisection
    assert [p["axial_stiffness"] for p in stability.block_points(data["stable"], "yade")] == [200.0]
    assert stability.bisect_settings(data["stable"], "yade")["iterations"] == 5
    assert stability.block_points(data["map"], "yade") == []


def test_a_stability_file_with_an_unknown_key_is_refused(tmp_path, monkeypatch):
    from fiberdem import paths
    from fiberdem.errors import UnknownNameError

    (tmp_path / "stability").mkdir()
    text = (paths.SWEEPS / "stability" / "hanging-chain.toml").read_text()
    (tmp_path / "stability" / "hanging-chain.toml").write_text(text.replace("[stable]", "[stable]\ngird = 1", 1))
    monkeypatch.setattr(paths, "SWEEPS", tmp_path)
    with pytest.raises(UnknownNameError, match="gird"):
        stability.load("hanging-chain")


def test_an_external_engine_runs_the_subset_of_the_tradeoff_grid_its_variant_declares():
    full = {tuple(c.point.items()) for c in tradeoff.cases("taut-string", ["native"])}
    sub = [c for c in tradeoff.cases("taut-string", ["yade"])]
    assert {c.point["n_particles"] for c in sub} == {13, 25} and {c.point["dt_fraction"] for c in sub} == {0.01, 0.1, 0.3}
    assert {tuple(c.point.items()) for c in sub} < full
    quick = tradeoff.cases("taut-string", ["yade"], quick=True)
    assert [c.point for c in quick] == [{"n_particles": 13, "dt_fraction": 0.1}]
    assert all(c.spec()["cpu_time"] for c in sub)


@pytest.mark.parametrize("keep", ["", "1"])
def test_a_failed_trial_leaves_no_run_folder_unless_asked(keep, tmp_path, monkeypatch):
    from fiberdem import stability
    from fiberdem.engines.base import Engine
    from fiberdem.errors import EngineError, OutputError
    from fiberdem.scene import Scene

    folders = []
    scene = Scene()
    scene.add_sphere([0.0, 0.0], radius=0.01, mass=0.01)

    class Failing(Engine):  # an engine that loses its atoms beyond the stable dt, as LIGGGHTS and LAMMPS do
        name = "failing"

        def __init__(self, error):
            self.error = error

        def run_checked(self, scene, **kw):
            folder = tmp_path / f"run-{len(folders)}"
            folder.mkdir()
            folders.append(folder)
            exc = EngineError("liggghts", "ERROR: Lost atoms", str(folder)) if self.error is EngineError else \
                OutputError(f"{folder}/dump: truncated")
            if self.error is OutputError:
                exc.run_dir = str(folder)
            raise exc

    monkeypatch.setenv("FIBERDEM_KEEP_RUNS", keep)
    for error in (EngineError, OutputError):
        monkeypatch.setattr(stability, "_engine", lambda name, e=error: Failing(e))
        ok, why = stability.trial("liggghts", "velocity-verlet", scene, 1e-3, 10)
        assert not ok and error.__name__ in why  # the reason stays in the table
    # a deliberately unstable trial's folder went (17 MB of the full study's 44 MB), unless kept on request
    assert [f.exists() for f in folders] == [bool(keep)] * 2
