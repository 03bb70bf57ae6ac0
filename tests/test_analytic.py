"""Tests of the exact references in fiberdem.analytic.

Each tolerance is annotated with where the expected value comes from.
"""

import numpy as np
import pytest
from scipy import integrate, special

from fiberdem import analytic as an

# Table 1 of the paper
TABLE1 = dict(N=5, m_p=0.0886, M=0.443, L=0.0425, e=0.9, d=0.0106, V0=-2.0)


# ----------------------------------------------------------------------------
# Rigid fiber (Eq. 11, 14-15)
# ----------------------------------------------------------------------------
def test_rigid_fiber_inertia_table1():
    t = TABLE1
    inertia = an.rigid_fiber_inertia(t["N"], t["d"], t["m_p"])
    # NOTES.md: with Table 1, I = 10.5 m_p d^2 (5 * 1/10 + (4+1+0+1+4)); exact arithmetic
    assert inertia == pytest.approx(10.5 * t["m_p"] * t["d"] ** 2, rel=1e-14)
    disk = an.rigid_fiber_inertia(t["N"], t["d"], t["m_p"], member="disk")
    # 5 * 1/8 + 10 = 10.625, exact arithmetic
    assert disk == pytest.approx(10.625 * t["m_p"] * t["d"] ** 2, rel=1e-14)
    # single particle: own inertia only (2/5 m r^2), exact
    assert an.rigid_fiber_inertia(1, 2.0, 3.0) == pytest.approx(0.4 * 3.0 * 1.0**2, rel=1e-14)
    with pytest.raises(ValueError):
        an.rigid_fiber_inertia(5, 0.01, 0.1, member="cube")


def _table1_bar():
    t = TABLE1
    return t["M"], an.rigid_fiber_inertia(t["N"], t["d"], t["m_p"]), t["L"]


def test_rigid_impact_beta_zero():
    M, inertia, L = _table1_bar()
    v, w = an.rigid_impact(M, inertia, L, 0.0, 0.9, -2.0)
    # NOTES.md limit beta = 0: omega+ = 0, V+ = -e V-; exact up to rounding
    assert w == pytest.approx(0.0, abs=1e-15)
    assert v == pytest.approx(1.8, rel=1e-14)
    assert isinstance(v, float) and isinstance(w, float)


def test_rigid_impact_energy_conserved_elastic():
    M, inertia, L = _table1_bar()
    beta = np.array([0.0, 10.0, 30.0, 43.0, 60.0, 89.0, 90.0])
    v, w = an.rigid_impact(M, inertia, L, beta, 1.0, -2.0)
    assert v.shape == w.shape == beta.shape
    ke_before = 0.5 * M * 2.0**2
    ke_after = 0.5 * M * v**2 + 0.5 * inertia * w**2
    # e = 1 conserves kinetic energy exactly (algebraic identity); rounding only
    np.testing.assert_allclose(ke_after, ke_before, rtol=1e-13)


def test_rigid_impact_sign_convention_and_contact_law():
    M, inertia, L = _table1_bar()
    e, vm = 0.9, -2.0
    beta = np.linspace(1.0, 90.0, 12)
    v, w = an.rigid_impact(M, inertia, L, beta, e, vm)
    h = 0.5 * L * np.sin(np.deg2rad(beta))
    # lower end on -x side, CCW positive: contact-point y-velocity is V - omega h;
    # Newton's restitution law at the contact point, algebraic identity
    np.testing.assert_allclose(v - w * h, -e * vm, rtol=1e-13)
    # angular impulse about the CM equals -h times the linear impulse (exact)
    np.testing.assert_allclose(inertia * w, -h * M * (v - vm), rtol=1e-13)
    assert np.all(w < 0)  # upward impulse at the left end -> clockwise
    # NOTES.md: V+ changes sign near beta = 43 deg for Table 1
    b = np.linspace(30, 60, 3001)
    vb, _ = an.rigid_impact(M, inertia, L, b, e, vm)
    crossing = b[np.argmax(vb < 0)]
    assert crossing == pytest.approx(43.0, abs=1.0)  # "near 43 deg" in NOTES.md


def test_effective_mass():
    M, inertia, L = _table1_bar()
    # lever arm 0 -> the body's mass, exact
    assert an.effective_mass(M, inertia, 0.0) == pytest.approx(M, rel=1e-15)
    # consistency with Eq. 14: omega+ = -h J/I with J = -(1+e) m_eff V-, exact identity
    h = 0.5 * L * np.sin(np.deg2rad(35.0))
    _, w = an.rigid_impact(M, inertia, L, 35.0, 0.9, -2.0)
    J = -(1.0 + 0.9) * an.effective_mass(M, inertia, h) * -2.0
    assert w == pytest.approx(-h * J / inertia, rel=1e-13)


