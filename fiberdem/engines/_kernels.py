"""Compiled (numba) kernels of the native engine: forces, energy and the stepping loop.

The force laws are the functions of :mod:`fiberdem.physics`, compiled here unchanged
(``njit(physics.normal_force)`` ...), so the kernels are lifted versions of them; the tests compare
the two. Kernels are cached on disk (``cache=True``, in the folder of :mod:`._numba_cache`), so a
second run does not compile again.

State and parameters travel as named tuples of arrays and numbers (numba compiles attribute access
to a field load, and caches functions that take them), built by native.py's ``_State``; n spheres,
nb bonds, nw walls, nr rigid fibers:

- :class:`Model` = (spheres, bodies, bonds, walls, law), the scene:

  - :class:`Spheres`: position (n,2) m, velocity (n,2) m/s, spin (n,) rad/s, radius (n,) m,
    mass (n,) kg, inertia (n,) kg m^2, free (n,) bool (moves alone), body (n,) int (rigid fiber
    index or -1), offset (n,2) m (a member's offset from its body's centre in the body frame);
  - :class:`Bodies` (the rigid fibers): position (nr,2) m (centre of mass), velocity (nr,2) m/s,
    angle (nr,) rad (turned since the start), spin (nr,) rad/s, mass (nr,) kg, inertia (nr,) kg m^2;
  - :class:`Bonds`: i, j (nb,) int, stiffness (nb,) N/m, rest_length (nb,) m, damping (nb,) N s/m;
  - :class:`Walls`: point (nw,2) m, normal (nw,2) unit normals;
  - :class:`Law`: what the scene computes (contacts, gravity, tangential, sphere_sphere, cutoff) and
    the numbers of its contact law (Eq. 2-8) and gravity;

- :class:`Contacts`: the bookkeeping of the contact search and the tangential histories;
- :class:`Loads`: work arrays of the forces and torques on spheres and bodies;
- :class:`Stepping`: dt, the step count, the integrator, the record and check intervals and the
  energy bound;
- :class:`Records`: the output arrays (n_records, n, ...) of positions, velocities and spins;
- ``counters`` (:data:`N_COUNTERS`,) int: force evaluations with contacts, contacts evaluated,
  neighbour-list builds, a sphere whose tangential history slots overflowed (indices
  :data:`FORCE_EVALUATIONS`, :data:`CONTACTS_EVALUATED`, :data:`NEIGHBOUR_BUILDS`,
  :data:`HISTORY_FULL`).

The stepping kernels take the arrays out of these tuples once, before their loop, and the helpers
they call at every step take arrays and numbers: numba counts a reference for every array taken
out of a tuple, which at every step would cost more than the step of a small scene (the rigid
impact's step is about 0.05 us). Setup, records, checks and the energy take the tuples.

Three stepping kernels, one contract (native.py's ``_State.kernel`` chooses; the run records the
choice in ``counters["kernel"]``):

- :func:`run_chain`, "chain": scenes of flexible fibers (every bond joins sphere i to i + 1),
  optionally with frictionless sphere-sphere contacts; structure-of-arrays, vectorised loops, a
  fused scalar loop for small chains;
- :func:`run_rigid`, "rigid": rigid fibers and frictionless walls, stepped on the body state;
- :func:`run_general`, "general": everything (friction, free spheres with rigid fibers, walls with
  bonds).

All three record and check the state through one tail (:func:`_record_first`,
:func:`_record_and_check`, :func:`_record_last`). All three use the same bond force (:func:`_bond_q`)
and kick coefficients (h / m), so a scene that two of them can step gives bitwise-equal results when
no contact acts (tests/test_native.py), and results equal to rounding otherwise
(tests/test_kernels.py). Sphere-sphere contacts come from a Verlet neighbour list
(:func:`build_pairs`: binning with a skin, rows sorted by (i, j)) rebuilt when a sphere has moved more
than half the skin. Per-step fixed costs are kept out of the loops: inverse masses are precomputed, record and
check intervals are countdowns (no integer division per step).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange
from numba.core.dispatcher import Dispatcher

from .. import physics
from . import _numba_cache

_normal_force = njit(cache=True)(physics.normal_force)
_tangential_force = njit(cache=True)(physics.tangential_force)
_lever_arm = njit(cache=True)(physics.lever_arm)
_turn_history = njit(cache=True)(physics.turn_history)
_bond_force = njit(cache=True)(physics.bond_force)

SYMPLECTIC_EULER = 0
VELOCITY_VERLET = 1

#: Default skin of the Verlet neighbour list, as a fraction of the smallest radius (native.py may
#: pass another; 0 rebuilds the list at every step that anything moved: plain sort and sweep).
NEIGHBOR_SKIN = 0.5

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_ENERGY = 2
#: a sphere had more simultaneous frictional sphere-sphere contacts than history slots
#: (counters[HISTORY_FULL] holds 1 + that sphere's index)
STATUS_HISTORY_FULL = 3

#: Indices of the counters array.
FORCE_EVALUATIONS = 0
CONTACTS_EVALUATED = 1
NEIGHBOUR_BUILDS = 2
#: 0, or 1 + the index of a sphere whose tangential history slots were all taken when one more
#: contact began (the run stops: a contact without its history would be silently frictionless);
#: -(1 + the index) when the slots were those of its contacts with the drum's faces
HISTORY_FULL = 3
#: length of the counters array
N_COUNTERS = 4

# -- structured values (see the module docstring) ---------------------------------------------------
Spheres = namedtuple("Spheres", "position velocity spin radius mass inertia free body offset")
Bodies = namedtuple("Bodies", "position velocity angle spin mass inertia")
Bonds = namedtuple("Bonds", "i j stiffness rest_length damping")
Walls = namedtuple("Walls", "point normal")
#: contacts, gravity, tangential, sphere_sphere, cutoff: bool (contact search on; gravity term on;
#: tangential springs on; sphere-sphere contacts on; no tensile normal force); stiffness k_n N/m,
#: damping v_n N s/m, tangential_stiffness k_s N/m, friction mu_s, gravity_x, gravity_y m/s^2;
#: history_slots int: tangential history slots per sphere (0 without sphere-sphere friction);
#: friction_compressive bool: the Coulomb limit mu_s max(F_n, 0) instead of mu_s |F_n|
#: (:func:`fiberdem.physics.friction_limit`); arm_pair_velocity, arm_pair_torque, arm_wall_velocity,
#: arm_wall_torque: the lever-arm coefficients c of the contact law's convention (a sphere's lever arm
#: is r - c alpha; :data:`fiberdem.physics.LEVER_ARMS`); history_turn int: how a sphere-sphere
#: history follows its turning normal (:data:`fiberdem.physics.HISTORY_TURNS`).
#: drum bool: the scene's rotating drum (:class:`fiberdem.scene.Drum`): its centre drum_x, drum_y m,
#: drum_radius m, drum_omega rad/s reached by a linear ramp over drum_ramp s (0: from the start),
#: drum_facets (0: the circle; N: the N-gon), drum_along_face (the polygon's surface moves at omega R
#: along each face instead of omega x (p - centre)); arm_drum_velocity, arm_drum_torque: the lever-arm
#: coefficients at the drum. threads int: the threads of the sphere-sphere pair loop (1: one; more:
#: :func:`_sphere_pairs_threads`, in numba's threads, which the caller sets: the same bits).
Law = namedtuple("Law", "contacts gravity tangential sphere_sphere cutoff stiffness damping "
                        "tangential_stiffness friction gravity_x gravity_y history_slots "
                        "friction_compressive arm_pair_velocity arm_pair_torque arm_wall_velocity "
                        "arm_wall_torque arm_drum_velocity arm_drum_torque history_turn drum drum_x drum_y "
                        "drum_radius drum_omega drum_ramp drum_facets drum_along_face threads")
Model = namedtuple("Model", "spheres bodies bonds walls law")
#: excluded_ptr (n+1,), excluded (n_excluded,) int: CSR lists of the bonded partners of each sphere
#: (they never touch); skin m of the neighbour list; wall_spring (n, nw) m: tangential spring
#: extension of each sphere-wall contact; pair_partner (n, slots) int, pair_spring (n, slots) m:
#: the partner (-1: free slot) and the spring extension of the sphere-sphere contacts, kept on the
#: lower index of the pair; pair_normal (n, slots, 2): the unit normal of that contact at the last
#: force evaluation, from the lower index towards the higher (a turning history reads it); drum_spring
#: (n, 2) m, drum_face (n, 2) int: the tangential spring extension of each sphere's contacts with the
#: drum, and the face of each (0 for the circle; -1: a free slot; a sphere touches at most two faces).
Contacts = namedtuple("Contacts", "excluded_ptr excluded skin wall_spring pair_partner pair_spring pair_normal "
                                  "drum_spring drum_face")
#: force (n,2) N, torque (n,) N m on the spheres; body_force (nr,2) N, body_torque (nr,) N m.
Loads = namedtuple("Loads", "force torque body_force body_torque")
#: dt s; steps; integrator (SYMPLECTIC_EULER, VELOCITY_VERLET); record_every (0: only the last
#: state); check_every; energy_start, energy_scale J, energy_growth: the run stops when the energy
#: exceeds energy_start + energy_growth * energy_scale.
Stepping = namedtuple("Stepping", "dt steps integrator record_every check_every energy_start "
                                  "energy_scale energy_growth")
#: position (n_rec, n, 2), velocity (n_rec, n, 2), spin (n_rec, n).
Records = namedtuple("Records", "position velocity spin")
#: The kick coefficients h / m of the spheres (0 for one that does not move alone), h / inertia,
#: and h / M, h / I of the bodies (h = dt or dt / 2).
Kicks = namedtuple("Kicks", "h_over_mass h_over_inertia h_over_body_mass h_over_body_inertia")


@njit(cache=True, error_model="numpy")
def _bond_q(dx, dy, dvx, dvy, rest, k, c):
    """Tension over length, q = T / l, of a bond whose end j is at (dx, dy) from end i and moves at
    (dvx, dvy) relative to it; the force on i is q (dx, dy), on j its opposite. T is
    :func:`fiberdem.physics.bond_force` with the length rate dl/dt = dv . d / l. One division (1/l)
    per bond: T e = (T / l) d. Every path of the engine computes its bonds with this function, so
    they agree bitwise. error_model="numpy": a zero length gives a non-finite state (reported as
    such) instead of raising ZeroDivisionError."""
    length = np.sqrt(dx * dx + dy * dy)
    inv_length = 1.0 / length
    rate = (dvx * dx + dvy * dy) * inv_length
    return _bond_force(length, rest, rate, k, c) * inv_length


# -- the record and check tail of every path ---------------------------------------------------------
@njit(cache=True)
def _store(records, k, spheres):
    records.position[k] = spheres.position
    records.velocity[k] = spheres.velocity
    records.spin[k] = spheres.spin


@njit(cache=True)
def _record_first(records, spheres, stepping):
    """Record 0, the initial state (when recording every ``record_every`` steps); returns the
    number of records written."""
    if stepping.record_every > 0:
        _store(records, 0, spheres)
        return 1
    return 0


@njit(cache=True)
def _record_last(records, spheres, stepping):
    """With ``record_every`` = 0 the only record (native.py passes a one-record view) is the last
    state."""
    if stepping.record_every == 0:
        _store(records, 0, spheres)


@njit(cache=True)
def _record_and_check(model, stepping, out_position, out_velocity, out_spin, position, velocity, spin, step,
                      to_record, to_check, n_recorded):
    """The tail of a step at which something is due (``to_record`` or ``to_check`` counted down to
    0, or the last step), with the sphere arrays (position, velocity, spin) up to date: record them
    into the out_* arrays of :class:`Records`, check the state (:func:`_check_state`). Returns
    (status, to_record, to_check, n_recorded), the countdowns restarted. (Arrays, not the tuples
    that hold them: numba counts a reference for every array taken out of a tuple, and this runs at
    every step that records.)"""
    status = STATUS_OK
    if to_record == 0:
        to_record = stepping.record_every
        out_position[n_recorded] = position
        out_velocity[n_recorded] = velocity
        out_spin[n_recorded] = spin
        n_recorded += 1
    if to_check == 0 or step == stepping.steps:
        to_check = stepping.check_every
        status = _check_state(model, stepping)
    return status, to_record, to_check, n_recorded


@njit(cache=True)
def _check_state(model, stepping):
    """STATUS_OK, or why the state is bad: non-finite, or energy grown by more than
    energy_growth * energy_scale."""
    x = model.spheres.position
    v = model.spheres.velocity
    w = model.spheres.spin
    for i in range(x.shape[0]):
        if not (np.isfinite(x[i, 0]) and np.isfinite(x[i, 1]) and np.isfinite(v[i, 0])
                and np.isfinite(v[i, 1]) and np.isfinite(w[i])):
            return STATUS_NONFINITE
    e = energy(model)
    if not np.isfinite(e):
        return STATUS_NONFINITE
    if e - stepping.energy_start > stepping.energy_growth * stepping.energy_scale:
        return STATUS_ENERGY
    return STATUS_OK


@njit(cache=True)
def energy(model):
    """Total mechanical energy (J): kinetic (free spheres and rigid fibers), bond springs, normal
    contact springs (walls, the drum) and gravity (relative to y = 0). Dashpot and friction losses and the
    drum's work are not included."""
    sp, bodies, bonds, walls, law = model
    x, v, w = sp.position, sp.velocity, sp.spin
    gx, gy = law.gravity_x, law.gravity_y
    e = 0.0
    n = x.shape[0]
    for i in range(n):
        if sp.free[i]:
            e += 0.5 * sp.mass[i] * (v[i, 0] ** 2 + v[i, 1] ** 2) + 0.5 * sp.inertia[i] * w[i] ** 2
            if law.gravity:
                e -= sp.mass[i] * (gx * x[i, 0] + gy * x[i, 1])
    X, V, W = bodies.position, bodies.velocity, bodies.spin
    for b in range(X.shape[0]):
        e += 0.5 * bodies.mass[b] * (V[b, 0] ** 2 + V[b, 1] ** 2) + 0.5 * bodies.inertia[b] * W[b] ** 2
        if law.gravity:
            e -= bodies.mass[b] * (gx * X[b, 0] + gy * X[b, 1])
    for k in range(bonds.i.shape[0]):
        dx = x[bonds.j[k], 0] - x[bonds.i[k], 0]
        dy = x[bonds.j[k], 1] - x[bonds.i[k], 1]
        stretch = np.sqrt(dx * dx + dy * dy) - bonds.rest_length[k]
        e += 0.5 * bonds.stiffness[k] * stretch * stretch
    if law.contacts:
        wp, wn = walls.point, walls.normal
        for i in range(n):
            for k in range(wp.shape[0]):
                overlap = sp.radius[i] - ((x[i, 0] - wp[k, 0]) * wn[k, 0] + (x[i, 1] - wp[k, 1]) * wn[k, 1])
                if overlap > 0.0:
                    e += 0.5 * law.stiffness * overlap * overlap
        if law.drum:
            for i in range(n):
                ex = x[i, 0] - law.drum_x
                ey = x[i, 1] - law.drum_y
                if law.drum_facets == 0:
                    overlap = np.sqrt(ex * ex + ey * ey) + sp.radius[i] - law.drum_radius
                    if overlap > 0.0:
                        e += 0.5 * law.stiffness * overlap * overlap
                    continue
                nf = law.drum_facets
                inner = law.drum_radius * np.cos(np.pi / nf)
                half = law.drum_radius * np.sin(np.pi / nf)
                for k in range(nf):
                    psi = -0.5 * np.pi + 2.0 * np.pi * k / nf
                    overlap = ex * np.cos(psi) + ey * np.sin(psi) + sp.radius[i] - inner
                    if overlap > 0.0 and abs(-ex * np.sin(psi) + ey * np.cos(psi)) <= half:
                        e += 0.5 * law.stiffness * overlap * overlap
    return e


