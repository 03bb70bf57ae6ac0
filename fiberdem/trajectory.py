"""Trajectories that OVITO and ParaView open, beside the tidy table ``fiberdem simulate`` writes.

For a trajectory ``NAME.csv`` (or ``.npz``, ``.parquet``) three files go beside it:

- ``NAME.dump``: a LAMMPS text dump (https://docs.lammps.org/dump.html, style ``custom``), one frame
  per record: ``ITEM: TIME`` (s), ``ITEM: TIMESTEP`` (the step), ``ITEM: NUMBER OF ATOMS``,
  ``ITEM: BOX BOUNDS ff ff pp`` (one box for every frame: all records' spheres and the drum), and
  ``ITEM: ATOMS id mol type x y z radius vx vy vz omegaz`` (SI; z = 0, the scene's plane);
- ``NAME.data``: a LAMMPS data file (``read_data``; ``atom_style hybrid sphere bond``, 2D) of the
  start with the topology: every sphere's diameter, density (mass / (4/3 pi r^3): LAMMPS' sphere style takes its mass as
  4/3 pi r^3 density in 2D too)
  and fiber id (per-type ``Masses`` too, which the hybrid style asks for and does not use), and a
  ``Bonds`` section: type 1 the scene's springs, type 2 the consecutive members
  of a rigid fiber (drawn as a chain, not springs). Its first line says what made it (provenance);
- ``NAME-vtk/NAME_00000.vtk`` ...: for ParaView, one legacy VTK file per record (ASCII ``POLYDATA``,
  https://vtk.org/wp-content/uploads/2015/04/file-formats.pdf): the spheres as ``POINTS`` (z = 0) and
  ``VERTICES``, the topology's bonds as ``LINES``, and ``POINT_DATA``: ``radius``, ``fiber`` (the
  fiber id), ``type`` and the ``velocity`` vector; ParaView opens the numbered files as one time series;
- ``NAME.scene.json``: the scene itself as an explicit scene file (:func:`fiberdem.scenefile.write`,
  with the run's dt and steps): walls, drum and all, for ``fiberdem draw`` and to run it again.

Per sphere: ``id`` = index + 1; ``mol`` (the fiber id) = 1 .. F for the flexible fibers in order,
F + 1 .. for the rigid fibers, 0 for a sphere of no fiber; ``type`` (:data:`TYPES`) 1 a free sphere,
2 a flexible fiber's, 3 a rigid fiber's, 4 a fixed sphere.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import __version__
from .paths import check_output
from .provenance import git_commit
from .scene import Scene
from .scenefile import write

#: The ``type`` column: what each sphere is.
TYPES = {1: "free sphere", 2: "flexible fiber", 3: "rigid fiber", 4: "fixed sphere"}

#: The dump's per-atom columns (LAMMPS ``dump custom`` names).
COLUMNS = ("id", "mol", "type", "x", "y", "z", "radius", "vx", "vy", "vz", "omegaz")

#: Suffixes of the files written beside a trajectory (``-vtk``: a folder).
SUFFIXES = (".dump", ".data", ".scene.json", "-vtk")


def fiber_ids(scene: Scene) -> np.ndarray:
    """(n,) int: each sphere's fiber id (``mol``): 1 .. F the flexible fibers, then the rigid ones, 0 none."""
    mol = np.zeros(scene.n_spheres, np.int64)
    for k, f in enumerate(scene.flexible_fibers):
        mol[f.particles] = k + 1
    for k, f in enumerate(scene.rigid_fibers):
        mol[f.members] = len(scene.flexible_fibers) + k + 1
    return mol


def sphere_types(scene: Scene) -> np.ndarray:
    """(n,) int: each sphere's ``type`` (:data:`TYPES`)."""
    t = np.ones(scene.n_spheres, np.int64)
    for f in scene.flexible_fibers:
        t[f.particles] = 2
    for f in scene.rigid_fibers:
        t[f.members] = 3
    t[scene.spheres.fixed] = 4
    return t


def chain_bonds(scene: Scene) -> np.ndarray:
    """(B, 3) int: (type, i, j) of the topology: type 1 the scene's springs, type 2 the consecutive
    members of each rigid fiber."""
    rows = [np.stack([np.ones(scene.bonds.n, np.int64), scene.bonds.i, scene.bonds.j], 1)]
    for f in scene.rigid_fibers:
        m = np.asarray(f.members, np.int64)
        rows.append(np.stack([np.full(len(m) - 1, 2), m[:-1], m[1:]], 1))
    return np.concatenate(rows).astype(np.int64) if rows else np.zeros((0, 3), np.int64)


