"""Bonds together with contacts, and bond dashpots, in every engine (docs/bonds-and-contacts.md).

The native law keeps exactly the bonded partners out of the contacts (``contacts.excluded`` of
``fiberdem.engines._kernels.build_pairs``): any other two spheres touch, two of one fiber too. Each
engine tier (markers ``liggghts``, ``yade``, ``lammps``; they run in CI, never skip) runs, at the
engine's own tangential conventions, against the native engine with the same integrator:

- ``examples/touching-fibers.toml`` (beads touching their bonded neighbours, every bond compressed
  into an overlap, a fiber falling onto another on a frictional plate), its first 0.06 s (the fibers
  meet at 0.033 s). Measured with ``fiberdem compare examples/touching-fibers.toml --tolerance 1e-9
  --conventions engine`` over the whole 0.1 s: LAMMPS 3.8e-14 L, LIGGGHTS 1.2e-13 L (4.5e-2 L while
  pair gran acted on the bonded pairs, 4.2e-4 L while it carried a pair's history across a separation),
  YADE 1.5e-10 L (its first-order rotation of the shear force leaves a part along the new normal,
  third order in the normal's turn, which the native scalar history has not: measured on two free
  spheres, the difference of the velocities after the contact's second step lies along the normal,
  7.3e-13 m/s against 2.7e-18 across it). Bound: 1e-9 L, the acceptance figure of the study.
- a V of three touching beads folding shut: the two end beads, of one fiber but not bonded, touch
  (a molecule-wide exclusion would miss that contact). Measured 0 m (LAMMPS, LIGGGHTS: the same bits)
  and 7.4e-18 m (YADE) from native; bound 1e-12 m, far below the 2.5e-3 m by which the end beads'
  contact moves them (measured against the same fold without sphere-sphere contacts), so a missed
  contact cannot pass.
- LAMMPS' bond dashpots (``bond_style bpm/spring``): ``examples/damped-string.toml`` measured 1.6e-14 L
  from native velocity-verlet; bound 1e-9 L.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import compare, scenefile
from fiberdem.engines import get_engine, lammps, liggghts
from fiberdem.paths import REPO
from fiberdem.scene import ContactLaw, Scene

EXAMPLES = REPO / "examples"

#: Position difference from native allowed on the touching fibers, relative to the length scale
#: (the study's acceptance figure; the measured ones are in the module docstring).
TOUCHING_BOUND = 1e-9

#: Position difference (m) allowed on the folding V (measured 7.4e-18 m at most).
FOLD_BOUND = 1e-12

ENGINES = [pytest.param("lammps", marks=pytest.mark.lammps), pytest.param("liggghts", marks=pytest.mark.liggghts),
           pytest.param("yade", marks=pytest.mark.yade)]


@pytest.fixture(autouse=True)
def _results_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))


def _own(scene, engine):
    """``scene`` at the engine's own tangential conventions, and the integrator it runs."""
    eng = get_engine(engine)
    own = compare.with_convention(scene, eng.capabilities.lever_arm[0], eng.capabilities.history[0])
    return eng, own, eng.default_integrator


@pytest.mark.parametrize("engine", ENGINES)
def test_touching_fibers_agree_with_native(engine):
    sf = scenefile.load(EXAMPLES / "touching-fibers.toml", ["run.duration=0.06"])
    eng, scene, integrator = _own(sf.scene, engine)
    assert eng.unsupported(scene, integrator) is None
    plan = sf.plan()
    runs = [get_engine(name).run(scene, dt=plan["dt"], steps=plan["steps"], record_every=plan["record_every"],
                                 integrator=integrator) for name in ("native", engine)]
    length = scenefile.length_scale(scene)
    got = float(np.linalg.norm(runs[0].x - runs[1].x, axis=2).max()) / length
    assert got <= TOUCHING_BOUND, f"{engine}: {got:.3g} L from native"
    # the scene does what it says: bonded beads overlap, and the fibers touch each other
    sp, b = scene.spheres, scene.bonds
    x = runs[0].x
    bond_gap = np.linalg.norm(x[:, b.j] - x[:, b.i], axis=2) - (sp.radius[b.i] + sp.radius[b.j])
    assert bond_gap.min() < 0
    first, second = np.arange(11), np.arange(11, 22)
    between = np.linalg.norm(x[:, first, None] - x[:, None, second], axis=3) - 2 * 0.005
    assert between.min() < 0