# -- forces of the general path ----------------------------------------------------------------------
@njit(cache=True)
def _contact_pair(i, nx, ny, overlap, vjx, vjy, wj, arm_vj, v, w, arm_vi, arm_ti, f, tq, law, hist, dt):
    """Add the force of a contact to sphere i (velocity v, spin w, force f, torque tq: arrays of
    :class:`Spheres` and :class:`Loads`) and return (fx, fy, tangential force ft along s, new
    tangential history), so that the caller can apply the reaction on j. n = (nx, ny) points from i
    to j; j moves at (vjx, vjy) and spins at wj (all 0 for a wall). The lever arms of the contact
    law's convention (:data:`fiberdem.physics.LEVER_ARMS`): arm_vi, arm_vj of the contact-point
    velocities, arm_ti of the torque on i (r_i, r_j, r_i under Eq. 5); read only with friction.
    The force is :func:`_contact_force`'s."""
    fx, fy, ft, new_hist = _contact_force(i, nx, ny, overlap, vjx, vjy, wj, arm_vj, v, w, arm_vi, law, hist, dt)
    if law.tangential:
        # torque on i: (a_i n) x (ft s) = a_i ft
        tq[i] += arm_ti * ft
    f[i, 0] += fx
    f[i, 1] += fy
    return fx, fy, ft, new_hist


@njit(cache=True)
def _contact_force(i, nx, ny, overlap, vjx, vjy, wj, arm_vj, v, w, arm_vi, law, hist, dt):
    """(fx, fy, ft, new history): the force on sphere i of a contact (Eq. 2-8) of :func:`_contact_pair`,
    which adds it; nothing is written here (the threads' pair loop keeps it per pair)."""
    # contact point velocities, Eq. 5 corrected: v_i + w_i x (a_i n), v_j + w_j x (-a_j n)
    vci_x = v[i, 0] - w[i] * arm_vi * ny
    vci_y = v[i, 1] + w[i] * arm_vi * nx
    vcj_x = vjx + wj * arm_vj * ny
    vcj_y = vjy - wj * arm_vj * nx
    dvx = vcj_x - vci_x
    dvy = vcj_y - vci_y
    vn = dvx * nx + dvy * ny
    fn = _normal_force(overlap, vn, law.stiffness, law.damping, law.cutoff)
    # repulsion on i along -n
    fx = -fn * nx
    fy = -fn * ny
    ft = 0.0
    new_hist = hist
    if law.tangential:
        sx, sy = -ny, nx
        vt = dvx * sx + dvy * sy
        ft, new_hist = _tangential_force(hist, vt, dt, fn, law.tangential_stiffness, law.friction,
                                         law.friction_compressive)
        fx += ft * sx
        fy += ft * sy
    return fx, fy, ft, new_hist


@njit(cache=True)
def _drum_circle(x, v, w, r, law, omega, drum_spring, f, tq, dt, counters):
    """The contacts of the spheres with the drum's exact circle: radial normal, the surface velocity
    omega z x (R n) at the contact point, one tangential history per sphere (slot 0)."""
    big_r = law.drum_radius
    for i in range(x.shape[0]):
        ex = x[i, 0] - law.drum_x
        ey = x[i, 1] - law.drum_y
        rho = np.sqrt(ex * ex + ey * ey)
        overlap = rho + r[i] - big_r
        if overlap > 0.0 and rho > 0.0:
            counters[CONTACTS_EVALUATED] += 1
            nx = ex / rho
            ny = ey / rho
            arm_v = _lever_arm(r[i], overlap, law.arm_drum_velocity)
            arm_t = _lever_arm(r[i], overlap, law.arm_drum_torque)
            _, _, _, spring = _contact_pair(i, nx, ny, overlap, -omega * big_r * ny, omega * big_r * nx, 0.0, 0.0,
                                            v, w, arm_v, arm_t, f, tq, law, drum_spring[i, 0], dt)
            drum_spring[i, 0] = spring
        else:
            drum_spring[i, 0] = 0.0


@njit(cache=True)
def _drum_polygon(x, v, w, r, law, omega, drum_spring, drum_face, f, tq, dt, counters):
    """The contacts of the spheres with the faces of the drum's N-gon (:class:`fiberdem.scene.Drum`):
    face k, centred at the angle psi_k = -pi/2 + 2 pi k / N, has the outward normal u_k, lies at the
    distance R cos(pi/N) from the centre and is 2 R sin(pi/N) long; a sphere touches it where its
    overlap e . u_k + r - R cos(pi/N) is positive and the foot of its centre lies on the face (a concave
    vertex is touched only past an overlap of r (1 - cos 2 pi / N): not searched). The surface
    velocity at the contact point p: omega z x (p - centre) with p = x + a_v u the sphere's contact point
    of the lever-arm convention (a_v its velocity lever arm), or omega R along the face
    (``drum_along_face``). One tangential history per face touched (two slots per sphere: at most two
    faces at once); a face left, or touched anew, starts from zero. A third face at once stops the
    run (counters[HISTORY_FULL])."""
    n_faces = law.drum_facets
    big_r = law.drum_radius
    inner = big_r * np.cos(np.pi / n_faces)
    half = big_r * np.sin(np.pi / n_faces)
    sector = 2.0 * np.pi / n_faces
    for i in range(x.shape[0]):
        ex = x[i, 0] - law.drum_x
        ey = x[i, 1] - law.drum_y
        touched0 = -1
        touched1 = -1
        if np.sqrt(ex * ex + ey * ey) + r[i] > inner:
            # the face whose sector holds the centre, and its two neighbours
            k0 = int(np.floor((np.arctan2(ey, ex) + 0.5 * np.pi + 0.5 * sector) / sector))
            for dk in range(-1, 2):
                k = (k0 + dk) % n_faces
                psi = -0.5 * np.pi + sector * k
                ux = np.cos(psi)
                uy = np.sin(psi)
                overlap = ex * ux + ey * uy + r[i] - inner
                along = -ex * uy + ey * ux
                if overlap <= 0.0 or abs(along) > half:
                    continue
                counters[CONTACTS_EVALUATED] += 1
                slot = -1
                for q in range(2):
                    if drum_face[i, q] == k:
                        slot = q
                if slot < 0:
                    for q in range(2):
                        if drum_face[i, q] < 0:
                            slot = q
                            drum_face[i, q] = k
                            drum_spring[i, q] = 0.0
                            break
                hist = 0.0
                if slot < 0:
                    # a third face at once: its force without a history (frictionless: exact), and a
                    # frictional run stops (the sphere's index, negative: a drum's slots)
                    if counters[HISTORY_FULL] == 0:
                        counters[HISTORY_FULL] = -(i + 1)
                else:
                    hist = drum_spring[i, slot]
                if touched0 < 0:
                    touched0 = k
                else:
                    touched1 = k
                arm_v = _lever_arm(r[i], overlap, law.arm_drum_velocity)
                arm_t = _lever_arm(r[i], overlap, law.arm_drum_torque)
                if law.drum_along_face:
                    vwx = -omega * big_r * uy
                    vwy = omega * big_r * ux
                else:
                    # the sphere's contact point of the convention, p = x + arm_v u (the wall's point
                    # there: YADE's facets take their velocity at the middle of the overlap)
                    px = ex + arm_v * ux
                    py = ey + arm_v * uy
                    vwx = -omega * py
                    vwy = omega * px
                _, _, _, spring = _contact_pair(i, ux, uy, overlap, vwx, vwy, 0.0, 0.0, v, w, arm_v, arm_t, f, tq,
                                                law, hist, dt)
                if slot >= 0:
                    drum_spring[i, slot] = spring
        for q in range(2):
            if drum_face[i, q] >= 0 and drum_face[i, q] != touched0 and drum_face[i, q] != touched1:
                drum_face[i, q] = -1
                drum_spring[i, q] = 0.0


