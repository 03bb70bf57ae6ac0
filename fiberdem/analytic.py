"""Exact reference solutions for the fiber-model benchmarks of the paper.

Pure numpy/scipy; nothing else from :mod:`fiberdem` is imported here.
Equation numbers refer to ``fiber-dem-string-vibration.md`` (with the errata of
``NOTES.md``). All quantities are SI. The functions validate only what is cheap
(unknown options, impossible mode numbers); callers validate the rest.

Contents
--------
Rigid fiber (Sec. 3.1)
    :func:`rigid_fiber_inertia` (Eq. 11, corrected), :func:`rigid_impact`
    (Eq. 14-15), :func:`effective_mass`.
Taut string (Sec. 3.2, first case)
    :func:`duffing_period`, :func:`taut_string_period` (Eq. 16-17),
    :func:`beaded_string_period` (exact discrete linear reference).
Hanging string (Sec. 3.2, second case)
    :func:`bessel_j0_roots`, :func:`hanging_string_period` (Eq. 21),
    :func:`hanging_string_shape` (Eq. 20), :func:`hanging_chain_periods`,
    :func:`hanging_chain_modes` (exact discrete spectrum),
    :func:`hanging_chain_length`.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, special

__all__ = [
    "rigid_fiber_inertia",
    "rigid_impact",
    "effective_mass",
    "duffing_period",
    "taut_string_period",
    "beaded_string_period",
    "bessel_j0_roots",
    "hanging_string_period",
    "hanging_string_shape",
    "hanging_chain_periods",
    "hanging_chain_modes",
    "hanging_chain_length",
]

#: Own moment of inertia of one member particle, in units of m_p d^2.
_MEMBER_INERTIA = {
    "sphere": 1.0 / 10.0,  # solid sphere: 2/5 m r^2 = 1/10 m d^2
    "disk": 1.0 / 8.0,  # solid disk:   1/2 m r^2 = 1/8  m d^2
}


def _scalar_or_array(x):
    """Return a Python float for 0-d results, an ndarray otherwise."""
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


# ----------------------------------------------------------------------------
# Rigid fiber
# ----------------------------------------------------------------------------
def rigid_fiber_inertia(n_particles, diameter, particle_mass, member="sphere"):
    """Moment of inertia of a rigid fiber about its centre of mass (Eq. 11, corrected).

    ``I = sum_{n=1}^{N} (c + [(n-1) - (N-1)/2]^2) * m_p * d^2``

    The paper's Eq. 11 multiplies by the *fiber* mass; the correct factor is the
    *particle* mass m_p (NOTES.md). ``c`` is the member's own inertia in units of
    m_p d^2: 1/10 for a solid sphere (2/5 m r^2), 1/8 for a disk (1/2 m r^2). The
    second term is the parallel-axis contribution of a particle at distance
    ``|(n-1) - (N-1)/2| d`` (Eq. 9) from the centre. With Table 1 (N = 5, sphere)
    ``I = 10.5 m_p d^2``.

    Parameters
    ----------
    n_particles : int
        Number N of particles in the fiber [-].
    diameter : float
        Particle diameter d_fp, equal to the centre spacing [m].
    particle_mass : float
        Mass m_p of one particle [kg].
    member : {"sphere", "disk"}
        Shape whose own inertia is added for each particle.

    Returns
    -------
    float
        Moment of inertia [kg m^2].

    Raises
    ------
    ValueError
        For an unknown ``member``.
    """
    try:
        c = _MEMBER_INERTIA[member]
    except KeyError:
        raise ValueError(
            f"unknown member {member!r}; expected one of {sorted(_MEMBER_INERTIA)}"
        ) from None
    n = int(n_particles)
    offsets = np.arange(n) - 0.5 * (n - 1)  # (n-1) - (N-1)/2 for n = 1..N
    return float(np.sum(c + offsets**2) * particle_mass * diameter**2)


def rigid_impact(mass, inertia, length, angle_deg, restitution, velocity_before):
    """Velocity and angular velocity of a rigid bar after hitting a fixed plate (Eq. 14-15).

    Frictionless contact, no gravity, no initial spin. With the lever arm
    ``h = (L/2) sin(beta)``::

        omega+ = M h (1 + e) V- / (I + M h^2)          (Eq. 14)
        V+     = -e V- + h omega+                      (Eq. 15)

    Sign convention (under which Eq. 14-15 hold as printed, NOTES.md): the plate
    normal is +y; ``beta`` is the angle between the y-axis and the bar; the lower
    (impacting) end lies on the -x side of the centre of mass; omega is
    counter-clockwise positive; ``V-`` is negative when moving towards the plate
    (Table 1: -2.0 m/s). Thus for ``V- < 0`` the upward impulse at the left end
    gives ``omega+ < 0`` (clockwise). The particle radius lies along the normal and
    drops out of the lever arm. Limits: ``beta = 0`` gives ``omega+ = 0`` and
    ``V+ = -e V-``; ``e = 1`` conserves ``M V^2/2 + I omega^2/2``. V+ changes sign
    near beta = 43 deg for Table 1, so compare its errors relative to ``|V-|``.

    Parameters
    ----------
    mass : float
        Bar mass M [kg].
    inertia : float
        Moment of inertia I about the centre of mass [kg m^2].
    length : float
        Bar length L entering the lever arm [m] (Table 1: the centre-to-centre
        span, 0.0425 m).
    angle_deg : float or array_like
        Angle beta between the y-axis and the bar before impact [deg]; any shape.
    restitution : float
        Coefficient of restitution e [-].
    velocity_before : float
        Centre-of-mass y-velocity V- before impact [m/s] (negative towards the plate).

    Returns
    -------
    velocity_after : float or ndarray
        Centre-of-mass y-velocity V+ [m/s], same shape as ``angle_deg``.
    angular_velocity_after : float or ndarray
        Angular velocity omega+ [rad/s], same shape as ``angle_deg``.
    """
    h = 0.5 * length * np.sin(np.deg2rad(np.asarray(angle_deg, dtype=float)))
    omega = mass * h * (1.0 + restitution) * velocity_before / (inertia + mass * h**2)
    v = -restitution * velocity_before + h * omega
    return _scalar_or_array(v), _scalar_or_array(omega)


def effective_mass(mass, inertia, lever_arm):
    """Effective mass of a rigid body at a contact point, normal direction.

    ``m_eff = 1 / (1/M + h^2/I)``, the mass seen along the contact normal at a
    point whose lever arm (perpendicular distance from the centre of mass to the
    normal line through the contact) is ``h``. It is the denominator of Eq. 14
    rewritten (``omega+ = -h J / I`` with impulse ``J = -(1+e) m_eff V-``) and the
    mass that should enter the damping of Eq. 6 for a rigid fiber (NOTES.md).

    Parameters
    ----------
    mass : float or array_like
        Body mass M [kg].
    inertia : float or array_like
        Moment of inertia I about the centre of mass [kg m^2].
    lever_arm : float or array_like
        Lever arm h [m].

    Returns
    -------
    float or ndarray
        Effective mass [kg] (broadcast shape of the inputs).
    """
    return _scalar_or_array(1.0 / (1.0 / np.asarray(mass, dtype=float)
                                   + np.asarray(lever_arm, dtype=float) ** 2 / inertia))


# ----------------------------------------------------------------------------
# Taut string
# ----------------------------------------------------------------------------
def duffing_period(a, b, amplitude):
    """Exact period of the undamped Duffing oscillator (the reduction Eq. 17).

    For ``x'' + a x + b x^3 = 0`` released from rest at ``x = A`` (a > 0, b >= 0)::

        T = 4 K(m) / sqrt(a + b A^2),   m = b A^2 / (2 (a + b A^2))

    with ``K`` the complete elliptic integral of the first kind in the parameter
    convention (``scipy.special.ellipk(m)``). ``b = 0`` gives ``2 pi / sqrt(a)``;
    for small ``eps = b A^2 / a``, ``omega^2 = a (1 + 3/4 eps - 3/128 eps^2 + ...)``.

    Parameters
    ----------
    a : float
        Linear stiffness per unit mass [1/time^2], > 0.
    b : float
        Cubic stiffness per unit mass [1/(time^2 length^2)], >= 0.
    amplitude : float or array_like
        Release amplitude A [length]; any shape.

    Returns
    -------
    float or ndarray
        Period [time], same shape as ``amplitude`` (units consistent with a, b).
    """
    a2 = np.asarray(amplitude, dtype=float) ** 2
    s = a + b * a2
    m = b * a2 / (2.0 * s)
    return _scalar_or_array(4.0 * special.ellipk(m) / np.sqrt(s))


def taut_string_period(length, linear_density, tension, axial_stiffness, amplitude, mode=1):
    """Period of the nonlinear (Kirchhoff) string in mode m, sinusoidal shape (Eq. 16-17).

    Eq. 17 in dimensionless time ``t' = t sqrt(T0/(rho L^2))`` and deflection
    ``z' = z/L``::

        z'' + (m pi)^2 z' + EA/(4 T0) (m pi)^4 z'^3 = 0

    so ``a = (m pi)^2``, ``b = EA/(4 T0) (m pi)^4``, ``A' = amplitude/L``, and the
    period in seconds is ``duffing_period(a, b, A') * L sqrt(rho/T0)``. The linear
    limit (A -> 0 or EA -> 0) is ``2 L / m * sqrt(rho/T0)``.

    Note (NOTES.md): for a chain of prestressed springs with rest length
    ``a0 = a - T0/k`` the stiffness that enters here is ``k a0 = EA_spring - T0``,
    not ``k a``; the caller decides which value to pass.

    Parameters
    ----------
    length : float
        String length L between the fixed ends [m].
    linear_density : float
        Mass per unit length rho [kg/m].
    tension : float
        Initial tension T0 [N].
    axial_stiffness : float
        Axial stiffness EA [N].
    amplitude : float or array_like
        Mid-span (antinode) release amplitude [m]; any shape.
    mode : int
        Mode number m >= 1.

    Returns
    -------
    float or ndarray
        Period [s], same shape as ``amplitude``.
    """
    mp = mode * np.pi
    a = mp**2
    b = axial_stiffness / (4.0 * tension) * mp**4
    amp = np.asarray(amplitude, dtype=float) / length
    time_scale = length * np.sqrt(linear_density / tension)
    return _scalar_or_array(duffing_period(a, b, amp) * time_scale)


def beaded_string_period(n_particles, length, linear_density, tension, mode=1):
    """Exact linear period of a beaded string (discrete reference for Eq. 16).

    N particles counting both fixed ends, spacing ``a = L/(N-1)``, the N-2 free
    particles each of mass ``m = rho a``, tension T0::

        omega_k = 2 sqrt(T0/(m a)) sin(k pi / (2 (N-1))),   T_k = 2 pi / omega_k

    It tends to the continuous ``2 L / k * sqrt(rho/T0)`` with a relative frequency
    error of about ``-(k pi/(2(N-1)))^2 / 6`` (dispersion).

    Parameters
    ----------
    n_particles : int
        Number N of particles including the two fixed ends [-].
    length : float
        Distance L between the fixed ends [m].
    linear_density : float
        Mass per unit length rho [kg/m].
    tension : float
        Tension T0 [N].
    mode : int
        Mode number k, 1 <= k <= N-2.

    Returns
    -------
    float
        Period [s].

    Raises
    ------
    ValueError
        If ``mode`` is not in 1..N-2.
    """
    n = int(n_particles)
    if mode < 1 or mode > n - 2:
        raise ValueError(f"mode must be in 1..N-2 = 1..{n - 2}, got {mode}")
    spacing = length / (n - 1)
    m = linear_density * spacing
    omega = 2.0 * np.sqrt(tension / (m * spacing)) * np.sin(mode * np.pi / (2.0 * (n - 1)))
    return float(2.0 * np.pi / omega)


# ----------------------------------------------------------------------------
# Hanging string
# ----------------------------------------------------------------------------
def bessel_j0_roots(n):
    """First ``n`` positive roots k_1 < k_2 < ... of J0 (the k_n of Eq. 20-21).

    Parameters
    ----------
    n : int
        Number of roots.

    Returns
    -------
    ndarray, shape (n,)
        Roots [-] (2.404826, 5.520078, 8.653728, 11.791534, ...).
    """
    return special.jn_zeros(0, int(n))


def hanging_string_period(length, gravity, mode=1):
    """Period of mode n of a uniform string hanging from a fixed top (Eq. 21).

    ``T_n = 4 pi / k_n * sqrt(L / g)``, k_n the n-th positive root of J0.
    Independent of the linear density.

    Parameters
    ----------
    length : float
        String length L [m].
    gravity : float
        Gravitational acceleration; its magnitude |g| is used [m/s^2].
    mode : int
        Mode number n >= 1.

    Returns
    -------
    float
        Period [s].
    """
    k = bessel_j0_roots(mode)[mode - 1]
    return float(4.0 * np.pi / k * np.sqrt(length / abs(gravity)))


def hanging_string_shape(x_from_bottom, length, mode=1):
    """Mode shape of the hanging string (Eq. 20).

    ``U_n(x) = J0(k_n sqrt(x / L))`` with x measured upwards from the free
    (bottom) end: ``U_n(0) = 1`` at the free end and ``U_n(L) = 0`` at the fixed top.

    Parameters
    ----------
    x_from_bottom : float or array_like
        Height above the free end x, 0 <= x <= L [m]; any shape.
    length : float
        String length L [m].
    mode : int
        Mode number n >= 1.

    Returns
    -------
    float or ndarray
        Transverse displacement [-], same shape as ``x_from_bottom``.
    """
    k = bessel_j0_roots(mode)[mode - 1]
    x = np.asarray(x_from_bottom, dtype=float)
    return _scalar_or_array(special.j0(k * np.sqrt(x / length)))


def _hanging_chain_eig(n_particles, spacing, gravity, n_modes, vectors):
    n_free = int(n_particles) - 1
    if n_modes < 1 or n_modes > n_free:
        raise ValueError(f"n_modes must be in 1..N-1 = 1..{n_free}, got {n_modes}")
    j = np.arange(1, n_free + 1, dtype=float)  # free particles, counted from the bottom
    diag = 2.0 * j - 1.0  # j + (j - 1)
    off = -j[:-1]  # coupling of j and j+1 through tension j m g
    res = linalg.eigh_tridiagonal(
        diag, off, eigvals_only=not vectors, select="i", select_range=(0, n_modes - 1)
    )
    lam, vec = (res, None) if not vectors else res
    omega = np.sqrt(lam * abs(gravity) / spacing)
    return 2.0 * np.pi / omega, vec


def hanging_chain_periods(n_particles, spacing, gravity, n_modes=4):
    """Exact small-oscillation periods of a discrete hanging chain (reference for Eq. 19-21).

    N equal-mass particles, the top one fixed, centre spacing a. The tension in the
    segment above free particle j (j = 1..N-1 from the bottom) is ``j m g``, so the
    transverse equations are independent of the mass::

        omega^2 u_j = (g/a) [ j (u_j - u_{j+1}) + (j-1) (u_j - u_{j-1}) ],   u_N = 0

    a symmetric tridiagonal eigenproblem (diagonal 2j-1, off-diagonal -j). Its
    eigenvalues ``lambda = omega^2 a / g`` are exactly the zeros of the Laguerre
    polynomial L_{N-1} (the recursion is Laguerre's three-term recurrence with
    ``u_j = L_{j-1}(lambda)``), whose asymptotics ``lambda_n ~ k_n^2/(4N-2)``
    reproduce Eq. 21 with ``L = (N - 1/2) a`` (see :func:`hanging_chain_length`).

    Parameters
    ----------
    n_particles : int
        Number N of particles including the fixed top one [-].
    spacing : float
        Centre spacing a [m].
    gravity : float
        Gravitational acceleration; its magnitude is used [m/s^2].
    n_modes : int
        Number of modes, 1..N-1.

    Returns
    -------
    ndarray, shape (n_modes,)
        Periods 2 pi / omega [s] in mode order (index 0 = mode 1, the longest).

    Raises
    ------
    ValueError
        If ``n_modes`` is not in 1..N-1.
    """
    periods, _ = _hanging_chain_eig(n_particles, spacing, gravity, n_modes, vectors=False)
    return periods


def hanging_chain_modes(n_particles, spacing, gravity, n_modes=4):
    """Exact periods and mode shapes of the discrete hanging chain.

    Same eigenproblem as :func:`hanging_chain_periods`.

    Parameters
    ----------
    n_particles : int
        Number N of particles including the fixed top one [-].
    spacing : float
        Centre spacing a [m].
    gravity : float
        Gravitational acceleration; its magnitude is used [m/s^2].
    n_modes : int
        Number of modes, 1..N-1.

    Returns
    -------
    periods : ndarray, shape (n_modes,)
        Periods [s], index 0 = mode 1 (longest).
    shapes : ndarray, shape (n_modes, N)
        Transverse mode shapes over the particles ordered from the TOP
        (column 0 = fixed top particle, always 0) to the bottom (column N-1),
        each normalised to ``max |u| = 1`` with the bottom particle positive.
        With the "edge" length convention the particle in column c sits at
        height ``x = (N - c - 1/2) a`` above the free end of the equivalent
        string, for comparison with :func:`hanging_string_shape`; normalise
        those J0 samples the same way (the bottom sample is
        ``J0(k_n sqrt(a/(2L))) ~ 1 - k_n^2/(8N)``, not 1). The two then agree
        to second order in 1/N (max deviation ~4e-3 for mode 4 at N = 97).
    """
    periods, vec = _hanging_chain_eig(n_particles, spacing, gravity, n_modes, vectors=True)
    n = int(n_particles)
    shapes = np.zeros((n_modes, n))
    shapes[:, 1:] = vec[::-1, :].T  # bottom-first eigenvectors -> top-first rows
    scale = np.max(np.abs(shapes), axis=1) * np.sign(shapes[:, -1])
    shapes /= scale[:, None]
    return periods, shapes


def hanging_chain_length(n_particles, spacing, convention="edge"):
    """String length L with which the discrete chain is compared to Eq. 21.

    * ``"edge"``: ``L = (N - 1/2) a`` -- from the top particle's centre to the
      bottom edge of the last sphere when d = a. Matches the leading asymptotics
      of the chain's spectrum, so the discrete-vs-continuous period error is second
      order in 1/N.
    * ``"span"``: ``L = (N - 1) a`` -- the centre-to-centre span. The continuous
      period is then too short, i.e. the chain's period error is first order,
      about ``+1/(4N)`` (+25/N %) in every mode.

    Parameters
    ----------
    n_particles : int
        Number N of particles including the fixed top one [-].
    spacing : float
        Centre spacing a [m].
    convention : {"edge", "span"}

    Returns
    -------
    float
        Length L [m].

    Raises
    ------
    ValueError
        For an unknown ``convention``.
    """
    if convention == "edge":
        return float((n_particles - 0.5) * spacing)
    if convention == "span":
        return float((n_particles - 1) * spacing)
    raise ValueError(f"unknown convention {convention!r}; expected 'edge' or 'span'")


# ----------------------------------------------------------------------------
# Bending-stiff fibers: the stiff string, the cantilever, the elastica
# ----------------------------------------------------------------------------
def stiff_string_period(length, linear_density, tension, bending_stiffness, mode=1):
    """Linear period of a pinned stiff string (Fletcher 1964), exact for the linear pinned
    Euler-Bernoulli string rho y_tt = T0 y_xx - EI y_xxxx with y = y_xx = 0 at both ends::

        f_n = n c / (2 L) sqrt(1 + B n^2),   c = sqrt(T0 / rho),   B = pi^2 EI / (T0 L^2)

    Parameters: ``length`` L [m], ``linear_density`` rho [kg/m], ``tension`` T0 [N],
    ``bending_stiffness`` EI [N m^2], ``mode`` n >= 1. Returns the period 1/f_n [s]."""
    if mode < 1:
        raise ValueError(f"mode must be >= 1, got {mode}")
    c = np.sqrt(tension / linear_density)
    b = np.pi**2 * bending_stiffness / (tension * length**2)
    return float(2.0 * length / (mode * c * np.sqrt(1.0 + b * mode**2)))


def stiff_beaded_string_period(n_particles, length, linear_density, tension, bending_stiffness, mode=1):
    """Exact linear period of the discrete pinned stiff string of the ``angle`` formulation: N
    particles with both ends fixed, spacing a = L/(N-1), free masses rho a, tension T0 and a
    three-body spring k_b = EI/a at each of the N-2 interior particles (none at the ends: zero
    moment, a pinned end). Its modes are the sines y_j = sin(k pi j/(N-1)) (the missing end springs
    are those an odd continuation of the sine would give zero), with::

        m omega_k^2 = (T0/a) 4 s^2 + (k_b/a^2) 16 s^4,   s = sin(k pi / (2 (N-1)))

    (the beaded string of :func:`beaded_string_period` plus the squared second difference of the
    bending energy). The relative error against :func:`stiff_string_period` is second order,
    -(k pi/(N-1))^2 (1 + 2 B k^2) / (24 (1 + B k^2)) in the frequency. Returns the period [s]."""
    n = int(n_particles)
    if mode < 1 or mode > n - 2:
        raise ValueError(f"mode must be in 1..N-2 = 1..{n - 2}, got {mode}")
    a = length / (n - 1)
    m = linear_density * a
    s2 = np.sin(mode * np.pi / (2.0 * (n - 1))) ** 2
    kb = bending_stiffness / a
    omega = np.sqrt((4.0 * tension * s2 / a + 16.0 * kb * s2**2 / a**2) / m)
    return float(2.0 * np.pi / omega)


def _hermite_element(spacing, bending_stiffness):
    """The two-node Euler-Bernoulli (cubic Hermite) beam element's stiffness matrix on
    (w_i, phi_i, w_j, phi_j) (the linearised ``beam`` bond, :func:`fiberdem.physics.beam_stiffness`)."""
    a = float(spacing)
    return (bending_stiffness / a**3) * np.array([[12, 6 * a, -12, 6 * a], [6 * a, 4 * a * a, -6 * a, 2 * a * a],
                                                   [-12, -6 * a, 12, -6 * a], [6 * a, 2 * a * a, -6 * a, 4 * a * a]])


def stiff_beam_string_modes(n_particles, length, linear_density, tension, bending_stiffness, mode=1,
                            inertia_factor=0.4):
    """Exact linear mode ``mode`` of the discrete pinned stiff string of the ``beam`` formulation:
    N spheres of radius a/2 (a = L/(N-1)), masses rho a and rotary inertias ``inertia_factor``
    m (a/2)^2, both ends pinned (fixed position, free rotation), tension T0 (transverse stiffness
    T0/a on each bond's y_j - y_i) and each bond a cubic Hermite beam element (:func:`_hermite_element`).
    The generalised eigenproblem K v = omega^2 M v on (y_1..y_{N-2}, phi_0..phi_{N-1}) is solved
    dense (``scipy.linalg.eigh``) up to 800 unknowns, else sparse (``scipy.sparse.linalg.eigsh``,
    10 eigenpairs about the ``angle`` chain's omega^2 of that mode: N = 1e4 takes a fraction of a
    second). Mode ``mode`` is the eigenvector whose displacements carry the largest share of
    sin(mode pi j/(N-1)) (the sine is not an exact mode here: the end spheres' rotary inertia is
    not that of an odd continuation); a share of at most 0.5 raises ValueError (no eigenmode is
    that mode: when EI/(T0 a^2) is small the rotations' own branch is low and mixes with the
    string's modes; measured: N = 49, EI/(T0 a^2) = 2.3e-3, mode 5: the sine splits 0.76 / 0.20
    between two modes, which passes; N = 13, EI/(T0 a^2) = 14.4, mode 5: 0.83). Returns ``(period s, shape (N, 2))``: the
    displacements and rotations (rad per unit displacement), scaled to a largest |displacement| of 1
    with a positive projection on the sine."""
    import scipy.sparse as sps
    from scipy.sparse.linalg import eigsh

    n, L = int(n_particles), float(length)
    if mode < 1 or mode > n - 2:
        raise ValueError(f"mode must be in 1..N-2 = 1..{n - 2}, got {mode}")
    a = L / (n - 1)
    m = linear_density * a
    ke = _hermite_element(a, bending_stiffness)
    ke[[0, 0, 2, 2], [0, 2, 0, 2]] += (tension / a) * np.array([1.0, -1.0, -1.0, 1.0])
    e = np.arange(n - 1)
    dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], 1)  # (y_i, phi_i, y_j, phi_j) of element e
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    k = sps.csr_matrix((np.tile(ke.ravel(), n - 1), (rows, cols)), shape=(2 * n, 2 * n))
    keep = np.setdiff1d(np.arange(2 * n), [0, 2 * (n - 1)])  # pinned: y_0 = y_{N-1} = 0
    k = k[keep][:, keep].tocsc()
    mass = np.tile([m, inertia_factor * m * (a / 2) ** 2], n)[keep]
    if len(keep) <= 800:
        lam, vec = linalg.eigh(k.toarray(), np.diag(mass))
    else:
        guess = 2.0 * np.pi / stiff_beaded_string_period(n, L, linear_density, tension, bending_stiffness, mode)
        lam, vec = eigsh(k, k=10, M=sps.diags(mass).tocsc(), sigma=0.9 * guess**2, which="LM")
    n_eig = len(lam)
    shape = np.zeros((n_eig, n, 2))
    flat = shape.reshape(n_eig, 2 * n)
    flat[:, keep] = vec.T
    sine = np.sin(mode * np.pi * np.arange(n) / (n - 1))
    overlap = m * shape[:, :, 0] @ sine  # of M-orthonormal vectors: the modes that move the sine
    best = int(np.argmax(np.abs(overlap)))
    share = overlap[best] ** 2 / (m * sine @ sine)
    if share <= 0.5:
        raise ValueError(f"no eigenmode of this beam string is mode {mode}: the sine's largest share in one "
                         f"eigenmode is {share:.2f} (<= 0.5; the rotations' branch mixes with the string's "
                         f"modes, EI / (T0 a^2) = {bending_stiffness / (tension * a * a):.3g})")
    out = shape[best] * np.sign(overlap[best])
    out /= np.abs(out[:, 0]).max()
    return float(2.0 * np.pi / np.sqrt(lam[best])), out


def cantilever_roots(n_modes=3):
    """The first ``n_modes`` roots beta_n L of cos x cosh x = -1 (the clamped-free Euler-Bernoulli
    beam): 1.8751041, 4.6940911, 7.8547574, 10.9955407, ... (brentq on cos x + 1/cosh x, bracketed
    by (n - 1/2) pi +- 0.5; the tabulated 1.87510, 4.69409, 7.85476 of the literature)."""
    from scipy.optimize import brentq

    def f(x):
        return np.cos(x) + 1.0 / np.cosh(x)

    return np.array([brentq(f, (k - 0.5) * np.pi - 0.5 if k > 1 else 1.0, (k - 0.5) * np.pi + 0.5, xtol=1e-15,
                            rtol=1e-15) for k in range(1, n_modes + 1)])


def cantilever_period(length, linear_density, bending_stiffness, mode=1):
    """Euler-Bernoulli cantilever (clamped at x = 0, free at L): omega_n = (beta_n L)^2
    sqrt(EI / (rho L^4)) with beta_n L from :func:`cantilever_roots`. ``length`` L [m],
    ``linear_density`` rho [kg/m], ``bending_stiffness`` EI [N m^2]. Returns the period [s]."""
    bl = cantilever_roots(mode)[mode - 1]
    omega = bl**2 * np.sqrt(bending_stiffness / (linear_density * length**4))
    return float(2.0 * np.pi / omega)


def _cantilever_angle_matrices(n_particles, spacing, linear_density, bending_stiffness):
    """Stiffness and mass matrices of the transverse motion of the ``angle`` cantilever: spheres 0
    and 1 fixed (the clamp), springs k_b = EI/a at spheres 1..N-2, equal masses rho a; free
    transverse coordinates y_2..y_{N-1}. Energy 1/2 (k_b/a^2) sum_j (y_{j+1} - 2 y_j + y_{j-1})^2."""
    n, a = int(n_particles), float(spacing)
    d = np.zeros((n - 2, n))
    for j in range(1, n - 1):
        d[j - 1, j - 1:j + 2] = (1.0, -2.0, 1.0)
    k = (bending_stiffness / a**3) * d.T @ d
    free = np.arange(2, n)
    return k[np.ix_(free, free)], np.full(n - 2, linear_density * a)


def _cantilever_beam_matrices(n_particles, spacing, linear_density, bending_stiffness, inertia_factor=0.4):
    """Stiffness and (diagonal) mass matrices of the transverse motion of the ``beam`` cantilever:
    sphere 0 fixed (the clamp), each bond a two-node Euler-Bernoulli (cubic Hermite) element, the
    stiffness of a bending spring k_r = EI/a on the relative rotation and a shear spring
    k_s = 12 EI/a^3 on w_j - w_i - a (phi_i + phi_j)/2; masses rho a and rotary inertias
    ``inertia_factor`` m r^2 (spheres of radius a/2). Coordinates (y_1, phi_1, ..., y_{N-1}, phi_{N-1})."""
    n, a = int(n_particles), float(spacing)
    ke = _hermite_element(a, bending_stiffness)
    k = np.zeros((2 * n, 2 * n))
    for e in range(n - 1):
        idx = slice(2 * e, 2 * e + 4)
        k[idx, idx] += ke
    m = linear_density * a
    mass = np.tile([m, inertia_factor * m * (a / 2) ** 2], n)
    return k[2:, 2:], mass[2:]


def cantilever_chain_modes(n_particles, spacing, linear_density, bending_stiffness, n_modes=3, model="angle"):
    """Exact linear modes of the discrete cantilever (transverse motion; the axial motion of a
    straight fiber decouples): the generalised eigenproblem K v = omega^2 M v of
    :func:`_cantilever_angle_matrices` (``model`` = "angle") or :func:`_cantilever_beam_matrices`
    ("beam"), by ``scipy.linalg.eigh``. Returns ``(periods (n_modes,) s, shapes)``: ``shapes``
    (n_modes, N) the transverse displacements of every sphere (0 at the clamped ones) for "angle",
    (n_modes, N, 2) the displacement and the rotation (rad per unit displacement) for "beam",
    scaled to a free-end displacement of +1. Which length L the chain stands for:
    :func:`cantilever_length`."""
    n = int(n_particles)
    if model == "angle":
        k, m = _cantilever_angle_matrices(n, spacing, linear_density, bending_stiffness)
    elif model == "beam":
        k, m = _cantilever_beam_matrices(n, spacing, linear_density, bending_stiffness)
    else:
        raise ValueError(f"unknown model {model!r}; expected 'angle' or 'beam'")
    if n_modes < 1 or n_modes > len(m):
        raise ValueError(f"n_modes must be in 1..{len(m)}, got {n_modes}")
    lam, vec = linalg.eigh(k, np.diag(m), subset_by_index=(0, n_modes - 1))
    periods = 2.0 * np.pi / np.sqrt(lam)
    if model == "angle":
        shapes = np.zeros((n_modes, n))
        shapes[:, 2:] = vec.T
        shapes /= shapes[:, -1:]
    else:
        shapes = np.zeros((n_modes, n, 2))
        shapes[:, 1:, 0] = vec[0::2].T
        shapes[:, 1:, 1] = vec[1::2].T
        shapes /= shapes[:, -1:, :1]
    return periods, shapes


def cantilever_length(n_particles, spacing, model="angle", load="modes"):
    """The length L of the continuous cantilever a chain of N spheres (spacing a, diameter a)
    stands for, chosen so that the discrete-vs-continuous error is second order in 1/N:

    * ``angle`` (spheres 0 and 1 fixed): the clamp is midway between the two fixed spheres
      (x = a/2), the beam ends at the outer edge of the last sphere (x = (N - 1/2) a):
      L = (N - 1) a for the modes; a tip load acts at the last sphere's centre, so the loaded
      cantilever is L = (N - 3/2) a long (the unloaded half spacing beyond carries no moment).
    * ``beam`` (sphere 0 fixed, rotation too): the clamp is at the centre of sphere 0:
      L = (N - 1/2) a for the modes (the last sphere's edge, as :func:`hanging_chain_length`'s
      ``edge``); L = (N - 1) a under a tip load (the Hermite element is exact there).

    Measured (:func:`cantilever_chain_modes` against :func:`cantilever_period`, mode 1 / mode 3):
    angle -2.3e-4 / -5.3e-4 at N = 49 (with L = (N - 3/2) a: -2.1e-2, first order); beam
    -1.3e-6 / -1.1e-3."""
    n, a = int(n_particles), float(spacing)
    table = {("angle", "modes"): n - 1.0, ("angle", "static"): n - 1.5, ("beam", "modes"): n - 0.5,
             ("beam", "static"): n - 1.0}
    if (model, load) not in table:
        raise ValueError(f"unknown model/load {model!r}/{load!r}")
    return float(table[model, load] * a)


def elastica_tip(load_parameter, tol=1e-10):
    """The cantilever elastica under a tip load of fixed direction, perpendicular to the undeformed
    beam: EI theta'' = -P cos theta, theta(0) = 0, theta'(L) = 0 (inextensible, unshearable), for
    ``load_parameter`` alpha = P L^2 / EI (0 <= alpha, tested to 10). Solved with
    ``scipy.integrate.solve_bvp`` in s/L (theta, theta', x, y), by continuation from the linear
    solution, to ``tol``. Returns ``(deflection, shortening, tip_angle)``: the tip's displacement
    along the load and its shortening along the beam, as fractions of L, and theta(L) (rad).
    Bisshopp & Drucker (1945), Table 1, at alpha = 1: 0.30172 and 0.05643; small alpha:
    alpha/3, alpha^2 / 15 ... and alpha/2 (the linear cantilever)."""
    from scipy.integrate import solve_bvp

    alpha = float(load_parameter)
    if alpha == 0:
        return 0.0, 0.0, 0.0
    s = np.linspace(0.0, 1.0, 401)
    steps = max(1, int(np.ceil(alpha / 0.5)))
    a0 = alpha / steps
    th = a0 * (s - s**2 / 2)
    y = np.vstack([th, a0 * (1 - s), s, a0 * (s**2 / 2 - s**3 / 6)])
    sol = None
    for k in range(1, steps + 1):
        a = alpha * k / steps

        def f(_s, u, a=a):
            return np.vstack([u[1], -a * np.cos(u[0]), np.cos(u[0]), np.sin(u[0])])

        def bc(u0, u1):
            return np.array([u0[0], u1[1], u0[2], u0[3]])

        sol = solve_bvp(f, bc, s, y, tol=tol, max_nodes=200000)
        if not sol.success:
            raise RuntimeError(f"the elastica did not converge at alpha = {a}: {sol.message}")
        s, y = sol.x, sol.y
    end = sol.sol(1.0)
    return float(end[3]), float(1.0 - end[2]), float(end[0])


def discrete_elastica_angle(n_particles, spacing, bending_stiffness, axial_stiffness, load):
    """The exact equilibrium of the discrete ``angle`` cantilever under a tip load: spheres 0 and 1
    fixed along +x, bonds of stiffness EA/a and rest length a, springs k_b = EI/a at spheres 1..N-2,
    a force ``load`` P (N) on sphere N-1 perpendicular to the clamp's axis, of fixed direction.

    Equilibrium (derived here, not taken from the engine): the angle springs' forces are
    perpendicular to the bonds and their moment about sphere j is k_b theta_j, so the moment of
    the spheres beyond j about x_j balances the load: k_b theta_j = |(x_tip - x_j) x F| for
    j = 1..N-2 (theta_j = phi_j - phi_{j-1}, phi the bond directions, phi_0 = 0), and each bond
    carries the load's component along it: l_j = a + (F . e_j) a / EA. Solved for the N-2 bond
    directions with ``scipy.optimize.root`` (hybr, continuation in P). Returns
    ``(deflection, shortening, tip_angle)`` of sphere N-1: its displacement along the load (m), its
    displacement against the beam's axis (m), and the direction of the last bond (rad)."""
    from scipy.optimize import root

    n, a = int(n_particles), float(spacing)
    kb = bending_stiffness / a
    ka = axial_stiffness / a

    def geometry(phi, p):
        ang = np.concatenate([[0.0], phi])  # bonds 1..N-2 (bond 0 joins the fixed spheres)
        e = np.stack([np.cos(ang), np.sin(ang)], 1)[1:]  # bonds 1..N-2
        lengths = a + p * e[:, 1] / ka
        seg = lengths[:, None] * e
        return ang, seg

    def residual(phi, p):
        ang, seg = geometry(phi, p)
        arm = np.cumsum(seg[::-1], axis=0)[::-1]  # x_tip - x_j for j = 1..N-2
        theta = np.diff(ang)  # at spheres 1..N-2
        return kb * theta - p * arm[:, 0]

    phi = np.zeros(n - 2)
    steps = max(1, int(np.ceil(load * (a * (n - 1.5)) ** 2 / bending_stiffness / 0.5)))
    for k in range(1, steps + 1):
        p = load * k / steps
        sol = root(residual, phi, args=(p,), method="hybr", options={"xtol": 1e-13})
        if not (sol.success or np.abs(residual(sol.x, p)).max() <= 1e-12 * max(abs(p) * a * n, 1e-300)):
            raise RuntimeError(f"the discrete elastica did not converge at P = {p}: {sol.message}")
        phi = sol.x
    _, seg = geometry(phi, load)
    tip = np.array([a, 0.0]) + seg.sum(0)
    return float(tip[1]), float((n - 1) * a - tip[0]), float(phi[-1])


def discrete_elastica_beam(n_particles, spacing, bending_stiffness, axial_stiffness, load):
    """The exact equilibrium of the discrete ``beam`` cantilever under a tip load: sphere 0 clamped
    at the origin (position and orientation fixed, the bond direction at rest +x), bonds of
    stiffness EA/a and rest length a, each bond a beam bond of k_r = EI/a and k_s = 12 EI/a^3
    (energy 1/2 k_r (phi_j - phi_i)^2 + 1/2 k_s a^2 ((alpha_i + alpha_j)/2)^2, alpha = phi - psi
    with psi the bond's direction, as written in :class:`fiberdem.scene.Beams`), and a force P
    (``load``, N) along -y on sphere N-1.

    The gradient of that energy is written out here (not taken from the engine): with
    S = k_s a^2 (alpha_i + alpha_j)/4, dE/dphi_i = -k_r (phi_j - phi_i) + S,
    dE/dphi_j = k_r (phi_j - phi_i) + S, dE/dx_j = k_a (l - a) e - 2 S (-d_y, d_x)/l^2 and
    dE/dx_i its opposite, plus P on the tip's y; its zero is found by Newton's method (the
    Jacobian by central differences of that gradient; continuation in P from the straight fiber:
    scipy's hybr stalls on the stiffness contrast EA/EI). Returns ``(deflection, shortening,
    tip_angle)`` of sphere N-1 as :func:`discrete_elastica_angle` does (tip_angle: the direction of
    the last bond; the tip sphere's own orientation is the fourth value)."""

    n, a = int(n_particles), float(spacing)
    kr, ks, ka = bending_stiffness / a, 12.0 * bending_stiffness / a**3, axial_stiffness / a

    def unpack(q):
        x = np.vstack([[0.0, 0.0], q[:2 * (n - 1)].reshape(n - 1, 2)])
        return x, np.concatenate([[0.0], q[2 * (n - 1):]])

    def gradient(q, p):
        x, phi = unpack(q)
        d = np.diff(x, axis=0)
        l2 = (d**2).sum(1)
        length = np.sqrt(l2)
        psi = np.arctan2(d[:, 1], d[:, 0])
        wrap = lambda t: np.arctan2(np.sin(t), np.cos(t))  # noqa: E731
        s = 0.25 * ks * a * a * (wrap(phi[:-1] - psi) + wrap(phi[1:] - psi))
        dphi = phi[1:] - phi[:-1]
        gx = np.zeros((n, 2))
        gp = np.zeros(n)
        fj = (ka * (length - a) / length)[:, None] * d - (2 * s / l2)[:, None] * np.stack([-d[:, 1], d[:, 0]], 1)
        gx[1:] += fj
        gx[:-1] -= fj
        gp[:-1] += -kr * dphi + s
        gp[1:] += kr * dphi + s
        gx[-1, 1] += p
        return np.concatenate([gx[1:].ravel(), gp[1:]])

    q = np.concatenate([np.stack([a * np.arange(1, n), np.zeros(n - 1)], 1).ravel(), np.zeros(n - 1)])
    # converged: the gradient within 1e-10 of the load, or Newton's step at the round-off of the
    # positions (1e-13 of the spacing: the axial springs' round-off, EA eps, can exceed 1e-10 P)
    tolerance = 1e-10 * abs(load)
    step = np.concatenate([np.full(2 * (n - 1), 1e-7 * a), np.full(n - 1, 1e-7)])
    steps = max(1, int(np.ceil(load * (a * (n - 1)) ** 2 / bending_stiffness / 0.5)))
    for k in range(1, steps + 1):
        p = load * k / steps
        for _ in range(60):  # Newton on the gradient, its Jacobian by central differences
            g = gradient(q, p)
            if np.abs(g).max() <= tolerance:
                break
            jac = np.empty((q.size, q.size))
            for c in range(q.size):
                dq = np.zeros(q.size)
                dq[c] = step[c]
                jac[:, c] = (gradient(q + dq, p) - gradient(q - dq, p)) / (2 * step[c])
            dq = np.linalg.solve(jac, g)
            q = q - dq
            if np.abs(dq[:2 * (n - 1)]).max() <= 1e-13 * a and np.abs(dq[2 * (n - 1):]).max() <= 1e-13:
                break
        else:
            raise RuntimeError(f"the discrete beam elastica did not converge at P = {p} "
                               f"(gradient {np.abs(g).max():.3g} N against {tolerance:.3g})")
    x, phi = unpack(q)
    last = x[-1] - x[-2]
    return float(-x[-1, 1]), float((n - 1) * a - x[-1, 0]), float(-np.arctan2(last[1], last[0])), float(-phi[-1])


# ----------------------------------------------------------------------------
# Friction (Eq. 8): the incline and the sliding impact
# ----------------------------------------------------------------------------
def incline_acceleration(angle_deg, friction, body="fiber", gravity=9.81):
    """Acceleration down a plane inclined at ``angle_deg`` (deg) with Coulomb friction ``friction``
    mu (m/s^2, positive downhill), for a body starting at rest, exact for rigid bodies.

    ``body="fiber"`` (a body that cannot roll: a rigid fiber lying along the slope): it sticks
    (0) while tan a <= mu, else slides with g (sin a - mu cos a). ``body="sphere"`` (a solid sphere,
    I = 2/5 m r^2): it rolls without slipping, a = 5/7 g sin a, while the friction this needs,
    2/7 m g sin a, is within mu m g cos a, i.e. tan a <= 7 mu / 2; else it slides with
    g (sin a - mu cos a) while spinning up."""
    a = np.deg2rad(np.asarray(angle_deg, dtype=float))
    g = float(gravity)
    sliding = g * (np.sin(a) - friction * np.cos(a))
    if body == "fiber":
        out = np.where(np.tan(a) > friction, sliding, 0.0)
    elif body == "sphere":
        out = np.where(np.tan(a) > 3.5 * friction, sliding, 5.0 / 7.0 * g * np.sin(a))
    else:
        raise ValueError(f"body must be 'fiber' or 'sphere', not {body!r}")
    return _scalar_or_array(out)


def incline_slip_rate(angle_deg, friction, body="fiber", gravity=9.81):
    """Acceleration of the contact point's slip (m/s^2) on the incline of :func:`incline_acceleration`:
    0 while the body sticks (fiber) or rolls (sphere); a sliding fiber slips with its acceleration,
    a sliding sphere with g (sin a - 7/2 mu cos a) (its spin, 5 mu g cos a / (2 r) per second,
    takes up part of the motion)."""
    a = np.deg2rad(np.asarray(angle_deg, dtype=float))
    g = float(gravity)
    if body == "fiber":
        out = np.where(np.tan(a) > friction, g * (np.sin(a) - friction * np.cos(a)), 0.0)
    elif body == "sphere":
        out = np.where(np.tan(a) > 3.5 * friction, g * (np.sin(a) - 3.5 * friction * np.cos(a)), 0.0)
    else:
        raise ValueError(f"body must be 'fiber' or 'sphere', not {body!r}")
    return _scalar_or_array(out)


def stick_slip_creep(load, limit, stiffness):
    """Largest displacement (m) of a block on a tangential spring ``stiffness`` k (N/m) with the
    Coulomb limit ``limit`` L (N) when a constant load ``load`` F < L (N) is switched on at rest with
    the spring unstretched (no damping): the spring overshoots to 2F/k; where that exceeds L/k the
    element slides until the block stops, L/k + L (2F - L) / (2 k (L - F)) in all (energy balance of
    the stick phase to L/k, then a deceleration (L - F)/m). Infinite at F = L: the creep diverges at
    the stick-slip threshold."""
    F, L, k = float(load), float(limit), float(stiffness)
    if F >= L:
        return float("inf")
    if 2.0 * F <= L:
        return 2.0 * F / k
    return L / k + L * (2.0 * F - L) / (2.0 * k * (L - F))


def stick_slip_displacement(load, limit, stiffness, mass, time):
    """Displacement (m) at ``time`` (s) of the block of :func:`stick_slip_creep` (``mass`` m kg) when
    the load exceeds the limit, F > L: it sticks while the spring stretches,
    x = (F/k)(1 - cos(omega t)) with omega = sqrt(k/m), until the spring holds L at
    omega t_1 = acos(1 - L/F), with the velocity v_1 = (F/k) omega sin(omega t_1); then it slides,
    x = L/k + v_1 (t - t_1) + (F - L)/(2 m) (t - t_1)^2. For F <= L: :func:`stick_slip_creep`."""
    F, L, k, m, t = float(load), float(limit), float(stiffness), float(mass), float(time)
    if F <= L:
        return stick_slip_creep(F, L, k)
    w = np.sqrt(k / m)
    t1 = np.arccos(1.0 - L / F) / w
    if t <= t1:
        return float(F / k * (1.0 - np.cos(w * t)))
    v1 = F / k * w * np.sin(w * t1)
    return float(L / k + v1 * (t - t1) + 0.5 * (F - L) / m * (t - t1) ** 2)


def restitution_of_contact(damping, stiffness, mass, tensile="tail"):
    """The coefficient of restitution of the damped linear spring (Eq. 2) on a body of ``mass`` m
    (kg): ``damping`` c (N s/m), ``stiffness`` k (N/m), exact in continuous time.

    With zeta = c / (2 sqrt(k m)) < 1 and omega = omega_0 sqrt(1 - zeta^2): ``tensile="tail"`` (the
    contact ends when the overlap returns to 0, at omega t = pi) gives exp(-pi zeta / sqrt(1 - zeta^2)),
    the inverse of Eq. 6; ``"cutoff"`` (it ends when the force k x + c x' first vanishes, where the
    acceleration does, at omega t = pi - atan2(2 zeta s, 1 - 2 zeta^2), s = sqrt(1 - zeta^2)) gives
    the larger exp(-zeta / s (pi - atan2(2 zeta s, 1 - 2 zeta^2))) (Schwager & Poeschel 2007; YADE's
    ``get_en_from_cn`` is the same formula). For Eq. 6's damping at e = 0.8: 0.8 and 0.80816."""
    k, m = float(stiffness), float(mass)
    zeta = float(damping) / (2.0 * np.sqrt(k * m))
    if zeta == 0.0:
        return 1.0
    if zeta >= 1.0:
        raise ValueError(f"the contact is overdamped (zeta = {zeta:.4g} >= 1): no bounce")
    s = np.sqrt(1.0 - zeta * zeta)
    if tensile == "tail":
        return float(np.exp(-np.pi * zeta / s))
    if tensile == "cutoff":
        return float(np.exp(-zeta / s * (np.pi - np.arctan2(2.0 * zeta * s, 1.0 - 2.0 * zeta * zeta))))
    raise ValueError(f"tensile must be 'tail' or 'cutoff', not {tensile!r}")


def friction_impulse_ratio(damping, stiffness, mass, tensile="tail", friction_limit="absolute"):
    """The integral of the Coulomb limit's normal force over a contact, in units of the normal impulse
    m (1 + e_tail) |v_n| of the tail, for the damped linear spring of :func:`restitution_of_contact`:
    what a sliding contact's friction impulse is, divided by mu m |v_n|.

    ``cutoff``: 1 + e_cut (the normal force is never tensile). ``tail`` with the ``compressive``
    limit mu max(F_n, 0): the compressive impulse, 1 + e_cut (the force vanishes where the cutoff
    would end the contact; after that it pulls). ``tail`` with the ``absolute`` limit mu |F_n`
    (Eq. 8 as written): the tensile impulse m v_n (e_cut - e) counts too, 1 + 2 e_cut - e. For Eq. 6's
    damping at e = 0.8: 1.80816 (cutoff, compressive) and 1.81632 (absolute tail; 0.9 % above
    mu (1 + e) m |v_n|)."""
    e_tail = restitution_of_contact(damping, stiffness, mass, "tail")
    e_cut = restitution_of_contact(damping, stiffness, mass, "cutoff")
    if tensile == "tail" and friction_limit == "absolute":
        return 1.0 + 2.0 * e_cut - e_tail
    return 1.0 + e_cut


def sliding_impact_sphere(velocity, tangential_velocity, friction, restitution, radius,
                          friction_impulse=None):
    """A solid sphere (I = 2/5 m r^2, no spin before) hitting a fixed plate with normal velocity
    ``velocity`` v_n < 0 and tangential velocity ``tangential_velocity`` v_t (m/s), Coulomb
    friction ``friction`` mu, coefficient of restitution ``restitution`` e, ``radius`` r (m).
    Rigid-body impulse-momentum with Coulomb's law.

    Normal impulse J_n = m (1 + e) |v_n|, v_n+ = -e v_n. Gross sliding (the contact point slips the
    same way throughout: |v_t| > 7/2 mu (1 + e) |v_n|): the friction impulse is mu J_n against the
    slip, so v_t+ = v_t - sign(v_t) mu (1 + e) |v_n| and omega+ = 5 (v_t+ - v_t) / (2 r) (rolling
    sense: clockwise for v_t > 0 on a plate below). Otherwise the slip stops during the contact and
    the sphere leaves rolling: v_t+ = 5/7 v_t, omega+ = -v_t+ / r (with a rigid contact; an elastic
    tangential spring makes the difference, Maw, Barber & Fawcett 1976).

    ``friction_impulse``: the friction impulse in units of mu m |v_n| instead of 1 + e (for a
    contact law whose friction does not follow its normal impulse, :func:`friction_impulse_ratio`).
    Returns ``(v_n+, v_t+, omega+)``."""
    vn, vt = float(velocity), float(tangential_velocity)
    e, mu, r = float(restitution), float(friction), float(radius)
    ratio = (1.0 + e) if friction_impulse is None else float(friction_impulse)
    dvt = mu * ratio * abs(vn)
    if abs(vt) > 3.5 * dvt:  # gross sliding
        vt_after = vt - np.sign(vt) * dvt
    else:
        vt_after = 5.0 / 7.0 * vt
    return -e * vn, float(vt_after), float(2.5 * (vt_after - vt) / r)


def sliding_contact(damping, stiffness, mass, approach_speed, tensile="tail", friction_limit="absolute"):
    """A sliding contact of the damped linear spring (Eq. 2) in continuous time, on the mass ``mass``
    m (kg) that its normal motion sees, approaching at ``approach_speed`` u (m/s): the overlap
    x(t) = u / omega e^(-zeta omega_0 t) sin(omega t) (omega = omega_0 sqrt(1 - zeta^2)) and the normal
    force F = k x + c x'. The contact ends at omega t = pi (``tail``) or where F first vanishes
    (``cutoff``). Friction in gross sliding is mu L(F) at every instant, L the Coulomb limit's normal
    force (``absolute``: |F|; ``compressive``: max(F, 0); under ``cutoff`` F >= 0).

    Returns ``restitution`` (:func:`restitution_of_contact`), ``friction_impulse`` (the integral of
    L(F) over the contact in units of m u: the friction impulse over mu m u, as
    :func:`friction_impulse_ratio`) and ``overlap_weight`` (m): the integral of x L(F) over that of
    L(F), the mean overlap that a lever arm r - c x sees (by quadrature of the closed form)."""
    from scipy import integrate

    k, c, m, u = float(stiffness), float(damping), float(mass), float(approach_speed)
    w0 = np.sqrt(k / m)
    zeta = c / (2.0 * np.sqrt(k * m))
    if zeta >= 1.0:
        raise ValueError(f"the contact is overdamped (zeta = {zeta:.4g} >= 1): no bounce")
    s = np.sqrt(1.0 - zeta * zeta)
    w = w0 * s

    def x(t):
        return u / w * np.exp(-zeta * w0 * t) * np.sin(w * t)

    def force(t):
        xd = u * np.exp(-zeta * w0 * t) * (np.cos(w * t) - zeta / s * np.sin(w * t))
        return k * x(t) + c * xd

    # the force vanishes where the cutoff ends the contact (restitution_of_contact)
    t_cut = (np.pi - np.arctan2(2.0 * zeta * s, 1.0 - 2.0 * zeta * zeta)) / w
    t_end = np.pi / w if tensile == "tail" else t_cut
    if tensile == "tail" and friction_limit == "absolute":
        def limit(t):
            return abs(force(t))
    else:
        def limit(t):
            return max(force(t), 0.0)
    pts = [t_cut] if t_cut < t_end else None
    opts = dict(epsabs=0.0, epsrel=1e-13, limit=200)
    impulse = integrate.quad(limit, 0.0, t_end, points=pts, **opts)[0]
    moment = integrate.quad(lambda t: x(t) * limit(t), 0.0, t_end, points=pts, **opts)[0]
    return {"restitution": restitution_of_contact(damping, stiffness, mass, tensile),
            "friction_impulse": impulse / (m * u), "overlap_weight": moment / impulse}


def oblique_impact_spheres(m1, r1, i1, m2, r2, i2, normal_speed, tangential_speed, friction, restitution,
                           friction_impulse=None, torque_arms=None):
    """Two spheres colliding obliquely, rigid-body impulse-momentum with Coulomb friction at a fixed
    normal n (Maw, Barber & Fawcett 1976; Walton 1993). Sphere 2 (mass ``m2`` kg, radius ``r2`` m,
    inertia ``i2`` kg m^2) rests at the origin; sphere 1 (``m1``, ``r1``, ``i1``) hits it with the
    velocity (``tangential_speed``, ``normal_speed``) in the frame (t, n), n = +y from 1 to 2, neither
    spinning. Coefficient of restitution ``restitution`` e, Coulomb coefficient ``friction`` mu.

    Normal impulse J_n = m* (1 + e) u_n, m* = m1 m2 / (m1 + m2). The contact point's tangential
    velocity u_t falls by J_t / m_t, 1/m_t = 1/m1 + 1/m2 + r1^2/i1 + r2^2/i2. Gross sliding
    (mu J_n < m_t u_t): J_t = mu J_n against the slip (``friction_impulse``: the friction impulse in
    units of mu m* u_n instead of 1 + e, for a contact law whose friction does not follow its normal
    impulse, :func:`sliding_contact`); otherwise the contact point stops, J_t = m_t u_t. The spins
    take J_t at the lever arms ``torque_arms`` (r1, r2 unless given): w_i = a_i J_t / i_i, both
    counter-clockwise for u_t > 0.

    Returns ``(v1, v2, w1, w2)``: the velocities (2,) m/s and spins rad/s after."""
    un, ut = float(normal_speed), float(tangential_speed)
    ms = m1 * m2 / (m1 + m2)
    jn = ms * (1.0 + restitution) * un
    ratio = (1.0 + restitution) if friction_impulse is None else float(friction_impulse)
    mt = 1.0 / (1.0 / m1 + 1.0 / m2 + r1 * r1 / i1 + r2 * r2 / i2)
    jt = friction * ratio * ms * un
    if jt >= mt * abs(ut):
        jt = mt * abs(ut)
    jt = float(np.copysign(jt, ut))
    a1, a2 = (r1, r2) if torque_arms is None else torque_arms
    v1 = np.array([ut - jt / m1, un - jn / m1])
    v2 = np.array([jt / m2, jn / m2])
    return v1, v2, a1 * jt / i1, a2 * jt / i2


def fiber_contact_arm(n_particles, diameter, angle_deg):
    """(r_x, r_y): the contact point of the lower end of a rigid fiber on a plate below, relative
    to its centre of mass (m); fiber of ``n_particles`` spheres of ``diameter`` d at ``angle_deg``
    beta from the y axis, the lower end on the -x side (as in :func:`rigid_impact`):
    r = (-(L/2) sin beta, -(L/2) cos beta - d/2), L = (N - 1) d."""
    b = np.deg2rad(float(angle_deg))
    half = 0.5 * (int(n_particles) - 1) * float(diameter)
    return -half * np.sin(b), -half * np.cos(b) - 0.5 * float(diameter)


def sliding_effective_mass(mass, inertia, arm, friction, slip_sign=1.0):
    """The mass (kg) that the normal motion of a sliding contact point sees: with the friction force
    -s mu F_n along x while the point at ``arm`` (r_x, r_y) from the centre of mass slips with sign
    s = ``slip_sign``, the normal acceleration of the point is F_n / m' with
    1/m' = 1/M + r_x^2 / I + s mu r_x r_y / I (for mu = 0 :func:`effective_mass` with h = |r_x|).
    Raises ValueError where 1/m' <= 0 (the sliding solution does not exist: Painleve's paradox)."""
    rx, ry = arm
    inv = 1.0 / mass + rx * rx / inertia + slip_sign * friction * rx * ry / inertia
    if inv <= 0.0:
        raise ValueError(f"1/m' = {inv:.4g} <= 0: no sliding solution (Painleve's paradox)")
    return 1.0 / inv


def sliding_impact_fiber(mass, inertia, arm, velocity, tangential_velocity, friction, restitution,
                         friction_impulse=None):
    """A rigid body (``mass`` M kg, ``inertia`` I kg m^2, no spin before) that hits a fixed plate
    (normal +y) at the contact point ``arm`` (r_x, r_y) from its centre of mass (m), with centre-of-mass
    velocity (``tangential_velocity``, ``velocity``) (m/s, velocity < 0), in gross sliding with
    Coulomb friction ``friction`` mu and restitution ``restitution`` e.

    While the contact point slips one way (sign s of its tangential velocity), the friction impulse
    is -s mu times the normal impulse at every instant, so the normal velocity of the contact point
    is linear in the normal impulse with the mass m' of :func:`sliding_effective_mass`: Newton's
    (kinematic) and Poisson's (kinetic) restitution then coincide, J_n = (1 + e) m' |v_cn| (the
    DEM's contact, a damped oscillator of the normal coordinate with that mass, follows both).
    Then V+ = V + (P_t, J_n)/M, omega+ = (r_x J_n - r_y P_t)/I with P_t = -s mu J_n
    (``friction_impulse``: P_t = -s mu m' |v_cn| times that ratio instead).

    Returns ``(V_y+, V_x+, omega+, slip_after)``: slip_after is the contact point's tangential
    velocity after the impact; gross sliding holds while it keeps the sign s (the caller checks)."""
    rx, ry = arm
    M, I, mu, e = float(mass), float(inertia), float(friction), float(restitution)
    vx, vy = float(tangential_velocity), float(velocity)
    s = 1.0 if vx >= 0 else -1.0
    m1 = sliding_effective_mass(M, I, arm, mu, s)
    vcn = vy  # no spin before: the contact point moves with the centre of mass
    jn = (1.0 + e) * m1 * abs(vcn)
    pt = -s * mu * (jn if friction_impulse is None else float(friction_impulse) * m1 * abs(vcn))
    vx1 = vx + pt / M
    vy1 = vy + jn / M
    w1 = (rx * jn - ry * pt) / I
    return vy1, vx1, w1, vx1 - w1 * ry


# ----------------------------------------------------------------------------
# Rotating drum: one body against the inside of a turning circle
# ----------------------------------------------------------------------------
# Conventions of this section: 2D, gravity g along -y, the drum the inside of a circle of radius R
# centred at the origin turning counter-clockwise at a constant angular velocity omega > 0 (its wall
# moves towards +x at the bottom). Angles are in the lab frame, measured about the drum's axis from
# the bottom (-y), counter-clockwise positive: a point at angle theta on a circle of radius rho is at
# rho (sin theta, -cos theta); e_r = (sin theta, -cos theta) points out of the drum, the wall's
# direction of motion there is t = (cos theta, sin theta). The spheres have radius r; "lever arm" a is
# the distance from a sphere's centre to the point where the wall's tangential force acts (r for the
# contact point of Eq. 5; an engine's own convention otherwise), so that force acts at the radius
# R - r + a about the axis. For omega < 0 every angle changes sign.
def _drum_pendulum_length(R, r, inertia_factor, lever_arm):
    """(R - r)(1 + c r^2 / a^2) (m): the length of the simple pendulum equivalent to the rolling sphere."""
    R, r = float(R), float(r)
    a = r if lever_arm is None else float(lever_arm)
    if not R > r > 0.0 or not a > 0.0:
        raise ValueError(f"need R > r > 0 and a lever arm > 0 (R = {R!r}, r = {r!r}, a = {a!r})")
    return (R - r) * (1.0 + float(inertia_factor) * r * r / (a * a))


def drum_rolling_period(R, r, g, inertia_factor=0.4, amplitude=0.0, lever_arm=None):
    """Period (s) of a sphere (radius ``r`` m, inertia I = c m r^2, c = ``inertia_factor``) rolling
    without slipping on the inside of a drum of radius ``R`` (m) turning at any constant omega, under
    gravity ``g`` (m/s^2), swinging between -theta_max and theta_max = ``amplitude`` (rad):

        T = 4 K(sin^2(theta_max / 2)) sqrt(l / g),   l = (R - r)(1 + c),

    K the complete elliptic integral of the first kind with parameter m = k^2
    (``scipy.special.ellipk``); T -> 2 pi sqrt((R - r)(1 + c) / g) at small amplitude. The equilibrium
    is theta = 0, the sphere spinning there at omega R / r.

    Derivation. The centre moves on the circle of radius R' = R - r at the angle theta, velocity
    R' theta' t. The sphere's material at the contact point (r e_r from the centre) moves at
    (R' theta' + w r) t (w its spin, counter-clockwise), the wall there at omega R t; rolling without
    slipping, w = (omega R - R' theta') / r, so w' = -R' theta'' / r: omega is gone once differentiated
    (it is constant). With F the wall's tangential force along t, m R' theta'' = -m g sin theta + F and
    I w' = r F give F = -c m R' theta'', hence (1 + c) R' theta'' = -g sin theta: exactly the simple
    pendulum of length l, whose period is the elliptic integral above. The wall's speed only sets the
    spin (and the constant rolling speed at the contact, which does no work).

    ``lever_arm`` a (m; default r): where the engine applies the tangential force (an overlapping
    contact's lever r - delta/2 or r - delta): then w = (omega R_w - R' theta') / a for any wall point
    radius R_w and l = (R - r)(1 + c r^2 / a^2).

    Validity: the wall pushes, N = m g ((3 + c) cos theta - 2 cos theta_max) / (1 + c) >= 0 all the way
    iff theta_max <= pi / 2 (N = m g cos theta_max at the turning point); rolling needs
    |F| / N <= mu, whose largest value is c tan(theta_max) / (1 + c) at the turning point (2/7 tan for
    the solid sphere, as on an incline)."""
    length = _drum_pendulum_length(R, r, inertia_factor, lever_arm)
    theta_max = abs(float(amplitude))
    if not theta_max < np.pi:
        raise ValueError(f"the amplitude must be below pi (got {amplitude!r} rad)")
    return float(4.0 * special.ellipk(np.sin(0.5 * theta_max) ** 2) * np.sqrt(length / float(g)))


def drum_rolling_angle(time, R, r, g, inertia_factor=0.4, amplitude=0.0, lever_arm=None):
    """Angle theta(t) (rad) of the rolling sphere of :func:`drum_rolling_period` released at rest
    (relative to the lab) at theta = ``amplitude`` at t = 0 (``time`` s, scalar or array):

        sin(theta / 2) = k cd(u | m),   u = t sqrt(g / l),   k = sin(theta_max / 2),   m = k^2,

    cd = cn / dn the Jacobi elliptic function (the exact pendulum; cd(0) = 1, period 4 K(m) in u)."""
    length = _drum_pendulum_length(R, r, inertia_factor, lever_arm)
    k = np.sin(0.5 * float(amplitude))
    u = np.asarray(time, dtype=float) * np.sqrt(float(g) / length)
    sn, cn, dn, _ = special.ellipj(u, k * k)
    return _scalar_or_array(2.0 * np.arcsin(k * cn / dn))


def drum_point_rest_angle(friction):
    """Angle (rad) at which a body that cannot roll (a sliding block, or any body touching the wall at
    one point with the tangential force acting at its centre of mass) rests in the lab frame while the
    drum's wall slides beneath it, with kinetic Coulomb friction ``friction`` mu:

        tan theta = mu,   whatever omega > 0, R and g.

    At rest in the lab there is no acceleration, so the normal force is N = m g cos theta and the
    wall's kinetic friction, mu N along the wall's motion t, balances gravity's m g sin theta along
    -t: tan theta = mu (the incline's stick-slip angle, reached from the other side). For omega < 0,
    -atan(mu). It is stable: sliding, m R_c theta'' = m g (mu cos theta - sin theta) + mu m R_c theta'^2
    (R_c the radius of the centre of mass's circle), about which it swings
    (:func:`drum_point_swing_period`)."""
    return float(np.arctan(float(friction)))


def drum_point_swing_period(friction, radius, g):
    """Small-amplitude period (s) of the swing of the sliding point body of
    :func:`drum_point_rest_angle` about its rest angle, its centre of mass on the circle of radius
    ``radius`` R_c (m):

        T = 2 pi sqrt(R_c / (g sqrt(1 + mu^2))).

    From R_c theta'' = g (mu cos theta - sin theta) + mu R_c theta'^2 = -g sqrt(1 + mu^2)
    sin(theta - atan mu) + mu R_c theta'^2: the last term is quadratic, and even in theta', so the
    motion is time-reversible and the swing neither grows nor decays (while the body keeps sliding,
    theta' < omega, and N > 0). The fiber's: :func:`drum_fiber_swing_period`."""
    mu = float(friction)
    return float(2.0 * np.pi * np.sqrt(float(radius) / (float(g) * np.sqrt(1.0 + mu * mu))))


def _drum_chord(R, L, r, lever_arm):
    """The geometry of a straight rigid fiber whose two end spheres (radius r, centres L apart) touch
    the wall: (cos alpha, sin alpha, R_cm, R_a) with sin alpha = L / (2 (R - r)) the chord's
    half-angle about the axis, R_cm = (R - r) cos alpha the centre of mass's radius (the chord's
    midpoint) and R_a = R - r + a the radius where the wall's tangential forces act."""
    R, L, r = float(R), float(L), float(r)
    a = r if lever_arm is None else float(lever_arm)
    rho = R - r
    if not (r >= 0.0 and a >= 0.0 and rho > 0.0 and 0.0 < L < 2.0 * rho):
        raise ValueError(f"need 0 < L < 2 (R - r), r >= 0 and a lever arm >= 0 (R = {R!r}, L = {L!r}, "
                         f"r = {r!r}, a = {a!r})")
    s = 0.5 * L / rho
    c = np.sqrt(1.0 - s * s)
    return c, s, rho * c, rho + a


def drum_fiber_rest_angle(friction, R, L, r, lever_arm=None):
    """Rest angle of a straight rigid fiber held against the sliding wall of the drum at both ends.

    The fiber's end spheres (radius ``r`` m, centres ``L`` m apart, on the circle of radius
    R' = ``R`` - r) cannot roll; the wall slides beneath both (omega > 0), each contact i pushing with
    N_i towards the axis and rubbing with kinetic friction mu N_i (``friction`` mu) along the wall's
    motion, at the radius R_a = R' + a (a the ``lever_arm``, default r: the contact point on the wall).
    The fiber (centre of mass at the chord's midpoint, radius R_cm = R' cos alpha,
    sin alpha = L / (2 R')) rests in the lab frame with its midpoint at the angle phi, its ends at
    phi -+ alpha (contact 1 the lower one, phi - alpha):

        tan phi = 1 / W,   W = kappa cos(alpha) / mu - mu (1 - kappa cos alpha),   kappa = R_cm / R_a,
        N_1 + N_2 = m g kappa sin(phi) / mu,   N_1 - N_2 = m g sin(phi) (1 - kappa cos alpha) / sin(alpha).

    Derivation. At rest the forces and moments balance. About the axis the normals have no moment
    and each friction mu N_i has the arm R_a: mu R_a (N_1 + N_2) = m g R_cm sin phi. Along the
    midpoint's radius e_r and tangent t (the contacts' e_r, t turned by -+ alpha):
    (N_1 + N_2) cos a - mu (N_1 - N_2) sin a = m g cos phi and
    (N_1 - N_2) sin a + mu (N_1 + N_2) cos a = m g sin phi. The first and the third give N_1 + N_2 and
    N_1 - N_2 in sin phi; the second then fixes phi. The normals differ because the frictions act
    outside the centre of mass (R_a > R_cm cos alpha): their moment about it, mu (N_1 + N_2)
    (R_a - R_cm cos alpha), is carried by the normals' arm R_cm sin alpha, so the lower contact presses
    harder. Point contacts (r = a = 0) on a short chord (L -> 0): kappa cos alpha -> 1, W -> 1/mu,
    tan phi -> mu (:func:`drum_point_rest_angle`). With r > 0 the limit L -> 0 is singular instead:
    N_1 - N_2 grows like (1 - kappa) / alpha and N_2 turns negative.

    The equilibrium exists iff N_2 >= 0 (N_1 > 0 always), i.e. kappa sin(alpha) >= mu (1 - kappa cos
    alpha) (:func:`drum_fiber_rest_lengths`); it then lies in 0 < phi < pi / 2. For omega < 0, mirror
    it (phi -> -phi, contacts swapped). The swing about it: :func:`drum_fiber_swing_period`.

    Returns ``(phi, (N_1, N_2))``: phi (rad) and the normal forces in units of m g (N_2 < 0 where the
    equilibrium does not exist)."""
    mu = float(friction)
    c, s, r_cm, r_a = _drum_chord(R, L, r, lever_arm)
    kc = r_cm / r_a * c
    phi = float(np.arctan2(mu, kc * (1.0 + mu * mu) - mu * mu))
    total = r_cm / r_a * np.sin(phi) / mu
    diff = np.sin(phi) * (1.0 - kc) / s
    return phi, (float(0.5 * (total + diff)), float(0.5 * (total - diff)))


def drum_fiber_rest_lengths(friction, R, r, lever_arm=None):
    """The chord lengths L (m) for which the rest equilibrium of :func:`drum_fiber_rest_angle` exists:
    ``(L_min, L_max)``, or None when there is none.

    N_2 >= 0 reads kappa sin(alpha) >= mu (1 - kappa cos alpha) with kappa = rho cos(alpha),
    rho = (R - r) / R_a (R_a = R - r + a, a the ``lever_arm``, default r), i.e.
    rho (sin 2 alpha + mu cos 2 alpha) >= mu (2 - rho), i.e. sin(2 alpha + beta) >= q with
    beta = atan(mu), q = mu (2 - rho) / (rho sqrt(1 + mu^2)): alpha between (asin q - beta) / 2 and
    (pi - asin q - beta) / 2, L = 2 (R - r) sin alpha. Point contacts (rho = 1): 0 < L up to
    mu tan(alpha) = 1, where the chord lies on the edge of both friction cones (past it the fiber
    wedges itself in the drum)."""
    mu, R, r = float(friction), float(R), float(r)
    a = r if lever_arm is None else float(lever_arm)
    rho = (R - r) / (R - r + a)
    beta = np.arctan(mu)
    q = mu * (2.0 - rho) / (rho * np.sqrt(1.0 + mu * mu))
    if q > 1.0:
        return None
    lo, hi = 0.5 * (np.arcsin(q) - beta), 0.5 * (np.pi - np.arcsin(q) - beta)
    return float(2.0 * (R - r) * np.sin(max(lo, 0.0))), float(2.0 * (R - r) * np.sin(hi))


def drum_fiber_swing_period(friction, R, L, r, g, gyration_sq, lever_arm=None):
    """Small-amplitude period (s) of the swing of the fiber of :func:`drum_fiber_rest_angle` about its
    rest angle while the wall slides beneath both ends (``gyration_sq`` = I_cm / m, m^2: the fiber's
    moment of inertia about its centre of mass per unit mass; ``g`` m/s^2):

        T = 2 pi sqrt(J / (g sqrt(1 + W^2))),   J = R_cm W + (1 + mu^2) cos(alpha) I_cm / (m mu R_a),

    with W, R_cm, R_a, alpha of :func:`drum_fiber_rest_angle`. Derivation: both ends stay on the
    circle, so the fiber turns about the axis at phi'; its centre of mass accelerates by
    R_cm (phi'' t - phi'^2 e_r) and the moment about the axis is (I_cm + m R_cm^2) phi''. The three
    balances of the rest angle with these inertial terms eliminate N_1, N_2 and leave
    J phi'' = g (cos phi - W sin phi) + R_cm phi'^2 = -g sqrt(1 + W^2) sin(phi - phi_rest)
    + R_cm phi'^2, time-reversible as the point's (:func:`drum_point_swing_period`, the limit
    r = a = I_cm = 0, L -> 0). Valid while both ends keep sliding (phi' < omega) and pressing."""
    mu = float(friction)
    c, s, r_cm, r_a = _drum_chord(R, L, r, lever_arm)
    kc = r_cm / r_a * c
    w = kc / mu - mu * (1.0 - kc)
    j = r_cm * w + (1.0 + mu * mu) * c * float(gyration_sq) / (mu * r_a)
    return float(2.0 * np.pi * np.sqrt(j / (float(g) * np.sqrt(1.0 + w * w))))


def drum_carry_threshold_point(friction):
    """Froude number Fr = omega^2 R_c / g above which a point body held by static friction
    (``friction`` mu) on the turning wall is carried all the way round without slipping:

        Fr_c = sqrt(1 + 1 / mu^2),   reached at theta = pi / 2 + atan(mu) (above the horizontal)

    and at its mirror image about the top (static friction has no preferred direction).

    R_c is the radius of the circle of the body's centre of mass (R - r for a sphere of radius r on
    the wall), not the drum's R: the drum's own omega^2 R / g is Fr_c R / R_c. Derivation: moving
    with the wall, the body's acceleration is -omega^2 R_c e_r, so N = m (omega^2 R_c + g cos theta)
    and the friction it needs is F = m g sin theta along t; |F| <= mu N at every theta reads
    sin theta - mu cos theta <= mu Fr, whose largest left side is sqrt(1 + mu^2)
    (sin(theta - atan mu) = 1). N > 0 follows (Fr_c > 1). The fiber's: :func:`drum_carry_threshold_fiber`."""
    mu = float(friction)
    return float(np.sqrt(1.0 + 1.0 / (mu * mu)))


def drum_carry_threshold_fiber(friction, R, L, r, lever_arm=None):
    """Froude number Fr = omega^2 R_cm / g above which the straight rigid fiber of
    :func:`drum_fiber_rest_angle` (end spheres of radius ``r`` m, centres ``L`` m apart, on the
    circle of radius R' = ``R`` - r), held at both ends by static friction (``friction`` mu), is
    carried all the way round with the wall, R_cm = sqrt(R'^2 - L^2 / 4) its centre of mass's radius
    (the drum's omega^2 R / g is Fr_c R / R_cm):

        Fr_c = sqrt(1 + W^2),   at the angle phi = pi / 2 + atan(1 / W) and its mirror image,

    with sin alpha = L / (2 R'), kappa = R_cm / R_a (R_a = R' + a, a the ``lever_arm``, default r),
    X = mu (1 - kappa cos alpha) / sin alpha and

        W = kappa cos(alpha) / mu - mu (1 - kappa cos alpha)   if X <= kappa (the ends slip),
        W = (cos(alpha) - kappa) / sin(alpha)                  if X > kappa (an end lifts off),

    while mu tan(alpha) <= 1. Past that the chord lies inside both friction cones and the fiber can
    wedge itself in the drum: a compressive load along it is held at any angle and any omega
    (0 is returned). Where the rest angle exists (X <= kappa) the threshold is 1 / sin(phi_rest)
    (:func:`drum_fiber_rest_angle`, tan phi_rest = 1 / W), as for the point: sqrt(1 + 1/mu^2) =
    1 / sin(atan mu), its limit for point contacts (r = a = 0) as L -> 0. With r > 0, W grows like
    (1 - kappa) / alpha as L -> 0: a short fiber of big spheres needs ever larger Fr.

    Derivation. Turning rigidly with the wall at the angle phi of its midpoint, the fiber's centre of
    mass accelerates by -omega^2 R_cm e_r and it has no angular acceleration, so (per m g, N_i the
    normal forces towards the axis, T_i the tangential forces along the wall's motion at the contacts
    phi -+ alpha, Fr = omega^2 R_cm / g): the moment about the axis (whose angular momentum is
    constant), R_a (T_1 + T_2) = R_cm sin phi; along t, (N_1 - N_2) sin a + (T_1 + T_2) cos a = sin phi;
    along e_r, (N_1 + N_2) cos a - (T_1 - T_2) sin a = cos phi + Fr. So T_1 + T_2 and N_1 - N_2 are
    fixed (as at rest) and T_1 - T_2 = tau is free (two contacts, three equations): the body sticks
    iff some tau gives |T_i| <= mu N_i at both ends (a rigid body with both ends on the circle can only
    slip by turning about the axis, both ends at once). Each bound is linear in tau; with
    p = cos a - mu sin a >= 0, on the rising side (sin phi > 0; mirrored on the other), the binding
    pair is T_2 <= mu N_2 (below) and T_1 <= mu N_1 (X <= kappa) or -T_2 <= mu N_2 (X > kappa: N_2 = 0,
    lift-off, whatever mu), and the interval of tau is empty iff cos phi + Fr < W |sin phi|. The
    largest Fr over phi is sqrt(1 + W^2). With p < 0 the upper bound on tau becomes a lower one, and
    every angle can be held.

    Below Fr_c no set of contact forces holds the fiber at the worst angle, so it slips whatever the
    contacts' elasticity; above it rigid contacts hold it, and elastic ones do if their tangential
    springs reach an admissible share of the load (a micro-slip at one end loads the other)."""
    mu = float(friction)
    c, s, r_cm, r_a = _drum_chord(R, L, r, lever_arm)
    if c - mu * s < 0.0:
        return 0.0
    kappa = r_cm / r_a
    x = mu * (1.0 - kappa * c) / s
    w = kappa * c / mu - mu * (1.0 - kappa * c) if x <= kappa else (c - kappa) / s
    return float(np.sqrt(1.0 + w * w))
