"""The beam formulation of bending in LAMMPS and YADE against the native engine, same dt, same
integrator (LAMMPS: velocity Verlet, YADE: its leapfrog, the native symplectic Euler).

Each test carries the marker of the engine it runs (``lammps`` or ``yade``); none skips.

Mapping (one to one in the linear regime, see the adapters' module docstrings): axial kn = EA/a,
shear ks = k_s = 12 EI/a^3 on the relative displacement of the bond's midpoint, bending kr = k_r =
EI/a on the relative rotation. Measured differences of the periods (engine / native - 1; N = 13
cantilever unless said, 3 cycles; the stiff string at its defaults, 4 cycles):

- YADE: mode 1 8.9e-16, mode 2 5.4e-12, mode 3 9.3e-10 at A = 1e-4 L; 100x that at A = 1e-3 L
  (5.4e-10 and 9.3e-8): a geometric term growing as A^2 (YADE's incremental shear force turned with
  the contact against the native total law); stiff string -8.3e-14; cantilever-static (beam, N = 13)
  tip deflection -4.4e-8.
- LAMMPS: mode 1 1.6e-6 at A = 1e-4 L and 1.5e-8 at 1e-3 L, falling as 1/A^2: bpm/rotational
  takes its angles from acos of a cosine near 1, whose rounding is an angle error 1.1e-16/gamma;
  mode 3 1.8e-7 at 1e-3 L and 1.4e-5 at 1e-2 L, growing as A^2 (its lever r against the scene's
  l0, its quaternion update); stiff string 4.8e-9 at A = 1e-4 L, 4.1e-11 at 1e-3 L (1/A^2);
  cantilever-static (beam) tip deflection -2.2e-8.
"""

from __future__ import annotations

import numpy as np
import pytest

from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.engines import lammps, yade
from fiberdem.errors import ParameterError
from fiberdem.physics import beam_stiffness


@pytest.fixture(autouse=True)
def _results_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))


def _difference(bench, engine, key="period", **overrides):
    """(engine / native - 1) of ``key`` on the beam formulation, the native engine on the engine's
    integrator."""
    integrator = {"lammps": "velocity-verlet", "yade": "symplectic-euler"}[engine]
    ext = run_case(bench, engine=engine, bending_model="beam", **overrides)
    nat = run_case(bench, engine="native", integrator=integrator, bending_model="beam", **overrides)
    assert ext["dt"] == nat["dt"] and ext["steps"] == nat["steps"]
    return ext["measured"][key] / nat["measured"][key] - 1


def _cantilever(mode, amplitude=1e-4):
    return {"n_particles": 13, "mode": mode, "amplitude": amplitude, "cycles": 3}


# -- YADE -------------------------------------------------------------------------------------------
@pytest.mark.yade
def test_yade_cantilever_periods_equal_native():
    """Modes 1-3 at A = 1e-4 L within 1e-9 (measured 8.9e-16, 5.4e-12, 9.3e-10)."""
    diffs = [_difference("cantilever-modes", "yade", **_cantilever(mode)) for mode in (1, 2, 3)]
    assert abs(diffs[0]) < 1e-13 and abs(diffs[1]) < 1e-10 and abs(diffs[2]) < 1.5e-9, diffs


@pytest.mark.yade
def test_yade_cantilever_difference_grows_as_amplitude_squared():
    """Mode 3: 9.3e-10 at A = 1e-4 L, 9.3e-8 at 1e-3 L (ratio 100: geometric, not the mapping)."""
    small = _difference("cantilever-modes", "yade", **_cantilever(3, 1e-4))
    large = _difference("cantilever-modes", "yade", **_cantilever(3, 1e-3))
    assert abs(large) < 2e-7 and 70 < large / small < 130, (small, large)


@pytest.mark.yade
def test_yade_stiff_string_period_equals_native():
    """Prestressed, pinned ends (blockedDOFs xyzXY): measured -8.3e-14."""
    diff = _difference("stiff-string", "yade", cycles=4)
    assert abs(diff) < 1e-11, diff


@pytest.mark.yade
def test_yade_cantilever_static_beam_equals_native():
    """Tip load (permanent force) and drag on the beam cantilever, N = 13, P L^2/EI = 1: tip
    deflection -4.4e-8 (-5.9e-10 at P L^2/EI = 0.1: quadratic in the load, geometric)."""
    diff = _difference("cantilever-static", "yade", key="tip_deflection", n_particles=13)
    assert abs(diff) < 1e-7, diff


