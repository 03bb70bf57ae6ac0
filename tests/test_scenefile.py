"""Scene files: exact round trips of every benchmark's scene, the generators against the scene's own
builders and the parameter rules, ``--set``, ``fiberdem simulate``'s outputs, the schema reference
in docs/scene-files.md, and the corpus of bad files (one line naming file and key, exit 2, nothing written)."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fiberdem import physics, run, scenefile, simulate
from fiberdem.benchmarks import benchmark_names, get_benchmark
from fiberdem.cli import main
from fiberdem.engines import get_engine
from fiberdem.scene import Scene

ROOT = Path(__file__).resolve().parent.parent

BASE = """\
title = "base"
gravity = [0.0, -9.81]

[[fibers]]
kind = "flexible"
start = [0.0, 0.5]
end = [0.4, 0.5]
n_particles = 5
particle_mass = 0.01
axial_rigidity = 100.0
fixed = "start"

[[fibers]]
kind = "rigid"
center = [0.0, 0.2]
angle_deg = 90.0
n_particles = 3
diameter = 0.02
particle_mass = 0.01

[[fibers]]
kind = "flexible"
shape = "arc"
center = [0.5, 0.2]
arc_radius = 0.1
start_angle_deg = 0.0
end_angle_deg = 90.0
n_particles = 4
particle_mass = 0.01
stiffness = 1000.0

[[spheres]]
position = [0.3, 0.1]
radius = 0.01
mass = 0.01

[[walls]]
point = [0.0, 0.0]
normal = [0.0, 1.0]

[contact]
stiffness = 1.0e4
restitution = 0.8

