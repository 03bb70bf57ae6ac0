"""What the adapters of the LAMMPS family (LIGGGHTS, LAMMPS) share: the deck as ordered
``(command, args)`` stages and its files, atom ids, molecule ids and bond types of a scene, and the
reading of a finished run (the ``dump custom`` files, the masses, the log's loop time and its error
line). Each adapter keeps its own mapping of the physics.

The run folder of either engine holds the same files: :data:`DECK`, :data:`DATA`, :data:`RIGID`
(rigid fibers), :data:`DUMP` (``id x y vx vy omegaz`` of every atom, sorted by id, at full
precision), :data:`MASSES` (the masses at step 0), :data:`LOG` and :data:`SCREEN`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import EngineError, OutputError
from ..scene import Scene
from .base import RunResult, check_dump_size, check_finite_records, first_error_line, loop_seconds, recorded_steps

DECK = "in.fiberdem"
DATA = "data.fiberdem"
RIGID = "rigid.fiberdem"
DUMP = "dump.fiberdem"
MASSES = "mass.fiberdem"
LOG = "log.fiberdem"
SCREEN = "screen.fiberdem"
#: the columns of :data:`DUMP`
DUMP_COLUMNS = ("id", "x", "y", "vx", "vy", "omegaz")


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


def rigid_bodies(scene: Scene) -> list:
    """Rows (id, mass, xcm, ycm, zcm, ixx, iyy, izz, ixy, ixz, iyz, vxcm, vycm, vzcm, lx, ly, lz) of
    the rigid fibers, the rows of ``fix rigid ... infile`` (LIGGGHTS reads the first 11 columns): the
    inertia tensor about the centre of mass in the box axes (each member a point mass plus its own
    inertia, so izz = RigidFiber.inertia exactly), the fiber's velocity and its angular momentum I W
    about z."""
    sp = scene.spheres
    rows = []
    for b, fib in enumerate(scene.rigid_fibers):
        idx = fib.members
        m = sp.mass[idx]
        c = fib.center(sp)
        r = sp.position[idx] - c
        own = sp.inertia[idx]
        ixx = float((own + m * r[:, 1] ** 2).sum())
        iyy = float((own + m * r[:, 0] ** 2).sum())
        izz = fib.inertia(sp)
        ixy = float(-(m * r[:, 0] * r[:, 1]).sum())
        vx, vy = (float(v) for v in fib.velocity)
        rows.append((b + 1, fib.mass(sp), float(c[0]), float(c[1]), 0.0, ixx, iyy, izz, ixy, 0.0, 0.0,
                     vx, vy, 0.0, 0.0, 0.0, izz * float(fib.angular_velocity)))
    return rows


# -- the files of a deck ----------------------------------------------------------------------------
def write_files(folder, deck, data: str, rigid: str | None = None, **more: tuple[str, str]) -> dict:
    """Write ``deck`` (its stages, :func:`deck_text`) to :data:`DECK`, ``data`` to :data:`DATA` and
    ``rigid`` (if any) to :data:`RIGID` in ``folder`` (made if missing), and each ``more`` item
    ``key=(file name, text)``; return ``{"deck": path, "data": path[, "rigid": path], key: path ...}``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {"deck": folder / DECK, "data": folder / DATA}
    paths["deck"].write_text(deck_text(deck))
    paths["data"].write_text(data)
    if rigid is not None:
        paths["rigid"] = folder / RIGID
        paths["rigid"].write_text(rigid)
    for key, (name, text) in more.items():
        paths[key] = folder / name
        paths[key].write_text(text)
    return paths


def clear_outputs(folder) -> None:
    """Remove the outputs of an earlier run from ``folder`` (the dumps, the log, the screen)."""
    for name in (DUMP, MASSES, LOG, SCREEN):
        (Path(folder) / name).unlink(missing_ok=True)


# -- reading a finished run -------------------------------------------------------------------------
def printable(text: str, limit: int = 300) -> str:
    """``text`` safe to print on one terminal line: binary output said to be binary, other control
    characters as ``?``, at most ``limit`` characters."""
    bad = sum(1 for ch in text if ch == "\ufffd" or not ch.isprintable())
    if text and bad > 0.1 * len(text):
        return f"<{len(text)} characters of binary output>"
    clean = "".join(ch if ch.isprintable() and ch != "\ufffd" else "?" for ch in text)
    return clean if len(clean) <= limit else clean[:limit] + "..."


