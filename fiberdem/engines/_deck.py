"""Helpers shared by the adapters whose input is a LAMMPS-style deck (LIGGGHTS, LAMMPS): the deck as
ordered ``(command, args)`` stages, atom ids, molecule ids and bond types of a scene. Scene
questions only; each adapter keeps its own mapping of the physics."""

from __future__ import annotations

import numpy as np

from ..scene import Scene


def deck_text(deck) -> str:
    """The deck's text: one line per ``(command, args)`` stage, ``("#", text)`` as a comment."""
    lines = []
    for command, args in deck:
        lines.append(f"# {args}" if command == "#" else f"{command} {args}".rstrip())
    return "\n".join(lines) + "\n"


def ids(idx) -> str:
    """Atom ids (1-based) of the sphere indices ``idx``, space-separated."""
    return " ".join(str(int(i) + 1) for i in idx)


def uses_sphere_contacts(scene: Scene) -> bool:
    """Whether the scene has sphere-sphere contacts to compute: a contact law between spheres and
    two spheres of different bodies (spheres of one rigid fiber never touch each other)."""
    c = scene.contact
    if not scene.needs_contacts or not c.sphere_sphere or scene.n_spheres < 2:
        return False
    body = scene.body_of()
    labels = np.where(body >= 0, body, -1 - np.arange(scene.n_spheres))
    return len(np.unique(labels)) > 1


def bond_types(scene: Scene):
    """(types (nb,) int from 1, list of (k, rest_length)) with one type per distinct pair."""
    b = scene.bonds
    table, types = {}, np.zeros(b.n, np.int64)
    for q in range(b.n):
        key = (float(b.stiffness[q]), float(b.rest_length[q]))
        if key not in table:
            table[key] = len(table) + 1
        types[q] = table[key]
    return types, list(table)


def molecules(scene: Scene) -> np.ndarray:
    """(n,) molecule ids: fiber index + 1 for rigid-fiber members, a unique id for every other
    sphere (so that ``neigh_modify exclude molecule/intra`` only excludes pairs inside one rigid body)."""
    body = scene.body_of()
    nr = len(scene.rigid_fibers)
    return np.where(body >= 0, body + 1, nr + 1 + np.arange(scene.n_spheres))