[run]
duration = 0.01
dt_fraction = 0.1
"""


def _arrays_equal(a: Scene, b: Scene):
    for part in ("spheres", "bonds", "bending.angles", "bending.beams", "point_loads"):
        pa, pb = a, b
        for name in part.split("."):
            pa, pb = getattr(pa, name), getattr(pb, name)
        for field in dataclasses.fields(pa):  # the arrays (not the builders' spare capacity)
            key = field.name
            value, other = getattr(pa, key), getattr(pb, key)
            assert value.dtype == other.dtype, (part, key)
            np.testing.assert_array_equal(value, other, err_msg=f"{part}.{key}")
    assert a.to_dict() == b.to_dict()


#: Every benchmark's default scene, and the bending benchmarks' in the beam formulation.
BEAM_BENCHMARKS = ("stiff-string", "cantilever-modes", "cantilever-static")
SCENES = [(name, {}) for name in benchmark_names()] + [(name, {"bending_model": "beam"}) for name in BEAM_BENCHMARKS]


# -- exact round trips --------------------------------------------------------------------------------
@pytest.mark.parametrize("benchmark, overrides", SCENES,
                         ids=[n + "".join(f"-{v}" for v in o.values()) for n, o in SCENES])
@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_benchmark_scene_round_trips_to_identical_arrays_and_bits(benchmark, overrides, suffix, tmp_path):
    bench = get_benchmark(benchmark)
    p = bench.resolve(overrides, engine="native")
    scene = bench.build(p)
    if overrides.get("bending_model") == "beam":
        assert scene.bending.beams.n > 0 and scene.bending.angles.n == 0
    plan = bench.plan(scene, p)
    steps = min(plan["steps"], 2000)  # enough steps to see every force act; keeps the test fast
    run = {"dt": plan["dt"], "steps": steps, "record_every": plan["record_every"], "integrator": p["integrator"]}
    if benchmark == "incline":  # it starts resting on the plane, which a scene file refuses, by name
        with pytest.raises(scenefile.SceneFileError, match="clear of walls"):
            scenefile.load(scenefile.write(tmp_path / f"{benchmark}{suffix}", scene, run, title=benchmark))
        return
    path = scenefile.write(tmp_path / f"{benchmark}{suffix}", scene, run, title=benchmark)
    sf = scenefile.load(path)
    _arrays_equal(scene, sf.scene)
    got = sf.plan()
    assert got == {"dt": plan["dt"], "steps": steps, "record_every": plan["record_every"],
                   "integrator": p["integrator"]}
    native = get_engine("native")
    a = native.run(scene, dt=plan["dt"], steps=steps, integrator=p["integrator"], record_every=plan["record_every"])
    b = native.run(sf.scene, dt=got["dt"], steps=steps, integrator=got["integrator"], record_every=got["record_every"])
    for key in ("t", "x", "v", "w"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


def test_from_dict_refuses_an_unknown_key():
    data = Scene().to_dict()
    data["sphere"] = []
    with pytest.raises(scenefile.SceneError, match="`sphere`"):
        Scene.from_dict(data)


# -- generators ---------------------------------------------------------------------------------------
def _load_text(tmp_path, text, name="scene.toml", sets=()):
    path = tmp_path / name
    path.write_text(text)
    return scenefile.load(path, sets)


def test_generators_match_the_scene_builders_and_the_parameter_rules(tmp_path):
    sf = _load_text(tmp_path, BASE)
    sc = sf.scene
    # spheres in file order: the [[spheres]] entry first, then each fiber's spheres
    assert sc.n_spheres == 1 + 5 + 3 + 4
    assert sf.origins[:2] == ["spheres[0]", "fibers[0] sphere 0"]
    # the rigid fiber: bit for bit what Scene.add_rigid_fiber builds
    ref = Scene()
    ref.add_rigid_fiber((0.0, 0.2), math.radians(90.0), 3, 0.02, 0.01)
    idx = sc.rigid_fibers[0].members
    np.testing.assert_array_equal(idx, np.arange(6, 9))
    for key in ("position", "velocity", "radius", "mass", "inertia"):
        np.testing.assert_array_equal(getattr(sc.spheres, key)[idx], getattr(ref.spheres, key), err_msg=key)
    # the straight fiber: Eq. 18 corrected at the spacing, radius spacing/2, the start fixed
    k, l0 = physics.bond_for_tension(100.0, 0.1, 0.0)
    fib = sc.flexible_fibers[0]
    np.testing.assert_array_equal(sc.bonds.stiffness[fib.bonds], k)
    np.testing.assert_allclose(sc.bonds.rest_length[fib.bonds], l0, rtol=1e-15)
    np.testing.assert_allclose(sc.spheres.radius[fib.particles], 0.05, rtol=1e-15)
    assert sc.spheres.fixed[fib.particles].tolist() == [True, False, False, False, False]
    # the arc: every centre on the circle, rest length the chord (unstressed)
    arc = sc.flexible_fibers[1]
    r = np.linalg.norm(sc.spheres.position[arc.particles] - [0.5, 0.2], axis=1)
    np.testing.assert_allclose(r, 0.1, rtol=1e-15)
    chord = 2 * 0.1 * math.sin(math.radians(30.0) / 2)
    np.testing.assert_allclose(sc.bonds.rest_length[arc.bonds], chord, rtol=1e-14)
    # the contact law: Eq. 6 with the smallest moving sphere's mass
    assert sc.contact.damping == physics.damping_coefficient(1.0e4, 0.8, 0.01)


def test_allowed_overlap_gives_eq7_and_the_pluck_a_triangle(tmp_path):
    text = BASE.replace("stiffness = 1.0e4\n", "allowed_overlap = 0.01\nimpact_velocity = 2.0\n")
    text = text.replace('fixed = "start"', 'fixed = "both"\npluck_position = 0.25\npluck_amplitude = 0.02\n'
                        'linear_density = 0.1').replace("particle_mass = 0.01\naxial", "axial")
    sf = _load_text(tmp_path, text)
    sc = sf.scene
    r_min = float(sc.spheres.radius.min())
    assert sc.contact.stiffness == physics.stiffness_for_overlap(0.01, 2.0, 0.01 * r_min, 0.8)
    fib = sc.flexible_fibers[0]
    y = sc.spheres.position[fib.particles, 1] - 0.5
    np.testing.assert_allclose(y, [0.0, 0.02, 0.02 * 2 / 3, 0.02 / 3, 0.0], atol=1e-17)
    np.testing.assert_allclose(sc.spheres.mass[fib.particles], 0.1 * 0.1, rtol=1e-15)  # rho x spacing
    k, l0 = physics.bond_for_tension(100.0, 0.1, 0.0)  # bonds of the straight string
    np.testing.assert_allclose(sc.bonds.rest_length[fib.bonds], l0, rtol=1e-15)


BEAM_FIBERS = """\
[[fibers]]
kind = "flexible"
start = [0.0, 0.0]
end = [0.3, 0.1]
n_particles = 7
linear_density = 0.02
axial_rigidity = 500.0
prestress = 2.0
bending_stiffness = 2.0e-3
bending_model = "beam"
fixed = "both"
pinned = "end"

