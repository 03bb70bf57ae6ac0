"""The study is open: a new benchmark is one module plus its sweep file, a new engine one module,
each found by every listing.

The test copies the source tree and adds a copy of a benchmark module under a new name (only its
name string changed) with a copy of its sweep file (pointing at the new name), and a copy of the
native engine's module under a new name (only its name string changed). It checks that both appear
in ``fiberdem list``, ``fiberdem study list`` and ``make -n study QUICK=1`` (the benchmark's sweep,
table and report in every engine; the engine in every sweep), and that they run with no other edit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.executable).resolve().parent.parent


def _source_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, capture_output=True,
                         text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    return [f for f in out.stdout.splitlines() if (REPO / f).is_file()]


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("open") / "fiberdem"
    for rel in _source_files():
        dest = root / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dest)
    src = (root / "fiberdem/benchmarks/taut_string.py").read_text()
    assert src.count('name = "taut-string"') == 1
    (root / "fiberdem/benchmarks/taut_string_copy.py").write_text(
        src.replace('name = "taut-string"', 'name = "taut-string-copy"'))
    sweep = (root / "fiberdem/sweeps/taut-string.toml").read_text()
    (root / "fiberdem/sweeps/taut-string-copy.toml").write_text(
        sweep.replace('benchmark = "taut-string"', 'benchmark = "taut-string-copy"'))
    engine = (root / "fiberdem/engines/native.py").read_text()
    assert engine.count('NAME = "native"') == 1
    (root / "fiberdem/engines/native_copy.py").write_text(engine.replace('NAME = "native"', 'NAME = "native_copy"'))
    return root


def _fiberdem(tree, *args, results=None):
    env = dict(os.environ, PYTHONPATH=str(tree), FIBERDEM_RESULTS=str(results or tree / "results"))
    return subprocess.run([sys.executable, "-m", "fiberdem.cli", *args], cwd=tree, env=env, capture_output=True,
                          text=True, timeout=600)


def test_the_copy_is_imported_from_the_copied_tree(tree):
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", "import fiberdem; print(fiberdem.__file__)"], env=env, cwd=tree,
                         capture_output=True, text=True, check=True).stdout
    assert Path(out.strip()).is_relative_to(tree)


def test_fiberdem_list_shows_the_copy(tree):
    r = _fiberdem(tree, "list")
    assert r.returncode == 0, r.stderr
    assert "\ntaut-string-copy: " in r.stdout and "\ntaut-string: " in r.stdout
    assert "\n  native_copy " in r.stdout


def test_study_list_shows_the_copy(tree):
    r = _fiberdem(tree, "study", "list")
    assert r.returncode == 0, r.stderr
    assert "taut-string-copy: " in r.stdout
    assert "benchmark taut-string-copy;" in r.stdout


def test_make_study_quick_plans_the_copy(tree):
    r = subprocess.run(["make", "-n", "study", "QUICK=1", f"VENV={VENV}", f"RESULTS={tree / 'results'}"],
                       cwd=tree, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for engine in ("native", "liggghts", "yade"):
        assert f"study run taut-string-copy --engine {engine} " in r.stdout
    assert "study tables taut-string-copy --quick" in r.stdout
    assert "study report taut_string_copy --quick" in r.stdout
    for sweep in ("rigid-impact", "taut-string", "hanging-chain", "taut-string-copy"):
        assert f"study run {sweep} --engine native_copy " in r.stdout


def test_the_copied_engine_runs_a_benchmark_like_the_original(tree):
    import json

    runs = {}
    for engine in ("native", "native_copy"):
        r = _fiberdem(tree, "run", "taut-string", "--engine", engine, "--set", "n_particles=7", "--set", "cycles=3",
                      "--json")
        assert r.returncode == 0, r.stderr
        runs[engine] = json.loads(r.stdout)
    assert runs["native_copy"]["engine"] == "native_copy"
    assert runs["native_copy"]["measured"] == runs["native"]["measured"]  # the same kernels, bit for bit


def test_the_copy_runs_tabulates_draws_and_checks_its_claims(tree, tmp_path):
    r = _fiberdem(tree, "study", "run", "taut-string-copy", "--engine", "native", "--quick", results=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _fiberdem(tree, "study", "tables", "taut-string-copy", "--quick", results=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _fiberdem(tree, "study", "figures", "error-taut-string-copy", "--quick", results=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "quick/figures/error-taut-string-copy.png").stat().st_size > 10_000
    code = ("import sys; from fiberdem.study import claims, tables; "
            "df = tables.read('taut-string-copy', True); c = claims.check('taut-string-copy', df); "
            "print(len(df), len(c), sorted(set(c['holds'].astype(str))))")
    env = dict(os.environ, PYTHONPATH=str(tree), FIBERDEM_RESULTS=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tree, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    n_rows, n_claims, _ = out.stdout.split(maxsplit=2)
    # the quick grid of the string: 2 amplitudes x 2 N, 2 native variants; two claims per variant
    assert (int(n_rows), int(n_claims)) == (8, 4)
