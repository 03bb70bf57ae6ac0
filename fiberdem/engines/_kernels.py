"""Compiled (numba) kernels of the native engine: forces, energy and the stepping loop.

The force laws are the functions of :mod:`fiberdem.physics`, compiled here unchanged
(``njit(physics.normal_force)`` ...), so the kernels are lifted versions of them; the tests compare
the two. Kernels are cached on disk (``cache=True``), so a second run does not compile again.

State arrays (n spheres, nb bonds, nw walls, nr rigid fibers):
    x (n,2) m, v (n,2) m/s, w (n,) rad/s; m, inertia, r (n,); free (n,) bool (moves alone);
    body (n,) int (rigid fiber index or -1); loc (n,2) member offset in the body frame;
    X (nr,2), V (nr,2), th (nr,), W (nr,), M (nr,), I (nr,) of the rigid fibers;
    bi, bj (nb,) int, bk (nb,) N/m, b0 (nb,) m, bc (nb,) N s/m;
    wp, wn (nw,2) wall points and unit normals;
    params (8,) float: kn, cn, kt, mu, cutoff, sphere_sphere, gx, gy;
    flags (4,) int: use_contacts, use_gravity, use_tangential, n_slots.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import physics

_normal_force = njit(cache=True)(physics.normal_force)
_tangential_force = njit(cache=True)(physics.tangential_force)
_bond_force = njit(cache=True)(physics.bond_force)

SYMPLECTIC_EULER = 0
VELOCITY_VERLET = 1

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_ENERGY = 2


@njit(cache=True)
def _contact_pair(i, ni_x, ni_y, overlap, vjx, vjy, wj, rj, x, v, w, r, f, tq, params, use_tangential,
                  hist, dt, sign_j):
    """Force of a contact on sphere i (and its reaction on j when sign_j != 0, returned as (fx, fy,
    torque_on_j) for the caller). n = (ni_x, ni_y) points from i to j."""
    kn, cn, kt, mu = params[0], params[1], params[2], params[3]
    cutoff = params[4] != 0.0
    # contact point velocities, Eq. 5 corrected: v_i + w_i x (r_i n), v_j + w_j x (-r_j n)
    vci_x = v[i, 0] - w[i] * r[i] * ni_y
    vci_y = v[i, 1] + w[i] * r[i] * ni_x
    vcj_x = vjx + wj * rj * ni_y
    vcj_y = vjy - wj * rj * ni_x
    dvx = vcj_x - vci_x
    dvy = vcj_y - vci_y
    vn = dvx * ni_x + dvy * ni_y
    fn = _normal_force(overlap, vn, kn, cn, cutoff)
    # repulsion on i along -n
    fx = -fn * ni_x
    fy = -fn * ni_y
    ti = 0.0
    new_hist = hist
    if use_tangential:
        sx, sy = -ni_y, ni_x
        vt = dvx * sx + dvy * sy
        ft, new_hist = _tangential_force(hist, vt, dt, fn, kt, mu)
        fx += ft * sx
        fy += ft * sy
        # torque on i: (r_i n) x (ft s) = r_i ft
        ti = r[i] * ft
    f[i, 0] += fx
    f[i, 1] += fy
    tq[i] += ti
    return fx, fy, ti, new_hist


@njit(cache=True)
def compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                   excl_ptr, excl_idx, whist, shist_j, shist_xi, dt, f, tq, counters):
    """Fill f (n,2) N and tq (n,) N m with the forces on every sphere at state (x, v, w)."""
    n = x.shape[0]
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        tq[i] = 0.0
    use_contacts = flags[0] != 0
    use_gravity = flags[1] != 0
    use_tangential = flags[2] != 0
    n_slots = flags[3]
    # gravity, Eq. 1
    if use_gravity:
        for i in range(n):
            f[i, 0] += m[i] * params[6]
            f[i, 1] += m[i] * params[7]
    # bonds (CFF springs)
    for k in range(bi.shape[0]):
        i = bi[k]
        j = bj[k]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        length = np.sqrt(dx * dx + dy * dy)
        ex = dx / length
        ey = dy / length
        rate = (v[j, 0] - v[i, 0]) * ex + (v[j, 1] - v[i, 1]) * ey
        t = _bond_force(length, b0[k], rate, bk[k], bc[k])
        f[i, 0] += t * ex
        f[i, 1] += t * ey
        f[j, 0] -= t * ex
        f[j, 1] -= t * ey
    if not use_contacts:
        return
    counters[0] += 1
    # sphere-wall contacts
    for i in range(n):
        for k in range(wp.shape[0]):
            dist = (x[i, 0] - wp[k, 0]) * wn[k, 0] + (x[i, 1] - wp[k, 1]) * wn[k, 1]
            overlap = r[i] - dist
            if overlap > 0.0:
                counters[1] += 1
                fx, fy, ti, h = _contact_pair(i, -wn[k, 0], -wn[k, 1], overlap, 0.0, 0.0, 0.0, 0.0,
                                              x, v, w, r, f, tq, params, use_tangential, whist[i, k], dt, 0)
                whist[i, k] = h
            else:
                whist[i, k] = 0.0
    # sphere-sphere contacts: sort and sweep along x
    if params[5] != 0.0 and n > 1:
        order = np.argsort(x[:, 0] - r)
        rmax = r.max()
        for a in range(n):
            i = order[a]
            for b in range(a + 1, n):
                j = order[b]
                if x[j, 0] - r[j] > x[i, 0] + r[i]:
                    break
                if body[i] >= 0 and body[i] == body[j]:
                    continue
                dx = x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                if abs(dy) > r[i] + r[j]:
                    continue
                d2 = dx * dx + dy * dy
                rs = r[i] + r[j]
                excluded = False
                for e in range(excl_ptr[i], excl_ptr[i + 1]):
                    if excl_idx[e] == j:
                        excluded = True
                if excluded:
                    continue
                # tangential history slot of the pair, kept on the lower index
                lo = min(i, j)
                hi = max(i, j)
                slot = -1
                if use_tangential:
                    for s in range(n_slots):
                        if shist_j[lo, s] == hi:
                            slot = s
                if d2 >= rs * rs:
                    if slot >= 0:
                        shist_j[lo, slot] = -1
                        shist_xi[lo, slot] = 0.0
                    continue
                counters[1] += 1
                dist = np.sqrt(d2)
                nx = dx / dist
                ny = dy / dist
                hist = 0.0
                if use_tangential:
                    if slot < 0:
                        for s in range(n_slots):
                            if shist_j[lo, s] < 0:
                                slot = s
                                shist_j[lo, s] = hi
                                shist_xi[lo, s] = 0.0
                                break
                    if slot >= 0:
                        hist = shist_xi[lo, slot] if lo == i else -shist_xi[lo, slot]
                fx, fy, ti, h = _contact_pair(i, nx, ny, rs - dist, v[j, 0], v[j, 1], w[j], r[j],
                                              x, v, w, r, f, tq, params, use_tangential, hist, dt, 1)
                if use_tangential and slot >= 0:
                    shist_xi[lo, slot] = h if lo == i else -h
                # reaction on j: equal and opposite force; the tangential force acts at j's contact
                # point (-r_j n), so its torque on j is (-r_j n) x (-F_t) = r_j ft (same sign as on i)
                f[j, 0] -= fx
                f[j, 1] -= fy
                if r[i] > 0.0:
                    tq[j] += ti * r[j] / r[i]
        _ = rmax


@njit(cache=True)
def energy(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, wp, wn, params, flags):
    """Total mechanical energy (J): kinetic (free spheres and rigid fibers), bond springs, normal
    contact springs and gravity (relative to y = 0). Dashpot and friction losses are not included."""
    e = 0.0
    n = x.shape[0]
    for i in range(n):
        if free[i]:
            e += 0.5 * m[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * inertia[i] * w[i] ** 2
            if flags[1] != 0:
                e -= m[i] * (params[6] * x[i, 0] + params[7] * x[i, 1])
    for b in range(X.shape[0]):
        e += 0.5 * M[b] * (V[b, 0] ** 2 + V[b, 1] ** 2) + 0.5 * I[b] * W[b] ** 2
        if flags[1] != 0:
            e -= M[b] * (params[6] * X[b, 0] + params[7] * X[b, 1])
    for k in range(bi.shape[0]):
        dx = x[bj[k], 0] - x[bi[k], 0]
        dy = x[bj[k], 1] - x[bi[k], 1]
        s = np.sqrt(dx * dx + dy * dy) - b0[k]
        e += 0.5 * bk[k] * s * s
    if flags[0] != 0:
        for i in range(n):
            for k in range(wp.shape[0]):
                ov = r[i] - ((x[i, 0] - wp[k, 0]) * wn[k, 0] + (x[i, 1] - wp[k, 1]) * wn[k, 1])
                if ov > 0.0:
                    e += 0.5 * params[0] * ov * ov
    return e


@njit(cache=True)
def _sync_members(x, v, w, body, loc, X, V, th, W):
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            c = np.cos(th[b])
            s = np.sin(th[b])
            rx = c * loc[i, 0] - s * loc[i, 1]
            ry = s * loc[i, 0] + c * loc[i, 1]
            x[i, 0] = X[b, 0] + rx
            x[i, 1] = X[b, 1] + ry
            v[i, 0] = V[b, 0] - W[b] * ry
            v[i, 1] = V[b, 1] + W[b] * rx
            w[i] = W[b]


@njit(cache=True)
def _body_loads(x, f, tq, body, X, FB, TB):
    for b in range(X.shape[0]):
        FB[b, 0] = 0.0
        FB[b, 1] = 0.0
        TB[b] = 0.0
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            FB[b, 0] += f[i, 0]
            FB[b, 1] += f[i, 1]
            TB[b] += tq[i] + (x[i, 0] - X[b, 0]) * f[i, 1] - (x[i, 1] - X[b, 1]) * f[i, 0]


@njit(cache=True)
def _kick(v, w, f, tq, m, inertia, free, V, W, FB, TB, M, I, h):
    for i in range(v.shape[0]):
        if free[i]:
            v[i, 0] += h * f[i, 0] / m[i]
            v[i, 1] += h * f[i, 1] / m[i]
            w[i] += h * tq[i] / inertia[i]
    for b in range(V.shape[0]):
        V[b, 0] += h * FB[b, 0] / M[b]
        V[b, 1] += h * FB[b, 1] / M[b]
        W[b] += h * TB[b] / I[b]


@njit(cache=True)
def _drift(x, v, free, X, V, th, W, h):
    for i in range(x.shape[0]):
        if free[i]:
            x[i, 0] += h * v[i, 0]
            x[i, 1] += h * v[i, 1]
    for b in range(X.shape[0]):
        X[b, 0] += h * V[b, 0]
        X[b, 1] += h * V[b, 1]
        th[b] += h * W[b]


# -- fast path: bond-only scenes of chains --------------------------------------------------------
# A scene without contacts and without rigid fibers whose bonds all join sphere i to sphere i+1
# (every flexible fiber: the string, the hanging chain) is stepped by the kernels below. They do the
# same floating-point operations in the same order as the general kernels (the results are
# bitwise equal; tests/test_kernels.py checks them against a plain numpy stepper), but on flat
# views of the (n, 2) arrays, in loops without branches or scattered writes that LLVM vectorises:
# bond forces are computed into a (nb, 2) buffer first and then added to the spheres run by run,
# and only the ranges of free spheres are kicked and drifted. Torques are zero in such a scene, so
# the angular velocities stay as they are (w + dt * 0 / I = w). error_model="numpy": a zero bond
# length gives a non-finite state (reported as such) instead of raising ZeroDivisionError.


@njit(cache=True)
def _chain_runs(bi, bj):
    """(n_runs, 3) int [first sphere, first bond, n bonds] of the maximal runs of consecutive chain
    bonds (bond k joins bi[k] to bi[k] + 1 and bi[k] = bi[k-1] + 1 within a run), in bond order;
    a (0, 3) array when some bond does not join i to i + 1 (no fast path)."""
    nb = bi.shape[0]
    for k in range(nb):
        if bj[k] != bi[k] + 1:
            return np.zeros((0, 3), np.int64)
    count = 0
    for k in range(nb):
        if k == 0 or bi[k] != bi[k - 1] + 1:
            count += 1
    runs = np.zeros((count, 3), np.int64)
    c = -1
    for k in range(nb):
        if k == 0 or bi[k] != bi[k - 1] + 1:
            c += 1
            runs[c, 0] = bi[k]
            runs[c, 1] = k
        runs[c, 2] += 1
    return runs


@njit(cache=True)
def _free_ranges(free):
    """(n_ranges, 2) int [start, stop) of the runs of free spheres."""
    n = free.shape[0]
    count = 0
    for i in range(n):
        if free[i] and (i == 0 or not free[i - 1]):
            count += 1
    out = np.zeros((count, 2), np.int64)
    c = -1
    for i in range(n):
        if free[i] and (i == 0 or not free[i - 1]):
            c += 1
            out[c, 0] = i
        if free[i]:
            out[c, 1] = i + 1
    return out


@njit(cache=True, error_model="numpy")
def _tensions(x, bk, b0, F):
    """F[2k], F[2k+1] = T e of bond k joining sphere k to k+1; x, F flat; no dashpots."""
    for k in range(bk.shape[0]):
        dx = x[2 * k + 2] - x[2 * k]
        dy = x[2 * k + 3] - x[2 * k + 1]
        length = np.sqrt(dx * dx + dy * dy)
        ex = dx / length
        ey = dy / length
        t = bk[k] * (length - b0[k])  # + 0 * rate: the same number
        F[2 * k] = t * ex
        F[2 * k + 1] = t * ey


@njit(cache=True, error_model="numpy")
def _tensions_damped(x, v, bk, b0, bc, F):
    """As :func:`_tensions`, with the dashpots c dl/dt."""
    for k in range(bk.shape[0]):
        dx = x[2 * k + 2] - x[2 * k]
        dy = x[2 * k + 3] - x[2 * k + 1]
        length = np.sqrt(dx * dx + dy * dy)
        ex = dx / length
        ey = dy / length
        rate = (v[2 * k + 2] - v[2 * k]) * ex + (v[2 * k + 3] - v[2 * k + 1]) * ey
        t = bk[k] * (length - b0[k]) + bc[k] * rate
        F[2 * k] = t * ex
        F[2 * k + 1] = t * ey


@njit(cache=True, error_model="numpy")
def _add_tensions(ff, F):
    """ff[sphere k] += F[bond k] after ff[sphere k+1] -= F[bond k] (the order of compute_forces)."""
    nk = F.shape[0] // 2
    for k in range(nk):
        ff[2 * k + 2] -= F[2 * k]
        ff[2 * k + 3] -= F[2 * k + 1]
    for k in range(nk):
        ff[2 * k] += F[2 * k]
        ff[2 * k + 1] += F[2 * k + 1]


@njit(cache=True, error_model="numpy")
def _chain_forces(xf, vf, m, runs, bk, b0, bc, F, ff, gx, gy, use_gravity, use_damping):
    """Bond (and gravity) forces into ff, the flat (2n,) view of f; F is a flat (2 nb,) buffer.
    Same operations and order as compute_forces: per sphere 0 (+ m g), then the bonds in order
    (a sphere inside a run gets -F of the bond on its left, then +F of the bond on its right)."""
    n = m.shape[0]
    if use_gravity:
        for i in range(n):
            ff[2 * i] = m[i] * gx
            ff[2 * i + 1] = m[i] * gy
    else:
        for i in range(2 * n):
            ff[i] = 0.0
    for r in range(runs.shape[0]):
        s = runs[r, 0]
        k0 = runs[r, 1]
        k1 = k0 + runs[r, 2]
        xs = xf[2 * s:2 * (s + k1 - k0 + 1)]
        Fs = F[2 * k0:2 * k1]
        if use_damping:
            _tensions_damped(xs, vf[2 * s:2 * (s + k1 - k0 + 1)], bk[k0:k1], b0[k0:k1], bc[k0:k1], Fs)
        else:
            _tensions(xs, bk[k0:k1], b0[k0:k1], Fs)
        _add_tensions(ff[2 * s:2 * (s + k1 - k0 + 1)], Fs)


@njit(cache=True, error_model="numpy")
def _kick_range(v, f, m, h):
    for i in range(m.shape[0]):
        v[2 * i] += h * f[2 * i] / m[i]
        v[2 * i + 1] += h * f[2 * i + 1] / m[i]


@njit(cache=True, error_model="numpy")
def _drift_range(x, v, h):
    for i in range(x.shape[0]):
        x[i] += h * v[i]


@njit(cache=True)
def _chain_kick(vf, ff, m, fr, h):
    for a in range(fr.shape[0]):
        i0, i1 = fr[a, 0], fr[a, 1]
        _kick_range(vf[2 * i0:2 * i1], ff[2 * i0:2 * i1], m[i0:i1], h)


@njit(cache=True)
def _chain_drift(xf, vf, fr, h):
    for a in range(fr.shape[0]):
        i0, i1 = fr[a, 0], fr[a, 1]
        _drift_range(xf[2 * i0:2 * i1], vf[2 * i0:2 * i1], h)


@njit(cache=True)
def _chain_kick_drift(xf, vf, ff, m, fr, h):
    for a in range(fr.shape[0]):
        i0, i1 = fr[a, 0], fr[a, 1]
        _kick_range(vf[2 * i0:2 * i1], ff[2 * i0:2 * i1], m[i0:i1], h)
        _drift_range(xf[2 * i0:2 * i1], vf[2 * i0:2 * i1], h)


@njit(cache=True, error_model="numpy")
def _chain_forces_small(x, v, m, bi, bk, b0, bc, f, gx, gy, use_gravity, use_damping):
    """:func:`_chain_forces` in one plain scalar loop (2D arrays, as compute_forces): below about
    32 spheres setting up the vectorised loops costs more than they save. Same operations, same
    order."""
    n = m.shape[0]
    if use_gravity:
        for i in range(n):
            f[i, 0] = m[i] * gx
            f[i, 1] = m[i] * gy
    else:
        for i in range(n):
            f[i, 0] = 0.0
            f[i, 1] = 0.0
    for k in range(bk.shape[0]):
        i = bi[k]
        j = i + 1
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        length = np.sqrt(dx * dx + dy * dy)
        ex = dx / length
        ey = dy / length
        if use_damping:
            rate = (v[j, 0] - v[i, 0]) * ex + (v[j, 1] - v[i, 1]) * ey
            t = bk[k] * (length - b0[k]) + bc[k] * rate
        else:
            t = bk[k] * (length - b0[k])
        f[i, 0] += t * ex
        f[i, 1] += t * ey
        f[j, 0] -= t * ex
        f[j, 1] -= t * ey


@njit(cache=True, error_model="numpy")
def _chain_kick_drift_small(x, v, f, m, fr, h, drift):
    for a in range(fr.shape[0]):
        for i in range(fr[a, 0], fr[a, 1]):
            v[i, 0] += h * f[i, 0] / m[i]
            v[i, 1] += h * f[i, 1] / m[i]
            if drift:
                x[i, 0] += h * v[i, 0]
                x[i, 1] += h * v[i, 1]


@njit(cache=True)
def _check_state(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, wp, wn,
                 params, flags, e0, e_scale, growth):
    """STATUS_OK, or why the state is bad: non-finite, or energy grown by more than growth e_scale."""
    for i in range(x.shape[0]):
        if not (np.isfinite(x[i, 0]) and np.isfinite(x[i, 1]) and np.isfinite(v[i, 0])
                and np.isfinite(v[i, 1]) and np.isfinite(w[i])):
            return STATUS_NONFINITE
    e = energy(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, wp, wn, params, flags)
    if not np.isfinite(e):
        return STATUS_NONFINITE
    if e - e0 > growth * e_scale:
        return STATUS_ENERGY
    return STATUS_OK


@njit(cache=True)
def _run_chain(runs, x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, bc, wp, wn,
               params, flags, f, dt, n_steps, integrator, record_every, out_x, out_v, out_w,
               check_every, e0, e_scale, growth):
    """:func:`run` for a bond-only scene of chains (see the section comment); same contract."""
    xf = x.reshape(-1)
    vf = v.reshape(-1)
    ff = f.reshape(-1)
    F = np.zeros(2 * bi.shape[0])
    fr = _free_ranges(free)
    use_gravity = flags[1] != 0
    use_damping = False
    for k in range(bc.shape[0]):
        if bc[k] != 0.0:
            use_damping = True
    gx, gy = params[6], params[7]
    nrec = 0
    if record_every > 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
        nrec = 1
    if integrator == 1:
        _chain_forces(xf, vf, m, runs, bk, b0, bc, F, ff, gx, gy, use_gravity, use_damping)
    half = 0.5 * dt
    small = m.shape[0] < 32
    for step in range(1, n_steps + 1):
        if small:
            if integrator == 0:
                _chain_forces_small(x, v, m, bi, bk, b0, bc, f, gx, gy, use_gravity, use_damping)
                _chain_kick_drift_small(x, v, f, m, fr, dt, True)
            else:
                _chain_kick_drift_small(x, v, f, m, fr, half, False)
                _chain_drift(xf, vf, fr, dt)
                _chain_forces_small(x, v, m, bi, bk, b0, bc, f, gx, gy, use_gravity, use_damping)
                _chain_kick_drift_small(x, v, f, m, fr, half, False)
        elif integrator == 0:
            _chain_forces(xf, vf, m, runs, bk, b0, bc, F, ff, gx, gy, use_gravity, use_damping)
            _chain_kick_drift(xf, vf, ff, m, fr, dt)
        else:
            _chain_kick(vf, ff, m, fr, half)
            _chain_drift(xf, vf, fr, dt)
            _chain_forces(xf, vf, m, runs, bk, b0, bc, F, ff, gx, gy, use_gravity, use_damping)
            _chain_kick(vf, ff, m, fr, half)
        if record_every > 0 and step % record_every == 0:
            out_x[nrec] = x
            out_v[nrec] = v
            out_w[nrec] = w
            nrec += 1
        if step % check_every == 0 or step == n_steps:
            status = _check_state(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0,
                                  wp, wn, params, flags, e0, e_scale, growth)
            if status != STATUS_OK:
                return status, step
    if record_every == 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
    return STATUS_OK, n_steps


@njit(cache=True)
def run(x, v, w, r, m, inertia, free, body, loc, X, V, th, W, M, I,
        bi, bj, bk, b0, bc, wp, wn, params, flags, excl_ptr, excl_idx,
        whist, shist_j, shist_xi, f, tq, FB, TB,
        dt, n_steps, integrator, record_every, out_x, out_v, out_w, check_every, e0, e_scale,
        growth, counters):
    """Advance ``n_steps`` steps of ``dt`` (s). Records the state into out_* every ``record_every``
    steps (record 0 is the initial state; ``record_every`` = 0 records only the last state), checks
    every ``check_every`` steps that the state is finite and that the energy has not grown by more
    than ``growth`` times ``e_scale`` above ``e0``.

    Returns (status, step): status 0 ok, 1 non-finite state, 2 energy growth; step reached.

    Integrators. Symplectic Euler: F(x_n, v_n); v_{n+1} = v_n + dt F/m; x_{n+1} = x_n + dt v_{n+1}.
    Velocity Verlet: v_{n+1/2} = v_n + dt/2 F_n/m; x_{n+1} = x_n + dt v_{n+1/2};
    F_{n+1} = F(x_{n+1}, v_{n+1/2}); v_{n+1} = v_{n+1/2} + dt/2 F_{n+1}/m (velocity-dependent forces
    use the half-step velocity, as LAMMPS and LIGGGHTS do). Rigid fibers are one body each: member
    forces are summed to a force and a torque about the centre of mass, and members follow the body.
    A bond-only scene of chains takes the vectorised fast path :func:`_run_chain` (same results).
    """
    if flags[0] == 0 and X.shape[0] == 0 and bi.shape[0] > 0:
        runs = _chain_runs(bi, bj)
        if runs.shape[0] > 0:
            return _run_chain(runs, x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk,
                              b0, bc, wp, wn, params, flags, f, dt, n_steps, integrator, record_every,
                              out_x, out_v, out_w, check_every, e0, e_scale, growth)
    nrec = 0
    if record_every > 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
        nrec = 1
    if integrator == 1:
        compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                       excl_ptr, excl_idx, whist, shist_j, shist_xi, dt, f, tq, counters)
        _body_loads(x, f, tq, body, X, FB, TB)
    for step in range(1, n_steps + 1):
        if integrator == 0:
            compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                           excl_ptr, excl_idx, whist, shist_j, shist_xi, dt, f, tq, counters)
            _body_loads(x, f, tq, body, X, FB, TB)
            _kick(v, w, f, tq, m, inertia, free, V, W, FB, TB, M, I, dt)
            _drift(x, v, free, X, V, th, W, dt)
            _sync_members(x, v, w, body, loc, X, V, th, W)
        else:
            _kick(v, w, f, tq, m, inertia, free, V, W, FB, TB, M, I, 0.5 * dt)
            _drift(x, v, free, X, V, th, W, dt)
            _sync_members(x, v, w, body, loc, X, V, th, W)
            compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                           excl_ptr, excl_idx, whist, shist_j, shist_xi, dt, f, tq, counters)
            _body_loads(x, f, tq, body, X, FB, TB)
            _kick(v, w, f, tq, m, inertia, free, V, W, FB, TB, M, I, 0.5 * dt)
            _sync_members(x, v, w, body, loc, X, V, th, W)
        if record_every > 0 and step % record_every == 0:
            out_x[nrec] = x
            out_v[nrec] = v
            out_w[nrec] = w
            nrec += 1
        if step % check_every == 0 or step == n_steps:
            for i in range(x.shape[0]):
                if not (np.isfinite(x[i, 0]) and np.isfinite(x[i, 1]) and np.isfinite(v[i, 0])
                        and np.isfinite(v[i, 1]) and np.isfinite(w[i])):
                    return STATUS_NONFINITE, step
            e = energy(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, wp, wn,
                       params, flags)
            if not np.isfinite(e):
                return STATUS_NONFINITE, step
            if e - e0 > growth * e_scale:
                return STATUS_ENERGY, step
    if record_every == 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
    return STATUS_OK, n_steps