@njit(cache=True)
def compute_forces(model, pairs, contacts, dt, loads, counters, t=0.0):
    """Fill loads.force (n,2) N and loads.torque (n,) N m with the forces on every sphere at the
    state of ``model``. Sphere-sphere contacts are looked for among the rows (i, j) of ``pairs``,
    the Verlet neighbour list of :func:`build_pairs` (it holds every pair that can touch). The
    arrays are taken out here and :func:`_forces` computes."""
    sp, _, bonds, walls, law = model
    _forces(sp.position, sp.velocity, sp.spin, sp.radius, sp.mass, bonds.i, bonds.j, bonds.stiffness,
            bonds.rest_length, bonds.damping, walls.point, walls.normal, law, pairs, contacts.wall_spring,
            contacts.pair_partner, contacts.pair_spring, contacts.pair_normal, contacts.drum_spring,
            contacts.drum_face, t, dt,
            loads.force, loads.torque, counters)


@njit(cache=True)
def _forces(x, v, w, r, m, bond_i, bond_j, bond_stiffness, bond_rest, bond_damping, wall_point, wall_normal, law,
            pairs, wall_spring, partner, pair_spring, pair_normal, drum_spring, drum_face, t, dt, f, tq,
            counters):
    """:func:`compute_forces` on the arrays of :class:`Spheres`, :class:`Bonds`, :class:`Walls`,
    :class:`Contacts` and :class:`Loads` (a stepping loop calls this: numba counts a reference for
    every array taken out of a tuple, which per step would cost as much as a small scene's forces)."""
    n = x.shape[0]
    for i in range(n):
        f[i, 0] = 0.0
        f[i, 1] = 0.0
        tq[i] = 0.0
    # gravity, Eq. 1
    if law.gravity:
        for i in range(n):
            f[i, 0] += m[i] * law.gravity_x
            f[i, 1] += m[i] * law.gravity_y
    # bonds (CFF springs)
    for k in range(bond_i.shape[0]):
        i = bond_i[k]
        j = bond_j[k]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        q = _bond_q(dx, dy, v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], bond_rest[k], bond_stiffness[k],
                    bond_damping[k])
        f[i, 0] += q * dx
        f[i, 1] += q * dy
        f[j, 0] -= q * dx
        f[j, 1] -= q * dy
    if not law.contacts:
        return
    counters[FORCE_EVALUATIONS] += 1
    # sphere-wall contacts
    wp, wn = wall_point, wall_normal
    for i in range(n):
        for k in range(wp.shape[0]):
            dist = (x[i, 0] - wp[k, 0]) * wn[k, 0] + (x[i, 1] - wp[k, 1]) * wn[k, 1]
            overlap = r[i] - dist
            if overlap > 0.0:
                counters[CONTACTS_EVALUATED] += 1
                arm_v = _lever_arm(r[i], overlap, law.arm_wall_velocity)
                arm_t = _lever_arm(r[i], overlap, law.arm_wall_torque)
                _, _, _, spring = _contact_pair(i, -wn[k, 0], -wn[k, 1], overlap, 0.0, 0.0, 0.0, 0.0,
                                                v, w, arm_v, arm_t, f, tq, law, wall_spring[i, k], dt)
                wall_spring[i, k] = spring
            else:
                wall_spring[i, k] = 0.0
    # the rotating drum: the inside of a circle (or of its N-gon) whose surface moves at omega(t)
    if law.drum:
        omega = law.drum_omega
        if law.drum_ramp > 0.0 and t < law.drum_ramp:
            omega = law.drum_omega * t / law.drum_ramp
        if law.drum_facets == 0:
            _drum_circle(x, v, w, r, law, omega, drum_spring, f, tq, dt, counters)
        else:
            _drum_polygon(x, v, w, r, law, omega, drum_spring, drum_face, f, tq, dt, counters)
    # sphere-sphere contacts: the candidates of the neighbour list (threads: _sphere_pairs_threads)
    if law.sphere_sphere:
        if law.threads > 1 and pairs.shape[0] >= THREADS_MIN_PAIRS:
            _sphere_pairs_threads(pairs, x, v, w, r, law, partner, pair_spring, pair_normal, dt, f, tq, counters)
            return
        for p in range(pairs.shape[0]):
            i = pairs[p, 0]
            j = pairs[p, 1]
            touching, fx, fy, ti, tj = _sphere_pair(i, j, x, v, w, r, law, partner, pair_spring, pair_normal, dt,
                                                    counters)
            if touching:
                _add_pair(i, j, fx, fy, ti, tj, r, law, f, tq)


@njit(cache=True, inline="always")
def _sphere_pair(i, j, x, v, w, r, law, partner, pair_spring, pair_normal, dt, counters):
    """The contact of spheres i and j, a pair of the neighbour list: (touching, fx, fy, ti, tj), the force
    (fx, fy) N on i (-(fx, fy) on j) and the torques ti, tj N m on i and j (added by :func:`_add_pair`).
    Reads and writes the pair's tangential history, kept on the lower index's row of ``partner``,
    ``pair_spring`` and ``pair_normal`` (nothing else is written but ``counters``: a loop over pairs whose
    lower indices are in disjoint sets may run in threads)."""
    n_slots = law.history_slots
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    d2 = dx * dx + dy * dy
    rs = r[i] + r[j]
    # tangential history slot of the pair, kept on the lower index
    lo = min(i, j)
    hi = max(i, j)
    slot = -1
    if law.tangential:
        for s in range(n_slots):
            if partner[lo, s] == hi:
                slot = s
    if d2 >= rs * rs:
        if slot >= 0:
            partner[lo, slot] = -1
            pair_spring[lo, slot] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0
    counters[CONTACTS_EVALUATED] += 1
    dist = np.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    overlap = rs - dist
    hist = 0.0
    arm_vi = r[i]
    arm_vj = r[j]
    arm_ti = r[i]
    arm_tj = r[j]
    if law.tangential:
        # the normal from the lower index towards the higher
        lnx = nx if lo == i else -nx
        lny = ny if lo == i else -ny
        if slot < 0:
            for s in range(n_slots):
                if partner[lo, s] < 0:
                    slot = s
                    partner[lo, s] = hi
                    pair_spring[lo, s] = 0.0
                    pair_normal[lo, s, 0] = lnx
                    pair_normal[lo, s, 1] = lny
                    break
        if slot >= 0:
            hist = pair_spring[lo, slot] if lo == i else -pair_spring[lo, slot]
            if law.history_turn != 0:
                ox = pair_normal[lo, slot, 0]
                oy = pair_normal[lo, slot, 1]
                hist = _turn_history(hist, ox * lnx + oy * lny, ox * lny - oy * lnx, law.history_turn)
            pair_normal[lo, slot, 0] = lnx
            pair_normal[lo, slot, 1] = lny
        elif counters[HISTORY_FULL] == 0:
            counters[HISTORY_FULL] = lo + 1
        arm_vi = _lever_arm(r[i], overlap, law.arm_pair_velocity)
        arm_vj = _lever_arm(r[j], overlap, law.arm_pair_velocity)
        arm_ti = _lever_arm(r[i], overlap, law.arm_pair_torque)
        arm_tj = _lever_arm(r[j], overlap, law.arm_pair_torque)
    fx, fy, ft, spring = _contact_force(i, nx, ny, overlap, v[j, 0], v[j, 1], w[j], arm_vj, v, w, arm_vi, law,
                                        hist, dt)
    if law.tangential and slot >= 0:
        pair_spring[lo, slot] = spring if lo == i else -spring
    # torque on i: (a_i n) x (ft s) = a_i ft; the reaction on j: equal and opposite force, the
    # tangential force acting at j's contact point (-a_j n), so its torque on j is
    # (-a_j n) x (-F_t) = a_j ft (same sign as on i)
    ti = arm_ti * ft
    if law.arm_pair_torque == 0.0:
        # lever arms r_i, r_j: j's torque scaled from i's (the rounding of the trajectories
        # held by tests/test_kernels.py)
        tj = arm_ti * ft * r[j] / r[i] if r[i] > 0.0 else 0.0
    else:
        tj = arm_tj * ft
    return True, fx, fy, ti, tj


@njit(cache=True, inline="always")
def _add_pair(i, j, fx, fy, ti, tj, r, law, f, tq):
    """Add a touching pair's forces and torques (:func:`_sphere_pair`) to f, tq."""
    if law.tangential:
        tq[i] += ti
    f[i, 0] += fx
    f[i, 1] += fy
    f[j, 0] -= fx
    f[j, 1] -= fy
    if law.arm_pair_torque != 0.0 or r[i] > 0.0:
        tq[j] += tj


#: Pairs below which the threads' pair loop is not worth starting (one thread's loop instead; the
#: bits are the same).
THREADS_MIN_PAIRS = 256
#: Blocks of pairs per thread in the threads' pair loop (numba's workers take them in turn).
THREADS_BLOCKS = 4


