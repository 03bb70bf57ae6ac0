"""The LIGGGHTS adapter: Scene -> deck (as data) -> files -> run ``liggghts`` -> parse -> RunResult.

Write, execute, read (the shape of ASE's ``calculators/genericfileio.py``): :meth:`build_deck`
returns the input deck as an ordered list of ``(command, args)`` stages, :meth:`write_inputs`
turns it into ``in.fiberdem`` plus the data file ``data.fiberdem`` (and ``rigid.fiberdem``, the
rigid bodies' mass, centre and inertia, when the scene has rigid fibers; ``drum.stl``, the drum's
prism, when it has a drum), :meth:`run` (the engine
contract's template, :class:`fiberdem.engines.base.ExternalEngine`) executes LIGGGHTS-PUBLIC 3.8.0
in a run folder under a time limit and reads the dump back; the folder is deleted after a
successful read unless kept. The executable is named in one place, :data:`EXECUTABLE`; what the
adapter can represent in one declaration, :data:`CAPABILITIES`.

How the scene maps to LIGGGHTS (units ``si``: the scene is SI already, nothing is converted):

- **Plane.** A 3D box (``boundary m m m``) with every sphere in z = 0; ``fix setforce NULL NULL 0.0``
  zeroes the z force of every atom (``fix enforce2d`` refuses a 3D box). All forces then lie in the
  plane, so every torque is along z; rigid bodies are further held by ``force * on on off`` and
  ``torque * off off on``.
- **Spheres.** ``atom_style hybrid granular molecular``; LIGGGHTS takes a diameter and a density and
  makes the mass 4/3 pi r^3 rho, so the density written is m / (4/3 pi r^3) (:meth:`density_for`).
  That product can miss the mass by an ulp (measured: 0.00041666666666666669 for the taut string's
  0.00041666666666666664 kg, and no density gives it exactly), so the deck then sets the masses with
  ``set group ... mass``; :meth:`run` reads the atoms' masses back and refuses a run whose masses
  differ from the scene's in any bit. Fixed spheres are left out of the
  integration (they keep their position and velocity and still exert forces).
- **Bonds (CFF springs).** ``bond_style harmonic``, whose energy is K (r - r0)^2 (the 1/2 is inside K),
  so **K = k/2** for the scene's spring of stiffness k (force k (r - r0)); one bond type per distinct
  (k, rest length). Harmonic bonds have no dashpot: a scene with bond damping raises
  :class:`~fiberdem.errors.ParameterError`.
- **Rigid fibers.** ``fix rigid molecule`` (one body per fiber, molecule ID = fiber index + 1) with
  ``infile rigid.fiberdem`` giving each body's mass, centre of mass and inertia tensor computed from
  the scene (sum of the members' own inertia, 2/5 m r^2 for ``sphere`` members and 1/2 m r^2 for
  ``disk`` members, plus m d^2), so the body's inertia equals :meth:`RigidFiber.inertia` whatever the
  member convention. The body is integrated by LAMMPS' velocity-Verlet with a Richardson-iterated
  quaternion (the native engine rotates by exactly W dt; the difference is third order in W dt).
- **Contacts.** Granular model ``hooke/stiffness`` with ``absolute_damping on``: the normal force is
  k_n delta - gamma_n v_n with k_n and the absolute gamma_n given directly (``fix property/global kn``
  and ``gamman_abs``), i.e. the scene's law, not a restitution converted with a mass of LIGGGHTS'
  choosing. Frictionless contacts use ``tangential no_history`` with ``gammat_abs`` 0 and friction 0
  (no tangential force at all); frictional ones ``tangential history`` with kt = k_s and the Coulomb
  coefficient (not cross-checked against the native engine: no benchmark uses friction).
  ``contact.tensile``: ``tail`` = ``limitForce off`` (LIGGGHTS' default, Eq. 2 as written);
  ``cutoff`` = ``limitForce on`` (the normal force is clipped at 0). Walls are ``fix wall/gran ...
  primitive type 1 xplane|yplane POS``: only walls whose normal is +-x or +-y can be represented
  (LIGGGHTS' primitive planes act from both sides; a sphere stays on the scene's side). Sphere-sphere
  contacts (``pair_style gran``) only when ``contact.sphere_sphere`` and there are spheres of
  different bodies; the members of one rigid fiber are excluded by ``neigh_modify exclude molecule``
  (``communicate single vel yes``: pair gran needs the ghosts' velocities). Without contacts the deck
  says ``pair_style none`` and holds no granular command.
- **Bonds with contacts** (:meth:`sphere_types`). The native law keeps exactly the bonded pairs out of
  the contacts (a fiber's other spheres touch each other). LIGGGHTS 3.8 builds the neighbour list of
  ``pair gran`` without the special list (``neigh_gran.cpp``, ``Neighbor::granular_bin_no_newton``:
  no ``find_special``), so ``special_bonds`` keeps nothing out; the only exclusions it applies are
  ``Neighbor::exclusion``'s by atom type pair, by group pair and by molecule (whole fibers). So
  every sphere of a bond gets an atom type of its own (the others share one more), the contact
  properties are the same for every type pair, and ``neigh_modify exclude type i j`` names each
  bond's pair of types: exactly the bonded pairs are excluded. Up to :data:`MAX_TYPES` types;
  beyond, a scene whose bonded neighbours touch (rest or start length <= (r_i + r_j)(1 +
  :data:`TOUCH_GAP`)) is refused in one line, and one whose beads are spaced apart keeps one type
  (``pair gran`` then acts on a bond compressed until its spheres overlap).
- **Drum** (``drum.kind`` ``"polygon/along-face"`` only). A standing N-gon prism written by the adapter
  as :data:`STL` (each face a rectangle from z = -H to H, H = :data:`DRUM_HALF_HEIGHT` times the largest
  radius, split into two coplanar triangles), loaded by ``fix mesh/surface ... surface_ang_vel origin
  cx cy 0 axis 0 0 1 omega w`` and touched through ``fix wall/gran ... mesh n_meshes 1 meshes drum``
  with the primitive walls' model line. ``FixMeshSurface::setAngVel`` gives every node the speed
  omega |node - c| = omega R along its face, and ``fix_wall_gran.cpp`` interpolates the nodes'
  velocities: omega R along each face, the scene's ``"along-face"`` surface velocity (the geometry
  stands still). The contact is the primitive walls' (``surface_model_default.h``, lever arm
  r - delta/2; the two triangles of a face share one contact and its history, the faces' own
  histories start at zero). The box holds the whole prism. A ramp (``drum.ramp_time`` > 0) is refused.
- **Integration.** ``fix nve/sphere`` (velocity Verlet; velocity-dependent forces see the half-step
  velocity, as in the native engine's velocity-verlet) on the free spheres, ``fix rigid`` on the
  members. Gravity ``fix gravity`` only when the scene has gravity.
- **Recording.** ``dump custom`` of ``id x y vx vy omegaz`` sorted by id at full precision (%.17g)
  every ``record_every`` steps (0: the first and the last state); a second dump writes the masses at
  step 0. The "Loop time" of the log is :attr:`RunResult.loop_s` (it includes the dump's output
  time). LIGGGHTS runs with ``-screen`` and ``-log`` files, because with stdout a pipe an ERROR
  followed by an MPI abort can leave stdout empty.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile

import numpy as np

from ..errors import EngineNotFoundError, OutputError
from ..scene import Scene
from . import _deck
from ._deck import (  # noqa: F401 - the run folder's files, the deck's text and the dump reader: the family's
    DATA, DECK, DUMP, DUMP_COLUMNS, LOG, MASSES, RIGID, SCREEN, deck_text, read_dump, rigid_bodies)
from .base import Capabilities, ExternalEngine, RunResult, probe

NAME = "liggghts"
#: The LIGGGHTS executable (a name on PATH or a path): the one place it is named.
EXECUTABLE = "liggghts"
#: The exact install command (as root; ``make engines`` runs it).
INSTALL = "apt-get install -y liggghts"
INSTALL_COMMAND = INSTALL
default_integrator = "velocity-verlet"
#: the end-of-contact convention this engine applies when a benchmark leaves it open
default_tensile = "tail"
supported_integrators = ("velocity-verlet",)

#: What the adapter can represent (:class:`fiberdem.engines.base.Capabilities`).
CAPABILITIES = Capabilities(
    integrators=supported_integrators, tensile=("tail", "cutoff"), bonds=True, bond_damping=False,
    friction=True, friction_limit=("absolute",),
    drum=("polygon/along-face",), drum_ramp=False, lever_arm=("half-overlap",), history=("project",),
    free_inertia=("sphere",), walls="axis-aligned",
    bonds_with_contacts=True,
    rigid_fibers=True, member_inertia=("sphere", "disk"), bending=False,
    why={"bond_damping": "bond_style harmonic has no dashpot",
         "bonds_with_contacts": "LIGGGHTS 3.8 keeps bonded pairs out of pair gran only by atom type pair "
                                "(neigh_gran.cpp ignores special_bonds), and the adapter gives each sphere of a "
                                "bond its own type, at most MAX_TYPES",
         "drum": "the adapter writes the drum as a standing STL N-gon prism whose surface moves by fix mesh/surface "
                 "surface_ang_vel, omega R along each face (drum.facets >= 3, drum.facet_velocity = 'along-face')",
         "drum_ramp": "fix mesh/surface surface_ang_vel holds one constant angular velocity",
         "lever_arm": "its surface_model_default.h puts the contact point of the tangential contact at the "
                      "contact radius cri = radi - deltan/2 (velocity and torque, between spheres and at walls)",
         "history": "its tangential_model_history.h projects the shear history on the new tangent plane "
                    "(shrinking it by cos of the normal's turn)",
         "friction_limit": "its tangential_model_history.h limits the force by xmu * fabs(Fn); a tensile "
                           "normal force carries friction",
         "free_inertia": "LIGGGHTS' nve/sphere uses a solid sphere's inertia 2/5 m r^2",
         "walls": "the adapter writes walls as LIGGGHTS' primitive xplane/yplane walls",
         "integrators": "LIGGGHTS integrates with velocity Verlet only"})

STL = "drum.stl"

#: The drum prism's half height (z) in units of the largest sphere radius: the spheres stay in
#: z = 0, so any height above r works; the box's z range holds it.
DRUM_HALF_HEIGHT = 5.0

#: The most atom types the adapter writes (one per sphere of a bond, see :meth:`sphere_types`): each
#: contact property is a MAX_TYPES x MAX_TYPES matrix in the deck (measured: examples/fiber-pile.toml,
#: 597 types, a deck of 18 MB, runs its 44326 steps in 127 s).
MAX_TYPES = 600

#: Bonded neighbours whose rest or start length is at most (r_i + r_j)(1 + TOUCH_GAP) touch (beyond
#: :data:`MAX_TYPES` such a scene is refused).
TOUCH_GAP = 0.05


_VERSIONS: dict = {}


def _num(x) -> str:
    """A float as the shortest text that reads back to the same double."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


