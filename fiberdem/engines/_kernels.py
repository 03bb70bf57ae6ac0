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
    flags (4,) int: use_contacts, use_gravity, use_tangential, n_slots;
    counters (3,) int: force evaluations with contacts, contacts evaluated, neighbour-list builds.

Three stepping kernels, one contract (native.py's ``_State.kernel`` chooses; the run records the
choice in ``counters["kernel"]``):

- :func:`run_chain`, "chain": scenes of flexible fibers (every bond joins sphere i to i + 1),
  optionally with frictionless sphere-sphere contacts; structure-of-arrays, vectorised loops, a
  fused scalar loop for small chains;
- :func:`run_rigid`, "rigid": rigid fibers and frictionless walls, stepped on the body state;
- :func:`run`, "general": everything (friction, free spheres with rigid fibers, walls with bonds).

All three use the same bond force (:func:`_bond_q`) and kick coefficients (h / m), so a scene that
two of them can step gives bitwise-equal results when no contact acts (tests/test_native.py), and
results equal to rounding otherwise (tests/test_kernels.py). Sphere-sphere contacts come from a
Verlet neighbour list (:func:`build_pairs`: sort and sweep with a skin) rebuilt when a sphere has
moved more than half the skin. Per-step fixed costs are kept out of the loops: inverse masses
are precomputed, record and check intervals are countdowns (no integer division per step).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import physics

_normal_force = njit(cache=True)(physics.normal_force)
_tangential_force = njit(cache=True)(physics.tangential_force)
_bond_force = njit(cache=True)(physics.bond_force)

SYMPLECTIC_EULER = 0

#: Default skin of the Verlet neighbour list, as a fraction of the smallest radius (native.py may
#: pass another; 0 rebuilds the list at every step that anything moved: plain sort and sweep).
NEIGHBOR_SKIN = 0.5
VELOCITY_VERLET = 1

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_ENERGY = 2


@njit(cache=True, error_model="numpy")
def _bond_q(dx, dy, dvx, dvy, rest, k, c):
    """Tension over length, q = T / l, of a bond whose end j is at (dx, dy) from end i and moves at
    (dvx, dvy) relative to it; the force on i is q (dx, dy), on j its opposite. T is
    :func:`fiberdem.physics.bond_force` with the length rate dl/dt = dv . d / l. One division (1/l)
    per bond: T e = (T / l) d. Every path of the engine computes its bonds with this function, so
    they agree bitwise. error_model="numpy": a zero length gives a non-finite state (reported as
    such) instead of raising ZeroDivisionError."""
    length = np.sqrt(dx * dx + dy * dy)
    il = 1.0 / length
    rate = (dvx * dx + dvy * dy) * il
    return _bond_force(length, rest, rate, k, c) * il


@njit(cache=True)
def _contact_pair(i, ni_x, ni_y, overlap, vjx, vjy, wj, rj, x, v, w, r, f, tq, params, use_tangential,
                  hist, dt):
    """Add the force of a contact to sphere i and return (fx, fy, torque on i, new tangential
    history), so that the caller can apply the reaction on j. n = (ni_x, ni_y) points from i to j."""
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
                   pairs, n_pairs, whist, shist_j, shist_xi, dt, f, tq, counters):
    """Fill f (n,2) N and tq (n,) N m with the forces on every sphere at state (x, v, w).
    Sphere-sphere contacts are looked for among the first n_pairs rows (i, j) of ``pairs``, the
    Verlet neighbour list of :func:`build_pairs` (it holds every pair that can touch)."""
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
        q = _bond_q(dx, dy, v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], b0[k], bk[k], bc[k])
        f[i, 0] += q * dx
        f[i, 1] += q * dy
        f[j, 0] -= q * dx
        f[j, 1] -= q * dy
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
                                              x, v, w, r, f, tq, params, use_tangential, whist[i, k], dt)
                whist[i, k] = h
            else:
                whist[i, k] = 0.0
    # sphere-sphere contacts: the candidates of the neighbour list
    if params[5] != 0.0:
        for p in range(n_pairs):
            i = pairs[p, 0]
            j = pairs[p, 1]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            d2 = dx * dx + dy * dy
            rs = r[i] + r[j]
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
                                          x, v, w, r, f, tq, params, use_tangential, hist, dt)
            if use_tangential and slot >= 0:
                shist_xi[lo, slot] = h if lo == i else -h
            # reaction on j: equal and opposite force; the tangential force acts at j's contact
            # point (-r_j n), so its torque on j is (-r_j n) x (-F_t) = r_j ft (same sign as on i)
            f[j, 0] -= fx
            f[j, 1] -= fy
            if r[i] > 0.0:
                tq[j] += ti * r[j] / r[i]


