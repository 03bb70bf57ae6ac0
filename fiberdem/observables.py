"""Observables of a recorded run that need no trajectory agreement: functions of the recorded states
of a :class:`fiberdem.engines.base.RunResult` (``t`` (n_rec,), ``x`` and ``v`` (n_rec, n, 2), ``w``
(n_rec, n)) and its :class:`fiberdem.scene.Scene`, whichever engine recorded them. Each returns one
value per record (arrays (n_rec,) or (n_rec, K)), in SI units.

- :func:`kinetic_energy`: translation and rotation, sum (m |v|^2 + I w^2) / 2 (J) over the spheres that
  move, with the scene's inertia (the rotational part of the spheres that turn: moving, or pinned); the
  members of a rigid fiber summed this way give the fiber's own kinetic energy (Eq. 10-11);
- :func:`center_of_mass_height`: the height (m) of the moving spheres' centre of mass, along -g/|g|
  (along +y in a scene without gravity);
- :func:`contacts_per_sphere`: 2 P / n, P the sphere pairs that overlap, |x_i - x_j| < r_i + r_j,
  bonded neighbours (the scene's springs) and members of one rigid fiber excluded (they never touch in
  any engine's contact law; docs/bonds-and-contacts.md), non-neighbour beads of one fiber counted;
  ``walls=True`` adds each sphere's contacts with the walls and the drum (overlap > 0) to the count;
- :func:`end_to_end`: each fiber's distance (m) from its first sphere to its last, rigid fibers first,
  then flexible ones (the order of :meth:`Scene.add_rigid_fiber` and :meth:`Scene.add_flexible_fiber`).

:data:`SERIES` names the scalar series :func:`series` returns (what ``fiberdem compare`` judges after
a chaotic scene's divergence time).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .scene import Scene

#: The scalar series of :func:`series`, with their units, in the order of the tables.
SERIES = {
    "kinetic_energy": "J",
    "center_of_mass_height": "m",
    "contacts_per_sphere": "1",
    "end_to_end": "m",
}


def kinetic_energy(scene: Scene, result) -> np.ndarray:
    """(n_rec,) J: sum over the moving spheres of m |v|^2 / 2, plus I w^2 / 2 over the spheres that turn
    (moving or pinned), the kinetic part of :meth:`Scene.energy`."""
    sp = scene.spheres
    free = ~sp.fixed
    turns = free | sp.pinned
    v = np.asarray(result.v, float)
    w = np.asarray(result.w, float)
    e = 0.5 * (sp.mass[None, free, None] * v[:, free, :] ** 2).sum((1, 2))
    if w.size:
        e = e + 0.5 * (sp.inertia[None, turns] * w[:, turns] ** 2).sum(1)
    return e


def up(scene: Scene) -> np.ndarray:
    """(2,) the unit vector of height: -g/|g|, or +y without gravity."""
    g = None if scene.gravity is None else np.asarray(scene.gravity, float)
    if g is None or not np.any(g):
        return np.array([0.0, 1.0])
    return -g / np.linalg.norm(g)


def center_of_mass_height(scene: Scene, result) -> np.ndarray:
    """(n_rec,) m: sum m_i x_i . u / sum m_i over the moving spheres, u = :func:`up`."""
    sp = scene.spheres
    free = ~sp.fixed
    m = sp.mass[free]
    x = np.asarray(result.x, float)[:, free, :]
    return (m[None, :] * (x @ up(scene))).sum(1) / m.sum()


def excluded_pairs(scene: Scene) -> np.ndarray:
    """(P,) int64: the keys i * n + j (i < j) of the sphere pairs that never touch: bonded
    neighbours and members of one rigid fiber."""
    n = scene.n_spheres
    rows = []
    if scene.bonds.n:
        i, j = scene.bonds.i.astype(np.int64), scene.bonds.j.astype(np.int64)
        rows.append(np.minimum(i, j) * n + np.maximum(i, j))
    for f in scene.rigid_fibers:
        m = np.asarray(f.members, np.int64)
        a, b = np.triu_indices(len(m), 1)
        rows.append(np.minimum(m[a], m[b]) * n + np.maximum(m[a], m[b]))
    return np.unique(np.concatenate(rows)) if rows else np.zeros(0, np.int64)


def contact_pairs(scene: Scene, x: np.ndarray, excluded: np.ndarray | None = None) -> np.ndarray:
    """(P, 2) int: the sphere pairs i < j overlapping at one state ``x`` (n, 2) m, |x_i - x_j| < r_i + r_j,
    less the :func:`excluded_pairs` (pass them to save their computation per record)."""
    r = scene.spheres.radius
    n = len(r)
    if n < 2:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if not len(pairs):
        return np.zeros((0, 2), np.int64)
    i, j = pairs.min(1).astype(np.int64), pairs.max(1).astype(np.int64)
    touch = np.linalg.norm(x[i] - x[j], axis=1) < r[i] + r[j]
    excluded = excluded_pairs(scene) if excluded is None else excluded
    if len(excluded):
        touch &= ~np.isin(i * n + j, excluded)
    return np.stack([i[touch], j[touch]], 1)


def wall_contacts(scene: Scene, x: np.ndarray) -> np.ndarray:
    """(n_rec,) int: sphere-wall and sphere-drum contacts (overlap > 0) at each record ``x``
    (n_rec, n, 2) m."""
    r = scene.spheres.radius
    x = np.asarray(x, float)
    count = np.zeros(len(x), np.int64)
    for wall in scene.walls:
        count += (r[None, :] - (x - wall.point) @ wall.normal > 0).sum(1)
    if scene.drum is not None:
        count += (scene.drum.overlaps(x, r) > 0).sum(1)
    return count


def contacts_per_sphere(scene: Scene, result, walls: bool = False) -> np.ndarray:
    """(n_rec,): 2 P / n at each record, P the :func:`contact_pairs` and n every sphere of the scene;
    ``walls``: (2 P + the :func:`wall_contacts`) / n."""
    x = np.asarray(result.x, float)
    n = scene.n_spheres
    excluded = excluded_pairs(scene)
    out = np.array([2.0 * len(contact_pairs(scene, xk, excluded)) for xk in x])
    if walls:
        out = out + wall_contacts(scene, x)
    return out / max(n, 1)


def fiber_ends(scene: Scene) -> np.ndarray:
    """(K, 2) int: the first and the last sphere of each fiber, rigid fibers first, then flexible."""
    ends = [(f.members[0], f.members[-1]) for f in scene.rigid_fibers]
    ends += [(f.particles[0], f.particles[-1]) for f in scene.flexible_fibers]
    return np.asarray(ends, np.int64).reshape(-1, 2)


def end_to_end(scene: Scene, result) -> np.ndarray:
    """(n_rec, K) m: |x_last - x_first| of each fiber (:func:`fiber_ends`)."""
    ends = fiber_ends(scene)
    x = np.asarray(result.x, float)
    return np.linalg.norm(x[:, ends[:, 1], :] - x[:, ends[:, 0], :], axis=2)


def series(scene: Scene, result) -> dict:
    """The scalar series of :data:`SERIES`, each (n_rec,): the kinetic energy, the centre of mass's
    height, the contacts per sphere (walls not counted; present when the scene has a contact law) and
    the fibers' mean end-to-end distance (present when the scene has fibers)."""
    out = {"kinetic_energy": kinetic_energy(scene, result),
           "center_of_mass_height": center_of_mass_height(scene, result)}
    if scene.contact is not None:
        out["contacts_per_sphere"] = contacts_per_sphere(scene, result)
    if scene.rigid_fibers or scene.flexible_fibers:
        out["end_to_end"] = end_to_end(scene, result).mean(1)
    return out
