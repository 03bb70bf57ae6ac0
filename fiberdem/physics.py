"""Force laws (Eq. 2-8) and parameter rules (Eq. 6, 7, 18) as small pure functions.

The compiled kernels of the native engine (:mod:`fiberdem.engines._kernels`) are lifted versions of
the force laws here and are tested against them. All quantities SI; 2D (the out-of-plane axis z).

Sign conventions. For a contact between sphere i and body j, ``n`` is the unit vector from the
centre of i towards j (Eq. 4) and ``overlap`` alpha = r_i + r_j - |x_j - x_i| (Eq. 3), positive in
contact. The relative velocity at the contact point is (Eq. 5, with the sign corrected in NOTES.md)

    dv_c = (v_j + w_j x (-r_j n)) - (v_i + w_i x (r_i n)),

so ``dv_c . n < 0`` while the bodies approach.
"""

from __future__ import annotations

import math

from .analytic import effective_mass  # noqa: F401  (re-exported: the damping mass of a rigid body)
from .errors import ParameterError


# -- force laws ---------------------------------------------------------------------------------
def normal_force(overlap: float, normal_velocity: float, stiffness: float, damping: float,
                 cutoff: bool = False) -> float:
    """Damped linear spring, Eq. 2: the repulsive normal force magnitude on i (N).

    ``F_n,ji = [-k_n alpha + v_n (dv_c . n)] n``, i.e. a repulsion ``f = k_n alpha - v_n (dv_c . n)``
    along -n. ``overlap`` alpha (m), ``normal_velocity`` = dv_c . n (m/s), ``stiffness`` k_n (N/m),
    ``damping`` v_n (N s/m). Returns 0 out of contact (alpha <= 0).

    End of a contact: with ``cutoff=False`` (the "tail", Eq. 2 as written) the force acts while
    alpha > 0 and may be tensile (attractive) near the end, when the dashpot pulls; this is the
    convention under which Eq. 6 gives the restitution exactly. With ``cutoff=True`` the force is
    clipped at 0 (YADE's viscoelastic law, LIGGGHTS ``limitForce on``): the contact then releases
    earlier and the restitution comes out slightly higher.
    """
    if overlap <= 0.0:
        return 0.0
    f = stiffness * overlap - damping * normal_velocity
    if cutoff and f < 0.0:
        return 0.0
    return f


def friction_limit(normal: float, friction: float, compressive: bool = False) -> float:
    """The Coulomb limit of the tangential force (N) for the normal force ``normal`` F_n (N, repulsive
    positive) and the coefficient ``friction`` mu_s: mu_s |F_n|, Eq. 8 as written (``absolute``, also
    LIGGGHTS' and LAMMPS' law), or with ``compressive`` mu_s max(F_n, 0) (YADE's law): a tensile
    normal force, which the dashpot of the ``tail`` convention produces at the end of a contact,
    does not press the surfaces together and then carries no friction. Under ``cutoff`` F_n >= 0
    and the two are the same."""
    if compressive:
        return friction * max(normal, 0.0)
    return friction * abs(normal)


def tangential_force(history: float, tangential_velocity: float, dt: float, normal: float,
                     stiffness: float, friction: float, compressive: bool = False) -> tuple[float, float]:
    """Tangential spring with Coulomb slip and contact history, Eq. 8 (2D: one tangential axis).

    The spring extension ``history`` xi (m) integrates the tangential relative velocity at the
    contact point since the contact began (t_0 of Eq. 8): xi <- xi + (dv_c . s) dt. The force on i
    is k_s xi along s (it drags i along with j); when |k_s xi| >= mu_s |F_n| the element slides and
    the extension is reset so that the force equals the sliding friction mu_s |F_n| (Eq. 8, second
    line). ``tangential_velocity`` (m/s), ``dt`` (s), ``normal`` F_n (N, repulsive positive),
    ``stiffness`` k_s (N/m), ``friction`` mu_s; ``compressive``: the limit mu_s max(F_n, 0) instead
    of mu_s |F_n| (:func:`friction_limit`). No tangential dashpot (Eq. 8 has none). Returns
    ``(force, new_history)``.
    """
    xi = history + tangential_velocity * dt
    f = stiffness * xi
    limit = friction * max(normal, 0.0) if compressive else friction * abs(normal)
    if abs(f) >= limit:
        f = math.copysign(limit, f) if f != 0.0 else 0.0
        xi = f / stiffness if stiffness > 0 else 0.0
    return f, xi