@njit(cache=True)
def build_pairs(x, r, body, excl_ptr, excl_idx, skin):
    """Verlet neighbour list: the pairs (i, j) of spheres closer than r_i + r_j + skin (centre
    distance), found by sort and sweep along x, without bonded partners (CSR excl_ptr, excl_idx)
    and pairs of one rigid fiber, which never touch. Rows in sweep order (i before j in the sort by
    x - r). While no sphere has moved more than skin / 2 since the build, every touching pair is in
    the list. Returns an (n_pairs, 2) int array."""
    n = x.shape[0]
    order = np.argsort(x[:, 0] - r)
    cap = 4 * n + 16
    out = np.empty((cap, 2), np.int64)
    count = 0
    for a in range(n):
        i = order[a]
        for b in range(a + 1, n):
            j = order[b]
            if x[j, 0] - r[j] > x[i, 0] + r[i] + skin:
                break
            if body[i] >= 0 and body[i] == body[j]:
                continue
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            rs = r[i] + r[j] + skin
            if abs(dy) > rs or dx * dx + dy * dy >= rs * rs:
                continue
            excluded = False
            for e in range(excl_ptr[i], excl_ptr[i + 1]):
                if excl_idx[e] == j:
                    excluded = True
            if excluded:
                continue
            if count == cap:
                grown = np.empty((2 * cap, 2), np.int64)
                grown[:cap] = out
                out = grown
                cap *= 2
            out[count, 0] = i
            out[count, 1] = j
            count += 1
    return out[:count]


@njit(cache=True)
def _moved_beyond(x, x_ref, limit2):
    """Whether some sphere has moved more than sqrt(limit2) since x_ref."""
    for i in range(x.shape[0]):
        dx = x[i, 0] - x_ref[i, 0]
        dy = x[i, 1] - x_ref[i, 1]
        if dx * dx + dy * dy > limit2:
            return True
    return False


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
def _kick(v, w, f, tq, free, V, W, FB, TB, hk, hi, HKB, HIB):
    """v += hk f, w += hi tq for the free spheres, V += HKB FB, W += HIB TB for the rigid fibers;
    hk = h / m, hi = h / inertia, HKB = h / M, HIB = h / I (precomputed, see _kick_coefficients)."""
    for i in range(v.shape[0]):
        if free[i]:
            v[i, 0] += hk[i] * f[i, 0]
            v[i, 1] += hk[i] * f[i, 1]
            w[i] += hi[i] * tq[i]
    for b in range(V.shape[0]):
        V[b, 0] += HKB[b] * FB[b, 0]
        V[b, 1] += HKB[b] * FB[b, 1]
        W[b] += HIB[b] * TB[b]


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
# A scene without contacts and without rigid fibers whose bonds all join sphere i to sphere i+1,
# each pair at most once, in increasing order (every flexible fiber: the string, the hanging chain)
# is stepped by run_chain. Per step two loops over flat structure-of-arrays copies of the state
# (x, y, vx, vy: contiguous, so LLVM vectorises them): the bond loop fills F[s+1] = q d of the bond
# from sphere s to s+1 (F[0] = F[n] = 0, and 0 where there is no bond), and the sphere loop forms
# f_s = (m_s g - F[s]) + F[s+1], exactly the sum general path forms in its bond order, and kicks
# and drifts with per-sphere coefficients (dt / m_s and dt for a free sphere, 0 for a fixed one:
# v + 0 f = v, x + 0 v = x). Torques are zero, so the angular velocities stay as they are (the
# general path adds dt * 0 / I). The (n, 2) arrays are written back at every record and check.
# Same floating-point operations as the general path: the results are bitwise equal
# (tests/test_native.py checks it; tests/test_kernels.py checks both against a numpy stepper).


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