# ----------------------------------------------------------------------------
# Duffing / taut string (Eq. 16-17)
# ----------------------------------------------------------------------------
def test_duffing_linear_limit():
    # b = 0: harmonic oscillator, T = 2 pi / sqrt(a) exactly (K(0) = pi/2)
    assert an.duffing_period(3.0, 0.0, 0.7) == pytest.approx(2 * np.pi / np.sqrt(3.0), rel=1e-14)
    amp = np.array([0.0, 1e-3, 1.0])
    np.testing.assert_allclose(an.duffing_period(2.0, 0.0, amp), 2 * np.pi / np.sqrt(2.0),
                               rtol=1e-14)


def test_duffing_small_amplitude_expansion():
    # Lindstedt-Poincare: omega = sqrt(a) (1 + 3/8 eps - 21/256 eps^2 + ...), eps = b A^2 / a,
    # i.e. omega^2 / a = 1 + 3/4 eps - 3/128 eps^2 + O(eps^3)
    a, b = 2.5, 1.7
    eps = np.array([1e-3, 3e-3, 1e-2, 3e-2])
    amp = np.sqrt(eps * a / b)
    omega2 = (2 * np.pi / an.duffing_period(a, b, amp)) ** 2
    second = (omega2 / a - 1.0 - 0.75 * eps) / eps**2
    # residual of the first-order formula is the second-order term; the O(eps^3)
    # remainder makes it differ by ~eps relative, 3 % at eps = 0.03
    np.testing.assert_allclose(second, -3.0 / 128.0, rtol=4e-2)


def _duffing_period_ode(a, b, amp):
    def rhs(t, y):
        return [y[1], -a * y[0] - b * y[0] ** 3]

    def half(t, y):  # velocity returns to zero (from negative) at x = -A: t = T/2
        return y[1]

    half.terminal = True
    half.direction = 1.0
    t_guess = 2 * np.pi / np.sqrt(a)
    sol = integrate.solve_ivp(rhs, (0.0, 2 * t_guess), [amp, 0.0], method="DOP853",
                              rtol=1e-11, atol=1e-13 * max(amp, 1.0), events=half)
    return 2.0 * sol.t_events[0][0]


@pytest.mark.parametrize("a,b,amp", [
    (1.0, 1.0, 1.0),
    (np.pi**2, 20.0 / 4.0 * np.pi**4, 0.1),  # Eq. 17, m = 1, EA/T0 = 20, A = 0.1 L
    (4 * np.pi**2, 5.0 * 16 * np.pi**4, 0.03),  # m = 2
    (1.0, 50.0, 2.0),  # strongly nonlinear, elliptic parameter close to 1/2
])
def test_duffing_vs_numerical_integration(a, b, amp):
    # direct integration with solve_ivp at rtol 1e-11; agreement to 1e-8 relative (brief)
    assert an.duffing_period(a, b, amp) == pytest.approx(_duffing_period_ode(a, b, amp), rel=1e-8)


def test_taut_string_period():
    L, rho, T0, EA = 0.6, 0.02, 50.0, 1000.0
    for m in (1, 2, 3):
        lin = 2 * L / m * np.sqrt(rho / T0)
        # linear limit of Eq. 16: 2 L / m sqrt(rho/T0); amplitude 1e-9 L -> correction ~1e-17
        assert an.taut_string_period(L, rho, T0, EA, 1e-9 * L, mode=m) == pytest.approx(lin,
                                                                                      rel=1e-13)
        # EA = 0 removes the cubic term at any amplitude (exact)
        assert an.taut_string_period(L, rho, T0, 0.0, 0.1 * L, mode=m) == pytest.approx(lin,
                                                                                     rel=1e-13)
    # dimensional scaling of Eq. 16-17 (definition): period = T'(a, b, A/L) * L sqrt(rho/T0)
    amp = np.array([0.01, 0.03, 0.1]) * L
    a, b = np.pi**2, EA / (4 * T0) * np.pi**4
    np.testing.assert_allclose(an.taut_string_period(L, rho, T0, EA, amp),
                               an.duffing_period(a, b, amp / L) * L * np.sqrt(rho / T0),
                               rtol=1e-14)
    # hardening: a larger amplitude gives a shorter period
    assert np.all(np.diff(an.taut_string_period(L, rho, T0, EA, amp)) < 0)