@pytest.mark.yade
def test_yade_script_sets_the_beam_stiffnesses_and_refuses_the_angle_formulation():
    b = get_benchmark("cantilever-modes")
    p = b.resolve({"bending_model": "beam", "n_particles": 13})
    scene = b.build(p)
    rows = yade.bond_rows(scene)
    k_r, k_s = beam_stiffness(p["bending_stiffness"], scene.bending.beams.length[0])
    np.testing.assert_allclose([r[4] for r in rows], k_s, rtol=1e-15)
    np.testing.assert_allclose([r[5] for r in rows], k_r, rtol=1e-15)
    script = yade.build_script(scene, 1e-4, 10, 5)
    assert "MOMENTS = True" in script and "inter.phys.kr = kr" in script
    angle = b.build(b.resolve({"bending_model": "angle", "n_particles": 13}))
    with pytest.raises(ParameterError, match="bending_model.*three-body"):
        yade.run(angle, dt=1e-4, steps=10)


# -- LAMMPS -----------------------------------------------------------------------------------------
@pytest.mark.lammps
def test_lammps_cantilever_mode_1_difference_is_acos_rounding():
    """Mode 1: 1.6e-6 at A = 1e-4 L, 1.5e-8 at 1e-3 L: it falls as 1/A^2 (the rounding of acos
    near 1 in bpm/rotational's angles), so it is not a mapping error."""
    small = _difference("cantilever-modes", "lammps", **_cantilever(1, 1e-4))
    large = _difference("cantilever-modes", "lammps", **_cantilever(1, 1e-3))
    assert abs(small) < 3e-6 and abs(large) < 3e-8 and small / large > 50, (small, large)


@pytest.mark.lammps
def test_lammps_cantilever_mode_3_difference_grows_as_amplitude_squared():
    """Mode 3: 1.8e-7 at A = 1e-3 L, 1.4e-5 at 1e-2 L (ratio 76: geometric)."""
    small = _difference("cantilever-modes", "lammps", **_cantilever(3, 1e-3))
    large = _difference("cantilever-modes", "lammps", **_cantilever(3, 1e-2))
    assert abs(small) < 4e-7 and abs(large) < 3e-5 and large / small > 40, (small, large)


@pytest.mark.lammps
def test_lammps_stiff_string_prestress_and_pinned_ends():
    """The prestress through the rest layout's run 0 and pinned ends (setforce): 4.8e-9 at
    A = 1e-4 L, 4.1e-11 at 1e-3 L (1/A^2: acos rounding)."""
    small = _difference("stiff-string", "lammps", cycles=4)
    large = _difference("stiff-string", "lammps", cycles=4, amplitude=1e-3)
    assert abs(small) < 1e-8 and abs(large) < 1e-10, (small, large)


@pytest.mark.lammps
def test_lammps_cantilever_static_beam_equals_native():
    """Tip load and drag on the beam cantilever (P L^2/EI = 1): tip deflection -2.2e-8."""
    diff = _difference("cantilever-static", "lammps", key="tip_deflection")
    assert abs(diff) < 5e-8, diff


@pytest.mark.lammps
def test_lammps_deck_maps_the_beam_and_refuses_what_it_cannot():
    b = get_benchmark("stiff-string")
    p = b.resolve({"bending_model": "beam"})
    scene = b.build(p)
    rows, table = lammps.beam_bonds(scene)
    assert len(rows) == scene.bonds.n and len(table) == 1
    bm = scene.bending.beams
    assert table[0] == (float(scene.bonds.stiffness[0]), float(bm.shear[0]), float(bm.bending[0]))
    deck = lammps.deck_text(lammps.build_deck(scene, 1e-5, 10, 5))
    assert "atom_style bpm/sphere" in deck and "bpm/rotational break no smooth no" in deck
    assert "run 0" in deck and "setforce 0 0 0" in deck  # prestress: the rest layout; pinned ends
    rest = lammps.rest_positions(scene)
    d = np.diff(rest, axis=0)
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), scene.bonds.rest_length, rtol=1e-14)
    cant = get_benchmark("cantilever-modes")
    straight = cant.build(cant.resolve({"bending_model": "beam", "n_particles": 13}))
    assert lammps.rest_positions(straight) is None  # no prestress: the start is the rest state
    straight.spheres.angle[3] = 0.1
    with pytest.raises(ParameterError, match="spheres.angle"):
        lammps.run(straight, dt=1e-5, steps=10)


@pytest.mark.parametrize("engine", ["lammps", "yade"])
def test_a_beam_start_that_is_not_at_rest_is_refused_in_one_line(engine):
    """Both engines' beam bonds take the run's start as stress-free: a turned sphere or a bond off
    its rest direction is refused, naming it (the native engine runs both)."""
    from fiberdem.engines import get_engine

    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({"bending_model": "beam", "n_particles": 6}))
    assert get_engine(engine).unsupported(scene) is None
    scene.spheres.angle[2] = 0.1
    line = get_engine(engine).unsupported(scene)
    assert "spheres.angle[2]" in line and "\n" not in line
    scene.spheres.angle[2] = 0.0
    scene.spheres.position[3, 1] += 1e-3
    line = get_engine(engine).unsupported(scene)
    assert "beams[2] direction" in line and "\n" not in line