# -- conventions of the tangential contact ------------------------------------------------------------
#: Where a sphere's contact point lies for the tangential contact (:class:`fiberdem.scene.ContactLaw`
#: ``lever_arm``): the lever arm of sphere i is r_i - c alpha (alpha the overlap), with one c for the
#: contact-point velocity (Eq. 5) and one for the torque of the tangential force, each between two
#: spheres, at a wall and at the drum's wall: ``(c_pair_velocity, c_pair_torque, c_wall_velocity,
#: c_wall_torque, c_drum_velocity, c_drum_torque)``.
#:
#: - ``radius``: r for both, everywhere (Eq. 5 as written; the paper's law);
#: - ``radius-velocity``: the velocity at r, the torque at r - alpha/2 between spheres and at r at a
#:   wall and at the drum (LAMMPS ``pair granular``, ``fix wall/gran`` and ``fix wall/gran/region``,
#:   ``GranularModel::calculate_forces``);
#: - ``half-overlap``: r - alpha/2 for both, everywhere (LIGGGHTS 3.8 ``surface_model_default.h``:
#:   ``cri = radi - 0.5 deltan`` for pairs, primitive walls and mesh walls);
#: - ``contact-point``: the distance to the contact point for both: r - alpha/2 between spheres (the
#:   middle of the overlap), r - alpha at a wall (the point on the wall's plane, YADE's ``Wall``) and
#:   r - alpha/2 at the drum (YADE's facets put the contact point in the middle of the overlap)
#:   (YADE ``Law2_ScGeom_ViscElPhys_Basic``: ``c1x = contactPoint - pos``).
LEVER_ARMS = {
    "radius": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "radius-velocity": (0.0, 0.5, 0.0, 0.0, 0.0, 0.0),
    "half-overlap": (0.5, 0.5, 0.5, 0.5, 0.5, 0.5),
    "contact-point": (0.5, 0.5, 1.0, 1.0, 0.5, 0.5),
}

#: How the tangential history of a contact follows its normal when the normal turns by dtheta between
#: two steps (:class:`fiberdem.scene.ContactLaw` ``history``; the codes of :func:`turn_history`):
#:
#: - ``rotate`` (0): the history turns with the normal and keeps its length (Eq. 8 in 2D, where the
#:   history is one number along the tangent; LAMMPS ``linear_history``'s rotate-and-rescale);
#: - ``project`` (1): projected on the new tangent, so it shrinks by cos dtheta (LIGGGHTS
#:   ``tangential_model_history.h``, classic LAMMPS ``gran/hooke/history``);
#: - ``first-order`` (2): YADE's first-order rotation ``F -= F x (n_old x n_new)``
#:   (``ScGeom::rotate``), whose tangential part grows by cos dtheta + sin^2 dtheta.
HISTORY_TURNS = {"rotate": 0, "project": 1, "first-order": 2}


def lever_arm(radius: float, overlap: float, coefficient: float) -> float:
    """The lever arm r - c alpha (m) of a sphere of ``radius`` r (m) at a contact of ``overlap`` alpha
    (m) under the coefficient c of :data:`LEVER_ARMS`; c = 0 gives r exactly."""
    return radius - coefficient * overlap