@njit(cache=True, parallel=True)
def _sphere_pairs_threads(pairs, x, v, w, r, law, partner, pair_spring, pair_normal, dt, f, tq, counters):
    """The sphere-sphere loop of :func:`_forces` in numba's threads (``prange``), bit for bit the
    one-thread loop's result whatever the number of threads: the rows of ``pairs`` (sorted by the lower
    index i, :func:`build_pairs`) are cut into blocks at changes of i, so that every tangential history
    (kept on i's row) is read and written by one thread; each pair's force and torques go to their own
    row of a buffer (5 float64 per pair of the list), and are then added in the order of the list, by
    one thread, as the one-thread loop adds them. Per-block counters are summed in block order (the
    first sphere whose history slots overflowed is the one-thread loop's)."""
    n_pairs = pairs.shape[0]
    n_blocks = min(n_pairs, THREADS_BLOCKS * law.threads)
    bounds = np.empty(n_blocks + 1, np.int64)
    bounds[0] = 0
    for b in range(1, n_blocks):
        q = max((b * n_pairs) // n_blocks, bounds[b - 1])
        while 0 < q < n_pairs and pairs[q, 0] == pairs[q - 1, 0]:
            q += 1
        bounds[b] = q
    bounds[n_blocks] = n_pairs
    buf = np.empty((n_pairs, 5))
    local = np.zeros((n_blocks, N_COUNTERS), np.int64)
    for b in prange(n_blocks):
        mine = local[b]
        for p in range(bounds[b], bounds[b + 1]):
            touching, fx, fy, ti, tj = _sphere_pair(pairs[p, 0], pairs[p, 1], x, v, w, r, law, partner, pair_spring,
                                                    pair_normal, dt, mine)
            buf[p, 0] = 1.0 if touching else 0.0
            buf[p, 1] = fx
            buf[p, 2] = fy
            buf[p, 3] = ti
            buf[p, 4] = tj
    for p in range(n_pairs):
        if buf[p, 0] != 0.0:
            _add_pair(pairs[p, 0], pairs[p, 1], buf[p, 1], buf[p, 2], buf[p, 3], buf[p, 4], r, law, f, tq)
    for b in range(n_blocks):
        counters[CONTACTS_EVALUATED] += local[b, CONTACTS_EVALUATED]
        if counters[HISTORY_FULL] == 0 and local[b, HISTORY_FULL] != 0:
            counters[HISTORY_FULL] = local[b, HISTORY_FULL]


#: Cells of the neighbour search at most per sphere (+ 16): a bed spread over a larger box (a sphere
#: thrown far away) takes larger cells rather than more memory.
CELLS_PER_SPHERE = 4


@njit(cache=True)
def build_pairs(spheres, contacts):
    """Verlet neighbour list: the pairs (i, j) of spheres closer than r_i + r_j + skin (centre
    distance), without bonded partners (contacts.excluded_ptr, contacts.excluded) and pairs of one
    rigid fiber, which never touch. While no sphere has moved more than skin / 2 since the build,
    every touching pair is in the list. Returns an (n_pairs, 2) int array, i < j in every row, rows
    sorted by (i, j): the order is that of the set of pairs alone, so that the contact forces are
    summed in one order whatever the skin or the cells (a pair in the list that does not touch adds
    nothing).

    Binning (cell lists, as LAMMPS' ``nbin_standard``): square cells of side
    h >= 2 max(r) + skin (the largest centre distance that is listed) over the spheres' bounding box,
    enlarged so that there are at most CELLS_PER_SPHERE n + 16 cells; the spheres are counting-sorted
    into the cells (O(n)); each sphere i tests the spheres j > i of its own cell and of the 8
    around it. O(n) for a bed of bounded density. Memory of the build: 3 int64 per sphere and
    1 per cell (at most 4 per sphere), and the 2 int64 of each row of the list."""
    x, r, body = spheres.position, spheres.radius, spheres.body
    excluded_ptr, excluded, skin = contacts.excluded_ptr, contacts.excluded, contacts.skin
    n = x.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    x_lo = x[0, 0]
    x_hi = x[0, 0]
    y_lo = x[0, 1]
    y_hi = x[0, 1]
    r_max = r[0]
    for i in range(1, n):
        x_lo = min(x_lo, x[i, 0])
        x_hi = max(x_hi, x[i, 0])
        y_lo = min(y_lo, x[i, 1])
        y_hi = max(y_hi, x[i, 1])
        r_max = max(r_max, r[i])
    if not (np.isfinite(x_hi - x_lo) and np.isfinite(y_hi - y_lo)):
        return np.zeros((0, 2), np.int64)  # a non-finite state: the run's next check stops it
    h = 2.0 * r_max + skin
    max_cells = CELLS_PER_SPHERE * n + 16
    area = (x_hi - x_lo + h) * (y_hi - y_lo + h)
    if area > max_cells * h * h:
        h = np.sqrt(area / max_cells) * 1.0001
    nx = int((x_hi - x_lo) / h) + 1
    ny = int((y_hi - y_lo) / h) + 1
    while nx * ny > max_cells:  # rounding of the enlarged h
        h *= 1.01
        nx = int((x_hi - x_lo) / h) + 1
        ny = int((y_hi - y_lo) / h) + 1
    # counting sort of the spheres into the cells, in index order within a cell
    cell_x = np.empty(n, np.int64)
    cell_y = np.empty(n, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        cx = min(int((x[i, 0] - x_lo) / h), nx - 1)
        cy = min(int((x[i, 1] - y_lo) / h), ny - 1)
        cell_x[i] = cx
        cell_y[i] = cy
        start[cx + nx * cy + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, np.int64)
    for i in range(n):
        c = cell_x[i] + nx * cell_y[i]
        members[fill[c]] = i
        fill[c] += 1
    cap = 4 * n + 16
    out = np.empty((cap, 2), np.int64)
    count = 0
    for i in range(n):
        row = count
        cx = cell_x[i]
        cy = cell_y[i]
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                c = gx + nx * gy
                for q in range(start[c], start[c + 1]):
                    j = members[q]
                    if j <= i:
                        continue
                    if body[i] >= 0 and body[i] == body[j]:
                        continue
                    dx = x[j, 0] - x[i, 0]
                    dy = x[j, 1] - x[i, 1]
                    rs = r[i] + r[j] + skin
                    if dx * dx + dy * dy >= rs * rs:
                        continue
                    is_excluded = False
                    for e in range(excluded_ptr[i], excluded_ptr[i + 1]):
                        if excluded[e] == j:
                            is_excluded = True
                    if is_excluded:
                        continue
                    if count == cap:
                        grown = np.empty((2 * cap, 2), np.int64)
                        grown[:cap] = out
                        out = grown
                        cap *= 2
                    # insertion into the row (every entry of which has i first), kept sorted by j
                    out[count, 0] = i
                    k = count
                    while k > row and out[k - 1, 1] > j:
                        out[k, 1] = out[k - 1, 1]
                        k -= 1
                    out[k, 1] = j
                    count += 1
    return out[:count]


@njit(cache=True)
def build_pairs_sweep(spheres, contacts):
    """The pairs of :func:`build_pairs` found by sort and sweep along x (O(N^1.5) in a 2D bed; the
    search the native engine used before binning, kept as its reference in the tests), rows in sweep
    order (i before j in the sort by x - r)."""
    x, r, body = spheres.position, spheres.radius, spheres.body
    excluded_ptr, excluded, skin = contacts.excluded_ptr, contacts.excluded, contacts.skin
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
            is_excluded = False
            for e in range(excluded_ptr[i], excluded_ptr[i + 1]):
                if excluded[e] == j:
                    is_excluded = True
            if is_excluded:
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


# -- rigid bodies and the integrators of the general path -------------------------------------------
@njit(cache=True)
def _sync_members(spheres, bodies):
    """The members' position, velocity and spin from their body's state."""
    _sync_member_arrays(spheres.position, spheres.velocity, spheres.spin, spheres.body, spheres.offset,
                        bodies.position, bodies.velocity, bodies.angle, bodies.spin)


@njit(cache=True)
def _body_loads(spheres, bodies, loads):
    """Force and torque about the centre of mass of every body, summed over its members."""
    _body_load_arrays(spheres.position, spheres.body, loads.force, loads.torque, bodies.position, loads.body_force,
                      loads.body_torque)


@njit(cache=True)
def _body_load_arrays(x, body, f, tq, X, FB, TB):
    """:func:`_body_loads` on arrays (those of :class:`Spheres`, :class:`Loads`, :class:`Bodies`)."""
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
def _kick(spheres, bodies, loads, kicks):
    """v += (h / m) f, w += (h / inertia) tq for the free spheres, V += (h / M) F, W += (h / I) T
    for the rigid fibers (the coefficients precomputed, see :func:`_kick_coefficients`)."""
    _kick_arrays(spheres.velocity, spheres.spin, spheres.free, loads.force, loads.torque, bodies.velocity,
                 bodies.spin, loads.body_force, loads.body_torque, kicks.h_over_mass, kicks.h_over_inertia,
                 kicks.h_over_body_mass, kicks.h_over_body_inertia)


@njit(cache=True)
def _kick_arrays(v, w, free, f, tq, V, W, FB, TB, hk, hi, HKB, HIB):
    """:func:`_kick` on arrays (hk, hi, HKB, HIB: the fields of :class:`Kicks`)."""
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
def _drift(spheres, bodies, h):
    """x += h v for the free spheres, X += h V, angle += h W for the rigid fibers."""
    _drift_arrays(spheres.position, spheres.velocity, spheres.free, bodies.position, bodies.velocity, bodies.angle,
                  bodies.spin, h)


@njit(cache=True)
def _drift_arrays(x, v, free, X, V, th, W, h):
    """:func:`_drift` on arrays."""
    for i in range(x.shape[0]):
        if free[i]:
            x[i, 0] += h * v[i, 0]
            x[i, 1] += h * v[i, 1]
    for b in range(X.shape[0]):
        X[b, 0] += h * V[b, 0]
        X[b, 1] += h * V[b, 1]
        th[b] += h * W[b]


@njit(cache=True)
def _kick_coefficients(free, m, h):
    """h / m_i for a free sphere, 0 otherwise (the kick v += (h / m) f; every path uses the same
    numbers)."""
    out = np.zeros(m.shape[0])
    for i in range(m.shape[0]):
        if free[i]:
            out[i] = h / m[i]
    return out


@njit(cache=True)
def _body_kicks(bodies, h):
    """(h / M, h / I) of the rigid fibers."""
    nr = bodies.mass.shape[0]
    h_over_mass = np.zeros(nr)
    h_over_inertia = np.zeros(nr)
    for b in range(nr):
        h_over_mass[b] = h / bodies.mass[b]
        h_over_inertia[b] = h / bodies.inertia[b]
    return h_over_mass, h_over_inertia


@njit(cache=True)
def run_general(model, contacts, loads, stepping, records, counters):
    """The general path: advance ``stepping.steps`` steps of ``stepping.dt`` (s). Records the state
    into ``records`` every ``record_every`` steps (record 0 is the initial state; ``record_every``
    = 0 records only the last state), checks every ``check_every`` steps that the state is finite
    and that the energy has not grown by more than energy_growth * energy_scale above energy_start.

    Returns (status, step): status 0 ok, 1 non-finite state, 2 energy growth, 3 a sphere's
    tangential history slots overflowed (counters[HISTORY_FULL]); step reached.

    Integrators. Symplectic Euler: F(x_n, v_n); v_{n+1} = v_n + dt F/m; x_{n+1} = x_n + dt v_{n+1}.
    Velocity Verlet: v_{n+1/2} = v_n + dt/2 F_n/m; x_{n+1} = x_n + dt v_{n+1/2};
    F_{n+1} = F(x_{n+1}, v_{n+1/2}); v_{n+1} = v_{n+1/2} + dt/2 F_{n+1}/m (velocity-dependent forces
    use the half-step velocity, as LAMMPS and LIGGGHTS do). Rigid fibers are one body each: member
    forces are summed to a force and a torque about the centre of mass, and members follow the body.
    The kicks use the precomputed h/m (rounding-level equal to h F / m).

    Sphere-sphere contacts: a Verlet neighbour list (:func:`build_pairs`) with a skin of
    ``contacts.skin`` metres, rebuilt before a force evaluation when some sphere has moved more
    than skin/2 since the last build (counters[NEIGHBOUR_BUILDS] counts the builds); skin 0
    rebuilds whenever anything moved.

    The loop works on the arrays of the structured values, taken out once (numba counts a
    reference for every array taken out of a tuple).
    """
    sp, bodies, bonds, walls, law = model
    dt, n_steps = stepping.dt, stepping.steps
    verlet = stepping.integrator == VELOCITY_VERLET
    x, v, w, r, m, free, body = sp.position, sp.velocity, sp.spin, sp.radius, sp.mass, sp.free, sp.body
    offset = sp.offset
    X, V, th, W = bodies.position, bodies.velocity, bodies.angle, bodies.spin
    bond_i, bond_j, bond_stiffness, bond_rest, bond_damping = bonds
    wall_point, wall_normal = walls.point, walls.normal
    wall_spring, partner, pair_spring = contacts.wall_spring, contacts.pair_partner, contacts.pair_spring
    pair_normal, drum_spring, drum_face = contacts.pair_normal, contacts.drum_spring, contacts.drum_face
    f, tq, FB, TB = loads.force, loads.torque, loads.body_force, loads.body_torque
    out_position, out_velocity, out_spin = records.position, records.velocity, records.spin
    n = x.shape[0]
    n_bodies = X.shape[0]
    h = 0.5 * dt if verlet else dt
    hk, hi = _kick_coefficients(free, m, h), _kick_coefficients(free, sp.inertia, h)
    HKB, HIB = _body_kicks(bodies, h)
    search = law.contacts and law.sphere_sphere and n > 1
    built_at = x.copy()
    limit2 = (0.5 * contacts.skin) ** 2
    pairs = np.zeros((0, 2), np.int64)
    if search:
        pairs = build_pairs(sp, contacts)
        counters[NEIGHBOUR_BUILDS] += 1
    n_recorded = _record_first(records, sp, stepping)
    if verlet:
        _forces(x, v, w, r, m, bond_i, bond_j, bond_stiffness, bond_rest, bond_damping, wall_point, wall_normal,
                law, pairs, wall_spring, partner, pair_spring, pair_normal, drum_spring, drum_face, 0.0, dt, f, tq, counters)
        if law.tangential and counters[HISTORY_FULL] != 0:
            return STATUS_HISTORY_FULL, 0
        if n_bodies > 0:
            _body_load_arrays(x, body, f, tq, X, FB, TB)
    to_record = stepping.record_every
    to_check = stepping.check_every
    for step in range(1, n_steps + 1):
        if verlet:
            _kick_arrays(v, w, free, f, tq, V, W, FB, TB, hk, hi, HKB, HIB)
            _drift_arrays(x, v, free, X, V, th, W, dt)
            if n_bodies > 0:
                _sync_member_arrays(x, v, w, body, offset, X, V, th, W)
        if search and _moved_beyond(x, built_at, limit2):
            pairs = build_pairs(sp, contacts)
            built_at[:] = x
            counters[NEIGHBOUR_BUILDS] += 1
        # the time of the forces: t_{n+1} after velocity Verlet's drift, t_n before symplectic Euler's kick
        t_force = (step if verlet else step - 1) * dt
        _forces(x, v, w, r, m, bond_i, bond_j, bond_stiffness, bond_rest, bond_damping, wall_point, wall_normal,
                law, pairs, wall_spring, partner, pair_spring, pair_normal, drum_spring, drum_face, t_force, dt, f, tq,
                counters)
        if law.tangential and counters[HISTORY_FULL] != 0:
            return STATUS_HISTORY_FULL, step
        if n_bodies > 0:
            _body_load_arrays(x, body, f, tq, X, FB, TB)
        _kick_arrays(v, w, free, f, tq, V, W, FB, TB, hk, hi, HKB, HIB)
        if not verlet:
            _drift_arrays(x, v, free, X, V, th, W, dt)
        if n_bodies > 0:
            _sync_member_arrays(x, v, w, body, offset, X, V, th, W)
        to_record -= 1
        to_check -= 1
        if to_record == 0 or to_check == 0 or step == n_steps:
            status, to_record, to_check, n_recorded = _record_and_check(
                model, stepping, out_position, out_velocity, out_spin, x, v, w, step, to_record, to_check,
                n_recorded)
            if status != STATUS_OK:
                return status, step
    _record_last(records, sp, stepping)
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
# rounding (the member offsets are used directly instead of (X + R offset) - X).

#: member_ptr (nr+1,), member (n,) int: CSR lists of each body's members; reach (nr,) m: the largest
#: |member offset| + radius of each body (slightly enlarged against rounding); weight (nr,2) N.
Members = namedtuple("Members", "member_ptr member reach weight")


@njit(cache=True)
def _members(spheres, bodies, law):
    """The :class:`Members` of the rigid fibers."""
    body, offset, r, m = spheres.body, spheres.offset, spheres.radius, spheres.mass
    nr = bodies.position.shape[0]
    n = body.shape[0]
    member_ptr = np.zeros(nr + 1, np.int64)
    for i in range(n):
        member_ptr[body[i] + 1] += 1
    for b in range(nr):
        member_ptr[b + 1] += member_ptr[b]
    member = np.zeros(n, np.int64)
    fill = member_ptr[:nr].copy()
    reach = np.zeros(nr)
    for i in range(n):
        b = body[i]
        member[fill[b]] = i
        fill[b] += 1
        reach[b] = max(reach[b], np.sqrt(offset[i, 0] ** 2 + offset[i, 1] ** 2) + r[i])
    weight = np.zeros((nr, 2))
    if law.gravity:
        for i in range(n):
            weight[body[i], 0] += m[i] * law.gravity_x
            weight[body[i], 1] += m[i] * law.gravity_y
    for b in range(nr):
        reach[b] = reach[b] * (1.0 + 1e-9) + 1e-300  # rounding of |R offset| against |offset|
    return Members(member_ptr, member, reach, weight)


@njit(cache=True)
def _rigid_loads(X, V, th, W, offset, radius, member_ptr, member, reach, weight, wall_point, wall_normal, stiffness,
                 damping, cutoff, body_force, body_torque, counters):
    """body_force, body_torque of every body (position X, velocity V, angle th, spin W): its weight
    plus the frictionless wall contacts of its members (the force laws of fiberdem.physics:
    normal_force with dv_c . n = v_member . normal_wall; stiffness, damping and cutoff of
    :class:`Law`); the fields of :class:`Members`, :class:`Walls` and the members' offset and
    radius as arrays (a call per step: only what it uses, see :func:`run_rigid`)."""
    wp, wn = wall_point, wall_normal
    for b in range(X.shape[0]):
        body_force[b, 0] = weight[b, 0]
        body_force[b, 1] = weight[b, 1]
        body_torque[b] = 0.0
        have_rotation = False
        c = 1.0
        s = 0.0
        for k in range(wp.shape[0]):
            d = (X[b, 0] - wp[k, 0]) * wn[k, 0] + (X[b, 1] - wp[k, 1]) * wn[k, 1]
            if d > reach[b]:
                continue
            if not have_rotation:
                c = np.cos(th[b])
                s = np.sin(th[b])
                have_rotation = True
            for e in range(member_ptr[b], member_ptr[b + 1]):
                i = member[e]
                rx = c * offset[i, 0] - s * offset[i, 1]
                ry = s * offset[i, 0] + c * offset[i, 1]
                dist = (X[b, 0] + rx - wp[k, 0]) * wn[k, 0] + (X[b, 1] + ry - wp[k, 1]) * wn[k, 1]
                overlap = radius[i] - dist
                if overlap > 0.0:
                    counters[CONTACTS_EVALUATED] += 1
                    vn = (V[b, 0] - W[b] * ry) * wn[k, 0] + (V[b, 1] + W[b] * rx) * wn[k, 1]
                    fn = _normal_force(overlap, vn, stiffness, damping, cutoff)
                    fx = fn * wn[k, 0]
                    fy = fn * wn[k, 1]
                    body_force[b, 0] += fx
                    body_force[b, 1] += fy
                    body_torque[b] += rx * fy - ry * fx


@njit(cache=True)
def _sync_member_arrays(x, v, w, body, offset, X, V, th, W):
    """The members' position, velocity and spin from their body's state (arrays: see
    :func:`_sync_members`)."""
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            c = np.cos(th[b])
            s = np.sin(th[b])
            rx = c * offset[i, 0] - s * offset[i, 1]
            ry = s * offset[i, 0] + c * offset[i, 1]
            x[i, 0] = X[b, 0] + rx
            x[i, 1] = X[b, 1] + ry
            v[i, 0] = V[b, 0] - W[b] * ry
            v[i, 1] = V[b, 1] + W[b] * rx
            w[i] = W[b]


@njit(cache=True)
def run_rigid(model, stepping, records, counters):
    """:func:`run_general` for a scene of rigid fibers and frictionless walls (see the section
    comment); same contract. The loop works on the arrays of the structured values, taken out
    once: numba counts a reference for every array taken out of a tuple, which at a few
    nanoseconds per step would cost more than the step."""
    sp, bodies, _, walls, law = model
    dt, n_steps = stepping.dt, stepping.steps
    verlet = stepping.integrator == VELOCITY_VERLET
    X, V, th, W = bodies.position, bodies.velocity, bodies.angle, bodies.spin
    x, v, w, body, offset, radius = sp.position, sp.velocity, sp.spin, sp.body, sp.offset, sp.radius
    wall_point, wall_normal = walls.point, walls.normal
    out_position, out_velocity, out_spin = records.position, records.velocity, records.spin
    n_bodies = X.shape[0]
    member_ptr, member, reach, weight = _members(sp, bodies, law)
    use_contacts, kn, cn, cutoff = law.contacts, law.stiffness, law.damping, law.cutoff
    h = 0.5 * dt if verlet else dt
    h_over_mass, h_over_inertia = _body_kicks(bodies, h)
    body_force = np.zeros((n_bodies, 2))
    body_torque = np.zeros(n_bodies)
    n_recorded = _record_first(records, sp, stepping)
    if verlet:
        if use_contacts:
            counters[FORCE_EVALUATIONS] += 1
        _rigid_loads(X, V, th, W, offset, radius, member_ptr, member, reach, weight, wall_point, wall_normal,
                     kn, cn, cutoff, body_force, body_torque, counters)
    to_record = stepping.record_every
    to_check = stepping.check_every
    for step in range(1, n_steps + 1):
        # kick V += (h / M) F, W += (h / I) T and drift X += dt V, angle += dt W, written out here
        # (a call per step would cost about as much as the step of a body in free flight)
        if verlet:
            for b in range(n_bodies):
                V[b, 0] += h_over_mass[b] * body_force[b, 0]
                V[b, 1] += h_over_mass[b] * body_force[b, 1]
                W[b] += h_over_inertia[b] * body_torque[b]
                X[b, 0] += dt * V[b, 0]
                X[b, 1] += dt * V[b, 1]
                th[b] += dt * W[b]
        if use_contacts:
            counters[FORCE_EVALUATIONS] += 1
        _rigid_loads(X, V, th, W, offset, radius, member_ptr, member, reach, weight, wall_point, wall_normal,
                     kn, cn, cutoff, body_force, body_torque, counters)
        for b in range(n_bodies):
            V[b, 0] += h_over_mass[b] * body_force[b, 0]
            V[b, 1] += h_over_mass[b] * body_force[b, 1]
            W[b] += h_over_inertia[b] * body_torque[b]
            if not verlet:
                X[b, 0] += dt * V[b, 0]
                X[b, 1] += dt * V[b, 1]
                th[b] += dt * W[b]
        to_record -= 1
        to_check -= 1
        if to_record == 0 or to_check == 0 or step == n_steps:
            _sync_member_arrays(x, v, w, body, offset, X, V, th, W)
            status, to_record, to_check, n_recorded = _record_and_check(
                model, stepping, out_position, out_velocity, out_spin, x, v, w, step, to_record, to_check,
                n_recorded)
            if status != STATUS_OK:
                return status, step
    _record_last(records, sp, stepping)
    return STATUS_OK, n_steps


# -- fast path: bond-only scenes of chains --------------------------------------------------------
# A scene without rigid fibers whose bonds all join sphere i to sphere i+1, each pair at most once,
# in increasing order (every flexible fiber: the string, the hanging chain), without contacts or
# with frictionless sphere-sphere contacts only, is stepped by run_chain. Per step two loops over
# flat structure-of-arrays copies of the state (the Chain tuple: x, y, vx, vy contiguous, so LLVM
# vectorises the loops): the bond loop fills bond_fx[s+1], bond_fy[s+1] = q d of the bond from
# sphere s to s+1 (index 0 and n stay 0, and 0 where there is no bond), and the sphere loop forms
# f_s = (load_s - bond_f[s]) + bond_f[s+1] (load: the weight plus the contact forces), exactly the
# sum the general path forms in its bond order, and kicks and drifts with per-sphere coefficients
# (kick = dt / m_s and drift = dt for a free sphere, 0 for a fixed one: v + 0 f = v, x + 0 v = x).
# Torques are zero, so the spins stay as they are (the general path adds dt * 0 / I). The (n, 2)
# arrays are written back at every record and check. Same floating-point operations as the general
# path: the results are bitwise equal (tests/test_native.py checks it; tests/test_kernels.py checks
# both against a numpy stepper).

#: The structure-of-arrays state of the chain path, every array (n,) but bond_fx, bond_fy (n+1,):
#: x, y m; vx, vy m/s; bond_fx, bond_fy N (entry s+1: force of the bond from s to s+1 on s);
#: load_x, load_y N (weight plus contact forces); fx, fy N (the last force, kept for the next kick
#: of velocity Verlet); kick s/kg (h / m, 0 for a fixed sphere); drift s (dt, 0 for a fixed sphere).
#: run_chain takes the arrays out once and its per-step loops take them as arrays: numba counts a
#: reference for every array taken out of a tuple, which per step would cost more than a short
#: chain's step.
Chain = namedtuple("Chain", "x y vx vy bond_fx bond_fy load_x load_y fx fy kick drift")


@njit(cache=True)
def _chain_state(spheres, law, h, dt):
    """The :class:`Chain` arrays of ``spheres``: kick h / m, drift dt (0 for a fixed sphere)."""
    x, v, m, free = spheres.position, spheres.velocity, spheres.mass, spheres.free
    n = x.shape[0]
    load_x = np.zeros(n)
    load_y = np.zeros(n)
    if law.gravity:
        for s in range(n):
            load_x[s] = m[s] * law.gravity_x
            load_y[s] = m[s] * law.gravity_y
    drift = np.zeros(n)
    for s in range(n):
        if free[s]:
            drift[s] = dt
    return Chain(x[:, 0].copy(), x[:, 1].copy(), v[:, 0].copy(), v[:, 1].copy(), np.zeros(n + 1),
                 np.zeros(n + 1), load_x, load_y, np.zeros(n), np.zeros(n),
                 _kick_coefficients(free, m, h), drift)


@njit(cache=True, error_model="numpy")
def _chain_bonds(x, y, vx, vy, bond_fx, bond_fy, runs, stiffness, rest, damping, damped):
    """bond_fx[s+1], bond_fy[s+1] = q (dx, dy) of every bond (s, s+1) (see :func:`_bond_q`), run by
    run (``runs``: [first sphere, first bond, n bonds] of each); the arrays of :class:`Chain` and
    :class:`Bonds`. Without dashpots (``damped`` False) the length rate is not computed:
    T = k (l - l0) + 0 * 0, the same number as k (l - l0) + 0 * rate. A single chain (one run from
    sphere 0) indexes the arrays directly (no views: cheaper for a few spheres)."""
    if runs.shape[0] == 1 and runs[0, 0] == 0 and runs[0, 1] == 0 and not damped:
        for k in range(runs[0, 2]):
            dx = x[k + 1] - x[k]
            dy = y[k + 1] - y[k]
            q = _bond_q(dx, dy, 0.0, 0.0, rest[k], stiffness[k], 0.0)
            bond_fx[k + 1] = q * dx
            bond_fy[k + 1] = q * dy
        return
    for a in range(runs.shape[0]):
        s0 = runs[a, 0]
        k0 = runs[a, 1]
        nk = runs[a, 2]
        xa = x[s0:s0 + nk + 1]
        ya = y[s0:s0 + nk + 1]
        fxa = bond_fx[s0 + 1:s0 + nk + 1]
        fya = bond_fy[s0 + 1:s0 + nk + 1]
        stiffness_a = stiffness[k0:k0 + nk]
        rest_a = rest[k0:k0 + nk]
        if damped:
            vxa = vx[s0:s0 + nk + 1]
            vya = vy[s0:s0 + nk + 1]
            damping_a = damping[k0:k0 + nk]
            for k in range(nk):
                dx = xa[k + 1] - xa[k]
                dy = ya[k + 1] - ya[k]
                q = _bond_q(dx, dy, vxa[k + 1] - vxa[k], vya[k + 1] - vya[k], rest_a[k], stiffness_a[k],
                            damping_a[k])
                fxa[k] = q * dx
                fya[k] = q * dy
        else:
            for k in range(nk):
                dx = xa[k + 1] - xa[k]
                dy = ya[k + 1] - ya[k]
                q = _bond_q(dx, dy, 0.0, 0.0, rest_a[k], stiffness_a[k], 0.0)
                fxa[k] = q * dx
                fya[k] = q * dy


#: Modes of the sphere loop of the chain path.
KICK_DRIFT = 0  # symplectic Euler: v += kick f, x += drift v
LAST_KICK = 1  # velocity Verlet, the last half kick of a step: v += kick f, f kept in fx, fy
LAST_KICK_NEXT_KICK_DRIFT = 2  # velocity Verlet, LAST_KICK fused with the first half kick and the
#                                drift of the next step: v += kick f; v += kick f; x += drift v


@njit(cache=True, error_model="numpy")
def _chain_spheres(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y, mode):
    """The sphere loop on the arrays of :class:`Chain` (keep_x, keep_y: its fx, fy):
    f_s = (load_s - bond_f[s]) + bond_f[s+1], then by ``mode`` (:data:`KICK_DRIFT`,
    :data:`LAST_KICK`, :data:`LAST_KICK_NEXT_KICK_DRIFT`)."""
    n = x.shape[0]
    if mode == KICK_DRIFT:
        for s in range(n):
            fx = (load_x[s] - bond_fx[s]) + bond_fx[s + 1]
            fy = (load_y[s] - bond_fy[s]) + bond_fy[s + 1]
            vx[s] += kick[s] * fx
            vy[s] += kick[s] * fy
            x[s] += drift[s] * vx[s]
            y[s] += drift[s] * vy[s]
    elif mode == LAST_KICK:
        for s in range(n):
            fx = (load_x[s] - bond_fx[s]) + bond_fx[s + 1]
            fy = (load_y[s] - bond_fy[s]) + bond_fy[s + 1]
            keep_x[s] = fx
            keep_y[s] = fy
            vx[s] += kick[s] * fx
            vy[s] += kick[s] * fy
    else:
        for s in range(n):
            fx = (load_x[s] - bond_fx[s]) + bond_fx[s + 1]
            fy = (load_y[s] - bond_fy[s]) + bond_fy[s + 1]
            keep_x[s] = fx
            keep_y[s] = fy
            vx[s] += kick[s] * fx
            vy[s] += kick[s] * fy
            vx[s] += kick[s] * fx
            vy[s] += kick[s] * fy
            x[s] += drift[s] * vx[s]
            y[s] += drift[s] * vy[s]


#: From this many spheres on, a single undamped chain is stepped block by block
#: (:func:`_blocked_chain_step`), CHAIN_BLOCK spheres at a time.
LARGE_CHAIN = 30000
CHAIN_BLOCK = 1024


@njit(cache=True, error_model="numpy")
def _blocked_chain_step(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y, stiffness,
                        rest, mode):
    """:func:`_chain_bonds` then :func:`_chain_spheres` (``mode`` as there) for a single undamped
    chain, block by block so that a block's arrays stay in cache between its bond loop and its
    sphere loop (fewer memory passes at large N). The same operations in the same order per
    sphere: the last bond of a block reads the first sphere of the next block before that block
    moves it, and the first sphere of a block uses the force of the previous block's last bond."""
    n = x.shape[0]
    for a in range(0, n, CHAIN_BLOCK):
        b = min(a + CHAIN_BLOCK, n)
        n_bonds = min(b, n - 1) - a
        # views indexed from 0 (with range(a, b) numba keeps a negative-index check per access,
        # which stops LLVM from vectorising)
        xa = x[a:b + 1]
        ya = y[a:b + 1]
        stiffness_a = stiffness[a:a + n_bonds]
        rest_a = rest[a:a + n_bonds]
        fxa = bond_fx[a:b + 1]
        fya = bond_fy[a:b + 1]
        for k in range(n_bonds):
            dx = xa[k + 1] - xa[k]
            dy = ya[k + 1] - ya[k]
            q = _bond_q(dx, dy, 0.0, 0.0, rest_a[k], stiffness_a[k], 0.0)
            fxa[k + 1] = q * dx
            fya[k + 1] = q * dy
        _chain_spheres(xa[:b - a], ya[:b - a], vx[a:b], vy[a:b], fxa, fya, load_x[a:b], load_y[a:b], kick[a:b],
                       drift[a:b], keep_x[a:b], keep_y[a:b], mode)


#: Below this many spheres a single chain is stepped by the fused scalar loop of
#: :func:`_small_chain_step` (setting up vectorised loops costs more than they save).
SMALL_CHAIN = 32


@njit(cache=True, error_model="numpy")
def _small_chain_step(x, y, vx, vy, load_x, load_y, kick, drift, keep_x, keep_y, stiffness, rest, damping, mode):
    """One step of a single chain (bond s joins sphere s to s + 1, s < n - 1) in one scalar loop:
    iteration s computes bond s (it reads spheres s and s + 1, neither moved yet in this loop) and
    then finishes sphere s with the force of bond s - 1 carried from the previous iteration.
    The same operations as :func:`_chain_bonds` then :func:`_chain_spheres` (``mode`` as there)."""
    n = x.shape[0]
    prev_fx = 0.0  # force of bond s - 1 on sphere s - 1
    prev_fy = 0.0
    for s in range(n):
        bond_fx = 0.0  # force of bond s on sphere s
        bond_fy = 0.0
        if s < n - 1:
            dx = x[s + 1] - x[s]
            dy = y[s + 1] - y[s]
            q = _bond_q(dx, dy, vx[s + 1] - vx[s], vy[s + 1] - vy[s], rest[s], stiffness[s], damping[s])
            bond_fx = q * dx
            bond_fy = q * dy
        fx = (load_x[s] - prev_fx) + bond_fx
        fy = (load_y[s] - prev_fy) + bond_fy
        prev_fx = bond_fx
        prev_fy = bond_fy
        vx[s] += kick[s] * fx
        vy[s] += kick[s] * fy
        if mode != KICK_DRIFT:
            keep_x[s] = fx
            keep_y[s] = fy
        if mode == LAST_KICK_NEXT_KICK_DRIFT:
            vx[s] += kick[s] * fx
            vy[s] += kick[s] * fy
        if mode != LAST_KICK:
            x[s] += drift[s] * vx[s]
            y[s] += drift[s] * vy[s]


@njit(cache=True, error_model="numpy")
def _chain_kick_drift(x, y, vx, vy, keep_x, keep_y, kick, drift):
    """v += kick f (the kept force), x += drift v."""
    for s in range(x.shape[0]):
        vx[s] += kick[s] * keep_x[s]
        vy[s] += kick[s] * keep_y[s]
        x[s] += drift[s] * vx[s]
        y[s] += drift[s] * vy[s]


@njit(cache=True)
def _to_aos(position, velocity, x, y, vx, vy):
    """The (n, 2) position and velocity from the chain arrays."""
    for s in range(x.shape[0]):
        position[s, 0] = x[s]
        position[s, 1] = y[s]
        velocity[s, 0] = vx[s]
        velocity[s, 1] = vy[s]


@njit(cache=True)
def _chain_contacts(x, y, vx, vy, spin, radius, pairs, stiffness, damping, cutoff, load_x, load_y, weight_x,
                    weight_y, touched, counters):
    """Frictionless sphere-sphere contacts of a chain scene, from the neighbour list ``pairs``:
    load = weight plus the contact forces (Eq. 2 by :func:`fiberdem.physics.normal_force`, the
    contact-point velocities as in :func:`_contact_pair`). Contact forces thus enter the sum of a
    sphere before its bonds (the general path adds them after: the same to rounding). The loads are
    reset to the weights first when ``touched`` (some contact at the previous call). Returns whether
    some pair touches (stiffness, damping, cutoff: those of :class:`Law`; a call per step takes only
    what it uses)."""
    counters[FORCE_EVALUATIONS] += 1
    if touched:
        load_x[:] = weight_x
        load_y[:] = weight_y
    w, r = spin, radius
    hit = False
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = x[j] - x[i]
        dy = y[j] - y[i]
        d2 = dx * dx + dy * dy
        rs = r[i] + r[j]
        if d2 >= rs * rs:
            continue
        counters[CONTACTS_EVALUATED] += 1
        hit = True
        dist = np.sqrt(d2)
        nx = dx / dist
        ny = dy / dist
        dvx = (vx[j] + w[j] * r[j] * ny) - (vx[i] - w[i] * r[i] * ny)
        dvy = (vy[j] - w[j] * r[j] * nx) - (vy[i] + w[i] * r[i] * nx)
        fn = _normal_force(rs - dist, dvx * nx + dvy * ny, stiffness, damping, cutoff)
        load_x[i] -= fn * nx
        load_y[i] -= fn * ny
        load_x[j] += fn * nx
        load_y[j] += fn * ny
    return hit


@njit(cache=True)
def _moved_beyond_soa(x, y, built_x, built_y, limit2):
    """Whether some sphere has moved more than sqrt(limit2) since (built_x, built_y)."""
    for i in range(x.shape[0]):
        dx = x[i] - built_x[i]
        dy = y[i] - built_y[i]
        if dx * dx + dy * dy > limit2:
            return True
    return False


@njit(cache=True)
def run_chain(model, runs, contacts, stepping, records, counters):
    """:func:`run_general` for a scene of chains (see the section comment); same contract.
    ``runs`` (n_runs, 3) int: [first sphere, first bond, n bonds] of each maximal run of
    consecutive chain bonds. With contacts (law.contacts; frictionless, between spheres only, no
    walls) the neighbour list of the general path (:func:`build_pairs`, ``contacts.skin``, rebuilt
    when a sphere moved more than skin/2; counters[NEIGHBOUR_BUILDS] counts the builds) and
    :func:`_chain_contacts`."""
    sp, _, bonds, _, law = model
    dt, n_steps = stepping.dt, stepping.steps
    verlet = stepping.integrator == VELOCITY_VERLET
    position, velocity, spin, radius = sp.position, sp.velocity, sp.spin, sp.radius
    stiffness, rest, damping = bonds.stiffness, bonds.rest_length, bonds.damping
    out_position, out_velocity, out_spin = records.position, records.velocity, records.spin
    n = position.shape[0]
    x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, keep_x, keep_y, kick, drift = _chain_state(
        sp, law, 0.5 * dt if verlet else dt, dt)
    damped = False
    for k in range(damping.shape[0]):
        if damping[k] != 0.0:
            damped = True
    search = law.contacts
    kn, cn, cutoff = law.stiffness, law.damping, law.cutoff
    weight_x = load_x.copy()
    weight_y = load_y.copy()
    built_x = x.copy()
    built_y = y.copy()
    limit2 = (0.5 * contacts.skin) ** 2
    pairs = np.zeros((0, 2), np.int64)
    touched = False
    if search:
        pairs = build_pairs(sp, contacts)
        counters[NEIGHBOUR_BUILDS] += 1
    n_recorded = _record_first(records, sp, stepping)
    if verlet:
        # F_0 (kept in fx, fy), then the first half kick and drift
        if search:
            touched = _chain_contacts(x, y, vx, vy, spin, radius, pairs, kn, cn, cutoff, load_x, load_y, weight_x,
                                      weight_y, touched, counters)
        _chain_bonds(x, y, vx, vy, bond_fx, bond_fy, runs, stiffness, rest, damping, damped)
        _chain_spheres(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, np.zeros(n), drift, keep_x, keep_y,
                       LAST_KICK)
        if n_steps > 0:
            _chain_kick_drift(x, y, vx, vy, keep_x, keep_y, kick, drift)
    single = runs.shape[0] == 1 and runs[0, 0] == 0 and runs[0, 2] == n - 1
    small = single and n < SMALL_CHAIN
    large = single and n >= LARGE_CHAIN and not damped
    # countdowns instead of step % k (an integer division per step)
    to_record = stepping.record_every
    to_check = stepping.check_every
    for step in range(1, n_steps + 1):
        to_record -= 1
        to_check -= 1
        due = to_record == 0 or to_check == 0 or step == n_steps
        if search:
            if _moved_beyond_soa(x, y, built_x, built_y, limit2):
                _to_aos(position, velocity, x, y, vx, vy)
                pairs = build_pairs(sp, contacts)
                built_x[:] = x
                built_y[:] = y
                counters[NEIGHBOUR_BUILDS] += 1
            touched = _chain_contacts(x, y, vx, vy, spin, radius, pairs, kn, cn, cutoff, load_x, load_y, weight_x,
                                      weight_y, touched, counters)
        # symplectic Euler: kick and drift; velocity Verlet: the last half kick, fused with the
        # first half kick and the drift of the next step unless the state is due (each call with
        # its mode as a literal: numba compiles one loop per mode)
        if small:
            if not verlet:
                _small_chain_step(x, y, vx, vy, load_x, load_y, kick, drift, keep_x, keep_y, stiffness, rest,
                                  damping, KICK_DRIFT)
            elif due:
                _small_chain_step(x, y, vx, vy, load_x, load_y, kick, drift, keep_x, keep_y, stiffness, rest,
                                  damping, LAST_KICK)
            else:
                _small_chain_step(x, y, vx, vy, load_x, load_y, kick, drift, keep_x, keep_y, stiffness, rest,
                                  damping, LAST_KICK_NEXT_KICK_DRIFT)
        elif large:
            if not verlet:
                _blocked_chain_step(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                                    stiffness, rest, KICK_DRIFT)
            elif due:
                _blocked_chain_step(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                                    stiffness, rest, LAST_KICK)
            else:
                _blocked_chain_step(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                                    stiffness, rest, LAST_KICK_NEXT_KICK_DRIFT)
        else:
            _chain_bonds(x, y, vx, vy, bond_fx, bond_fy, runs, stiffness, rest, damping, damped)
            if not verlet:
                _chain_spheres(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                               KICK_DRIFT)
            elif due:
                _chain_spheres(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                               LAST_KICK)
            else:
                _chain_spheres(x, y, vx, vy, bond_fx, bond_fy, load_x, load_y, kick, drift, keep_x, keep_y,
                               LAST_KICK_NEXT_KICK_DRIFT)
        if due:
            _to_aos(position, velocity, x, y, vx, vy)
            status, to_record, to_check, n_recorded = _record_and_check(
                model, stepping, out_position, out_velocity, out_spin, position, velocity, spin, step, to_record,
                to_check, n_recorded)
            if status != STATUS_OK:
                return status, step
            if verlet and step < n_steps:
                _chain_kick_drift(x, y, vx, vy, keep_x, keep_y, kick, drift)
    _record_last(records, sp, stepping)
    return STATUS_OK, n_steps


# -- bending: the angle formulation --------------------------------------------------------------
# A scene with bending springs (Scene.bending), point loads or drag is stepped by run_bending: the
# general path's forces (compute_forces: gravity, bonds, contacts) plus the three-body springs of
# the angle formulation (fiberdem.physics.angle_forces, compiled unchanged), the point loads and
# the drag, the same kicks and drifts, and an energy check that counts the bending energy and the
# loads' potential. Scenes without bending never enter it, so their paths and
# bits are those above.

#: i, j, k (na,) int (j the middle sphere); stiffness k_b (na,) N m; rest_angle theta0 (na,) rad.
AngleSprings = namedtuple("AngleSprings", "i j k stiffness rest_angle")
#: i, j (nm,) int; bending k_r (nm,) N m; shear k_s (nm,) N/m; length l0 (nm,) m; rest_direction
#: psi0 (nm,) rad (fiberdem.scene.Beams).
BeamBonds = namedtuple("BeamBonds", "i j bending shear length rest_direction")
#: angles: the AngleSprings of the scene; beams: its BeamBonds; angle (n,) rad: the spheres'
#: orientations (state, advanced with the spin where ``turns``); turns (n,) bool: the spheres whose
#: rotation is integrated (free or pinned); pinned (np,) int: the fixed spheres that turn;
#: load_sphere (nl,) int, load_force (nl, 2) N: constant forces on spheres; drag gamma 1/s: a force
#: -gamma m v and a torque -gamma I w on every sphere; angle_records (n_rec, n) rad: the
#: orientations at the records (filled as Records are).
BendingModel = namedtuple("BendingModel", "angles beams angle turns pinned load_sphere load_force drag "
                          "angle_records")

_turning_angle = njit(cache=True)(physics.turning_angle)
_angle_forces = njit(cache=True)(physics.angle_forces)
_beam_forces = njit(cache=True)(physics.beam_forces)
_beam_energy = njit(cache=True)(physics.beam_energy)


@njit(cache=True)
def _add_angle_forces(x, ai, aj, ak, stiffness, rest_angle, f):
    """Add the forces of every angle spring (:func:`fiberdem.physics.angle_forces`) to f (n,2) N."""
    for q in range(ai.shape[0]):
        i = ai[q]
        j = aj[q]
        k = ak[q]
        fix, fiy, fkx, fky = _angle_forces(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[k, 0] - x[j, 0],
                                           x[k, 1] - x[j, 1], stiffness[q], rest_angle[q])
        f[i, 0] += fix
        f[i, 1] += fiy
        f[k, 0] += fkx
        f[k, 1] += fky
        f[j, 0] -= fix + fkx
        f[j, 1] -= fiy + fky


@njit(cache=True)
def _add_beam_forces(x, phi, bi, bj, bending, shear, length, rest_direction, f, tq):
    """Add the forces and torques of every beam bond (:func:`fiberdem.physics.beam_forces`) to f
    (n,2) N and tq (n,) N m."""
    for q in range(bi.shape[0]):
        i = bi[q]
        j = bj[q]
        fx, fy, ti, tj = _beam_forces(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], phi[i], phi[j], bending[q], shear[q],
                                      length[q], rest_direction[q])
        f[j, 0] += fx
        f[j, 1] += fy
        f[i, 0] -= fx
        f[i, 1] -= fy
        tq[i] += ti
        tq[j] += tj


@njit(cache=True)
def bending_energy(x, bending):
    """Energy (J) of the bending springs at positions x (n,2) and the orientations bending.angle:
    sum 1/2 k_b (theta - theta0)^2 over the angle springs, the beam bonds' energy
    (:func:`fiberdem.physics.beam_energy`), and the point loads' potential, -sum F . x."""
    angles = bending.angles
    beams = bending.beams
    phi = bending.angle
    e = 0.0
    for q in range(bending.load_sphere.shape[0]):
        i = bending.load_sphere[q]
        e -= bending.load_force[q, 0] * x[i, 0] + bending.load_force[q, 1] * x[i, 1]
    for q in range(angles.i.shape[0]):
        i = angles.i[q]
        j = angles.j[q]
        k = angles.k[q]
        d = _turning_angle(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[k, 0] - x[j, 0],
                           x[k, 1] - x[j, 1]) - angles.rest_angle[q]
        e += 0.5 * angles.stiffness[q] * d * d
    for q in range(beams.i.shape[0]):
        i = beams.i[q]
        j = beams.j[q]
        e += _beam_energy(x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], phi[i], phi[j], beams.bending[q], beams.shear[q],
                          beams.length[q], beams.rest_direction[q])
    return e


