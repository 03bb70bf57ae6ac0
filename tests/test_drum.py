"""The rotating drum (:class:`fiberdem.scene.Drum`) and the ``drum-single`` benchmark.

Native tier: the scene's and scene files' checks, a drum that nothing touches computing nothing, the
rolling sphere against the exact period of its swing (:func:`fiberdem.analytic.drum_rolling_period`,
whatever omega), the rigid fiber against its exact rest angle on the sliding wall
(:func:`fiberdem.analytic.drum_fiber_rest_angle`).

Engine tier (markers ``lammps``, ``liggghts``, ``yade``; they run in CI, never skip): LAMMPS' turning
cylinder region against native velocity Verlet at its conventions (measured 1e-16 of the period,
2e-15 rad); LIGGGHTS' standing STL polygon (``polygon/along-face``) and YADE's standing facets
(``polygon/rigid``) against native at the same drum kind and their conventions (one sphere, friction);
both refuse the circle and a ramp in one line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import scenefile
from fiberdem.benchmarks import run_case
from fiberdem.engines import get_engine
from fiberdem.errors import SceneError
from fiberdem.scene import ContactLaw, Scene


def _drum_scene(position=(0.0, -0.08), radius=0.1, sphere=0.01, omega=2.0, contact=True):
    s = Scene(contact=ContactLaw(stiffness=1e4, tangential_stiffness=1e4, friction=0.5) if contact else None,
              gravity=np.array([0.0, -9.81]))
    s.add_sphere(position, sphere, 0.01)
    s.add_drum((0.0, 0.0), radius, omega)
    return s


@pytest.mark.parametrize("kw, key", [(dict(radius=0.005), "drum.radius"), (dict(position=(0.0, -0.1)), "spheres[0]"),
                                     (dict(omega=math.inf), "drum.angular_velocity"), (dict(contact=False), "drum")])
def test_a_bad_drum_is_one_line_naming_the_key(kw, key):
    with pytest.raises(SceneError) as err:
        _drum_scene(**kw).validate()
    line = str(err.value)
    assert f"`{key}" in line and "\n" not in line


def test_the_drum_is_plain_data():
    s = _drum_scene()
    s.drum.ramp_time = 0.5
    back = Scene.from_dict(s.to_dict())
    assert back.drum.radius == 0.1 and back.drum.angular_velocity == 2.0 and back.drum.ramp_time == 0.5
    assert back.drum.omega_at(0.25) == 1.0 and back.drum.omega_at(2.0) == 2.0
    assert "drum" not in Scene().to_dict()


def test_a_scene_file_drum_and_its_bad_keys(tmp_path):
    text = """[[spheres]]\nposition = [0.0, -0.08]\nradius = 0.01\nmass = 0.01\n[drum]\nradius = 0.1\n