def turn_history(history: float, cos_turn: float, sin_turn: float, rule: int) -> float:
    """The tangential history (m) of a contact whose normal turned from n_old to n_new since the
    last step, before this step's increment: ``cos_turn`` = n_old . n_new, ``sin_turn`` =
    (n_old x n_new) . z; ``rule`` a code of :data:`HISTORY_TURNS`. In 2D the history is the
    extension xi along the tangent s = z x n. ``rotate``: xi; ``project``: xi cos (the vector xi s_old
    projected on s_new); ``first-order``: xi (cos + sin^2), the tangential part of
    xi s_old - xi s_old x (sin z) (its normal part, xi sin (1 - cos), is third order in the turn)."""
    if rule == 1:
        return history * cos_turn
    if rule == 2:
        return history * (cos_turn + sin_turn * sin_turn)
    return history


def bond_force(length: float, rest_length: float, length_rate: float, stiffness: float,
               damping: float) -> float:
    """Linear spring (and optional dashpot) between two fiber particles (Sec. 2.3.2): the tension
    T = k (l - l0) + c dl/dt (N), positive when stretched; it pulls i towards j. No compression cut:
    a bond resists compression as well. ``length`` l, ``rest_length`` l0 (m), ``length_rate`` (m/s),
    ``stiffness`` k (N/m), ``damping`` c (N s/m)."""
    return stiffness * (length - rest_length) + damping * length_rate


# -- parameter rules ----------------------------------------------------------------------------
def _check_restitution(restitution):
    if not (isinstance(restitution, (int, float)) and 0.0 < restitution <= 1.0):
        raise ParameterError("restitution", restitution, "0 < restitution <= 1")


def beta(restitution: float) -> float:
    """beta = pi / ln(e) of Eq. 6 (negative for e < 1; -inf for e = 1)."""
    _check_restitution(restitution)
    return -math.inf if restitution == 1.0 else math.pi / math.log(restitution)


def damping_coefficient(stiffness: float, restitution: float, mass: float) -> float:
    """Eq. 6: the normal dashpot v_n = sqrt(4 m k_n / (1 + beta^2)) (N s/m) that gives the
    restitution ``restitution`` for a linear contact of ``stiffness`` k_n (N/m) on a body of
    ``mass`` m (kg).

    The damping mass decides what the restitution applies to. The paper's reading is the particle
    mass (m' of the two colliding particles); for a rigid fiber touching at lever arm h the normal
    motion of the contact point has the effective mass 1/(1/M + h^2/I)
    (:func:`fiberdem.analytic.effective_mass`), and only that choice makes the bar's restitution
    exact (NOTES.md: particle mass gives 0.954 instead of 0.9 at beta = 0).
    """
    b = beta(restitution)
    if math.isinf(b):
        return 0.0
    return math.sqrt(4.0 * mass * stiffness / (1.0 + b * b))


def stiffness_for_overlap(mass: float, velocity: float, max_overlap: float, restitution: float) -> float:
    """Eq. 7: the normal stiffness k_n (N/m) that limits the overlap to ``max_overlap`` (m) when a
    body of ``mass`` m' (kg) hits at ``velocity`` V (m/s):
    k_n = m' [V / max_overlap * exp(-atan(beta)/beta)]^2 (the paper's 0.01 r_min is
    ``max_overlap`` = 0.01 r_min). For e = 1 the exponential factor is 1 (undamped)."""
    b = beta(restitution)
    factor = 1.0 if math.isinf(b) else math.exp(-math.atan(b) / b)
    return mass * (abs(velocity) / max_overlap * factor) ** 2


def bond_for_tension(axial_stiffness: float, spacing: float, tension: float) -> tuple[float, float]:
    """Eq. 18 corrected (NOTES.md), per bond: the spring constant and rest length of a bond of a
    string of axial rigidity EA (N) that holds the tension ``tension`` T (N) at the centre spacing
    ``spacing`` a (m).

    EA is referred to the unstretched length, as for a real string: k l0 = EA (springs in series),
    and k (a - l0) = T. Hence k = (EA + T)/a and l0 = a EA/(EA + T). With this choice the cubic
    coefficient of the Kirchhoff reduction, which involves k l0 (NOTES.md), is exactly EA/(4 T0) of
    Eq. 17. Returns ``(k, l0)``.
    """
    k = (axial_stiffness + tension) / spacing
    return k, spacing * axial_stiffness / (axial_stiffness + tension)


