"""Exact solutions of the discrete models, at any amplitude and overlap.

The benchmarks' closed forms (:mod:`fiberdem.analytic`) are exact only in a limit: the linear beaded
string and the linear hanging chain at vanishing amplitude, Eq. 14-15 for a contact of vanishing
duration. This module integrates the *same equations of motion as the model* (the same spheres,
bonds, contact law and convention at the end of a contact) with a tight-tolerance scipy solver, so
that an engine's result can be compared with the exact solution of the very model it discretises in
time: whatever remains is the time step's error.

Independence. Pure numpy/scipy; nothing of :mod:`fiberdem` is imported here (not the engines, not
their kernels, not the force laws of :mod:`fiberdem.physics`): each equation is written out again
below from the paper (with the errata of ``NOTES.md``). The callers pass the model's parameters as
plain numbers and arrays.

Solvers. DOP853 (explicit Runge-Kutta of order 8 with error estimators of orders 5 and 3) at
``rtol`` = :data:`RTOL`, with absolute tolerances of :data:`RTOL` times each variable's scale (the
motion's amplitude, not the coordinates' size: the chains integrate the displacements from the
start; the rigid body's heights to 1e-2 of that of the radius, so the overlap is resolved). The
rigid body uses ``scipy.integrate.solve_ivp``; every switch of its contact force (onset, end of an
overlap, the force of a ``cutoff`` law reaching zero) is an event at which the integration stops and
restarts, so each segment is smooth. The chains use scipy's DOP853 (its tableau, error norm and
step-size control) compiled with numba, because their axial modes make them stiff for an explicit
solver (10^5-10^6 steps) and scipy's Python loop would take minutes; ``solver="scipy"`` runs
``solve_ivp`` itself on the same equations, and the tests hold the two together.

Contents
--------
:func:`chain_signal`
    A bonded chain of point masses (linear springs, optional gravity, fixed particles): a
    projection of its positions sampled finely over a run, as :class:`Signal` (the taut string,
    Eq. 16-18, and the hanging chain, Eq. 19-21, at their own amplitude and axial stiffness).
:func:`rigid_wall_impact`
    A rigid fiber of spheres (Eq. 9-11) hitting a plane with the damped linear spring of Eq. 2,
    ``tail`` or ``cutoff`` at the end of the contact: its velocity and spin when the first contact
    ends.

Cost (CPU seconds on one core, measured): a string of 25 spheres over 20 periods 0.04 s, of 1000
over 3 periods 7.5 s; a hanging chain of 25 spheres over 10 periods 1.2 s, of 97 up to 18 s; a
rigid impact 0.01-0.02 s. The compiled chain solver is built by numba once (about 5 s) and cached
on disk with the package.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np
from scipy import integrate, interpolate
from scipy.integrate._ivp import dop853_coefficients as _T

__all__ = ["RTOL", "Signal", "chain_signal", "rigid_wall_impact"]

#: relative tolerance of every solve (the absolute ones are this times each variable's scale)
RTOL = 1e-12


# ----------------------------------------------------------------------------------------------
# Bonded chains
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Signal:
    """A scalar signal q(t) sampled at ``t = t0 + h k`` (k = 0..n-1) with its first and second rates,
    and the quintic Hermite interpolant through all three (relative error about
    (omega h)^6 / 46080 for a component of angular frequency omega: 1.3e-12 at 100 samples a period).

    Attributes: ``t0`` (s), ``h`` (s), ``q``, ``qdot``, ``qddot`` (n,) in the units of the projection
    times m, m/s and m/s^2; ``nfev``, the right-hand side evaluations of the solve; ``cpu_s``, its CPU
    seconds.
    """

    t0: float
    h: float
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    nfev: int = 0
    cpu_s: float = 0.0

    @property
    def t_end(self) -> float:
        return self.t0 + self.h * (len(self.q) - 1)

    def __call__(self, t) -> np.ndarray:
        """q at the times ``t`` (any shape, within [t0, t_end])."""
        t = np.asarray(t, float)
        if t.size and (t.min() < self.t0 - 1e-9 * self.h or t.max() > self.t_end + 1e-9 * self.h):
            raise ValueError(f"times {t.min():.6g}..{t.max():.6g} s outside the signal's "
                             f"{self.t0:.6g}..{self.t_end:.6g} s")
        return self._poly(t)

    @functools.cached_property
    def _poly(self):
        times = self.t0 + self.h * np.arange(len(self.q))
        return interpolate.BPoly.from_derivatives(times, np.stack([self.q, self.qdot, self.qddot], axis=1))

    def zeros(self, t_max=None) -> np.ndarray:
        """The times (s) at which the interpolant crosses zero between two samples of opposite sign,
        up to ``t_max`` (default: the end): the root of the quintic Hermite piece there, free of
        any sampling of the signal."""
        q, d1, d2, h = self.q, self.qdot * self.h, self.qddot * self.h**2, self.h
        idx = np.nonzero(np.sign(q[:-1]) * np.sign(q[1:]) < 0)[0]
        out = []
        for k in idx:
            # quintic in s = (t - t_k)/h with value, slope and curvature of both ends
            p0, p1, v0, v1, a0, a1 = q[k], q[k + 1], d1[k], d1[k + 1], d2[k], d2[k + 1]
            c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
            c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
            c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
            r = np.roots([c5, c4, c3, 0.5 * a0, v0, p0])
            r = r[(np.abs(r.imag) < 1e-9) & (r.real >= -1e-12) & (r.real <= 1 + 1e-12)].real
            if len(r):
                # the root nearest the linear interpolation's (one crossing per interval)
                s_lin = p0 / (p0 - p1)
                out.append(self.t0 + h * (k + r[np.argmin(np.abs(r - s_lin))]))
        out = np.asarray(out)
        return out if t_max is None else out[out <= t_max]


def _chain_accel_numpy(x0, free, inv_m, bi, bj, k, l0, g, n):
    """The right-hand side of the bonded chain in the displacement u = x - x0 of the free particles.

    For every bond b between particles i and j, with d = x_j - x_i and l = |d|, the tension
    T = k (l - l0) (a linear spring, tension positive) pulls i towards j and j towards i:
    m_i x_i'' += T d/l, m_j x_j'' -= T d/l; every free particle also feels m g.

    Written without cancellation: with d = d0 + du (d0 the bond at the start, du = u_j - u_i),
    ``l - l0 = (c + 2 d0.du + du.du) / (l + l0)`` where the constant ``c = |d0|^2 - l0^2`` is formed
    once, so the stretch (for the hanging chain's lowest bond 1e-4 of its length) keeps its
    relative precision at every evaluation instead of losing it to ``l - l0`` with l = 1 + 1e-4.
    """
    nf = len(free)
    d0 = x0[bj] - x0[bi]
    c = (d0[:, 0] ** 2 + d0[:, 1] ** 2) - l0**2

    def rhs(t, y):
        u = np.zeros((n, 2))
        u[free] = y[: 2 * nf].reshape(nf, 2)
        v = y[2 * nf:]
        du = u[bj] - u[bi]
        d = d0 + du
        w = c + 2.0 * (d0[:, 0] * du[:, 0] + d0[:, 1] * du[:, 1]) + (du[:, 0] ** 2 + du[:, 1] ** 2)
        length = np.sqrt(l0**2 + w)
        f = (k * (w / (length + l0)) / length)[:, None] * d  # force on i (and minus it on j)
        fx = np.bincount(bi, f[:, 0], n) - np.bincount(bj, f[:, 0], n)
        fy = np.bincount(bi, f[:, 1], n) - np.bincount(bj, f[:, 1], n)
        a = np.empty((nf, 2))
        a[:, 0] = fx[free] * inv_m + g[0]
        a[:, 1] = fy[free] * inv_m + g[1]
        return np.concatenate([v, a.ravel()])

    return rhs


# The compiled chain solver (numba, cached on disk): the right-hand side of _chain_accel_numpy
# written as loops, and scipy's DOP853 step (its tableau, taken from
# scipy.integrate._ivp.dop853_coefficients, its error norm and its step-size control) with every
# step ending on the sampling grid.
_A = np.ascontiguousarray(_T.A[:_T.N_STAGES, :_T.N_STAGES])
_B = np.ascontiguousarray(_T.B)
_E3 = np.ascontiguousarray(_T.E3)
_E5 = np.ascontiguousarray(_T.E5)
_NS = _T.N_STAGES


@numba.njit(cache=True)
def _accel(y, d0, cb, free, inv_m, bi, bj, k, l0, g, out, work):
    # the right-hand side of _chain_accel_numpy as loops; work: (n, 2) displacements, then forces
    nf = free.shape[0]
    n = work.shape[0] // 2
    for p in range(2 * n):
        work[p, 0] = 0.0
        work[p, 1] = 0.0
    for q in range(nf):
        work[free[q], 0] = y[2 * q]
        work[free[q], 1] = y[2 * q + 1]
    for b in range(bi.shape[0]):
        i = bi[b]
        j = bj[b]
        dux = work[j, 0] - work[i, 0]
        duy = work[j, 1] - work[i, 1]
        w = cb[b] + 2.0 * (d0[b, 0] * dux + d0[b, 1] * duy) + (dux * dux + duy * duy)
        length = np.sqrt(l0[b] * l0[b] + w)
        s = k[b] * (w / (length + l0[b])) / length
        dx = d0[b, 0] + dux
        dy = d0[b, 1] + duy
        work[n + i, 0] += s * dx
        work[n + i, 1] += s * dy
        work[n + j, 0] -= s * dx
        work[n + j, 1] -= s * dy
    for q in range(nf):
        out[2 * q] = y[2 * nf + 2 * q]
        out[2 * q + 1] = y[2 * nf + 2 * q + 1]
        out[2 * nf + 2 * q] = work[n + free[q], 0] * inv_m[q] + g[0]
        out[2 * nf + 2 * q + 1] = work[n + free[q], 1] * inv_m[q] + g[1]


@numba.njit(cache=True)
def _solve_chain(y0, d0, cb, n, free, inv_m, bi, bj, k, l0, g, atol, rtol, sample_dt, n_samples, h0, max_steps):
    dim = y0.shape[0]
    work = np.zeros((2 * n, 2))
    K = np.zeros((_NS + 1, dim))
    ys = np.zeros((n_samples, dim))
    fs = np.zeros((n_samples, dim))
    y = y0.copy()
    f = np.zeros(dim)
    _accel(y, d0, cb, free, inv_m, bi, bj, k, l0, g, f, work)
    nfev = 1
    ys[0] = y
    fs[0] = f
    ytmp = np.zeros(dim)
    ynew = np.zeros(dim)
    fnew = np.zeros(dim)
    h = h0
    t = 0.0
    steps = 0
    for m in range(1, n_samples):
        t_next = m * sample_dt
        while t < t_next:
            steps += 1
            if steps > max_steps:
                return ys, fs, nfev, -1
            last = t + h >= t_next * (1.0 - 1e-14)
            hs = t_next - t if last else h
            rejected = False
            while True:
                K[0] = f
                for s in range(1, _NS):
                    for c in range(dim):
                        acc = 0.0
                        for r in range(s):
                            acc += _A[s, r] * K[r, c]
                        ytmp[c] = y[c] + hs * acc
                    _accel(ytmp, d0, cb, free, inv_m, bi, bj, k, l0, g, K[s], work)
                for c in range(dim):
                    acc = 0.0
                    for r in range(_NS):
                        acc += _B[r] * K[r, c]
                    ynew[c] = y[c] + hs * acc
                _accel(ynew, d0, cb, free, inv_m, bi, bj, k, l0, g, fnew, work)
                nfev += _NS
                K[_NS] = fnew
                e5 = 0.0
                e3 = 0.0
                for c in range(dim):
                    sc = atol[c] + max(abs(y[c]), abs(ynew[c])) * rtol
                    a5 = 0.0
                    a3 = 0.0
                    for r in range(_NS + 1):
                        a5 += _E5[r] * K[r, c]
                        a3 += _E3[r] * K[r, c]
                    e5 += (a5 / sc) ** 2
                    e3 += (a3 / sc) ** 2
                if e5 == 0.0 and e3 == 0.0:
                    err = 0.0
                else:
                    err = hs * e5 / np.sqrt((e5 + 0.01 * e3) * dim)
                if err < 1.0:
                    factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** (-1.0 / 8.0))
                    if rejected:
                        factor = min(1.0, factor)
                    if not last or hs >= h:
                        h = hs * factor
                    break
                hs = hs * max(0.2, 0.9 * err ** (-1.0 / 8.0))
                h = hs
                last = False
                rejected = True
            t = t_next if last else t + hs
            for c in range(dim):
                y[c] = ynew[c]
                f[c] = fnew[c]
        ys[m] = y
        fs[m] = f
    return ys, fs, nfev, 0




def chain_signal(position, mass, fixed, bond_i, bond_j, stiffness, rest_length, *, projection, axis,
                 t_end, sample_dt, gravity=(0.0, 0.0), velocity=None, amplitude=None, rtol=RTOL,
                 solver="compiled"):
    """Exact motion of a chain of point masses joined by linear springs; a projection of it sampled.

    The model of a completely flexible fiber (Sec. 2.3.2): particle p at x_p (m) of mass m_p (kg),
    fixed or free; bond b between particles i_b and j_b a linear spring of stiffness k_b (N/m) and
    rest length l0_b (m) without dashpot, T_b = k_b (|x_j - x_i| - l0_b), pulling its two ends
    together (no compression cut); a uniform gravity g (m/s^2). No contacts. Integrated in the
    displacements of the free particles from their start by DOP853 at ``rtol`` (absolute tolerance
    ``rtol * amplitude`` for the displacements, ``rtol * amplitude * omega`` for the velocities, omega
    = 2 pi / (100 sample_dt), the sampling's scale).

    The observable is ``q(t) = sum_p projection_p * x_p(t)[axis]`` (the fixed particles included, as
    an engine's records hold them), sampled every ``sample_dt`` with its first and second rates; the
    caller extracts its own measurement from it, at the engine's record times, through the
    returned :class:`Signal`'s quintic Hermite interpolant.

    ``solver``: ``"compiled"`` (default) is scipy's DOP853 (its tableau, error norm and step-size
    control) compiled with numba, every step ending on the sampling grid; ``"scipy"`` is
    ``scipy.integrate.solve_ivp(method="DOP853")`` on the same right-hand side in numpy, against
    which the compiled one is tested (the two agree to 7e-14 of the amplitude). The compiled solve
    costs about 1 us per right-hand side at N = 25 against 45 us in numpy; the number of evaluations
    is set by the fastest (axial) modes, which the start excites slightly and which must be followed
    to the tolerance: omega_max/omega_1 is about 70 for the string of N = 25 (5e4 evaluations over
    20 periods, 0.04 s) and about 900 for the hanging chain of N = 25 (1.25e6 over 10 periods,
    1.2 s; N = 97: 4.7e6, 15 s).

    Parameters
    ----------
    position : (N, 2) array, m: the initial positions.
    mass : (N,) array, kg.
    fixed : (N,) bool array: fixed particles never move.
    bond_i, bond_j : (B,) int arrays: the bonded pairs.
    stiffness, rest_length : (B,) arrays, N/m and m.
    projection : (N,) array: the weights of the observable.
    axis : int, 0 (x) or 1 (y): the coordinate projected.
    t_end : float, s: the end of the run (the signal covers [0, t_end + 2 sample_dt]).
    sample_dt : float, s: the sampling interval (1/100 of the period of q keeps the interpolant's
        relative error near 1e-12).
    gravity : (2,) array, m/s^2.
    velocity : (N, 2) array, m/s, or None (at rest).
    amplitude : float, m: the scale of the displacements (default: |q(0)| / max |projection|).
    rtol : float: the relative tolerance (<= 1e-12 for a reference).
    solver : "compiled" or "scipy".

    Returns
    -------
    Signal
    """
    import time

    c0 = time.process_time()
    x0 = np.array(position, float)
    n = len(x0)
    fixed = np.asarray(fixed, bool)
    free = np.nonzero(~fixed)[0]
    m = np.broadcast_to(np.asarray(mass, float), (n,))[free]
    bi = np.asarray(bond_i, np.int64)
    bj = np.asarray(bond_j, np.int64)
    k = np.broadcast_to(np.asarray(stiffness, float), bi.shape).copy()
    l0 = np.broadcast_to(np.asarray(rest_length, float), bi.shape).copy()
    g = np.asarray(gravity, float)
    proj = np.asarray(projection, float)
    v0 = np.zeros((n, 2)) if velocity is None else np.array(velocity, float)
    if amplitude is None:
        amplitude = abs(proj @ x0[:, axis]) / max(np.abs(proj).max(), 1e-300)
    if not amplitude > 0:
        raise ValueError("amplitude must be positive: give the scale of the displacements")
    omega = 2 * np.pi / (100 * sample_dt)
    nf = len(free)
    atol = np.concatenate([np.full(2 * nf, rtol * amplitude), np.full(2 * nf, rtol * amplitude * omega)])
    y0 = np.concatenate([np.zeros(2 * nf), v0[free].ravel()])
    n_samples = int(np.ceil(t_end / sample_dt)) + 3
    if solver == "scipy":
        rhs = _chain_accel_numpy(x0, free, 1.0 / m, bi, bj, k, l0, g, n)
        times = sample_dt * np.arange(n_samples)
        sol = integrate.solve_ivp(rhs, (0.0, times[-1]), y0, method="DOP853", t_eval=times, rtol=rtol,
                                  atol=atol)
        if sol.status != 0:
            raise RuntimeError(f"the chain's reference solve failed: {sol.message}")
        ys = sol.y.T
        fs = np.array([rhs(0.0, yy) for yy in ys])
        nfev = sol.nfev
    elif solver == "compiled":
        d0 = np.ascontiguousarray(x0[bj] - x0[bi])
        cb = (d0[:, 0] ** 2 + d0[:, 1] ** 2) - l0**2
        ys, fs, nfev, status = _solve_chain(y0, d0, cb, n, free.astype(np.int64), 1.0 / m, bi, bj, k, l0, g, atol,
                                     float(rtol), float(sample_dt), n_samples, float(sample_dt) / 100,
                                     10**9)
        if status != 0:
            raise RuntimeError("the chain's reference solve took more than 1e9 steps")
    else:
        raise ValueError(f"solver must be 'compiled' or 'scipy', got {solver!r}")
    u = ys[:, : 2 * nf].reshape(-1, nf, 2)[:, :, axis]
    v = ys[:, 2 * nf:].reshape(-1, nf, 2)[:, :, axis]
    a = fs[:, 2 * nf:].reshape(-1, nf, 2)[:, :, axis]
    q = proj @ x0[:, axis] + u @ proj[free]
    return Signal(0.0, float(sample_dt), q, v @ proj[free], a @ proj[free], int(nfev),
                  time.process_time() - c0)


# ----------------------------------------------------------------------------------------------
# Rigid fiber on a plane
# ----------------------------------------------------------------------------------------------
def rigid_wall_impact(mass, inertia, offsets, radius, height, angle, velocity, stiffness, damping,
                      tensile="tail", rtol=RTOL, max_time=None):
    """Exact impact of a rigid fiber on the plane y = 0 with the damped linear spring of Eq. 2.

    The fiber (Eq. 9-11) is one rigid body of mass M (kg) and inertia I (kg m^2) about its centre of
    mass; member sphere s (radius r) sits at ``offsets[s]`` (m) along the axis from the centre, the
    axis at angle theta from +y towards +x. With the centre at (x, y), member s is at
    ``(x + o_s sin theta, y + o_s cos theta)``; its overlap with the plane is ``alpha_s = r - y_s``
    and the normal velocity of its contact point ``y_s' = y' + omega o_s sin theta`` (Eq. 5: the
    spin adds nothing along the normal of a plane; omega counter-clockwise, so theta' = -omega).
    The normal force on the sphere (Eq. 2) is ``f_s = k alpha_s - c y_s'`` while alpha_s > 0
    (``tail``: Eq. 2 as written, the dashpot may pull at the end) or ``max(f_s, 0)`` (``cutoff``);
    it acts at the contact point, below the centre, so its torque about the centre of mass is
    ``o_s sin theta f_s``. Frictionless, no gravity::

        M y'' = sum_s f_s,   I omega' = sum_s o_s sin(theta) f_s,   theta' = -omega

    Started at height ``height`` of the centre with CM velocity (0, ``velocity``) and no spin, the
    body flies until a sphere touches; the result is its state when the first contact ends (no
    sphere overlaps the plane any more), after which it flies freely. Every switch of a force
    (alpha_s = 0; for ``cutoff``, f_s = 0) is an event of the solve.

    Parameters
    ----------
    mass, inertia : float, kg and kg m^2.
    offsets : (N,) array, m: member positions along the axis from the centre (member 0 the lower end).
    radius : float, m.
    height : float, m: the centre's initial height above the plane.
    angle : float, rad: theta at the start.
    velocity : float, m/s: the CM y-velocity before the impact (< 0).
    stiffness, damping : float, N/m and N s/m (k_n, v_n of Eq. 2).
    tensile : "tail" or "cutoff".
    rtol : float: the relative tolerance (absolute: rtol times the scales r, |V|, |V|/r).
    max_time : float, s, or None: give up after this (default: 1000 times the free flight to the
        plane plus 1000 contact periods).

    Returns
    -------
    dict
        ``velocity_after`` (m/s), ``angular_velocity_after`` (rad/s): the CM y-velocity and the spin
        when the first contact ends; ``angle_after`` (rad); ``contact_time`` (s), from the onset to
        the end; ``max_overlap`` (m); ``spheres``: the members that touched; ``nfev``; ``cpu_s``.
    """
    import time

    if tensile not in ("tail", "cutoff"):
        raise ValueError(f"tensile must be 'tail' or 'cutoff', got {tensile!r}")
    c0 = time.process_time()
    o = np.asarray(offsets, float)
    ns = len(o)
    M, I, r, k, c = float(mass), float(inertia), float(radius), float(stiffness), float(damping)
    v0 = float(velocity)
    # state: (y, theta, vy, omega); theta' = -omega
    scale = np.array([r, r / max(np.abs(o).max(), r), abs(v0), abs(v0) / max(np.abs(o).max(), r)])
    atol = rtol * scale * np.array([1e-2, 1e-2, 1.0, 1.0])  # heights: a fraction of r (the overlap)

    def heights(y):
        return y[0] + o * np.cos(y[1])

    def rates(y):
        return y[2] + y[3] * o * np.sin(y[1])

    def forces(y, active):
        alpha = r - heights(y)
        f = k * alpha - c * rates(y)
        return np.where(active, f, 0.0)

    def make_rhs(active):
        def rhs(t, y):
            f = forces(y, active)
            return np.array([y[2], -y[3], f.sum() / M, (o * np.sin(y[1]) * f).sum() / I])

        return rhs

    # per sphere, a mode: 0 = apart (alpha <= 0), 1 = pushing, 2 = overlapping without force (cutoff)
    def make_events(mode):
        evs = []
        for s in range(ns):
            if mode[s] == 0:
                ev = (lambda t, y, s=s: r - heights(y)[s])  # noqa: E731 - solve_ivp events carry attributes
                ev.direction = 1.0
                evs.append(((s, "onset"), ev))
            else:
                ev = (lambda t, y, s=s: r - heights(y)[s])  # noqa: E731 - solve_ivp events carry attributes
                ev.direction = -1.0
                evs.append(((s, "apart"), ev))
                if tensile == "cutoff":
                    evf = (lambda t, y, s=s: k * (r - heights(y)[s]) - c * rates(y)[s])  # noqa: E731
                    evf.direction = -1.0 if mode[s] == 1 else 1.0
                    evs.append(((s, "release" if mode[s] == 1 else "push"), evf))
        for _, ev in evs:
            ev.terminal = True
        return evs

    y = np.array([float(height), float(angle), v0, 0.0])
    t = 0.0
    fall = max((heights(y).min() - r) / abs(v0), 0.0)
    if max_time is None:
        max_time = 1000.0 * fall + 1000.0 * 2 * np.pi * np.sqrt(M / k)
    mode = np.where(r - heights(y) > 0, 1, 0)
    touched, t_on, max_alpha, nfev = set(), None, 0.0, 0
    if mode.any():
        touched.update(np.nonzero(mode)[0].tolist())
        t_on = 0.0
    for _ in range(100 * ns + 100):
        evs = make_events(mode)
        sol = integrate.solve_ivp(make_rhs(mode == 1), (t, max_time), y, method="DOP853", rtol=rtol, atol=atol,
                                  events=[e for _, e in evs], dense_output=True)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(f"the impact's reference solve failed: {sol.message}")
        if mode.any():
            ts = np.linspace(t, sol.t[-1], 64)
            max_alpha = max(max_alpha, float((r - np.array([heights(sol.sol(tt)) for tt in ts])).max()))
        if sol.status == 0:
            raise RuntimeError(f"the first contact had not ended after {max_time:.3g} s")
        hit = [(sol.t_events[i][0], i) for i in range(len(evs)) if len(sol.t_events[i])]
        t, i = min(hit)
        y = sol.y_events[i][0].copy()
        (s, what) = evs[i][0]
        mode = mode.copy()
        if what == "onset":
            mode[s] = 1
            touched.add(s)
            if t_on is None:
                t_on = t
        elif what == "apart":
            mode[s] = 0
        elif what == "release":
            mode[s] = 2
        else:
            mode[s] = 1
        if t_on is not None and not mode.any():
            return {"velocity_after": float(y[2]), "angular_velocity_after": float(y[3]),
                    "angle_after": float(y[1]), "contact_time": float(t - t_on), "max_overlap": max_alpha,
                    "spheres": sorted(touched), "nfev": int(nfev), "cpu_s": time.process_time() - c0}
    raise RuntimeError("the impact's reference solve switched contacts more than expected")
