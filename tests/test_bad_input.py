"""The bad-input corpus: every value a user can get wrong on the command line, in a sweep file or in a
scene file is refused with one line on stderr that names it, exit status 2, no traceback, and
nothing is run. Each entry is (input, the name the message must hold); the "Bad input and faults"
table of docs/bad-input.md lists the same corpus with its messages (``python tests/test_bad_input.py``
prints it).

Fast: the refusals come before any run, so the command line is called in this process
(:func:`fiberdem.cli.main`); a few entries also go through the installed ``fiberdem`` script.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from fiberdem import paths
from fiberdem.cli import main
from fiberdem.errors import ParameterError

REPO = Path(__file__).resolve().parent.parent

#: ``fiberdem run <benchmark> --set ...`` (and other arguments): (argv, the name in the message)
CLI = [
    # rigid-impact: ranges (Table 1 scale; see each Param), types, unknown names
    ("run rigid-impact --set particle_mass=1e-300", "particle_mass"),
    ("run rigid-impact --set particle_mass=-1", "particle_mass"),
    ("run rigid-impact --set particle_mass=1e9", "particle_mass"),
    ("run rigid-impact --set max_overlap=1e-300", "max_overlap"),
    ("run rigid-impact --set max_overlap=0.9", "max_overlap"),
    ("run rigid-impact --set diameter=1e300", "diameter"),
    ("run rigid-impact --set diameter=0", "diameter"),
    ("run rigid-impact --set velocity=-1e300", "velocity"),
    ("run rigid-impact --set velocity=2", "velocity"),
    ("run rigid-impact --set velocity=0", "velocity"),
    ("run rigid-impact --set restitution=0", "restitution"),
    ("run rigid-impact --set restitution=1.5", "restitution"),
    ("run rigid-impact --set angle_deg=90", "angle_deg"),
    ("run rigid-impact --set angle_deg=-5", "angle_deg"),
    ("run rigid-impact --set run_time=1e9", "run_time"),
    ("run rigid-impact --set run_time=-1", "run_time"),
    ("run rigid-impact --set n_particles=1000000", "n_particles"),
    ("run rigid-impact --set n_particles=1000000000", "n_particles"),
    ("run rigid-impact --set n_particles=1", "n_particles"),
    ("run rigid-impact --set n_particles=5.5", "n_particles"),
    ("run rigid-impact --set damping_mass=fiber", "damping_mass"),
    ("run rigid-impact --set tensile=sticky", "tensile"),
    ("run rigid-impact --set member=cube", "member"),
    ("run rigid-impact --set integrator=rk4", "integrator"),
    ("run rigid-impact --set angle=30", "angle"),
    ("run rigid-impact --set velocity=fast", "velocity"),
    ("run rigid-impact --set velocity=nan", "velocity"),
    ("run rigid-impact --set velocity=-inf", "velocity"),
    ("run rigid-impact --set restitution=0x1", "restitution"),
    ("run rigid-impact --set restitution=9_0", "restitution"),
    ("run rigid-impact --set diameter=", "diameter"),
    # taut-string
    ("run taut-string --set n_particles=13.7", "n_particles"),
    ("run taut-string --set n_particles=13.0", "n_particles"),
    ("run taut-string --set n_particles=1e3", "n_particles"),
    ("run taut-string --set n_particles=true", "n_particles"),
    ("run taut-string --set n_particles=2", "n_particles"),
    ("run taut-string --set n_particles=1000000", "n_particles"),
    ("run taut-string --set n_particles=-25", "n_particles"),
    ("run taut-string --set n_particles=1_000", "n_particles"),
    ("run taut-string --set mode=1.9", "mode"),
    ("run taut-string --set mode=0", "mode"),
    ("run taut-string --set mode=30", "mode"),
    ("run taut-string --set length=1e300", "length"),
    ("run taut-string --set length=1e-300", "length"),
    ("run taut-string --set length=-1", "length"),
    ("run taut-string --set tension=-10", "tension"),
    ("run taut-string --set tension=0", "tension"),
    ("run taut-string --set tension=1e300", "tension"),
    ("run taut-string --set linear_density=1e300", "linear_density"),
    ("run taut-string --set linear_density=0", "linear_density"),
    ("run taut-string --set axial_stiffness=0", "axial_stiffness"),
    ("run taut-string --set axial_stiffness=1e300", "axial_stiffness"),
    ("run taut-string --set amplitude=0.6", "amplitude"),
    ("run taut-string --set amplitude=0", "amplitude"),
    ("run taut-string --set mode=3 --set amplitude=0.3", "amplitude"),
    ("run taut-string --set cycles=1e9", "cycles"),
    ("run taut-string --set cycles=1", "cycles"),
    ("run taut-string --set cycles=many", "cycles"),
    ("run taut-string --set dt=1e-300", "steps"),
    ("run taut-string --set dt=0", "dt"),
    ("run taut-string --set dt=-1e-4", "dt"),
    ("run taut-string --set dt=0.01", "dt"),
    ("run taut-string --set dt=abc", "dt"),
    ("run taut-string --set dt_fraction=0.5", "dt_fraction"),
    ("run taut-string --set dt_fraction=0", "dt_fraction"),
    ("run taut-string --set dt_fraction=1e-12", "steps"),
    ("run taut-string --set dt=0.0001 --set dt_fraction=0.05", "dt_fraction"),
    ("run taut-string --set n_particles=13 --set n_particles=25", "n_particles"),
    ("run taut-string --set n_particles", "--set"),
    ("run taut-string --set =5", "parameter"),
    ("run taut-string --set n_particle=13", "n_particle"),
    ("run taut-string --set gravity=9.81", "gravity"),
    ("run taut-string --engine nosuch", "nosuch"),
    ("run taut-string --set ranks=2", "ranks"),
    ("run taut-string --set n_particles=13\nfoo=1", "--set"),  # a line break: not the rest dropped
    ("run taut-string --set n_particles=13\rcycles=3", "--set"),
    ("run taut-string --set n\x1b[2Jparticles=13", "'n\\x1b[2Jparticles'"),  # quoted: no escape sequence
    ("run taut\nstring", "'taut\\nstring'"),  # quoted: no second line
    ("run taut-string --engine nat\nive", "'nat\\nive'"),
    # hanging-chain
    ("run hanging-chain --set length=1e-300", "length"),
    ("run hanging-chain --set gravity=1e-300", "gravity"),
    ("run hanging-chain --set gravity=0", "gravity"),
    ("run hanging-chain --set gravity=-9.81", "gravity"),
    ("run hanging-chain --set gravity=1e6", "gravity"),
    ("run hanging-chain --set mode=9", "mode"),
    ("run hanging-chain --set mode=2.5", "mode"),
    ("run hanging-chain --set n_particles=5000", "n_particles"),
    ("run hanging-chain --set amplitude=0.2", "amplitude"),
    ("run hanging-chain --set axial_stiffness=1", "axial_stiffness"),
    ("run hanging-chain --set linear_density=1e300", "linear_density"),
    ("run hanging-chain --set length_convention=middle", "length_convention"),
    ("run hanging-chain --set cycles=1e5", "cycles"),
    ("run hanging-chain --set cycles=inf", "cycles"),
    # other commands
    ("run nosuch-benchmark", "nosuch-benchmark"),
    ("run taut_string", "taut_string"),
    ("study run nosuch-sweep", "nosuch-sweep"),
    ("study run taut-string --jobs 0", "--jobs"),
    ("study run taut-string --jobs x", "--jobs"),
    ("study run taut-string --executor ray", "--executor"),
    ("study run taut-string --engine nosuch", "--variant/--engine"),
    ("compare examples/two-spheres.toml --engines ", "--engines"),  # an empty list is not every engine
    ("compare examples/two-spheres.toml --engines ,", "--engines"),
    ("stability --quick --engines ", "--engines"),
    ("tradeoff run --quick --engines ", "--engines"),
    # the exact chain solve's cost, counted before the run (fiberdem/benchmarks/_budget.py): axial modes
    # 9.2e4 (length) and 2.9e7 (linear_density) times faster than the mode followed
    ("run hanging-chain --set length=0.0001", "reference solve"),
    ("run hanging-chain --set linear_density=1e-09", "reference solve"),
]

#: sweep files ``fiberdem/sweeps/bad.toml``, each a change of :data:`SWEEP` (a valid tiny sweep):
#: (old text, new text, the key path in the message)
SWEEP = """benchmark = "taut-string"
title = "bad"
engines = []
[params]
cycles = 3
[grid]
n_particles = [5, 7]
[variants.native]
[analytic.grid]
amplitude = { start = 0.01, stop = 0.1, num = 3, scale = "log" }
"""
SWEEPS = [
    ("[params]\ncycles = 3", 'params = "oops"', "params"),
    ("engines = []", "engines = []\nvariants = { native = 5 }", "variants.native"),
    ("num = 3, scale", 'step = "x", scale', "analytic.grid.amplitude"),
    ('num = 3, scale = "log"', "step = 1e-10", "analytic.grid.amplitude"),
    ('num = 3, scale = "log"', "num = 1000000000", "analytic.grid.amplitude"),
    ('num = 3, scale = "log"', "num = 2.5", "analytic.grid.amplitude.num"),
    ('num = 3, scale = "log"', "num = true", "analytic.grid.amplitude.num"),
    ('num = 3, scale = "log"', 'num = 3, scale = "cubic"', "analytic.grid.amplitude.scale"),
    ('num = 3, scale = "log"', "num = 3, stepp = 1", "stepp"),
    ("start = 0.01", 'start = "0.01"', "analytic.grid.amplitude.start"),
    ("n_particles = [5, 7]", 'n_particles = ["13"]', "grid.n_particles[0]"),
    ("n_particles = [5, 7]", "n_particles = [5, 5]", "grid.n_particles[1]"),
    ("n_particles = [5, 7]", "n_particles = []", "grid.n_particles"),
    ("n_particles = [5, 7]", "n_particles = [5.5]", "n_particles"),
    ("n_particles = [5, 7]", "n_particles = [true]", "grid.n_particles[0]"),
    ("n_particles = [5, 7]", "n_particles = 5", "grid.n_particles"),
    ("n_particles = [5, 7]", "n_particles = { start = 5, stop = 1000000, step = 1 }", "grid.n_particles"),
    ("n_particles = [5, 7]", "n_particles = [5, 7]\namplitude = { start = 0.0001, stop = 0.4, step = 0.0001 }\n"
     "mode = [1, 2, 3]\ncycles_ = [1]", "cycles_"),
    ("n_particles = [5, 7]", "n_particles = [5, 7]\nmode = { start = 1, stop = 400, step = 1 }\n"
     "amplitude = { start = 0.001, stop = 0.4, num = 400 }", "grid"),
    ("cycles = 3", "cycles = true", "params.cycles"),
    ("cycles = 3", 'cycles = "3"', "params.cycles"),
    ("cycles = 3", "cycles = 3\nn_particles = 9", "params.n_particles"),
    ("cycles = 3", "cycles = 1", "cycles"),
    ("cycles = 3", "cycles = 3\ndt = 1e-4\ndt_fraction = 0.05", "dt_fraction"),
    ("cycles = 3", "cycles = 3\nmode = 1.9", "mode"),
    ("[variants.native]", '[variants.native]\nparams = { n_particles = 9 }', "variants.native.params.n_particles"),
    ("[variants.native]", '[variants.native]\nparams = { integrator = 5 }', "variants.native.params.integrator"),
    ("[variants.native]", '[variants.native]\nparams = "x"', "variants.native.params"),
    ("[variants.native]", "[variants.native]\ncolour = 1", "colour"),
    ("[variants.native]", "[variants.nosuch]", "nosuch"),
    ("engines = []", 'engines = ["nosuch"]', "nosuch"),
    ("engines = []", 'engines = "native"', "engines"),
    ('benchmark = "taut-string"', 'benchmark = "taut_string"', "taut_string"),
    ('benchmark = "taut-string"', "benchmark = 5", "benchmark"),
    ('title = "bad"', "title = 5", "title"),
    ('title = "bad"', 'title = "bad"\ncpu_time = "yes"', "cpu_time"),
    ('title = "bad"', 'title = "bad"\nsweep_name = "x"', "sweep_name"),
    ("[params]", "[params\n", "sweep file"),
    ("[analytic.grid]", "[quick]\ngrid = 5\n[analytic.grid]", "quick"),
    ("[analytic.grid]", "[quick.grid]\nmode = [1]\n[analytic.grid]", "quick.grid.mode"),
    ("[analytic.grid]", '[figure]\nx = "mode"\n[analytic.grid]', "figure.x"),
    ("[analytic.grid]", '[figure]\ny = "mode"\n[analytic.grid]', "figure"),
    ('title = "bad"', 'title = "bad"\na = ' + "[" * 100000 + "]" * 100000, "sweep file"),  # was a RecursionError
    ("cycles = 3", "cycles = 1" + "0" * 5000, "sweep file"),  # was a ValueError traceback
]

#: scene files for ``fiberdem simulate``: (a change of examples/two-spheres.toml, the name in the message)
SCENES = [
    (("[run]", "[run]\ndt = -1"), "dt"),
    (("[run]", "[run]\nsteps = 2.5"), "steps"),
    (("[run]", "[run]\nintegrator = \"rk4\""), "integrator"),
    (("[run]", "[run]\nbogus = 1"), "bogus"),
    (("duration = 0.25", "duration = \"1\""), "duration"),
    (("duration = 0.25", "duration = true"), "duration"),
    (("duration = 0.25", "duration = 1e300"), "duration"),
    (("dt_fraction = 0.1", "dt_fraction = 0.9"), "dt_fraction"),
    (("stiffness = 1.0e4", "stiffness = -1.0e4"), "stiffness"),
    (("restitution = 0.7", "restitution = 2"), "restitution"),
    (("tensile = \"cutoff\"", "tensile = \"glue\""), "tensile"),
    (("duration = 0.25", "steps = 50.0"), "run.steps"),  # an integer is written as one, as in benchmarks
    (("duration = 0.25", "steps = 1" + "0" * 400), "run.steps"),  # beyond 2^53: before float() overflows
    (("duration = 0.25", "steps = 1" + "0" * 5000), "4300 digits"),  # beyond what Python reads
    (("[[walls]]", "[[rows]]\nstart = [1.0, 1.0]\nend = [2.0, 1.0]\nn_particles = 1e7\nradius = 1e-3\nmass = 1e-3\n\n"
      "[[walls]]"), "rows[0].n_particles"),
    (("[[walls]]", "[[rows]]\nstart = [1.0, 1.0]\nend = [2.0, 1.0]\nn_particles = 13.0\nradius = 1e-3\nmass = 1e-3\n\n"
      "[[walls]]"), "rows[0].n_particles"),
    (("[[walls]]", "[[rows]]\nstart = [1.0, 1.0]\nend = [2.0, 1.0]\nn_particles = 10000000000\nradius = 1e-3\n"
      "mass = 1e-3\n\n[[walls]]"), "rows[0].n_particles"),  # counted against the memory budget before it is built
    (("[[walls]]", "[[fibers]]\nkind = \"flexible\"\nstart = [1.0, 1.0]\nend = [2.0, 1.0]\n"
      "n_particles = 1000000000000\nlinear_density = 0.01\naxial_rigidity = 200.0\n\n[[walls]]"),
     "fibers[0].n_particles"),
    (("title = \"two spheres dropped onto a plate\"", "\"a\\nb\" = 1"), "'a\\nb'"),  # a key is quoted
    (("title = \"two spheres dropped onto a plate\"", "\"a\\u001b[31mb\" = 1"), "'a\\x1b[31mb'"),
    (("a = 1", "a = 1"), "nested too deeply"),
]

#: beam-formulation scene files: (a change of examples/clamped-and-pinned-beam.toml, the key path in the message)
_BEAM_ROW = "[[beams]]\ni = 0\nj = 1\nbending = 0.1\nshear = 1.0e3\nlength = 0.01\nrest_direction = 0.0\n\n[run]"
BEAM_SCENES = [
    (('bending_model = "beam"', 'bending_model = "baem"'), "fibers[0].bending_model"),
    (('bending_model = "beam"\nfixed = "start"\npinned', 'bending_model = "angle"\nfixed = "start"\npinned'),
     "fibers[1].pinned"),
    (("bending_stiffness = 1.0e-3    # N m^2 (EI)\n", "bending_stiffness = 0.0\n"), "fibers[1].pinned"),
    (('fixed = "start"\npinned = "start"', 'fixed = "end"\npinned = "start"'), "fibers[1].pinned"),
    (('pinned = "start"', "pinned = [0, 21]"), "fibers[1].pinned"),
    (('pinned = "start"', "pinned = true"), "fibers[1].pinned"),
    (("bending_stiffness = 1.0e-3", "bending_stiffness = -1.0e-3"), "fibers[0].bending_stiffness"),
    (("[run]", _BEAM_ROW.replace("bending = 0.1", "bending = -0.1")), "beams[0].bending"),
    (("[run]", _BEAM_ROW.replace("shear = 1.0e3", "shear = 0")), "beams[0].shear"),
    (("[run]", _BEAM_ROW.replace("j = 1", "j = 42")), "beams[0].j"),
    (("[run]", _BEAM_ROW.replace("j = 1", "j = -1")), "beams[0].j"),
    (("[run]", _BEAM_ROW.replace("rest_direction = 0.0", 'rest_direction = "east"')), "beams[0].rest_direction"),
]

#: ``fiberdem simulate examples/two-spheres.toml --set ...``: (the --set values, the name in the message)
SETS = [
    (["contact.stiffness=1e307"], "contact.stiffness"),  # k/m would overflow
    (["contact.stiffness=1e308"], "contact.stiffness"),
    (["contact.stiffness=1e31"], "contact.stiffness"),
    (["spheres[0].radius=1e300"], "spheres[0].radius"),  # m r^2 would overflow
    (["spheres[0].radius=1e-300"], "spheres[0].radius"),  # m r^2 would underflow to 0
    (["spheres[0].mass=1e-300"], "spheres[0].mass"),
    (["spheres[0].position=[1e308, 0]"], "spheres[0].position"),  # the contact search's distances overflow
    (["walls[0].normal=[1e308, 1e308]"], "walls[0].normal"),  # was normalised to [0, 0]
    (["gravity=[0, -1e300]"], "gravity"),
    (["run.duration=1e-300"], "run.duration"),
    (["run.duration=1e-10"], "run.duration"),  # shorter than one step: was rounded up to one
    (["run.duration=0x10"], "run.duration"),  # TOML's hexadecimal: was 16
    (["run.duration=1_0"], "run.duration"),  # TOML's digit separator: was 10
    (["spheres[1].velocity=[0x1, 0]"], "spheres[1].velocity"),
    (["run.record_every=100000"], "run.record_every"),  # past the end: the first state was taken for the last
    (["run.record_interval=1"], "run.record_interval"),
    (["run.duration=0.25\nrun.dt=1"], "--set"),  # a line break: not the rest dropped
    (["run.\x1b[31mx=1"], "--set"),
    (["run.b\nad=1"], "--set"),
]

#: outputs a run may not write, in a folder holding ``scene.toml`` and ``scene.json`` (the example),
#: a file ``afile`` and a folder ``adir.csv``: (argv, environment, the name in the message); the
#: refusal comes before the run and nothing is written
OUTPUTS = [
    ("simulate scene.json --out scene.csv", {}, "--out (its summary .json)"),  # the summary over the input
    ("simulate scene.toml --out adir.csv", {}, "--out"),
    ("simulate scene.toml --out afile/x.csv", {}, "--out"),
    ("simulate scene.toml --out afile/sub/x.csv", {}, "--out"),
    ("simulate scene.toml --out /proc/x.csv", {}, "--out"),
    ("run taut-string --run-dir afile", {}, "--run-dir"),
    ("run taut-string --run-dir afile/sub", {}, "--run-dir"),
    ("simulate scene.toml", {"FIBERDEM_RESULTS": "afile"}, "$FIBERDEM_RESULTS"),
    ("run taut-string", {"FIBERDEM_RESULTS": "afile/results"}, "$FIBERDEM_RESULTS"),
]


def _output_world(folder: Path) -> dict:
    """The files of :data:`OUTPUTS` in ``folder``: {name: content} of every file made."""
    import json
    import tomllib

    text = (REPO / "examples" / "two-spheres.toml").read_text()
    (folder / "scene.toml").write_text(text)
    (folder / "scene.json").write_text(json.dumps(tomllib.loads(text)))
    (folder / "afile").write_text("a file\n")
    (folder / "adir.csv").mkdir()
    return _snapshot(folder)


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def _sweep_text(old: str, new: str) -> str:
    assert old in SWEEP, old
    text = SWEEP.replace(old, new, 1)
    # a top-level `variants = ...` replaces the [variants.native] table
    return text.replace("[variants.native]\n", "") if "\nvariants = " in text else text


def _scene_text(old: str, new: str, example: str = "two-spheres") -> str:
    if old == new == "a = 1":  # a file nested beyond Python's recursion limit
        return "a = " + "[" * 100000 + "]" * 100000 + "\n"
    text = (REPO / "examples" / f"{example}.toml").read_text()
    assert old in text, old
    return text.replace(old, new, 1)


def _refused(argv, capsys) -> str:
    """Run ``fiberdem argv`` here: exit status 2, one line on stderr beginning ``fiberdem``, returned."""
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, (argv, rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fiberdem") and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def results(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    monkeypatch.delenv("FIBERDEM_ALLOW_LARGE", raising=False)
    return tmp_path


@pytest.mark.parametrize("argv, name", CLI, ids=[a for a, _ in CLI])
def test_command_line(argv, name, results, capsys):
    line = _refused(argv.split(" "), capsys)
    assert name in line
    assert not (results / "results" / "runs").exists()  # nothing was run


def _short_label(text: str, limit: int = 150) -> str:
    return text if len(text) <= limit else text[:40] + f"... ({len(text)} characters)"


@pytest.mark.parametrize("old, new, name", SWEEPS, ids=[_short_label(n) for _, n, _ in SWEEPS])
def test_sweep_file(old, new, name, results, monkeypatch, capsys):
    folder = results / "sweeps"
    folder.mkdir()
    (folder / "bad.toml").write_text(_sweep_text(old, new))
    monkeypatch.setattr(paths, "SWEEPS", folder)
    line = _refused(["study", "run", "bad"], capsys)
    assert name in line and "bad.toml" in line
    assert not (results / "results" / "raw").exists()


def _scene_label(change) -> str:
    """The changed line of a :data:`SCENES` entry, at most 70 characters."""
    if change[0] == change[1] == "a = 1":
        return "a = [[[...]]] (nested 1e5 deep)"
    line = change[1].split("\n")[-1] if not change[1].endswith("[[walls]]") else \
        next(ln for ln in change[1].split("\n") if "n_particles" in ln)
    return line if len(line) <= 70 else line[:60] + f"... ({len(line)} characters)"


@pytest.mark.parametrize("change, name", SCENES, ids=[_scene_label(c) for c, _ in SCENES])
def test_scene_file(change, name, results, capsys):
    path = results / "scene.toml"
    path.write_text(_scene_text(*change))
    line = _refused(["simulate", str(path)], capsys)
    assert name in line


def _beam_label(new: str) -> str:
    """The line of a beam change that is not in the example or in the valid beam row."""
    valid = set(_scene_text("[run]", _BEAM_ROW, "clamped-and-pinned-beam").splitlines())
    return next(line for line in new.splitlines() if line not in valid)


@pytest.mark.parametrize("change, name", BEAM_SCENES, ids=[_beam_label(c[1]) for c, _ in BEAM_SCENES])
def test_beam_scene_file(change, name, results, capsys):
    path = results / "scene.toml"
    path.write_text(_scene_text(*change, example="clamped-and-pinned-beam"))
    line = _refused(["simulate", str(path)], capsys)
    assert f"`{name}`" in line and "scene.toml" in line
    assert not (results / "results").exists()  # nothing was run or written


@pytest.mark.parametrize("sets, name", SETS, ids=[" ".join(v) for v, _ in SETS])
def test_scene_file_override(sets, name, results, capsys):
    argv = ["simulate", str(REPO / "examples" / "two-spheres.toml")]
    for v in sets:
        argv += ["--set", v]
    line = _refused(argv, capsys)
    assert name in line
    assert line.isprintable()  # what it echoes is quoted: no control character reaches the terminal
    assert not (results / "results").exists()  # nothing was run or written


@pytest.mark.parametrize("argv, env, name", OUTPUTS, ids=[a for a, _, _ in OUTPUTS])
def test_an_output_path_is_refused_before_the_run(argv, env, name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    before = _output_world(tmp_path)
    line = _refused(argv.split(" "), capsys)
    assert f"`{name}`" in line
    assert _snapshot(tmp_path) == before  # nothing written: the inputs as they were, no new file or folder


#: JSON scene files (the example as JSON, changed): (label, the change of the JSON text, the name in the message)
JSON_SCENES = [
    ("a key given twice", ('"run": {', '"run": {"steps": 1}, "run": {'), "`run`"),  # was: the last won
    ("steps = 50.0", ('"duration": 0.25', '"steps": 50.0'), "run.steps"),
    ("n_particles = 13.0", ('"walls": [', '"rows": [{"start": [1.0, 1.0], "end": [2.0, 1.0], "n_particles": 13.0, '
                            '"radius": 0.001, "mass": 0.001}], "walls": ['), "rows[0].n_particles"),
    ("an integer of 5000 digits", ('"duration": 0.25', '"steps": 1' + "0" * 5000), "4300 digits"),
    ("nested 1e5 deep", ('"title"', '"a": ' + "[" * 100000 + "]" * 100000 + ', "title"'), "nested too deeply"),
]


def _json_text(old: str, new: str) -> str:
    import json
    import tomllib

    text = json.dumps(tomllib.loads((REPO / "examples" / "two-spheres.toml").read_text()))
    assert old in text, old
    return text.replace(old, new, 1)


@pytest.mark.parametrize("change, name", [(c, n) for _, c, n in JSON_SCENES], ids=[k for k, _, _ in JSON_SCENES])
def test_json_scene_file(change, name, results, capsys):
    path = results / "scene.json"
    path.write_text(_json_text(*change))
    line = _refused(["simulate", str(path)], capsys)
    assert name in line and "scene.json" in line
    assert not (results / "results").exists()  # nothing was run or written


def test_the_corpus_has_at_least_200_values():
    assert len(CLI) + len(SWEEPS) + len(SCENES) + len(BEAM_SCENES) + len(SETS) + len(OUTPUTS) + len(JSON_SCENES) >= 200


def test_the_cost_budget_has_an_opt_in(results, monkeypatch, capsys):
    from fiberdem.benchmarks import check_cost, get_benchmark

    bench = get_benchmark("taut-string")
    p = bench.resolve({"cycles": 1000})
    scene = bench.build(p)
    plan = bench.plan(scene, p)
    monkeypatch.setenv("FIBERDEM_MAX_STEPS", "1000")
    line = _refused(["run", "taut-string", "--set", "cycles=1000"], capsys)
    assert "`steps`" in line and "cycles = 1000" in line and "--allow-large" in line
    assert check_cost(scene, plan, {}, allow_large=True)["steps"] == plan["steps"]
    monkeypatch.setenv("FIBERDEM_MAX_MEMORY", "1e3")
    monkeypatch.delenv("FIBERDEM_MAX_STEPS")
    line = _refused(["run", "taut-string"], capsys)
    assert "`memory`" in line and "half this machine's RAM" in line


def test_the_reference_solve_budget_has_an_opt_in_and_counts_the_measured_solve():
    from fiberdem.benchmarks import _budget, get_benchmark

    bench = get_benchmark("hanging-chain")
    p = bench.resolve({"length": 1e-4})
    scene = bench.build(p)
    period = bench.reference_linear(p)["period"]
    with pytest.raises(ParameterError, match="reference solve"):
        _budget.check_chain_solve(scene, period, p["cycles"], {"length": 1e-4})
    assert _budget.check_chain_solve(scene, period, p["cycles"], allow_large=True) > _budget.MAX_CHAIN_SOLVE_WORK
    # the default case's estimate bounds its solve from above: measured 1.27e5 right-hand sides a period
    # (N = 25, 24 free particles; chain_signal's nfev), 1.27e5 x 10.5 x 24 = 3.2e7
    p = bench.resolve({})
    work = _budget.chain_solve_work(bench.build(p), bench.reference_linear(p)["period"], p["cycles"])
    assert 3.2e7 <= work <= 3 * 3.2e7


def test_valid_values_are_not_reinterpreted():
    from fiberdem.benchmarks import get_benchmark

    bench = get_benchmark("taut-string")
    p = bench.resolve({"n_particles": "13", "amplitude": "1e-2", "mode": 2, "cycles": 3})
    assert (p["n_particles"], p["amplitude"], p["mode"], p["cycles"]) == (13, 0.01, 2, 3.0)
    assert isinstance(p["n_particles"], int) and isinstance(p["cycles"], float)
    assert bench.resolve({"dt": "auto", "dt_fraction": 0.05})["dt_fraction"] == 0.05  # dt unset: no conflict


@pytest.mark.parametrize("benchmark", ["taut-string", "hanging-chain", "stiff-string", "cantilever-modes"])
def test_the_documented_minimum_of_cycles_runs(benchmark, results):
    from fiberdem.benchmarks import get_benchmark, run_case

    low = next(p.low for p in get_benchmark(benchmark).params if p.name == "cycles")
    assert low == 2.0  # the range `fiberdem list` states
    case = run_case(benchmark, cycles=low)  # a bound that is documented runs (it was refused: too few crossings)
    # two periods read the period as the default runs do: measured -9.2e-4 .. +6.9e-4 against the
    # continuum reference (the discretisation error of the default sizes), within 2e-3
    assert abs(case["rel_error"]["period"]) < 2e-3


@pytest.mark.parametrize("argv, name", [CLI[0], CLI[31], CLI[66]])
def test_through_the_installed_script(argv, name, tmp_path):
    exe = Path(sys.executable).with_name("fiberdem")
    env = {**os.environ, "FIBERDEM_RESULTS": str(tmp_path)}
    out = subprocess.run([str(exe), *argv.split(" ")], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in out.stderr


if __name__ == "__main__":  # the table of docs/bad-input.md: input -> message
    import contextlib
    import io
    import tempfile

    def message(argv, sweep=None, scene=None):
        with tempfile.TemporaryDirectory() as tmp:
            os.environ["FIBERDEM_RESULTS"] = tmp
            if sweep is not None:
                (Path(tmp) / "bad.toml").write_text(sweep)
                paths.SWEEPS = Path(tmp)
            if scene is not None:
                (Path(tmp) / "scene.toml").write_text(scene)
                argv = argv + [str(Path(tmp) / "scene.toml")]
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                try:
                    main(argv)
                except SystemExit:
                    pass
            return err.getvalue().strip().replace(tmp, "...")

    def cell(text):
        return text.replace("|", "\\|").replace("\n", " ")

    def output_message(argv, env):
        with tempfile.TemporaryDirectory() as tmp:
            here = os.getcwd()
            os.chdir(tmp)
            saved = dict(os.environ)
            os.environ["FIBERDEM_RESULTS"] = str(Path(tmp) / "results")
            os.environ.update(env)
            _output_world(Path(tmp))
            err = io.StringIO()
            try:
                with contextlib.redirect_stderr(err):
                    main(argv)
            finally:
                os.chdir(here)
                os.environ.clear()
                os.environ.update(saved)
            return err.getvalue().strip().replace(str(Path(tmp).resolve()), "...").replace(tmp, "...")

    print("| input | message |\n|---|---|")
    for argv, _ in CLI:
        print(f"| `fiberdem {cell(argv)}` | {cell(message(argv.split(' ')))} |")
    for old, new, _ in SWEEPS:
        text = message(["study", "run", "bad"], sweep=_sweep_text(old, new))
        print(f"| sweep file: `{cell(_short_label(new))}` | {cell(text)} |")
    for change, _ in SCENES:
        print(f"| scene file: `{cell(_scene_label(change))}` | "
              f"{cell(message(['simulate'], scene=_scene_text(*change)))} |")
    for sets, _ in SETS:
        argv = ["simulate", str(REPO / "examples" / "two-spheres.toml")] + [a for v in sets for a in ("--set", v)]
        shown = " ".join(f"--set {v!r}" if not v.isprintable() or " " in v else f"--set {v}" for v in sets)
        print(f"| `fiberdem simulate examples/two-spheres.toml {cell(shown)}` | "
              f"{cell(message(argv).replace(str(REPO) + '/', ''))} |")
    for label, change, _ in JSON_SCENES:
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "scene.json").write_text(_json_text(*change))
            os.environ["FIBERDEM_RESULTS"] = tmp
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                main(["simulate", str(Path(tmp) / "scene.json")])
            print(f"| JSON scene file: {cell(label)} | {cell(err.getvalue().strip().replace(tmp, '...'))} |")
    for argv, env, _ in OUTPUTS:
        envs = "".join(f"{k}={v} " for k, v in env.items())
        print(f"| `{envs}fiberdem {cell(argv)}` | {cell(output_message(argv.split(' '), env))} |")
    for change, _ in BEAM_SCENES:
        print(f"| beam scene file: `{cell(_beam_label(change[1]))}` | "
              f"{cell(message(['simulate'], scene=_scene_text(*change, example='clamped-and-pinned-beam')))} |")