# -- bending ------------------------------------------------------------------------------------
def angle_stiffness(bending_stiffness: float, spacing: float) -> float:
    """The three-body spring constant k_b = EI / a (N m) of the ``angle`` formulation for a fiber of
    bending stiffness ``bending_stiffness`` EI (N m^2) and spacing ``spacing`` a (m): the energy
    1/2 k_b theta^2 of a turning angle theta over one spacing is 1/2 EI kappa^2 a with the curvature
    kappa = theta / a (Euler-Bernoulli, M = EI kappa)."""
    return bending_stiffness / spacing


def turning_angle(ux: float, uy: float, wx: float, wy: float) -> float:
    """The turning angle theta (rad, in (-pi, pi], counter-clockwise positive) from the bond vector
    u = x_j - x_i to w = x_k - x_j: theta = atan2(u x w, u . w); 0 for three spheres in a line."""
    return math.atan2(ux * wy - uy * wx, ux * wx + uy * wy)


def angle_forces(ux: float, uy: float, wx: float, wy: float, stiffness: float, rest_angle: float):
    """Forces (N) of a three-body bending spring (the ``angle`` formulation) on its spheres i, j, k,
    with u = x_j - x_i and w = x_k - x_j (m): the energy 1/2 k_b (theta - theta0)^2 of the turning
    angle theta (:func:`turning_angle`), ``stiffness`` k_b (N m), ``rest_angle`` theta0 (rad).

    F = -k_b (theta - theta0) d theta / dx with d theta / dx_i = (-u_y, u_x) / |u|^2,
    d theta / dx_k = (-w_y, w_x) / |w|^2 and d theta / dx_j = -(d theta / dx_i + d theta / dx_k):
    forces perpendicular to the bonds, of moment k_b (theta - theta0) about j, summing to zero.
    Returns ``(fix, fiy, fkx, fky)``; the force on j is ``(-fix - fkx, -fiy - fky)``."""
    m = stiffness * (math.atan2(ux * wy - uy * wx, ux * wx + uy * wy) - rest_angle)  # turning_angle
    cu = m / (ux * ux + uy * uy)
    cw = m / (wx * wx + wy * wy)
    return cu * uy, -cu * ux, cw * wy, -cw * wx


def beam_stiffness(bending_stiffness: float, spacing: float):
    """``(k_r, k_s)`` of the ``beam`` formulation for a fiber of bending stiffness EI (N m^2) and
    spacing a (m): the bending spring k_r = EI / a (N m per rad) on the relative rotation of the two
    spheres and the shear spring k_s = 12 EI / a^3 (N/m) on the displacement of the contact point
    across the chord. With these two the linearised bond is the two-node Euler-Bernoulli (cubic
    Hermite) beam element: its stiffness matrix (EI/a^3) [[12, 6a, -12, 6a], [6a, 4a^2, -6a, 2a^2],
    ...] on (w_i, phi_i, w_j, phi_j) is k_r g_r g_r^T + k_s g_s g_s^T with g_r = (0, -1, 0, 1)
    and g_s = (-1, -a/2, 1, -a/2): its energy (EI/a) [(phi_j - phi_i)^2/2 + 3/2 (phi_i + phi_j
    - 2 (w_j - w_i)/a)^2] split into its two terms."""
    return bending_stiffness / spacing, 12.0 * bending_stiffness / spacing**3


