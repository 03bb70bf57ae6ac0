"""The LAMMPS engine: Scene -> deck (as data) -> files -> ``lmp`` (or ``mpiexec -n N lmp``) -> parse.

LAMMPS comes from the package registry (``pip install lammps mpich``, done by ``make setup``): the
wheel ships the executable ``lmp`` inside its package folder (``site-packages/lammps/lmp``, not on
PATH); it needs ``libmpi.so.12``, which the ``mpich`` wheel puts in the environment's ``lib/``, so
the child runs with that folder first on ``LD_LIBRARY_PATH`` and with ``OMP_NUM_THREADS=1``. With
the engine option ``ranks`` = N > 1 (``--set ranks=N``) it runs as ``mpiexec.gforker -n N lmp``:
MPICH's launcher that forks the ranks on this machine into the child's own process group (hydra's
``mpiexec`` listens on every interface for its proxies and puts each rank in a session of its own),
with MPICH's OFI transport on the loopback interface (``FI_PROVIDER=tcp``, ``FI_TCP_IFACE=lo``):
nothing listens beyond 127.0.0.1. :meth:`build_deck` returns the deck as ordered ``(command, args)`` stages,
:meth:`write_inputs` writes ``in.fiberdem``, ``data.fiberdem`` and (with rigid fibers)
``rigid.fiberdem``; the run is the engine contract's template
(:class:`fiberdem.engines.base.ExternalEngine`: time limit, process group, run folder deleted after
a successful read unless kept). LAMMPS' ``ERROR`` lines are quoted.

How the scene maps to LAMMPS (units ``si``: nothing is converted):

- **Plane.** ``dimension 2`` (LAMMPS' 2D mode needs z periodic: ``boundary m m p``) with
  ``fix enforce2d`` last, so forces stay in the plane and torques along z.
- **Spheres.** ``atom_style sphere``, or ``hybrid sphere bond`` when the scene has bonds or rigid
  fibers (molecule IDs). The data file's density only seeds the mass; ``set ... mass`` then sets
  each sphere's mass to the scene's value and :meth:`Lammps.read` refuses a run whose dumped masses
  differ from the scene's in any bit. Fixed spheres are in no integrating fix.
- **Bonds.** ``bond_style harmonic``, energy K (r - r0)^2, so **K = k/2** for the scene's spring of
  stiffness k (force k (r - r0)), one bond type per distinct (k, rest length). ``comm_modify cutoff``
  covers the longest bond (for MPI ranks).
- **Bond dashpots** (``bonds.damping`` > 0, :meth:`damped_bonds`). Every bond is one ``bond_style
  bpm/spring break no smooth no`` bond (BPM styles cannot be mixed with others) with **K = k,
  gamma = c**: ``bond_bpm_spring.cpp`` (BondBPMSpring::compute) applies f_1 = d [k (r0 - r) - gamma
  (d . dv) / r] / r with d = x_1 - x_2, dv = v_1 - v_2, i.e. the tension k (l - l0) + c dl/dt of
  :func:`fiberdem.physics.bond_force` along the bond (``normalize no``; ecrit only breaks and
  smooths, both off). r0 is the length at the bond's first evaluation: as for beams, a prestressed
  fiber's bonds get their rest lengths from a ``run 0`` at :meth:`rest_positions`. Dashpots with the
  beam formulation (``bpm/rotational``'s own dampers are another law) are refused.
- **Bending** (the ``angle`` formulation). ``atom_style hybrid sphere angle``; the engine option
  ``angle_law`` (:data:`ANGLE_LAWS`) chooses the angle style. ``cosine`` (the default): ``angle_style
  cosine`` with **K = k_b** (:meth:`angle_coeffs`: E = K (1 - cos theta), 1/2 k_b theta^2 near
  straight, less k_b theta^4/24: a relative moment of theta^2/6). Measured on the cantilever (N = 13),
  the periods agree to 3.5e-11 (cantilever) and 3.0e-12 (stiff string) at A = 1e-4 L, and to 1.4e-6
  at A = 1e-3 L in mode 3 (the theta^4/24, quadratic in A); the settled cantilever-static tip
  deflection to 1.33e-4 at P L^2/EI = 1 and 1.8e-6 at 0.1 (the same term, quadratic in the load). A
  pile of fibers bends by 0.1 rad where the fibers land and its contacts amplify the term: 1.07e-3 L
  before its divergence time. ``exact``: ``angle_style lepton`` with the energy of
  :meth:`angle_expression`, the scene's 1/2 k_b theta^2 with the clamp of LAMMPS' force undone: the
  native force to rounding (the pile: 7.6e-11 L before its divergence time), at about 1 ms per step
  (Lepton parses and differentiates the expression at every step: the cantilever's 13 spheres take
  1.05 ms/step, 1.7 us with ``cosine``). Not ``harmonic``: its K (theta_L - theta0)^2 is the scene's
  energy, but its force divides by max(sin theta_L, 0.001), wrong by the factor 1000 |theta| below
  1e-3 rad (the cantilever's period 3.7 times the native one at A = 1e-4 L).
- **Bending** (the ``beam`` formulation, :meth:`beam_bonds`). ``atom_style bpm/sphere`` (orientation
  quaternions), every bond one ``bond_style bpm/rotational`` bond (LAMMPS cannot hybridise BPM with
  other bond styles) with **Kr = k, Ks = k_s, Kb = k_r** (checked on one bond against
  :func:`fiberdem.physics.beam_forces`: equal forces and torques to rounding at rotations 1e-3 and
  0.1 rad), ``fix nve/bpm/sphere`` (velocity Verlet, Richardson quaternion; ``disc`` for 1/2 m r^2),
  a pinned sphere in it with ``fix setforce 0 0 0``. A BPM bond takes its state at the first force
  evaluation as its rest state; a prestressed fiber's bonds get their rest length from a ``run 0``
  with the spheres at :meth:`rest_positions`, after which ``set atom`` puts them where the scene has
  them. Measured against the native engine (same dt, velocity Verlet): the periods differ by two
  terms of LAMMPS' own: its angles come from ``acos`` of a cosine near 1, whose rounding (1.1e-16)
  is an angle error 1.1e-16/gamma, a relative period error falling as 1/A^2 (cantilever N = 13,
  mode 1: 1.5e-6 at A = 1e-4 L, 1.4e-8 at 1e-3 L, 1.3e-10 at 1e-2 L), and a geometric term growing
  as A^2 (mode 3: 1.95e-7 at 1e-3 L, 1.4e-5 at 1e-2 L; the lever r against the scene's l0, the
  quaternion update).
- **Point loads and drag** (:meth:`Lammps._load_fixes`). ``fix addforce`` per loaded sphere; the drag
  gamma as ``fix viscous`` with gamma m and ``fix viscous/sphere`` with gamma I, one group per
  distinct (m, I) of the free spheres: the native force -gamma m v and torque -gamma I w.
- **Rigid fibers.** ``fix rigid molecule`` (molecule ID = fiber index + 1) with ``infile
  rigid.fiberdem``: each body's mass, centre of mass, inertia tensor (the members' own inertia,
  2/5 m r^2 for ``sphere`` or 1/2 m r^2 for ``disk`` members, plus m d^2: izz =
  :meth:`RigidFiber.inertia`), centre-of-mass velocity and angular momentum I W. LAMMPS integrates
  the body with velocity Verlet and a Richardson-iterated quaternion (the native engine rotates by
  exactly W dt).
- **Contacts.** ``pair_style granular`` with ``hooke k_n eta_n damping velocity``: the normal force
  k_n delta - eta_n v_n with the scene's absolute dashpot eta_n. ``tensile``: ``tail`` is the law as
  written, ``cutoff`` is ``limit_damping`` (the total normal force is clipped at 0). Frictionless:
  ``tangential linear_nohistory 0 0``; frictional: ``tangential linear_history k_s 0 mu`` (not
  cross-checked against the native engine: no benchmark has friction). Walls ``fix wall/gran
  granular`` with the same model, ``xplane``/``yplane`` with the scene's side as the lower or upper
  plane (only walls normal to x or y). Sphere-sphere contacts only when ``contact.sphere_sphere``
  and spheres of different bodies exist; bonded neighbours are excluded by ``special_bonds lj/coul
  0.0 1.0 1.0``, members of one rigid fiber by ``neigh_modify exclude molecule/intra``
  (``comm_modify vel yes``: the ghosts' velocities). Without contacts: ``pair_style none``.
- **Integration.** ``fix nve/sphere`` (velocity Verlet, velocity-dependent forces with the
  half-step velocity, as the native engine's velocity-verlet) on the free spheres, ``fix rigid`` on
  the members, ``fix gravity`` only with gravity.
- **Recording.** ``dump custom`` of ``id x y vx vy omegaz`` sorted by id at full precision
  (%.17g) every ``record_every`` steps (0: the first and the last state); a second dump writes the
  masses at step 0. The "Loop time" of the log is :attr:`RunResult.loop_s`.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..errors import EngineError, EngineNotFoundError, SceneError
from ..scene import Scene
from . import _deck
from ._deck import (  # noqa: F401 - the run folder's files, the deck's text and the dump reader: the family's
    DATA, DECK, DUMP, DUMP_COLUMNS, LOG, MASSES, RIGID, SCREEN, deck_text, read_dump, rigid_bodies)
from .base import (SAFETY, TIME_LIMIT_ENV, Capabilities, ExternalEngine, RunResult, _inertia_kind,
                   beam_start_miss, probe)

NAME = "lammps"
#: The exact install command (``make setup`` installs the project's ``engines`` extra).
INSTALL = "pip install lammps mpich (into the project's .venv: make setup)"
default_integrator = "velocity-verlet"
#: the end-of-contact convention this engine applies when a benchmark leaves it open
default_tensile = "tail"
supported_integrators = ("velocity-verlet",)

#: The ``lmp`` executable: None finds the wheel's (``site-packages/lammps/lmp``); a path overrides.
EXECUTABLE: str | None = None
#: MPI launcher for ``ranks`` > 1: None finds the mpich wheel's ``mpiexec.gforker`` beside this Python.
MPIEXEC: str | None = None
#: The MPI transport of several ranks: OFI's tcp provider on the loopback interface only.
MPI_ENV = {"MPIR_CVAR_CH4_NETMOD": "ofi", "FI_PROVIDER": "tcp", "FI_TCP_IFACE": "lo"}
#: The MPI library the wheel's executable needs.
LIBMPI = "libmpi.so.12"

#: Bending formulations the deck maps (:meth:`angle_coeffs`, :meth:`beam_bonds`).
BENDING_MODELS = ("angle", "beam")
#: The engine option ``angle_law``: LAMMPS' angle style of each law of the angle formulation
#: (:meth:`angle_coeffs`, :meth:`angle_expression`); the first is the default.
ANGLE_LAWS = {"cosine": "cosine", "exact": "lepton"}
#: LAMMPS' angle style for the angle formulation by default.
ANGLE_STYLE = ANGLE_LAWS["cosine"]
#: LAMMPS' floor on sin(theta_L) in the force of its angle styles harmonic, lepton and table (SMALL).
ANGLE_SIN_FLOOR = 0.001

CAPABILITIES = Capabilities(
    integrators=supported_integrators, tensile=("tail", "cutoff"), bonds=True, bond_damping=True,
    friction=True, friction_limit=("absolute",),
    drum=("circle",), lever_arm=("radius-velocity",), history=("rotate",),
    free_inertia=("sphere",), walls="axis-aligned",
    bonds_with_contacts=True,
    rigid_fibers=True, member_inertia=("sphere", "disk"), bending=BENDING_MODELS, point_loads=True, drag=True,
    why={"bending": "angle_style cosine (or lepton: angle_law = exact) maps the angle formulation (straight at "
                    "rest), bond_style bpm/rotational the beam formulation (stress-free at the run's start, spheres of inertia 2/5 or 1/2 m r^2, "
                    "no three-body terms beside it)",
         "drum": "the adapter builds the exact circle (a turning cylinder region, fix wall/gran/region); a "
                 "polygon of facets is the drum of LIGGGHTS (along-face) and YADE (rigid)",
         "lever_arm": "its GranularModel::calculate_forces takes the contact-point velocity at the radii and "
                      "the torque at dist_to_contact = radi - delta/2 between spheres (at radi at a wall)",
         "history": "its linear_history rotates the history with the normal and rescales it to its length",
         "bond_damping": "the adapter maps bond dashpots to bond_style bpm/spring (its gamma: c dl/dt along the "
                         "bond) without the beam formulation (bpm/rotational's dampers are another law)",
         "friction_limit": "its granular model limits linear_history by mu |Fntot| "
                           "(GranSubModNormal::set_fncrit: Fncrit = fabs(Fntot)); a tensile normal force "
                           "carries friction",
         "free_inertia": "LAMMPS' nve/sphere uses a solid sphere's inertia 2/5 m r^2",
         "walls": "the engine writes walls as fix wall/gran xplane/yplane",
         "integrators": "LAMMPS integrates with velocity Verlet"})

#: The BPM bond of the beam formulation (``bond_style hybrid harmonic bpm/rotational ...``):
#: unbreakable, forces not smoothed towards breaking.
BEAM_STYLE = "bpm/rotational break no smooth no"
#: The bond of a scene with bond dashpots (:meth:`damped_bonds`): unbreakable, not smoothed.
SPRING_STYLE = "bpm/spring break no smooth no"
#: ecrit of a ``bpm/spring`` bond: its critical strain, read only to break and to smooth (both off).
SPRING_ECRIT = 1.0
#: Fcr Fcs Tct Tcb of a beam bond: breaking limits far beyond any force (``break no`` never breaks).
BEAM_LIMITS = "1e300 1e300 1e300 1e300"
#: Tolerance (rad) on a beam bond's direction at the run's start against its rest direction.
BEAM_START_RTOL = 1e-12


_VERSIONS: dict = {}


def _num(x) -> str:
    """A float as the shortest text that reads back to the same double."""
    x = float(x)
    return "0" if x == 0.0 else repr(x)


class Lammps(ExternalEngine):
    """LAMMPS (the ``lammps`` wheel) under the engine contract: check -> :meth:`write_inputs` ->
    ``lmp -in`` or ``mpiexec.gforker -n N lmp -in`` (time limit, process group) -> :meth:`read`."""

    # -- where the wheel put things ------------------------------------------------------------------
    @staticmethod
    def _package_dir() -> Path | None:
        spec = importlib.util.find_spec("lammps")
        if spec is None or not spec.submodule_search_locations:
            return None
        return Path(list(spec.submodule_search_locations)[0])

    @staticmethod
    def _lib_dir() -> Path | None:
        """The folder holding :data:`LIBMPI` (the environment's ``lib/``, where the mpich wheel puts it)."""
        for prefix in (sys.prefix, sys.base_prefix, os.path.dirname(os.path.dirname(sys.executable))):
            lib = Path(prefix) / "lib"
            if (lib / LIBMPI).exists():
                return lib
        return None

    @staticmethod
    def executable() -> str:
        """The path of ``lmp``, or :class:`EngineNotFoundError` (one line with the install command)."""
        if EXECUTABLE is not None:
            path = shutil.which(EXECUTABLE) or (EXECUTABLE if os.access(EXECUTABLE, os.X_OK) else None)
        else:
            pkg = Lammps._package_dir()
            path = str(pkg / "lmp") if pkg is not None and os.access(pkg / "lmp", os.X_OK) else None
        if path is None:
            raise EngineNotFoundError(f"LAMMPS executable `lmp` of the lammps wheel not found; install it with: "
                                      f"{INSTALL}")
        return path

    @staticmethod
    def mpiexec() -> str:
        """The mpich wheel's ``mpiexec.gforker`` (beside this Python), or :class:`EngineNotFoundError`."""
        path = MPIEXEC or str(Path(sys.executable).parent / "mpiexec.gforker")
        found = shutil.which(path) or (path if os.access(path, os.X_OK) else None)
        if found is None:
            raise EngineNotFoundError(f"`mpiexec` for LAMMPS on several ranks not found; install it with: {INSTALL}")
        return found

    # -- scene -> LAMMPS quantities ------------------------------------------------------------------
    @staticmethod
    def density_for(mass: float, radius: float) -> float:
        """A density (kg/m^3) that seeds the mass of a sphere (the deck then sets the mass exactly)."""
        return mass / (4.0 / 3.0 * math.pi * radius**3)

    @staticmethod
    def _wall_plane(wall, k: int) -> tuple[str, str, str]:
        """(``xplane``|``yplane``, lo, hi) of an axis-aligned wall: the scene's side of the wall is
        above a lower plane (normal +x/+y) or below an upper one (normal -x/-y)."""
        nx, ny = (float(c) for c in wall.normal)
        for style, n, pos in (("xplane", nx, wall.point[0]), ("yplane", ny, wall.point[1])):
            other = ny if style == "xplane" else nx
            if abs(n) == 1.0 and other == 0.0:
                return (style, _num(pos), "NULL") if n > 0 else (style, "NULL", _num(pos))
        raise AssertionError(f"walls[{k}] is not axis-aligned: refused by CAPABILITIES before the deck")

    @staticmethod
    def _molecular(scene: Scene) -> bool:
        """Whether the atoms need bonds and molecule IDs (``atom_style hybrid sphere bond``)."""
        return bool(scene.bonds.n or scene.rigid_fibers)

    @staticmethod
    def angle_coeffs(scene: Scene):
        """(type per angle (na,) int from 1, [k_b of each type]) of the scene's angle springs. With
        ``angle_law`` cosine each type's ``angle_coeff`` is ``t K`` for ``angle_style cosine``: E = K (1 +
        cos theta_L) with theta_L the interior angle (pi for a straight fiber), i.e. K (1 - cos theta) in
        the turning angle theta, 1/2 K theta^2 near straight: **K = k_b** (the two differ by k_b
        theta^4/24: a relative moment of theta^2/6). With ``exact`` it is ``t 0 E``, E =
        :meth:`angle_expression` (k_b). A spring with a rest angle other than straight is refused:
        LAMMPS' interior angle theta_L in [0, pi] has no sign, so only the straight rest state (where the
        signed turning angle's energy depends on |theta| alone) maps."""
        an = scene.bending.angles
        if an.n and np.any(an.rest_angle != 0):
            raise SceneError("angles.rest_angle", float(np.abs(an.rest_angle).max()),
                             "0 for LAMMPS (its angle styles take the unsigned interior angle: straight at rest)")
        values, types = np.unique(an.stiffness, return_inverse=True)
        return types.astype(np.int64) + 1, [float(v) for v in values]

    @staticmethod
    def angle_expression(stiffness: float) -> str:
        """The ``angle_style lepton`` energy (theta0 = 0, so Lepton's ``theta`` is LAMMPS' interior angle
        theta_L in [0, pi]) whose force is :func:`fiberdem.physics.angle_forces` (energy 1/2 k_b u^2 of
        the turning angle u = pi - theta_L, rest straight), ``stiffness`` k_b (N m); no spaces (a data
        file's field).

        ``angle_lepton.cpp`` (AngleLepton::eval) applies f_1 = E'(theta_L) / max(s, SMALL) grad_1 cos
        theta_L with s = sin theta_L and SMALL = :data:`ANGLE_SIN_FLOOR`: the exact force -E' grad theta_L
        where s >= SMALL, the exact one times s / SMALL below it. So

        - s >= SMALL, or u >= pi/2 (a fold: there the clamp is LAMMPS' own, within 1e-3 rad of pi):
          E = 1/2 k_b u^2;
        - s < SMALL and u < pi/2: E = k_b SMALL (u + u^3/18 + 7 u^5/1800), whose dE/du = k_b SMALL u / sin u
          (the series of u / sin u, 1 + u^2/6 + 7 u^4/360, cut where the next term, 31 u^6/15120, is
          2e-21 at u = 1e-3): the clamped force is then k_b u grad u, the exact one. Written with
          grad cos theta_L, it is k_b (u / sin u) times the ``cosine`` style's force: no division by a
          small sine, its rounding that of ``cosine``.

        The energy LAMMPS would report is the scene's only where s >= SMALL (fiberdem does not read it).
        u is written pi - theta from the double nearest pi (acos(-1) in the C library), so u >= 0 on every
        angle LAMMPS computes."""
        k = _num(stiffness)
        u = "(3.141592653589793-theta)"
        exact = f"0.5*{k}*{u}^2"
        floor = _num(ANGLE_SIN_FLOOR)
        small = f"{k}*{floor}*({u}+{u}^3/18+7*{u}^5/1800)"
        return f"select(step(sin({u})-{floor})+step({u}-1.5707963267948966),{exact},{small})"

    @staticmethod
    def beam_bonds(scene: Scene):
        """The bonds of a beam scene as ``bond_style bpm/rotational`` bonds: ``(rows, table)`` with rows
        (i, j, type from 1) and table [(Kr, Ks, Kb) of each type]. Every bond of the scene is one BPM bond
        (LAMMPS cannot mix BPM and other bond styles: "different topology settings"): the fiber's axial
        spring k and the beam bond between the same spheres (k_r, k_s) are one BPM bond (k, k_s, k_r); a
        spring without a beam has Ks = Kb = 0, a beam without a spring Kr = 0.

        Mapping (bond_bpm_rotational.cpp, Wang 2009 and Mora & Wang 2009, in the plane):

        - **Kr = k**: the axial force Kr (r - r0), r0 the length at the reference state (see
          :meth:`rest_positions`: the scene's rest length);
        - **Kb = k_r**: the bending torque Kb theta with theta = phi_j - phi_i, the relative rotation;
        - **Ks = k_s**: the shear force Ks r gamma', r gamma' the displacement of the bond's midpoint
          across the chord (the chord's turn against the first sphere, less half the relative rotation:
          r (psi - psi0 - (phi_i + phi_j)/2)), with its torque r/2 Ks r gamma' on both spheres; the
          scene's shear spring acts on l0 (alpha_i + alpha_j)/2: the same to first order (LAMMPS' lever
          is the current length r, the scene's l0);
        - Kt = 0 (no twist in the plane), unbreakable (:data:`BEAM_STYLE`, :data:`BEAM_LIMITS`), no
          dashpots."""
        b, bm = scene.bonds, scene.bending.beams
        pairs: dict = {}
        for q in range(b.n):
            pairs[(int(b.i[q]), int(b.j[q]))] = [float(b.stiffness[q]), 0.0, 0.0]
        for q in range(bm.n):
            i, j = int(bm.i[q]), int(bm.j[q])
            key = (i, j) if (i, j) in pairs or (j, i) not in pairs else (j, i)
            row = pairs.setdefault(key, [0.0, 0.0, 0.0])
            row[1], row[2] = float(bm.shear[q]), float(bm.bending[q])
        table: dict = {}
        rows = [(i, j, table.setdefault(tuple(v), len(table) + 1)) for (i, j), v in pairs.items()]
        return rows, list(table)

    @staticmethod
    def damped_bonds(scene: Scene) -> bool:
        """Whether the bonds are ``bpm/spring`` bonds (a dashpot in some bond, no beams): then bond type t
        of :meth:`spring_bond_types` has ``bond_coeff t k ecrit c`` (K = k, gamma = c)."""
        return bool(scene.bonds.n and np.any(scene.bonds.damping != 0) and not scene.bending.beams.n)

    @staticmethod
    def spring_bond_types(scene: Scene):
        """(types (nb,) int from 1, list of (k, c)): one ``bpm/spring`` type per distinct (stiffness,
        damping); the rest length is the bond's reference state (:meth:`rest_positions`)."""
        b = scene.bonds
        table, types = {}, np.zeros(b.n, np.int64)
        for q in range(b.n):
            types[q] = table.setdefault((float(b.stiffness[q]), float(b.damping[q])), len(table) + 1)
        return types, list(table)

    @staticmethod
    def rest_positions(scene: Scene):
        """(n, 2) m: positions at which every bond has its rest length and its current direction (the
        reference state of the BPM bonds, which take the distance at their first evaluation as the rest
        length), or None when the bonds' current lengths are their rest lengths (to 1e-12 relative: the
        run's start is the reference state). The chain is laid out sphere by sphere along its bonds from
        the first sphere of each connected part; :class:`ValueError` for a loop of bonds whose rest
        lengths cannot close it."""
        sp, b = scene.spheres, scene.bonds
        d = sp.position[b.j] - sp.position[b.i]
        length = np.hypot(d[:, 0], d[:, 1])
        if np.all(np.abs(length - b.rest_length) <= 1e-12 * b.rest_length):
            return None
        out = sp.position.copy()
        done = np.zeros(sp.n, bool)
        nbrs: dict = {}
        for q in range(b.n):
            nbrs.setdefault(int(b.i[q]), []).append((int(b.j[q]), q, 1.0))
            nbrs.setdefault(int(b.j[q]), []).append((int(b.i[q]), q, -1.0))
        for root in range(sp.n):
            if done[root]:
                continue
            done[root] = True
            todo = [root]
            while todo:
                i = todo.pop()
                for j, q, sign in nbrs.get(i, ()):
                    target = out[i] + sign * b.rest_length[q] * d[q] / length[q]
                    if not done[j]:
                        out[j], done[j] = target, True
                        todo.append(j)
                    elif np.hypot(*(out[j] - target)) > 1e-12 * b.rest_length[q]:
                        raise ValueError(f"bond {q}: a loop of prestressed bonds has no stress-free layout")
        return out

    @staticmethod
    def _atom_style(scene: Scene) -> str:
        if scene.bending.beams.n:
            return "bpm/sphere"  # orientations (quaternions) and molecule ids
        if not Lammps._molecular(scene):
            return "sphere"
        return "hybrid sphere angle" if scene.bending.angles.n else "hybrid sphere bond"

    @staticmethod
    def _turning(scene: Scene) -> np.ndarray:
        """(n,) bool: the spheres whose rotation is integrated in a beam scene (free or pinned, not members)."""
        sp = scene.spheres
        return (~sp.fixed | sp.pinned) & (scene.body_of() < 0)

    @staticmethod
    def _beam_integration(scene: Scene) -> list[tuple[str, str]]:
        """``fix nve/bpm/sphere`` (velocity Verlet with the orientation quaternion, inertia 2/5 m r^2,
        ``disc``: 1/2 m r^2) on the turning spheres, one fix per inertia kind; a pinned sphere is in it
        with ``fix setforce 0 0 0`` (it turns, it stays in place)."""
        sp = scene.spheres
        out = []
        turning = Lammps._turning(scene)
        for kind, extra in (("sphere", ""), ("disk", " disc")):
            idx = [i for i in np.nonzero(turning)[0] if _inertia_kind(sp.mass[i], sp.radius[i], sp.inertia[i]) == kind]
            if idx:
                out += [("group", f"turn_{kind} id {_deck.ids(idx)}"),
                        ("fix", f"integrate_{kind} turn_{kind} nve/bpm/sphere{extra}")]
        pinned = np.nonzero(sp.pinned)[0]
        if len(pinned):
            out += [("group", f"pinned id {_deck.ids(pinned)}"), ("fix", "pin pinned setforce 0 0 0")]
        return out

    @staticmethod
    def _skin(scene: Scene) -> float:
        """The neighbor skin (m): the largest radius with sphere-sphere contacts; otherwise it only sets
        the bin grid, and 2 % of the scene's extent keeps that grid small."""
        sp = scene.spheres
        skin = float(sp.radius.max())
        if not _deck.uses_sphere_contacts(scene):
            skin = max(skin, 0.02 * float(np.ptp(sp.position, axis=0).max()))
        return skin

    @staticmethod
    def _comm_cutoff(scene: Scene) -> float:
        """Ghost cutoff (m) for bonds across MPI ranks: twice the longest bond, rest or current."""
        b, sp = scene.bonds, scene.spheres
        longest = max(float(b.rest_length.max()),
                      float(np.linalg.norm(sp.position[b.j] - sp.position[b.i], axis=1).max()))
        return 2.0 * longest + 2.0 * float(sp.radius.max()) + Lammps._skin(scene)

    @staticmethod
    def _model(scene: Scene) -> str:
        """The granular model of pair_coeff and fix wall/gran: hooke with an absolute dashpot."""
        c = scene.contact
        if c.frictionless:
            tangential = "tangential linear_nohistory 0 0"
        else:
            tangential = f"tangential linear_history {_num(c.tangential_stiffness)} 0 {_num(c.friction)}"
        limit = " limit_damping" if c.tensile == "cutoff" else ""
        return f"hooke {_num(c.stiffness)} {_num(c.damping)} damping velocity {tangential}{limit}"

    @staticmethod
    def _drum_stages(drum, model: str) -> list[tuple[str, str]]:
        """The rotating drum as LAMMPS stages: the inside (``side in``) of a cylinder region along z,
        turned about its axis by the angle variable theta(t) (``rotate v_drum_angle``: omega t, or the
        ramp omega t^2 / (2 T) up to T and omega (t - T/2) after), and ``fix wall/gran/region`` with the
        scene's granular model. The region's velocity at a contact point is omega x (p - axis), with
        omega from theta's change over the step (``Region::set_velocity``): exact for a constant omega,
        omega at the middle of the step during a ramp."""
        cx, cy = (_num(float(v)) for v in drum.center)
        w, ramp = _num(drum.angular_velocity), _num(drum.ramp_time)
        if drum.ramp_time > 0:
            theta = f'"(time<{ramp})*0.5*{w}/{ramp}*time*time+(time>={ramp})*{w}*(time-0.5*{ramp})"'
        else:
            theta = f'"{w}*time"'
        return [("#", "the rotating drum: the inside of a turning cylinder region"),
                ("variable", f"drum_angle equal {theta}"),
                ("region", f"drum cylinder z {cx} {cy} {_num(drum.radius)} INF INF side in "
                           f"rotate v_drum_angle {cx} {cy} 0 0 0 1"),
                ("fix", f"drum all wall/gran/region granular {model} region drum")]

    @staticmethod
    def _load_fixes(scene: Scene, free) -> list[tuple[str, str]]:
        """The point loads and the drag as ``group`` and ``fix`` stages.

        A point load F on sphere i is ``fix addforce Fx Fy 0`` on a group of that sphere (a constant
        force, as the scene's). The drag gamma (1/s), a force -gamma m v and a torque -gamma I w on every
        moving sphere, is ``fix viscous`` (force -gamma' v) and ``fix viscous/sphere`` (torque
        -gamma' w) with gamma' = gamma m and gamma I on one group per distinct (m, I) of the spheres in
        ``free`` (those that move or, pinned in a beam scene, turn):
        the coefficients are the scene's products, so the force is the native engine's to the rounding
        of the sum. Both act on the velocity at force time (the half-step velocity of velocity Verlet),
        as the native engine's velocity-verlet."""
        sp, pl, out = scene.spheres, scene.point_loads, []
        for q in range(pl.n):
            fx, fy = (_num(c) for c in pl.force[q])
            out += [("group", f"load{q} id {int(pl.sphere[q]) + 1}"), ("fix", f"load{q} load{q} addforce {fx} {fy} 0")]
        if scene.drag and free.any():
            keys: dict = {}
            for i in np.nonzero(free)[0]:
                keys.setdefault((float(sp.mass[i]), float(sp.inertia[i])), []).append(i)
            g = float(scene.drag)
            out.append(("#", f"drag {_num(g)} 1/s: force -gamma m v, torque -gamma I w (per mass and inertia)"))
            for k, ((m, inertia), idx) in enumerate(keys.items()):
                out += [("group", f"drag{k} id {_deck.ids(idx)}"), ("fix",
                                                                    f"drag{k} drag{k} viscous {_num(g * m)}"),
                        ("fix", f"spindrag{k} drag{k} viscous/sphere {_num(g * inertia)}")]
        return out

    # -- the deck as data ----------------------------------------------------------------------------
    @staticmethod
    def build_deck(scene: Scene, dt: float, steps: int, record_every: int, ranks: int = 1,
                   checked: bool = False, angle_law: str = "cosine") -> list[tuple[str, str]]:
        """The LAMMPS input deck of ``scene`` as ordered ``(command, args)`` stages (comments are
        ``("#", text)``). ``dt`` (s), ``steps``, ``record_every`` (0: first and last state only),
        ``ranks`` (MPI ranks: only the processor grid depends on it), ``angle_law`` (a key of
        :data:`ANGLE_LAWS`: the angle style of angle springs)."""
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
        g = scene.gravity
        use_gravity = g is not None and bool(np.any(np.asarray(g) != 0))
        deck: list[tuple[str, str]] = [
            ("#", f"fiberdem scene: {n} spheres, {scene.bonds.n} bonds, {len(scene.rigid_fibers)} rigid fibers, "
                  f"{len(scene.walls)} walls, gravity {'on' if use_gravity else 'off'}, "
                  f"contacts {'on' if contacts else 'off'}"),
            ("units", "si"),
            ("dimension", "2"),
            ("boundary", "m m p"),
            ("atom_style", Lammps._atom_style(scene)),
            ("atom_modify", "map array sort 0 0"),
            ("newton", "off"),
            ("processors", "1 1 1" if ranks == 1 else "* * 1"),
        ]
        beams = scene.bending.beams.n > 0
        springs = Lammps.damped_bonds(scene)
        bpm = beams or springs
        if scene.bonds.n:
            if not bpm:  # a BPM bond style needs the box: after read_data, with its coefficients
                deck.append(("bond_style", "harmonic"))
            if scene.bending.angles.n:
                deck.append(("angle_style", ANGLE_LAWS[angle_law]))
            if pair or bpm:  # BPM bonds require these weights (1-2 pairs excluded, 1-3 and 1-4 kept)
                deck.append(("special_bonds", "lj/coul 0.0 1.0 1.0"))
        deck.append(("pair_style", "granular" if pair else "none"))
        comm = []
        if pair or bpm:
            comm.append("vel yes")  # granular pairs and BPM bonds need the ghosts' velocities
        if scene.bonds.n:
            comm.append(f"cutoff {_num(Lammps._comm_cutoff(scene))}")
        if comm:
            deck.append(("comm_modify", " ".join(comm)))
        deck.append(("read_data", DATA))
        if beams:
            _, table = Lammps.beam_bonds(scene)
            deck.append(("bond_style", BEAM_STYLE))
            deck += [("bond_coeff",
                      f"{t} {_num(kr)} {_num(ks)} 0 {_num(kb)} {BEAM_LIMITS} 0 0 0 0")
                     for t, (kr, ks, kb) in enumerate(table, start=1)]
        if springs:
            _, table = Lammps.spring_bond_types(scene)
            deck.append(("#", "bonds with dashpots: bpm/spring, force k (r - r0) + gamma dr/dt along the bond"))
            deck.append(("bond_style", SPRING_STYLE))
            deck += [("bond_coeff", f"{t} {_num(k)} {_num(SPRING_ECRIT)} {_num(c)}")
                     for t, (k, c) in enumerate(table, start=1)]
        masses = {}
        for i, m in enumerate(sp.mass):
            masses.setdefault(float(m), []).append(i)
        if len(masses) == 1:
            deck.append(("set", f"group all mass {_num(next(iter(masses)))}"))
        else:
            for k, (m, idx) in enumerate(masses.items()):
                deck += [("group", f"mass{k} id {_deck.ids(idx)}"), ("set", f"group mass{k} mass {_num(m)}")]
        deck += [("neighbor", f"{_num(Lammps._skin(scene))} bin"), ("neigh_modify", "delay 0 every 1 check yes")]
        if free.any():
            deck.append(("group", f"free id {_deck.ids(np.nonzero(free)[0])}"))
        if members.any():
            deck.append(("group", f"rigid id {_deck.ids(np.nonzero(members)[0])}"))
        if contacts:
            model = Lammps._model(scene)
            deck.append(("#", "contact law: k_n and the absolute dashpot eta_n of the scene (hooke, damping velocity)"))
            if pair:
                deck.append(("pair_coeff", f"* * {model}"))
                if members.any():
                    deck.append(("neigh_modify", "exclude molecule/intra rigid"))
            for k, wall in enumerate(scene.walls):
                style, lo, hi = Lammps._wall_plane(wall, k)
                deck.append(("fix", f"wall{k} all wall/gran granular {model} {style} {lo} {hi}"))
            if scene.drum is not None:
                deck += Lammps._drum_stages(scene.drum, model)
        if use_gravity:
            gv = np.asarray(g, float)
            mag = float(np.hypot(gv[0], gv[1]))
            deck.append(("fix",
                         f"gravity all gravity {_num(mag)} vector {_num(gv[0] / mag)} {_num(gv[1] / mag)} 0"))
        deck += Lammps._load_fixes(scene, free | (sp.pinned & ~members))
        if beams:
            deck += Lammps._beam_integration(scene)
        elif free.any():
            deck.append(("fix", "integrate free nve/sphere"))
        if members.any():
            deck.append(("fix", f"bodies rigid rigid molecule infile {RIGID}"))
        deck.append(("#", "planar motion: after fix rigid, as LAMMPS requires"))
        deck.append(("fix", "planar all enforce2d"))
        if bpm and Lammps.rest_positions(scene) is not None:
            moved = Lammps.rest_positions(scene)
            deck.append(("#", "BPM bonds: the reference state (rest lengths) is stored at the first force "
                              "evaluation; then the spheres go to the scene's positions"))
            deck.append(("run", "0"))
            deck += [("set", f"atom {i + 1} x {_num(sp.position[i, 0])} y {_num(sp.position[i, 1])}")
                     for i in range(n) if not np.array_equal(moved[i], sp.position[i])]
        deck.append(("timestep", _num(dt)))
        every = record_every if record_every > 0 else max(steps, 1)
        deck += [
            ("dump", f"record all custom {every} {DUMP} {' '.join(DUMP_COLUMNS)}"),
            ("dump_modify", 'record sort id format line "%d %.17g %.17g %.17g %.17g %.17g"'),
            ("dump", f"masses all custom {steps + 1} {MASSES} id mass"),
            ("dump_modify", 'masses sort id format line "%d %.17g"'),
            # the thermo temperature is never used; a lone 2D rigid body would have a negative count of
            # degrees of freedom after LAMMPS' default extra/dof of 2 ("degrees of freedom < 0")
            ("compute_modify", "thermo_temp extra/dof 0"),
            ("thermo_style", "custom step"),
            ("thermo", str(max(steps, 1))),
            ("run", str(int(steps))),
        ]
        return deck

    @staticmethod
    def data_text(scene: Scene, angle_law: str = "cosine") -> str:
        """The LAMMPS data file of ``scene``. Atoms: ``id type diameter density x y z`` (sphere) or
        ``id type x y z diameter density molecule`` (hybrid sphere bond); Velocities ``id vx vy vz wx wy
        wz``; Bond Coeffs ``type K r0`` with K = k/2; Bonds."""
        sp = scene.spheres
        n = sp.n
        lo = sp.position.min(0) - sp.radius.max()
        hi = sp.position.max(0) + sp.radius.max()
        margin = 0.5 * float((hi - lo).max())
        lo, hi = lo - margin, hi + margin
        zr = max(2.0 * float(sp.radius.max()), Lammps._skin(scene))
        molecular = Lammps._molecular(scene)
        types, table = _deck.bond_types(scene)
        mol = _deck.molecules(scene)
        out = ["LAMMPS data file written by fiberdem (SI units)", "", f"{n} atoms", "1 atom types"]
        bm = scene.bending.beams
        if bm.n:
            beam_rows, beam_table = Lammps.beam_bonds(scene)
            out += [f"{len(beam_rows)} bonds", f"{len(beam_table)} bond types"]
        elif Lammps.damped_bonds(scene):
            out += [f"{scene.bonds.n} bonds", f"{len(Lammps.spring_bond_types(scene)[1])} bond types"]
        elif scene.bonds.n:
            out += [f"{scene.bonds.n} bonds", f"{len(table)} bond types"]
        elif molecular:
            out += ["0 bonds", "1 bond types"]
        an = scene.bending.angles
        if an.n:
            angle_types, angle_k = Lammps.angle_coeffs(scene)
            out += [f"{an.n} angles", f"{len(angle_k)} angle types"]
        out += ["", f"{_num(lo[0])} {_num(hi[0])} xlo xhi",
                f"{_num(lo[1])} {_num(hi[1])} ylo yhi",
                f"{_num(-zr)} {_num(zr)} zlo zhi", "",
                "Atoms # " + ("bpm/sphere" if bm.n else "hybrid" if molecular else "sphere"), ""]
        start = Lammps.rest_positions(scene) if bm.n or Lammps.damped_bonds(scene) else None
        pos = sp.position if start is None else start  # BPM bonds: their reference state, moved after `run 0`
        for i in range(n):
            r = float(sp.radius[i])
            x, y = _num(pos[i, 0]), _num(pos[i, 1])
            d, rho = _num(2 * r), _num(Lammps.density_for(float(sp.mass[i]), r))
            if bm.n:  # bpm/sphere: id molecule type diameter density x y z
                out.append(f"{i + 1} {int(mol[i])} 1 {d} {rho} {x} {y} 0")
            else:
                out.append(f"{i + 1} 1 {x} {y} 0 {d} {rho} {int(mol[i])}" if molecular
                           else f"{i + 1} 1 {d} {rho} {x} {y} 0")
        out += ["", "Velocities", ""]
        v, w = sp.velocity, sp.angular_velocity
        if bm.n:  # a fixed sphere stays in place, a clamp does not turn (the native engine ignores both)
            v = np.where(sp.fixed[:, None], 0.0, v)
            w = np.where(sp.fixed & ~sp.pinned, 0.0, w)
        for i in range(n):
            out.append(f"{i + 1} {_num(v[i, 0])} {_num(v[i, 1])} 0 0 0 {_num(w[i])}")
        if bm.n:  # the coefficients are in the deck (bond_coeff after read_data: a BPM style needs the box)
            out += ["", "Bonds", ""]
            out += [f"{q + 1} {t} {i + 1} {j + 1}" for q, (i, j, t) in enumerate(beam_rows)]
        elif Lammps.damped_bonds(scene):  # bpm/spring: the coefficients are in the deck, after read_data
            spring_types, _ = Lammps.spring_bond_types(scene)
            b = scene.bonds
            out += ["", "Bonds", ""]
            out += [f"{q + 1} {int(spring_types[q])} {int(b.i[q]) + 1} {int(b.j[q]) + 1}" for q in range(b.n)]
        elif scene.bonds.n:
            out += ["", "Bond Coeffs", ""]
            for t, (k, rest) in enumerate(table, start=1):
                out.append(f"{t} {_num(k / 2.0)} {_num(rest)}")  # harmonic: E = K (r - r0)^2, K = k/2
            out += ["", "Bonds", ""]
            b = scene.bonds
            for q in range(b.n):
                out.append(f"{q + 1} {int(types[q])} {int(b.i[q]) + 1} {int(b.j[q]) + 1}")
        if an.n:
            out += ["", "Angle Coeffs", ""]
            if angle_law == "exact":
                out += [f"{t} 0 {Lammps.angle_expression(k)}" for t, k in enumerate(angle_k, start=1)]
            else:
                out += [f"{t} {_num(k)}" for t, k in enumerate(angle_k, start=1)]  # cosine: K = k_b
            out += ["", "Angles", ""]
            out += [f"{q + 1} {int(angle_types[q])} {int(an.i[q]) + 1} {int(an.j[q]) + 1} {int(an.k[q]) + 1}"
                    for q in range(an.n)]
        return "\n".join(out) + "\n"

    @staticmethod
    def rigid_text(scene: Scene) -> str:
        out = ["# fix rigid infile: id mass xcm ycm zcm ixx iyy izz ixy ixz iyz vxcm vycm vzcm lx ly lz "
               "ixcm iycm izcm (SI; from the scene)", str(len(scene.rigid_fibers))]
        for row in _deck.rigid_bodies(scene):
            out.append(" ".join([str(row[0])] + [_num(v) for v in row[1:]] + ["0", "0", "0"]))
        return "\n".join(out) + "\n"

    @staticmethod
    def _write_inputs(scene: Scene, folder, dt: float, steps: int, record_every: int, ranks: int = 1,
                      checked: bool = False, angle_law: str = "cosine") -> dict:
        """Write the deck (:data:`DECK`), the data file (:data:`DATA`) and, with rigid fibers, the
        bodies' file (:data:`RIGID`) into ``folder``; return their paths."""
        return _deck.write_files(folder, Lammps.build_deck(scene, dt, steps, record_every, ranks, checked,
                                                           angle_law),
                                 Lammps.data_text(scene, angle_law),
                                 Lammps.rigid_text(scene) if scene.rigid_fibers else None)

    # -- reading the output --------------------------------------------------------------------------
    @staticmethod
    def _read(folder, scene: Scene, *, dt: float, steps: int, record_every: int, integrator: str,
              version: str, ranks: int = 1) -> RunResult:
        """The finished run in ``folder`` as a :class:`RunResult` (:func:`fiberdem.engines._deck.read`:
        the dump, the masses bit for bit, the loop time), with the ranks it ran on."""
        return _deck.read(folder, scene, engine=NAME, label="LAMMPS", dt=dt, steps=steps, record_every=record_every,
                          integrator=integrator, version=version, counters={"ranks": int(ranks)})

    # -- the engine ----------------------------------------------------------------------------------
    @staticmethod
    def _ranks(value) -> int:
        ranks = int(value)
        if ranks != float(value) or ranks < 1:
            raise ValueError(value)
        return ranks

    name = NAME
    install = INSTALL
    capabilities = CAPABILITIES
    default_integrator = default_integrator
    default_tensile = default_tensile
    style = {"color": "C4", "marker": "P", "label": "LAMMPS"}
    @staticmethod
    def _angle_law(value) -> str:
        if value not in ANGLE_LAWS:
            raise ValueError(value)
        return str(value)

    options = {"ranks": (_ranks, "an integer >= 1 (MPI ranks on this machine)"),
               "angle_law": (_angle_law, " or ".join(map(repr, ANGLE_LAWS)) + " (the angle formulation's law: "
                             "cosine, k_b (1 - cos theta), fast; exact, 1/2 k_b theta^2 by angle_style lepton, "
                             "about 1 ms per step)")}
    #: measured 17 us/step at N = 1000 and 171 at N = 10 000 (string, one rank); start-up above
    cost = (2e-5, 5e-6)
    #: the cost (s) per step and angle type of ``angle_law`` exact beyond ``cosine``'s: Lepton parses
    #: and differentiates each type's expression at every step (measured 1.05 ms, the cantilever's one
    #: type; 1.35 ms, the fiber pile's, on the shared machine)
    exact_angle_step_s = 1.5e-3

    def run_checked(self, scene, *, dt, steps, integrator, record_every, run_dir=None, keep_run=None,
                    time_limit=None, **options) -> RunResult:
        """:meth:`ExternalEngine.run_checked`, with the time limit's estimate (when neither ``time_limit``
        nor ``$FIBERDEM_TIME_LIMIT`` gives it) raised by :attr:`exact_angle_step_s` per step and angle
        type under ``angle_law`` exact."""
        if (time_limit is None and options.get("angle_law") == "exact" and scene.bending.angles.n
                and not os.environ.get(TIME_LIMIT_ENV, "").strip()):
            n_types = len(np.unique(scene.bending.angles.stiffness))
            time_limit = (self.time_limit(scene, int(steps))
                          + SAFETY * max(int(steps), 1) * n_types * self.exact_angle_step_s)
        return super().run_checked(scene, dt=dt, steps=steps, integrator=integrator, record_every=record_every,
                                   run_dir=run_dir, keep_run=keep_run, time_limit=time_limit, **options)

    def _missing(self, scene, integrator=None):
        """The contract's checks, then those of the beam formulation (:meth:`beam_bonds`)."""
        miss = super()._missing(scene, integrator)
        bm, sp = scene.bending.beams, scene.spheres
        if miss is not None or not bm.n:
            return miss
        if np.any(scene.bonds.damping != 0):
            return ("bond_damping", "bonds.damping", float(np.max(scene.bonds.damping)),
                    "0 with the beam formulation (bonds without a dashpot)")
        if scene.bending.angles.n:
            return ("bending", "bending_model", "angle and beam in one scene",
                    "one formulation per scene (BPM bond styles cannot be used with three-body terms)")
        bonded = {(int(i), int(j)) for i, j in zip(scene.bonds.i, scene.bonds.j)}
        for q in range(bm.n):
            i, j = int(bm.i[q]), int(bm.j[q])
            if (i, j) not in bonded and (j, i) not in bonded:
                return ("bending", f"beams[{q}]", f"spheres {i} and {j} without a bond",
                        "a beam bond beside an axial bond of the same spheres (as flexible fibers have)")
        turning = Lammps._turning(scene)
        for i in np.nonzero(turning)[0]:
            if _inertia_kind(sp.mass[i], sp.radius[i], sp.inertia[i]) not in ("sphere", "disk"):
                return ("bending", f"spheres.inertia[{i}]", float(sp.inertia[i]),
                        "2/5 m r^2 or 1/2 m r^2 for a turning sphere of a beam scene (fix nve/bpm/sphere)")
        return beam_start_miss(scene, BEAM_START_RTOL, "LAMMPS' BPM bonds")

    def available(self) -> bool:
        try:
            Lammps.executable()
        except EngineNotFoundError:
            return False
        return EXECUTABLE is not None or Lammps._lib_dir() is not None

    def version(self) -> str:
        """``"LAMMPS 22 Jul 2025 - Update 4"``, read from ``lmp -h`` (in a scratch folder, under the
        contract's probe time limit)."""
        exe = Lammps.executable()
        if exe not in _VERSIONS:
            with tempfile.TemporaryDirectory() as tmp:
                out = probe([exe, "-h", "-log", "none"], cwd=tmp, env=self.child_env())
            text = out.stdout + out.stderr
            m = re.search(r"Simulator - ([0-9]+ \w+ [0-9]{4}(?: - Update [0-9]+)?)", text)
            if m is None:
                raise EngineError(NAME, f"cannot read a version from `{exe} -h`: {text.strip()[:200]!r}")
            _VERSIONS[exe] = f"LAMMPS {m.group(1)}"
        return _VERSIONS[exe]

    def not_found(self) -> EngineNotFoundError:
        try:
            Lammps.executable()
        except EngineNotFoundError as exc:
            return exc
        return EngineNotFoundError(f"{LIBMPI} (the mpich wheel) not found beside {sys.prefix}; install it "
                                   f"with: {INSTALL}")

    def child_env(self, ranks: int = 1, **options) -> dict:
        env = dict(os.environ)
        env["OMP_NUM_THREADS"] = "1"
        if ranks > 1:
            env.update(MPI_ENV)
        lib = Lammps._lib_dir()
        if lib is not None:
            env["LD_LIBRARY_PATH"] = os.pathsep.join([str(lib)] + [p for p in env.get("LD_LIBRARY_PATH", "").split(
                os.pathsep) if p])
        return env

    def write_inputs(self, scene, folder, dt, steps, record_every, ranks: int = 1, checked: bool = False,
                     **options) -> dict:
        paths = Lammps._write_inputs(scene, folder, dt, steps, record_every, ranks, checked,
                                     options.get("angle_law", "cosine"))
        _deck.clear_outputs(folder)
        return paths

    def command(self, folder, ranks: int = 1, **options) -> list:
        lmp = [Lammps.executable(), "-in", DECK, "-log", LOG, "-screen", SCREEN, "-nocite"]
        if ranks == 1:
            return lmp
        return [Lammps.mpiexec(), "-n", str(ranks)] + lmp

    def error_line(self, folder, stdout, stderr):
        return _deck.error_line(folder, stdout, stderr)

    def read(self, folder, scene, *, dt, steps, record_every, integrator, version, ranks: int = 1,
             **options) -> RunResult:
        return Lammps._read(folder, scene, dt=dt, steps=steps, record_every=record_every, integrator=integrator,
                            version=version, ranks=ranks)


ENGINE = Lammps()

#: the module-level names other modules call: the engine's methods
run = ENGINE.run
build_deck = Lammps.build_deck
data_text = Lammps.data_text
rest_positions = Lammps.rest_positions
executable = Lammps.executable
child_env = ENGINE.child_env
version = ENGINE.version
available = ENGINE.available
beam_bonds = Lammps.beam_bonds


__all__ = ["ENGINE", "NAME", "Lammps", "available", "version", "default_integrator", "supported_integrators", "run",
           "build_deck", "data_text", "rest_positions", "beam_bonds", "read_dump", "executable", "child_env"]
