"""The bending benchmarks in the study: their sweep, trade-off and stability files, the engines
each variant runs in, and their claims on a QUICK=1 run in the native engine, both formulations
(about 12 s in all).

Bounds: the acceptance figures of fiberdem.benchmarks._bending_claims (0.1 % against the continuum
and 1e-5 against the exact discrete model for N >= 49; the elastica within 0.1 % at P L^2/EI = 1-10).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import analytic, bench, stability, tradeoff
from fiberdem.benchmarks import _bending_claims as BC
from fiberdem.benchmarks import get_benchmark
from fiberdem.engines import get_engine
from fiberdem.study import claims, figures, runner, sweeps, tables

BENDING = ("stiff-string", "cantilever-modes", "cantilever-static")


def test_sweeps_have_the_grids_per_mode_load_and_formulation():
    stiff = sweeps.load("stiff-string")
    assert stiff.grid["mode"] == [1, 2, 3, 4, 5]
    assert stiff.grid["n_particles"] == [13, 25, 49, 97, 193]
    b = [math.pi**2 * ei / 10.0 for ei in stiff.grid["bending_stiffness"]]  # T0 = 10 N, L = 1 m
    assert min(b) == pytest.approx(1e-4, rel=0.02) and max(b) == pytest.approx(1.0, rel=0.02)
    assert sweeps.load("cantilever-modes").grid["mode"] == [1, 2, 3]
    static = sweeps.load("cantilever-static")
    p = get_benchmark("cantilever-static").resolve({})
    loads = [P * p["length"] ** 2 / p["bending_stiffness"] for P in static.grid["tip_load"]]
    assert loads == pytest.approx([0.1, 1.0, 2.0, 5.0, 10.0])
    for name in BENDING:
        sw = sweeps.load(name)
        assert sw.figure["x"] == "n_particles"
        models = {v.overrides.get("bending_model", "angle") for v in sw.variants.values()}
        assert models == {"angle", "beam"}, name
        quick = sw.cases(quick=True)  # resolved (each case checked by the benchmark)
        assert 0 < len(quick) < len(sw.variants) * sweeps.grid_size(sw.grid) / 4


@pytest.mark.parametrize("name", BENDING)
def test_every_variant_runs_in_an_engine_that_represents_its_scenes(name):
    """No variant is refused: each engine runs the formulation its variant asks for (LIGGGHTS none,
    YADE the beam only), checked on the first and the last case of each variant, before any run."""
    sw = sweeps.load(name)
    b = get_benchmark(sw.benchmark)
    assert "liggghts" not in {v.engine for v in sw.variants.values()}
    for label, var in sw.variants.items():
        points = [pt for pt in sweeps.grid_points(sw.grid) if var.runs(pt)]
        eng = get_engine(var.engine)
        for pt in (points[0], points[-1]):
            p = b.resolve({**sw.params, **pt, **var.overrides}, engine=eng)
            assert eng.unsupported(b.build(p), p["integrator"]) is None, (label, pt)


def test_trade_off_and_stability_files_load():
    for name in BENDING:
        assert name in tradeoff.benchmarks() and name in stability.stability_names()
        assert len(tradeoff.cases(name, quick=True)) < len(tradeoff.cases(name))
        f = stability.load(name)
        assert f["stable"] is not None and f["extremes"]
    ids = {e["id"] for e in stability.extremes()}
    assert {"stiff-EI1e-6", "stiff-EI1e2"} <= ids  # EI/(T0 L^2) = 1e-6 and 1e2
    points = stability.block_points(stability.load("stiff-string")["stable"], "native")
    ratios = sorted({pt["bending_stiffness"] / 10.0 for pt in points})  # EI/(T0 L^2), T0 = 10 N, L = 1 m
    assert ratios[0] == pytest.approx(1e-6) and ratios[-1] == pytest.approx(1e2)


def test_bench_times_a_bending_string_at_1000_and_10000_in_each_formulation():
    specs = [s for s in bench.scenes() if s.benchmark == "stiff-string"]
    assert {(s.overrides.get("bending_model", "angle"), s.n) for s in specs} == {
        (m, n) for m in ("angle", "beam") for n in (1000, 10_000)}


def test_the_dispersion_formula_is_the_discrete_model_s_error_from_n_49_on():
    # exact discrete vs Fletcher, every mode and B of the sweep: measured within 0.37 % of the
    # formula at N >= 49 (the claim allows DISPERSION_REL = 0.5 %), 5.5 % at N = 13
    p = get_benchmark("stiff-string").resolve({})
    args = (p["length"], p["linear_density"], p["tension"])
    worst = 0.0
    for ei in sweeps.load("stiff-string").grid["bending_stiffness"]:
        b = math.pi**2 * ei / (p["tension"] * p["length"] ** 2)
        for n in (49, 97, 193):
            for mode in range(1, 6):
                fe = (analytic.stiff_string_period(*args, ei, mode)
                      / analytic.stiff_beaded_string_period(n, *args, ei, mode) - 1)
                worst = max(worst, abs(fe / BC.dispersion(n, mode, b) - 1))
    assert worst < BC.DISPERSION_REL
    assert BC.dispersion(49, 5, 0.0) == pytest.approx(-(5 * np.pi / 48) ** 2 / 24)  # the taut string's


@pytest.fixture(scope="module")
def quick_tables(tmp_path_factory):
    root = tmp_path_factory.mktemp("bending-study")
    mp = pytest.MonkeyPatch()
    mp.setenv("FIBERDEM_RESULTS", str(root))
    try:
        for name in BENDING:
            # one variant per formulation (the others are the integrator's twins of the external rows)
            summary = runner.run_sweep(name, variants=["native", "native-beam"], quick=True)
            assert summary["failed"] == 0 and summary["errors"] == 0
            tables.build(name, quick=True)
            tables.build(f"analytic-{name}", quick=True)
        yield {name: tables.read(name, quick=True) for name in BENDING}
        t = figures.Tables(quick=True)
        for fig in ("bending-stiff-string", "bending-cantilever-modes", "bending-cantilever-static",
                    "cantilever-elastica"):
            assert figures.draw(fig, quick=True, tables=t).stat().st_size > 10_000
    finally:
        mp.undo()


@pytest.mark.parametrize("name", BENDING)
def test_claims_hold_on_a_quick_native_run(quick_tables, name):
    df = quick_tables[name]
    assert (df["status"] == "ok").all()
    c = claims.check(name, df)
    assert len(c) and c["measured"].str.len().gt(0).all()
    assert not (c["holds"] == False).any(), c[c["holds"] == False][["variant", "claim", "measured"]]  # noqa: E712
    # the acceptance figures are decided in the angle formulation, whose quick grid reaches N = 49
    decided = c[(c["variant"] == "native") & c["condition"].str.contains("N >= 49")]
    assert len(decided) and (decided["holds"] == True).all(), decided  # noqa: E712