def beam_forces(dx: float, dy: float, phi_i: float, phi_j: float, bending: float, shear: float, length: float,
                rest_direction: float):
    """Forces and torques of a beam bond (:class:`fiberdem.scene.Beams`) between spheres i and j,
    with d = x_j - x_i = (dx, dy) (m) at direction psi, orientations phi_i and phi_j (rad), k_r
    ``bending`` (N m), k_s ``shear`` (N/m), l0 ``length`` (m) and psi0 ``rest_direction`` (rad).

    Energy E = 1/2 k_r (phi_j - phi_i)^2 + 1/2 k_s l0^2 sbar^2, sbar = (alpha_i + alpha_j)/2,
    alpha = phi - (psi - psi0) wrapped to [-pi, pi) (by whole turns, no trigonometry). With S = dE/d alpha = k_s l0^2 sbar / 2:
    torque on i: k_r (phi_j - phi_i) - S; on j: -k_r (phi_j - phi_i) - S; dE/d psi = -2 S and
    d psi / d x_j = (-d_y, d_x) / |d|^2, so the force on j is 2 S (-d_y, d_x) / |d|^2 and that on i
    its opposite: the net force is zero and the torques balance the force couple (d x F_j = 2 S).
    Returns ``(fjx, fjy, torque_i, torque_j)``."""
    rel = rest_direction - math.atan2(dy, dx)  # -(psi - psi0)
    alpha_i = phi_i + rel
    alpha_j = phi_j + rel
    alpha_i -= 2.0 * math.pi * math.floor(alpha_i / (2.0 * math.pi) + 0.5)  # wrapped to [-pi, pi)
    alpha_j -= 2.0 * math.pi * math.floor(alpha_j / (2.0 * math.pi) + 0.5)
    s = 0.25 * shear * length * length * (alpha_i + alpha_j)
    m = bending * (phi_j - phi_i)
    c = 2.0 * s / (dx * dx + dy * dy)
    return -c * dy, c * dx, m - s, -m - s


def beam_energy(dx: float, dy: float, phi_i: float, phi_j: float, bending: float, shear: float, length: float,
                rest_direction: float) -> float:
    """The energy (J) of a beam bond, 1/2 k_r (phi_j - phi_i)^2 + 1/2 k_s l0^2 ((alpha_i + alpha_j)/2)^2
    (:func:`beam_forces`' arguments)."""
    rel = rest_direction - math.atan2(dy, dx)
    alpha_i = phi_i + rel
    alpha_j = phi_j + rel
    alpha_i -= 2.0 * math.pi * math.floor(alpha_i / (2.0 * math.pi) + 0.5)
    alpha_j -= 2.0 * math.pi * math.floor(alpha_j / (2.0 * math.pi) + 0.5)
    sbar = 0.5 * (alpha_i + alpha_j)
    dphi = phi_j - phi_i
    return 0.5 * bending * dphi * dphi + 0.5 * shear * length * length * sbar * sbar


# -- stability limits of the contact modes ------------------------------------------------------
def damped_limit(omega: float, zeta: float) -> float:
    """The largest stable step (s) of the explicit integrators (symplectic Euler, velocity Verlet) for
    a linear mode of undamped angular frequency ``omega`` (rad/s) and damping ratio ``zeta`` with a
    viscous dashpot: omega dt = 2 (sqrt(1 + zeta^2) - zeta), 2 / omega undamped, ``inf`` for
    omega = 0 (the central-difference limit with damping of Belytschko, Liu & Moran, Nonlinear Finite
    Elements for Continua and Structures (2000), Ch. 6). Derivation, h = omega dt: the step
    v' = (1 - 2 zeta h) v - dt omega^2 x, x' = x + dt v' has the characteristic polynomial
    lambda^2 - (2 - h^2 - 2 zeta h) lambda + (1 - 2 zeta h); its root lambda = -1 leaves the unit
    circle at 4 - h^2 - 4 zeta h = 0. A dashpot lowers the limit: e = 0.5 (zeta = 0.215) to 0.808
    of 2 / omega."""
    if omega <= 0.0:
        return math.inf
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta) / omega