@njit(cache=True, error_model="numpy")
def _chain_bonds(X0, X1, V0, V1, runs, bk, b0, bc, F0, F1, damped):
    """F0[s+1], F1[s+1] = q (dx, dy) of every bond (s, s+1) (see :func:`_bond_q`), run by run.
    Without dashpots (``damped`` False) the length rate is not computed: T = k (l - l0) + 0 * 0,
    the same number as k (l - l0) + 0 * rate. A single chain (one run from sphere 0) indexes the
    arrays directly (no views: cheaper for a few spheres)."""
    if runs.shape[0] == 1 and runs[0, 0] == 0 and runs[0, 1] == 0 and not damped:
        for k in range(runs[0, 2]):
            dx = X0[k + 1] - X0[k]
            dy = X1[k + 1] - X1[k]
            q = _bond_q(dx, dy, 0.0, 0.0, b0[k], bk[k], 0.0)
            F0[k + 1] = q * dx
            F1[k + 1] = q * dy
        return
    for a in range(runs.shape[0]):
        s0 = runs[a, 0]
        k0 = runs[a, 1]
        nk = runs[a, 2]
        Xa = X0[s0:s0 + nk + 1]
        Ya = X1[s0:s0 + nk + 1]
        Fa = F0[s0 + 1:s0 + nk + 1]
        Ga = F1[s0 + 1:s0 + nk + 1]
        ka = bk[k0:k0 + nk]
        la = b0[k0:k0 + nk]
        if damped:
            Ua = V0[s0:s0 + nk + 1]
            Wa = V1[s0:s0 + nk + 1]
            ca = bc[k0:k0 + nk]
            for k in range(nk):
                dx = Xa[k + 1] - Xa[k]
                dy = Ya[k + 1] - Ya[k]
                q = _bond_q(dx, dy, Ua[k + 1] - Ua[k], Wa[k + 1] - Wa[k], la[k], ka[k], ca[k])
                Fa[k] = q * dx
                Ga[k] = q * dy
        else:
            for k in range(nk):
                dx = Xa[k + 1] - Xa[k]
                dy = Ya[k + 1] - Ya[k]
                q = _bond_q(dx, dy, 0.0, 0.0, la[k], ka[k], 0.0)
                Fa[k] = q * dx
                Ga[k] = q * dy


@njit(cache=True, error_model="numpy")
def _chain_spheres(X0, X1, V0, V1, F0, F1, G0, G1, HK, HD, FX, FY, mode):
    """The sphere loop: f_s = (G_s - F[s]) + F[s+1], then by ``mode``:
    0 (symplectic Euler): v += HK f, x += HD v;
    1 (velocity Verlet, last half kick of a step): v += HK f, f kept in FX, FY;
    2 (velocity Verlet, last half kick of a step fused with the first half kick and the drift of
    the next one): v += HK f; v += HK f; x += HD v; f kept."""
    n = X0.shape[0]
    if mode == 0:
        for s in range(n):
            fx = (G0[s] - F0[s]) + F0[s + 1]
            fy = (G1[s] - F1[s]) + F1[s + 1]
            V0[s] += HK[s] * fx
            V1[s] += HK[s] * fy
            X0[s] += HD[s] * V0[s]
            X1[s] += HD[s] * V1[s]
    elif mode == 1:
        for s in range(n):
            fx = (G0[s] - F0[s]) + F0[s + 1]
            fy = (G1[s] - F1[s]) + F1[s + 1]
            FX[s] = fx
            FY[s] = fy
            V0[s] += HK[s] * fx
            V1[s] += HK[s] * fy
    else:
        for s in range(n):
            fx = (G0[s] - F0[s]) + F0[s + 1]
            fy = (G1[s] - F1[s]) + F1[s + 1]
            FX[s] = fx
            FY[s] = fy
            V0[s] += HK[s] * fx
            V1[s] += HK[s] * fy
            V0[s] += HK[s] * fx
            V1[s] += HK[s] * fy
            X0[s] += HD[s] * V0[s]
            X1[s] += HD[s] * V1[s]


#: From this many spheres on, a single undamped chain is stepped block by block
#: (:func:`_blocked_chain_step`), CHAIN_BLOCK spheres at a time.
LARGE_CHAIN = 30000
CHAIN_BLOCK = 1024