class Liggghts(ExternalEngine):
    """LIGGGHTS-PUBLIC under the engine contract: check -> :meth:`write_inputs` -> ``liggghts -in``
    (time limit, process group) -> :meth:`read`. The run folder (``run_dir``, default a new one
    under ``results/runs/liggghts/``) holds the deck, the data files, the log and the dump."""

    # -- the executable ---------------------------------------------------------------------------
    @staticmethod
    def executable() -> str:
        """The full path of the LIGGGHTS executable, or :class:`EngineNotFoundError` (one line with the
        install command)."""
        path = shutil.which(EXECUTABLE)
        if path is None:
            raise EngineNotFoundError(
                f"LIGGGHTS executable `{EXECUTABLE}` not found; install it with: {INSTALL} (as root)")
        return path

    # -- scene -> LIGGGHTS quantities -------------------------------------------------------------
    @staticmethod
    def density_for(mass: float, radius: float) -> float:
        """The density (kg/m^3) of a sphere of ``mass`` (kg) and ``radius`` (m): m / (4/3 pi r^3).
        LIGGGHTS' product 4 pi / 3 r^3 rho can miss the mass by an ulp (no density hits every mass
        exactly), so the deck then sets the mass itself with ``set group ... mass`` (exact)."""
        return mass / (4.0 / 3.0 * math.pi * radius**3)

    @staticmethod
    def _wall_primitive(wall, k: int) -> tuple[str, float]:
        """(``xplane``|``yplane``, position) of an axis-aligned wall (the capabilities refuse others)."""
        nx, ny = (float(c) for c in wall.normal)
        if abs(ny) == 1.0 and nx == 0.0:
            return "yplane", float(wall.point[1])
        if abs(nx) == 1.0 and ny == 0.0:
            return "xplane", float(wall.point[0])
        raise AssertionError(f"walls[{k}] is not axis-aligned: refused by CAPABILITIES before the deck")

    @staticmethod
    def touching_bond(scene: Scene) -> int | None:
        """The first bond whose spheres touch at rest or at the start (length <= (r_i + r_j)(1 +
        :data:`TOUCH_GAP`)), or None."""
        b, sp = scene.bonds, scene.spheres
        if not b.n:
            return None
        start = np.linalg.norm(sp.position[b.j] - sp.position[b.i], axis=1)
        reach = (sp.radius[b.i] + sp.radius[b.j]) * (1.0 + TOUCH_GAP)
        hit = np.flatnonzero(np.minimum(start, b.rest_length) <= reach)
        return int(hit[0]) if hit.size else None

    @staticmethod
    def sphere_types(scene: Scene) -> np.ndarray:
        """(n,) atom types: with bonds and sphere-sphere contacts (at most :data:`MAX_TYPES` types) each
        sphere of a bond its own type 1, 2, ... and every other sphere the next one (LIGGGHTS' types must
        start from 1 and leave none out), so that ``neigh_modify exclude type`` of each bond's two types
        keeps exactly the bonded pairs out of ``pair gran``; otherwise every sphere type 1."""
        n = scene.n_spheres
        types = np.ones(n, np.int64)
        b = scene.bonds
        if not (b.n and _deck.uses_sphere_contacts(scene)):
            return types
        bonded = np.unique(np.concatenate([b.i, b.j]))
        if bonded.size + (bonded.size < n) > MAX_TYPES:
            return types
        types[:] = bonded.size + 1
        types[bonded] = 1 + np.arange(bonded.size)
        return types

    @staticmethod
    def _type_pair_matrix(ntypes: int, value: float) -> str:
        """A ``peratomtypepair`` property of one value for every pair of ``ntypes`` types."""
        return " ".join([_num(value)] * (ntypes * ntypes))

    # -- the deck as data -------------------------------------------------------------------------
    @staticmethod
    def build_deck(scene: Scene, dt: float, steps: int, record_every: int, checked: bool = False) -> list[tuple[str,
                                                                                                                str]]:
        """The LIGGGHTS input deck of ``scene`` as ordered ``(command, args)`` stages (comments are
        ``("#", text)``). ``dt`` (s), ``steps``, ``record_every`` (0: first and last state only).
        The deck reads :data:`DATA` (and :data:`RIGID`) from its own folder and writes :data:`DUMP` and
        :data:`MASSES` there."""
        if not checked:  # a run's Engine.prepare has checked both
            scene.validate()
            ENGINE.refuse_unsupported(scene)
        sp = scene.spheres
        n = sp.n
        body = scene.body_of()
        free = (body < 0) & ~sp.fixed
        members = body >= 0
        contacts = scene.needs_contacts
        pair = _deck.uses_sphere_contacts(scene)
        c = scene.contact
        g = scene.gravity
        use_gravity = g is not None and bool(np.any(np.asarray(g) != 0))
        deck: list[tuple[str, str]] = [
            ("#", f"fiberdem scene: {n} spheres, {scene.bonds.n} bonds, {len(scene.rigid_fibers)} rigid fibers, "
                  f"{len(scene.walls)} walls, gravity {'on' if use_gravity else 'off'}, "
                  f"contacts {'on' if contacts else 'off'}"),
            ("units", "si"),
            ("atom_style", "hybrid granular molecular"),
            ("atom_modify", "map array sort 0 0"),
            ("boundary", "m m m"),
            ("newton", "off"),
            ("processors", "1 1 1"),
        ]
        types = Liggghts.sphere_types(scene)
        ntypes = int(types.max())
        if scene.bonds.n:
            deck.append(("bond_style", "harmonic"))
        if not pair:
            deck.append(("pair_style", "none"))
        if pair:
            deck.append(("communicate", "single vel yes"))  # pair gran needs the ghosts' velocities
        deck.append(("read_data", DATA))
        # the scene's masses bit for bit (the data file's density only gets within an ulp)
        masses = {}
        for i, m in enumerate(sp.mass):
            masses.setdefault(float(m), []).append(i)
        if len(masses) == 1:
            deck.append(("set", f"group all mass {_num(next(iter(masses)))}"))
        else:
            for k, (m, idx) in enumerate(masses.items()):
                deck += [("group", f"mass{k} id {_deck.ids(idx)}"), ("set", f"group mass{k} mass {_num(m)}")]
        # a frictional pair's history is cleared only by a rebuild that finds it apart (neigh_gran.cpp): a
        # rebuild at every step clears it at the first step apart, as the native engine does
        check = "no" if pair and not c.frictionless else "yes"
        deck += [("neighbor", f"{_num(Liggghts._skin(scene))} bin"), ("neigh_modify",
                                                                      f"delay 0 every 1 check {check}")]
        if free.any():
            deck.append(("group", f"free id {_deck.ids(np.nonzero(free)[0])}"))
        if members.any():
            deck.append(("group", f"rigid id {_deck.ids(np.nonzero(members)[0])}"))
        if contacts:
            frictionless = c.frictionless
            kt = 0.0 if frictionless else c.tangential_stiffness
            mu = 0.0 if frictionless else c.friction
            deck += [
                ("#", "contact law: k_n and the absolute damping gamma_n of the scene (hooke/stiffness, "
                      "absolute_damping on)" + (f", the same for all {ntypes} atom types" if ntypes > 1 else "")),
                ("fix",
                 f"kn all property/global kn peratomtypepair {ntypes} "
                 f"{Liggghts._type_pair_matrix(ntypes, c.stiffness)}"),
                ("fix", f"kt all property/global kt peratomtypepair {ntypes} {Liggghts._type_pair_matrix(ntypes, kt)}"),
                ("fix", f"gn all property/global gamman_abs peratomtypepair {ntypes} "
                        f"{Liggghts._type_pair_matrix(ntypes, c.damping)}"),
                ("fix",
                 f"gt all property/global gammat_abs peratomtypepair {ntypes} "
                 f"{Liggghts._type_pair_matrix(ntypes, 0.0)}"),
                ("fix", f"mu all property/global coefficientFriction peratomtypepair {ntypes} "
                        f"{Liggghts._type_pair_matrix(ntypes, mu)}"),
            ]
            tangential = "no_history" if frictionless else "history"
            model = (f"model hooke/stiffness tangential {tangential}")
            keys = f"absolute_damping on limitForce {'on' if c.tensile == 'cutoff' else 'off'}" + (
                "" if frictionless else " tangential_damping off")
            if pair:
                deck.append(("pair_style", f"gran {model} {keys}"))
                deck.append(("pair_coeff", "* *"))
                if members.any():
                    deck.append(("neigh_modify", "exclude molecule rigid"))
                if ntypes > 1:
                    b = scene.bonds
                    pairs = sorted({tuple(sorted((int(types[i]), int(types[j])))) for i, j in zip(b.i, b.j)})
                    deck.append(("#", "bonded pairs out of pair gran: one atom type per sphere of a bond, each bond's "
                                      "two types excluded (LIGGGHTS' granular neighbour list ignores special_bonds)"))
                    deck.append(("neigh_modify", " ".join(f"exclude type {p} {q}" for p, q in pairs)))
            for k, wall in enumerate(scene.walls):
                style, pos = Liggghts._wall_primitive(wall, k)
                deck.append(("fix",
                             f"wall{k} all wall/gran {model} primitive type 1 {style} {_num(pos)} {keys}"))
            if scene.drum is not None:
                deck += Liggghts._drum_stages(scene.drum, model, keys)
        if use_gravity:
            gv = np.asarray(g, float)
            mag = float(np.hypot(gv[0], gv[1]))
            deck.append(("fix",
                         f"gravity all gravity {_num(mag)} vector {_num(gv[0] / mag)} {_num(gv[1] / mag)} 0"))
        deck.append(("#", "planar motion: no force along z"))
        deck.append(("fix", "planar all setforce NULL NULL 0.0"))
        if free.any():
            deck.append(("fix", "integrate free nve/sphere"))
        if members.any():
            # after every force fix, so that its set-up sums their forces
            deck.append(("fix", f"bodies rigid rigid molecule infile {RIGID} force * on on off torque * off off on"))
        deck.append(("timestep", _num(dt)))
        every = record_every if record_every > 0 else max(steps, 1)
        deck += [
            ("dump", f"record all custom {every} {DUMP} {' '.join(DUMP_COLUMNS)}"),
            ("dump_modify", 'record sort id format "%d %.17g %.17g %.17g %.17g %.17g"'),
            ("dump", f"masses all custom {steps + 1} {MASSES} id mass"),
            ("dump_modify", 'masses sort id format "%d %.17g"'),
            ("thermo", str(max(steps, 1))),
            ("run", str(int(steps))),
        ]
        return deck

    @staticmethod
    def _drum_stages(drum, model: str, keys: str) -> list[tuple[str, str]]:
        """The drum as LIGGGHTS stages: the standing prism of :data:`STL` whose surface moves at omega R
        along each face (``surface_ang_vel``; none for omega = 0), touched with the walls' model line."""
        cx, cy = (_num(float(v)) for v in drum.center)
        w = float(drum.angular_velocity)
        motion = f" surface_ang_vel origin {cx} {cy} 0 axis 0 0 1 omega {_num(w)}" if w != 0.0 else ""
        return [("#",
                 f"the rotating drum: a standing {int(drum.facets)}-gon prism whose surface moves as the turning "
                 "drum's"),
                ("fix", f"drum all mesh/surface file {STL} type 1{motion}"),
                ("fix", f"drumwall all wall/gran {model} mesh n_meshes 1 meshes drum {keys}")]

    @staticmethod
    def _drum_half_height(scene: Scene) -> float:
        return DRUM_HALF_HEIGHT * float(scene.spheres.radius.max())

    @staticmethod
    def stl_text(scene: Scene) -> str:
        """The ASCII STL of the drum's prism: face j, from vertex j - 1 to vertex j of
        :meth:`fiberdem.scene.Drum.vertices`, is the rectangle from z = -H to H as the triangles
        (A-, B-, B+) and (A-, B+, A+) (the normals are LIGGGHTS' to compute)."""
        h = Liggghts._drum_half_height(scene)
        vert = scene.drum.vertices()
        out = ["solid drum"]
        for j in range(len(vert)):
            (ax, ay), (bx, by) = vert[j - 1], vert[j]
            am, bm, bp, ap = (ax, ay, -h), (bx, by, -h), (bx, by, h), (ax, ay, h)
            for tri in ((am, bm, bp), (am, bp, ap)):
                out += ["  facet normal 0 0 0", "    outer loop"]
                out += [f"      vertex {_num(p[0])} {_num(p[1])} {_num(p[2])}" for p in tri]
                out += ["    endloop", "  endfacet"]
        out.append("endsolid drum")
        return "\n".join(out) + "\n"

    @staticmethod
    def _skin(scene: Scene) -> float:
        """The neighbor skin (m): the largest radius when spheres touch each other; without pair
        interactions it only sets the bin grid, and 2 % of the scene's extent keeps that grid small
        (with skin = r a 1000-sphere string failed: "Cannot use neighbor bins - box size << cutoff")."""
        sp = scene.spheres
        skin = float(sp.radius.max())
        if not _deck.uses_sphere_contacts(scene):
            skin = max(skin, 0.02 * float(np.ptp(sp.position, axis=0).max()))
        return skin

    @staticmethod
    def data_text(scene: Scene) -> str:
        """The LIGGGHTS data file of ``scene`` (Atoms: ``id type x y z diameter density molecule``;
        Velocities: ``id vx vy vz wx wy wz``; Bond Coeffs ``type K r0`` with K = k/2; Bonds)."""
        sp = scene.spheres
        n = sp.n
        lo = sp.position.min(0) - sp.radius.max()
        hi = sp.position.max(0) + sp.radius.max()
        zr = max(2.0 * float(sp.radius.max()), Liggghts._skin(scene))  # the z extent must not be << the cutoff
        if scene.drum is not None:  # the box holds the drum's whole prism
            vert = scene.drum.vertices()
            lo, hi = np.minimum(lo, vert.min(0)), np.maximum(hi, vert.max(0))
            zr = max(zr, Liggghts._drum_half_height(scene) + 2.0 * float(sp.radius.max()))
        margin = 0.5 * float((hi - lo).max())
        lo, hi = lo - margin, hi + margin
        types, table = _deck.bond_types(scene)
        mol = _deck.molecules(scene)
        atom_type = Liggghts.sphere_types(scene)
        out = ["LIGGGHTS data file written by fiberdem (SI units)", "", f"{n} atoms",
               f"{int(atom_type.max())} atom types"]
        if scene.bonds.n:
            out += [f"{scene.bonds.n} bonds", f"{len(table)} bond types"]
        out += ["", f"{_num(lo[0])} {_num(hi[0])} xlo xhi",
                f"{_num(lo[1])} {_num(hi[1])} ylo yhi",
                f"{_num(-zr)} {_num(zr)} zlo zhi", "", "Atoms", ""]
        for i in range(n):
            r = float(sp.radius[i])
            out.append(f"{i + 1} {int(atom_type[i])} {_num(sp.position[i, 0])} {_num(sp.position[i, 1])} 0 "
                       f"{_num(2 * r)} "
                       f"{_num(Liggghts.density_for(float(sp.mass[i]), r))} {int(mol[i])}")
        out += ["", "Velocities", ""]
        for i in range(n):
            out.append(f"{i + 1} {_num(sp.velocity[i, 0])} {_num(sp.velocity[i, 1])} 0 0 0 "
                       f"{_num(sp.angular_velocity[i])}")
        if scene.bonds.n:
            out += ["", "Bond Coeffs", ""]
            for t, (k, rest) in enumerate(table, start=1):
                out.append(f"{t} {_num(k / 2.0)} {_num(rest)}")  # harmonic: E = K (r - r0)^2, K = k/2
            out += ["", "Bonds", ""]
            b = scene.bonds
            for q in range(b.n):
                out.append(f"{q + 1} {int(types[q])} {int(b.i[q]) + 1} {int(b.j[q]) + 1}")
        return "\n".join(out) + "\n"

    @staticmethod
    def rigid_text(scene: Scene) -> str:
        rows = _deck.rigid_bodies(scene)
        out = ["# fix rigid infile: id mass xcm ycm zcm ixx iyy izz ixy ixz iyz (SI; from the scene)", str(len(rows))]
        for row in rows:  # LIGGGHTS' infile: the first 11 columns (no velocities, no angular momentum)
            out.append(" ".join([str(row[0])] + [_num(v) for v in row[1:11]]))
        return "\n".join(out) + "\n"

    @staticmethod
    def _write_inputs(scene: Scene, folder, dt: float, steps: int, record_every: int, checked: bool = False) -> dict:
        """Write the deck (:data:`DECK`), the data file (:data:`DATA`), with rigid fibers the bodies'
        file (:data:`RIGID`) and with a drum its prism (:data:`STL`) into ``folder``; return ``{"deck":
        path, "data": path[, "rigid": path][, "stl": path]}``."""
        more = {"stl": (STL, Liggghts.stl_text(scene))} if scene.drum is not None else {}
        return _deck.write_files(folder, Liggghts.build_deck(scene, dt, steps, record_every, checked),
                                 Liggghts.data_text(scene),
                                 Liggghts.rigid_text(scene) if scene.rigid_fibers else None, **more)

    # -- reading the output -----------------------------------------------------------------------
    @staticmethod
    def _read(folder, scene: Scene, *, dt: float, steps: int, record_every: int, integrator: str,
              version: str) -> RunResult:
        """The finished run in ``folder`` as a :class:`RunResult` (:func:`fiberdem.engines._deck.read`:
        the dump, the masses bit for bit, the loop time)."""
        return _deck.read(folder, scene, engine=NAME, label="LIGGGHTS", dt=dt, steps=steps, record_every=record_every,
                          integrator=integrator, version=version)

    name = NAME
    install = INSTALL
    capabilities = CAPABILITIES
    default_integrator = default_integrator
    default_tensile = default_tensile
    style = {"color": "C3", "marker": "D", "label": "LIGGGHTS"}
    #: measured about 1 us per sphere and step (1000-sphere string); start-up and dumps above
    cost = (2e-5, 5e-6)

    def _missing(self, scene, integrator=None):
        """The contract's checks, then the bonded pairs': beyond :data:`MAX_TYPES` atom types the
        deck cannot keep them out of ``pair gran``, which a scene whose bonded neighbours touch
        (:meth:`touching_bond`) would feel at once."""
        miss = super()._missing(scene, integrator)
        if miss is not None:
            return miss
        b = scene.bonds
        if b.n and _deck.uses_sphere_contacts(scene) and int(Liggghts.sphere_types(scene).max()) == 1:
            q = Liggghts.touching_bond(scene)
            if q is not None:
                n_bonded = int(np.unique(np.concatenate([b.i, b.j])).size)
                return ("bonds_with_contacts", f"bonds[{q}] (spheres {int(b.i[q])}, {int(b.j[q])} touching)",
                        f"{n_bonded} spheres in bonds",
                        f"at most {MAX_TYPES - 1} spheres in bonds when bonded neighbours touch, or beads spaced "
                        f"more than (r_i + r_j)(1 + {TOUCH_GAP:g}) apart")
        return None

    def available(self) -> bool:
        return shutil.which(EXECUTABLE) is not None

    def version(self) -> str:
        """``"LIGGGHTS-PUBLIC 3.8.0"``, read from ``liggghts -h`` (run in a scratch folder: LIGGGHTS
        writes a log file into its working directory; under the contract's probe time limit)."""
        exe = Liggghts.executable()
        if exe not in _VERSIONS:
            with tempfile.TemporaryDirectory() as tmp:
                out = probe([exe, "-h", "-log", "none"], cwd=tmp)
            m = re.search(r"LIGGGHTS-PUBLIC\s+[0-9][0-9.]*", out.stdout + out.stderr)
            if m is None:
                raise OutputError(f"cannot read a version from `{exe} -h`: {(out.stdout + out.stderr)[:200]!r}")
            _VERSIONS[exe] = " ".join(m.group(0).split())
        return _VERSIONS[exe]

    def not_found(self) -> EngineNotFoundError:
        return EngineNotFoundError(
            f"LIGGGHTS executable `{EXECUTABLE}` not found; install it with: {INSTALL} (as root)")

    def write_inputs(self, scene, folder, dt, steps, record_every, checked: bool = False, **options) -> dict:
        paths = Liggghts._write_inputs(scene, folder, dt, steps, record_every, checked)
        _deck.clear_outputs(folder)
        return paths

    def command(self, folder, **options) -> list:
        # -screen and -log files: with stdout a pipe, an ERROR followed by an MPI abort can leave it empty
        return [Liggghts.executable(), "-in", DECK, "-log", LOG, "-screen", SCREEN]

    def error_line(self, folder, stdout, stderr):
        line = _deck.error_line(folder, stdout, stderr)
        return None if line is None else _deck.printable(line)

    def failure_quote(self, returncode, stdout, stderr):
        return _deck.printable(super().failure_quote(returncode, stdout, stderr))

    def read(self, folder, scene, *, dt, steps, record_every, integrator, version, **options) -> RunResult:
        return Liggghts._read(folder, scene, dt=dt, steps=steps, record_every=record_every, integrator=integrator,
                              version=version)


ENGINE = Liggghts()

#: the module-level names other modules call: the engine's methods
run = ENGINE.run
build_deck = Liggghts.build_deck
sphere_types = Liggghts.sphere_types
read = ENGINE.read
data_text = Liggghts.data_text
version = ENGINE.version
executable = Liggghts.executable
available = ENGINE.available


__all__ = ["ENGINE", "NAME", "Liggghts", "available", "version", "default_integrator", "supported_integrators",
           "run", "build_deck", "data_text", "sphere_types", "read", "read_dump", "executable"]
