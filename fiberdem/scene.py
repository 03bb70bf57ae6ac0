"""The engine-neutral scene: plain, validated data that every engine reads.

A :class:`Scene` is spheres moving in the x-y plane (SI units throughout), grouped into

- **rigid fibers** (RF, paper Sec. 2.3.1): member spheres that move as one rigid body
  (Eq. 9-11, with the inertia corrected as in NOTES.md: the sum uses the particle mass);
- **flexible fibers** (CFF, Sec. 2.3.2): chains of spheres joined by linear springs
  (:class:`Bonds`: per-bond stiffness, rest length and optional dashpot; no bending, no tangential
  spring); prestress comes from rest lengths shorter than the spacing;
- free or fixed single spheres;

plus planar **walls** (lines in the plane: a point and a unit normal pointing into the allowed
half-plane), **gravity** (a 2-vector or ``None``) and the **contact law** (:class:`ContactLaw`, or
``None`` for a scene in which nothing touches: then no engine searches for contacts).

The native engine, the LIGGGHTS adapter and the YADE adapter all translate this object; it imports
no engine. Coordinates: x horizontal, y vertical (gravity along -y), the out-of-plane axis z;
angular velocities are about +z (counter-clockwise positive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import physics
from .errors import SceneError
from .physics import angle_stiffness, beam_stiffness

#: The Coulomb limits of :class:`ContactLaw` (``friction_limit``): mu_s |F_n| (Eq. 8 as written) or
#: mu_s max(F_n, 0).
FRICTION_LIMITS = ("absolute", "compressive")

#: The lever-arm conventions of :class:`ContactLaw` (``lever_arm``) and the ways its tangential
#: history follows a turning normal (``history``): :data:`fiberdem.physics.LEVER_ARMS`,
#: :data:`fiberdem.physics.HISTORY_TURNS`.
LEVER_ARMS = tuple(physics.LEVER_ARMS)
HISTORY_TURNS = tuple(physics.HISTORY_TURNS)

#: The kinds of :class:`Drum` (``Drum.kind``): the exact circle, or a polygon of facets with the turning
#: drum's surface velocity or the circle's surface speed along each face.
DRUM_KINDS = ("circle", "polygon/rigid", "polygon/along-face")

#: Moment of inertia factor of a member about its own centre, I = c m r^2.
MEMBER_INERTIA = {"sphere": 2.0 / 5.0, "disk": 1.0 / 2.0}


class _Appendable:
    """Array fields that grow by appending in amortised linear time.

    :meth:`_extend` appends rows to array fields as ``np.concatenate`` would (the same values, dtype
    and shape), but into a buffer of spare capacity that doubles when full, so that K appends of k
    rows cost O(K k), not O(K^2 k). Each field stays a plain (n, ...) C-contiguous array: a view of
    the first n rows of its buffer. A field assigned anew (any array) is taken over as it is at the
    next append. Copies and pickles carry the fields only, never the buffers (a copy that appends
    allocates its own). An array read before an append stays valid; writing into it afterwards
    writes into the field's first rows, as the field and the array then share them.
    """

    def _extend(self, **rows) -> None:
        buffers = self.__dict__.setdefault("_buffers", {})
        for name, new in rows.items():
            cur = getattr(self, name)
            new = np.asarray(new)
            n, k = len(cur), len(new)
            dtype = np.result_type(cur, new)
            held = buffers.get(name)
            if new.shape[1:] != cur.shape[1:] or cur.ndim == 0:
                setattr(self, name, np.concatenate([cur, new]))  # as before: the same result or error
                buffers.pop(name, None)
                continue
            if held is None or held[1] is not cur or held[0].dtype != dtype or len(held[0]) < n + k:
                cap = n + k if held is None or held[1] is not cur else max(n + k, 2 * len(held[0]))
                buf = np.empty((cap,) + cur.shape[1:], dtype)
                buf[:n] = cur
            else:
                buf = held[0]
            buf[n:n + k] = new
            view = buf[:n + k]
            buffers[name] = (buf, view)
            setattr(self, name, view)

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_buffers", None)
        return state


def _vec2(name, value, n=None):
    a = np.array(value, dtype=float)
    if n is None:
        if a.shape != (2,):
            raise SceneError(name, value, "a 2-vector (x, y)")
    else:
        a = a.reshape(n, 2) if a.size == 2 * n else a
        if a.shape != (n, 2):
            raise SceneError(name, f"array of shape {a.shape}", f"an array of shape ({n}, 2)")
    if not np.all(np.isfinite(a)):
        raise SceneError(name, value, "finite numbers")
    return a


def check_dt(dt, limit: float) -> float:
    """``dt`` (s) if it is a positive number not beyond ``limit`` (the stability limit, s)."""
    if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
        raise SceneError("dt", dt, "a positive time step in seconds")
    if dt > limit:
        raise SceneError("dt", dt, f"dt <= {limit:.4g} s, the stability limit of this scene "
                         "(Scene.stable_dt)", f"use dt <= {limit:.4g}")
    return float(dt)


@dataclass
class Spheres(_Appendable):
    """All spheres of a scene, as arrays over the n spheres.

    Attributes
    ----------
    position : (n, 2) float, m
    velocity : (n, 2) float, m/s
    angular_velocity : (n,) float, rad/s about +z
    radius : (n,) float, m
    mass : (n,) float, kg
    inertia : (n,) float, kg m^2 (about the sphere's own centre)
    fixed : (n,) bool: a fixed sphere never moves (it still exerts bond and contact forces)
    angle : (n,) float, rad about +z: each sphere's orientation (0 at creation); only the ``beam``
        bending formulation (:class:`Beams`) reads it
    pinned : (n,) bool: a fixed sphere that still turns (fixed position, free rotation: the pinned
        end of a ``beam`` fiber); a fixed sphere that is not pinned neither moves nor turns
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    fixed: np.ndarray
    angle: np.ndarray | None = None
    pinned: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.radius)
        if self.angle is None:
            self.angle = np.zeros(n)
        if self.pinned is None:
            self.pinned = np.zeros(n, bool)

    @property
    def n(self) -> int:
        return len(self.radius)

    @classmethod
    def empty(cls) -> Spheres:
        z = np.zeros(0)
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), z, z, z, z, np.zeros(0, bool))

    def append(self, position, velocity, radius, mass, inertia, fixed, angular_velocity=None) -> np.ndarray:
        """Append spheres (arrays broadcast to the number of positions); return their indices."""
        pos = np.atleast_2d(np.asarray(position, float))
        k = len(pos)
        vel = np.broadcast_to(np.asarray(velocity, float), (k, 2))
        w = np.zeros(k) if angular_velocity is None else np.broadcast_to(angular_velocity, (k,))
        start = self.n
        self._extend(position=pos, velocity=vel, angular_velocity=w, radius=np.broadcast_to(radius, (k,)),
                     mass=np.broadcast_to(mass, (k,)), inertia=np.broadcast_to(inertia, (k,)),
                     fixed=np.broadcast_to(np.asarray(fixed, bool), (k,)), angle=np.zeros(k),
                     pinned=np.zeros(k, bool))
        return np.arange(start, start + k)


@dataclass
class Bonds(_Appendable):
    """Linear springs between sphere centres (the CFF model, Sec. 2.3.2), arrays over the bonds.

    The force on sphere i is ``F = [k (l - rest_length) + damping * dl/dt] * e_ij`` with l the
    centre distance and e_ij the unit vector from i to j; tension is positive. No bending and no
    tangential spring (paper: "No tangential springs are included between intra-fiber particles").

    Attributes
    ----------
    i, j : (nb,) int, sphere indices
    stiffness : (nb,) float, N/m
    rest_length : (nb,) float, m
    damping : (nb,) float, N s/m (0: no dashpot)
    """

    i: np.ndarray
    j: np.ndarray
    stiffness: np.ndarray
    rest_length: np.ndarray
    damping: np.ndarray

    @property
    def n(self) -> int:
        return len(self.i)

    @classmethod
    def empty(cls) -> Bonds:
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), z, z, z)

    def append(self, i, j, stiffness, rest_length, damping=0.0) -> None:
        i = np.atleast_1d(np.asarray(i, np.int64))
        k = len(i)
        self._extend(i=i, j=np.atleast_1d(np.asarray(j, np.int64)),
                     **{name: np.broadcast_to(np.asarray(v, float), (k,)) for name, v in
                        (("stiffness", stiffness), ("rest_length", rest_length), ("damping", damping))})


@dataclass
class RigidFiber:
    """A rigid fiber (RF, Sec. 2.3.1): member spheres that move as one body.

    Attributes
    ----------
    members : (N,) int, indices of the member spheres, in order along the axis
    velocity : (2,) float, m/s, centre-of-mass velocity
    angular_velocity : float, rad/s about +z
    member : ``"sphere"`` or ``"disk"``, the inertia convention of the members (recorded so that
        adapters can choose an engine mode that reproduces it)
    """

    members: np.ndarray
    velocity: np.ndarray
    angular_velocity: float = 0.0
    member: str = "sphere"

    def mass(self, spheres: Spheres) -> float:
        """Eq. 10: the sum of the member masses (kg)."""
        return float(spheres.mass[self.members].sum())

    def center(self, spheres: Spheres) -> np.ndarray:
        m = spheres.mass[self.members]
        return (m[:, None] * spheres.position[self.members]).sum(0) / m.sum()

    def inertia(self, spheres: Spheres) -> float:
        """Eq. 11 corrected (NOTES.md): sum of I_n + m_n |x_n - x_cm|^2 (kg m^2), with the particle
        mass m_n (not the fiber mass). For N=5 spheres of Table 1, 10.5 m_p d^2."""
        r = spheres.position[self.members] - self.center(spheres)
        return float((spheres.inertia[self.members] + spheres.mass[self.members] * (r**2).sum(1)).sum())