@njit(cache=True, error_model="numpy")
def _blocked_chain_step(X0, X1, V0, V1, bk, b0, F0, F1, G0, G1, HK, HD, FX, FY, mode):
    """:func:`_chain_bonds` then :func:`_chain_spheres` (``mode`` as there) for a single undamped
    chain, block by block so that a block's arrays stay in cache between its bond loop and its
    sphere loop (fewer memory passes at large N). The same operations in the same order per
    sphere: the last bond of a block reads the first sphere of the next block before that block
    moves it, and the first sphere of a block uses F of the previous block's last bond."""
    n = X0.shape[0]
    for a in range(0, n, CHAIN_BLOCK):
        b = min(a + CHAIN_BLOCK, n)
        nk = min(b, n - 1) - a
        # views indexed from 0 (with range(a, b) numba keeps a negative-index check per access,
        # which stops LLVM from vectorising)
        x0 = X0[a:b + 1]
        x1 = X1[a:b + 1]
        bka = bk[a:a + nk]
        b0a = b0[a:a + nk]
        f0 = F0[a:b + 1]
        f1 = F1[a:b + 1]
        for k in range(nk):
            dx = x0[k + 1] - x0[k]
            dy = x1[k + 1] - x1[k]
            q = _bond_q(dx, dy, 0.0, 0.0, b0a[k], bka[k], 0.0)
            f0[k + 1] = q * dx
            f1[k + 1] = q * dy
        _chain_spheres(x0[:b - a], x1[:b - a], V0[a:b], V1[a:b], f0, f1, G0[a:b], G1[a:b], HK[a:b],
                       HD[a:b], FX[a:b], FY[a:b], mode)


#: Below this many spheres a single chain is stepped by the fused scalar loop of
#: :func:`_small_chain_step` (setting up vectorised loops costs more than they save).
SMALL_CHAIN = 32


@njit(cache=True, error_model="numpy")
def _small_chain_step(X0, X1, V0, V1, bk, b0, bc, G0, G1, HK, HD, FX, FY, mode):
    """One step of a single chain (bond s joins sphere s to s + 1, s < n - 1) in one scalar loop:
    iteration s computes bond s (it reads spheres s and s + 1, neither moved yet in this loop) and
    then finishes sphere s with the force of bond s - 1 carried from the previous iteration.
    The same operations as :func:`_chain_bonds` then :func:`_chain_spheres` (``mode`` as there)."""
    n = X0.shape[0]
    fpx = 0.0
    fpy = 0.0
    for s in range(n):
        fcx = 0.0
        fcy = 0.0
        if s < n - 1:
            dx = X0[s + 1] - X0[s]
            dy = X1[s + 1] - X1[s]
            q = _bond_q(dx, dy, V0[s + 1] - V0[s], V1[s + 1] - V1[s], b0[s], bk[s], bc[s])
            fcx = q * dx
            fcy = q * dy
        fx = (G0[s] - fpx) + fcx
        fy = (G1[s] - fpy) + fcy
        fpx = fcx
        fpy = fcy
        V0[s] += HK[s] * fx
        V1[s] += HK[s] * fy
        if mode != 0:
            FX[s] = fx
            FY[s] = fy
        if mode == 2:
            V0[s] += HK[s] * fx
            V1[s] += HK[s] * fy
        if mode != 1:
            X0[s] += HD[s] * V0[s]
            X1[s] += HD[s] * V1[s]


@njit(cache=True, error_model="numpy")
def _chain_kick_drift(X0, X1, V0, V1, FX, FY, HK, HD):
    for s in range(X0.shape[0]):
        V0[s] += HK[s] * FX[s]
        V1[s] += HK[s] * FY[s]
        X0[s] += HD[s] * V0[s]
        X1[s] += HD[s] * V1[s]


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
def _to_aos(x, v, X0, X1, V0, V1):
    for s in range(X0.shape[0]):
        x[s, 0] = X0[s]
        x[s, 1] = X1[s]
        v[s, 0] = V0[s]
        v[s, 1] = V1[s]


@njit(cache=True)
def _kick_coefficients(free, m, h):
    """h / m_i for a free sphere, 0 otherwise (the kick v += (h / m) f; the general path uses the
    same numbers)."""
    out = np.zeros(m.shape[0])
    for i in range(m.shape[0]):
        if free[i]:
            out[i] = h / m[i]
    return out


