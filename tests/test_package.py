"""fiberdem as a real package: a non-editable install ships its data and runs outside a checkout;
importing a module changes nothing in the environment."""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import fiberdem

REPO = Path(__file__).resolve().parent.parent


def test_importing_any_module_changes_no_environment_variable():
    code = (
        "import os, importlib, pkgutil, fiberdem\n"
        "before = dict(os.environ)\n"
        "for m in pkgutil.walk_packages(fiberdem.__path__, 'fiberdem.'):\n"
        "    importlib.import_module(m.name)\n"
        "changed = sorted(k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k))\n"
        "print(changed)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=REPO)
    assert out.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """``pip install --no-deps .`` (not editable) into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("build")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(target), str(REPO)], capture_output=True, text=True, cwd=build,
                       env=dict(os.environ, TMPDIR=str(build)))
    assert r.returncode == 0, r.stderr[-2000:]
    return target


def _run(installed, cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(installed)}
    env.pop("FIBERDEM_RESULTS", None)
    return subprocess.run([sys.executable, "-m", "fiberdem.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_the_install_ships_every_sweep_file(installed):
    shipped = {p.relative_to(installed / "fiberdem/sweeps") for p in (installed / "fiberdem/sweeps").rglob("*.toml")}
    source = {p.relative_to(REPO / "fiberdem/sweeps") for p in (REPO / "fiberdem/sweeps").rglob("*.toml")}
    assert source and shipped == source


def test_outside_a_checkout_results_go_to_the_current_folder(installed, tmp_path):
    r = _run(installed, tmp_path, "study", "run", "rigid-impact", "--engine", "native", "--variant", "native",
             "--quick")
    assert r.returncode == 0, r.stderr
    files = list((tmp_path / "results/quick/raw/rigid-impact/native").glob("*.json"))
    assert len(files) == 6  # the quick grid: 2 damping masses x 3 angles
    for f in files:
        rec = json.loads(f.read_text())
        assert rec["status"] == "ok" and rec["git_commit"] == "not a git checkout"
    r = _run(installed, tmp_path, "study", "list")
    assert r.returncode == 0, r.stderr
    assert "rigid-impact:" in r.stdout


def test_the_package_modules_import(tmp_path):
    for m in pkgutil.walk_packages(fiberdem.__path__, "fiberdem."):
        importlib.import_module(m.name)
