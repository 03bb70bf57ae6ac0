"""The study pipeline: sweep files, the runner (resume, atomic writes, failures as data,
executors), deterministic tables, the Makefile's layout, and a QUICK=1-like smoke on native.

Fast: tiny sweeps in the native engine, each test in its own results root (``FIBERDEM_RESULTS``);
the QUICK=1-like smoke reads the one native study of tests/conftest.py.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fiberdem import paths
from fiberdem.benchmarks import Benchmark, get_benchmark
from fiberdem.errors import InstabilityError, ParameterError
from fiberdem.study import claims, figures, reports, runner, sweeps, tables

REPO = Path(__file__).resolve().parent.parent

TINY = """
benchmark = "taut-string"
title = "tiny"
engines = []
[params]
cycles = 3
[grid]
amplitude = [0.01]
n_particles = [5, 7]
[quick.grid]
n_particles = [5]
[variants.native]
[analytic.grid]
n_particles = [5]
amplitude = { start = 0.01, stop = 0.1, num = 3, scale = "log" }
"""


@pytest.fixture
def root(tmp_path, monkeypatch):
    """A fresh results root and a sweep folder holding only the tiny sweep."""
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    sweep_dir = tmp_path / "sweeps"
    sweep_dir.mkdir()
    (sweep_dir / "tiny.toml").write_text(TINY)
    monkeypatch.setattr(paths, "SWEEPS", sweep_dir)
    return tmp_path


def _files(sweep="tiny", variant="native", quick=False):
    return sorted(paths.raw(sweep, variant, quick).glob("*.json"))


# --- sweep files ------------------------------------------------------------------------------------


def test_shipped_sweeps_have_the_issue_grids():
    # the study's grids: beta 0..85 step 5 x 2 damping masses; 7 N x 5 A; 4 modes x 4 N (x 2 L readings)
    expected = {"rigid-impact": 18 * 2, "taut-string": 7 * 5, "hanging-chain": 4 * 4 * 2}
    assert set(expected) <= set(sweeps.sweep_names())
    for name, n in expected.items():
        sw = sweeps.load(name)
        assert {"native", "liggghts", "yade"} <= {v.engine for v in sw.variants.values()}
        for label in sw.variants:
            cases = sw.cases(variants=[label])
            assert len(cases) == n
            assert len({c.case_id for c in cases}) == n
            quick = sw.cases(quick=True, variants=[label])
            assert 0 < len(quick) < n
            assert {c.case_id for c in quick} <= {c.case_id for c in cases}
    rigid = sweeps.load("rigid-impact")
    assert sorted({c.point["angle_deg"] for c in rigid.cases()}) == list(range(0, 90, 5))
    # YADE cuts the tensile force off: its rigid rows use tensile = cutoff, as does their native twin
    assert rigid.variants["yade"].overrides == {"tensile": "cutoff"}
    assert rigid.variants["native-cutoff"].overrides == {"tensile": "cutoff"}
    assert rigid.variants["native-vv"].overrides == {"integrator": "velocity-verlet"}
    # every engine runs with its own default integrator (none set)
    for name in expected:
        for label in ("native", "liggghts", "yade"):
            assert "integrator" not in sweeps.load(name).variants[label].overrides


def test_case_id_is_stable_and_follows_every_parameter(root):
    a = sweeps.load("tiny").cases()
    b = sweeps.load("tiny").cases()
    assert [c.case_id for c in a] == [c.case_id for c in b]
    assert a[0].case_id.startswith("amplitude-0.01__n_particles-5__")
    (paths.SWEEPS / "tiny.toml").write_text(TINY.replace("cycles = 3", "cycles = 4"))
    c = sweeps.load("tiny").cases()
    assert a[0].case_id != c[0].case_id  # a shared parameter changed: a different case


def test_every_engine_runs_a_sweep_unless_it_says_which(root):
    from fiberdem.engines import ENGINES

    (paths.SWEEPS / "all.toml").write_text(TINY.replace("engines = []\n", ""))
    assert {v.engine for v in sweeps.load("all").variants.values()} == set(ENGINES)
    (paths.SWEEPS / "two.toml").write_text(TINY.replace("engines = []", 'engines = ["native", "yade"]'))
    assert list(sweeps.load("two").variants) == ["native", "yade"]  # its own native variant, then yade's
    (paths.SWEEPS / "bad.toml").write_text(TINY.replace("engines = []", 'engines = ["lampps"]'))
    with pytest.raises(Exception, match="lampps"):
        sweeps.load("bad")


def test_bad_sweep_fails_before_any_run(root):
    (paths.SWEEPS / "bad.toml").write_text(TINY.replace("n_particles = [5, 7]", "n_particles = [2]"))
    with pytest.raises(ParameterError, match="n_particles"):
        sweeps.load("bad").cases()
    (paths.SWEEPS / "bad.toml").write_text(TINY.replace("[variants.native]", "[variants.lampps]"))
    with pytest.raises(Exception, match="lampps"):
        sweeps.load("bad")


def test_ranges():
    assert sweeps.expand_axis("x", {"start": 0.0, "stop": 1.0, "step": 0.5}) == [0.0, 0.5, 1.0]
    assert sweeps.expand_axis("n", {"start": 5, "stop": 8, "step": 1}) == [5, 6, 7, 8]
    np.testing.assert_allclose(sweeps.expand_axis("a", {"start": 0.001, "stop": 0.1, "num": 3, "scale": "log"}),
                               [0.001, 0.01, 0.1], rtol=1e-12)


# --- the runner -------------------------------------------------------------------------------------


def test_run_writes_one_file_per_case_and_a_stamp(root):
    s = runner.run_sweep("tiny")
    assert (s["ran"], s["skipped"], s["failed"], s["errors"]) == (2, 0, 0, 0)
    files = _files()
    assert len(files) == 2
    rec = json.loads(files[0].read_text())
    assert rec["status"] == "ok" and rec["engine"] == "native" and rec["message"] == ""
    assert rec["measured"]["period"] > 0
    assert paths.sweep_stamp("tiny", "native").read_text() == "2 cases\n"


def test_resume_does_not_recompute_a_finished_case(root):
    cases = sweeps.load("tiny").cases()
    first = paths.case_file("tiny", "native", cases[0].case_id)
    # a finished case from an earlier (interrupted) run; its value is a marker no run can give
    runner.write_atomic(first, {"status": "ok", "marker": "from the earlier run"})
    s = runner.run_sweep("tiny")
    assert (s["ran"], s["skipped"]) == (1, 1)
    assert json.loads(first.read_text()) == {"status": "ok", "marker": "from the earlier run"}
    s = runner.run_sweep("tiny")  # everything done: nothing runs
    assert (s["ran"], s["skipped"]) == (0, 2)


def test_quick_and_full_results_do_not_mix(root):
    runner.run_sweep("tiny", quick=True)
    assert len(_files(quick=True)) == 1 and _files(quick=False) == []
    assert paths.study_root(True) == paths.study_root(False) / "quick"


def test_write_atomic_leaves_the_old_file_when_interrupted(root, monkeypatch):
    path = root / "raw" / "case.json"
    runner.write_atomic(path, {"status": "ok", "v": 1})

    def boom(obj, fh, **kw):
        fh.write('{"status": "ok", "v": ')  # half a record, then the "kill"
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(runner.json, "dump", boom)
        with pytest.raises(KeyboardInterrupt):
            runner.write_atomic(path, {"status": "ok", "v": 2})
    assert json.loads(path.read_text()) == {"status": "ok", "v": 1}
    assert [p.name for p in path.parent.iterdir()] == ["case.json"]  # no temporary file left behind


def test_failing_case_is_recorded_with_its_message(root):
    # dt_fraction = 0.5 exceeds the stability limit 1/pi: the scene refuses the case (a FiberdemError)
    (paths.SWEEPS / "tiny.toml").write_text(TINY.replace("cycles = 3", "cycles = 3\ndt_fraction = 0.5")
                                            .replace("n_particles = [5, 7]", "n_particles = [5]"))
    s = runner.run_sweep("tiny")
    assert (s["ran"], s["failed"], s["errors"]) == (1, 1, 0)
    rec = json.loads(_files()[0].read_text())
    assert rec["status"] == "failed"
    assert "dt_fraction" in rec["message"] and "1/pi" in rec["message"]
    assert rec["reference"]["period"] > 0  # the references are still there
    # a failed case is kept (not rerun) unless asked
    assert runner.run_sweep("tiny")["ran"] == 0
    assert runner.run_sweep("tiny", retry_failed=True)["ran"] == 1
    # in the table: the row, its status and message, its reference, and no measured value
    df = tables.build("tiny")
    assert len(df) == 1
    row = df.iloc[0]
    assert row["status"] == "failed" and "dt_fraction" in row["message"]
    assert np.isnan(row["measured"]) and row["reference"] > 0


def test_instability_during_a_run_is_recorded_not_raised(root, monkeypatch):
    def unstable(*a, **kw):
        raise InstabilityError(dt=1e-3, dt_stable=1e-4, step=17, reason="energy grew 1e6-fold")

    monkeypatch.setattr(runner, "run_case", unstable)  # where the runner looks it up
    s = runner.run_sweep("tiny")
    assert (s["ran"], s["failed"]) == (2, 2)
    for f in _files():
        rec = json.loads(f.read_text())
        assert rec["status"] == "failed" and rec["error_type"] == "InstabilityError"
        assert "unstable at step 17" in rec["message"]


def test_a_bug_is_an_error_record_and_is_retried(root, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(runner, "run_case", lambda *a, **kw: 1 / 0)
        s = runner.run_sweep("tiny")
    assert s["errors"] == 2
    rec = json.loads(_files()[0].read_text())
    assert rec["status"] == "error" and "ZeroDivisionError" in rec["message"] and "traceback" in rec
    assert not paths.sweep_stamp("tiny", "native").exists()  # not complete: make reruns it
    assert runner.run_sweep("tiny")["ran"] == 2  # retried once the bug is gone
    assert paths.sweep_stamp("tiny", "native").exists()


def test_non_finite_measurement_is_a_failure(root, monkeypatch):
    import fiberdem.benchmarks

    real = fiberdem.benchmarks.run_case

    def nan_period(*a, **kw):
        case = real(*a, **kw)
        case["measured"]["period"] = float("nan")
        return case

    monkeypatch.setattr(runner, "run_case", nan_period)
    runner.run_sweep("tiny")
    rec = json.loads(_files()[0].read_text())
    assert rec["status"] == "failed" and "non-finite" in rec["message"]


def test_missing_engine_is_one_line_and_not_a_failure(root, monkeypatch, capsys):
    (paths.SWEEPS / "tiny.toml").write_text(TINY + "[variants.liggghts]\n")
    real = runner.engine_status

    def status(engine):
        if engine == "liggghts":
            return {"engine": "liggghts", "available": False, "version": "", "reason": "test: not here",
                    "install": runner.INSTALL["liggghts"]}
        return real(engine)

    monkeypatch.setattr(runner, "engine_status", status)
    s = runner.run_sweep("tiny")
    assert s["ran"] == 2 and list(s["missing"]) == ["liggghts"]
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "liggghts" in ln]
    assert len(lines) == 1 and "test: not here" in lines[0] and "apt-get install -y liggghts" in lines[0]
    assert paths.sweep_stamp("tiny", "liggghts").read_text().startswith("missing: ")


def test_progress_line():
    p = runner.Progress("s", total=10, skipped=4, stream=open(os.devnull, "w"))
    p.update("ok")
    p.update("failed")
    line = p.line()
    assert line.startswith("[s] 6/10 cases (4 already done, 1 failed), elapsed ")
    assert "s left" in line


# --- tables -----------------------------------------------------------------------------------------


def test_tables_are_deterministic_apart_from_timing(root, monkeypatch):
    runner.run_sweep("tiny", jobs=1)
    a = tables.build("tiny")
    monkeypatch.setenv("FIBERDEM_RESULTS", str(root / "second"))
    runner.run_sweep("tiny", jobs=2)  # a process pool: cases finish in any order
    b = tables.build("tiny")
    assert list(a.columns) == tables.columns("taut-string")
    for col in ("benchmark", "engine", "engine_version", "integrator", "measured", "reference", "rel_error",
                "reference_discrete", "rel_error_discrete", "dt", "steps", "fiberdem_version", "git_commit",
                "status", "message", "n_particles", "amplitude", "param_dt", "dt_fraction"):
        assert col in a.columns
    keep = [c for c in a.columns if c not in tables.TIMING]
    pd.testing.assert_frame_equal(a[keep], b[keep])
    # and the written CSV files too, byte for byte without the timing columns
    fa = pd.read_csv(root / "results" / "tables" / "tiny.csv")[keep]
    fb = pd.read_csv(root / "second" / "tables" / "tiny.csv")[keep]
    assert fa.to_csv(index=False) == fb.to_csv(index=False)


def test_analytic_table(root):
    df = tables.build("analytic-tiny")
    assert len(df) == 3 and list(df["quantity"]) == ["period"] * 3
    # the Duffing period grows shorter with amplitude (hardening string, Eq. 17)
    assert df["reference"].is_monotonic_decreasing


# --- dask ------------------------------------------------------------------------------------------


def test_dask_executor_on_a_local_cluster(root, monkeypatch):
    distributed = pytest.importorskip("distributed")
    runner.run_sweep("tiny")
    serial = {f.name: json.loads(f.read_text()) for f in _files()}
    monkeypatch.setenv("FIBERDEM_RESULTS", str(root / "dask"))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, protocol="tcp") as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        s = runner.run_sweep("tiny", executor="dask", scheduler=cluster.scheduler_address)
    assert (s["ran"], s["failed"], s["errors"]) == (2, 0, 0)
    remote = {f.name: json.loads(f.read_text()) for f in _files()}
    assert sorted(remote) == sorted(serial)
    for name, rec in remote.items():  # the same cases give the same numbers, whoever runs them
        assert rec["measured"] == serial[name]["measured"]


def test_dask_executor_needs_a_scheduler():
    pytest.importorskip("distributed")
    with pytest.raises(ParameterError, match="--scheduler"):
        runner.make_executor("dask", scheduler=None)


# --- the Makefile and the paths module agree -------------------------------------------------------


def _make_vars(tmp_path, *args):
    probe = tmp_path / "probe.mk"
    probe.write_text("_probe:\n\t@echo 'STUDY=$(STUDY)'; echo 'STAMPS=$(RAW_STAMPS)'; "
                     "echo 'FIGS=$(FIGURES_DRAWN)'; echo 'REPORTS=$(REPORTS)'; echo 'TABLES=$(STUDY_TABLES)'\n")
    out = subprocess.run(["make", "-s", "--no-print-directory", "-f", "Makefile", "-f", str(probe), "_probe",
                          f"RESULTS={tmp_path / 'r'}", *args], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout
    return dict(line.split("=", 1) for line in out.splitlines())


@pytest.mark.parametrize("quick", [False, True])
def test_makefile_paths_agree(tmp_path, monkeypatch, quick):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "r"))
    v = _make_vars(tmp_path, *(["QUICK=1"] if quick else []))
    assert Path(v["STUDY"]) == paths.study_root(quick)
    stamps = {str(paths.sweep_stamp(s, e, quick)) for s in sweeps.sweep_names()
              for e in {var.engine for var in sweeps.load(s).variants.values()}}
    assert set(v["STAMPS"].split()) == stamps
    assert Path(v["FIGS"]) == paths.figures(quick) / ".drawn"
    assert set(v["REPORTS"].split()) == {str(paths.report(n, quick)) for n in reports.report_names()}
    assert set(v["TABLES"].split()) == {str(paths.table(n, quick)) for n in tables.table_names()}


# --- a QUICK=1-like study on native, through the Python API --------------------------------------
# The study is tests/conftest.py's native_quick_study (built once, shared with tests/test_reports.py):
# runner.run_sweep of every sweep in the native engine, tables.build of every table, figures.draw of
# every figure, then the tradeoff and stability tables and every report.


def test_quick_study_on_native(native_quick_study, monkeypatch):
    study = native_quick_study
    monkeypatch.setenv("FIBERDEM_RESULTS", str(study["root"]))
    assert set(study["summaries"]) == set(sweeps.sweep_names())
    for s, summary in study["summaries"].items():
        assert summary["failed"] == 0 and summary["errors"] == 0, s
    for s in sweeps.sweep_names():
        df = tables.read(s, quick=True)
        assert set(df["engine"]) == {"native"} and (df["status"] == "ok").all()
        assert df["measured"].notna().all()
        c = claims.check(s, df)
        bench = get_benchmark(sweeps.load(s).benchmark)
        if type(bench).claims is not Benchmark.claims:  # a benchmark that states claims judges them all
            assert len(c) and c["measured"].str.len().gt(0).all()
        else:
            assert c.empty
    assert set(study["figures"]) == set(figures.figure_names())
    for name, out in study["figures"].items():
        assert out.stat().st_size > 10_000, name
    # the paper's Table 1 at beta = 0 with the effective damping mass: V+ = -e V- = 1.8 m/s (Eq. 14)
    ana = tables.read("analytic-rigid-impact", quick=True)
    v0 = ana[(ana["angle_deg"] == 0) & (ana["quantity"] == "velocity_after")]["reference"].iloc[0]
    assert v0 == pytest.approx(1.8, rel=1e-12)


@pytest.mark.slow
def test_reports_execute(native_quick_study):
    """The cross-validation notebooks execute into HTML on the native-only QUICK study."""
    for name in ("overview", "rigid_impact", "taut_string", "hanging_chain"):  # the paper's notebooks
        out = native_quick_study["reports"][name]
        text = out.read_text()
        assert "Traceback" not in text
        if name != "overview":
            assert "holds" in text  # each benchmark's report states a verdict on the paper's claim
