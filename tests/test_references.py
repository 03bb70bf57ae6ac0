"""Exact references of the discrete models (:mod:`fiberdem.references`) and the error budget built
on them (:mod:`fiberdem.benchmarks._budget`).

The references are checked against closed forms where the discrete model has one (a linear
spring-dashpot at beta = 0, with and without the tensile tail; energy conservation of an elastic
impact; the beaded string's and the hanging chain's linear spectra), against scipy's own
``solve_ivp`` (the compiled solver is scipy's DOP853 tableau and step control), and never against
the engines. Every bound is derived from the measured figure written beside it.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from fiberdem import analytic
from fiberdem import references as R
from fiberdem.benchmarks._signal import period_from_zero_crossings

# --- independence ----------------------------------------------------------------------------------


def test_references_import_nothing_of_the_package():
    tree = ast.parse(Path(R.__file__).read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "a relative import in fiberdem.references"
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "dataclasses", "numba", "numpy", "scipy", "time", "functools"}


# --- rigid impact ----------------------------------------------------------------------------------

# Table 1: 5 spheres of d = 0.0106 m, m_p = 0.0886 kg, V- = -2 m/s, e = 0.9; k_n for 1 % overlap (Eq. 7)
N, D, MP, V0, E = 5, 0.0106, 0.0886, -2.0, 0.9
M = N * MP
I = analytic.rigid_fiber_inertia(N, D, MP)
OFFSETS = D * (np.arange(N) - 0.5 * (N - 1))
BETA_E = math.pi / math.log(E)
KN = MP * (abs(V0) / (0.01 * D / 2) * math.exp(-math.atan(BETA_E) / BETA_E)) ** 2


def _impact(angle_deg, damping_mass, tensile="tail", stiffness=KN, restitution=E):
    beta = math.radians(angle_deg)
    h = 0.5 * (N - 1) * D * math.sin(beta)
    m = analytic.effective_mass(M, I, h) if damping_mass == "effective" else damping_mass
    b = math.pi / math.log(restitution) if restitution < 1 else -math.inf
    c = 0.0 if math.isinf(b) else math.sqrt(4 * m * stiffness / (1 + b * b))  # Eq. 6
    gap = 1e-5
    height = D / 2 + gap + 0.5 * (N - 1) * D * math.cos(beta)
    return R.rigid_wall_impact(M, I, OFFSETS, D / 2, height, beta, V0, stiffness, c, tensile), c


def test_tail_contact_at_beta_0_has_eq6_restitution_and_half_a_damped_period():
    # beta = 0: a linear oscillator of the body's mass M; Eq. 6 with m = M gives V+ = -e V- exactly,
    # and the tail contact lasts pi / omega_d. Measured: 2.3e-13 of |V-|, duration to 2.4e-13 relative
    out, c = _impact(0.0, "effective")
    assert out["velocity_after"] == pytest.approx(-E * V0, abs=1e-12 * abs(V0))
    assert out["angular_velocity_after"] == 0.0
    zeta = c / (2 * math.sqrt(KN * M))
    omega_d = math.sqrt(KN / M) * math.sqrt(1 - zeta**2)
    assert out["contact_time"] == pytest.approx(math.pi / omega_d, rel=1e-12)
    assert out["spheres"] == [0]


def test_cutoff_contact_at_beta_0_releases_when_the_force_vanishes():
    # closed form of the cutoff law (force clipped at 0) for x'' + 2 zeta w x' + w^2 x = 0 from
    # x = 0, x' = v0: the force k x + c x' vanishes at phase phi* = pi - atan(2 zeta s / (1 - 2 zeta^2)),
    # s = sqrt(1 - zeta^2), where x'/v0 = exp(-zeta phi*/s) (cos phi* - zeta/s sin phi*); derived here.
    # Table 1: e = 0.902026 for 0.9; measured 4.5e-12 of |V-| (the event at the force's zero)
    out, c = _impact(0.0, "effective", tensile="cutoff")
    zeta = c / (2 * math.sqrt(KN * M))
    s = math.sqrt(1 - zeta**2)
    phi = math.pi - math.atan(2 * zeta * s / (1 - 2 * zeta**2))
    e_cut = -math.exp(-zeta * phi / s) * (math.cos(phi) - zeta / s * math.sin(phi))
    assert e_cut > E  # the clipped law dissipates less than the tail
    assert out["velocity_after"] == pytest.approx(-e_cut * V0, abs=2e-11 * abs(V0))


@pytest.mark.parametrize("angle", [30.0, 60.0])
def test_elastic_impact_conserves_kinetic_energy(angle):
    # e = 1: no dashpot, M V^2 + I w^2 is conserved through the contact (measured 1.8e-12 at 30 deg,
    # 6e-14 at 60 deg)
    out, _ = _impact(angle, "effective", restitution=1.0)
    before = M * V0**2
    after = M * out["velocity_after"] ** 2 + I * out["angular_velocity_after"] ** 2
    assert after == pytest.approx(before, rel=1e-11)


def test_impact_tends_to_eq14_15_as_the_contact_shortens():
    # Eq. 14-15 is the limit of a contact of vanishing duration (the bar cannot turn while it
    # touches): the exact model's V+ approaches it linearly in the allowed overlap. Measured at
    # beta = 30 deg (effective damping mass): dV+/|V-| = -3.676e-3 at 1 %, -3.696e-4 at 0.1 %,
    # -3.698e-5 at 0.01 % (ratios 0.1005, 0.1001)
    v_eq, _ = analytic.rigid_impact(M, I, (N - 1) * D, 30.0, E, V0)
    errs = []
    for overlap in (0.01, 0.001, 0.0001):
        k = MP * (abs(V0) / (overlap * D / 2) * math.exp(-math.atan(BETA_E) / BETA_E)) ** 2
        out, _ = _impact(30.0, "effective", stiffness=k)
        errs.append(abs(out["velocity_after"] - v_eq) / abs(V0))
    assert errs[0] == pytest.approx(3.68e-3, rel=0.02)
    assert errs[1] / errs[0] == pytest.approx(0.1, rel=0.02)
    assert errs[2] / errs[1] == pytest.approx(0.1, rel=0.02)


# --- chains ------------------------------------------------------------------------------------


def _string(n, amplitude, ea=200.0, t0=10.0, rho=0.01, length=1.0):
    from fiberdem.benchmarks.taut_string import equal_chord_sine
    from fiberdem.physics import bond_for_tension

    a = length / (n - 1)
    k, l0 = bond_for_tension(ea, a, t0)
    pos = equal_chord_sine(n, length, amplitude * length, 1)
    fixed = np.zeros(n, bool)
    fixed[[0, -1]] = True
    phi = np.sin(np.pi * np.arange(n) / (n - 1))
    return dict(position=pos, mass=np.full(n, rho * a), fixed=fixed, bond_i=np.arange(n - 1),
                bond_j=np.arange(1, n), stiffness=np.full(n - 1, k), rest_length=np.full(n - 1, l0),
                projection=phi, axis=1, amplitude=amplitude * length)


def test_compiled_solver_is_scipy_solve_ivp_dop853():
    # the same right-hand side, tableau and tolerance: the compiled solve and scipy's solve_ivp
    # (DOP853, rtol 1e-12) give the same signal to their tolerance (their step sequences differ: the
    # compiled one ends a step on every sample); measured max difference 7.2e-14 of the amplitude in
    # q, 6.2e-13 in q' (string N = 13, A = 0.05 L, 3 periods)
    kw = _string(13, 0.05)
    period = analytic.beaded_string_period(13, 1.0, 0.01, 10.0)
    a = R.chain_signal(**kw, t_end=3 * period, sample_dt=period / 100, solver="compiled")
    b = R.chain_signal(**kw, t_end=3 * period, sample_dt=period / 100, solver="scipy")
    scale = np.abs(a.q).max()
    assert np.abs(a.q - b.q).max() <= 3e-13 * scale
    assert np.abs(a.qdot - b.qdot).max() <= 2e-12 * np.abs(a.qdot).max()


def test_string_at_small_amplitude_is_the_beaded_string_with_duffings_shift():
    # A = 1e-6 L: the period is the closed-form beaded string's, shortened by the leading term of the
    # Duffing reduction, (3/8) (b/a) A^2 = (3/8) (EA/4T0) pi^2 A^2 = 1.850e-11 (Eq. 17); measured
    # -1.869e-11 (the discrete string's cubic coefficient differs from the continuum's by about
    # (pi/(2(N-1)))^2 = 1.7 % at N = 13), by the zero-crossing fit and by the exact crossings alike
    n, amp = 13, 1e-6
    kw = _string(n, amp)
    period = analytic.beaded_string_period(n, 1.0, 0.01, 10.0)
    sig = R.chain_signal(**kw, t_end=10 * period, sample_dt=period / 100)
    shift = -(3 / 8) * (200.0 / 40.0) * np.pi**2 * amp**2
    t = np.linspace(0, 10 * period, 4001)
    assert period_from_zero_crossings(t, sig(t)) / period - 1 == pytest.approx(shift, rel=0.03)
    tc = sig.zeros()
    assert 2 * np.polyfit(np.arange(len(tc)), tc, 1)[0] / period - 1 == pytest.approx(shift, rel=0.03)


def test_signal_zeros_are_the_roots_of_its_interpolant():
    # a sinusoid sampled 100 times a period: the quintic Hermite pieces' roots are its zeros
    # (k pi - phase)/omega; measured to 2.4e-15 of the period
    period, phase = 0.37, 0.3
    w, h = 2 * np.pi / period, period / 100
    t = np.arange(0, 20 * period, h)
    sig = R.Signal(0.0, h, np.sin(w * t + phase), w * np.cos(w * t + phase), -w * w * np.sin(w * t + phase))
    z = sig.zeros()
    assert len(z) == 40
    np.testing.assert_allclose(z, (np.arange(1, 41) * np.pi - phase) / w, rtol=0, atol=1e-14 * period)


def test_hanging_chain_at_small_amplitude_has_the_laguerre_spectrum():
    # the discrete chain's small-oscillation period, an exact tridiagonal eigenproblem whose
    # eigenvalues are zeros of a Laguerre polynomial; started in its own mode shape at 1e-6 of the
    # length (measured 1e-10)
    from fiberdem.physics import bond_for_tension

    n, a, rho, g, ea = 7, 0.1, 0.1, 9.81, 500.0
    m = rho * a
    periods, shapes = analytic.hanging_chain_modes(n, a, g, 2)
    tension = (n - 1 - np.arange(n - 1)) * m * g
    k, l0 = bond_for_tension(ea, a, tension)
    pos = np.stack([1e-6 * shapes[1], -a * np.arange(n)], axis=1)
    fixed = np.zeros(n, bool)
    fixed[0] = True
    sig = R.chain_signal(pos, np.full(n, m), fixed, np.arange(n - 1), np.arange(1, n), k, l0,
                         projection=shapes[1], axis=0, t_end=6 * periods[1], sample_dt=periods[1] / 100,
                         gravity=(0.0, -g), amplitude=1e-6)
    t = np.linspace(0, 6 * periods[1], 3001)
    assert period_from_zero_crossings(t, sig(t)) == pytest.approx(periods[1], rel=1e-9)


# --- the error budget of the benchmarks ----------------------------------------------------------


@pytest.fixture
def results(tmp_path, monkeypatch):
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path))
    return tmp_path


def test_string_budget_adds_up_and_its_time_step_part_is_second_order(results):
    from fiberdem.benchmarks import run_case

    over = dict(n_particles=13, amplitude=0.03, cycles=6)
    a = run_case("taut-string", engine="native", dt_fraction=0.05, **over)
    b = run_case("taut-string", engine="native", dt_fraction=0.025, **over)
    for c in (a, b):
        parts = c["error_budget"]["period"]
        assert parts["total"] == c["rel_error"]["period"]
        # the parts multiply: interaction = discretisation x model (to rounding)
        assert parts["interaction"] == pytest.approx(parts["discretisation"] * parts["model"], rel=1e-6)
        # dispersion of the beaded string, -(pi/(2(N-1)))^2/6 in the frequency (NOTES.md): +2.86e-3 in
        # the period at N = 13
        assert parts["discretisation"] == pytest.approx(2.86e-3, rel=0.005)
        # reading the zero crossings between records: measured 6.3e-9 and -3.3e-8 here
        assert abs(parts["measurement"]) < 1e-7
    # the model part is the physics' alone: the same at both dt (measured: identical)
    assert a["error_budget"]["period"]["model"] == pytest.approx(b["error_budget"]["period"]["model"], abs=1e-14)
    ta = a["error_budget"]["period"]["time_step"]
    tb = b["error_budget"]["period"]["time_step"]
    # symplectic Euler on a slow mode: the period's error is second order in dt (measured: -3.86e-6
    # at T_min/20, ratio 3.97 when halved)
    assert abs(ta) < 1e-5
    assert ta / tb == pytest.approx(4.0, rel=0.02)
    # the exact discrete solution is cached by the physics: the second case did not solve again
    assert b["reference_cpu_s"] < 0.5 * a["reference_cpu_s"]
    assert list((results / "cache" / "references").glob("*.npz"))


def test_impact_budget_tells_the_time_step_from_the_overlap_floor(results):
    from fiberdem.benchmarks import run_case

    c = run_case("rigid-impact", engine="native", angle_deg=30.0, damping_mass="effective", dt_fraction=0.001)
    parts = c["error_budget"]["velocity_after"]
    # measured: time step 4.6e-6, model (the 1 % overlap floor) -3.676e-3, total -3.671e-3 of |V-|
    assert abs(parts["time_step"]) < 2e-5
    assert parts["model"] == pytest.approx(-3.68e-3, rel=0.01)
    assert parts["discretisation"] == 0.0
    assert abs(parts["interaction"]) < 1e-15
    assert c["reference_linear"] == c["reference"]
