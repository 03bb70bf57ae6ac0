"""The fabric in a drum (``fabric-drum``): many fibers in frictional contact, judged by statistics.

What is exact for a chaotic bed, and tested here in seconds:

- Froude similarity: the same Fr reached with 4 g (omega twice, k_n, the dashpot and the bonds scaled
  with it) is the same motion in the units R and sqrt(R / g): every scaling is a power of two, so the
  dimensionless trajectories agree to the last bit (measured: 0.0 in positions, 0.0 in 2 v);
- the observables of hand-built states with exact values (a rigid rotation's angular momentum and
  kinetic energy, the bed's angle, the fraction above the axis);
- native at LAMMPS' conventions against LAMMPS on one fabric, before the motion's divergence: within
  1e-9 of the fiber's length (measured 6.2e-15 L after 6000 steps, the fall and the first impacts);
- the study's verdicts on synthetic ensembles with known means.

The ensembles' agreement across engines and the energy balance are the study's (``fabric-drum`` sweep
and its claims), with the figures quoted in docs/fabric-drum.md.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.benchmarks import fabric_drum as F
from fiberdem.engines import get_engine
from fiberdem.engines.base import RunResult
from fiberdem.errors import ParameterError
from fiberdem.run import make_plan, run

BENCH = get_benchmark("fabric-drum")


def _run(engine: str, steps=None, **over):
    eng = get_engine(engine)
    p = BENCH.resolve(over, engine=eng)
    scene = BENCH.build(p)
    plan = BENCH.plan(scene, p)
    if steps is not None:
        plan = {**plan, "steps": steps, "record_every": max(1, steps // 20)}
    return scene, p, run(scene, eng, make_plan(scene, eng, dt=plan["dt"], steps=plan["steps"],
                                               record_every=plan["record_every"], integrator=p["integrator"]))


@pytest.mark.parametrize("model", ["rigid", "flexible", "bending"])
def test_froude_similarity_is_exact_at_four_times_gravity(model):
    """Fr = omega^2 R / g fixed, g -> 4 g: omega -> 2 omega, k_n = m g R / (alpha r)^2 -> 4 k_n, the
    dashpot sqrt(4 m k_n / (1 + beta^2)) -> 2x, EA and EI -> 4x, dt (a fraction of the smallest period)
    -> dt / 2. In the units R and sqrt(R / g) the equations of motion are the same, and each factor
    is a power of two, so the records agree bit for bit: x(t) = x'(t / 2), v = v' / 2."""
    base = dict(model=model, n_fibers=6, revolutions=0.5, settle_revolutions=0.0)
    s1, p1, r1 = _run("native", **base)
    s4, p4, r4 = _run("native", **base, gravity=4 * 9.81, axial_stiffness=4 * 2000.0, bending_stiffness=4 * 2e-5)
    assert r4.dt == r1.dt / 2 and r4.steps == r1.steps and len(r1.t) == len(r4.t) > 10
    np.testing.assert_array_equal(r4.t, r1.t / 2)
    np.testing.assert_array_equal(r4.x, r1.x)
    np.testing.assert_array_equal(r4.v, 2 * r1.v)
    # and the observables, which are dimensionless, are identical
    m1 = BENCH.series(r1, s1, p1)
    m4 = BENCH.series(r4, s4, p4)
    for q in F.OBSERVABLES[:1] + ("kinetic_energy", "torque_gravity", "contacts_per_sphere", "end_to_end"):
        np.testing.assert_array_equal(m4[q], m1[q], err_msg=q)


def test_series_of_a_rigid_rotation():
    """Spheres turning rigidly at Omega about the drum's axis: L = Omega (sum m rho^2 + sum I), the
    kinetic energy L Omega / 2, the bed's angle atan2(x_c, -y_c) and the fraction above the axis, exact."""
    p = BENCH.resolve({"model": "rigid", "n_fibers": 3})
    scene = BENCH.build(p)
    sp = scene.spheres
    rng = np.random.default_rng(1)
    n = sp.n
    omega = 1.7
    x = np.stack([sp.position + 0.001 * rng.standard_normal((n, 2)) * k for k in range(8)])
    v = np.stack([omega * np.stack([-xk[:, 1], xk[:, 0]], 1) for xk in x])
    w = np.full((8, n), omega)
    res = RunResult("hand", "", "symplectic-euler", 1e-3, 8, np.arange(8) * 1e-3, x, v, w)
    s = BENCH.series(res, scene, p)
    total = sp.mass.sum()
    unit = total * p["gravity"] * p["drum_radius"]
    L = omega * ((sp.mass[None] * (x**2).sum(2)).sum(1) + sp.inertia.sum())
    np.testing.assert_allclose(s["L"], L / unit, rtol=1e-13)
    np.testing.assert_allclose(s["kinetic_energy"], 0.5 * L * omega / unit, rtol=1e-13)
    com = (sp.mass[None, :, None] * x).sum(1) / total
    np.testing.assert_allclose(s["bed_angle"], np.arctan2(com[:, 0], -com[:, 1]), rtol=1e-14)
    np.testing.assert_allclose(s["above_axis"], (x[..., 1] > 0).mean(1))
    np.testing.assert_allclose(s["torque_gravity"], -total * p["gravity"] * com[:, 0] / unit, rtol=1e-13)
    assert abs(s["end_to_end"][0] - 1.0) < 1e-12  # record 0 is the built scene: straight fibers of (M - 1) d


#: steps of the comparison with LAMMPS: 0.065 s, the fibers fall 2 cm onto the wall and each other
STEPS = 6000


