"""Many-fiber scenes from a seed: K straight fibers of M spheres placed without overlap in a box or in
the scene's drum, reproducibly (the same seed gives the same scene, bit for bit).

Each fiber is built by the scene's own builders (:meth:`fiberdem.scene.Scene.add_flexible_fiber`,
:meth:`fiberdem.scene.Scene.add_rigid_fiber`); this module only chooses where they go.

Placement is random sequential addition (RSA): fiber k draws a centre uniformly in the sampling
rectangle (the box, or the square around the drum) and an axis angle (uniform in [0, pi) unless
fixed), and is accepted when every one of its spheres is

- inside the region: x - r > lo and x + r < hi in each axis of the box, and
  :meth:`fiberdem.scene.Drum.overlaps` < 0 for the drum (the exact circle or its polygon);
- clear of every wall of the scene: (x - p) . n > r;
- clear of every sphere already in the scene (the scene's own and the fibers placed before):
  |x_i - x_j| > r_i + r_j;

each inequality with the margin ``clearance`` (m) plus :data:`SEPARATION_RTOL` of the radii, so that
no pair touches at the start (engines differ on a contact at zero overlap). A fiber that finds no
place in ``max_attempts`` draws ends the placement with a :class:`GenerateError` naming ``n_fibers``:
RSA jams well below close packing (disks at an area fraction of 0.547, Feder 1980; elongated bodies
lower), so a dense pile is made by letting a loose one settle.

Draws, in order, from ``numpy.random.default_rng(seed)``: every fiber's number of spheres (when
``n_particles_max`` is given), then per attempt the centre (x, then y) and the angle (when random).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .scene import BENDING_MODELS, MEMBER_INERTIA, Scene

#: The kinds of fiber the generator builds.
KINDS = ("flexible", "rigid")

#: Gaps between different fibers' spheres, and between a sphere and a wall or the region's edge, exceed
#: this fraction of the radii (plus ``clearance``): no pair touches at the start.
SEPARATION_RTOL = 1e-9

#: Default number of draws a fiber may take before the placement gives up.
MAX_ATTEMPTS = 1000


class GenerateError(ParameterError):
    """A generator parameter out of range, or fibers that do not fit (``name`` is the parameter)."""

    def __init__(self, name: str, value, allowed: str, hint: str = ""):
        self.hint = hint
        super().__init__(name, value, allowed, hint)


@dataclass
class Placement:
    """What :func:`add_fibers` placed: the fibers (the builders' objects), each one's centre (K, 2) m,
    axis angle (K,) rad from +y towards +x, number of spheres (K,), and the draws it took (K,)."""

    fibers: list
    centers: np.ndarray
    angles: np.ndarray
    n_particles: np.ndarray
    attempts: np.ndarray


def _positive(name, v):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
        raise GenerateError(name, v, "a finite number > 0")
    return float(v)


def _int(name, v, low):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise GenerateError(name, v, f"an integer >= {low}")
    return int(v)


def chain_positions(center, angle: float, n: int, spacing: float) -> np.ndarray:
    """(n, 2) m: the centres of a straight chain of ``n`` spheres ``spacing`` apart, centred at
    ``center`` with its axis e = (sin angle, cos angle) (Eq. 9: x_k = c + a [k - (n - 1)/2] e, the
    rigid builder's arithmetic)."""
    e = np.array([math.sin(angle), math.cos(angle)])
    s = spacing * (np.arange(n) - 0.5 * (n - 1))
    return np.asarray(center, float) + s[:, None] * e


def _region(scene: Scene, box):
    """(lo, hi) of the sampling rectangle, and the box (or None)."""
    if box is not None:
        try:
            lo, hi = (np.asarray(c, float).reshape(2) for c in box)
        except (TypeError, ValueError):
            raise GenerateError("box", box, "two corners [[x0, y0], [x1, y1]] (m)") from None
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
            raise GenerateError("box", np.asarray(box, float).tolist(), "corners [x0, y0], [x1, y1] with x1 > x0 and "
                                "y1 > y0 (m)")
        lo_s, hi_s = lo.copy(), hi.copy()
        if scene.drum is not None:  # both: inside the box and inside the drum
            c, radius = np.asarray(scene.drum.center, float), scene.drum.radius
            lo_s, hi_s = np.maximum(lo, c - radius), np.minimum(hi, c + radius)
            if not (hi_s > lo_s).all():
                raise GenerateError("box", [lo.tolist(), hi.tolist()], f"a box that meets the drum (centre "
                                    f"{c.tolist()}, radius {radius:g} m)")
        return lo_s, hi_s, (lo, hi)
    if scene.drum is None:
        raise GenerateError("box", None, "two corners [[x0, y0], [x1, y1]] (m): required when the scene has no drum")
    c, radius = np.asarray(scene.drum.center, float), scene.drum.radius
    return c - radius, c + radius, None


def _region_area(scene: Scene, lo, hi, box) -> float:
    area = float(np.prod(hi - lo))
    if scene.drum is not None:
        n = scene.drum.facets
        drum = math.pi * scene.drum.radius**2 if n == 0 else 0.5 * n * scene.drum.radius**2 * math.sin(2 * math.pi / n)
        area = min(area, drum)
    return area


def add_fibers(scene: Scene, n_fibers: int, n_particles: int, diameter: float, particle_mass: float, *,
               kind: str = "flexible", spacing: float | None = None, n_particles_max: int | None = None,
               angle: float | None = None, seed: int = 0, box=None, stiffness: float | None = None,
               rest_length: float | None = None, damping: float = 0.0, bending_stiffness: float = 0.0,
               bending_model: str = "angle", velocity=(0.0, 0.0), member: str = "sphere",
               clearance: float = 0.0, max_attempts: int = MAX_ATTEMPTS) -> Placement:
    """Add ``n_fibers`` straight fibers to ``scene``, placed without overlap (module docstring).

    Parameters
    ----------
    n_fibers : K >= 1
    n_particles : M, spheres per fiber (>= 2 flexible, >= 1 rigid); with ``n_particles_max`` the
        smallest, each fiber's count drawn uniformly from n_particles .. n_particles_max
    diameter : m, sphere diameter d (radius d / 2)
    particle_mass : kg, mass of each sphere
    kind : ``"flexible"`` (a chain of springs, :meth:`Scene.add_flexible_fiber`) or ``"rigid"``
        (:meth:`Scene.add_rigid_fiber`)
    spacing : m, centre distance a of neighbours: d (touching, the default) or less (overlapping);
        a rigid fiber's spheres touch (a = d, Eq. 9)
    angle : rad, the axis from +y towards +x (Eq. 9's e = (sin, cos)); None: uniform in [0, pi)
    seed : the seed of ``numpy.random.default_rng``
    box : ((x0, y0), (x1, y1)) m, the region's corners; None: the scene's drum (required then)
    stiffness, rest_length, damping : N/m, m, N s/m of every bond (flexible; rest length default a)
    bending_stiffness, bending_model : EI (N m^2) in the ``"angle"`` or ``"beam"`` formulation
        (flexible; 0: completely flexible)
    velocity : m/s, initial velocity of every sphere
    member : rigid: ``"sphere"`` or ``"disk"`` inertia of the members
    clearance : m, the smallest gap between different fibers' spheres, and to walls and edges
    max_attempts : draws a fiber may take before the placement gives up
    """
    if kind not in KINDS:
        raise GenerateError("kind", kind, " or ".join(repr(k) for k in KINDS))
    k_fibers = _int("n_fibers", n_fibers, 1)
    m_lo = _int("n_particles", n_particles, 2 if kind == "flexible" else 1)
    m_hi = m_lo if n_particles_max is None else _int("n_particles_max", n_particles_max, m_lo)
    d = _positive("diameter", diameter)
    mass = _positive("particle_mass", particle_mass)
    a = d if spacing is None else _positive("spacing", spacing)
    if a > d * (1 + 1e-12):
        raise GenerateError("spacing", spacing, f"0 < spacing <= diameter = {d:g} m (neighbours touch or overlap)")
    if kind == "rigid" and a != d:
        raise GenerateError("spacing", spacing, f"the diameter {d:g} m for a rigid fiber (its spheres touch, Eq. 9)")
    if kind == "flexible":
        k_bond = _positive("stiffness", stiffness)
        l0 = a if rest_length is None else _positive("rest_length", rest_length)
        if bending_stiffness:
            if bending_model not in BENDING_MODELS:
                raise GenerateError("bending_model", bending_model, " or ".join(repr(m) for m in BENDING_MODELS))
            if bending_model == "angle" and m_lo < 3:
                raise GenerateError("n_particles", m_lo, "at least 3 for angle bending (or bending_model = 'beam')")
    elif member not in MEMBER_INERTIA:
        raise GenerateError("member", member, " or ".join(repr(m) for m in MEMBER_INERTIA))
    if angle is not None and not math.isfinite(angle):
        raise GenerateError("angle", angle, "a finite angle (rad), or None for random orientations")
    gap = float(clearance)
    if not (math.isfinite(gap) and gap >= 0):
        raise GenerateError("clearance", clearance, "a gap >= 0 (m)")
    tries = _int("max_attempts", max_attempts, 1)
    rng = np.random.default_rng(_int("seed", seed, 0))
    r = d / 2
    lo, hi, the_box = _region(scene, box)

    counts = rng.integers(m_lo, m_hi + 1, size=k_fibers) if m_hi > m_lo else np.full(k_fibers, m_lo)
    # what can never fit: a fiber longer than the region allows, or more area than the region has
    longest = (int(counts.max()) - 1) * a + d + 2 * gap
    span = hi - lo
    if angle is None:
        reach = float(np.hypot(*span))
    else:
        e = np.abs([math.sin(angle), math.cos(angle)])
        reach = float(min(span[i] / e[i] if e[i] > 0 else math.inf for i in range(2)))
    if scene.drum is not None:
        reach = min(reach, 2 * scene.drum.radius)
    if longest > reach:
        name = "n_particles_max" if m_hi > m_lo else "n_particles"
        raise GenerateError(name, int(counts.max()), f"a fiber that fits the region: its length {longest:.4g} m "
                            f"((M - 1) spacing + diameter) exceeds {reach:.4g} m",
                            "use shorter fibers or a larger region")
    capsule = float(((counts - 1) * a * d + math.pi * r * r).sum())
    area = _region_area(scene, lo, hi, the_box)
    if capsule > area:
        raise GenerateError("n_fibers", k_fibers, f"fibers that fit the region: these cover {capsule:.4g} m^2, the "
                            f"region has {area:.4g} m^2", "use fewer or shorter fibers, or a larger region")

    sp = scene.spheres
    placed = _Placed(longest)
    if sp.n:
        placed.add(sp.position.copy(), sp.radius.copy())
    walls = [(np.asarray(w.point, float), np.asarray(w.normal, float)) for w in scene.walls]
    sample_lo, sample_hi = lo + r, hi - r
    if not (sample_hi > sample_lo).all():
        raise GenerateError("diameter", d, f"spheres smaller than the region ({span.tolist()} m)")
    centers, angles, used = np.zeros((k_fibers, 2)), np.zeros(k_fibers), np.zeros(k_fibers, np.int64)
    fibers = []
    for k in range(k_fibers):
        m = int(counts[k])
        for attempt in range(1, tries + 1):
            c = np.array([rng.uniform(sample_lo[0], sample_hi[0]), rng.uniform(sample_lo[1], sample_hi[1])])
            th = float(rng.uniform(0.0, math.pi)) if angle is None else float(angle)
            x = chain_positions(c, th, m, a)
            if _fits(scene, x, r, gap, the_box, walls, placed):
                break
        else:
            covered = float(sum(((counts[:k] - 1) * a * d + math.pi * r * r)))
            raise GenerateError("n_fibers", k_fibers, f"at most {k} fibers here: random sequential placement found "
                                f"no place for fiber {k} in {tries} attempts (the {k} placed cover "
                                f"{covered / area:.3g} of the region's area)",
                                "use fewer or shorter fibers, a larger region, or more max_attempts")
        centers[k], angles[k], used[k] = c, th, attempt
        placed.add(x, np.full(m, r))
        if kind == "rigid":
            fibers.append(scene.add_rigid_fiber(c, th, m, d, mass, velocity=velocity, member=member))
        else:
            fibers.append(scene.add_flexible_fiber(x, r, mass, k_bond, l0, damping, velocities=velocity,
                                                   bending_stiffness=bending_stiffness,
                                                   bending_model=bending_model, spacing=a))
    return Placement(fibers, centers, angles, counts.astype(np.int64), used)


class _Placed:
    """The placed groups of spheres (the scene's own, then each fiber), each with its bounding box and
    its largest radius, binned by bounding box into square cells of side ``cell`` (m), so that a
    candidate meets only the groups of the cells near it: placing K fibers costs O(K), not O(K^2).
    A group wider than a few cells (the scene's own spheres) is met by every candidate."""

    WIDE = 4  # cells per axis beyond which a group is met by every candidate

    def __init__(self, cell: float):
        self.cell = float(cell)
        self.x, self.r, self.boxes, self.r_max = [], [], [], []
        self.grid: dict = {}
        self.wide: list = []
        self.reach_r = 0.0  # the largest radius of all groups

    def _cells(self, lo0, lo1, hi0, hi1):
        h = self.cell
        return range(math.floor(lo0 / h), math.floor(hi0 / h) + 1), range(math.floor(lo1 / h), math.floor(hi1 / h) + 1)

    def add(self, x: np.ndarray, r: np.ndarray) -> None:
        q = len(self.x)
        b = (x - r[:, None]).min(0).tolist() + (x + r[:, None]).max(0).tolist()
        self.x.append(x)
        self.r.append(r)
        self.boxes.append(b)
        self.r_max.append(float(r.max()))
        self.reach_r = max(self.reach_r, self.r_max[-1])
        ci, cj = self._cells(*b)
        if len(ci) > self.WIDE or len(cj) > self.WIDE:
            self.wide.append(q)
            return
        for i in ci:
            for j in cj:
                self.grid.setdefault((i, j), []).append(q)

    def near(self, lo, hi, reach: float) -> list:
        """Indices (ascending) of the groups that may lie within ``reach`` (m) of the box [lo, hi]: every
        group whose bounding box widened by ``reach`` meets the box (and some beyond: the caller tests each)."""
        reach = reach + 1e-6 * self.cell  # wider than any rounding of the caller's own test
        ci, cj = self._cells(lo[0] - reach, lo[1] - reach, hi[0] + reach, hi[1] + reach)
        found = set(self.wide)
        for i in ci:
            for j in cj:
                found.update(self.grid.get((i, j), ()))
        return sorted(found)


def _fits(scene, x, r, gap, box, walls, placed: _Placed) -> bool:
    """Whether spheres of radius ``r`` at ``x`` ((m, 2) m) are inside the region, clear of the walls
    and of every placed group, each by more than ``gap`` + :data:`SEPARATION_RTOL` of the radii."""
    margin = gap + SEPARATION_RTOL * r
    if box is not None:
        lo, hi = box
        if ((x - r - margin <= lo) | (x + r + margin >= hi)).any():
            return False
    if scene.drum is not None and (scene.drum.overlaps(x, np.full(len(x), r)) >= -margin).any():
        return False
    for p, n in walls:
        if ((x - p) @ n <= r + margin).any():
            return False
    lo_x, hi_x = x.min(0) - r, x.max(0) + r
    for q in placed.near(lo_x, hi_x, gap + placed.reach_r * (1 + 2 * SEPARATION_RTOL)):
        b, xs, rs = placed.boxes[q], placed.x[q], placed.r[q]
        reach = gap + placed.r_max[q] * (1 + 2 * SEPARATION_RTOL)
        if b[0] - reach > hi_x[0] or b[2] + reach < lo_x[0] or b[1] - reach > hi_x[1] or b[3] + reach < lo_x[1]:
            continue
        dist = np.linalg.norm(x[:, None, :] - xs[None, :, :], axis=-1)
        if (dist <= r + rs[None, :] + gap + SEPARATION_RTOL * (r + rs[None, :])).any():
            return False
    return True


__all__ = ["KINDS", "MAX_ATTEMPTS", "SEPARATION_RTOL", "GenerateError", "Placement", "add_fibers", "chain_positions"]
