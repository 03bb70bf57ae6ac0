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
