"""``fiberdem compare``: the rows and their statuses, the divergence time of a chaotic scene, and every
example in every engine that can represent it, against the native run with the same integrator.

The bounds of the engine tests are measured figures (``fiberdem compare examples/X.toml
--tolerance 1e-9``), each with its reason beside it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fiberdem import compare, scenefile
from fiberdem.engines import get_engine

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _load(name, *sets):
    return scenefile.load(EXAMPLES / f"{name}.toml", sets)


def test_rows_hold_the_documented_keys_and_unsupported_engines_say_why():
    sf = _load("damped-string", "run.duration=0.05")
    rows = compare.compare(sf, ["native", "yade"], tolerance=1e-9)
    assert [r["engine"] for r in rows] == ["native", "yade"]
    for r in rows:
        for key in ("engine", "status", "integrator", "max_position_difference", "max_velocity_difference",
                    "length_scale", "reason", "energy_drift", "wall_s", "divergence_time"):
            assert key in r
        assert r["status"] in compare.STATUSES
    native, yade = rows
    assert native["status"] == "ok" and native["max_position_difference"] == 0.0
    assert native["energy_drift"] < 0  # the bond dashpots take energy out
    assert yade["status"] == "unsupported" and "`bonds.damping`" in yade["reason"]
    assert native["length_scale"] == pytest.approx(scenefile.length_scale(sf.scene))


def test_a_chaotic_scene_is_named_and_judged_up_to_its_divergence_time():
    sf = _load("rigid-staircase")
    (native,) = compare.compare(sf, ["native"], tolerance=1e-9)
    assert native["chaotic"] and 0 < native["divergence_time"] < sf.plan()["steps"] * sf.plan()["dt"]
    assert "chaotic" in native["reason"]
    (calm,) = compare.compare(_load("two-spheres"), ["native"], tolerance=1e-9)
    assert not calm["chaotic"] and calm["divergence_time"] is None


def test_perturbed_scene_moves_bodies_rigidly_and_leaves_fixed_spheres():
    sc = _load("rigid-staircase").scene
    moved = compare.perturbed(sc, 1e-9)
    d = moved.spheres.position - sc.spheres.position
    assert np.all(d[sc.spheres.fixed] == 0)
    members = sc.rigid_fibers[0].members
    np.testing.assert_allclose(d[members], d[members[:1]].repeat(len(members), 0), atol=1e-17)
    assert np.all(np.linalg.norm(d[members], axis=1) > 0.5e-9)


def test_compare_cli_json_and_exit_code(tmp_path):
    cmd = [sys.executable, "-m", "fiberdem.cli", "compare", str(EXAMPLES / "damped-string.toml"), "--engines",
           "native,yade", "--set", "run.duration=0.02", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [r["status"] for r in rows] == ["ok", "unsupported"]
    bad = subprocess.run(cmd[:5] + ["--tolerance", "-1"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "`--tolerance`" in bad.stderr


def test_a_deviation_beyond_the_tolerance_exits_1():
    rows = [{"status": "ok", "available": True}, {"status": "deviates", "available": True}]
    assert compare.exit_code(rows) == 1
    assert compare.exit_code([{"status": "ok", "available": True},
                              {"status": "failed", "available": False}], named=False) == 0


# -- every example in every engine that can represent it ----------------------------------------------------
#: (example, engine) -> the largest position difference from native (same integrator) allowed, relative
#: to the length scale, over the whole run (non-chaotic) or up to the divergence time (chaotic); measured
#: with `fiberdem compare examples/X.toml --tolerance 1e-9` (figures in docs/scene-files.md). None: the engine
#: could not represent the example when it was measured. Whether an engine runs an example is not read
#: from here but from its declared capabilities (``Engine.unsupported``): an engine that refuses is
#: expected to be reported as unsupported, in its one line; one that runs it needs a bound here.
BOUNDS = {
    # springs and gravity: the same arithmetic in every engine (measured 1.1e-14 L)
    ("chain-pendulum", "liggghts"): 1e-9, ("chain-pendulum", "lammps"): 1e-9, ("chain-pendulum", "yade"): 1e-9,
    # springs and frictionless sphere-sphere contacts (measured 6.3e-14 L; YADE: the tail refused)
    ("colliding-fibers", "liggghts"): 1e-9, ("colliding-fibers", "lammps"): 1e-9, ("colliding-fibers", "yade"): None,
    # sphere-wall and sphere-sphere contacts of two spheres (measured 5e-16 L)
    ("two-spheres", "liggghts"): 1e-9, ("two-spheres", "lammps"): 1e-9, ("two-spheres", "yade"): 1e-9,
    # bond dashpots: LAMMPS' bond_style bpm/spring measured 1.6e-14 L from native velocity-verlet
    # (docs/bonds-and-contacts.md); LIGGGHTS' harmonic bonds and YADE's cohesive law have no dashpot
    ("damped-string", "liggghts"): None, ("damped-string", "lammps"): 1e-9, ("damped-string", "yade"): None,
    # chaotic; YADE's clump update agrees to round-off before the divergence (measured 3e-10 L); the
    # LAMMPS-family fix rigid rotates by its Richardson-iterated quaternion, not by exactly W dt, a
    # difference the collisions magnify (measured 8.3e-5 L before the divergence time)
    ("rigid-staircase", "yade"): 1e-8, ("rigid-staircase", "liggghts"): 1e-3, ("rigid-staircase", "lammps"): 1e-3,
    # friction, each engine at its own tangential conventions and native at the same (at Eq. 5's lever
    # arm r they differed by 2.3e-5 L, LAMMPS, and 0.099 L, LIGGGHTS); measured up to the divergence
    # time: 8.2e-11 L (LAMMPS), 9.0e-12 L (LIGGGHTS); YADE: the tail refused
    ("frictional-drop", "lammps"): 1e-9, ("frictional-drop", "liggghts"): 1e-9, ("frictional-drop", "yade"): None,
    # sphere-sphere friction (beads on fixed pegs), each engine at its own conventions: measured up to
    # the divergence time 2.2e-11 L (LAMMPS), 2.9e-12 L (LIGGGHTS), both under the cutoff (under the tail
    # LIGGGHTS measured 4.3e-3 L while it carried a pair's history across a separation, 5.9e-12 L with its
    # neighbour list rebuilt at every step); YADE 4.3e-9 L (0.098 s): its first-order turn of the shear
    # force leaves a part along the normal (docs/bonds-and-contacts.md), which the chaos magnifies
    ("chain-over-pegs", "lammps"): 1e-9, ("chain-over-pegs", "liggghts"): 1e-9, ("chain-over-pegs", "yade"): 1e-8,
    # the rotating drum (a turning cylinder region in LAMMPS) with fibers in frictional contact, each
    # engine at its own conventions: measured 1.1e-11 L up to the divergence time (0.074 s); LIGGGHTS and
    # YADE build polygon drums from facets, not the circle
    ("drum-fibers", "lammps"): 1e-9, ("drum-fibers", "liggghts"): None, ("drum-fibers", "yade"): None,
    # three spheres carried up the faces of a 48-gon drum (facet_velocity 'along-face'), short of the
    # corners, at each engine's own conventions: LIGGGHTS' standing STL prism with surface_ang_vel measured
    # 4.1e-15 L; LAMMPS builds the circle only, YADE the 'rigid' polygon
    ("drum-polygon", "liggghts"): 1e-9, ("drum-polygon", "lammps"): None, ("drum-polygon", "yade"): None,
    # the beam formulation: LIGGGHTS refuses bending; LAMMPS' bond_style bpm/rotational measured
    # 4.7e-7 L from native velocity-verlet (its shear force acts on the current bond length, the scene's
    # on l0: a difference of the order of the bonds' strain; 4.8e-8 L with EA ten times larger); YADE's
    # CohFrictPhys with moments measured 2.6e-7 L from native symplectic Euler (its incremental shear
    # force turned with the contact against the native total law: geometric, quadratic in the rotations)
    ("clamped-and-pinned-beam", "lammps"): 1e-5, ("clamped-and-pinned-beam", "liggghts"): None,
    ("clamped-and-pinned-beam", "yade"): 1e-5,
    # 40 flexible fibers from [[generate]] settling in a box with friction, each engine at its own
    # conventions: LAMMPS measured 3.0e-12 L up to the divergence time (0.080 s); LIGGGHTS (597 atom
    # types, bonded pairs excluded by type) 4.4e-12 L; YADE 3.8e-10 L (0.085 s)
    ("fiber-pile", "lammps"): 1e-9, ("fiber-pile", "liggghts"): 1e-9, ("fiber-pile", "yade"): 1e-9,
    # beads touching their bonded neighbours, every bond compressed into an overlap, friction, at each
    # engine's own conventions (docs/bonds-and-contacts.md): measured 3.8e-14 L (LAMMPS), 1.2e-13 L
    # (LIGGGHTS; 4.5e-2 L while pair gran acted on the bonded pairs), 1.5e-10 L (YADE: its first-order
    # turn of the shear force leaves a part along the normal)
    ("touching-fibers", "lammps"): 1e-9, ("touching-fibers", "liggghts"): 1e-9, ("touching-fibers", "yade"): 1e-9,
}

MARKS = {"liggghts": pytest.mark.liggghts, "yade": pytest.mark.yade, "lammps": pytest.mark.lammps}


def test_every_example_has_a_bound_per_external_engine():
    examples = {p.stem for p in EXAMPLES.glob("*.toml")}
    assert examples == {e for e, _ in BOUNDS}
    assert len(examples) >= 5


@pytest.mark.parametrize("example, engine", [pytest.param(e, g, marks=MARKS[g]) for e, g in sorted(BOUNDS)])
def test_example_in_engine_agrees_with_native(example, engine):
    eng = get_engine(engine)
    assert eng.available(), f"{engine} is missing: install it with `{eng.install}`"
    sf = _load(example)
    wanted = sf.run.get("integrator") or compare.DEFAULT_INTEGRATOR
    integrator = wanted if wanted in eng.supported_integrators else eng.default_integrator
    refusal = eng.unsupported(sf.scene, integrator)
    if refusal and sf.scene.contact is not None:  # compared at the engine's own tangential conventions
        own = compare.with_convention(sf.scene, eng.capabilities.lever_arm[0], eng.capabilities.history[0])
        if eng.unsupported(own, integrator) != refusal:
            refusal = eng.unsupported(own, integrator)
    rows = compare.compare(sf, ["native", engine], tolerance=1e-9, conventions="engine")
    row = rows[1]
    if refusal:  # the engine declares it cannot represent the scene: compare says so in its one line
        assert row["status"] == "unsupported" and row["reason"] == refusal, row
        assert f"not supported by {engine}" in refusal and "\n" not in refusal
        return
    bound = BOUNDS[(example, engine)]
    assert bound is not None, (f"{engine} now runs {example} ({row['status']}: "
                               f"{row['max_position_difference_before_divergence_rel']} L from native): measure "
                               "its bound and put it in BOUNDS")
    assert row["status"] in ("ok", "deviates"), row["reason"]
    assert row["integrator"] == (sf.run.get("integrator") or "symplectic-euler"
                                 if (sf.run.get("integrator") or "symplectic-euler") in eng.supported_integrators
                                 else eng.default_integrator)
    got = row["max_position_difference_before_divergence_rel"]
    assert got <= bound, f"{example} in {engine}: {got:.3g} L from native (bound {bound:g} L); {row['reason']}"