def contact_modes_dt(minv, stiffness, damping, iterations: int = 40):
    """The largest stable step (s) of a body on its contact springs and dashpots.

    ``minv`` (B, 3) 1/kg, 1/kg, 1/(kg m^2): the inverse mass of the body's degrees of freedom (x, y,
    rotation); ``stiffness`` (B, 3, 3) N/m (N m/rad for the rotation) and ``damping`` (B, 3, 3)
    (N s/m) the contact springs and dashpots in those degrees of freedom, K = sum_c k J_c^T J_c with
    the contact's Jacobian J_c = (e, a x e) for the direction e (normal or tangent) and the lever
    a from the centre of mass to the contact point: one contact of effective mass
    1 / (1/M + (a x e)^2 / I), several in parallel as their sum.

    The limit is that of the linear map of one step, v' = v - dt M^-1 (K x + C v), x' = x + dt v'
    (symplectic Euler): the largest dt whose map has no eigenvalue outside the unit circle, found by
    bisection (``iterations`` halvings) from the modal estimate, each mode phi_k of M^-1/2 K M^-1/2
    (omega_k^2) with its modal damping ratio zeta_k = phi_k^T M^-1/2 C M^-1/2 phi_k / (2 omega_k) in
    :func:`damped_limit`. The modal estimate alone is exact where the dashpots do not couple the
    modes (a sphere: the damped normal and the undamped tangential mode), and is returned there; the
    bisection's result is lowered by 1e-6 (the eigenvalue test's round-off margin). A rigid fiber's tilt,
    damped, couples to its undamped tangential mode through the rotation, and there it was up to
    6 % too large (docs/stability.md). Returns (B,)."""
    import numpy as np

    s = np.sqrt(np.asarray(minv, float))
    a = s[:, :, None] * np.asarray(stiffness, float) * s[:, None, :]
    c = s[:, :, None] * np.asarray(damping, float) * s[:, None, :]
    w2, vec = np.linalg.eigh(a)
    omega = np.sqrt(np.maximum(w2, 0.0))
    cm = np.einsum("bik,bij,bjl->bkl", vec, c, vec)  # the dashpots in the modes
    modal = np.einsum("bkk->bk", cm)
    coupled = np.abs(cm - modal[:, :, None] * np.eye(3)).max(axis=(1, 2)) > 1e-12 * np.abs(modal).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(omega > 0, modal / (2.0 * omega), 0.0)
        est = np.where(omega > 0, 2.0 * (np.sqrt(1.0 + zeta**2) - zeta) / omega, np.inf).min(axis=1)
    out = est.copy()
    todo = np.isfinite(est) & coupled  # modes the dashpots leave uncoupled: the modal limit is exact
    if not todo.any():
        return out
    a, c, est = a[todo], c[todo], est[todo]
    eye = np.eye(3)

    def stable(dt):
        """(b,) bool: the step's map [[I - dt^2 A, I - dt C], [-dt^2 A, I - dt C]] on (x, dt v)."""
        b = dt[:, None, None] ** 2 * a
        d = eye - dt[:, None, None] * c
        t = np.concatenate([np.concatenate([eye - b, d], 2), np.concatenate([-b, d], 2)], 1)
        return np.abs(np.linalg.eigvals(t)).max(axis=1) <= 1.0 + 1e-6  # a double root 1 (a free mode): 1e-8

    lo, hi = 0.5 * est, 1.5 * est
    for _ in range(60):  # a bracket: lo stable, hi not
        bad_lo, bad_hi = ~stable(lo), stable(hi)
        if not (bad_lo.any() or bad_hi.any()):
            break
        lo = np.where(bad_lo, 0.5 * lo, lo)
        hi = np.where(bad_hi, 2.0 * hi, hi)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok = stable(mid)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    out[todo] = lo * (1.0 - 1e-6)  # |eigenvalue| <= 1 + 1e-6 was accepted: ~1e-7 beyond the limit
    return out