@dataclass
class FlexibleFiber:
    """A flexible fiber: an ordered chain of spheres joined by bonds; completely flexible (CFF)
    unless it has a bending stiffness.

    Attributes: ``particles`` (N,) sphere indices in chain order; ``bonds`` (N-1,) bond indices;
    ``bending_stiffness`` EI (N m^2, 0: completely flexible) and ``bending_model`` (one of
    :data:`BENDING_MODELS`, None without bending), as built by :meth:`Scene.add_flexible_fiber`
    (the springs themselves are :attr:`Scene.bending`'s entries).
    """

    particles: np.ndarray
    bonds: np.ndarray
    bending_stiffness: float = 0.0
    bending_model: str | None = None


#: Formulations of bending stiffness (:class:`Bending`): ``"angle"``, three-body springs on
#: consecutive bonds (no sphere rotation); ``"beam"``, bonds that carry a moment from the relative
#: rotation of their two spheres.
BENDING_MODELS = ("angle", "beam")


@dataclass
class Angles(_Appendable):
    """Three-body bending springs (the ``angle`` formulation), arrays over the na triplets.

    Triplet (i, j, k): sphere j is the middle; theta is the turning angle from the bond vector
    u = x_j - x_i to w = x_k - x_j (counter-clockwise positive, 0 for a straight fiber; in
    (-pi, pi]). Energy 1/2 k_b (theta - theta0)^2, moment k_b (theta - theta0)
    (:func:`fiberdem.physics.angle_forces`). For a fiber of bending stiffness EI and spacing a,
    k_b = EI / a (:func:`fiberdem.physics.angle_stiffness`): the discrete energy
    sum 1/2 (EI/a) theta^2 is 1/2 integral EI kappa^2 ds with the curvature kappa = theta / a.

    Attributes
    ----------
    i, j, k : (na,) int, sphere indices (j the middle)
    stiffness : (na,) float, k_b in N m (per rad^2 of energy: N m / rad of moment)
    rest_angle : (na,) float, theta0 in rad
    """

    i: np.ndarray
    j: np.ndarray
    k: np.ndarray
    stiffness: np.ndarray
    rest_angle: np.ndarray

    @property
    def n(self) -> int:
        return len(self.i)

    @classmethod
    def empty(cls) -> Angles:
        z = np.zeros(0, np.int64)
        return cls(z, z.copy(), z.copy(), np.zeros(0), np.zeros(0))

    def append(self, i, j, k, stiffness, rest_angle=0.0) -> None:
        i = np.atleast_1d(np.asarray(i, np.int64))
        n = len(i)
        self._extend(i=i, j=np.atleast_1d(np.asarray(j, np.int64)), k=np.atleast_1d(np.asarray(k, np.int64)),
                     stiffness=np.broadcast_to(np.asarray(stiffness, float), (n,)),
                     rest_angle=np.broadcast_to(np.asarray(rest_angle, float), (n,)))


@dataclass
class Beams(_Appendable):
    """Bonds that carry a moment (the ``beam`` formulation), arrays over the nm beam bonds.

    Beam bond (i, j), d = x_j - x_i at direction psi, the spheres' orientations phi_i, phi_j
    (:attr:`Spheres.angle`): each end's rotation against the chord, alpha_i = phi_i - (psi - psi0)
    and alpha_j = phi_j - (psi - psi0) (wrapped to [-pi, pi)), and the energy

        1/2 k_r (phi_j - phi_i)^2 + 1/2 k_s l0^2 ((alpha_i + alpha_j) / 2)^2

    (:func:`fiberdem.physics.beam_forces`): a bending spring k_r on the relative rotation and a
    shear spring k_s on the displacement of the contact point (the bond's midpoint) across the
    chord, l0 (alpha_i + alpha_j) / 2. Linearised about a straight bond this is exactly the
    two-node Euler-Bernoulli (cubic Hermite) beam element for k_r = EI/a and k_s = 12 EI/a^3
    (:func:`fiberdem.physics.beam_stiffness`): bending moment EI (phi_j - phi_i)/a, shear force
    12 EI/a^3 (w_j - w_i - a (phi_i + phi_j)/2). The state at creation (``rest_direction`` psi0,
    orientations 0) is stress-free, as in LAMMPS' ``bpm/rotational`` and YADE's cohesive bonds.
    The axial force is the fiber's :class:`Bonds` spring between the same spheres.

    Attributes
    ----------
    i, j : (nm,) int, sphere indices
    bending : (nm,) float, k_r in N m (per rad)
    shear : (nm,) float, k_s in N/m
    length : (nm,) float, l0 in m, the bond's length at creation
    rest_direction : (nm,) float, psi0 in rad, the direction of x_j - x_i at creation
    """

    i: np.ndarray
    j: np.ndarray
    bending: np.ndarray
    shear: np.ndarray
    length: np.ndarray
    rest_direction: np.ndarray

    @property
    def n(self) -> int:
        return len(self.i)

    @classmethod
    def empty(cls) -> Beams:
        z = np.zeros(0, np.int64)
        return cls(z, z.copy(), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))

    def append(self, i, j, bending, shear, length, rest_direction) -> None:
        i = np.atleast_1d(np.asarray(i, np.int64))
        n = len(i)
        self._extend(i=i, j=np.atleast_1d(np.asarray(j, np.int64)),
                     **{name: np.broadcast_to(np.asarray(v, float), (n,)) for name, v in
                        (("bending", bending), ("shear", shear), ("length", length),
                         ("rest_direction", rest_direction))})


@dataclass
class PointLoads(_Appendable):
    """Constant forces of fixed direction on given spheres (a tip load), arrays over the loads.

    Attributes: ``sphere`` (nl,) int; ``force`` (nl, 2) float, N. Their potential energy is
    -F . x (counted by :meth:`Scene.energy`)."""

    sphere: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    force: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @property
    def n(self) -> int:
        return len(self.sphere)


@dataclass
class Bending:
    """The bending springs of a scene's flexible fibers: :class:`Angles` (the ``angle``
    formulation) and :class:`Beams` (the ``beam`` formulation). ``n`` counts them all (0: no
    bending anywhere)."""

    angles: Angles = field(default_factory=Angles.empty)
    beams: Beams = field(default_factory=Beams.empty)

    @property
    def n(self) -> int:
        return self.angles.n + self.beams.n

    @property
    def models(self) -> tuple:
        """The formulations present, in :data:`BENDING_MODELS` order."""
        return tuple(m for m, k in (("angle", self.angles.n), ("beam", self.beams.n)) if k)


@dataclass
class Wall:
    """A planar wall: the line through ``point`` (m) with unit ``normal`` pointing into the allowed
    half-plane. A sphere of radius r at x overlaps it by ``r - (x - point) . normal``."""

    point: np.ndarray
    normal: np.ndarray


