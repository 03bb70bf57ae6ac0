"""The rotating drum (:class:`fiberdem.scene.Drum`) and the ``drum-single`` benchmark.

Native tier: the scene's and scene files' checks, a drum that nothing touches computing nothing, the
rolling sphere against the exact period of its swing (:func:`fiberdem.analytic.drum_rolling_period`,
whatever omega), the rigid fiber against its exact rest angle on the sliding wall
(:func:`fiberdem.analytic.drum_fiber_rest_angle`).

Engine tier (marker ``lammps``; it runs in CI, never skips): LAMMPS' turning cylinder region against
native velocity Verlet at its conventions (measured 1e-16 of the period, 2e-15 rad); LIGGGHTS and
YADE refuse the drum in one line.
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
def test_facet_engines_refuse_the_drum_in_one_line(engine):
    scene = _drum_scene()
    scene.contact = ContactLaw(stiffness=1e4, tensile="cutoff")  # nothing else for either to refuse
    line = get_engine(engine).unsupported(scene)
    assert line is not None and "`drum`" in line and "\n" not in line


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
    # period -1.6e-2 (N = 24), -1.1e-3 (96), 4.7e-4 (384), 4.7e-5 (1536; the circle itself: 3.1e-5)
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