# ----------------------------------------------------------------------------
# Beaded string
# ----------------------------------------------------------------------------
def test_beaded_string_dispersion():
    L, rho, T0 = 0.6, 0.02, 50.0
    for N in (13, 49):
        for m in (1, 2, 3):
            cont = 2 * L / m * np.sqrt(rho / T0)
            disc = an.beaded_string_period(N, L, rho, T0, mode=m)
            freq_err = cont / disc - 1.0  # relative frequency error
            lead = -((np.pi * m / (2 * (N - 1))) ** 2) / 6.0
            # NOTES.md: dispersion ~ -(pi m/(2(N-1)))^2/6 (-0.29 % at N = 13);
            # next term is +x^4/120 relative, < 2 % of the leading term here
            assert freq_err == pytest.approx(lead, rel=2e-2)
    # converges to the continuous period
    errs = [an.beaded_string_period(N, L, rho, T0) / (2 * L * np.sqrt(rho / T0)) - 1
            for N in (13, 25, 49, 97)]
    assert np.all(np.diff(np.abs(errs)) < 0)


def test_beaded_string_mode_range():
    an.beaded_string_period(5, 1.0, 1.0, 1.0, mode=3)
    with pytest.raises(ValueError):
        an.beaded_string_period(5, 1.0, 1.0, 1.0, mode=4)
    # N = 3: a single free mass m = rho L/2 on two springs T0/(L/2): omega^2 = 2 T0/(m a)
    L, rho, T0 = 2.0, 0.5, 3.0
    a = L / 2
    assert an.beaded_string_period(3, L, rho, T0) == pytest.approx(
        2 * np.pi / np.sqrt(2 * T0 / (rho * a * a)), rel=1e-14)


# ----------------------------------------------------------------------------
# Hanging string / chain (Eq. 19-21)
# ----------------------------------------------------------------------------
def test_bessel_roots_and_continuous_hanging_string():
    k = an.bessel_j0_roots(4)
    # tabulated zeros of J0 (Abramowitz & Stegun 9.5), 7 digits
    np.testing.assert_allclose(k, [2.4048256, 5.5200781, 8.6537279, 11.7915344], rtol=1e-7)
    L, g = 0.5, 9.81
    for n in range(1, 5):
        # Eq. 21 literally
        assert an.hanging_string_period(L, -g, n) == pytest.approx(
            4 * np.pi / k[n - 1] * np.sqrt(L / g), rel=1e-14)
    x = np.linspace(0.0, L, 7)
    u = an.hanging_string_shape(x, L, mode=2)
    assert u.shape == x.shape
    assert u[0] == pytest.approx(1.0)  # J0(0) = 1 at the free end
    assert u[-1] == pytest.approx(0.0, abs=1e-14)  # fixed top at a root of J0
    # Eq. 20 solves Eq. 19: d/dx(g x U') + omega^2 U = 0; check by finite differences
    # (central differences, step 1e-4 L -> error ~1e-7 relative to omega^2 U)
    omega = 2 * np.pi / an.hanging_string_period(L, g, 2)
    xs, dx = np.linspace(0.1 * L, 0.9 * L, 5), 1e-4 * L

    def flux(xx):
        return g * xx * (an.hanging_string_shape(xx + dx / 2, L, 2)
                         - an.hanging_string_shape(xx - dx / 2, L, 2)) / dx

    lhs = (flux(xs + dx / 2) - flux(xs - dx / 2)) / dx
    np.testing.assert_allclose(lhs, -omega**2 * an.hanging_string_shape(xs, L, 2),
                               atol=1e-5 * omega**2)


def test_hanging_chain_small_cases():
    g, a = 9.81, 0.1
    # N = 2: one free particle on a segment of tension m g: omega^2 = g/a (a pendulum)
    assert an.hanging_chain_periods(2, a, g, 1)[0] == pytest.approx(2 * np.pi * np.sqrt(a / g),
                                                                   rel=1e-14)
    # N = 3: matrix [[1, -1], [-1, 3]], eigenvalues 2 -+ sqrt(2) (exact)
    lam = np.array([2 - np.sqrt(2), 2 + np.sqrt(2)])
    np.testing.assert_allclose(an.hanging_chain_periods(3, a, g, 2),
                               2 * np.pi / np.sqrt(lam * g / a), rtol=1e-13)
    with pytest.raises(ValueError):
        an.hanging_chain_periods(3, a, g, 3)