@pytest.mark.lammps
def test_native_at_lammps_conventions_follows_lammps_before_divergence():
    """One fabric (6 flexible fibers, friction, the turning circle), :data:`STEPS` steps (the fibers falling
    and the first impacts): LAMMPS against native velocity Verlet at LAMMPS' lever arm and history, within
    1e-9 of the fiber's length L."""
    over = dict(n_fibers=6, lever_arm="radius-velocity", history="rotate", integrator="velocity-verlet")
    _, p, nat = _run("native", steps=STEPS, **over)
    _, _, lmp = _run("lammps", steps=STEPS, **over)
    diff = float(np.abs(lmp.x - nat.x).max()) / p["fiber_length"]
    print(f"LAMMPS against native at its conventions: {diff:.2g} L")
    assert diff <= 1e-9, diff
    assert float(np.abs(nat.x[-1] - nat.x[0]).max()) > 0.1 * p["fiber_length"]  # they did move


def test_a_case_records_each_observable_with_its_error():
    case = run_case("fabric-drum", engine="native", n_fibers=4, revolutions=1.5, settle_revolutions=0.5)
    stats = case["statistics"]
    assert set(stats) == set(F.OBSERVABLES)
    for q in F.OBSERVABLES:
        assert case["measured"][q] == stats[q]["mean"]
        assert math.isfinite(stats[q]["error"]) and stats[q]["error"] >= 0 and stats[q]["n"] >= 8
    assert case["rel_error"] == {} and case["reference"] == {}
    assert math.isfinite(case["measured"]["energy_drift"]) and math.isfinite(case["measured"]["momentum_drift"])


def _table(shift: float, members: int = 8, seed: int = 0) -> pd.DataFrame:
    """A synthetic sweep table: variants native and lammps, members with their means drawn around 1
    (lammps' shifted by ``shift``) with a spread of 0.1, every observable."""
    rng = np.random.default_rng(seed)
    rows = []
    for variant, mu in (("native", 1.0), ("lammps", 1.0 + shift)):
        for k in range(members):
            for q in F.OBSERVABLES:
                rows.append({"variant": variant, "engine": variant, "integrator": "velocity-verlet", "status": "ok",
                             "model": "flexible", "seed": k, "quantity": q, "measured": rng.normal(mu, 0.1),
                             "statistical_error": 0.1})
    return pd.DataFrame(rows)


def test_verdicts_find_a_shift_of_many_errors_and_pass_none():
    """Ensembles of 8 members with a spread of 0.1: the mean's error is 0.1 / sqrt(8) = 0.035 per side,
    0.05 for the difference. A shift of 0.5 (10 errors) is inconsistent on every observable; no shift
    leaves every observable consistent at the family-wise 95 % level (a seed whose draws pass)."""
    bad = F.verdicts(_table(0.5))
    assert len(bad) == len(F.OBSERVABLES) and not bad["consistent"].any()
    assert (bad["z"] > 5).all()
    claims = BENCH.claims(_table(0.5))
    row = claims[claims["condition"] == "against native"].iloc[0]
    assert row["holds"] is False or row["holds"] == False  # noqa: E712
    same = BENCH.claims(_table(0.0))
    assert bool(same[same["condition"] == "against native"].iloc[0]["holds"])


def test_the_pairs_judged():
    assert F.pairs(["native", "native-vv", "lammps", "native-lammps", "yade", "native-yade"]) == [
        ("native-vv", "native"), ("lammps", "native"), ("lammps", "native-lammps"), ("native-lammps", "native"),
        ("yade", "native"), ("yade", "native-yade"), ("native-yade", "native")]


def test_a_fiber_of_fixed_thickness_overlaps_its_spheres():
    """fiber_diameter d: M spheres (L - d) / (M - 1) apart, the fiber's end-to-end length L, the
    bonds' stiffness EA over that spacing."""
    p = BENCH.resolve({"fiber_diameter": 0.04 / 6, "n_particles": 9, "n_fibers": 2})
    scene = BENCH.build(p)
    a = (0.04 - 0.04 / 6) / 8
    fiber = scene.flexible_fibers[0]
    x = scene.spheres.position[fiber.particles]
    np.testing.assert_allclose(np.linalg.norm(np.diff(x, axis=0), axis=1), a, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(x[-1] - x[0]) + 0.04 / 6, 0.04, rtol=1e-12)
    np.testing.assert_allclose(scene.bonds.stiffness, 2000.0 / a, rtol=1e-12)
    np.testing.assert_allclose(scene.spheres.radius, 0.04 / 12, rtol=1e-12)  # d / 2


def test_bad_input_is_one_line():
    with pytest.raises(ParameterError, match="fiber_length"):
        BENCH.resolve({"fiber_length": 0.25})
    with pytest.raises(ParameterError, match="fiber_diameter.*rigid fiber's spheres touch"):
        BENCH.resolve({"model": "rigid", "fiber_diameter": 0.005})
    # a fiber 4 cm long and 1 cm thick needs at least 4 spheres to touch or overlap
    with pytest.raises(ParameterError, match="at least L / d = 4 spheres"):
        BENCH.resolve({"fiber_diameter": 0.01, "n_particles": 3})
    # (L - d) / (M - 1) at M = 11 is d / 2: spheres two apart would touch the contact law
    with pytest.raises(ParameterError, match="at most 10 spheres"):
        BENCH.resolve({"fiber_diameter": 0.04 / 6, "n_particles": 11})
    with pytest.raises(ParameterError, match="settle_revolutions"):
        run_case("fabric-drum", engine="native", n_fibers=2, revolutions=0.5, settle_revolutions=0.5)