@njit(cache=True)
def _chain_contacts(X0, X1, V0, V1, w, r, pairs, params, G0, G1, Gb0, Gb1, touched, counters):
    """Frictionless sphere-sphere contacts of a chain scene, from the neighbour list ``pairs``:
    G = Gb (the weights) plus the contact forces (Eq. 2 by :func:`fiberdem.physics.normal_force`,
    the contact-point velocities as in :func:`_contact_pair`). Contact forces thus enter the sum
    of a sphere before its bonds (the general path adds them after: the same to rounding). G is
    reset to Gb first when ``touched`` (some contact at the previous call). Returns whether some
    pair touches."""
    counters[0] += 1
    if touched:
        G0[:] = Gb0
        G1[:] = Gb1
    kn, cn = params[0], params[1]
    cutoff = params[4] != 0.0
    hit = False
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = X0[j] - X0[i]
        dy = X1[j] - X1[i]
        d2 = dx * dx + dy * dy
        rs = r[i] + r[j]
        if d2 >= rs * rs:
            continue
        counters[1] += 1
        hit = True
        dist = np.sqrt(d2)
        nx = dx / dist
        ny = dy / dist
        dvx = (V0[j] + w[j] * r[j] * ny) - (V0[i] - w[i] * r[i] * ny)
        dvy = (V1[j] - w[j] * r[j] * nx) - (V1[i] + w[i] * r[i] * nx)
        fn = _normal_force(rs - dist, dvx * nx + dvy * ny, kn, cn, cutoff)
        G0[i] -= fn * nx
        G1[i] -= fn * ny
        G0[j] += fn * nx
        G1[j] += fn * ny
    return hit


@njit(cache=True)
def _moved_beyond_soa(X0, X1, R0, R1, limit2):
    for i in range(X0.shape[0]):
        dx = X0[i] - R0[i]
        dy = X1[i] - R1[i]
        if dx * dx + dy * dy > limit2:
            return True
    return False