@njit(cache=True)
def _bending_extra_forces(x, v, w, m, inertia, phi, ai, aj, ak, a_stiffness, a_rest, bi, bj, b_bending, b_shear,
                          b_length, b_rest, load_sphere, load_force, drag, f, tq):
    """Add the bending springs, the point loads and the drag to f (n,2) N and tq (n,) N m (after
    :func:`_forces`)."""
    _add_angle_forces(x, ai, aj, ak, a_stiffness, a_rest, f)
    _add_beam_forces(x, phi, bi, bj, b_bending, b_shear, b_length, b_rest, f, tq)
    for q in range(load_sphere.shape[0]):
        i = load_sphere[q]
        f[i, 0] += load_force[q, 0]
        f[i, 1] += load_force[q, 1]
    if drag > 0.0:
        for i in range(f.shape[0]):
            f[i, 0] -= drag * m[i] * v[i, 0]
            f[i, 1] -= drag * m[i] * v[i, 1]
            tq[i] -= drag * inertia[i] * w[i]


@njit(cache=True)
def _turn(w, tq, phi, turns, pinned, hi_pinned, h_kick, h_drift, kick, drift):
    """The rotation the general kicks and drifts leave out: the spin kick of the pinned spheres
    (w += (h / I) tq; ``hi_pinned`` their h / I) when ``kick``, and the orientation drift
    phi += h w of every sphere that turns when ``drift``."""
    if kick:
        for q in range(pinned.shape[0]):
            i = pinned[q]
            w[i] += hi_pinned[q] * tq[i]
    if drift:
        for i in range(phi.shape[0]):
            if turns[i]:
                phi[i] += h_drift * w[i]


