"""The tangential contact's conventions (``contact.lever_arm``, ``contact.history``) and the
``oblique-impact`` benchmark: friction between spheres.

Native tier: the conventions as pure functions against vector geometry written here (numpy's 3D
cross products: LIGGGHTS' projection and YADE's ``F -= F x (n_old x n_new)``), the continuous-time
friction impulse against the closed form of :func:`fiberdem.analytic.friction_impulse_ratio`, and the
oblique impact of two free spheres against impulse-momentum with Coulomb friction.

Engine tier (markers ``liggghts``, ``yade``, ``lammps``; they run in CI, never skip): each engine
against native at the engine's own conventions, sphere-sphere friction, to round-off (measured
1e-16 to 4e-15 of the speed on the oblique impact, equal and unequal spheres, sliding and sticking),
and the refusal of a convention the engine does not follow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import analytic, physics
from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.engines import get_engine
from fiberdem.scene import ContactLaw, Scene

ENGINES = [pytest.param("lammps", marks=pytest.mark.lammps), pytest.param("liggghts", marks=pytest.mark.liggghts),
           pytest.param("yade", marks=pytest.mark.yade)]


# -- the conventions as pure functions -------------------------------------------------------------------
def _unit(theta):
    return np.array([math.cos(theta), math.sin(theta), 0.0])


@pytest.mark.parametrize("turn", [1e-3, 0.05, -0.3])
def test_history_turns_are_the_engines_vector_updates(turn):
    z = np.array([0.0, 0.0, 1.0])
    n_old, n_new = _unit(0.4), _unit(0.4 + turn)
    s_old, s_new = np.cross(z, n_old), np.cross(z, n_new)
    xi = 2.5e-4
    cos, sin = float(n_old @ n_new), float(np.cross(n_old, n_new)[2])
    # LIGGGHTS / classic LAMMPS: shear -= (shear . n) n, read along the new tangent
    h = xi * s_old
    projected = h - (h @ n_new) * n_new
    assert physics.turn_history(xi, cos, sin, physics.HISTORY_TURNS["project"]) == pytest.approx(
        projected @ s_new, rel=1e-14)
    # YADE ScGeom::rotate: F -= F x (n_old x n_new); its tangential part
    rotated = h - np.cross(h, np.cross(n_old, n_new))
    assert physics.turn_history(xi, cos, sin, physics.HISTORY_TURNS["first-order"]) == pytest.approx(
        rotated @ s_new, rel=1e-14)
    # its normal part is third order in the turn, xi sin (1 - cos)
    # (the dot product of vectors of length xi: round-off about 1e-15 xi)
    assert abs(rotated @ n_new) == pytest.approx(abs(xi * sin * (1 - cos)), rel=1e-8, abs=1e-15 * xi)
    # rotate and rescale (LAMMPS linear_history): the length kept
    assert physics.turn_history(xi, cos, sin, physics.HISTORY_TURNS["rotate"]) == xi


def test_lever_arms_of_each_convention():
    r, a = 0.005, 1e-5
    assert physics.lever_arm(r, a, 0.0) == r  # Eq. 5: exactly r
    arms = physics.LEVER_ARMS
    assert arms["radius"] == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # (pair velocity, pair torque, wall velocity, wall torque, drum velocity, drum torque). LIGGGHTS:
    # r - overlap/2 everywhere; YADE: the contact point (mid-overlap between spheres and on a facet, on
    # the wall's plane at a Wall); LAMMPS: the torque only, between spheres only
    assert arms["half-overlap"] == (0.5, 0.5, 0.5, 0.5, 0.5, 0.5)
    assert arms["contact-point"] == (0.5, 0.5, 1.0, 1.0, 0.5, 0.5)
    assert arms["radius-velocity"] == (0.0, 0.5, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("tensile, limit", [("tail", "absolute"), ("tail", "compressive"), ("cutoff", "absolute")])
def test_sliding_contact_impulse_is_the_closed_form(tensile, limit):
    # the quadrature of the closed-form contact against friction_impulse_ratio's restitution formulas
    k, m = 1e5, 0.0443
    c = physics.damping_coefficient(k, 0.8, m)
    got = analytic.sliding_contact(c, k, m, 1.3, tensile, limit)
    assert got["friction_impulse"] == pytest.approx(analytic.friction_impulse_ratio(c, k, m, tensile, limit), rel=1e-10)
    assert got["restitution"] == analytic.restitution_of_contact(c, k, m, tensile)
    # the overlap the torque sees: below the largest overlap, u / omega_0 at most
    assert 0 < got["overlap_weight"] < 1.3 / math.sqrt(k / m)


# -- the scene and its checks --------------------------------------------------------------------------
def test_a_convention_is_a_key_of_the_scene():
    law = ContactLaw(stiffness=1e4, tangential_stiffness=1e4, friction=0.3, lever_arm="contact-point",
                     history="project")
    s = Scene(contact=law)
    s.add_sphere((0.0, 0.0), 0.01, 0.01)
    back = Scene.from_dict(s.to_dict())
    assert (back.contact.lever_arm, back.contact.history) == ("contact-point", "project")
    assert "lever_arm" not in Scene(contact=ContactLaw(stiffness=1.0)).to_dict()["contact"]  # the default: Eq. 5


@pytest.mark.parametrize("key, value", [("lever_arm", "centre"), ("history", "spin")])
def test_an_unknown_convention_is_refused(key, value):
    s = Scene(contact=ContactLaw(stiffness=1e4, **{key: value}))
    s.add_sphere((0.0, 0.0), 0.01, 0.01)
    with pytest.raises(Exception, match=f"contact.{key}"):
        s.validate()


# -- oblique-impact against impulse theory (native) ------------------------------------------------------
@pytest.mark.parametrize("lever_arm", ["radius", "half-overlap", "contact-point"])
@pytest.mark.parametrize("incidence", [60.0, 80.0])
def test_oblique_impact_gross_sliding_friction_ratio_is_mu(incidence, lever_arm):
    # gross sliding (tan a > 7/2 mu (1 + e) = 1.26): the tangential impulse is mu times the normal one
    # at every instant, so J_t / J_n = mu whatever the normal's turn; with the lever r - c alpha the
    # spin reads int (r - c alpha) F_t dt, which reference_discrete's overlap weight gives.
    # Measured at 0.1 % overlap, cutoff, of mu: lever r 4.5e-8 (60 deg), 6.7e-8 (80 deg); r - c alpha
    # 1.4e-6, 4.0e-7 (the overlap weight taken at the fixed normal's approach speed: second order in
    # the overlap, 3.2e-5 at 1 %); the benchmark's claim is 1e-4.
    a = run_case("oblique-impact", incidence_deg=incidence, tensile="cutoff", lever_arm=lever_arm)
    assert abs(a["rel_error_discrete"]["friction_ratio"]) < (1e-6 if lever_arm == "radius" else 1e-5)
    if lever_arm == "radius":
        assert abs(a["rel_error"]["friction_ratio"]) < 1e-6  # the nominal e does not enter a ratio


def test_oblique_impact_frame_errors_fall_with_the_overlap():
    # the observables read in the frame of the first touch carry the normal's turn during the contact
    # (about V sin a t_c / (r_1 + r_2)): first order in the overlap. Measured (60 deg, cutoff) at 1 % and
    # 0.1 %: beta 1.6e-2 -> 2.6e-3, spin 3.0e-3 -> 5.9e-4, e_n 2.2e-2 -> 4.5e-3
    errs = [run_case("oblique-impact", incidence_deg=60.0, tensile="cutoff", max_overlap=ov)["rel_error_discrete"]
            for ov in (0.01, 0.001)]
    for k in ("tangential_restitution", "spin_1", "normal_restitution", "rebound_angle_deg"):
        assert abs(errs[1][k]) < 0.5 * abs(errs[0][k]), (k, errs)
    assert abs(errs[1]["spin_1"]) < 1e-3 and abs(errs[1]["tangential_restitution"]) < 5e-3


def test_oblique_impact_sticks_below_the_threshold():
    # tan 20 deg = 0.36 < 1.26: the rigid theory has the contact point stop (beta = 0); the tangential
    # spring makes it reverse (beta > 0, Maw's regime): measured beta = +0.33 at 30 deg
    b = get_benchmark("oblique-impact")
    p = b.resolve({"incidence_deg": 20.0})
    assert not b.gross_sliding(p) and b.gross_sliding(b.resolve({"incidence_deg": 60.0}))
    ref, _ = b.references(p)
    assert ref["tangential_restitution"] == pytest.approx(0.0, abs=1e-12)
    a = run_case("oblique-impact", incidence_deg=20.0)
    assert a["measured"]["tangential_restitution"] > 0.0


# -- every engine against native at its own conventions ---------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("kw", [dict(incidence_deg=60.0), dict(incidence_deg=20.0),
                                dict(incidence_deg=35.0, radius_ratio=0.5, mass_ratio=0.3)])
def test_engine_equals_native_at_its_own_conventions(engine, kw):
    # measured: every observable within 4e-15 (YADE), 2e-16 (LAMMPS, LIGGGHTS) of the speed; at Eq. 5's
    # conventions instead the engines differ by up to 1.3e-3 (tangential restitution, 20 deg)
    tensile = "cutoff"
    a = run_case("oblique-impact", engine=engine, tensile=tensile, **kw)
    p = a["params"]
    own = get_engine(engine).capabilities
    assert (p["lever_arm"], p["history"]) == (own.lever_arm[0], own.history[0])
    b = run_case("oblique-impact", engine="native", tensile=tensile, lever_arm=p["lever_arm"], history=p["history"],
                 integrator=a["integrator"], **kw)
    for k, v in a["measured"].items():
        assert v == pytest.approx(b["measured"][k], abs=1e-9), k


@pytest.mark.parametrize("engine", ENGINES)
def test_engine_refuses_a_convention_it_does_not_follow(engine):
    own = get_engine(engine).capabilities
    other = next(h for h in physics.HISTORY_TURNS if h not in own.history)
    scene = get_benchmark("oblique-impact").build(get_benchmark("oblique-impact").resolve(
        {"lever_arm": own.lever_arm[0], "history": other, "tensile": "cutoff"}))
    line = get_engine(engine).unsupported(scene)
    assert line is not None and "contact.history" in line and "\n" not in line