@pytest.mark.parametrize("N", [5, 13, 49])
def test_hanging_chain_laguerre(N):
    # the recursion j u_{j+1} = (2j-1-lambda) u_j - (j-1) u_{j-1} is Laguerre's
    # recurrence with u_j = L_{j-1}(lambda); u_N = 0 => lambda are the zeros of L_{N-1}
    g, a = 9.81, 0.01
    n_modes = 4
    periods, shapes = an.hanging_chain_modes(N, a, g, n_modes)
    lam = (2 * np.pi / periods) ** 2 * a / g
    x_lag, _ = special.roots_laguerre(N - 1)
    np.testing.assert_allclose(lam, np.sort(x_lag)[:n_modes], rtol=1e-10)
    # eigenvectors: u_j = L_{j-1}(lambda), j = 1 (bottom) .. N-1, u_N = 0 (top)
    for i in range(n_modes):
        u = np.array([special.eval_laguerre(j - 1, lam[i]) for j in range(N, 0, -1)])
        u /= np.max(np.abs(u)) * np.sign(u[-1])
        np.testing.assert_allclose(shapes[i], u, atol=1e-9)  # rounding in L_{N-1}(lambda)
    assert shapes.shape == (n_modes, N)
    assert np.all(shapes[:, 0] == 0.0)
    assert np.all(shapes[:, -1] > 0)
    np.testing.assert_allclose(np.max(np.abs(shapes), axis=1), 1.0, rtol=1e-14)
    # mode n has n-1 sign changes
    for i in range(n_modes):
        s = np.sign(shapes[i, 1:])
        assert np.count_nonzero(s[1:] != s[:-1]) == i
    np.testing.assert_allclose(an.hanging_chain_periods(N, a, g, n_modes), periods, rtol=1e-12)
    assert np.all(np.diff(periods) < 0)


def _chain_errors(N, convention, n_modes=4, a=0.01, g=9.81):
    T = an.hanging_chain_periods(N, a, g, n_modes)
    L = an.hanging_chain_length(N, a, convention)
    Tc = np.array([an.hanging_string_period(L, g, n) for n in range(1, n_modes + 1)])
    return T / Tc - 1.0


def test_hanging_chain_length():
    assert an.hanging_chain_length(13, 0.01, "edge") == pytest.approx(0.125)
    assert an.hanging_chain_length(13, 0.01, "span") == pytest.approx(0.12)
    with pytest.raises(ValueError):
        an.hanging_chain_length(13, 0.01, "centre")


def test_hanging_chain_edge_convention_second_order():
    e25, e49, e97 = (_chain_errors(N, "edge") for N in (25, 49, 97))
    # second order: halving the spacing divides the error by ~4; for the exact
    # asymptotic -(k^2-2)/(6 (4N-2)^2) of the Laguerre zeros the ratio is
    # (386/194)^2 = 3.96 between N = 49 and 97
    assert np.all(np.abs(e49) / np.abs(e97) > 3.8)
    assert np.all(np.abs(e25) / np.abs(e49) > 3.8)
    k = an.bessel_j0_roots(4)
    for N, err in ((49, e49), (97, e97)):
        pred = -(k**2 - 2) / (6 * (4 * N - 2) ** 2)
        # leading term of the Laguerre-zero asymptotics (Tricomi / Szego 6.31);
        # next term is O(N^-4), < 1 % here
        np.testing.assert_allclose(err, pred, rtol=2e-2)
    assert np.all(np.abs(e97) < 2e-4)


def test_hanging_chain_span_convention_first_order():
    for N in (49, 97):
        err = _chain_errors(N, "span")
        # NOTES.md: about +25/N % = +1/(4N); within 20 % for mode 1
        assert err[0] == pytest.approx(1.0 / (4 * N), rel=0.2)
        # every mode is first order, positive, with a negative next-order term growing with n
        assert np.all(err > 0)
        assert np.all(np.diff(err) < 0)


def _shape_errors(N, n_modes=4, a=0.01, g=9.81):
    _, shapes = an.hanging_chain_modes(N, a, g, n_modes)
    L = an.hanging_chain_length(N, a, "edge")
    x = (N - np.arange(N) - 0.5) * a  # height above the free end, top particle at x = L
    errs = []
    for n in range(1, n_modes + 1):
        ref = an.hanging_string_shape(x, L, n)
        # normalise the J0 samples like the discrete shapes (max |u| = 1): at the bottom
        # particle J0(k sqrt(a/2L)) ~ 1 - lambda/2, an O(k^2/8N) offset otherwise
        # (Hilb's formula: exp(-lambda/2) L_{j-1}(lambda) ~ J0(k sqrt((j-1/2)/(N-1/2))))
        ref = ref / np.max(np.abs(ref))
        errs.append(np.max(np.abs(shapes[n - 1] - ref)))
    return np.array(errs)


def test_hanging_chain_shapes_approach_bessel():
    e49, e97 = _shape_errors(49), _shape_errors(97)
    # brief: within a few percent at N = 97; measured max |du| 7e-7, 1.4e-4, 1e-3, 4e-3
    # for modes 1-4
    assert np.all(e97 < 1e-2)
    # and the approach is second order (measured ratio ~4 between N = 49 and 97)
    assert np.all(e49 / e97 > 3.5)