def bounds(scene: Scene, x: np.ndarray) -> np.ndarray:
    """(3, 2) m: the box of every record's spheres (``x`` (n_rec, n, 2)) and the drum, z +- the
    largest radius."""
    r = scene.spheres.radius
    lo = (x - r[None, :, None]).min((0, 1))
    hi = (x + r[None, :, None]).max((0, 1))
    if scene.drum is not None:
        c, radius = np.asarray(scene.drum.center, float), scene.drum.radius
        lo, hi = np.minimum(lo, c - radius), np.maximum(hi, c + radius)
    rz = float(r.max())
    return np.array([[lo[0], hi[0]], [lo[1], hi[1]], [-rz, rz]])


def write_dump(path, scene: Scene, result) -> Path:
    """Write every record of ``result`` (a :class:`~fiberdem.engines.base.RunResult` of ``scene``) as a
    LAMMPS text dump (module docstring). Numbers are written with ``repr`` precision (%.17g)."""
    path = Path(path)
    x, v, w = np.asarray(result.x), np.asarray(result.v), np.asarray(result.w)
    n = scene.n_spheres
    box = bounds(scene, x)
    head = np.stack([np.arange(1, n + 1), fiber_ids(scene), sphere_types(scene)], 1)
    r = scene.spheres.radius
    fmt = "%d %d %d %.17g %.17g 0 %.17g %.17g %.17g 0 %.17g"
    with open(path, "w") as out:
        for k, t in enumerate(np.asarray(result.t)):
            step = int(round(float(t) / result.dt)) if result.dt else k
            out.write(f"ITEM: TIME\n{float(t)!r}\nITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n")
            out.write("ITEM: BOX BOUNDS ff ff pp\n" + "".join(f"{a!r} {b!r}\n" for a, b in box.tolist()))
            out.write("ITEM: ATOMS " + " ".join(COLUMNS) + "\n")
            rows = np.column_stack([head, x[k, :, 0], x[k, :, 1], r, v[k, :, 0], v[k, :, 1], w[k]])
            out.write("".join([fmt % tuple(row) + "\n" for row in rows.tolist()]))  # np.savetxt's text, faster
    return path