@njit(cache=True)
def run_chain(runs, x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0, bc, wp, wn,
              params, flags, dt, n_steps, integrator, record_every, out_x, out_v, out_w,
              check_every, e0, e_scale, growth, excl_ptr, excl_idx, skin, counters):
    """:func:`run` for a scene of chains (see the section comment); same contract. With contacts
    (flags[0]; frictionless, between spheres only, no walls) the neighbour list of the general
    path (:func:`build_pairs`, ``skin``, rebuilt when a sphere moved more than skin/2; counters[2]
    counts the builds) and :func:`_chain_contacts`."""
    n = x.shape[0]
    X0 = x[:, 0].copy()
    X1 = x[:, 1].copy()
    V0 = v[:, 0].copy()
    V1 = v[:, 1].copy()
    F0 = np.zeros(n + 1)
    F1 = np.zeros(n + 1)
    FX = np.zeros(n)
    FY = np.zeros(n)
    G0 = np.zeros(n)
    G1 = np.zeros(n)
    if flags[1] != 0:
        for s in range(n):
            G0[s] = m[s] * params[6]
            G1[s] = m[s] * params[7]
    HK = _kick_coefficients(free, m, dt if integrator == 0 else 0.5 * dt)
    damped = False
    for k in range(bc.shape[0]):
        if bc[k] != 0.0:
            damped = True
    HD = np.zeros(n)
    for s in range(n):
        if free[s]:
            HD[s] = dt
    search = flags[0] != 0
    Gb0 = G0.copy()
    Gb1 = G1.copy()
    R0 = X0.copy()
    R1 = X1.copy()
    limit2 = (0.5 * skin) ** 2
    pairs = np.zeros((0, 2), np.int64)
    touched = False
    if search:
        pairs = build_pairs(x, r, body, excl_ptr, excl_idx, skin)
        counters[2] += 1
    nrec = 0
    if record_every > 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
        nrec = 1
    if integrator == 1:
        if search:
            touched = _chain_contacts(X0, X1, V0, V1, w, r, pairs, params, G0, G1, Gb0, Gb1,
                                      touched, counters)
        _chain_bonds(X0, X1, V0, V1, runs, bk, b0, bc, F0, F1, damped)
        _chain_spheres(X0, X1, V0, V1, F0, F1, G0, G1, np.zeros(n), HD, FX, FY, 1)
        if n_steps > 0:
            _chain_kick_drift(X0, X1, V0, V1, FX, FY, HK, HD)
    single = runs.shape[0] == 1 and runs[0, 0] == 0 and runs[0, 2] == n - 1
    small = single and n < SMALL_CHAIN
    large = single and n >= LARGE_CHAIN and not damped
    # countdowns instead of step % k (an integer division per step)
    to_record = record_every
    to_check = check_every
    for step in range(1, n_steps + 1):
        to_record -= 1
        to_check -= 1
        stop = to_record == 0 or to_check == 0 or step == n_steps
        if search:
            if _moved_beyond_soa(X0, X1, R0, R1, limit2):
                _to_aos(x, v, X0, X1, V0, V1)
                pairs = build_pairs(x, r, body, excl_ptr, excl_idx, skin)
                R0[:] = X0
                R1[:] = X1
                counters[2] += 1
            touched = _chain_contacts(X0, X1, V0, V1, w, r, pairs, params, G0, G1, Gb0, Gb1,
                                      touched, counters)
        if small:
            if integrator == 0:
                _small_chain_step(X0, X1, V0, V1, bk, b0, bc, G0, G1, HK, HD, FX, FY, 0)
            elif stop:
                _small_chain_step(X0, X1, V0, V1, bk, b0, bc, G0, G1, HK, HD, FX, FY, 1)
            else:
                _small_chain_step(X0, X1, V0, V1, bk, b0, bc, G0, G1, HK, HD, FX, FY, 2)
        elif large:
            if integrator == 0:
                _blocked_chain_step(X0, X1, V0, V1, bk, b0, F0, F1, G0, G1, HK, HD, FX, FY, 0)
            elif stop:
                _blocked_chain_step(X0, X1, V0, V1, bk, b0, F0, F1, G0, G1, HK, HD, FX, FY, 1)
            else:
                _blocked_chain_step(X0, X1, V0, V1, bk, b0, F0, F1, G0, G1, HK, HD, FX, FY, 2)
        else:
            _chain_bonds(X0, X1, V0, V1, runs, bk, b0, bc, F0, F1, damped)
            if integrator == 0:
                _chain_spheres(X0, X1, V0, V1, F0, F1, G0, G1, HK, HD, FX, FY, 0)
            elif stop:
                _chain_spheres(X0, X1, V0, V1, F0, F1, G0, G1, HK, HD, FX, FY, 1)
            else:
                _chain_spheres(X0, X1, V0, V1, F0, F1, G0, G1, HK, HD, FX, FY, 2)
        if stop:
            _to_aos(x, v, X0, X1, V0, V1)
            if to_record == 0:
                to_record = record_every
                out_x[nrec] = x
                out_v[nrec] = v
                out_w[nrec] = w
                nrec += 1
            if to_check == 0 or step == n_steps:
                to_check = check_every
                status = _check_state(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk,
                                      b0, wp, wn, params, flags, e0, e_scale, growth)
                if status != STATUS_OK:
                    return status, step
            if integrator == 1 and step < n_steps:
                _chain_kick_drift(X0, X1, V0, V1, FX, FY, HK, HD)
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
        growth, counters, skin):
    """The general path: advance ``n_steps`` steps of ``dt`` (s). Records the state into out_*
    every ``record_every`` steps (record 0 is the initial state; ``record_every`` = 0 records only
    the last state), checks every ``check_every`` steps that the state is finite and that the energy
    has not grown by more than ``growth`` times ``e_scale`` above ``e0``.

    Returns (status, step): status 0 ok, 1 non-finite state, 2 energy growth; step reached.

    Integrators. Symplectic Euler: F(x_n, v_n); v_{n+1} = v_n + dt F/m; x_{n+1} = x_n + dt v_{n+1}.
    Velocity Verlet: v_{n+1/2} = v_n + dt/2 F_n/m; x_{n+1} = x_n + dt v_{n+1/2};
    F_{n+1} = F(x_{n+1}, v_{n+1/2}); v_{n+1} = v_{n+1/2} + dt/2 F_{n+1}/m (velocity-dependent forces
    use the half-step velocity, as LAMMPS and LIGGGHTS do). Rigid fibers are one body each: member
    forces are summed to a force and a torque about the centre of mass, and members follow the body.
    The kicks use the precomputed h/m (rounding-level equal to h F / m).

    Sphere-sphere contacts: a Verlet neighbour list (:func:`build_pairs`) with a skin of ``skin``
    metres, rebuilt before a force evaluation when some sphere has moved more than skin/2 since the
    last build (counters[2] counts the builds); skin 0 rebuilds whenever anything moved.
    """
    n = x.shape[0]
    nr = X.shape[0]
    h = dt if integrator == 0 else 0.5 * dt
    hk = _kick_coefficients(free, m, h)
    hi = _kick_coefficients(free, inertia, h)
    HKB = np.zeros(nr)
    HIB = np.zeros(nr)
    for b in range(nr):
        HKB[b] = h / M[b]
        HIB[b] = h / I[b]
    search = flags[0] != 0 and params[5] != 0.0 and n > 1
    x_ref = x.copy()
    limit2 = (0.5 * skin) ** 2
    pairs = np.zeros((0, 2), np.int64)
    if search:
        pairs = build_pairs(x, r, body, excl_ptr, excl_idx, skin)
        counters[2] += 1
    nrec = 0
    if record_every > 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
        nrec = 1
    if integrator == 1:
        compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                       pairs, pairs.shape[0], whist, shist_j, shist_xi, dt, f, tq, counters)
        if nr > 0:
            _body_loads(x, f, tq, body, X, FB, TB)
    to_record = record_every
    to_check = check_every
    for step in range(1, n_steps + 1):
        if integrator == 1:
            _kick(v, w, f, tq, free, V, W, FB, TB, hk, hi, HKB, HIB)
            _drift(x, v, free, X, V, th, W, dt)
            if nr > 0:
                _sync_members(x, v, w, body, loc, X, V, th, W)
        if search and _moved_beyond(x, x_ref, limit2):
            pairs = build_pairs(x, r, body, excl_ptr, excl_idx, skin)
            x_ref[:] = x
            counters[2] += 1
        compute_forces(x, v, w, r, m, free, body, bi, bj, bk, b0, bc, wp, wn, params, flags,
                       pairs, pairs.shape[0], whist, shist_j, shist_xi, dt, f, tq, counters)
        if nr > 0:
            _body_loads(x, f, tq, body, X, FB, TB)
        _kick(v, w, f, tq, free, V, W, FB, TB, hk, hi, HKB, HIB)
        if integrator == 0:
            _drift(x, v, free, X, V, th, W, dt)
        if nr > 0:
            _sync_members(x, v, w, body, loc, X, V, th, W)
        to_record -= 1
        to_check -= 1
        if to_record == 0:
            to_record = record_every
            out_x[nrec] = x
            out_v[nrec] = v
            out_w[nrec] = w
            nrec += 1
        if to_check == 0 or step == n_steps:
            to_check = check_every
            status = _check_state(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk, b0,
                                  wp, wn, params, flags, e0, e_scale, growth)
            if status != STATUS_OK:
                return status, step
    if record_every == 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
    return STATUS_OK, n_steps