def read_dump(path, n: int, columns=DUMP_COLUMNS, engine: str = "the engine"):
    """Read a ``dump custom`` file of ``n`` atoms sorted by id: ``(steps (n_rec,) int, values
    (n_rec, n, len(columns)) float)``; :class:`OutputError` on a missing, truncated or
    inconsistent file (``engine``: who wrote it, for the missing file's line)."""
    path = Path(path)
    if not path.exists():
        raise OutputError(f"{engine} wrote no dump file {path}")
    blocks = path.read_text(errors="replace").split("ITEM: TIMESTEP\n")
    if blocks[0].strip():
        raise OutputError(f"{path}: does not start with 'ITEM: TIMESTEP'")
    steps, values = [], []
    header = "ITEM: ATOMS " + " ".join(columns)
    for k, block in enumerate(blocks[1:]):
        lines = block.split("\n")
        try:
            step, count = int(lines[0]), int(lines[2])
        except (IndexError, ValueError):
            raise OutputError(f"{path}: record {k} is truncated or unreadable") from None
        if count != n:
            raise OutputError(f"{path}: record {k} (step {step}) holds {count} atoms, expected {n}")
        if len(lines) < 8:
            raise OutputError(f"{path}: record {k} (step {step}) is truncated before its column header "
                              f"(expected {header!r}): the run did not finish writing it")
        if lines[7].strip() != header:
            raise OutputError(f"{path}: record {k} (step {step}) has columns {printable(lines[7].strip())!r}, "
                              f"expected {header!r}")
        rows = [r for r in lines[8:8 + n] if r.strip()]
        if len(rows) < n:
            raise OutputError(f"{path}: record {k} (step {step}) is truncated: {len(rows)} of {n} atom lines "
                              "(the run did not finish writing it)")
        try:
            a = np.array(" ".join(rows).split(), dtype=float).reshape(n, len(columns))
        except ValueError:
            raise OutputError(f"{path}: record {k} (step {step}) is unreadable: expected {n} lines of "
                              f"{len(columns)} numbers ({' '.join(columns)}), found "
                              f"{printable(rows[0].strip())!r}...") from None
        if not np.array_equal(a[:, 0], np.arange(1, n + 1)):
            raise OutputError(f"{path}: record {k} (step {step}) is not sorted by atom id")
        steps.append(step)
        values.append(a)
    if not steps:
        raise OutputError(f"{path}: no record")
    return np.array(steps), np.array(values)


def error_line(folder, *texts) -> str | None:
    """The first ``ERROR`` line of ``texts`` (the captured output), else of :data:`SCREEN` and
    :data:`LOG` in ``folder`` (read streaming: a log of any size)."""
    for text in texts:
        for line in (text or "").splitlines():
            if line.lstrip().startswith("ERROR"):
                return line.strip()
    return first_error_line([Path(folder) / SCREEN, Path(folder) / LOG])


def read(folder, scene: Scene, *, engine: str, label: str, dt: float, steps: int, record_every: int,
         integrator: str, version: str, counters: dict | None = None) -> RunResult:
    """The finished run of ``engine`` (its name; ``label`` as its messages call it) in ``folder`` as a
    :class:`RunResult`: the dump (every recorded step present, else :class:`OutputError`), the masses
    (bit for bit the scene's, else :class:`EngineError`) and the loop time of the log;
    :class:`InstabilityError` for a non-finite state. ``counters``: the adapter's own, beside the
    scene's (contacts, gravity, rigid bodies, bonds)."""
    folder = Path(folder)
    loop_s = loop_seconds(folder / LOG, label)
    n = scene.n_spheres
    expected = recorded_steps(steps, record_every)
    dumped = expected if not (record_every == 0 and steps == 0) else expected[:1]
    check_dump_size(folder / DUMP, len(dumped), n, len(DUMP_COLUMNS), label)
    rec_steps, vals = read_dump(folder / DUMP, n, engine=label)
    if len(rec_steps) != len(dumped) or not np.array_equal(rec_steps, dumped):
        raise OutputError(f"{folder / DUMP}: recorded steps {rec_steps[:3].tolist()}... "
                          f"({len(rec_steps)} records), expected {len(dumped)} records "
                          f"{dumped[:3].tolist()}...: the run is truncated")
    _, mass = read_dump(folder / MASSES, n, ("id", "mass"), engine=label)
    got = mass[0, :, 1]
    bad = got != scene.spheres.mass
    if np.any(bad):
        i = int(np.nonzero(bad)[0][0])
        raise EngineError(engine, f"atom {i + 1} has mass {got[i]!r} kg in {label}, the scene "
                          f"{scene.spheres.mass[i]!r} kg", str(folder))
    if record_every == 0 and steps == 0:
        vals = np.concatenate([vals, vals])
    x, v, w = vals[:, :, 1:3].copy(), vals[:, :, 3:5].copy(), vals[:, :, 5].copy()
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
        check_finite_records(f"the {label} dump", dt, 0.5 * min(dt, scene.stable_dt()), expected, x, v, w)
    g = scene.gravity
    return RunResult(
        engine=engine, engine_version=version, integrator=integrator, dt=float(dt), steps=int(steps),
        t=expected.astype(float) * float(dt), x=x, v=v, w=w, loop_s=loop_s,
        counters={**(counters or {}), "contacts_enabled": bool(scene.needs_contacts),
                  "sphere_contacts_enabled": uses_sphere_contacts(scene),
                  "gravity_enabled": g is not None and bool(np.any(np.asarray(g) != 0)),
                  "rigid_bodies": len(scene.rigid_fibers), "bonds": int(scene.bonds.n)},
    )
