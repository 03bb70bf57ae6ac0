"""Fixtures shared by several test modules.

``native_quick_study``: one native-only QUICK=1 study for the whole test run (every sweep, its
tables and figures, the tradeoff and stability tables, every report and the index), built the first
time a test asks for it. tests/test_study.py checks its sweeps, tables and figures, and that the
paper's notebooks execute; tests/test_reports.py audits its reports and index. Built once instead
of once per test that reads a study (three of them, about 40 s, 70 s and 115 s on two cores).

The study is built in a temporary results root, or in ``$FIBERDEM_TEST_STUDY`` when that is set (a
folder that does not hold a study yet: .ci/run sets it, then hands the case files to
``make study QUICK=1``, which skips the cases that already have their file; see docs/ci.md).
``$FIBERDEM_RESULTS`` is set only while the study is built, never for the other tests.

Under pytest-xdist (``make test`` runs one worker per core, ``--dist loadgroup``), the tests of one
module stay in one worker (a module's fixtures are built once), and every test that reads the
shared study is sent to the worker that builds it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

VENV_BIN = Path(sys.executable).parent

#: The environment variable naming the folder the shared study is built in (default: a temporary one).
STUDY_ENV = "FIBERDEM_TEST_STUDY"


#: The xdist group of the tests that read the shared study.
STUDY_GROUP = "native_quick_study"


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist: group each test with its module, and the tests of the shared study with
    one another (``--dist loadgroup`` sends a group to one worker). The groups are handed out in the
    order of the items (``make test`` passes ``--no-loadscope-reorder``): the shared study's first,
    the longest group though one of the fewest tests (it would otherwise start last and run alone),
    then the others by their number of tests, the most first (xdist's own order)."""
    if not hasattr(config, "workerinput"):  # not an xdist worker (a worker's own dist option is "no")
        return
    groups: dict[str, list] = {}
    for item in items:
        group = STUDY_GROUP if "native_quick_study" in item.fixturenames else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(group))
        groups.setdefault(group, []).append(item)
    order = sorted(groups, key=lambda g: (g != STUDY_GROUP, -len(groups[g])))
    items[:] = [item for g in order for item in groups[g]]


def _study_root(tmp_path_factory) -> Path:
    given = os.environ.get(STUDY_ENV)
    if not given:
        return tmp_path_factory.mktemp("study") / "results"
    root = Path(given).resolve()
    if (root / "quick").exists():
        pytest.fail(f"{STUDY_ENV} = {given}: the folder already holds a quick study ({root / 'quick'}); "
                    "name an empty or missing folder")
    return root


#: The shared study of this process, once built (or the error that stopped it): a second set-up of
#: the fixture in the same process returns it instead of building the study again.
_BUILT: dict = {}


@pytest.fixture(scope="session")
def native_quick_study(tmp_path_factory):
    """A native-only QUICK=1 study: every sweep run in the native engine, every table and figure,
    the tradeoff and stability tables (``fiberdem tradeoff all`` and ``fiberdem stability``), every
    report (and the benchmark template once, as ``_template``) and the index. Built once per
    process (a second set-up returns the first).

    Returns ``{"root", "summaries" (sweep -> the runner's summary), "figures" (name -> path),
    "reports" (name -> path), "index", "template_of"}``."""
    if "error" in _BUILT:
        raise _BUILT["error"]
    if "study" not in _BUILT:
        try:
            _BUILT["study"] = _build(tmp_path_factory)
        except BaseException as exc:
            _BUILT["error"] = exc
            raise
    return _BUILT["study"]


def _build(tmp_path_factory) -> dict:
    from fiberdem import paths
    from fiberdem.study import figures, reports, runner, sweeps, tables
    from fiberdem.study.index import build

    root = _study_root(tmp_path_factory)
    mp = pytest.MonkeyPatch()
    mp.setenv("FIBERDEM_RESULTS", str(root))
    try:
        summaries = {s: runner.run_sweep(s, engines=["native"], quick=True) for s in sweeps.sweep_names()}
        for name in tables.table_names():
            tables.build(name, quick=True)
        t = figures.Tables(quick=True)
        drawn = {name: figures.draw(name, quick=True, tables=t) for name in figures.figure_names()}
        env = dict(os.environ, FIBERDEM_RESULTS=str(root))
        for cmd in (["tradeoff", "all"], ["stability"]):
            r = subprocess.run([str(VENV_BIN / "fiberdem"), *cmd, "--quick", "--engines", "native"], env=env,
                               capture_output=True, text=True, timeout=600)
            assert r.returncode == 0, r.stderr[-2000:]
        rendered = {n: reports.render(n, quick=True) for n in reports.report_names()}
        bench = next(iter(reports._benchmark_reports()))
        rendered["_template"] = reports.render(bench, quick=True, template=True,
                                               out=paths.reports(True) / "_template.html")
        index = build(True)
    finally:
        mp.undo()
    return {"root": root, "summaries": summaries, "figures": drawn, "reports": rendered, "index": index,
            "template_of": bench}