[[fibers]]
kind = "flexible"
start = [0.0, 0.5]
end = [0.4, 0.5]
n_particles = 9
particle_mass = 0.003
stiffness = 800.0
bending_stiffness = 1.0e-3
bending_model = "beam"
fixed = [0, 8]
pinned = [0, 8]
pluck_position = 0.3
pluck_amplitude = 0.02

[[fibers]]
kind = "flexible"
shape = "arc"
center = [1.0, 0.0]
arc_radius = 0.2
start_angle_deg = 10.0
end_angle_deg = 100.0
n_particles = 6
particle_mass = 0.003
stiffness = 800.0
bending_stiffness = 1.0e-3
bending_model = "beam"
fixed = "start"

[[fibers]]
kind = "flexible"
start = [0.0, -0.5]
end = [0.4, -0.5]
n_particles = 2
particle_mass = 0.003
stiffness = 800.0
bending_stiffness = 1.0e-3
bending_model = "beam"

[run]
steps = 10
"""


def test_beam_fiber_generators_are_what_scene_add_flexible_fiber_builds(tmp_path):
    """Each generated beam fiber (a straight one under prestress, pinned at one end and clamped at the
    other; a plucked one pinned at both; an arc clamped at its start; one of two spheres) is bit for bit
    the fiber Scene.add_flexible_fiber builds from the same positions, springs, EI and spacing a (the
    line's length / (N - 1), the arc's chord): k_r = EI / a, k_s = 12 EI / a^3, l0 = a, psi0 the
    direction of each bond in the generated shape (the pluck's, the arc's)."""
    sf = _load_text(tmp_path, BEAM_FIBERS)
    sc = sf.scene
    spacing = [math.hypot(0.3, 0.1) / 6, 0.4 / 8, 2 * 0.2 * math.sin(math.radians(90.0) / 5 / 2), 0.4]
    fixed = [[0, 6], [0, 8], [0], []]
    pinned = [[6], [0, 8], [], []]
    ref = Scene()
    for q, fib in enumerate(sc.flexible_fibers):
        idx, bonds = fib.particles, fib.bonds
        n = len(idx)
        ref.add_flexible_fiber(sc.spheres.position[idx], sc.spheres.radius[idx], sc.spheres.mass[idx],
                               sc.bonds.stiffness[bonds], sc.bonds.rest_length[bonds], 0.0,
                               fixed=np.isin(np.arange(n), fixed[q]), bending_stiffness=fib.bending_stiffness,
                               bending_model="beam", spacing=spacing[q], pinned=np.isin(np.arange(n), pinned[q]))
    _arrays_equal(ref, sc)
    bm = sc.bending.beams
    assert bm.n == 6 + 8 + 5 + 1
    np.testing.assert_array_equal(bm.bending[:6], 2.0e-3 / spacing[0])
    np.testing.assert_allclose(bm.shear[:6], 12 * 2.0e-3 / spacing[0] ** 3, rtol=1e-15)
    np.testing.assert_allclose(bm.rest_direction[:6], math.atan2(0.1, 0.3), rtol=1e-14)
    # the pluck's triangle: the first bonds rise, the last fall; at rest in that shape
    psi = bm.rest_direction[6:14]
    assert np.all(psi[:2] > 0) and np.all(psi[3:] < 0)
    assert sc.spheres.pinned.tolist() == [i in (6, 7, 15) for i in range(sc.n_spheres)]
    # the prestressed fiber's bonds: Eq. 18 corrected at the spacing
    k, l0 = physics.bond_for_tension(500.0, spacing[0], 2.0)
    np.testing.assert_allclose(sc.bonds.rest_length[:6], l0, rtol=1e-15)


def test_explicit_beams_angles_and_pinned_spheres_round_trip(tmp_path):
    """Orientations other than 0 and pinned spheres, written by Scene.to_dict, read back exactly (TOML
    and JSON)."""
    sc = _load_text(tmp_path, BEAM_FIBERS).scene
    sc.spheres.angle[1:5] = [0.1, -1e-17, 3.0, 1 / 3]
    for suffix in (".toml", ".json"):
        back = scenefile.load(scenefile.write(tmp_path / f"beam{suffix}", sc, {"steps": 10})).scene
        _arrays_equal(sc, back)
        assert back.spheres.angle[4] == 1 / 3 and back.flexible_fibers[2].bending_model == "beam"


def test_set_overrides_any_key_by_its_path(tmp_path):
    sf = _load_text(tmp_path, BASE, sets=["contact.friction=0.3", "contact.tangential_stiffness=5e3",
                                          "fibers[0].n_particles=7", "run.integrator=velocity-verlet",
                                          "gravity=[0.0, -1.62]"])
    assert sf.scene.contact.friction == 0.3 and sf.scene.contact.tangential_stiffness == 5e3
    assert len(sf.scene.flexible_fibers[0].particles) == 7
    assert sf.plan()["integrator"] == "velocity-verlet"
    np.testing.assert_array_equal(sf.scene.gravity, [0.0, -1.62])


def test_json_and_toml_read_the_same_scene(tmp_path):
    import tomllib

    a = _load_text(tmp_path, BASE)
    b = _load_text(tmp_path, json.dumps(tomllib.loads(BASE)), name="scene.json")
    _arrays_equal(a.scene, b.scene)


def test_every_example_loads(tmp_path):
    examples = sorted((ROOT / "examples").glob("*.toml"))
    assert len(examples) >= 5
    for path in examples:
        sf = scenefile.load(path)
        assert sf.plan()["steps"] > 0, path


# -- fiberdem simulate ----------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_simulate_writes_a_tidy_trajectory_and_a_summary(suffix, tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(BASE)
    out = tmp_path / f"traj{suffix}"
    assert main(["simulate", str(path), "--out", str(out), "--set", "run.record_every=5"]) == 0
    info = json.loads(out.with_suffix(".json").read_text())
    for key in ("engine", "engine_version", "integrator", "dt", "steps", "energy_start", "energy_end", "wall_s",
                "loop_s", "git_commit"):
        assert info[key] is not None, key
    table = pd.read_csv(out) if suffix == ".csv" else pd.DataFrame(dict(np.load(out)))
    assert list(table.columns) == ["t", "sphere", "x", "y", "vx", "vy", "w"]
    n = 13
    assert len(table) == n * info["records"] and info["records"] == info["steps"] // 5 + 1
    sf = scenefile.load(path)
    first = table[table.t == 0].sort_values("sphere")
    np.testing.assert_array_equal(first[["x", "y"]].to_numpy(), sf.scene.spheres.position)  # %.17g: exact
    assert "energy" in capsys.readouterr().out


def test_the_energy_of_a_beam_scene_needs_the_recorded_orientations(tmp_path, capsys):
    """A beam scene's energy needs the spheres' orientations: the native run records them
    (``RunResult.angle``), so simulate's summary gives the energy at both ends; a result without them
    (an engine that reports none) gets the start's energy only (the scene's orientations) and
    ``recorded_energy`` None, instead of an error."""
    import dataclasses

    path = ROOT / "examples" / "clamped-and-pinned-beam.toml"
    out = tmp_path / "beam.csv"
    assert main(["simulate", str(path), "--out", str(out), "--set", "run.duration=0.01"]) == 0
    info = json.loads(out.with_suffix(".json").read_text())
    sf = scenefile.load(path, ["run.duration=0.01"])
    sc = sf.scene
    x, v, w = sc.spheres.position[None], sc.spheres.velocity[None], sc.spheres.angular_velocity[None]
    start = float(sc.energy(x, v, w, sc.spheres.angle[None])[0])
    assert info["energy_start"] == start and info["energy_end"] is not None
    res, plan = simulate.run_file(sf, "native")
    assert res.angle is not None and run.recorded_energy(sc, res)[-1] == info["energy_end"]
    bare = dataclasses.replace(res, angle=None)
    assert run.recorded_energy(sc, bare) is None
    got = simulate.summary(sf, bare, plan)
    assert got["energy_start"] == start and got["energy_end"] is None


def test_progress_line_for_a_long_run():
    import io

    stream = io.StringIO()
    with run.Progress("native, 10 steps", stream=stream, after=0.05, every=0.05) as p:
        import time

        time.sleep(0.18)
    assert p.printed >= 2 and stream.getvalue().startswith("fiberdem: native, 10 steps: running for")


def test_schema_reference_in_the_docs_is_the_schema():
    page = (ROOT / "docs" / "scene-files.md").read_text()
    assert scenefile.schema_table() in page


# -- bad scene files ------------------------------------------------------------------------------------
def _sub(old, new, count=1):
    assert BASE.count(old) >= 1, old
    return BASE.replace(old, new, count)


RIGID_EXPLICIT = """\
[[spheres]]
position = [0.0, 0.0]
radius = 0.01
mass = 0.01
[[spheres]]
position = [0.02, 0.0]
radius = 0.01
mass = 0.01
[[rigid_fibers]]
members = [0, 1]
[[rigid_fibers]]
members = [1]
[run]
steps = 10
dt = 1e-4
"""

BEAM_EXPLICIT = """\
[[spheres]]
position = [0.0, 0.0]
radius = 0.01
mass = 0.01
fixed = true
[[spheres]]
position = [0.02, 0.0]
radius = 0.01
mass = 0.01
[[bonds]]
i = 0
j = 1
stiffness = 100.0
[[beams]]
i = 0
j = 1
bending = 0.05
shear = 1.5e5
length = 0.02
rest_direction = 0.0
[run]
steps = 10
dt = 1e-5
"""


def _beam(old, new, text=BEAM_FIBERS):
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


#: (id, file name, content (None: no file), --set items, the key path (or words) the line names,
#: a word of the allowed range or the problem)
BAD = [
    ("missing-file", "nope.toml", None, [], None, "no such file"),
    ("empty-file", "scene.toml", "  \n", [], None, "empty"),
    ("toml-syntax", "scene.toml", "title = \"x\"\n[run\nsteps = 3\n", [], None, "TOML syntax error"),
    ("json-syntax", "scene.json", '{"run": {"steps": 3,}}', [], None, "JSON syntax error"),
    ("json-not-an-object", "scene.json", "[1, 2]", [], "(top level)", "a JSON object"),
    ("not-a-scene-suffix", "scene.yaml", "run: {}", [], None, ".toml or .json"),
    ("unknown-top-key", "scene.toml", BASE.replace("[[walls]]", "[[wals]]"), [], "wals", "perhaps you meant `walls`"),
    ("unknown-fiber-key", "scene.toml", _sub("n_particles = 5", "n_particle = 5"), [], "fibers[0].n_particle",
     "perhaps you meant `fibers[0].n_particles`"),
    ("too-few-particles", "scene.toml", _sub("n_particles = 4", "n_particles = 1"), [], "fibers[2].n_particles",
     "an integer >= 2"),
    ("non-integer-particles", "scene.toml", _sub("n_particles = 5", "n_particles = 2.5"), [],
     "fibers[0].n_particles", "an integer"),
    ("negative-radius", "scene.toml", _sub("radius = 0.01", "radius = -0.01"), [], "spheres[0].radius", "> 0"),
    ("string-for-a-number", "scene.toml", _sub("\nmass = 0.01", '\nmass = "light"'), [], "spheres[0].mass", "> 0"),
    ("gravity-not-a-vector", "scene.toml", _sub("gravity = [0.0, -9.81]", 'gravity = [0.0, "down"]'), [],
     "gravity", "2-vector"),
    ("no-run-table", "scene.toml", BASE.split("[run]")[0], [], "run", "required"),
    ("duration-and-steps", "scene.toml", BASE + "steps = 10\n", [], "run.steps", "not together"),
    ("no-duration-or-steps", "scene.toml", _sub("duration = 0.01\n", ""), [], "run.duration", "run.steps"),
    ("dt-beyond-stability", "scene.toml", _sub("dt_fraction = 0.1", "dt = 0.01"), [], "run.dt", "stability limit"),
    ("dt-fraction-too-large", "scene.toml", _sub("dt_fraction = 0.1", "dt_fraction = 0.5"), [], "run.dt_fraction",
     "1/pi"),
    ("unknown-integrator", "scene.toml", BASE + 'integrator = "rk4"\n', [], "run.integrator", "velocity-verlet"),
    ("negative-record-every", "scene.toml", BASE + "record_every = -1\n", [], "run.record_every", ">= 0"),
    ("unknown-tensile", "scene.toml", _sub("restitution = 0.8", 'restitution = 0.8\ntensile = "sticky"'), [],
     "contact.tensile", "'cutoff'"),
    ("stiffness-and-overlap", "scene.toml", _sub("stiffness = 1.0e4", "stiffness = 1.0e4\nallowed_overlap = 0.01"),
     [], "contact.allowed_overlap", "not together"),
    ("overlap-without-speed", "scene.toml", _sub("stiffness = 1.0e4", "allowed_overlap = 0.01"), [],
     "contact.impact_velocity", "allowed_overlap"),
    ("restitution-above-one", "scene.toml", _sub("restitution = 0.8", "restitution = 1.5"), [],
     "contact.restitution", "<= 1"),
    ("two-masses", "scene.toml", _sub("particle_mass = 0.01\naxial", "particle_mass = 0.01\nlinear_density = 0.1\n"
                                      "axial"), [], "fibers[0].linear_density", "not together"),
    ("fiber-kind-missing", "scene.toml", _sub('kind = "rigid"\n', ""), [], "fibers[1].kind", "'rigid'"),
    ("fixed-index-out-of-range", "scene.toml", _sub('fixed = "start"', "fixed = [0, 9]"), [], "fibers[0].fixed",
     "0 .. 4"),
    ("arc-full-circle", "scene.toml", _sub("end_angle_deg = 90.0", "end_angle_deg = 360.0"), [],
     "fibers[2].end_angle_deg", "< 360"),
    ("arc-key-on-a-line", "scene.toml", _sub('fixed = "start"', 'fixed = "start"\narc_radius = 0.1'), [],
     "fibers[0].arc_radius", "shape 'line'"),
    ("bond-index-out-of-range", "scene.toml", BASE.replace("[run]", "[[bonds]]\ni = 0\nj = 99\nstiffness = 10.0\n\n"
                                                          "[run]"), [], "bonds[0].j", "0 .. 12"),
    ("zero-wall-normal", "scene.toml", _sub("normal = [0.0, 1.0]", "normal = [0.0, 0.0]"), [], "walls[0].normal",
     "non-zero"),
    ("spheres-overlap", "scene.toml", _sub("position = [0.3, 0.1]", "position = [0.01, 0.205]"), [], "spheres[0]",
     "overlap by"),
    ("sphere-touches-wall", "scene.toml", _sub("position = [0.3, 0.1]", "position = [0.3, 0.01]"), [], "spheres[0]",
     "touches"),
    ("sphere-in-two-rigid-fibers", "scene.toml", RIGID_EXPLICIT, [], "rigid_fibers[1].members",
     "no other rigid fiber"),
    ("set-missing-index", "scene.toml", BASE, ["fibers[5].n_particles=3"], "fibers[5]", "the file has 3"),
    ("set-bad-value", "scene.toml", BASE, ["contact.friction=-0.3"], "contact.friction", ">= 0"),
    ("set-unknown-key", "scene.toml", BASE, ["contact.frictoin=0.3"], "contact.frictoin",
     "perhaps you meant `contact.friction`"),
    # the beam formulation
    ("bending-model-typo", "scene.toml", _beam('bending_model = "beam"', 'bending_model = "beem"'), [],
     "fibers[0].bending_model", "'angle' or 'beam'"),
    ("pinned-on-an-angle-fiber", "scene.toml", _beam('bending_model = "beam"', 'bending_model = "angle"'), [],
     "fibers[0].pinned", "without beam bending"),
    ("pinned-without-bending", "scene.toml", _beam("bending_stiffness = 2.0e-3", "bending_stiffness = 0.0"), [],
     "fibers[0].pinned", "bending_stiffness = 0"),
    ("pinned-not-fixed", "scene.toml", _beam('fixed = "both"', 'fixed = "start"'), [], "fibers[0].pinned",
     "fixed spheres only"),
    ("pinned-index-out-of-range", "scene.toml", _beam("pinned = [0, 8]", "pinned = [0, 9]"), [],
     "fibers[1].pinned", "0 .. 8"),
    ("pinned-a-word", "scene.toml", _beam('pinned = "end"', 'pinned = "tip"'), [], "fibers[0].pinned", "within fixed"),
    ("beam-negative-bending", "scene.toml", _beam("bending = 0.05", "bending = -0.05", BEAM_EXPLICIT), [],
     "beams[0].bending", "> 0"),
    ("beam-zero-length", "scene.toml", _beam("length = 0.02", "length = 0.0", BEAM_EXPLICIT), [], "beams[0].length",
     "> 0"),
    ("beam-index-out-of-range", "scene.toml", _beam("i = 0\nj = 1\nbending", "i = 0\nj = 2\nbending", BEAM_EXPLICIT),
     [], "beams[0].j", "0 .. 1"),
    ("beam-on-one-sphere", "scene.toml", _beam("i = 0\nj = 1\nbending", "i = 1\nj = 1\nbending", BEAM_EXPLICIT),
     [], "beams[0].j", "other than i = 1"),
    ("beam-unknown-key", "scene.toml", _beam("shear = 1.5e5", "sheer = 1.5e5", BEAM_EXPLICIT), [], "beams[0].sheer",
     "perhaps you meant `beams[0].shear`"),
    ("sphere-pinned-not-fixed", "scene.toml", _beam("mass = 0.01\n[[bonds]]", "mass = 0.01\npinned = true\n[[bonds]]",
                                                    BEAM_EXPLICIT), [], "spheres[1].pinned", "not fixed"),
    ("sphere-pinned-off-the-beams", "scene.toml", _beam("fixed = true", "fixed = true\npinned = true",
                                                        BEAM_EXPLICIT.split("[[beams]]")[0] + "[run]\nsteps = 10\n"
                                                        "dt = 1e-5\n"), [], "spheres[0].pinned", "no beam bond"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_scene_file_one_line_exit_2_nothing_written(case, tmp_path, capsys, monkeypatch):
    _, name, content, sets, key, word = case
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    out = tmp_path / "out" / "traj.csv"
    args = ["simulate", str(path), "--out", str(out)] + [a for s in sets for a in ("--set", s)]
    assert main(args) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"fiberdem: error: {path}: "), lines[0]
    if key is not None:
        assert f"`{key}`" in lines[0], lines[0]
    assert word in lines[0], lines[0]
    assert not (tmp_path / "out").exists() and not (tmp_path / "results").exists()


def test_bad_files_through_the_installed_command_no_traceback(tmp_path):
    for name, content in (("empty.toml", ""), ("bad.toml", _sub("n_particles = 4", "n_particles = 1"))):
        path = tmp_path / name
        path.write_text(content)
        out = subprocess.run([sys.executable, "-m", "fiberdem.cli", "simulate", str(path)], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2 and "Traceback" not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_an_engine_that_lacks_a_feature_is_named_before_anything_runs(tmp_path, capsys):
    path = ROOT / "examples" / "damped-string.toml"
    out = tmp_path / "traj.csv"
    assert main(["simulate", str(path), "--engine", "yade", "--out", str(out)]) == 2
    line = capsys.readouterr().err.strip()
    assert "`bonds.damping`" in line and "yade" in line and str(path) in line
    assert not out.exists()
