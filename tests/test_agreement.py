"""The study's cross-engine agreement stated on the scale of the motion each observable measures
(:meth:`fiberdem.benchmarks.Benchmark.motion_scale`, :func:`fiberdem.study.tables.agreement_rows`), and
the reports naming their tables relative to the results folder. Fast: no engine runs."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from fiberdem import paths
from fiberdem.benchmarks import get_benchmark
from fiberdem.study import present as P
from fiberdem.study import tables


def _run_end(bench, p):
    scene = bench.build(p)
    plan = bench.plan(scene, p)
    return plan["steps"] * plan["dt"]


def test_a_rolling_spheres_slip_is_compared_on_the_distance_it_travels():
    bench = get_benchmark("incline")
    p = bench.resolve({"body": "sphere", "angle_deg": 10.0}, engine="native")
    scale, what = bench.motion_scale("slip", p, bench.references(p)[0]["slip"])
    # exact: rolling without slipping at 5/7 g sin a (tan a <= 7 mu / 2), from rest
    a = 5.0 / 7.0 * p["gravity"] * math.sin(math.radians(10.0))
    assert scale == pytest.approx(0.5 * a * _run_end(bench, p) ** 2, rel=1e-12)
    assert "distance travelled" in what


def test_a_sticking_fibers_slip_is_compared_on_its_span():
    bench = get_benchmark("incline")
    p = bench.resolve({"body": "fiber", "angle_deg": 20.0}, engine="native")  # tan 20 deg < mu = 0.5: sticks
    creep = bench.references(p)[0]["slip"]
    scale, what = bench.motion_scale("slip", p, creep)
    assert scale == pytest.approx((p["n_particles"] - 1) * p["diameter"], rel=1e-15)
    assert creep < scale / 100 and "span" in what


@pytest.mark.parametrize("angle", [0.0, 40.0])
def test_the_rigid_impacts_errors_are_its_differences_over_the_motion_scale(angle):
    bench = get_benchmark("rigid-impact")
    p = bench.resolve({"angle_deg": angle, "damping_mass": "effective"}, engine="native")
    ref = bench.references(p)[0]
    measured = {q: v + 1e-3 for q, v in ref.items()}
    err = bench.rel_error(measured, ref, p)
    L = (p["n_particles"] - 1) * p["diameter"]
    v0 = abs(p["velocity"])
    # the scales of rel_error: V+ on |V-|; omega+ on |omega+| of Eq. 15, or 2 |V-| / L where it vanishes
    w_scale = abs(ref["angular_velocity_after"]) if angle else v0 / (L / 2)
    assert err["velocity_after"] == pytest.approx(1e-3 / v0, rel=1e-9)
    assert err["angular_velocity_after"] == pytest.approx(1e-3 / w_scale, rel=1e-9)


def _sweep_rows(bench, p, rows):
    """Rows of a sweep table of ``bench`` at the resolved parameters ``p``: (variant, engine, measured)."""
    ref = bench.references(p)[0]["slip"]
    out = []
    for variant, engine, measured in rows:
        row = {c: None for c in tables.columns(bench.name)}
        row.update({tables.param_column(k): v for k, v in p.items() if k != "integrator"})
        row.update(sweep=bench.name, variant=variant, case_id=f"angle_deg-10__{variant}", benchmark=bench.name,
                   engine=engine, integrator=p["integrator"], status="ok", quantity="slip", measured=measured,
                   reference=ref, rel_error=(measured - ref) / ref)
        out.append(row)
    return pd.DataFrame(out)


def test_the_headline_states_a_slip_difference_on_the_travelled_distance_not_on_the_creep():
    bench = get_benchmark("incline")
    p = bench.resolve({"body": "sphere", "angle_deg": 10.0, "integrator": "velocity-verlet"}, engine="native")
    # the full study's slips at 10 deg (m): LIGGGHTS' sphere rolls about r - delta/2, native's about r
    native, liggghts = 4.74e-6, 1.26e-3
    ag = tables.agreement_rows(_sweep_rows(bench, p, [("native-vv", "native", native),
                                                      ("liggghts", "liggghts", liggghts)]))
    assert len(ag) == 1
    travelled = 0.5 * 5.0 / 7.0 * p["gravity"] * math.sin(math.radians(10.0)) * _run_end(bench, p) ** 2
    r = ag.iloc[0]
    assert r["abs_difference"] == pytest.approx(liggghts - native, rel=1e-12)
    assert r["scaled_difference"] == pytest.approx((liggghts - native) / travelled, rel=1e-12)
    # the difference of the two relative errors is hundreds of times the creep, not a fact about the motion
    assert abs(r["difference"]) > 100
    sentence = P.agreement_sentence(ag)
    assert f"{P.sig((liggghts - native) / travelled, 2)} of the distance travelled" in sentence
    assert P.sig(abs(r["difference"]), 2) not in sentence


def test_reports_name_tables_relative_to_the_results_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(paths.RESULTS_ENV, str(tmp_path / "res"))
    assert paths.results_relative(paths.table("taut-string", True)) == "quick/tables/taut-string.csv"
    assert paths.results_relative(paths.tables(False)) == "tables"
    note = P.source_note(["taut-string"], quick=True).data
    assert str(tmp_path) not in note
    assert "quick/tables/ of the results folder" in note


def test_reports_quote_kept_run_folders_relative_to_the_results_folder(tmp_path, monkeypatch):
    """A failure message quoting a kept run folder (``EngineError``'s "(run folder kept: ...)") is shown
    in a report's table with the folder relative to the results folder, not the machine's path."""
    import pandas as pd

    monkeypatch.setenv(paths.RESULTS_ENV, str(tmp_path / "res"))
    folder = paths.results() / "runs" / "liggghts-1a2b"
    df = pd.DataFrame({"status": ["failed"], "message": [f"LIGGGHTS failed: ERROR x (run folder kept: {folder})"]})
    text = P.table_html(df)
    assert str(tmp_path) not in text
    assert "(run folder kept: runs/liggghts-1a2b)" in text
    assert paths.results_relative_text(f"kept: {folder}") == "kept: runs/liggghts-1a2b"
    assert paths.results_relative_text("kept: /elsewhere/run") == "kept: /elsewhere/run"