def write_data(path, scene: Scene, x=None, title: str = "fiberdem scene") -> Path:
    """Write the scene's spheres (at ``x`` (n, 2) m, default the start) and topology as a LAMMPS data
    file (``atom_style hybrid sphere bond``, to be read with ``dimension 2``; module docstring)."""
    path = Path(path)
    sp = scene.spheres
    x = sp.position if x is None else np.asarray(x, float)
    box = bounds(scene, x[None])
    bonds = chain_bonds(scene)
    density = sp.mass / (4.0 / 3.0 * math.pi * sp.radius**3)  # LAMMPS' rmass = 4/3 pi r^3 density, in 2D too
    lines = [" ".join(str(title).split()), "",
             f"{sp.n} atoms", f"{len(bonds)} bonds", f"{max(TYPES)} atom types", "2 bond types", "",
             *(f"{a!r} {b!r} {lo}lo {lo}hi" for (a, b), lo in zip(box.tolist(), "xyz")), "",
             "Masses", ""]
    types = sphere_types(scene)
    # per-type masses, which hybrid sphere bond requires but does not use (each sphere has its own)
    lines += [f"{t} {float(sp.mass[types == t].mean() if (types == t).any() else sp.mass.mean())!r}" for t in TYPES]
    lines += ["", "Atoms # hybrid sphere bond", ""]
    lines += [f"{i + 1} {t} {float(x[i, 0])!r} {float(x[i, 1])!r} 0 {2 * float(sp.radius[i])!r} "
              f"{float(density[i])!r} {m}"
              for i, (t, m) in enumerate(zip(types.tolist(), fiber_ids(scene).tolist()))]
    if len(bonds):
        lines += ["", "Bonds", ""]
        lines += [f"{k + 1} {t} {i + 1} {j + 1}" for k, (t, i, j) in enumerate(bonds.tolist())]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_vtk(folder, scene: Scene, result, title: str = "fiberdem scene") -> list:
    """Write every record of ``result`` as a legacy VTK polydata file ``folder/NAME_KKKKK.vtk`` (NAME
    the folder's name less ``-vtk``); return the paths (module docstring)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = folder.name[:-4] if folder.name.endswith("-vtk") else folder.name
    x, v = np.asarray(result.x), np.asarray(result.v)
    n = scene.n_spheres
    bonds = chain_bonds(scene)[:, 1:]
    r, mol, kind = scene.spheres.radius, fiber_ids(scene), sphere_types(scene)
    head = " ".join(str(title).split())[:200]
    static = ["VERTICES %d %d" % (n, 2 * n), *(f"1 {i}" for i in range(n))]
    if len(bonds):
        static += ["LINES %d %d" % (len(bonds), 3 * len(bonds)), *(f"2 {i} {j}" for i, j in bonds.tolist())]
    data = ["SCALARS radius double 1", "LOOKUP_TABLE default", *(repr(float(a)) for a in r),
            "SCALARS fiber int 1", "LOOKUP_TABLE default", *map(str, mol.tolist()),
            "SCALARS type int 1", "LOOKUP_TABLE default", *map(str, kind.tolist())]
    paths = []
    for k, t in enumerate(np.asarray(result.t)):
        path = folder / f"{stem}_{k:05d}.vtk"
        pts = "\n".join(f"{a!r} {b!r} 0.0" for a, b in x[k].tolist())
        vel = "\n".join(f"{a!r} {b!r} 0.0" for a, b in v[k].tolist())
        path.write_text("\n".join(["# vtk DataFile Version 3.0", f"{head}, t = {float(t)!r} s", "ASCII",
                                   "DATASET POLYDATA", f"POINTS {n} double", pts, *static, f"POINT_DATA {n}", *data,
                                   "VECTORS velocity double", vel]) + "\n")
        paths.append(path)
    return paths


def provenance_line(scene: Scene, result, title: str) -> str:
    """What made a trajectory: the title, the engine and its version, dt, steps, the fiberdem commit."""
    return (f"{title}: {result.engine} ({result.engine_version}), {result.integrator}, dt = {result.dt!r} s, "
            f"{result.steps} steps, {scene.n_spheres} spheres; fiberdem {__version__} commit {git_commit()}")


def beside(out) -> dict:
    """The paths written beside the trajectory ``out``: ``{".dump": ..., ".data": ..., ".scene.json": ...}``."""
    out = Path(out)
    return {s: out.with_name(out.stem + s) for s in SUFFIXES}


def check_beside(out, inputs=()) -> dict:
    """:func:`beside`'s paths, each checked before a run (:func:`fiberdem.paths.check_output`: not an
    input, not a folder, writable), or :class:`~fiberdem.errors.ParameterError` naming it."""
    return {s: check_output(p, f"--out (its {s} beside it)", inputs=inputs, folder=s == "-vtk")
            for s, p in beside(out).items()}


def write_viewable(scene: Scene, result, out, title: str = "fiberdem scene") -> dict:
    """Write the dump, the data file, the VTK series and the scene file beside the trajectory ``out`` (module
    docstring); return their paths (:func:`beside`)."""
    paths = beside(out)
    write_dump(paths[".dump"], scene, result)
    write_data(paths[".data"], scene, np.asarray(result.x)[0], provenance_line(scene, result, title))
    write(paths[".scene.json"], scene, {"dt": float(result.dt), "steps": int(result.steps)}, title)
    write_vtk(paths["-vtk"], scene, result, provenance_line(scene, result, title))
    return paths


def read_dump(path) -> dict:
    """The frames of a dump :func:`write_dump` wrote: ``{"t": (n_rec,), "step": (n_rec,), "box": (3, 2),
    and each column of :data:`COLUMNS`: (n_rec, n)}`` (atoms in the order written)."""
    path = Path(path)
    times, steps, frames, box, n = [], [], [], None, None
    with open(path) as f:
        lines = iter(f)
        for line in lines:
            item = line.strip()
            if item == "ITEM: TIME":
                times.append(float(next(lines)))
            elif item == "ITEM: TIMESTEP":
                steps.append(int(next(lines)))
            elif item == "ITEM: NUMBER OF ATOMS":
                n = int(next(lines))
            elif item.startswith("ITEM: BOX BOUNDS"):
                box = np.array([[float(v) for v in next(lines).split()[:2]] for _ in range(3)])
            elif item.startswith("ITEM: ATOMS"):
                cols = item.split()[2:]
                frames.append((cols, np.loadtxt([next(lines) for _ in range(n)], ndmin=2)))
    if not frames:
        raise ValueError(f"{path}: no ITEM: ATOMS frame")
    cols = frames[0][0]
    data = np.stack([a for _, a in frames])
    out = {"t": np.array(times) if times else np.array(steps, float), "step": np.array(steps), "box": box}
    out.update({c: data[:, :, k] for k, c in enumerate(cols)})
    return out


__all__ = ["COLUMNS", "SUFFIXES", "TYPES", "beside", "bounds", "check_beside", "chain_bonds", "fiber_ids", "read_dump",
           "sphere_types", "write_data", "write_dump", "write_viewable", "write_vtk"]