# -- fast path: rigid fibers and walls -------------------------------------------------------------
# A scene made only of rigid fibers (no bonds, no sphere that moves alone), with frictionless wall
# contacts and no sphere-sphere contacts between fibers (the rigid impact), is stepped on the body
# state alone by run_rigid: per step and body a force and a torque (gravity M g, precomputed; the
# torque of gravity about the centre of mass is zero), the wall contacts of the members, and the
# kick and drift of the body. The members' positions are needed only near a wall: a body whose
# centre is farther from a wall than its reach (the largest |member offset| + radius) cannot touch
# it, and then neither cos/sin nor the members are computed. Near a wall cos/sin of the angle are
# computed once per body and step. The members' (n, 2) state is written from the body state at
# every record and check. Same integrators as the general path; the results agree with it to
# rounding (the member offsets are used directly instead of (X + R loc) - X).


@njit(cache=True)
def _rigid_loads(X, V, th, W, GB, FB, TB, reach, mem_ptr, mem_idx, loc, r, wp, wn, params, counters):
    """FB, TB of every body: GB plus the frictionless wall contacts of its members (the force
    laws of fiberdem.physics: normal_force with dv_c . n = v_member . normal_wall)."""
    kn, cn = params[0], params[1]
    cutoff = params[4] != 0.0
    for b in range(X.shape[0]):
        FB[b, 0] = GB[b, 0]
        FB[b, 1] = GB[b, 1]
        TB[b] = 0.0
        have_rot = False
        c = 1.0
        s = 0.0
        for k in range(wp.shape[0]):
            d = (X[b, 0] - wp[k, 0]) * wn[k, 0] + (X[b, 1] - wp[k, 1]) * wn[k, 1]
            if d > reach[b]:
                continue
            if not have_rot:
                c = np.cos(th[b])
                s = np.sin(th[b])
                have_rot = True
            for e in range(mem_ptr[b], mem_ptr[b + 1]):
                i = mem_idx[e]
                rx = c * loc[i, 0] - s * loc[i, 1]
                ry = s * loc[i, 0] + c * loc[i, 1]
                dist = (X[b, 0] + rx - wp[k, 0]) * wn[k, 0] + (X[b, 1] + ry - wp[k, 1]) * wn[k, 1]
                overlap = r[i] - dist
                if overlap > 0.0:
                    counters[1] += 1
                    vn = (V[b, 0] - W[b] * ry) * wn[k, 0] + (V[b, 1] + W[b] * rx) * wn[k, 1]
                    fn = _normal_force(overlap, vn, kn, cn, cutoff)
                    fx = fn * wn[k, 0]
                    fy = fn * wn[k, 1]
                    FB[b, 0] += fx
                    FB[b, 1] += fy
                    TB[b] += rx * fy - ry * fx


