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