@dataclass
class Drum:
    """The inside of a circle turning about its centre: the wall of a rotating drum.

    ``center`` (m), ``radius`` R (m), ``angular_velocity`` omega (rad/s, counter-clockwise positive)
    reached from rest by a linear ramp over ``ramp_time`` (s; 0: turning from the start). A sphere
    of radius r at x overlaps it by alpha = |x - center| + r - R; the contact normal is radial and the
    wall's surface at the contact point p = center + R n moves at omega(t) z x (p - center), which
    enters the contact's relative velocity (the normal dashpot and the tangential history) with the
    scene's contact law."""

    center: np.ndarray
    radius: float
    angular_velocity: float = 0.0
    ramp_time: float = 0.0
    #: 0: the exact circle; N >= 3: the regular N-gon of standing flat faces whose vertices lie on the
    #: circle, vertex j at the angle -pi/2 + (2 j + 1) pi / N from +x (face 0 centred at the bottom):
    #: the drum of engines that build walls from facets
    facets: int = 0
    #: the polygon's surface velocity at a contact point p: ``"rigid"``, omega z x (p - centre), the
    #: turning drum's (YADE's facets carrying it), p the sphere's contact point x + (r - c alpha) u of
    #: the contact law's lever-arm convention (``contact.lever_arm``); ``"along-face"``, omega R along each face, the
    #: circle's surface speed (LIGGGHTS' ``surface_ang_vel`` on a standing mesh)
    facet_velocity: str = "rigid"

    @property
    def kind(self) -> str:
        """``"circle"``, ``"polygon/rigid"`` or ``"polygon/along-face"`` (:data:`DRUM_KINDS`)."""
        return "circle" if self.facets == 0 else f"polygon/{self.facet_velocity}"

    def vertices(self) -> np.ndarray:
        """(N, 2) m: the polygon's vertices (empty for the circle)."""
        n = int(self.facets)
        a = -math.pi / 2 + (2 * np.arange(n) + 1) * math.pi / max(n, 1)
        return np.asarray(self.center, float) + self.radius * np.stack([np.cos(a), np.sin(a)], 1)

    def overlaps(self, x: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """(..., n) m: each sphere's overlap with the wall (the largest over the faces of a polygon
        whose foot lies on the face; negative: no contact). ``x`` (..., n, 2)."""
        e = np.asarray(x, float) - np.asarray(self.center, float)
        if self.facets == 0:
            return np.linalg.norm(e, axis=-1) + radius - self.radius
        n = int(self.facets)
        psi = -math.pi / 2 + 2 * math.pi * np.arange(n) / n
        u = np.stack([np.cos(psi), np.sin(psi)], 1)
        t = np.stack([-np.sin(psi), np.cos(psi)], 1)
        inner, half = self.radius * math.cos(math.pi / n), self.radius * math.sin(math.pi / n)
        dn = e @ u.T + radius[..., None] - inner
        on_face = np.abs(e @ t.T) <= half
        return np.where(on_face, dn, -np.inf).max(-1)

    def omega_at(self, t: float) -> float:
        """omega(t) (rad/s): the ramp from rest, then constant."""
        if self.ramp_time > 0 and t < self.ramp_time:
            return self.angular_velocity * t / self.ramp_time
        return self.angular_velocity


@dataclass
class ContactLaw:
    """The damped linear spring contact law (Eq. 2-8), with absolute coefficients.

    Attributes
    ----------
    stiffness : float, N/m, normal spring k_n (Eq. 2; Eq. 7 gives it from the allowed overlap)
    damping : float, N s/m, normal dashpot v_n (Eq. 2; Eq. 6 gives it from the restitution and a
        damping mass, see :func:`fiberdem.physics.damping_coefficient`)
    tangential_stiffness : float, N/m, k_s of Eq. 8 (0: frictionless, no tangential force at all)
    friction : float, Coulomb coefficient mu_s of Eq. 8
    tensile : ``"tail"`` or ``"cutoff"``: the force at the end of a contact. ``"tail"`` is Eq. 2 as
        written: the force is applied while the overlap is positive, so the dashpot may pull at the
        end of a contact (this makes the restitution of Eq. 6 exact). ``"cutoff"`` clips the normal
        force at zero (YADE's viscoelastic law; LIGGGHTS ``limitForce on``).
    sphere_sphere : bool, whether spheres of different bodies also touch each other (walls always
        do); spheres of one rigid fiber and bonded neighbours never do.
    friction_limit : ``"absolute"`` or ``"compressive"``: the Coulomb limit of Eq. 8.
        ``"absolute"`` is Eq. 8 as written, mu_s |F_n| (LIGGGHTS, LAMMPS); ``"compressive"`` is
        mu_s max(F_n, 0) (YADE): a tensile normal force (the dashpot pulling at the end of a
        ``"tail"`` contact) carries no friction. The same under ``"cutoff"``
        (:func:`fiberdem.physics.friction_limit`).
    lever_arm : where the tangential contact acts on each sphere, for the contact-point velocity
        (Eq. 5) and the torque: ``"radius"`` (r, Eq. 5 as written), ``"radius-velocity"`` (LAMMPS),
        ``"half-overlap"`` (LIGGGHTS), ``"contact-point"`` (YADE); the lever arms of each are
        :data:`fiberdem.physics.LEVER_ARMS`. Frictionless contacts do not read it.
    history : how a sphere-sphere contact's tangential history follows its normal when the normal
        turns: ``"rotate"`` (kept along the new tangent, Eq. 8 in 2D; LAMMPS), ``"project"``
        (LIGGGHTS) or ``"first-order"`` (YADE) (:data:`fiberdem.physics.HISTORY_TURNS`).

    A friction coefficient needs a tangential spring: ``friction > 0`` with
    ``tangential_stiffness = 0`` is refused (Eq. 8's force is k_s times the extension, so it would
    do nothing); ``tangential_stiffness > 0`` with ``friction = 0`` is frictionless (the limit is 0).
    """

    stiffness: float
    damping: float = 0.0
    tangential_stiffness: float = 0.0
    friction: float = 0.0
    tensile: str = "tail"
    sphere_sphere: bool = True
    friction_limit: str = "absolute"
    lever_arm: str = "radius"
    history: str = "rotate"

    @property
    def frictionless(self) -> bool:
        return self.tangential_stiffness == 0.0 or self.friction == 0.0


# -- the keys of a scene's plain data, declared once ---------------------------------------------
#: The default of a key that must be given.
REQUIRED = "required"


@dataclass(frozen=True)
class Key:
    """One key of a scene's plain data (:meth:`Scene.to_dict`, :meth:`Scene.from_dict`) or of a scene
    file (:mod:`fiberdem.scenefile` checks a file key by key against these and documents them).

    ``kind``: float, int, bool, str, vec2 (a 2-vector), indices (a list of indices), table, tables (a
    list of tables), or a scene file's own (fixed, damping_mass); ``unit``; ``default``
    (:data:`REQUIRED`, a value, None: unset, or a default in words such as ``"2/5 m r^2"``, which
    ``derived`` computes from the row where the scene's data may leave it out); the allowed range
    (``low``/``high``, open or closed, ``choices``, or ``allowed_words``); ``doc``, one line.

    For :meth:`Scene.to_dict`: ``written`` is ``"always"``, ``"unless-default"`` (left out when the
    value equals the default) or ``"with:NAME"`` (written only when key NAME of the same row is);
    a table or a list of tables names its rows' keys (``fields``), the class that holds them
    (``holder``) and how (``store``: ``"columns"``, one array per key over the rows, as
    :class:`Spheres`; ``"rows"``, one object per row, as :class:`Wall`; ``"one"``, one object)."""

    name: str
    kind: str
    unit: str = ""
    default: object = None
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    allowed_words: str = ""
    written: str = "always"
    derived: object = None
    fields: tuple = ()
    holder: object = None
    store: str = ""

    def allowed(self) -> str:
        """The allowed values in words (a scene file's messages and reference)."""
        if self.allowed_words:
            return self.allowed_words
        if self.choices:
            return " or ".join(repr(c) for c in self.choices)
        what = {"int": "an integer", "float": "a number", "vec2": "a 2-vector [x, y] of finite numbers",
                "bool": "true or false", "str": "a string", "indices": "a list of sphere indices",
                "table": "a table", "tables": "a list of tables"}.get(self.kind, self.kind)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        return what + (" " + " and ".join(parts) if parts else "")

    def plain(self, value):
        """``value`` as plain data of this key's kind (exact: floats stay floats, arrays become lists)."""
        if value is None:
            return None
        if self.kind == "float":
            return float(value)
        if self.kind == "int":
            return int(value)
        if self.kind == "bool":
            return bool(value)
        if self.kind == "str":
            return str(value)
        if self.kind == "vec2":
            return [float(value[0]), float(value[1])]
        if self.kind == "indices":
            return [int(i) for i in value]
        raise AssertionError(self.kind)

    def array(self, values: list) -> np.ndarray:
        """The column of this key over ``values`` (one per row)."""
        n = len(values)
        if self.kind == "float":
            return np.array(values, float).reshape(n)
        if self.kind == "int":
            return np.array(values, np.int64).reshape(n)
        if self.kind == "bool":
            return np.array([bool(v) for v in values], bool).reshape(n)
        if self.kind == "vec2":
            return np.array(values, float).reshape(n, 2)
        raise AssertionError(self.kind)

    def attribute(self, value):
        """``value`` as the attribute of one object (a :class:`Drum`'s, a :class:`RigidFiber`'s)."""
        if value is None:
            return None
        if self.kind == "vec2":
            return np.array(value, float)
        if self.kind == "indices":
            return np.array(value, np.int64)
        return self.plain(value)


def float_key(name, unit, default, doc, low=None, high=None, low_open=False, high_open=False, allowed="", **more):
    """A :class:`Key` of kind float."""
    return Key(name, "float", unit, default, doc, low, high, low_open, high_open, (), allowed, **more)


def int_key(name, default, doc, low=None, high=None, **more):
    """A :class:`Key` of kind int."""
    return Key(name, "int", "", default, doc, low, high, **more)


def vec2_key(name, unit, default, doc, **more):
    """A :class:`Key` of kind vec2."""
    return Key(name, "vec2", unit, default, doc, **more)


def str_key(name, default, doc, choices, **more):
    """A :class:`Key` of kind str, one of ``choices``."""
    return Key(name, "str", "", default, doc, choices=tuple(choices), **more)


POSITIVE = dict(low=0.0, low_open=True)

#: A sphere (:class:`Spheres`, one row per sphere).
SPHERE = (
    vec2_key("position", "m", REQUIRED, "centre [x, y]"),
    vec2_key("velocity", "m/s", [0.0, 0.0], "initial velocity"),
    float_key("angular_velocity", "rad/s", 0.0, "initial angular velocity about +z (counter-clockwise)"),
    float_key("radius", "m", REQUIRED, "radius", **POSITIVE),
    float_key("mass", "kg", REQUIRED, "mass", **POSITIVE),
    float_key("inertia", "kg m^2", "2/5 m r^2", "moment of inertia about its centre", **POSITIVE,
              derived=lambda row: MEMBER_INERTIA["sphere"] * float(row["mass"]) * float(row["radius"]) ** 2),
    Key("fixed", "bool", "", False, "a fixed sphere never moves (it still exerts bond and contact forces)"),
    float_key("angle", "rad", 0.0, "orientation about +z (0 at creation); only beam bonds read it",
              written="unless-default"),
    Key("pinned", "bool", "", False, "a fixed sphere that still turns (fixed position, free rotation: the pinned "
        "end of a beam fiber); only with fixed = true, on a sphere of a beam bond", written="unless-default"),
)

#: A bond (:class:`Bonds`).
BOND = (
    int_key("i", REQUIRED, "first sphere (its number in file order)", low=0),
    int_key("j", REQUIRED, "second sphere", low=0),
    float_key("stiffness", "N/m", REQUIRED, "spring constant k", **POSITIVE),
    float_key("rest_length", "m", "initial distance", "rest length l0", **POSITIVE),
    float_key("damping", "N s/m", 0.0, "dashpot along the bond", low=0.0),
)

#: A rigid fiber of listed spheres (:class:`RigidFiber`).
RIGID_FIBER = (
    Key("members", "indices", "", REQUIRED, "the member spheres, in order along the axis"),
    vec2_key("velocity", "m/s", [0.0, 0.0], "centre-of-mass velocity (the members' velocities must be this "
             "rigid motion)"),
    float_key("angular_velocity", "rad/s", 0.0, "angular velocity about +z"),
    str_key("member", "sphere", "member inertia convention: 'sphere' (2/5 m r^2) or 'disk' (1/2 m r^2)",
            MEMBER_INERTIA),
)

#: A flexible fiber of listed spheres and bonds (:class:`FlexibleFiber`).
FLEXIBLE_FIBER = (
    Key("particles", "indices", "", REQUIRED, "the chain's spheres in order"),
    Key("bonds", "indices", "", REQUIRED, "the chain's bonds (numbers of `bonds` entries) in order",
        allowed_words="a list of bond indices"),
    float_key("bending_stiffness", "N m^2", 0.0, "EI the fiber's bending springs stand for (recorded; the springs "
              "are the `angles` or `beams` entries)", low=0.0, written="with:bending_model"),
    str_key("bending_model", None, "the formulation of its bending springs (unset: none)", BENDING_MODELS,
            written="unless-default"),
)

#: A three-body bending spring (:class:`Angles`).
ANGLE = (
    int_key("i", REQUIRED, "first sphere", low=0),
    int_key("j", REQUIRED, "middle sphere", low=0),
    int_key("k", REQUIRED, "last sphere", low=0),
    float_key("stiffness", "N m", REQUIRED, "k_b: energy 1/2 k_b (theta - theta0)^2 of the turning angle theta from "
              "bond i-j to bond j-k (k_b = EI / a)", **POSITIVE),
    float_key("rest_angle", "rad", 0.0, "theta0 (0: straight at rest)", low=-math.pi, high=math.pi,
              allowed="-pi <= rest_angle <= pi"),
)

#: A bond that carries a moment (:class:`Beams`).
BEAM = (
    int_key("i", REQUIRED, "first sphere", low=0),
    int_key("j", REQUIRED, "second sphere", low=0),
    float_key("bending", "N m", REQUIRED, "k_r: energy 1/2 k_r (phi_j - phi_i)^2 of the spheres' relative rotation "
              "(k_r = EI / a)", **POSITIVE),
    float_key("shear", "N/m", REQUIRED, "k_s: energy 1/2 k_s (l0 (alpha_i + alpha_j) / 2)^2 of the bond midpoint's "
              "displacement across the chord, alpha the spheres' rotations against it (k_s = 12 EI / a^3)",
              **POSITIVE),
    float_key("length", "m", REQUIRED, "l0, the bond's length at creation", **POSITIVE),
    float_key("rest_direction", "rad", REQUIRED, "psi0, the direction of x_j - x_i at creation (stress-free there "
              "with the orientations 0)"),
)

#: A wall (:class:`Wall`).
WALL = (
    vec2_key("point", "m", REQUIRED, "a point of the wall line"),
    vec2_key("normal", "", REQUIRED, "normal pointing into the allowed half-plane (normalised; the line is "
             "infinite)"),
)

#: The drum (:class:`Drum`).
DRUM = (
    vec2_key("center", "m", [0.0, 0.0], "the drum's axis [x, y]"),
    float_key("radius", "m", REQUIRED, "inner radius R: spheres touch the inside of this circle", low=0.0,
              low_open=True),
    float_key("angular_velocity", "rad/s", 0.0, "omega, counter-clockwise positive: the wall's surface moves at "
              "omega R", low=-1e6, high=1e6),
    float_key("ramp_time", "s", 0.0, "omega reached from rest by a linear ramp over this time (0: turning from the "
              "start)", low=0.0, high=1e6),
    int_key("facets", 0, "0: the exact circle; N >= 3: a regular N-gon of flat faces, vertices on the circle, a face "
            "centred at the bottom (the drum of facet engines)", low=0, high=100000, written="unless-default"),
    str_key("facet_velocity", "rigid", "the polygon's surface velocity: 'rigid' (omega x (p - centre) at the contact "
            "point, YADE's facets) or 'along-face' (omega R along each face, LIGGGHTS' surface_ang_vel)",
            ("rigid", "along-face"), written="with:facets"),
)

#: A point load (:class:`PointLoads`).
POINT_LOAD = (
    int_key("sphere", REQUIRED, "the loaded sphere", low=0),
    vec2_key("force", "N", REQUIRED, "the force [Fx, Fy]"),
)

#: The contact law (:class:`ContactLaw`).
CONTACT_LAW = (
    float_key("stiffness", "N/m", REQUIRED, "normal spring k_n (Eq. 2)", **POSITIVE),
    float_key("damping", "N s/m", 0.0, "absolute normal dashpot v_n (Eq. 2)", low=0.0),
    float_key("tangential_stiffness", "N/m", 0.0, "tangential spring k_s (Eq. 8; 0: frictionless)", low=0.0),
    float_key("friction", "", 0.0, "Coulomb coefficient mu_s (Eq. 8; 0: frictionless)", low=0.0),
    str_key("tensile", "tail", "end of a contact: 'tail' (Eq. 2 as written; the dashpot may pull) or 'cutoff' "
            "(no tensile force; YADE's only law)", ("tail", "cutoff")),
    Key("sphere_sphere", "bool", "", True, "whether spheres of different bodies touch each other (walls "
        "always do; members of one rigid fiber and bonded neighbours never do)"),
    str_key("friction_limit", "absolute", "Coulomb limit of Eq. 8: 'absolute' (mu abs(F_n), as written; LIGGGHTS, "
            "LAMMPS) or 'compressive' (mu max(F_n, 0); YADE); the same under 'cutoff'", FRICTION_LIMITS,
            written="unless-default"),
    str_key("lever_arm", "radius", "where the tangential contact acts on a sphere, for the contact-point velocity and "
            "the torque: 'radius' (r, Eq. 5), 'radius-velocity' (velocity at r, torque at r - overlap/2 between "
            "spheres; LAMMPS), 'half-overlap' (r - overlap/2; LIGGGHTS), 'contact-point' (r - overlap/2 between "
            "spheres, r - overlap at a wall; YADE)", LEVER_ARMS, written="unless-default"),
    str_key("history", "rotate", "how a sphere-sphere contact's tangential history follows its turning normal: "
            "'rotate' (kept along the new tangent; LAMMPS), 'project' (shrinks by cos of the turn; LIGGGHTS), "
            "'first-order' (YADE's first-order rotation, grows by cos + sin^2)", HISTORY_TURNS,
            written="unless-default"),
)

#: The scene's top-level keys, in the order :meth:`Scene.to_dict` writes them; where each lives in a
#: :class:`Scene` is :data:`HOMES`.
SCENE = (
    Key("spheres", "tables", "", [], "single spheres", fields=SPHERE, holder=Spheres, store="columns"),
    Key("bonds", "tables", "", [], "springs between spheres", fields=BOND, holder=Bonds, store="columns"),
    Key("rigid_fibers", "tables", "", [], "rigid fibers of listed spheres (as written by `Scene.to_dict`)",
        fields=RIGID_FIBER, holder=RigidFiber, store="rows"),
    Key("flexible_fibers", "tables", "", [], "chains of listed spheres and bonds (as written by `Scene.to_dict`)",
        fields=FLEXIBLE_FIBER, holder=FlexibleFiber, store="rows"),
    Key("walls", "tables", "", [], "walls: infinite lines", fields=WALL, holder=Wall, store="rows"),
    Key("drum", "table", "", None, "a rotating drum: the inside of a circle turning about its axis", fields=DRUM,
        holder=Drum, store="one", written="unless-default"),
    Key("angles", "tables", "", [], "three-body bending springs (as written by `Scene.to_dict`)", fields=ANGLE,
        holder=Angles, store="columns", written="unless-default"),
    Key("beams", "tables", "", [], "bonds that carry a moment, the beam formulation (as written by "
        "`Scene.to_dict`)", fields=BEAM, holder=Beams, store="columns", written="unless-default"),
    Key("point_loads", "tables", "", [], "constant forces of fixed direction on spheres", fields=POINT_LOAD,
        holder=PointLoads, store="columns", written="unless-default"),
    float_key("drag", "1/s", 0.0, "viscous drag rate gamma: a force -gamma m v on every moving sphere (a settling "
              "aid; the equilibria are those without it)", low=0.0, written="unless-default"),
    vec2_key("gravity", "m/s^2", None, "gravitational acceleration [gx, gy]; unset: no gravity",
             written="unless-default"),
    Key("contact", "table", "", None, "the contact law; unset: nothing touches (no contact search)",
        fields=CONTACT_LAW, holder=ContactLaw, store="one", written="unless-default"),
)

#: Where a top-level key of :data:`SCENE` lives in a :class:`Scene`: the attribute path.
HOMES = {key.name: (key.name,) for key in SCENE} | {"angles": ("bending", "angles"), "beams": ("bending", "beams")}


def _written(keys, row: dict) -> dict:
    """``row`` (plain values of ``keys``, in their order) less the keys :attr:`Key.written` leaves out."""
    left_out = {key.name for key in keys if key.written == "unless-default" and row[key.name] == key.default}
    left_out |= {key.name for key in keys if key.written.startswith("with:") and key.written[5:] in left_out}
    return {key.name: row[key.name] for key in keys if key.name not in left_out}


def _known(where: str, row, keys) -> None:
    names = [key.name for key in keys]
    for name in row:
        if name not in names:
            raise SceneError(f"{where}{name}", row[name], "one of " + ", ".join(names))


def _given(where: str, row: dict, key: Key):
    """The value of ``key`` in ``row`` of the scene's data, or its default."""
    if key.name in row:
        return row[key.name]
    if key.derived is not None:
        return key.derived(row)
    if key.default == REQUIRED or (isinstance(key.default, str) and key.kind != "str"):
        raise SceneError(f"{where}{key.name}", "missing", key.allowed(), f"`{key.name}` is required ({key.doc})")
    return list(key.default) if isinstance(key.default, list) else key.default


@dataclass
class Scene:
    """Spheres, rigid fibers, flexible fibers, walls, gravity and the contact law (SI, 2D).

    Build it with the ``add_*`` methods; call :meth:`validate` (engines do) before a run.
    """

    spheres: Spheres = field(default_factory=Spheres.empty)
    bonds: Bonds = field(default_factory=Bonds.empty)
    rigid_fibers: list = field(default_factory=list)
    flexible_fibers: list = field(default_factory=list)
    walls: list = field(default_factory=list)
    #: the rotating drum (:class:`Drum`), or None
    drum: Drum | None = None
    gravity: np.ndarray | None = None
    contact: ContactLaw | None = None
    bending: Bending = field(default_factory=Bending)
    #: constant forces on spheres (:class:`PointLoads`)
    point_loads: PointLoads = field(default_factory=PointLoads)
    #: viscous drag rate gamma (1/s): a force -gamma m v and a torque -gamma I w on every sphere that
    #: moves; a settling aid (equilibria are those of the scene without it), 0: none
    drag: float = 0.0

    # -- builders -----------------------------------------------------------------------------
    def add_sphere(self, position, radius, mass, velocity=(0.0, 0.0), fixed=False, member="sphere"):
        """Add one sphere; return its index. Inertia c m r^2 with c from ``member``."""
        c = MEMBER_INERTIA[member]
        return int(self.spheres.append(position, velocity, radius, mass, c * mass * radius**2, fixed)[0])

    def add_rigid_fiber(self, center, angle, n_particles, diameter, particle_mass,
                        velocity=(0.0, 0.0), angular_velocity=0.0, member="sphere") -> RigidFiber:
        """Add a rigid fiber of ``n_particles`` touching spheres of ``diameter`` (m) and
        ``particle_mass`` (kg) each, centred at ``center`` (m), its axis at ``angle`` (rad) from the
        +y axis towards +x (Eq. 9: x_n = x_i + d [(n-1) - (N-1)/2] e_i; member 0 is the lower end,
        on the -x side when angle > 0)."""
        if member not in MEMBER_INERTIA:
            raise SceneError("member", member, "'sphere' or 'disk'")
        e = np.array([math.sin(angle), math.cos(angle)])
        s = diameter * (np.arange(n_particles) - 0.5 * (n_particles - 1))
        pos = np.asarray(center, float) + s[:, None] * e
        v = np.asarray(velocity, float)
        rel = pos - np.asarray(center, float)
        vel = v + angular_velocity * np.stack([-rel[:, 1], rel[:, 0]], axis=1)
        r = diameter / 2
        idx = self.spheres.append(pos, vel, r, particle_mass, MEMBER_INERTIA[member] * particle_mass * r**2,
                                  False, angular_velocity)
        fiber = RigidFiber(idx, v.copy(), float(angular_velocity), member)
        self.rigid_fibers.append(fiber)
        return fiber

    def add_flexible_fiber(self, positions, radius, mass, stiffness, rest_length, damping=0.0,
                           fixed=False, velocities=(0.0, 0.0), bending_stiffness=0.0,
                           bending_model="angle", spacing=None, pinned=False) -> FlexibleFiber:
        """Add a chain of spheres at ``positions`` ((N, 2), m) joined in order by N-1 linear springs
        of ``stiffness`` (N/m), ``rest_length`` (m) and ``damping`` (N s/m), each scalar or per bond;
        ``fixed`` scalar or (N,) bool; ``mass`` (kg) and ``radius`` (m) scalar or (N,).

        ``bending_stiffness`` EI (N m^2; 0: completely flexible) adds bending in the formulation
        ``bending_model`` (:data:`BENDING_MODELS`), with ``spacing`` a (m) the nominal spacing
        (default: the mean distance of consecutive ``positions``):

        - ``"angle"``: a spring of k_b = EI / a on each of the N-2 pairs of consecutive bonds, at
          rest when straight (theta0 = 0, whatever the start's shape);
        - ``"beam"``: each bond also carries a moment (:class:`Beams`, k_r = EI / a and
          k_s = 12 EI / a^3), at rest in the start's shape; the spheres turn. ``pinned`` (scalar or
          (N,) bool, only where ``fixed``): fixed spheres that still turn (a pinned end; a fixed
          sphere that is not pinned is a clamp)."""
        positions = np.atleast_2d(np.asarray(positions, float))
        r = np.broadcast_to(np.asarray(radius, float), (len(positions),))
        m = np.broadcast_to(np.asarray(mass, float), (len(positions),))
        pinned = np.broadcast_to(np.asarray(pinned, bool), (len(positions),))
        fixed_all = np.broadcast_to(np.asarray(fixed, bool), (len(positions),))
        if bending_stiffness:
            if bending_model not in BENDING_MODELS:
                raise SceneError("bending_model", bending_model, " or ".join(repr(m) for m in BENDING_MODELS))
            if not (math.isfinite(bending_stiffness) and bending_stiffness > 0):
                raise SceneError("bending_stiffness", bending_stiffness, "a positive EI in N m^2")
            if len(positions) < 3 and bending_model == "angle":
                raise SceneError("bending_stiffness", bending_stiffness, "a fiber of at least 3 spheres")
            if len(positions) < 2:
                raise SceneError("bending_stiffness", bending_stiffness, "a fiber of at least 2 spheres")
        if pinned.any() and not (bending_stiffness and bending_model == "beam"):
            raise SceneError("pinned", pinned.tolist(), "false for a fiber without beam bending "
                             "(only beam fibers' spheres turn)")
        if np.any(pinned & ~fixed_all):
            raise SceneError("pinned", pinned.tolist(), "true only where fixed is true")
        idx = self.spheres.append(positions, velocities, r, m, MEMBER_INERTIA["sphere"] * m * r**2, fixed)
        self.spheres.pinned[idx] = pinned
        b0 = self.bonds.n
        self.bonds.append(idx[:-1], idx[1:], stiffness, rest_length, damping)
        fiber = FlexibleFiber(idx, np.arange(b0, self.bonds.n))
        if bending_stiffness:
            a = float(spacing) if spacing is not None else float(
                np.linalg.norm(np.diff(positions, axis=0), axis=1).mean())
            if bending_model == "angle":
                self.bending.angles.append(idx[:-2], idx[1:-1], idx[2:], angle_stiffness(bending_stiffness, a), 0.0)
            else:
                k_r, k_s = beam_stiffness(bending_stiffness, a)
                d = np.diff(positions, axis=0)
                self.bending.beams.append(idx[:-1], idx[1:], k_r, k_s, a, np.arctan2(d[:, 1], d[:, 0]))
            fiber.bending_stiffness = float(bending_stiffness)
            fiber.bending_model = bending_model
        self.flexible_fibers.append(fiber)
        return fiber

    def add_point_load(self, sphere: int, force) -> None:
        """A constant force ``force`` (N, a 2-vector of fixed direction) on sphere ``sphere``."""
        self.point_loads._extend(sphere=np.array([int(sphere)], np.int64),
                                 force=np.asarray(force, float).reshape(1, 2))

    def add_wall(self, point, normal) -> Wall:
        n = np.asarray(normal, float)
        wall = Wall(np.asarray(point, float), n / np.linalg.norm(n))
        self.walls.append(wall)
        return wall

    def add_drum(self, center, radius, angular_velocity=0.0, ramp_time=0.0, facets=0, facet_velocity="rigid") -> Drum:
        """Set the scene's rotating drum (:class:`Drum`; one per scene) and return it."""
        self.drum = Drum(np.asarray(center, float), float(radius), float(angular_velocity), float(ramp_time),
                         int(facets), str(facet_velocity))
        return self.drum

    # -- derived quantities -------------------------------------------------------------------
    @property
    def n_spheres(self) -> int:
        return self.spheres.n

    def body_of(self) -> np.ndarray:
        """(n,) int: the rigid fiber each sphere belongs to, -1 for a sphere that moves alone."""
        body = -np.ones(self.n_spheres, np.int64)
        for b, fib in enumerate(self.rigid_fibers):
            body[fib.members] = b
        return body

    @property
    def needs_contacts(self) -> bool:
        """Whether any engine has to search for contacts: a contact law is set and something can
        touch (a wall, or sphere-sphere contacts between different bodies)."""
        if self.contact is None or self.n_spheres == 0:
            return False
        return bool(self.walls) or self.drum is not None or (self.contact.sphere_sphere and self.n_spheres > 1)

    def max_frequency(self, exact: bool | None = None) -> float:
        """Largest angular frequency omega_max (rad/s) of the linearised scene.

        Bonds: the largest eigenfrequency of M^-1 K for the bond network linearised at the current
        positions (axial k plus the geometric stiffness T/l of tensioned bonds), over the free
        spheres; exact (dense eigensolver) when ``exact`` (default for up to 500 free spheres),
        otherwise the Gershgorin bound: an upper bound, so a safe step (for a uniform chain of N
        spheres it exceeds the exact omega_max by a factor 1/sin((N-2) pi / (2(N-1))): 0.9 % at
        N = 13, 1e-5 at N = 500; a sparse eigensolver took minutes at N = 1e4, the tightly
        clustered top of a chain's spectrum).
        Contacts: sqrt(k_n / m') with m' the smallest sphere mass for walls and half of it for
        sphere-sphere contacts (one contact; the paper's "smallest period" rule).
        """
        omega2 = 0.0
        sp, b = self.spheres, self.bonds
        if b.n:
            omega2 = max(omega2, self._bond_omega2(exact))
        if self.needs_contacts:
            c = self.contact
            movable = ~sp.fixed
            m = float(sp.mass[movable].min()) if movable.any() else float(sp.mass.min())
            m_eff = m / 2 if (c.sphere_sphere and self.n_spheres > 1) else m
            omega2 = max(omega2, c.stiffness / m_eff)
            if c.tangential_stiffness > 0:
                r = sp.radius[movable] if movable.any() else sp.radius
                inert = sp.inertia[movable] if movable.any() else sp.inertia
                omega2 = max(omega2, float((c.tangential_stiffness * (1 / m + r**2 / inert)).max()))
        return math.sqrt(omega2)

    def _bond_omega2(self, exact):
        import scipy.sparse as sps

        sp, b = self.spheres, self.bonds
        n = sp.n
        d = sp.position[b.j] - sp.position[b.i]
        length = np.linalg.norm(d, axis=1)
        e = d / length[:, None]
        tension = np.maximum(b.stiffness * (length - b.rest_length), 0.0)
        g = tension / length
        # 2x2 block of each bond: k e e^T + g (I - e e^T)
        blk = (b.stiffness - g)[:, None, None] * e[:, :, None] * e[:, None, :] + g[:, None, None] * np.eye(2)
        free = ~sp.fixed
        if self.rigid_fibers:  # members of a rigid fiber: treat as free point masses (an upper bound)
            pass
        rows, cols, vals = [], [], []
        for a, c, s in ((b.i, b.i, 1.0), (b.j, b.j, 1.0), (b.i, b.j, -1.0), (b.j, b.i, -1.0)):
            for p in range(2):
                for q in range(2):
                    rows.append(2 * a + p)
                    cols.append(2 * c + q)
                    vals.append(s * blk[:, p, q])
        if self.bending.n:
            self._bending_entries(rows, cols, vals)
        beams = self.bending.beams.n > 0
        nd = 3 * n if beams else 2 * n  # with beams, the spheres' rotations are dofs 2n..3n-1
        K = sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nd, nd))
        dof = np.repeat(free, 2)
        minv = 1.0 / np.sqrt(np.repeat(sp.mass, 2))
        if beams:
            dof = np.concatenate([dof, free | sp.pinned])
            minv = np.concatenate([minv, 1.0 / np.sqrt(sp.inertia)])
        A = sps.diags(minv) @ K @ sps.diags(minv)
        A = A[dof][:, dof]
        if A.shape[0] == 0:
            return 0.0
        if exact is None:
            exact = A.shape[0] <= 1000
        if not exact:
            return float(abs(A).sum(axis=1).max())
        return float(np.linalg.eigvalsh(A.toarray()).max())

    def _bending_entries(self, rows, cols, vals):
        """Append the stiffness entries of the bending springs (:meth:`_bond_omega2`'s sparse lists):
        for an angle spring k_b g g^T with g = d theta / d(x_i, x_j, x_k), for a beam bond
        k_r g_r g_r^T + k_s l0^2 g_s g_s^T with g_r = d(phi_j - phi_i) and g_s = d sbar over
        (x_i, x_j, phi_i, phi_j), the rotation of sphere i being dof 2n + i (the Gauss-Newton part of
        the Hessian; the part (theta - theta0) d^2 theta vanishes at rest and is of the order of the
        bending strain elsewhere)."""
        x = self.spheres.position
        n = self.spheres.n
        bm = self.bending.beams
        if bm.n:
            d = x[bm.j] - x[bm.i]
            gpsi = np.stack([-d[:, 1], d[:, 0]], 1) / (d**2).sum(1)[:, None]  # d psi / d x_j
            one = np.ones(bm.n)
            # (dof index, gradient) pairs: g_r over (phi_i, phi_j); g_s over (x_i, x_j, phi_i, phi_j)
            g_r = [(2 * n + bm.i, -one), (2 * n + bm.j, one)]
            g_s = [(2 * bm.i, gpsi[:, 0]), (2 * bm.i + 1, gpsi[:, 1]), (2 * bm.j, -gpsi[:, 0]),
                   (2 * bm.j + 1, -gpsi[:, 1]), (2 * n + bm.i, 0.5 * one), (2 * n + bm.j, 0.5 * one)]
            for g, k in ((g_r, bm.bending), (g_s, bm.shear * bm.length**2)):
                for ra, ga in g:
                    for ca, gc in g:
                        rows.append(ra)
                        cols.append(ca)
                        vals.append(k * ga * gc)
        an = self.bending.angles
        if an.n:
            u = x[an.j] - x[an.i]
            w = x[an.k] - x[an.j]
            gi = np.stack([-u[:, 1], u[:, 0]], 1) / (u**2).sum(1)[:, None]
            gk = np.stack([-w[:, 1], w[:, 0]], 1) / (w**2).sum(1)[:, None]
            g = {0: gi, 1: -(gi + gk), 2: gk}
            idx = {0: an.i, 1: an.j, 2: an.k}
            for a in range(3):
                for c in range(3):
                    for p in range(2):
                        for q in range(2):
                            rows.append(2 * idx[a] + p)
                            cols.append(2 * idx[c] + q)
                            vals.append(an.stiffness * g[a][:, p] * g[c][:, q])

    def smallest_period(self) -> float:
        """2 pi / omega_max (s): the paper's "smallest period of motion" (Sec. 2.4)."""
        w = self.max_frequency()
        return math.inf if w == 0 else 2 * math.pi / w

    def stable_dt(self) -> float:
        """The stability limit (s) of the explicit integrators: the smaller of the bond network's
        omega_max dt = 2 (:meth:`max_frequency`'s bonds) and the contacts' limit
        (:meth:`contact_dt`: damped normal modes, the tangential spring, rigid bodies' own mass and
        inertia). Where bonded spheres can touch, the two act together: omega^2 = omega_bonds^2 +
        (2 / dt_contacts)^2 (the largest eigenvalue of a sum of stiffnesses is at most the sum of
        theirs, Weyl's inequality). Measured against the stability bisection in docs/speed.md."""
        w_b = math.sqrt(self._bond_omega2(None)) if self.bonds.n else 0.0
        dt_c = self.contact_dt() if self.needs_contacts else math.inf
        if w_b == 0.0:
            return dt_c
        if math.isinf(dt_c):
            return 2.0 / w_b
        bonded = np.zeros(self.n_spheres, bool)
        bonded[self.bonds.i] = bonded[self.bonds.j] = True
        if not (bonded & ~self.spheres.fixed).any():
            return min(2.0 / w_b, dt_c)
        return 2.0 / math.sqrt(w_b**2 + (2.0 / dt_c) ** 2)

    def contact_dt(self) -> float:
        """The stability limit (s) of the contact springs (the paper's one-contact rule, each body kind
        with its own modes; :func:`fiberdem.physics.contact_modes_dt` and its damped limit
        omega dt = 2 (sqrt(1 + zeta^2) - zeta)).

        A sphere that moves alone: the normal mode omega^2 = k_n / m with the dashpot's zeta =
        c / (2 sqrt(k_n m)), and the tangential spring with the sphere's rotation,
        omega^2 = k_s (1/m + r^2/I), undamped. A rigid fiber (mass M, inertia I about its centre of
        mass): its modes on (x, y, rotation) for (a) every member on one plane along its axis (normal
        and tangential springs at the contact points s_i - r_i n, in parallel) and (b) one contact at
        the member farthest from the centre, its normal at 24 directions (effective mass
        1 / (1/M + (a x n)^2 / I)). Walls and the drum take the body against an immovable surface;
        sphere-sphere contacts between different bodies the pair of two such bodies, the masses and
        inertias halved (reduced mass of equal bodies: the worst pair). ``inf`` without a contact law
        or anything movable."""
        c = self.contact
        if c is None or self.n_spheres == 0:
            return math.inf
        sp = self.spheres
        body = self.body_of()
        bodies = int((body < 0).sum()) + len(self.rigid_fibers)
        scales = []
        if self.walls or self.drum is not None:
            scales.append(1.0)
        if c.sphere_sphere and bodies > 1:
            scales.append(2.0)
        if not scales:
            return math.inf
        kn, ks, cn = float(c.stiffness), float(c.tangential_stiffness), float(c.damping)
        minv, K, C = [], [], []

        def contact(point, normal):
            """(K, C) (3, 3) of a contact at ``point`` (from the centre of mass) with ``normal``."""
            t = np.array([-normal[1], normal[0]])
            jn = np.array([normal[0], normal[1], point[0] * normal[1] - point[1] * normal[0]])
            jt = np.array([t[0], t[1], point[0] * t[1] - point[1] * t[0]])
            return kn * np.outer(jn, jn) + ks * np.outer(jt, jt), cn * np.outer(jn, jn)

        alone = (body < 0) & ~sp.fixed
        if alone.any():  # one sphere's modes depend on (m, r, I) only
            for m, r, inert in np.unique(np.stack([sp.mass[alone], sp.radius[alone], sp.inertia[alone]], 1), axis=0):
                k, d = contact((0.0, -r), (0.0, 1.0))
                minv.append([1 / m, 1 / m, 1 / inert]), K.append(k), C.append(d)
        seen = set()
        for fib in self.rigid_fibers:
            mem = fib.members
            if sp.fixed[mem].all():
                continue
            M, inert = fib.mass(sp), fib.inertia(sp)
            s = sp.position[mem] - fib.center(sp)
            r = sp.radius[mem]
            shape = (M, inert, tuple(np.round(np.sort(np.linalg.norm(s, axis=1) + r), 12)))
            if shape in seen:  # a fiber of the same mass, inertia and shape: the same modes
                continue
            seen.add(shape)
            u = np.linalg.svd(s)[2][0] if len(mem) > 1 else np.array([1.0, 0.0])
            for sign in (1.0, -1.0):  # (a) lying on a plane along its axis, either side
                n = sign * np.array([-u[1], u[0]])
                k = np.zeros((3, 3))
                d = np.zeros((3, 3))
                for q in range(len(mem)):
                    kq, dq = contact(s[q] - r[q] * n, n)
                    k += kq
                    d += dq
                minv.append([1 / M, 1 / M, 1 / inert]), K.append(k), C.append(d)
            far = int(np.argmax(np.linalg.norm(s, axis=1) + r))
            for phi in np.linspace(0.0, 2 * math.pi, 24, endpoint=False):  # (b) one contact at its far end
                n = np.array([math.cos(phi), math.sin(phi)])
                k, d = contact(s[far] - r[far] * n, n)
                minv.append([1 / M, 1 / M, 1 / inert]), K.append(k), C.append(d)
        if not minv:
            return math.inf
        minv, K, C = np.array(minv), np.array(K), np.array(C)
        return float(min(physics.contact_modes_dt(f * minv, K, C).min() for f in scales))

    def energy(self, x, v, w=None, angle=None) -> np.ndarray:
        """Mechanical energy (J) of recorded states of this scene, whichever engine recorded them.

        ``E = sum_free (m |v|^2 + I w^2) / 2 + sum_bonds k (l - l0)^2 / 2 + sum_walls k_n alpha^2 / 2
        + sum_angles k_b (theta - theta0)^2 / 2 - sum_loads F . x
        - sum_free m g . x``: kinetic energy of the free spheres (members of a rigid fiber summed
        this way give the fiber's own kinetic energy, Eq. 10-11), bond springs, normal springs of
        sphere-wall contacts (overlap alpha > 0) and gravity (zero at x = 0). Sphere-sphere contact
        springs are not included; dashpot and friction losses are not energy. ``x`` (n_rec, n, 2) m,
        ``v`` (n_rec, n, 2) m/s, ``w`` (n_rec, n) rad/s or None (no rotation); returns (n_rec,).
        A scene with beam bonds adds their energy (:func:`fiberdem.physics.beam_energy`), which needs
        the spheres' orientations ``angle`` (n_rec, n) rad, and the spin of pinned spheres."""
        sp, b = self.spheres, self.bonds
        free = ~sp.fixed
        x, v = np.asarray(x, float), np.asarray(v, float)
        e = 0.5 * (sp.mass[None, free, None] * v[:, free, :] ** 2).sum((1, 2))
        if w is not None:
            turns = free | sp.pinned
            e = e + 0.5 * (sp.inertia[None, turns] * np.asarray(w, float)[:, turns] ** 2).sum(1)
        bm = self.bending.beams
        if bm.n:
            if angle is None:
                raise ValueError("the energy of a scene with beam bonds needs the spheres' orientations (angle)")
            phi = np.asarray(angle, float)
            d = x[:, bm.j, :] - x[:, bm.i, :]
            rel = bm.rest_direction[None, :] - np.arctan2(d[..., 1], d[..., 0])
            wrap = lambda a: np.arctan2(np.sin(a), np.cos(a))  # noqa: E731
            sbar = 0.5 * (wrap(phi[:, bm.i] + rel) + wrap(phi[:, bm.j] + rel))
            dphi = phi[:, bm.j] - phi[:, bm.i]
            e = e + 0.5 * (bm.bending[None, :] * dphi**2 + (bm.shear * bm.length**2)[None, :] * sbar**2).sum(1)
        if b.n:
            length = np.linalg.norm(x[:, b.j, :] - x[:, b.i, :], axis=2)
            e = e + 0.5 * (b.stiffness[None, :] * (length - b.rest_length[None, :]) ** 2).sum(1)
        an = self.bending.angles
        if an.n:
            u = x[:, an.j, :] - x[:, an.i, :]
            w = x[:, an.k, :] - x[:, an.j, :]
            theta = np.arctan2(u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0], (u * w).sum(2))
            e = e + 0.5 * (an.stiffness[None, :] * (theta - an.rest_angle[None, :]) ** 2).sum(1)
        if self.contact is not None and self.walls:
            for wall in self.walls:
                overlap = sp.radius[None, :] - (x - wall.point) @ wall.normal
                e = e + 0.5 * self.contact.stiffness * (np.maximum(overlap, 0.0) ** 2).sum(1)
        if self.contact is not None and self.drum is not None:
            overlap = self.drum.overlaps(x, sp.radius)
            e = e + 0.5 * self.contact.stiffness * (np.maximum(overlap, 0.0) ** 2).sum(1)
        if self.gravity is not None:
            e = e - (sp.mass[None, free] * (x[:, free, :] @ np.asarray(self.gravity, float))).sum(1)
        pl = self.point_loads
        if pl.n:
            e = e - (x[:, pl.sphere, :] * pl.force[None]).sum((1, 2))
        return e

    def resolve_dt(self, dt: float | None = None, dt_fraction: float | None = None,
                   check: bool = True) -> float:
        """The time step (s): ``dt`` if given, else ``dt_fraction`` times :meth:`smallest_period`
        (the paper uses 1/10). With ``check``, a step beyond :meth:`stable_dt` is refused."""
        w = self.max_frequency()
        t_min = math.inf if w == 0 else 2 * math.pi / w
        limit = self.stable_dt() if check else math.inf
        if dt is not None:
            return check_dt(dt, limit if check else math.inf)
        if dt_fraction is None:
            dt_fraction = 0.1
        if not (math.isfinite(dt_fraction) and dt_fraction > 0):
            raise SceneError("dt_fraction", dt_fraction, "a positive fraction of the smallest period")
        if not math.isfinite(t_min):
            raise SceneError("dt_fraction", dt_fraction, "a scene with a finite smallest period",
                             "this scene has no springs or contacts: give dt explicitly")
        max_frac = limit / t_min
        if check and dt_fraction > max_frac:
            raise SceneError("dt_fraction", dt_fraction, f"0 < dt_fraction <= {max_frac:.4g} "
                             "(stable_dt over the smallest period: 1/pi where omega_max dt = 2 sets the limit)",
                             f"use dt_fraction <= {max_frac:.4g}")
        return float(dt_fraction * t_min)

    # -- plain data -----------------------------------------------------------------------------
    def _home(self, name: str):
        obj = self
        for attr in HOMES[name]:
            obj = getattr(obj, attr)
        return obj

    def to_dict(self) -> dict:
        """The scene as plain data (lists, floats, ints, bools, strings: ready for TOML and JSON),
        every number exact, so that :meth:`from_dict` gives back identical arrays. The keys, their
        order, units and which are left out at their default are :data:`SCENE`'s (docs/scene-files.md
        lists them)."""
        out = {}
        for top in SCENE:
            value = self._home(top.name)
            if top.store == "columns":
                plain = [{key.name: key.plain(getattr(value, key.name)[k]) for key in top.fields}
                         for k in range(value.n)]
                value = [_written(top.fields, row) for row in plain]
            elif top.store == "rows":
                value = [_written(top.fields, {key.name: key.plain(getattr(item, key.name)) for key in top.fields})
                         for item in value]
            elif top.store == "one":
                value = None if value is None else _written(
                    top.fields, {key.name: key.plain(getattr(value, key.name)) for key in top.fields})
            else:
                value = top.plain(value)
            out[top.name] = value
        return _written(SCENE, out)

    @classmethod
    def from_dict(cls, data: dict) -> Scene:
        """The scene of :meth:`to_dict`'s data. Optional entries take the defaults of :data:`SCENE`
        (sphere ``velocity`` (0, 0), ``inertia`` 2/5 m r^2, ...; every list empty). Unknown keys and
        missing required ones raise :class:`SceneError`; the values are checked by :meth:`validate`
        (scene files are checked key by key by :mod:`fiberdem.scenefile`)."""
        _known("", data, SCENE)
        parts = {}
        for top in SCENE:
            given = data.get(top.name, top.default)
            if top.store == "columns":
                rows = list(given or ())
                for k, row in enumerate(rows):
                    _known(f"{top.name}[{k}].", row, top.fields)
                cols = {key.name: key.array([_given(f"{top.name}[{k}].", row, key) for k, row in enumerate(rows)])
                        for key in top.fields}
                parts[top.name] = top.holder(**cols)
            elif top.store == "rows":
                items = []
                for k, row in enumerate(given or ()):
                    _known(f"{top.name}[{k}].", row, top.fields)
                    items.append(top.holder(**{key.name: key.attribute(_given(f"{top.name}[{k}].", row, key))
                                               for key in top.fields}))
                parts[top.name] = items
            elif top.store == "one":
                if given is not None:
                    _known(f"{top.name}.", given, top.fields)
                    given = top.holder(**{key.name: key.attribute(_given(f"{top.name}.", given, key))
                                          for key in top.fields})
                parts[top.name] = given
            else:
                parts[top.name] = top.attribute(given)
        bending = Bending(parts.pop("angles"), parts.pop("beams"))
        return cls(bending=bending, **parts)

    # -- validation ---------------------------------------------------------------------------
    def validate(self) -> Scene:
        """Check every field; raise :class:`~fiberdem.errors.SceneError` naming the first bad one."""
        sp = self.spheres
        n = sp.n
        if n == 0:
            raise SceneError("spheres", 0, "at least one sphere")
        _vec2("spheres.position", sp.position, n)
        _vec2("spheres.velocity", sp.velocity, n)
        for name in ("radius", "mass", "inertia"):
            a = getattr(sp, name)
            if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
                bad = a[~(np.isfinite(a) & (a > 0))][:1]
                raise SceneError(f"spheres.{name}", bad.tolist() or a.shape, "positive finite values")
        if not np.all(np.isfinite(sp.angular_velocity)):
            raise SceneError("spheres.angular_velocity", "non-finite", "finite values")
        for name in ("fixed", "pinned"):  # the kernels read them as booleans: another dtype is not one
            a = np.asarray(getattr(sp, name))
            if a.shape != (n,) or a.dtype != np.bool_:
                raise SceneError(f"spheres.{name}", f"an array of {a.dtype} of shape {a.shape}",
                                 f"a bool array of shape ({n},)")
        b = self.bonds
        if b.n:
            if np.any((b.i < 0) | (b.i >= n) | (b.j < 0) | (b.j >= n) | (b.i == b.j)):
                raise SceneError("bonds.i/j", "out-of-range index", f"indices of two different spheres in 0..{n - 1}")
            for name in ("stiffness", "rest_length"):
                a = getattr(b, name)
                if not np.all(np.isfinite(a)) or np.any(a <= 0):
                    raise SceneError(f"bonds.{name}", float(a[~(np.isfinite(a) & (a > 0))][0]), "positive finite values")
            if not np.all(np.isfinite(b.damping)) or np.any(b.damping < 0):
                raise SceneError("bonds.damping", float(b.damping.min()), "finite values >= 0")
            dist = np.linalg.norm(sp.position[b.j] - sp.position[b.i], axis=1)
            if np.any(dist == 0):
                raise SceneError("bonds", "coincident sphere centres", "bonded spheres at distinct positions")
        self._validate_bending()
        body = self.body_of()
        for k, fib in enumerate(self.rigid_fibers):
            if fib.member not in MEMBER_INERTIA:
                raise SceneError(f"rigid_fibers[{k}].member", fib.member, "'sphere' or 'disk'")
            if len(fib.members) < 1:
                raise SceneError(f"rigid_fibers[{k}].members", 0, "at least one member sphere")
            if np.any(sp.fixed[fib.members]):
                raise SceneError(f"rigid_fibers[{k}]", "a fixed member", "free member spheres")
        if len(self.rigid_fibers) and np.bincount(body[body >= 0]).sum() != sum(len(f.members) for f in self.rigid_fibers):
            raise SceneError("rigid_fibers", "overlapping member lists", "each sphere in at most one rigid fiber")
        if b.n and self.rigid_fibers and np.any((body[b.i] >= 0) | (body[b.j] >= 0)):
            raise SceneError("bonds", "a bond to a rigid fiber member", "bonds between free spheres only")
        for k, w in enumerate(self.walls):
            _vec2(f"walls[{k}].point", w.point)
            _vec2(f"walls[{k}].normal", w.normal)
            if abs(np.linalg.norm(w.normal) - 1) > 1e-12:
                raise SceneError(f"walls[{k}].normal", w.normal.tolist(), "a unit vector")
        if self.drum is not None:
            self._validate_drum()
        if self.gravity is not None:
            self.gravity = _vec2("gravity", self.gravity)
        c = self.contact
        if c is not None:
            if not (math.isfinite(c.stiffness) and c.stiffness > 0):
                raise SceneError("contact.stiffness", c.stiffness, "a positive stiffness in N/m")
            for name in ("damping", "tangential_stiffness", "friction"):
                v = getattr(c, name)
                if not (math.isfinite(v) and v >= 0):
                    raise SceneError(f"contact.{name}", v, "a finite value >= 0")
            if c.tensile not in ("tail", "cutoff"):
                raise SceneError("contact.tensile", c.tensile, "'tail' or 'cutoff'")
            if c.friction_limit not in FRICTION_LIMITS:
                raise SceneError("contact.friction_limit", c.friction_limit, "'absolute' or 'compressive'")
            if c.lever_arm not in LEVER_ARMS:
                raise SceneError("contact.lever_arm", c.lever_arm, "one of " + ", ".join(map(repr, LEVER_ARMS)))
            if c.history not in HISTORY_TURNS:
                raise SceneError("contact.history", c.history, "one of " + ", ".join(map(repr, HISTORY_TURNS)))
            if c.friction > 0 and c.tangential_stiffness == 0:
                raise SceneError("contact.friction", c.friction,
                                 "0 while contact.tangential_stiffness = 0 (Eq. 8's friction acts through the "
                                 "tangential spring)", "set contact.tangential_stiffness > 0 (the paper: k_s = k_n) "
                                 "or friction = 0")
        return self

    def _validate_drum(self) -> None:
        d = self.drum
        d.center = _vec2("drum.center", d.center)
        sp = self.spheres
        r_max = float(sp.radius.max()) if sp.n else 0.0
        if not (math.isfinite(d.radius) and d.radius > r_max and d.radius <= 1e6):
            raise SceneError("drum.radius", d.radius, f"a radius > the largest sphere's ({r_max:.6g} m) and <= 1e6 m")
        if not (math.isfinite(d.angular_velocity) and abs(d.angular_velocity) <= 1e6):
            raise SceneError("drum.angular_velocity", d.angular_velocity, "a number of rad/s within +-1e6")
        if not (math.isfinite(d.ramp_time) and 0 <= d.ramp_time <= 1e6):
            raise SceneError("drum.ramp_time", d.ramp_time, "a time >= 0 and <= 1e6 s (0: turning from the start)")
        if not (isinstance(d.facets, (int, np.integer)) and (d.facets == 0 or 3 <= d.facets <= 100000)):
            raise SceneError("drum.facets", d.facets, "0 (the exact circle) or an integer from 3 to 100000")
        if d.facet_velocity not in ("rigid", "along-face"):
            raise SceneError("drum.facet_velocity", d.facet_velocity, "'rigid' or 'along-face'")
        if self.contact is None:
            raise SceneError("drum", "a drum without a contact law", "a scene with a contact law ([contact])",
                             "set the contact law: the drum acts through it")
        if sp.n:
            # inside, or pressed into the wall by at most half its radius (a sphere resting on it)
            reach = np.linalg.norm(sp.position - d.center, axis=1) + sp.radius - d.radius
            if d.facets:
                reach = np.maximum(reach, d.overlaps(sp.position, sp.radius))
            over = reach / sp.radius
            out = int(np.argmax(over))
            if over[out] > 0.5:
                raise SceneError(f"spheres[{out}].position", sp.position[out].tolist(),
                                 f"a sphere inside the drum at the start (|x - drum.center| + r - drum.radius <= r / 2, "
                                 f"drum.radius = {d.radius:.6g} m; here {over[out]:.3g} r)")

    def _validate_bending(self) -> None:
        n = self.spheres.n
        pl = self.point_loads
        if pl.n:
            if np.any((pl.sphere < 0) | (pl.sphere >= n)):
                raise SceneError("point_loads.sphere", pl.sphere.tolist(), f"sphere indices in 0..{n - 1}")
            if pl.force.shape != (pl.n, 2) or not np.all(np.isfinite(pl.force)):
                raise SceneError("point_loads.force", pl.force.tolist(), "finite 2-vectors (N)")
            if self.rigid_fibers and np.any(self.body_of()[pl.sphere] >= 0):
                raise SceneError("point_loads.sphere", pl.sphere.tolist(), "spheres of no rigid fiber")
        if not (isinstance(self.drag, (int, float, np.floating)) and math.isfinite(self.drag) and self.drag >= 0):
            raise SceneError("drag", self.drag, "a drag rate >= 0 (1/s)")
        an = self.bending.angles
        if an.n:
            idx = np.stack([an.i, an.j, an.k])
            if np.any((idx < 0) | (idx >= n)) or np.any((an.i == an.j) | (an.j == an.k) | (an.i == an.k)):
                raise SceneError("angles.i/j/k", "out-of-range or repeated index",
                                 f"three different sphere indices in 0..{n - 1}")
            if not np.all(np.isfinite(an.stiffness)) or np.any(an.stiffness <= 0):
                raise SceneError("angles.stiffness", float(an.stiffness.min()), "positive finite values (N m)")
            if not np.all(np.isfinite(an.rest_angle)) or np.any(np.abs(an.rest_angle) > math.pi):
                raise SceneError("angles.rest_angle", float(np.abs(an.rest_angle).max()), "finite angles in [-pi, pi]")
            if self.rigid_fibers and np.any(self.body_of()[idx] >= 0):
                raise SceneError("angles", "an angle spring on a rigid fiber member", "free spheres only")
        bm = self.bending.beams
        sp = self.spheres
        if sp.angle.shape != (n,) or not np.all(np.isfinite(sp.angle)):
            raise SceneError("spheres.angle", sp.angle.shape, f"({n},) finite orientations in rad")
        if sp.pinned.shape != (n,):
            raise SceneError("spheres.pinned", sp.pinned.shape, f"({n},) bool")
        if np.any(sp.pinned & ~sp.fixed):
            raise SceneError("spheres.pinned", np.flatnonzero(sp.pinned & ~sp.fixed).tolist(),
                             "pinned only where fixed (fixed position, free rotation)")
        if bm.n:
            idx = np.stack([bm.i, bm.j])
            if np.any((idx < 0) | (idx >= n)) or np.any(bm.i == bm.j):
                raise SceneError("beams.i/j", "out-of-range or repeated index",
                                 f"two different sphere indices in 0..{n - 1}")
            for name in ("bending", "shear", "length"):
                a = getattr(bm, name)
                if not np.all(np.isfinite(a)) or np.any(a <= 0):
                    raise SceneError(f"beams.{name}", float(a[~(np.isfinite(a) & (a > 0))][0]), "positive finite values")
            if not np.all(np.isfinite(bm.rest_direction)):
                raise SceneError("beams.rest_direction", "non-finite", "finite angles in rad")
            if self.rigid_fibers and np.any(self.body_of()[idx] >= 0):
                raise SceneError("beams", "a beam bond on a rigid fiber member", "free spheres only")
        if sp.pinned.any():
            on_beam = np.zeros(n, bool)
            on_beam[bm.i] = True
            on_beam[bm.j] = True
            if np.any(sp.pinned & ~on_beam):
                raise SceneError("spheres.pinned", np.flatnonzero(sp.pinned & ~on_beam).tolist(),
                                 "pinned only on spheres of beam bonds (only those turn under a moment)")
        for k, f in enumerate(self.flexible_fibers):
            if f.bending_model is not None and f.bending_model not in BENDING_MODELS:
                raise SceneError(f"flexible_fibers[{k}].bending_model", f.bending_model,
                                 " or ".join(repr(m) for m in BENDING_MODELS))