@njit(cache=True)
def _check_bending_state(model, bending, stepping):
    """:func:`_check_state` with the bending energy counted (and the orientations finite)."""
    x = model.spheres.position
    v = model.spheres.velocity
    w = model.spheres.spin
    phi = bending.angle
    for i in range(x.shape[0]):
        if not (np.isfinite(x[i, 0]) and np.isfinite(x[i, 1]) and np.isfinite(v[i, 0])
                and np.isfinite(v[i, 1]) and np.isfinite(w[i]) and np.isfinite(phi[i])):
            return STATUS_NONFINITE
    e = energy(model) + bending_energy(x, bending)
    if not np.isfinite(e):
        return STATUS_NONFINITE
    if e - stepping.energy_start > stepping.energy_growth * stepping.energy_scale:
        return STATUS_ENERGY
    return STATUS_OK


@njit(cache=True)
def run_bending(model, bending, contacts, loads, stepping, records, counters):
    """:func:`run_general` for a scene with bending springs, point loads or drag (``bending``: a
    :class:`BendingModel`); same contract, integrators and neighbour list; the forces are
    :func:`_forces` plus :func:`_bending_extra_forces`, the rotation of pinned spheres is kicked
    and every turning sphere's orientation drifts with its spin (beam bonds read it), and the
    energy check counts the bending energy. The arrays are taken out of the structured values
    once, as in :func:`run_general`."""
    sp, bodies, bonds, walls, law = model
    dt, n_steps = stepping.dt, stepping.steps
    verlet = stepping.integrator == VELOCITY_VERLET
    x, v, w, r, m, free, body = sp.position, sp.velocity, sp.spin, sp.radius, sp.mass, sp.free, sp.body
    inertia, offset = sp.inertia, sp.offset
    X, V, th, W = bodies.position, bodies.velocity, bodies.angle, bodies.spin
    bond_i, bond_j, bond_stiffness, bond_rest, bond_damping = bonds
    wall_point, wall_normal = walls.point, walls.normal
    wall_spring, partner, pair_spring = contacts.wall_spring, contacts.pair_partner, contacts.pair_spring
    pair_normal, drum_spring, drum_face = contacts.pair_normal, contacts.drum_spring, contacts.drum_face
    f, tq, FB, TB = loads.force, loads.torque, loads.body_force, loads.body_torque
    ai, aj, ak, a_stiffness, a_rest = bending.angles
    bi, bj, b_bending, b_shear, b_length, b_rest = bending.beams
    phi, turns, pinned = bending.angle, bending.turns, bending.pinned
    load_sphere, load_force, drag = bending.load_sphere, bending.load_force, bending.drag
    rotating = bi.shape[0] > 0
    n = x.shape[0]
    n_bodies = X.shape[0]
    h = 0.5 * dt if verlet else dt
    hk, hi = _kick_coefficients(free, m, h), _kick_coefficients(free, inertia, h)
    hi_pinned = np.zeros(pinned.shape[0])
    for q in range(pinned.shape[0]):
        hi_pinned[q] = h / inertia[pinned[q]]
    HKB, HIB = _body_kicks(bodies, h)
    search = law.contacts and law.sphere_sphere and n > 1
    built_at = x.copy()
    limit2 = (0.5 * contacts.skin) ** 2
    pairs = np.zeros((0, 2), np.int64)
    if search:
        pairs = build_pairs(sp, contacts)
        counters[NEIGHBOUR_BUILDS] += 1
    n_recorded = _record_first(records, sp, stepping)
    angle_records = bending.angle_records
    if n_recorded > 0:
        angle_records[0] = phi
    if verlet:
        _forces(x, v, w, r, m, bond_i, bond_j, bond_stiffness, bond_rest, bond_damping, wall_point, wall_normal,
                law, pairs, wall_spring, partner, pair_spring, pair_normal, drum_spring, drum_face, 0.0, dt, f, tq, counters)
        if law.tangential and counters[HISTORY_FULL] != 0:
            return STATUS_HISTORY_FULL, 0
        _bending_extra_forces(x, v, w, m, inertia, phi, ai, aj, ak, a_stiffness, a_rest, bi, bj, b_bending, b_shear,
                              b_length, b_rest, load_sphere, load_force, drag, f, tq)
        if n_bodies > 0:
            _body_load_arrays(x, body, f, tq, X, FB, TB)
    to_record = stepping.record_every
    to_check = stepping.check_every
    for step in range(1, n_steps + 1):
        if verlet:
            _kick_arrays(v, w, free, f, tq, V, W, FB, TB, hk, hi, HKB, HIB)
            _drift_arrays(x, v, free, X, V, th, W, dt)
            if rotating:
                _turn(w, tq, phi, turns, pinned, hi_pinned, h, dt, True, True)
            if n_bodies > 0:
                _sync_member_arrays(x, v, w, body, offset, X, V, th, W)
        if search and _moved_beyond(x, built_at, limit2):
            pairs = build_pairs(sp, contacts)
            built_at[:] = x
            counters[NEIGHBOUR_BUILDS] += 1
        # the time of the forces: t_{n+1} after velocity Verlet's drift, t_n before symplectic Euler's kick
        t_force = (step if verlet else step - 1) * dt
        _forces(x, v, w, r, m, bond_i, bond_j, bond_stiffness, bond_rest, bond_damping, wall_point, wall_normal,
                law, pairs, wall_spring, partner, pair_spring, pair_normal, drum_spring, drum_face, t_force, dt, f, tq,
                counters)
        if law.tangential and counters[HISTORY_FULL] != 0:
            return STATUS_HISTORY_FULL, step
        _bending_extra_forces(x, v, w, m, inertia, phi, ai, aj, ak, a_stiffness, a_rest, bi, bj, b_bending, b_shear,
                              b_length, b_rest, load_sphere, load_force, drag, f, tq)
        if n_bodies > 0:
            _body_load_arrays(x, body, f, tq, X, FB, TB)
        _kick_arrays(v, w, free, f, tq, V, W, FB, TB, hk, hi, HKB, HIB)
        if not verlet:
            _drift_arrays(x, v, free, X, V, th, W, dt)
        if rotating:
            _turn(w, tq, phi, turns, pinned, hi_pinned, h, dt, True, not verlet)
        if n_bodies > 0:
            _sync_member_arrays(x, v, w, body, offset, X, V, th, W)
        to_record -= 1
        to_check -= 1
        if to_record == 0 or to_check == 0 or step == n_steps:
            if to_record == 0:
                to_record = stepping.record_every
                _store(records, n_recorded, sp)
                angle_records[n_recorded] = phi
                n_recorded += 1
            if to_check == 0 or step == n_steps:
                to_check = stepping.check_every
                status = _check_bending_state(model, bending, stepping)
                if status != STATUS_OK:
                    return status, step
    _record_last(records, sp, stepping)
    if stepping.record_every == 0:
        angle_records[0] = phi
    return STATUS_OK, n_steps


# Every kernel above caches its compiled code in the folder of ._numba_cache (per user, one per
# version of these sources), not next to the sources.
_numba_cache.relocate([f for f in list(globals().values()) if isinstance(f, Dispatcher)])