angular_velocity = 2.0\n[contact]\nstiffness = 1e4\n[run]\nduration = 0.01\ndt_fraction = 0.05\n"""
    f = tmp_path / "drum.toml"
    f.write_text(text)
    sf = scenefile.load(str(f))
    assert sf.scene.drum.radius == 0.1 and sf.scene.drum.angular_velocity == 2.0
    f.write_text(text.replace("radius = 0.1", "raduis = 0.1"))
    with pytest.raises(Exception, match="drum.raduis"):
        scenefile.load(str(f))


def test_a_drum_nothing_touches_computes_no_contact():
    # a sphere falling freely inside a large drum: the drum term is looked at, no contact evaluated
    s = _drum_scene(position=(0.0, 0.0), radius=1.0)
    res = get_engine("native").run(s, dt=1e-4, steps=200)
    assert res.counters["contact_evaluations"] == 0 and res.counters["contact_searches"] == 200
    assert res.v[-1, 0, 1] == pytest.approx(-9.81 * 200 * 1e-4, rel=1e-12)  # free fall, exactly g t


@pytest.mark.parametrize("omega", [0.5, 8.0])
def test_rolling_period_is_exact_whatever_omega(omega):
    # exact: a pendulum of length (R - r)(1 + 2/5); measured 2.8e-5 (R = 0.1 m: the static overlap,
    # which reference_discrete counts: 5e-6); the acceptance is 1e-3
    a = run_case("drum-single", angular_velocity=omega)
    assert abs(a["rel_error"]["period"]) < 1e-4
    assert abs(a["rel_error_discrete"]["period"]) < 1e-5


@pytest.mark.parametrize("friction, n", [(0.3, 9), (0.8, 3)])
def test_fiber_rest_angle_is_the_balance_of_gravity_and_sliding_friction(friction, n):
    # exact: the force and moment balance with unequal normal forces; measured up to 6.3e-5 rad (n = 9),
    # 8e-6 rad (n = 3); the acceptance is 1e-3 rad
    a = run_case("drum-single", body="fiber", friction=friction, n_particles=n)
    assert abs(a["rel_error"]["rest_angle"]) < 2e-4


@pytest.mark.lammps
@pytest.mark.parametrize("body", ["sphere", "fiber"])
def test_lammps_drum_equals_native(body):
    a = run_case("drum-single", engine="lammps", body=body)
    p = a["params"]
    b = run_case("drum-single", engine="native", body=body, integrator="velocity-verlet", lever_arm=p["lever_arm"],
                 history=p["history"])
    for k, v in a["measured"].items():
        assert v == pytest.approx(b["measured"][k], rel=1e-12, abs=1e-13), k


@pytest.mark.liggghts
@pytest.mark.yade
@pytest.mark.parametrize("engine", ["liggghts", "yade"])
def test_facet_engines_refuse_the_circle_and_a_ramp_in_one_line(engine):
    scene = _drum_scene()
    scene.contact = ContactLaw(stiffness=1e4, tensile="cutoff")  # nothing else for either to refuse
    line = get_engine(engine).unsupported(scene)
    assert line is not None and "`drum`" in line and "(circle)" in line and "\n" not in line
    kind = get_engine(engine).capabilities.drum[0].split("/")[1]
    scene.add_drum((0.0, 0.0), 0.1, 2.0, facets=24, facet_velocity=kind)
    assert get_engine(engine).unsupported(scene) is None
    scene.drum.ramp_time = 0.1
    line = get_engine(engine).unsupported(scene)
    assert line is not None and "`drum.ramp_time` = 0.1" in line and "\n" not in line


def _polygon_period(facets, facet_velocity="rigid"):
    from fiberdem.benchmarks import get_benchmark

    b = get_benchmark("drum-single")
    p = b.resolve({"amplitude_deg": 20.0})
    s = b.build(p)
    s.add_drum((0.0, 0.0), s.drum.radius, s.drum.angular_velocity, facets=facets, facet_velocity=facet_velocity)
    s.validate()
    plan = b.plan(s, p)
    res = get_engine("native").run(s, dt=plan["dt"], steps=plan["steps"], record_every=plan["record_every"])
    return (b.measure(res, s, p)["period"] - b.period(p)) / b.period(p)


def test_the_polygon_drum_approaches_the_circle():
    # the rolling sphere (20 deg) on an N-gon of standing faces: measured against the circle's exact
    # period -6.9e-2 (N = 24, crossing vertices: sensitive), -1.2e-3 (96), 4.7e-4 (384), 4.7e-5 (1536;
    # the circle itself: 3.1e-5)
    far, near = _polygon_period(96), _polygon_period(1536)
    assert abs(near) < 1e-4 < abs(far) < 2e-3


def test_a_polygon_drum_is_plain_data_and_its_kind_is_checked():
    s = _drum_scene(position=(0.0, -0.085))
    s.add_drum((0.0, 0.0), 0.1, 2.0, facets=24, facet_velocity="along-face")
    s.validate()
    back = Scene.from_dict(s.to_dict())
    assert (back.drum.facets, back.drum.facet_velocity, back.drum.kind) == (24, "along-face", "polygon/along-face")
    assert get_engine("lammps").unsupported(back) is not None  # LAMMPS builds the circle only
    s.drum.facets = 2
    with pytest.raises(SceneError, match="drum.facets"):
        s.validate()


def _polygon_sphere(facets, facet_velocity, engine):
    """One sphere (r = 1 cm, 10 g) released 1 um above the bottom face of an N-gon drum (R = 10 cm,
    omega = 2 rad/s), friction 0.5, k_n = k_s = 1e6 N/m, at the engine's own tangential conventions.
    Released above the face, not resting on it: LIGGGHTS' set-up force evaluation creates a contact
    without advancing its shear history, native velocity Verlet's advances it (a contact slipping at
    t = 0 then differs by k_s v_t dt in the first half kick: measured 2.9e-7 m)."""
    from fiberdem.compare import with_convention

    s = Scene(contact=ContactLaw(stiffness=1e6, damping=20.0, tangential_stiffness=1e6, friction=0.5, tensile="cutoff"),
              gravity=np.array([0.0, -9.81]))
    s.add_sphere((0.0, -(0.1 * math.cos(math.pi / facets) - 0.01) + 1e-6), 0.01, 0.01)
    s.add_drum((0.0, 0.0), 0.1, 2.0, facets=facets, facet_velocity=facet_velocity)
    caps = get_engine(engine).capabilities
    return with_convention(s, caps.lever_arm[0], caps.history[0])


@pytest.mark.parametrize("engine", [pytest.param("liggghts", marks=pytest.mark.liggghts),
                                    pytest.param("yade", marks=pytest.mark.yade)])
@pytest.mark.parametrize("facets", [24, 96])
def test_facet_engine_polygon_drum_equals_native(engine, facets):
    # 0.05 s (1000 steps of 5e-5 s): the sphere slides, then rolls and is carried up to 1.61 deg,
    # short of the first vertex (7.5 deg at N = 24, 1.875 deg at N = 96): one face contact throughout
    # (in a corner, two stiff frictional contacts amplify round-off ~1e9-fold in 0.1 s).
    # Measured max |x - x_native| = 6.9e-17 m (LIGGGHTS), 6.8e-17 m (YADE) at N = 24 and 96, i.e.
    # 7e-16 R; |w - w_native| <= 5.4e-11 rad/s
    eng = get_engine(engine)
    scene = _polygon_sphere(facets, eng.capabilities.drum[0].split("/")[1], engine)
    assert scene.drum.kind in eng.capabilities.drum
    a = eng.run(scene, dt=5e-5, steps=1000, record_every=10)
    b = get_engine("native").run(scene, dt=5e-5, steps=1000, record_every=10, integrator=eng.default_integrator)
    angle = np.degrees(np.arctan2(b.x[:, 0, 0], -b.x[:, 0, 1]))
    assert 1.5 < angle.max() < 180.0 / facets  # carried up the bottom face, never into a corner
    assert np.abs(a.x - b.x).max() < 1e-9 * scene.drum.radius
    assert np.abs(a.w - b.w).max() < 1e-9


# -- the fiber's carry threshold ---------------------------------------------------------------------
def _corotating_lag(lever_arm, factor=1.05, overlap=1e-3):
    """A rigid fiber (5 spheres, mu = 0.5) started at the bottom turning with the wall at factor * the
    closed form's omega_c: (lag per revolution over the second and third, rad; the creep's kinematic
    prediction 2 pi (1 - c) <alpha_max> / R over them)."""
    from fiberdem import physics
    from fiberdem.benchmarks import get_benchmark
    from fiberdem.run import make_plan, run

    b = get_benchmark("drum-single")
    over = dict(body="fiber", measure="threshold", max_overlap=overlap, lever_arm=lever_arm, cycles=3)
    p = b.resolve(over)
    om = math.sqrt(factor * b.carry_reference(p) * p["gravity"] / b.center_radius(p))
    p = b.resolve({**over, "angular_velocity": om})
    s = b.build(p)
    plan = b.plan(s, p)
    res = run(s, "native", make_plan(s, "native", dt=plan["dt"], steps=plan["steps"],
                                     record_every=plan["record_every"]))
    idx = s.rigid_fibers[0].members
    cm = res.x[:, idx, :].mean(1)
    lag = np.unwrap(np.arctan2(cm[:, 0], -cm[:, 1])) - om * res.t
    R, r = p["drum_radius"], p["diameter"] / 2
    keep = res.t >= 2 * math.pi / om
    ends = res.x[keep][:, [idx[0], idx[-1]], :]
    alpha_max = (np.hypot(ends[..., 0], ends[..., 1]) + r - R).max(1).mean()
    c = physics.LEVER_ARMS[lever_arm][4]
    return -(lag[keep][-1] - lag[keep][0]) / (res.t[-1] - res.t[keep][0]) * 2 * math.pi / om, \
        2 * math.pi * (1 - c) * alpha_max / R


@pytest.mark.parametrize("lever_arm", ["radius", "half-overlap"])
def test_a_carried_fiber_creeps_by_its_contact_points_beyond_the_wall(lever_arm):
    # kinematics of a stuck contact: the contact point at the lever arm r - c alpha lies (1 - c) alpha
    # beyond the wall, so the more loaded end sticks and the fiber turns at omega R / (R + (1 - c)
    # alpha_max). Measured above Fr_c (1.05): 1.83e-3 rad per revolution against 1.89e-3 (radius),
    # 9.47e-4 against 9.42e-4 (half-overlap), at 1e-3 static overlap: within 4 %
    measured, predicted = _corotating_lag(lever_arm)
    assert measured == pytest.approx(predicted, rel=0.1)


def test_fiber_carry_threshold_by_bisection_in_omega():
    # exact: Fr_c = sqrt(1 + W^2) of the force and moment balance (2.0327 at mu = 0.5, 5 spheres);
    # measured 2.0309 (-9.2e-4; bracket 2e-3) at 1e-4 static overlap; the acceptance is 1 %
    a = run_case("drum-single", body="fiber", measure="threshold", cycles=2)
    assert abs(a["rel_error"]["carry_threshold"]) < 1e-2


@pytest.mark.lammps
def test_lammps_carry_threshold_equals_native():
    # the same bisection's decisions on LAMMPS' turning cylinder (radius-velocity: the creep's c = 0 as
    # native's radius): measured the same bracket, 2.0309 (-9.2e-4)
    a = run_case("drum-single", engine="lammps", body="fiber", measure="threshold", cycles=2, bracket=1e-2)
    b = run_case("drum-single", engine="native", body="fiber", measure="threshold", cycles=2, bracket=1e-2,
                 integrator="velocity-verlet", lever_arm=a["params"]["lever_arm"])
    assert a["measured"]["carry_threshold"] == pytest.approx(b["measured"]["carry_threshold"], rel=1e-2)
    assert abs(a["rel_error"]["carry_threshold"]) < 1e-2


def test_the_threshold_is_the_fibers_in_one_line():
    from fiberdem.errors import ParameterError

    with pytest.raises(ParameterError) as err:
        run_case("drum-single", body="sphere", measure="threshold")
    assert "`measure`" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.liggghts
def test_liggghts_fiber_rest_angle_equals_native_on_its_polygon():
    # the rigid fiber resting on LIGGGHTS' 384-gon (along-face) at 1e-5 static overlap against native on
    # the same polygon at LIGGGHTS' conventions: measured 3.5e-7 rad apart (the start in contact with the
    # sliding wall); the polygon's own error against the circle 8.8e-4 rad here (up to 3.4e-3 in the sweep)
    a = run_case("drum-single", engine="liggghts", body="fiber", max_overlap=1e-5)
    p = a["params"]
    b = run_case("drum-single", engine="native", body="fiber", max_overlap=1e-5, facets=p["facets"],
                 facet_velocity=p["facet_velocity"], lever_arm=p["lever_arm"], history=p["history"],
                 integrator=a["integrator"])
    assert a["measured"]["rest_angle"] == pytest.approx(b["measured"]["rest_angle"], abs=1e-6)
