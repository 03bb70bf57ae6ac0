"""The exact references of the rotating drum (``drum-single``) in :mod:`fiberdem.analytic`, checked
against computations written here independently: Newton-Euler in vector form with the contact forces
solved from the constraints at every instant, integrated with ``solve_ivp``; the balances of forces and
moments written as vectors and solved numerically; the carry criterion as a linear program over the
contact forces, scanned over the angle. Nothing here reuses the closed forms it checks.

Setting (as in the module): gravity along -y, the drum's circle of radius R at the origin turning
counter-clockwise at omega, angles about the axis from the bottom, counter-clockwise positive.

Every bound is a measured figure (written beside it) with a margin of at most about 50 times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from fiberdem import analytic as an

G = 9.81
R, RS = 0.1, 0.01  # drum radius, sphere radius (m)
FEEDBACK = 30.0  # 1/s: the Baumgarte rate holding the integrated constraints against drift


def cross(a, b):
    """z component of the cross product of two plane vectors."""
    return a[0] * b[1] - a[1] * b[0]


def zcross(w, a):
    """w z x a for a plane vector a."""
    return np.array([-w * a[1], w * a[0]])


# -- the rolling sphere ----------------------------------------------------------------------------------
def rolling_sphere_rhs(omega, c, lever, wall_radius, m=1.0):
    """Newton-Euler of a sphere (centre p, velocity v, spin w) held on the circle |p| = R - r by the
    normal force N and rolling without slipping on the wall turning at omega: the material point at
    the lever arm from the centre, p + lever p_hat, moves with the wall point at wall_radius p_hat.
    The five unknowns (a, w', N, F) solve the two force equations, the moment about the centre and the
    two constraints differentiated twice (|p|^2 constant) and once (the slip velocity zero), each with
    a feedback on its own value, so that omega enters the integration through the slip velocity."""
    inertia = c * m * RS * RS
    rho0 = R - RS

    def rhs(t, y):
        p, v, w = y[0:2], y[2:4], y[4]
        rho = math.hypot(*p)
        n = p / rho  # out of the drum
        tan = zcross(1.0, n)
        ndot = (v - np.dot(v, n) * n) / rho
        tdot = zcross(1.0, ndot)
        A = np.zeros((5, 5))
        b = np.zeros(5)
        A[0, :] = [m, 0.0, 0.0, n[0], -tan[0]]  # m a + N n - F tan = m g
        A[1, :] = [0.0, m, 0.0, n[1], -tan[1]]
        b[0:2] = [0.0, -m * G]
        A[2, :] = [0.0, 0.0, inertia, 0.0, -cross(lever * n, tan)]  # I w' = (lever n) x (F tan)
        # |p|^2 = rho0^2 twice differentiated, with a Baumgarte feedback on its drift
        A[3, :] = [p[0], p[1], 0.0, 0.0, 0.0]
        b[3] = -np.dot(v, v) - 2.0 * FEEDBACK * np.dot(p, v) - 0.5 * FEEDBACK ** 2 * (rho * rho - rho0 * rho0)
        # the slip velocity of the material point against the wall, along tan:
        # s = (v + w z x (lever n) - omega z x (wall_radius n)) . tan = v.tan + w lever - omega wall_radius
        # (z x n = tan), so ds/dt = a.tan + v.tdot + w' lever = -FEEDBACK s (omega enters through s)
        slip = np.dot(v + zcross(w, lever * n) - zcross(omega, wall_radius * n), tan)
        A[4, :] = [tan[0], tan[1], np.dot(zcross(1.0, lever * n), tan), 0.0, 0.0]
        b[4] = -np.dot(v, tdot) - FEEDBACK * slip
        ax, ay, wdot, _, _ = np.linalg.solve(A, b)
        return [v[0], v[1], ax, ay, wdot]

    return rhs


def rolling_periods(omega, amplitude, c=0.4, lever=RS, wall_radius=R, n_periods=2):
    """Release the sphere at rest at the angle amplitude (spinning with the wall at the contact) and
    return the times of its returns to the turning point theta = amplitude (theta' from + to -)."""
    rho = R - RS
    y0 = [rho * math.sin(amplitude), -rho * math.cos(amplitude), 0.0, 0.0, omega * wall_radius / lever]

    def turning(t, y):
        return cross(y[0:2], y[2:4])  # |p|^2 theta'

    turning.direction = -1.0
    guess = 2.0 * math.pi * math.sqrt(rho * (1.0 + c * RS * RS / lever ** 2) / G)
    sol = integrate.solve_ivp(rolling_sphere_rhs(omega, c, lever, wall_radius), (0.0, (n_periods + 0.6) * guess * 1.2),
                              y0, method="DOP853", rtol=1e-12, atol=1e-15, events=turning, dense_output=True)
    assert sol.status == 0
    return sol.t_events[0][sol.t_events[0] > 1e-6], sol  # not the release itself


@pytest.mark.parametrize("omega", [0.0, 7.0, -4.0])
@pytest.mark.parametrize("amplitude", [0.05, 1.2])
def test_rolling_period_is_the_pendulum_whatever_omega(omega, amplitude):
    # the period of Newton-Euler with the rolling constraint on the moving wall (integrated here) is the
    # pendulum of length (R - r)(1 + c) at any omega and amplitude: measured 4e-15 relative
    times, _ = rolling_periods(omega, amplitude)
    ref = an.drum_rolling_period(R, RS, G, 0.4, amplitude)
    assert len(times) >= 2
    assert times[0] == pytest.approx(ref, rel=2e-13)
    assert times[1] - times[0] == pytest.approx(ref, rel=2e-13)


def test_rolling_angle_follows_the_exact_pendulum():
    # theta(t) of the integration against the Jacobi form at a large amplitude, two omegas:
    # measured 8e-14 rad
    for omega in (0.0, 5.0):
        _, sol = rolling_periods(omega, 1.2, n_periods=1)
        t = np.linspace(0.0, an.drum_rolling_period(R, RS, G, 0.4, 1.2), 37)
        p = sol.sol(t)[0:2]
        theta = np.arctan2(p[0], -p[1])
        assert np.max(np.abs(theta - an.drum_rolling_angle(t, R, RS, G, 0.4, 1.2))) < 4e-12


def test_rolling_period_at_another_lever_arm():
    # an engine's lever arm a (force applied at a from the centre, wall velocity taken at any radius):
    # the length (R - r)(1 + c r^2 / a^2); measured 2e-16 relative
    times, _ = rolling_periods(3.0, 0.3, lever=0.9 * RS, wall_radius=R - 0.05 * RS, n_periods=1)
    assert times[0] == pytest.approx(an.drum_rolling_period(R, RS, G, 0.4, 0.3, lever_arm=0.9 * RS), rel=1e-14)


def test_rolling_period_limits():
    # small amplitude: 2 pi sqrt((R - r)(1 + c)/g) exactly; the first correction of the pendulum,
    # T0 (1 + theta^2/16), at theta = 0.01 (the next term, 11/3072 theta^4, is 4e-11)
    t0 = 2.0 * math.pi * math.sqrt((R - RS) * 1.4 / G)
    assert an.drum_rolling_period(R, RS, G) == pytest.approx(t0, rel=1e-15)
    assert an.drum_rolling_period(R, RS, G, amplitude=0.01) == pytest.approx(t0 * (1 + 1e-4 / 16), rel=1e-10)
    # c = 0 is the point pendulum of length R - r; a disk (c = 1/2) swings slower than a sphere
    assert an.drum_rolling_period(R, RS, G, 0.0) == pytest.approx(2 * math.pi * math.sqrt((R - RS) / G), rel=1e-15)
    assert an.drum_rolling_period(R, RS, G, 0.5) > an.drum_rolling_period(R, RS, G, 0.4)
    with pytest.raises(ValueError):
        an.drum_rolling_period(RS, RS, G)  # no room in the drum
    with pytest.raises(ValueError):
        an.drum_rolling_period(R, RS, G, amplitude=math.pi)  # the separatrix


# -- the sliding point body and the fiber at rest in the lab ---------------------------------------------
MU = 0.5


def test_point_rest_angle_balances_gravity_and_kinetic_friction():
    # at rest in the lab: N = m g cos theta from the radial balance, then the tangential balance in
    # vector form, friction mu N along the wall's motion: zero to round-off (measured 1.8e-15 m/s^2)
    for mu in (0.1, 0.5, 2.0):
        th = an.drum_point_rest_angle(mu)
        n = np.array([math.sin(th), -math.cos(th)])
        tan = zcross(1.0, n)
        normal = np.dot(np.array([0.0, -G]), n)  # the wall pushes back inwards what gravity pushes out
        total = -normal * n + mu * normal * tan + np.array([0.0, -G])
        assert np.max(np.abs(total)) < 1e-14
        assert 0.0 < th < math.pi / 2


def point_sliding_rhs(mu, omega, radius, m=1.0):
    """A point mass held on the circle |p| = radius by N, rubbed by the wall turning at omega with
    kinetic friction against its slip velocity: unknowns (a, N) from the force balance and the
    constraint twice differentiated (with a Baumgarte feedback)."""

    def rhs(t, y):
        p, v = y[0:2], y[2:4]
        rho = math.hypot(*p)
        n = p / rho
        tan = zcross(1.0, n)
        slip = np.dot(v - zcross(omega, p), tan)
        f_dir = -math.copysign(1.0, slip) * mu * tan - n  # the force per unit N
        A = np.array([[m, 0.0, -f_dir[0]], [0.0, m, -f_dir[1]], [p[0], p[1], 0.0]])
        b = np.array([0.0, -m * G, -np.dot(v, v) - 2 * FEEDBACK * np.dot(p, v)
                      - 0.5 * FEEDBACK ** 2 * (rho * rho - radius * radius)])
        ax, ay, _ = np.linalg.solve(A, b)
        return [v[0], v[1], ax, ay]

    return rhs


def swing_times(rhs, y0, angle_rate, t_end):
    """Times at which the body's angle about the axis turns back (its rate from + to -)."""
    def turning(t, y):
        return angle_rate(y)

    turning.direction = -1.0
    sol = integrate.solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-15,
                              events=turning, dense_output=True)
    assert sol.status == 0
    return sol.t_events[0][sol.t_events[0] > 1e-6], sol


def test_point_rests_and_swings_about_its_angle():
    # released at rest at atan(mu) it stays (measured 1e-16 rad after 1 s); released 1e-4 and 2e-4 rad
    # above it, it swings with the small-amplitude period plus the amplitude's own correction, c A^2
    # (measured 1.04e-9 and 4.17e-9 relative); extrapolated to A = 0, measured 3e-12
    radius, omega = R - RS, 30.0
    th = an.drum_point_rest_angle(MU)
    rhs = point_sliding_rhs(MU, omega, radius)

    def rate(y):
        return cross(y[0:2], y[2:4])

    y0 = [radius * math.sin(th), -radius * math.cos(th), 0.0, 0.0]
    _, sol = swing_times(rhs, y0, rate, 1.0)
    p = sol.y[0:2, -1]
    assert abs(math.atan2(p[0], -p[1]) - th) < 5e-15
    ref = an.drum_point_swing_period(MU, radius, G)
    periods = []
    for amplitude in (1e-4, 2e-4):
        th1 = th + amplitude
        y0 = [radius * math.sin(th1), -radius * math.cos(th1), 0.0, 0.0]
        times, _ = swing_times(rhs, y0, rate, 2.5 * ref)
        assert times[1] - times[0] == pytest.approx(times[0], rel=1e-11)  # the swing neither grows nor decays
        periods.append(times[0])
    assert periods[0] == pytest.approx(ref, rel=5e-8)
    assert periods[0] - (periods[1] - periods[0]) / 3.0 == pytest.approx(ref, rel=1e-10)


def fiber_contact_forces(phi, length, mu, r, lever):
    """Positions and unit forces of the fiber resting with its midpoint at phi: the end centres on the
    circle R - r, the forces per unit N_i at the radius R - r + lever: -n_i + mu t_i (kinetic, wall
    sliding counter-clockwise beneath a body at rest)."""
    rho = R - r
    half = 0.5 * length
    mid_dir = np.array([math.sin(phi), -math.cos(phi)])
    chord = zcross(1.0, mid_dir)  # perpendicular to the midpoint's radius, pointing counter-clockwise
    cm = math.sqrt(rho * rho - half * half) * mid_dir
    ends = [cm - half * chord, cm + half * chord]  # the lower one first
    out = []
    for e in ends:
        n = e / np.linalg.norm(e)
        out.append(((rho + lever) * n, -n + mu * zcross(1.0, n)))
    return cm, out


def fiber_balance(phi, length, mu, r, lever):
    """Solve the two force equations for N_1, N_2 (per m g) at the angle phi and return them with
    the residual moment about the centre of mass."""
    cm, contacts = fiber_contact_forces(phi, length, mu, r, lever)
    A = np.array([[contacts[0][1][0], contacts[1][1][0]], [contacts[0][1][1], contacts[1][1][1]]])
    n1, n2 = np.linalg.solve(A, [0.0, 1.0])  # sum N_i f_i = m g y_hat (per m g)
    moment = sum(ni * cross(q - cm, f) for ni, (q, f) in zip((n1, n2), contacts))
    return n1, n2, moment


CASES = [  # (L, r, lever): a long fiber of small spheres, a Table-1-like one, point contacts, another lever
    (0.06, 0.002, 0.002),
    (0.04, 0.005, 0.005),
    (0.03, 0.0, 0.0),
    (0.04, 0.005, 0.0049),
]


@pytest.mark.parametrize("length,r,lever", CASES)
def test_fiber_rest_angle_solves_the_vector_balances(length, r, lever):
    # phi, N_1, N_2 into the force and moment balance written as vectors: measured 2e-17 (force),
    # 3e-19 m (moment, per m g); and phi by root-finding the moment left by the force balance:
    # measured 1e-16 rad
    phi, (n1, n2) = an.drum_fiber_rest_angle(MU, R, length, r, lever_arm=lever)
    cm, contacts = fiber_contact_forces(phi, length, MU, r, lever)
    force = n1 * contacts[0][1] + n2 * contacts[1][1] + np.array([0.0, -1.0])
    moment = sum(ni * cross(q - cm, f) for ni, (q, f) in zip((n1, n2), contacts))
    assert np.max(np.abs(force)) < 1e-15
    assert abs(moment) < 1e-16
    assert n1 > n2 > 0.0  # the lower contact presses harder
    root = optimize.brentq(lambda p: fiber_balance(p, length, MU, r, lever)[2], 1e-3, math.pi / 2 - 1e-3,
                           xtol=1e-15, rtol=1e-15)
    assert root == pytest.approx(phi, abs=5e-15)


def test_fiber_rest_angle_limits():
    # point contacts on a short chord: atan(mu) (measured 1.25e-9 rad at L = 1e-4 R, 1.25e-7 at
    # L = 1e-3 R: falling as L^2)
    phi, _ = an.drum_fiber_rest_angle(MU, R, 1e-5, 0.0)
    assert phi == pytest.approx(math.atan(MU), abs=5e-8)
    # a longer fiber, or bigger end spheres, rests higher than the point (the frictions act outside it)
    assert an.drum_fiber_rest_angle(MU, R, 0.06, 0.0)[0] > an.drum_fiber_rest_angle(MU, R, 0.03, 0.0)[0] > math.atan(MU)
    assert an.drum_fiber_rest_angle(MU, R, 0.03, 0.005)[0] > an.drum_fiber_rest_angle(MU, R, 0.03, 0.0)[0]
    # with r > 0 the limit L -> 0 does not give atan(mu): N_2 turns negative (no equilibrium)
    assert an.drum_fiber_rest_angle(MU, R, 0.002, 0.005)[1][1] < 0.0


@pytest.mark.parametrize("r", [0.0, 0.002, 0.005])
def test_fiber_rest_lengths_bracket_where_n2_vanishes(r):
    # at L_min and L_max the independent balance gives N_2 = 0 (measured 2.2e-15); just inside, N_2 > 0,
    # just outside < 0
    lmin, lmax = an.drum_fiber_rest_lengths(MU, R, r)
    for length, inside in ((lmin, 1.0), (lmax, -1.0)):
        if length == 0.0:
            continue
        root = optimize.brentq(lambda p, ln=length: fiber_balance(p, ln, MU, r, r)[2], 1e-3, math.pi - 1e-3,
                               xtol=1e-15)
        assert abs(fiber_balance(root, length, MU, r, r)[1]) < 1e-13
        for sign in (1.0, -1.0):
            n2 = an.drum_fiber_rest_angle(MU, R, length * (1 + sign * inside * 1e-3), r)[1][1]
            assert math.copysign(1.0, n2) == sign
    assert an.drum_fiber_rest_lengths(MU, R, 0.05) is None  # spheres too big for any fiber to rest


def rigid_fiber_rhs(mu, omega, length, r, lever, gyration_sq, m=1.0):
    """Newton-Euler of a rigid fiber (centre c, velocity v, orientation psi, spin psi') whose end
    centres c -+ (L/2) e(psi) are held on the circle R - r by N_1, N_2, the wall turning at omega
    rubbing each with kinetic friction against the slip of the material point at the lever arm
    beyond the end centre. Unknowns (a, psi'', N_1, N_2): two force equations, the moment about the
    centre of mass, both constraints twice differentiated (with a Baumgarte feedback). Returns the
    right-hand side and a function giving (N_1, N_2, slip_1, slip_2) at a state."""
    rho = R - r
    inertia = m * gyration_sq
    half = 0.5 * length

    def solve(y):
        c, v, psi, w = y[0:2], y[2:4], y[4], y[5]
        e = np.array([math.cos(psi), math.sin(psi)])
        A = np.zeros((5, 5))
        b = np.zeros(5)
        b[1] = -m * G
        A[0, 0] = A[1, 1] = m
        A[2, 2] = inertia
        slips = []
        for i, sign in enumerate((-1.0, 1.0)):
            arm_end = sign * half * e  # end centre from the centre of mass
            p = c + arm_end
            pv = v + zcross(w, arm_end)
            n = p / np.linalg.norm(p)
            q = p + lever * n  # where the wall's force acts
            slip = np.dot(v + zcross(w, q - c) - zcross(omega, q), zcross(1.0, n))
            slips.append(slip)
            f = -n - math.copysign(1.0, slip) * mu * zcross(1.0, n)  # per unit N_i
            A[0, 3 + i], A[1, 3 + i] = -f[0], -f[1]
            A[2, 3 + i] = -cross(q - c, f)
            # |p|^2 = rho^2: p . (a + psi'' z x arm - psi'^2 arm) + pv . pv = 0
            A[3 + i, 0:3] = [p[0], p[1], np.dot(p, zcross(1.0, arm_end))]
            b[3 + i] = (w * w * np.dot(p, arm_end) - np.dot(pv, pv) - 2 * FEEDBACK * np.dot(p, pv)
                        - 0.5 * FEEDBACK ** 2 * (np.dot(p, p) - rho * rho))
        return np.linalg.solve(A, b), slips

    def rhs(t, y):
        (ax, ay, wdot, _, _), _ = solve(y)
        return [y[2], y[3], ax, ay, y[5], wdot]

    def forces(y):
        x, slips = solve(y)
        return x[3] / (m * G), x[4] / (m * G), slips[0], slips[1]

    return rhs, forces


def fiber_at_rest(phi, length, r):
    """State of the fiber at rest in the lab with its midpoint at phi, the chord perpendicular to it."""
    rm = math.sqrt((R - r) ** 2 - (0.5 * length) ** 2)
    return [rm * math.sin(phi), -rm * math.cos(phi), 0.0, 0.0, phi, 0.0]


@pytest.mark.parametrize("length,r,lever", CASES)
def test_fiber_rests_and_swings_about_its_angle(length, r, lever):
    # Newton-Euler of the fiber on the sliding wall: released at rest at phi it stays (measured 4e-16 rad
    # after 0.5 s), both ends sliding, with N_1, N_2 of the reference (measured 6e-16); released
    # 1e-4 and 2e-4 rad above, it swings with the small-amplitude period plus c A^2 (measured 1.1e-9
    # at 1e-4), extrapolated to A = 0 within 1.3e-12 (measured)
    mu, omega = MU, 30.0
    gyration_sq = length ** 2 / 12.0 + 0.4 * r * r
    rhs, forces = rigid_fiber_rhs(mu, omega, length, r, lever, gyration_sq)
    phi, (n1, n2) = an.drum_fiber_rest_angle(mu, R, length, r, lever_arm=lever)
    f1, f2, s1, s2 = forces(fiber_at_rest(phi, length, r))
    assert (f1, f2) == pytest.approx((n1, n2), abs=1e-14)
    assert s1 < 0.0 and s2 < 0.0  # the wall slides beneath both ends

    def rate(y):
        return cross(y[0:2], y[2:4])

    _, sol = swing_times(rhs, fiber_at_rest(phi, length, r), rate, 0.5)
    assert abs(math.atan2(sol.y[0, -1], -sol.y[1, -1]) - phi) < 1e-14
    assert abs(sol.y[4, -1] - phi) < 1e-14  # and keeps its chord perpendicular to the radius
    ref = an.drum_fiber_swing_period(mu, R, length, r, G, gyration_sq, lever_arm=lever)
    periods = []
    for amplitude in (1e-4, 2e-4):
        times, sol = swing_times(rhs, fiber_at_rest(phi + amplitude, length, r), rate, 1.6 * ref)
        periods.append(times[0])
        assert max(forces(y)[2] for y in sol.y.T) < 0.0 and max(forces(y)[3] for y in sol.y.T) < 0.0
    assert periods[0] == pytest.approx(ref, rel=5e-8)
    assert periods[0] - (periods[1] - periods[0]) / 3.0 == pytest.approx(ref, rel=5e-11)


# -- carried round by static friction ---------------------------------------------------------------------
def test_point_carry_threshold_by_scanning_angles():
    # the smallest Fr with |sin theta| <= mu (Fr + cos theta) at every one of 200001 angles round the
    # drum, refined by bisection: measured 6.5e-11 (the grid's own error)
    theta = np.linspace(0.0, 2.0 * math.pi, 200001)
    for mu in (0.2, 0.5, 1.0, 3.0):
        def holds(fr, mu=mu):
            return bool(np.all(np.abs(np.sin(theta)) <= mu * (fr + np.cos(theta))))

        fr = optimize.brentq(lambda f, h=holds: 1.0 if h(f) else -1.0, 0.0, 100.0, xtol=1e-14)
        assert fr == pytest.approx(an.drum_carry_threshold_point(mu), rel=2e-9)


def fiber_carry_lp(phi, fr, length, mu, r, lever, minimise=False):
    """The rigid fiber turning with the wall at the angle phi: is there a set of contact forces
    (N_1, N_2, T_1, T_2, per m g) with |T_i| <= mu N_i, N_i >= 0 that gives the centre of mass its
    centripetal acceleration omega^2 R_cm = Fr g and no angular acceleration? Force and moment (about
    the centre of mass) written as vectors; a linear program over the forces. With ``minimise``: the
    smallest Fr that holds at phi (None where every Fr does: unbounded)."""
    cm, contacts = fiber_contact_forces(phi, length, 0.0, r, lever)  # positions only; unit normals -n_i
    e_cm = cm / np.linalg.norm(cm)
    cols = []
    for q, f in contacts:
        n = -f
        cols.append((-n, cross(q - cm, -n)))
    for q, f in contacts:
        t = zcross(1.0, -f)
        cols.append((t, cross(q - cm, t)))
    # rows: x force, y force, moment; unknowns N_1, N_2, T_1, T_2 (and Fr when minimised)
    A_eq = np.array([[c[0][0] for c in cols], [c[0][1] for c in cols], [c[1] for c in cols]])
    b_eq = np.array([0.0, 1.0, 0.0])  # sum of contact forces = m g y_hat - m omega^2 R_cm e_cm
    A_ub = np.array([[-mu, 0.0, 1.0, 0.0], [-mu, 0.0, -1.0, 0.0], [0.0, -mu, 0.0, 1.0], [0.0, -mu, 0.0, -1.0]])
    opts = dict(primal_feasibility_tolerance=1e-10, dual_feasibility_tolerance=1e-10)
    bounds = [(0, None), (0, None), (None, None), (None, None)]
    if minimise:
        A_eq = np.hstack([A_eq, np.append(e_cm, 0.0)[:, None]])
        A_ub = np.hstack([A_ub, np.zeros((4, 1))])
        res = optimize.linprog(np.array([0, 0, 0, 0, 1.0]), A_ub=A_ub, b_ub=np.zeros(4), A_eq=A_eq, b_eq=b_eq,
                               bounds=bounds + [(None, None)], method="highs", options=opts)
        if res.status == 3:
            return None
        assert res.status == 0
        return res.x[4]
    res = optimize.linprog(np.zeros(4), A_ub=A_ub, b_ub=np.zeros(4), A_eq=A_eq, b_eq=b_eq - fr * np.append(e_cm, 0.0),
                           bounds=bounds, method="highs", options=opts)
    return res.status == 0


def scanned_threshold(length, mu, r, lever):
    """The largest over phi of the smallest Fr holding at phi: a scan of 181 angles round the drum,
    refined by a bounded search about the worst ((None, None) if every angle holds at every Fr: the
    fiber wedged)."""
    phis = np.linspace(0.0, 2.0 * math.pi, 181)
    need = [fiber_carry_lp(p, 0.0, length, mu, r, lever, minimise=True) for p in phis]
    if all(v is None for v in need):
        return None, None
    k = int(np.argmax([-np.inf if v is None else v for v in need]))
    res = optimize.minimize_scalar(lambda p: -fiber_carry_lp(p, 0.0, length, mu, r, lever, minimise=True),
                                   bounds=(phis[k] - 0.04, phis[k] + 0.04), method="bounded",
                                   options=dict(xatol=1e-10))
    return -res.fun, res.x


@pytest.mark.parametrize("length,r,lever", CASES + [(0.003, 0.005, 0.005), (0.008, 0.01, 0.0095)])
def test_fiber_carry_threshold_against_the_linear_program(length, r, lever):
    # the contact forces as a linear program at each angle (written here from the vector balances),
    # the worst angle found by scanning: the threshold measured within 1.1e-15 of the closed form (both
    # branches: the ends slipping, and the upper end lifting off for the two short fibers of big
    # spheres), at the angle pi/2 + atan(1/W) or its mirror image about the top (measured 5e-8 rad: the
    # flat top of the maximum)
    ref = an.drum_carry_threshold_fiber(MU, R, length, r, lever_arm=lever)
    fr, phi = scanned_threshold(length, MU, r, lever)
    assert fr == pytest.approx(ref, rel=1e-13)
    worst = math.pi / 2 + math.atan(1.0 / math.sqrt(ref * ref - 1.0))
    assert min(abs(phi - worst), abs(phi - (2 * math.pi - worst))) < 1e-6
    # just above it every angle holds, just below the worst does not
    phis = np.linspace(0.0, 2.0 * math.pi, 73)
    assert all(fiber_carry_lp(p, ref * (1 + 1e-6), length, MU, r, lever) for p in phis)
    assert not fiber_carry_lp(phi, ref * (1 - 1e-6), length, MU, r, lever)


def test_fiber_carry_threshold_limits_and_the_wedge():
    # point contacts on a short chord: the point's sqrt(1 + 1/mu^2) (measured 2.5e-9 relative at
    # L = 1e-4 R, 2.5e-7 at 1e-3 R: falling as L^2)
    assert an.drum_carry_threshold_fiber(MU, R, 1e-5, 0.0) == pytest.approx(an.drum_carry_threshold_point(MU), rel=1e-7)
    # where the fiber has a rest angle, the threshold is 1/sin(phi_rest), as for the point
    for length, r, lever in CASES:
        phi, _ = an.drum_fiber_rest_angle(MU, R, length, r, lever_arm=lever)
        fr = an.drum_carry_threshold_fiber(MU, R, length, r, lever_arm=lever)
        assert fr == pytest.approx(1 / math.sin(phi), rel=1e-14)
    # r > 0 and L -> 0: the threshold diverges (a locked sphere's friction has a moment about its centre)
    assert an.drum_carry_threshold_fiber(MU, R, 1e-4, 0.005) > 50.0  # measured 95: (1 - kappa) / alpha
    # mu tan(alpha) > 1: the chord inside both friction cones wedges; the linear program holds every
    # angle at Fr = 0 (it is unbounded below)
    length = 2.0 * (R - 0.002) * math.sin(math.atan(1.0 / MU) + 0.05)
    assert an.drum_carry_threshold_fiber(MU, R, length, 0.002) == 0.0
    assert all(fiber_carry_lp(p, 0.0, length, MU, 0.002, 0.002) for p in np.linspace(0.0, 2 * math.pi, 37))