@njit(cache=True)
def run_rigid(x, v, w, r, m, inertia, free, body, loc, X, V, th, W, M, I, bi, bj, bk, b0,
              wp, wn, params, flags, dt, n_steps, integrator, record_every, out_x, out_v, out_w,
              check_every, e0, e_scale, growth, counters):
    """:func:`run` for a scene of rigid fibers and frictionless walls (see the section comment);
    same contract."""
    nr = X.shape[0]
    n = x.shape[0]
    # members of each body (CSR), their reach, the body weights
    mem_ptr = np.zeros(nr + 1, np.int64)
    for i in range(n):
        mem_ptr[body[i] + 1] += 1
    for b in range(nr):
        mem_ptr[b + 1] += mem_ptr[b]
    mem_idx = np.zeros(n, np.int64)
    fill = mem_ptr[:nr].copy()
    reach = np.zeros(nr)
    for i in range(n):
        b = body[i]
        mem_idx[fill[b]] = i
        fill[b] += 1
        reach[b] = max(reach[b], np.sqrt(loc[i, 0] ** 2 + loc[i, 1] ** 2) + r[i])
    GB = np.zeros((nr, 2))
    if flags[1] != 0:
        for i in range(n):
            GB[body[i], 0] += m[i] * params[6]
            GB[body[i], 1] += m[i] * params[7]
    for b in range(nr):
        reach[b] = reach[b] * (1.0 + 1e-9) + 1e-300  # rounding of |R loc| against |loc|
    use_contacts = flags[0] != 0
    h = dt if integrator == 0 else 0.5 * dt
    HKB = np.zeros(nr)
    HIB = np.zeros(nr)
    for b in range(nr):
        HKB[b] = h / M[b]
        HIB[b] = h / I[b]
    FB = np.zeros((nr, 2))
    TB = np.zeros(nr)
    nrec = 0
    if record_every > 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
        nrec = 1
    if integrator == 1:
        if use_contacts:
            counters[0] += 1
        _rigid_loads(X, V, th, W, GB, FB, TB, reach, mem_ptr, mem_idx, loc, r, wp, wn, params, counters)
    to_record = record_every
    to_check = check_every
    for step in range(1, n_steps + 1):
        if integrator == 1:
            for b in range(nr):
                V[b, 0] += HKB[b] * FB[b, 0]
                V[b, 1] += HKB[b] * FB[b, 1]
                W[b] += HIB[b] * TB[b]
                X[b, 0] += dt * V[b, 0]
                X[b, 1] += dt * V[b, 1]
                th[b] += dt * W[b]
        if use_contacts:
            counters[0] += 1
        _rigid_loads(X, V, th, W, GB, FB, TB, reach, mem_ptr, mem_idx, loc, r, wp, wn, params, counters)
        for b in range(nr):
            V[b, 0] += HKB[b] * FB[b, 0]
            V[b, 1] += HKB[b] * FB[b, 1]
            W[b] += HIB[b] * TB[b]
            if integrator == 0:
                X[b, 0] += dt * V[b, 0]
                X[b, 1] += dt * V[b, 1]
                th[b] += dt * W[b]
        to_record -= 1
        to_check -= 1
        if to_record == 0 or to_check == 0 or step == n_steps:
            _sync_members(x, v, w, body, loc, X, V, th, W)
            if to_record == 0:
                to_record = record_every
                out_x[nrec] = x
                out_v[nrec] = v
                out_w[nrec] = w
                nrec += 1
            if to_check == 0 or step == n_steps:
                to_check = check_every
                status = _check_state(x, v, w, r, m, inertia, free, body, X, V, W, M, I, bi, bj, bk,
                                      b0, wp, wn, params, flags, e0, e_scale, growth)
                if status != STATUS_OK:
                    return status, step
    if record_every == 0:
        out_x[0] = x
        out_v[0] = v
        out_w[0] = w
    return STATUS_OK, n_steps
