"""The engine contract (fiberdem.engines.base): discovery, declared capabilities and the scenes each
engine refuses, the time limit of an external run (the whole process group killed, nothing left
behind), and the run folder deleted after a successful read unless kept.

The fake engines here are shell scripts, so most tests need no external engine; those that run
LIGGGHTS carry its marker.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fiberdem.engines as engines_pkg
from fiberdem.engines import ENGINES, get_engine
from fiberdem.engines.base import (
    KEEP_RUNS_ENV,
    SAFETY,
    START_S,
    TIME_LIMIT_ENV,
    Capabilities,
    Engine,
    ExternalEngine,
    RunResult,
    UnsupportedSceneError,
    probe,
    recorded_steps,
)
from fiberdem.errors import EngineError, ParameterError
from fiberdem.scene import ContactLaw, Scene


@pytest.fixture(autouse=True)
def _results_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    monkeypatch.delenv(TIME_LIMIT_ENV, raising=False)
    monkeypatch.delenv(KEEP_RUNS_ENV, raising=False)


# -- discovery ------------------------------------------------------------------------------------------
def test_discovery_lists_every_engine_module():
    assert list(ENGINES)[0] == "native"
    assert {"native", "liggghts", "yade", "lammps"} <= set(ENGINES)
    here = Path(engines_pkg.__file__).parent
    modules = {p.stem for p in here.glob("*.py") if not p.stem.startswith("_") and p.stem != "base"}
    assert set(ENGINES) == modules
    for name in ENGINES:
        eng = get_engine(name)
        assert isinstance(eng, Engine) and eng.name == eng.NAME == name
        assert eng.install and set(eng.style) >= {"color", "marker", "label"}
        assert eng.default_integrator in eng.supported_integrators
        assert eng.default_tensile in eng.capabilities.tensile
        assert callable(eng.available) and callable(eng.version) and callable(eng.run)


def test_figure_styles_are_the_declared_ones():
    assert get_engine("native").style == {"color": "C0", "marker": "o", "label": "native"}
    assert get_engine("liggghts").style == {"color": "C3", "marker": "D", "label": "LIGGGHTS"}
    assert get_engine("yade").style == {"color": "C2", "marker": "v", "label": "YADE"}
    assert get_engine("lammps").style == {"color": "C4", "marker": "P", "label": "LAMMPS"}


def test_a_new_module_is_a_new_engine(tmp_path, monkeypatch):
    """One file in the engines folder (here a second folder on the package path) is registered."""
    (tmp_path / "toy.py").write_text(
        "from fiberdem.engines.base import Engine\n"
        "class Toy(Engine):\n    name = 'toy'\n    install = 'nothing to install'\n"
        "    def version(self):\n        return 'toy 1'\n"
        "ENGINE = Toy()\n")
    (tmp_path / "_helper.py").write_text("x = 1\n")
    monkeypatch.setattr(engines_pkg, "__path__", list(engines_pkg.__path__) + [str(tmp_path)])
    found = engines_pkg._discover()
    assert "toy" in found and "_helper" not in found and "base" not in found
    monkeypatch.setattr(engines_pkg, "ENGINES", found)
    monkeypatch.delitem(sys.modules, "fiberdem.engines.toy", raising=False)
    toy = get_engine("toy")
    assert toy.version() == "toy 1" and toy.available()
    # a scene the default capabilities can hold; bending is declared for later and absent
    assert toy.unsupported(_taut(damping=0.5)) is None


# -- capabilities and unsupported(scene) -------------------------------------------------------------------
def _taut(damping=0.0, n=5):
    s = Scene()
    x = np.linspace(0.0, 0.4, n)
    s.add_flexible_fiber(np.c_[x, np.zeros(n)], radius=0.02, mass=0.01, stiffness=100.0, rest_length=0.1,
                         damping=damping, fixed=[True] + [False] * (n - 2) + [True])
    return s


def _ball(normal=(0.0, 1.0), tensile="tail", friction=0.0, inertia=None, friction_limit="absolute",
          lever_arm="contact-point"):
    # lever arm: YADE's at a wall (r - overlap); LIGGGHTS and LAMMPS have other lever arms there
    law = ContactLaw(stiffness=1e5, damping=1.0, tensile=tensile, friction=friction,
                     tangential_stiffness=5e4 if friction else 0.0, friction_limit=friction_limit,
                     lever_arm=lever_arm)
    s = Scene(contact=law)
    s.add_sphere((0.0, 0.02), 0.01, 0.01)
    if inertia is not None:
        s.spheres.inertia[0] = inertia
    s.add_wall((0.0, 0.0), normal)
    return s


def _bonds_and_contacts():
    s = _taut()
    s.contact = ContactLaw(stiffness=1e5, damping=0.0, tensile="cutoff")
    s.add_wall((0.0, -0.5), (0.0, 1.0))
    return s


def _rigid(member="disk"):
    s = Scene(contact=ContactLaw(stiffness=1e5, tensile="cutoff"))
    s.add_rigid_fiber(center=(0.0, 0.1), angle=0.3, n_particles=4, diameter=0.02, particle_mass=0.01,
                      member=member)
    s.add_wall((0.0, 0.0), (0.0, 1.0))
    return s


# (scene, {engine: a phrase of the line, or None: supported})
CASES = {
    "damped bonds": (lambda: _taut(damping=0.5),
                     {"native": None, "liggghts": "harmonic has no dashpot", "yade": "bonds.damping", "lammps": None}),
    "tilted wall": (lambda: _ball(normal=(0.6, 0.8), tensile="cutoff"),
                    {"native": None, "liggghts": "walls[0].normal", "yade": "walls[0].normal"}),
    "tensile tail": (lambda: _ball(tensile="tail"), {"native": None, "liggghts": None, "yade": "`tensile` = 'tail'"}),
    "friction": (lambda: _ball(tensile="cutoff", friction=0.5, lever_arm="half-overlap"),
                 {"native": None, "liggghts": None, "yade": "contact.lever_arm", "lammps": "contact.lever_arm"}),
    "friction, lever arm r": (lambda: _ball(tensile="cutoff", friction=0.5, lever_arm="radius"),
                              {"native": None, "liggghts": "contact.lever_arm", "yade": "contact.lever_arm",
                               "lammps": None}),
    "friction, contact point": (lambda: _ball(tensile="cutoff", friction=0.5),
                                {"native": None, "liggghts": "contact.lever_arm", "yade": None,
                                 "lammps": "contact.lever_arm"}),
    "compressive friction limit, cutoff": (lambda: _ball(tensile="cutoff", friction=0.5, friction_limit="compressive",
                                                         lever_arm="half-overlap"),
                                           {"native": None, "liggghts": None, "yade": "contact.lever_arm",
                                            "lammps": "contact.lever_arm"}),
    "compressive friction limit, tail": (lambda: _ball(friction=0.5, friction_limit="compressive"),
                                         {"native": None, "liggghts": "contact.friction_limit", "yade": "`tensile`"}),
    "friction, disk inertia": (lambda: _ball(friction=0.5, inertia=0.5 * 0.01 * 0.01**2, lever_arm="half-overlap"),
                               {"native": None, "liggghts": "spheres.inertia[0]", "yade": "`tensile`",
                                "lammps": "contact.lever_arm"}),
    "bonds with contacts": (_bonds_and_contacts, {"native": None, "liggghts": None, "yade": None}),
    "rigid disk members": (_rigid, {"native": None, "liggghts": None, "yade": None}),
    "string": (_taut, {"native": None, "liggghts": None, "yade": None}),
}


for _build, _expected in CASES.values():  # LAMMPS maps the scene as LIGGGHTS does (harmonic bonds, plane walls)
    _expected.setdefault("lammps", _expected["liggghts"])


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("engine", ["native", "liggghts", "yade", "lammps"])
def test_unsupported_names_the_first_missing_feature(case, engine):
    build, expected = CASES[case]
    scene = build()
    scene.validate()
    line = get_engine(engine).unsupported(scene)
    if expected[engine] is None:
        assert line is None, line
    else:
        assert line is not None and expected[engine] in line, line
        assert "\n" not in line and engine in line


def test_unsupported_integrator_and_refusal_before_anything_is_written(tmp_path):
    yade = get_engine("yade")
    assert "integrator" in yade.unsupported(_taut(), integrator="velocity-verlet")
    folder = tmp_path / "never"
    with pytest.raises(UnsupportedSceneError) as info:
        yade.run(_taut(damping=0.5), dt=1e-4, steps=10, run_dir=folder)
    assert isinstance(info.value, ParameterError) and info.value.feature == "bond_damping"
    assert str(info.value) == yade.unsupported(_taut(damping=0.5))
    assert not folder.exists()


def test_capabilities_are_plain_data():
    caps = get_engine("yade").capabilities.as_dict()
    assert caps["tensile"] == ["cutoff"] and caps["friction"] is True and caps["bending"] == ["beam"]
    assert caps["friction_limit"] == ["compressive"]
    assert Capabilities().as_dict()["walls"] == "any"


# -- a fake external engine ---------------------------------------------------------------------------------
LEADER = """#!/bin/sh
# a hung engine: a child that sleeps, and the script itself waiting for it
sleep 300 &
echo $! > child.pid
echo $$ > leader.pid
{tail}
"""


class Script(ExternalEngine):
    """An external engine whose 'program' is a shell script; it records nothing but the initial state."""

    name = "script"
    install = "nothing to install"
    cost = (0.0, 0.0)

    def __init__(self, tail="wait"):
        self.tail = tail

    def version(self):
        return "script 1"

    def write_inputs(self, scene, folder, dt, steps, record_every, **options):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "run.sh").write_text(LEADER.format(tail=self.tail))
        return {"script": folder / "run.sh"}

    def command(self, folder, **options):
        return ["/bin/sh", "run.sh"]

    def read(self, folder, scene, *, dt, steps, record_every, integrator, version, **options):
        t = recorded_steps(steps, record_every) * dt
        sp = scene.spheres
        x = np.repeat(sp.position[None], len(t), 0)
        return RunResult(engine=self.name, engine_version=version, integrator=integrator, dt=dt, steps=steps,
                         t=t, x=x, v=np.zeros_like(x), w=np.zeros(x.shape[:2]))


def _gone(pid: int, wait_s: float = 5.0) -> bool:
    """Whether process ``pid`` has ended (absent, or a zombie waiting for its parent)."""
    t_end = time.monotonic() + wait_s
    while True:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        if time.monotonic() > t_end:
            return False
        time.sleep(0.05)


def test_a_hung_engine_is_killed_at_its_limit_with_its_process_group(tmp_path):
    folder = tmp_path / "hung"
    t0 = time.monotonic()
    with pytest.raises(EngineError) as info:
        Script().run(_taut(), dt=1e-4, steps=10, run_dir=folder, time_limit=1.0)
    elapsed = time.monotonic() - t0
    msg = str(info.value)
    assert "time limit of 1 s" in msg and str(folder) in msg and info.value.run_dir == str(folder)
    assert "\n" not in msg
    assert elapsed < 10, elapsed
    assert folder.is_dir()  # a failed run keeps its folder
    for name in ("leader.pid", "child.pid"):
        pid = int((folder / name).read_text())
        assert _gone(pid), f"{name} {pid} outlived the time limit"


def test_a_descendant_in_its_own_session_is_killed_too(tmp_path):
    """A launcher whose child left the process group (setsid, as MPI launchers do) is still cleaned up."""
    folder = tmp_path / "escaped"
    eng = Script(tail="setsid sleep 300 &\necho $! > escaped.pid\nwait")
    with pytest.raises(EngineError, match="time limit"):
        eng.run(_taut(), dt=1e-4, steps=10, run_dir=folder, time_limit=1.0)
    assert _gone(int((folder / "escaped.pid").read_text()))


def test_the_time_limit_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(TIME_LIMIT_ENV, "0.5")
    with pytest.raises(EngineError, match="time limit of 0.5 s"):
        Script().run(_taut(), dt=1e-4, steps=10, run_dir=tmp_path / "env")
    pid = int((tmp_path / "env" / "child.pid").read_text())
    assert _gone(pid)
    monkeypatch.setenv(TIME_LIMIT_ENV, "soon")
    with pytest.raises(ParameterError, match=TIME_LIMIT_ENV):
        Script().run(_taut(), dt=1e-4, steps=10, run_dir=tmp_path / "bad")
    with pytest.raises(ParameterError, match="time_limit"):
        Script().run(_taut(), dt=1e-4, steps=10, run_dir=tmp_path / "bad", time_limit=-1)


def test_default_time_limit_grows_with_steps_and_spheres():
    eng = get_engine("liggghts")
    small, big = _taut(n=5), _taut(n=50)
    step_s, sphere_s = eng.cost
    assert eng.time_limit(small, 1000) == pytest.approx(START_S + SAFETY * 1000 * (step_s + 5 * sphere_s))
    assert eng.time_limit(big, 10**6) > eng.time_limit(small, 10**6) > eng.time_limit(small, 1000) >= START_S
    assert eng.time_limit(small, 1000, time_limit=7) == 7


def test_a_finished_engine_leaves_nothing_behind(tmp_path):
    """The script exits at once but leaves its sleeping child: the group is killed after the run;
    the folder is deleted after the successful read."""
    folder = tmp_path / "runs" / "quick"
    eng = Script(tail="exit 0")
    res = eng.run(_taut(), dt=1e-4, steps=4, record_every=2, run_dir=folder, keep_run=True)
    assert res.run_dir == str(folder) and res.t.tolist() == pytest.approx([0, 2e-4, 4e-4])
    assert _gone(int((folder / "child.pid").read_text()))
    res = eng.run(_taut(), dt=1e-4, steps=4, record_every=2, run_dir=tmp_path / "gone", keep_run=False)
    assert res.run_dir is None and not (tmp_path / "gone").exists()


def test_a_failing_engine_quotes_its_output_and_keeps_the_folder(tmp_path):
    eng = Script(tail="echo 'something broke' >&2\nexit 3")
    with pytest.raises(EngineError) as info:
        eng.run(_taut(), dt=1e-4, steps=4, run_dir=tmp_path / "failed", keep_run=False)
    assert "exit status 3" in str(info.value) and "something broke" in str(info.value)
    assert (tmp_path / "failed" / "run.sh").is_file()


def test_the_version_probe_has_a_time_limit(tmp_path):
    script = tmp_path / "probe.sh"
    script.write_text(LEADER.format(tail="wait"))
    with pytest.raises(EngineError, match="time limit of 0.5 s"):
        probe(["/bin/sh", str(script)], cwd=tmp_path, time_limit=0.5)
    assert _gone(int((tmp_path / "child.pid").read_text()))
    out = probe(["/bin/sh", "-c", "echo version 7"], time_limit=5)
    assert out.returncode == 0 and out.stdout.strip() == "version 7"


# -- bounded disk with a real engine ------------------------------------------------------------------------
@pytest.mark.liggghts
def test_run_folders_are_deleted_unless_kept(tmp_path, monkeypatch):
    lig = get_engine("liggghts")
    runs = tmp_path / "results" / "runs" / "liggghts"
    res = lig.run(_taut(), dt=1e-4, steps=20, record_every=10)
    assert res.run_dir is None and (not runs.exists() or not any(runs.iterdir()))
    res = lig.run(_taut(), dt=1e-4, steps=20, record_every=10, keep_run=True)
    assert res.run_dir and Path(res.run_dir).parent == runs and (Path(res.run_dir) / "in.fiberdem").is_file()
    monkeypatch.setenv(KEEP_RUNS_ENV, "1")
    res = lig.run(_taut(), dt=1e-4, steps=20, record_every=10)
    assert res.run_dir and Path(res.run_dir).is_dir()
    monkeypatch.delenv(KEEP_RUNS_ENV)
    named = tmp_path / "named"  # a folder the caller names is the caller's: kept
    assert lig.run(_taut(), dt=1e-4, steps=20, run_dir=named).run_dir == str(named) and named.is_dir()


@pytest.mark.liggghts
def test_cli_keep_run(tmp_path):
    import subprocess

    env = dict(os.environ, FIBERDEM_RESULTS=str(tmp_path / "res"))
    base = [sys.executable, "-m", "fiberdem.cli", "run", "taut-string", "--engine", "liggghts",
            "--set", "n_particles=7", "--json"]
    runs = tmp_path / "res" / "runs" / "liggghts"
    out = subprocess.run(base, capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert not runs.exists() or not any(runs.iterdir())
    out = subprocess.run(base + ["--keep-run"], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert len(list(runs.iterdir())) == 1


# -- the checks every external engine passes, once (each engine's own tests hold its physics) -------------
def _marked(engine, *values):
    return pytest.param(engine, *values, marks=getattr(pytest.mark, engine), id="-".join((engine,) + values))


#: the module attributes that name each adapter's program (each patched in turn to a missing path)
PROGRAMS = {"liggghts": ("EXECUTABLE",), "lammps": ("EXECUTABLE",), "yade": ("PYTHON", "YADE_PY")}


def _taut_case(engine):
    """A taut string of 5 spheres for 2 cycles, as ``engine`` runs it: (scene, plan)."""
    from fiberdem.benchmarks import get_benchmark

    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 5, "cycles": 2}, engine=engine)
    scene = b.build(p)
    return scene, b.plan(scene, p)


def _broken_deck(real):  # the LAMMPS family: an unknown fix style before the last command (the run)
    return lambda *a, **k: (lambda deck: deck[:-1] + [("fix", "bogus all no_such_fix_style")] + deck[-1:])(real(*a, **k))


#: how each engine is made to fail inside its run: (the function patched, its replacement, what the error
#: must quote, the prefix of the quoted line or None, the input file the kept folder holds, the logs of
#: which one holds the quoted text)
BREAKS = {
    "liggghts": ("build_deck", _broken_deck, "no_such_fix_style", "ERROR", "in.fiberdem",
                 ("log.fiberdem", "screen.fiberdem")),
    "lammps": ("build_deck", _broken_deck, "no_such_fix_style", "ERROR", "in.fiberdem",
               ("log.fiberdem", "screen.fiberdem")),
    "yade": ("build_script", lambda real: lambda *a, **k: real(*a, **k) + "\nraise RuntimeError('injected failure 4711')\n",
             "injected failure 4711", None, "script.py", ("yade.log",)),
}


@pytest.mark.parametrize(("engine", "attr"), [_marked(e, a) for e, attrs in PROGRAMS.items() for a in attrs])
def test_a_missing_engine_is_one_line_with_its_install_command(engine, attr, monkeypatch, tmp_path):
    import importlib

    from fiberdem.errors import EngineNotFoundError

    monkeypatch.setattr(importlib.import_module(f"fiberdem.engines.{engine}"), attr, str(tmp_path / "no" / "program"))
    eng = get_engine(engine)
    assert not eng.available()
    scene, plan = _taut_case(engine)
    with pytest.raises(EngineNotFoundError) as info:
        eng.run(scene, dt=plan["dt"], steps=10, run_dir=tmp_path / "run")
    msg = str(info.value)
    assert eng.install in msg and "\n" not in msg, msg
    assert not (tmp_path / "run").exists()  # refused before anything is written


@pytest.mark.parametrize("engine", [_marked(e) for e in BREAKS])
def test_an_engine_error_is_quoted_and_its_run_folder_kept(engine, monkeypatch, tmp_path):
    import importlib

    mod = importlib.import_module(f"fiberdem.engines.{engine}")
    name, breaking, quoted, prefix, inputs, logs = BREAKS[engine]
    cls = type(mod.ENGINE)  # the deck or script builder is the adapter class's static method
    monkeypatch.setattr(cls, name, staticmethod(breaking(getattr(cls, name))))
    scene, plan = _taut_case(engine)
    folder = tmp_path / "broken"
    with pytest.raises(EngineError) as info:
        get_engine(engine).run(scene, dt=plan["dt"], steps=10, run_dir=folder, keep_run=False)
    err = info.value
    assert quoted in str(err) and (prefix is None or err.quote.startswith(prefix)), str(err)
    assert err.run_dir == str(folder) and str(folder) in str(err) and (folder / inputs).is_file()
    assert any(quoted in (folder / f).read_text(errors="replace") for f in logs if (folder / f).exists())


@pytest.mark.parametrize("engine", [_marked(e) for e in ("liggghts", "yade", "lammps")])
def test_reference_inputs_regenerate_identically(engine, tmp_path):
    """Every file of reference_inputs/<engine>/ is what the adapter writes today, and no case is missing or
    extra (the cases: :func:`fiberdem.benchmarks.reference_cases`)."""
    from fiberdem.benchmarks import reference_cases, write_reference_inputs
    from fiberdem.paths import REFERENCE_INPUTS

    write_reference_inputs(engine, tmp_path)
    ref = REFERENCE_INPUTS / engine
    folders = sorted(case[0] for case in reference_cases(engine))
    assert sorted(p.name for p in tmp_path.iterdir()) == folders == sorted(p.name for p in ref.iterdir())
    for name in folders:
        new = sorted(p.name for p in (tmp_path / name).iterdir())
        assert new == sorted(p.name for p in (ref / name).iterdir()), name
        for f in new:
            assert (tmp_path / name / f).read_text() == (ref / name / f).read_text(), (
                f"reference_inputs/{engine}/{name}/{f} is stale: regenerate with `make reference-inputs`")


@pytest.mark.parametrize("engine", [_marked(e) for e in ("liggghts", "lammps")])
def test_a_truncated_dump_is_an_output_error(engine, tmp_path):
    """The LAMMPS family's dump (fiberdem.engines._deck.read_dump): the records of a run read back to its
    result exactly; a dump cut short, or missing, is an OutputError."""
    from fiberdem.engines import _deck
    from fiberdem.errors import OutputError

    scene, plan = _taut_case(engine)
    result = get_engine(engine).run(scene, dt=plan["dt"], steps=20, record_every=5, run_dir=tmp_path / "ok")
    dump = tmp_path / "ok" / _deck.DUMP
    steps, values = _deck.read_dump(dump, scene.n_spheres)
    assert steps.tolist() == [0, 5, 10, 15, 20] and values.shape == (5, scene.n_spheres, 6)
    np.testing.assert_array_equal(values[:, :, 1:3], result.x)
    cut = tmp_path / "cut.dump"
    cut.write_text(dump.read_text()[:-40])
    with pytest.raises(OutputError, match="truncated"):
        _deck.read_dump(cut, scene.n_spheres)
    with pytest.raises(OutputError, match="wrote no dump"):
        _deck.read_dump(tmp_path / "missing.dump", scene.n_spheres, engine=engine)