def _fold(contact=True):
    """Three beads touching their bonded neighbours (radius = spacing/2) in a V of 70 degrees (ends
    1.5 mm apart) whose ends move towards each other: the ends (one fiber, not bonded) touch;
    ``contact=False``: the same V with only walls in the contact law (no sphere-sphere contacts)."""
    r, a = 0.005, 0.01
    half = math.radians(35.0)
    pos = [(-a * math.sin(half), a * math.cos(half)), (0.0, 0.0), (a * math.sin(half), a * math.cos(half))]
    s = Scene(contact=ContactLaw(stiffness=2e4, damping=0.2, tensile="cutoff", sphere_sphere=contact))
    s.add_flexible_fiber(pos, r, 0.002, 5e4, a, velocities=[(0.3, 0.0), (0.0, 0.0), (-0.3, 0.0)])
    s.add_wall((0.0, -0.05), (0.0, 1.0))  # far below: the contact law is in the scene in both cases
    return s


@pytest.mark.parametrize("engine", ENGINES)
def test_beads_of_one_fiber_that_are_not_bonded_touch(engine):
    eng, scene, integrator = _own(_fold(), engine)
    dt, steps = 2e-5, 400
    ref = get_engine("native").run(scene, dt=dt, steps=steps, record_every=10, integrator=integrator)
    got = eng.run(scene, dt=dt, steps=steps, record_every=10, integrator=integrator)
    gap = np.linalg.norm(ref.x[:, 2] - ref.x[:, 0], axis=1) - 0.01
    assert gap.min() < 0  # the end beads overlap during the run
    without = get_engine("native").run(_fold(contact=False), dt=dt, steps=steps, record_every=10,
                                       integrator=integrator)
    assert np.abs(without.x - ref.x).max() > 1e3 * FOLD_BOUND  # their contact moves them
    np.testing.assert_allclose(got.x, ref.x, rtol=0, atol=FOLD_BOUND)


# -- LIGGGHTS: bonded pairs kept out of pair gran by atom type ----------------------------------------------
@pytest.mark.liggghts
def test_liggghts_gives_each_bonded_sphere_a_type_and_excludes_each_bond():
    scene = _fold()
    types = liggghts.sphere_types(scene)
    assert types.tolist() == [1, 2, 3]
    text = "\n".join(f"{c} {a}" for c, a in liggghts.build_deck(scene, 1e-5, 10, 1))
    assert "neigh_modify exclude type 1 2 exclude type 2 3" in text
    assert "special_bonds lj" not in text  # LIGGGHTS' granular neighbour list ignores it
    assert "peratomtypepair 3 " + " ".join(["20000.0"] * 9) in text
    assert "3 atom types" in liggghts.data_text(scene)


@pytest.mark.liggghts
def test_liggghts_beyond_its_types_refuses_touching_beads_in_one_line(monkeypatch):
    monkeypatch.setattr(liggghts, "MAX_TYPES", 2)
    line = liggghts.ENGINE.unsupported(_fold())
    assert line is not None and "\n" not in line and "`bonds[0] (spheres 0, 1 touching)`" in line
    assert "at most 1 spheres in bonds" in line and "neigh_gran.cpp ignores special_bonds" in line
    spaced = _fold()
    spaced.spheres.radius[:] = 0.004  # beads 2 mm apart: kept, with one type
    assert liggghts.ENGINE.unsupported(spaced) is None
    assert liggghts.sphere_types(spaced).tolist() == [1, 1, 1]


# -- LAMMPS: bond dashpots ------------------------------------------------------------------------------------
@pytest.mark.lammps
def test_lammps_maps_bond_dashpots_to_bpm_spring():
    sf = scenefile.load(EXAMPLES / "damped-string.toml", ["run.duration=0.05"])
    text = "\n".join(f"{c} {a}" for c, a in lammps.build_deck(sf.scene, 1e-5, 10, 1))
    k, c = float(sf.scene.bonds.stiffness[0]), float(sf.scene.bonds.damping[0])  # one (k, c) in the string
    assert f"bond_style {lammps.SPRING_STYLE}" in text and f"bond_coeff 1 {k!r} {lammps.SPRING_ECRIT!r} {c!r}" in text
    assert "run 0" in text  # the prestressed string's rest lengths, set at the rest positions
    plan = sf.plan()
    runs = [get_engine(name).run(sf.scene, dt=plan["dt"], steps=plan["steps"], record_every=plan["record_every"],
                                 integrator="velocity-verlet") for name in ("native", "lammps")]
    got = float(np.linalg.norm(runs[0].x - runs[1].x, axis=2).max()) / scenefile.length_scale(sf.scene)
    assert got <= 1e-9, f"{got:.3g} L from native"
    beam = Scene()
    beam.add_flexible_fiber([(0.0, 0.0), (0.01, 0.0), (0.02, 0.0)], 0.004, 0.002, 1e4, 0.01, damping=0.1,
                            bending_stiffness=1e-4, bending_model="beam")
    line = lammps.ENGINE.unsupported(beam)
    assert line is not None and "`bonds.damping`" in line and "with the beam formulation" in line
