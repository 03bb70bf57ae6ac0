"""The YADE engine: Scene -> a plain YADE Python script -> run in module mode -> parsed result.

YADE (Debian ``yade``, 2023.02a) belongs to the system Python: the generated script is run with
:data:`PYTHON` (``/usr/bin/python3``) in a separate process and imports YADE as a module
(``sys.path.insert(0, YADE_PY); import yade``). The ``yade`` launcher is never used: it opens a
Python TCP prompt (ports 9000+) and an XML-RPC server (21000+) on all interfaces at every start.
The child runs with ``OMP_NUM_THREADS=1`` (two OpenMP threads on a small scene were 20x slower), in
its own run folder (the script, its log ``yade.log`` and its result ``result.npz``; deleted after a
successful read unless kept, see :class:`fiberdem.engines.base.ExternalEngine`), under the engine
contract's time limit.

How the scene maps to YADE (SI throughout, no unit conversion; the plane is z = 0):

- **Spheres** ``utils.sphere`` with the scene's mass and inertia written into ``state.mass`` and
  ``state.inertia`` (the material density plays no role). The planar constraint is
  ``blockedDOFs = "zXY"`` (no z translation, rotation about z only); a fixed sphere is
  ``blockedDOFs = "xyzXYZ"`` with zero velocity.
- **Rigid fibers** are clumps (``O.bodies.appendClumped``). YADE computes a clump's mass, centre and
  inertia from its members' *volumes and densities* (a member's ``state.mass`` is ignored), so each
  member gets a material of density m / (4/3 pi r^3); YADE then sums the members' 2/5 m r^2 with the
  parallel-axis rule (exact: the members touch without overlapping) and turns the clump to its
  principal axes (z is one of them for a planar clump). The script checks that the clump's mass,
  centre and inertia about z equal the scene's (Eq. 10, Eq. 11 corrected) to 1e-12 relative and stops
  otherwise. ``member="disk"`` (1/2 m r^2): YADE's sum would use 2/5 m r^2, so the script sets the
  clump's principal moment about z, the only one that acts in the plane, to the scene's value. The
  clump gets the fiber's CM velocity, its angular velocity and the matching angular momentum
  ``angMom = I w`` (the variable YADE integrates for aspherical bodies).
- **Contacts** ``ViscElMat`` with ``kn``, ``cn``, ``ks`` given explicitly, ``cs = 0`` (no tangential
  dashpot, as Eq. 8) and ``frictionAngle = atan(mu)`` (``ks = 0``, ``frictionAngle = 0``: frictionless).
  ``Ip2_ViscElMat_ViscElMat_ViscElPhys`` combines the two materials' kn, cn, ks in series,
  ``1/(1/a + 1/b)``, so each material carries **twice** the contact value (a wall is made of the same
  material), and takes the smaller friction angle (the same). Friction
  (``Law2_ScGeom_ViscElPhys_Basic``, ``pkg/dem/ViscoelasticPM.cpp``): the shear force is the history,
  ``shearForce += ks dt v_s`` with the contact point's tangential velocity (the stored velocity:
  Eq. 8's update), rotated with the contact; where ``|shearForce|`` exceeds ``tan(frictionAngle)`` times
  the normal force *clipped at zero* it is scaled back onto that limit: the ``compressive`` limit,
  the same as ``absolute`` under the cutoff. Unlike Eq. 5 the contact point is the middle of the
  overlap, so the lever arm at a wall is r - delta/2, not r. ``Law2_ScGeom_ViscElPhys_Basic``: ``F = kn delta + cn v_n`` while ``delta >= 0`` and
  **clipped at zero** when the dashpot would pull: this is the scene's ``tensile = "cutoff"``
  (YADE's ``default_tensile``); a scene asking for ``"tail"`` is refused before the run (YADE has no
  law with the tail). Walls are ``utils.wall`` (axis-aligned lines only; the sense
  is the scene's allowed half-plane); a collider runs only when the scene needs contacts; sphere-sphere
  contacts are switched off through the collider's ``avoidSelfInteractionMask`` when the contact law
  has ``sphere_sphere = False``. Members of one clump never touch each other.
- **Drum** (``drum.kind`` ``"polygon/rigid"`` only): one standing facet per face of the N-gon, the
  triangle (2A - M, -H), (2B - M, -H), (M, H) (A, B the face's ends, M its middle, H =
  :data:`DRUM_HALF_HEIGHT` times the largest radius) whose z = 0 section is exactly the face (two
  coplanar triangles per face would both touch a sphere near their shared edge). Each facet carries the
  turning drum's rigid-body velocity field, ``state.vel = omega z x (pos_f - c)`` and ``state.angVel =
  omega z``, so that ``Law2_ScGeom_ViscElPhys_Basic`` sees ``vel + angVel x (cp - pos_f) = omega z x
  (cp - c)`` at the contact point cp (the middle of the overlap: lever arm r - delta/2). NewtonIntegrator
  moves every body that has a velocity, so a ``PyRunner`` after it (``initRun``: the first step too)
  puts every facet back at its position and orientation. Contacts are ``Ig2_Facet_Sphere_ScGeom`` with
  the walls' ViscElMat, one interaction (and shear history) per facet. A ramp (``drum.ramp_time`` > 0)
  is refused.
- **Bonds** (flexible fibers) are cohesive interactions created by hand
  (``utils.createInteraction``) with ``CohFrictMat(isCohesive=True, momentRotationLaw=False)``,
  huge cohesion, ``frictionAngle = 0``, ``Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True)``
  and ``Law2_ScGeom6D_CohFrictPhys_CohesionMoment``. Per bond ``phys.kn = k``, ``phys.ks = 0`` and
  ``phys.unp = r_i + r_j - l0``: the law's normal force ``kn (delta - unp)`` with
  ``delta = r_i + r_j - l`` is then the scene's ``-k (l - l0)`` (compression positive), a linear spring of
  rest length ``l0`` that resists tension and compression alike (measured: a bond at 10 N prestress
  carries 10.000000000000023 N = k (a - l0)). YADE's cohesive law has no dashpot: a bond with
  ``damping > 0`` is refused (:class:`~fiberdem.errors.ParameterError`).
- **Bonds with contacts.** One ``InteractionLoop`` holds both laws: ``Ig2_Sphere_Sphere_ScGeom6D`` for
  every sphere pair (the cohesive law needs ScGeom6D; the viscoelastic law reads only its ScGeom part),
  ``Ip2_ViscElMat_ViscElMat_ViscElPhys`` and ``Ip2_CohFrictMat_CohFrictMat_CohFrictPhys``, and the two
  Law2 functors, dispatched on the interaction's physics. A sphere of a bond is made of the cohesive
  material until its bonds are made (``utils.createInteraction``: CohFrictPhys), then takes the
  contact material (``body.material``). A pair has one interaction: the bond, which the cohesive law
  never erases, so a bonded pair never gets a contact, while every other pair (spheres of one fiber
  too, when it folds) and every sphere-wall pair gets a ViscElPhys contact from the collider: the
  native rule (only bonded partners are kept out of the contacts).
- **Beams** (the ``beam`` formulation of bending): the same cohesive interactions with
  ``momentRotationLaw=True`` and, per bond, ``phys.ks = k_s`` and ``phys.kr = k_r`` (YADE's default
  would be kr = alphaKr ks R1 R2; a bond without a beam keeps ks = 0 and no moment). The shear force
  is ks times the relative displacement of the contact point (ScGeom6D: the middle of the bond for
  touching spheres, the velocity levers the radii r_i, r_j: u_s = w_j - w_i - r_i phi_i - r_j phi_j),
  the moment kr times the relative rotation (``ScGeom6D.getBending()``, total form), which are the
  scene's two springs one to one in the linear regime. The shear force is incremental and YADE's first
  step would add dt v_s of the stored velocity v(-dt/2) although the spheres have not moved: the script
  starts it at +ks dt v_s and marks the bond as not fresh (a fresh bond's shear force is zeroed), which
  removed a period difference of 1.3e-5 (cantilever N = 13, mode 3), first order in dt. A pinned
  sphere is ``blockedDOFs = "xyzXY"``. The bonds are made by hand (``utils.createInteraction``), so
  spheres that exactly touch all get one (the collider would miss some unless
  ``interactionDetectionFactor`` were above 1). Measured against the native symplectic Euler: periods
  equal to 1.6e-15 (cantilever N = 13, mode 1), 5.1e-12 (mode 2) and 1.1e-9 (mode 3, growing as A^2:
  9.9e-8 at A = 1e-3 L, the incremental shear force turned with the contact against the total law).
  The ``angle`` formulation is refused: YADE's DEM laws have no three-body spring.
- **Point loads** are permanent forces (``O.forces.setPermF``, the sum of a sphere's loads); the
  **drag** gamma is a ``PyRunner`` every step (``initRun``: the first step too) after the
  interactions, adding -gamma m v and -gamma I w of the stored velocities (the native symplectic
  Euler's v_n) to every sphere that moves or turns: the native trajectory to rounding (measured
  2e-19 m). cantilever-static (beam, N = 13, P L^2/EI = 1): tip deflection -4.4e-8 from the native
  one, -5.9e-10 at P L^2/EI = 0.1 (quadratic in the load: the geometric term of the beams above).
- **Gravity** ``NewtonIntegrator(gravity=(gx, gy, 0))`` only when the scene has gravity;
  ``damping = 0`` always (YADE's default numerical damping 0.2 would be a different model).

Integrator. YADE's ``NewtonIntegrator`` is the leapfrog ``v(t+dt/2) = v(t-dt/2) + dt F(x(t))/m``,
``x(t+dt) = x(t) + dt v(t+dt/2)``, with velocity-dependent forces evaluated with the stored velocity.
It is the native engine's ``symplectic-euler`` step for step, once the stored velocity is read as
the native v_n: the scene's initial velocity is written unchanged into ``state.vel`` (YADE then
treats it as v(-dt/2)), and the recorded velocities are YADE's stored ones. Rigid-body rotation of a
clump uses YADE's default ``exactAsphericalRot`` quaternion update: about the principal z axis it
gives ``w`` exactly and the angle to O((w dt)^3) per step.

Recording. A ``PyRunner`` placed *first* in ``O.engines`` with ``iterPeriod = record_every`` sees the
state after ``O.iter`` steps, at steps record_every, 2 record_every, ...; the initial and (when a
multiple) the final state are recorded around ``O.run``. ``loop_s`` is the time around
``O.run(steps, True)`` measured inside the script (recording included, start-up and set-up not).

Scenes the adapter refuses (:data:`CAPABILITIES`; :class:`~fiberdem.errors.ParameterError`, before
any run): the tail, bonds with dashpots, walls that are not axis-aligned.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import EngineError, EngineNotFoundError, OutputError
from ..scene import Scene
from .base import Capabilities, ExternalEngine, RunResult, beam_start_miss, check_finite_records, probe

NAME = "yade"
default_integrator = "symplectic-euler"
#: the end-of-contact convention this engine applies when a benchmark leaves it open
default_tensile = "cutoff"
supported_integrators = ("symplectic-euler",)

#: The system Python that can import YADE (the project's venv cannot).
PYTHON = "/usr/bin/python3"
#: YADE's module folder (Debian package ``yade``, double precision).
YADE_PY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
#: The exact install command (as root; ``make engines`` runs it).
INSTALL = "apt-get install -y yade"

#: What the adapter can represent (:class:`fiberdem.engines.base.Capabilities`).
CAPABILITIES = Capabilities(
    integrators=supported_integrators, tensile=("cutoff",), bonds=True, bond_damping=False,
    friction=True, friction_limit=("compressive",),
    drum=("polygon/rigid",), drum_ramp=False, lever_arm=("contact-point",), history=("first-order",),
    walls="axis-aligned", bonds_with_contacts=True,
    rigid_fibers=True,
    member_inertia=("sphere", "disk"), bending=("beam",), point_loads=True, drag=True,
    why={"bending": "the beam formulation is CohFrictPhys with moments (stress-free at the run's start); YADE's "
                    "DEM laws have no three-body angle spring",
         "drum": "the adapter writes the drum as standing facets, one per face, carrying the turning drum's "
                 "velocity omega z x (p - c) (drum.facets >= 3, drum.facet_velocity = 'rigid')",
         "drum_ramp": "the adapter gives the drum's facets one constant angular velocity",
         "lever_arm": "Law2_ScGeom_ViscElPhys_Basic takes velocity and torque at the contact point, "
                      "c1x = contactPoint - pos (r - delta/2 between spheres and at the drum's facets, r - delta at a wall)",
         "history": "ScGeom::rotate turns the shear force to first order, F -= F x (n_old x n_new)",
         "tensile": "its viscoelastic law Law2_ScGeom_ViscElPhys_Basic clips the tensile contact force; "
                    "leave tensile unset or --set tensile=cutoff",
         "bond_damping": "YADE's cohesive law Law2_ScGeom6D_CohFrictPhys_CohesionMoment has no dashpot",
         "friction_limit": "Law2_ScGeom_ViscElPhys_Basic limits the shear force by tan(frictionAngle) times the "
                           "normal force clipped at zero",
         "walls": "YADE's Wall is a plane normal to a coordinate axis",
         "integrators": "YADE's NewtonIntegrator is the leapfrog (symplectic Euler)"})

#: The drum facets' half height (z) in units of the largest sphere radius (the spheres stay in z = 0).
DRUM_HALF_HEIGHT = 5.0

#: Tolerance (rad) on a beam bond's direction at the run's start against its rest direction.
BEAM_START_TOL = 1e-12

SCRIPT = "script.py"
LOG = "yade.log"
RESULT = "result.npz"

#: Relative tolerance of the script's check of the clump mass and inertia against the scene's.
CLUMP_RTOL = 1e-12
#: Lines of the log quoted by :class:`~fiberdem.errors.EngineError`.
QUOTE_LINES = 6


def _f(x) -> str:
    """A float as the shortest literal that reads back exactly."""
    return repr(float(x))


class Yade(ExternalEngine):
    """YADE under the engine contract: check -> :meth:`write_inputs` -> ``python3 script.py``
    (time limit, process group, ``OMP_NUM_THREADS=1``) -> :meth:`read`. The run folder keeps the
    script, its log ``yade.log`` and its result until a successful read."""

    @staticmethod
    def _not_found() -> EngineNotFoundError:
        return EngineNotFoundError(
            f"YADE not found: {PYTHON} cannot import yade from {YADE_PY}; install it with `{INSTALL}`")

    @staticmethod
    @functools.cache
    def _probe_version(python: str, yade_py: str) -> str:
        code = f"import sys; sys.path.insert(0, {yade_py!r}); import yade.config as c; print(c.version)"
        out = probe([python, "-c", code], env=ENGINE.child_env())
        lines = [ln for ln in out.stdout.splitlines() if ln.strip()]
        if out.returncode != 0 or not lines:
            raise EngineError(NAME, Yade._last_lines(out.stderr or out.stdout))
        return f"YADE {lines[-1].strip()}"

    @staticmethod
    def _last_lines(text: str, n: int = QUOTE_LINES) -> str:
        lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
        return " | ".join(lines[-n:]) if lines else "(no output)"

    # -- scene -> data ----------------------------------------------------------------------------------
    @staticmethod
    def _wall_axis(k: int, wall) -> tuple[int, float, int]:
        """(axis, position along it, sense) of an axis-aligned scene wall (the capabilities refuse others)."""
        n = np.asarray(wall.normal, float)
        for axis in (0, 1):
            other = 1 - axis
            if n[other] == 0.0 and abs(n[axis]) == 1.0:
                return axis, float(wall.point[axis]), int(np.sign(n[axis]))
        raise AssertionError(f"walls[{k}] is not axis-aligned: refused by CAPABILITIES before the script")

    @staticmethod
    def scene_data(scene: Scene) -> dict:
        """The scene as the plain data the script holds (lists of numbers)."""
        sp = scene.spheres
        body = scene.body_of()
        rows = []
        for i in range(sp.n):
            fixed, pinned = bool(sp.fixed[i]), bool(sp.pinned[i])
            vel = (0.0, 0.0) if fixed else tuple(sp.velocity[i])
            w = 0.0 if fixed and not pinned else float(sp.angular_velocity[i])
            if body[i] >= 0:
                w = float(scene.rigid_fibers[body[i]].angular_velocity)
            rows.append((float(sp.position[i, 0]), float(sp.position[i, 1]), float(vel[0]), float(vel[1]), w,
                         float(sp.radius[i]), float(sp.mass[i]), float(sp.inertia[i]), fixed, pinned))
        fibers = [([int(m) for m in f.members], (float(f.velocity[0]), float(f.velocity[1])),
                   float(f.angular_velocity), f.mass(sp), f.inertia(sp), f.member) for f in scene.rigid_fibers]
        bonds = [list(row) for row in Yade.bond_rows(scene)]
        walls = [Yade._wall_axis(k, w) for k, w in enumerate(scene.walls)] if scene.needs_contacts else []
        g = scene.gravity
        gravity = None if g is None or not np.any(np.asarray(g) != 0) else (float(g[0]), float(g[1]))
        c = scene.contact
        contact = None
        if scene.needs_contacts:
            frictionless = c.frictionless
            contact = {"kn": float(c.stiffness), "cn": float(c.damping), "sphere_sphere": bool(c.sphere_sphere),
                       "tensile": c.tensile, "ks": 0.0 if frictionless else float(c.tangential_stiffness),
                       "mu": 0.0 if frictionless else float(c.friction)}
        pl = scene.point_loads
        loads: dict = {}
        for q in range(pl.n):  # several loads on one sphere: their sum (one permanent force per body)
            f = loads.setdefault(int(pl.sphere[q]), [0.0, 0.0])
            f[0] += float(pl.force[q, 0])
            f[1] += float(pl.force[q, 1])
        drum = None
        if scene.drum is not None and scene.needs_contacts:
            dr = scene.drum
            h = DRUM_HALF_HEIGHT * float(sp.radius.max())
            vert = dr.vertices()
            facets = []
            for j in range(len(vert)):
                a, b = vert[j - 1], vert[j]
                mid = 0.5 * (a + b)
                p0, p1 = 2.0 * a - mid, 2.0 * b - mid
                facets.append(((float(p0[0]), float(p0[1]), -h), (float(p1[0]), float(p1[1]), -h),
                               (float(mid[0]), float(mid[1]), h)))
            drum = {"center": (float(dr.center[0]), float(dr.center[1])), "omega": float(dr.angular_velocity),
                    "facets": facets}
        return {"spheres": rows, "fibers": fibers, "bonds": bonds, "walls": walls, "drum": drum, "gravity": gravity,
                "contact": contact, "moments": bool(scene.bending.beams.n),
                "loads": [(i, f[0], f[1]) for i, f in loads.items()], "drag": float(scene.drag)}

    @staticmethod
    def bond_rows(scene: Scene) -> list[tuple]:
        """(i, j, kn, l0, ks, kr) of every cohesive interaction: the scene's bonds (kn = k, rest length
        l0), each with the shear and bending stiffness of the beam bond between the same spheres (ks =
        k_s, kr = k_r; 0, 0 without one); a beam without a bond has kn = 0 and l0 its length at the
        run's start. See the module docstring (beams) for why these map one to one."""
        bd, bm, sp = scene.bonds, scene.bending.beams, scene.spheres
        rows = {(int(bd.i[k]), int(bd.j[k])): [float(bd.stiffness[k]), float(bd.rest_length[k]), 0.0, 0.0]
                for k in range(bd.n)}
        for q in range(bm.n):
            i, j = int(bm.i[q]), int(bm.j[q])
            key = (j, i) if (j, i) in rows and (i, j) not in rows else (i, j)
            if key not in rows:
                rows[key] = [0.0, float(np.hypot(*(sp.position[j] - sp.position[i]))), 0.0, 0.0]
            rows[key][2:] = [float(bm.shear[q]), float(bm.bending[q])]
        return [(i, j, *v) for (i, j), v in rows.items()]

    @staticmethod
    def _rows(rows, fmt) -> str:
        return "".join(f"\n    {fmt(r)}," for r in rows)

    @staticmethod
    def build_script(scene: Scene, dt: float, steps: int, record_every: int, checked: bool = False) -> str:
        """The YADE script (text) that runs ``scene`` for ``steps`` steps of ``dt`` seconds, recording every
        ``record_every`` steps (0: the initial and the final state) into ``result.npz`` beside itself."""
        if not checked:  # a run's Engine.prepare has checked both
            scene.validate()
            ENGINE.refuse_unsupported(scene)
        d = Yade.scene_data(scene)
        sp_rows = Yade._rows(d["spheres"],
                             lambda r: "(" + ", ".join(_f(x) for x in r[:8]) + f", {r[8]!r}, {r[9]!r})")
        fib_rows = Yade._rows(d["fibers"],
                              lambda f: f"({list(f[0])!r}, ({_f(f[1][0])}, {_f(f[1][1])}), {_f(f[2])}, "
                                                f"{_f(f[3])}, {_f(f[4])}, {f[5]!r})")
        bond_text = Yade._rows(d["bonds"],
                               lambda b: f"({b[0]}, {b[1]}, {_f(b[2])}, {_f(b[3])}, {_f(b[4])}, {_f(b[5])})")
        wall_rows = Yade._rows(d["walls"], lambda w: f"({w[0]}, {_f(w[1])}, {w[2]})")
        dr = d["drum"]
        drum = "None" if dr is None else (
            f"{{'center': ({_f(dr['center'][0])}, {_f(dr['center'][1])}), 'omega': {_f(dr['omega'])}, 'facets': ["
            + "".join("\n    (" + ", ".join("(" + ", ".join(_f(c) for c in p) + ")" for p in tri) + "),"
                      for tri in dr["facets"])
            + "\n]}")
        g = d["gravity"]
        gravity = "None" if g is None else f"({_f(g[0])}, {_f(g[1])})"
        c = d["contact"]
        contact = "None" if c is None else (f"{{'kn': {_f(c['kn'])}, 'cn': {_f(c['cn'])}, 'ks': {_f(c['ks'])}, "
                                            f"'mu': {_f(c['mu'])}, 'sphere_sphere': {c['sphere_sphere']!r}}}")
        n = scene.n_spheres
        def count(k, what):
            return f"{k} {what}" + ("" if k == 1 else "s")

        summary = (f"{count(n, 'sphere')}, {count(len(d['fibers']), 'rigid fiber')} (clumps), "
                   f"{count(len(d['bonds']), 'bond')}, {count(len(d['walls']), 'wall')}, "
                   f"{'a drum of ' + count(len(dr['facets']), 'facet') + ', ' if dr else ''}"
                   f"gravity {'on' if g else 'off'}, contacts "
                   f"{'on (ViscElMat, normal force cut at zero)' if c else 'off (no collider)'}")
        return _TEMPLATE.format(
            version=__version__, summary=summary, python=PYTHON, yade_py=YADE_PY,
            dt=_f(dt), steps=int(steps), record_every=int(record_every), spheres=sp_rows, fibers=fib_rows,
            bonds=bond_text, moments=d["moments"], loads=Yade._rows(d["loads"],
                                                                    lambda r: f"({r[0]}, {_f(r[1])}, {_f(r[2])})"),
            drag=_f(d["drag"]), walls=wall_rows, drum=drum, gravity=gravity, contact=contact, clump_rtol=CLUMP_RTOL,
            result=RESULT,
        )

    @staticmethod
    def _write_inputs(scene: Scene, folder, dt: float, steps: int, record_every: int, checked: bool = False) -> dict:
        """Write the script into ``folder``; return the paths ``{"script", "log", "result"}`` (the last
        two are written by the run)."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        text = Yade.build_script(scene, dt, steps, record_every, checked)
        script = folder / SCRIPT
        script.write_text(text)
        return {"script": script, "log": folder / LOG, "result": folder / RESULT}

    # -- run -------------------------------------------------------------------------------------------
    @staticmethod
    def read_result(folder, n_spheres: int, steps: int, record_every: int) -> dict:
        """Read ``folder/result.npz``; raise :class:`OutputError` if it is missing, unreadable or short."""
        path = Path(folder) / RESULT
        if not path.is_file():
            raise OutputError(f"YADE wrote no {RESULT} in {folder} (see {LOG} there)")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:  # noqa: BLE001 - any unreadable file is an OutputError
            raise OutputError(f"{path} is unreadable ({exc}); see {LOG} beside it") from None
        n_rec = (steps // record_every + 1) if record_every > 0 else 2
        expect_steps = np.arange(n_rec) * record_every if record_every > 0 else np.array([0, steps])
        for key, shape in (("x", (n_rec, n_spheres, 2)), ("v", (n_rec, n_spheres, 2)), ("w", (n_rec, n_spheres)),
                           ("steps", (n_rec,))):
            if key not in data or data[key].shape != shape:
                got = data[key].shape if key in data else "missing"
                raise OutputError(f"{path}: `{key}` has shape {got}, expected {shape} (truncated run?)")
        if not np.array_equal(data["steps"], expect_steps):
            raise OutputError(f"{path}: recorded steps {data['steps'][:3].tolist()}... differ from the expected "
                              f"{expect_steps[:3].tolist()}... (truncated run?)")
        return data

    @staticmethod
    def _read(folder, scene: Scene, *, dt: float, steps: int, record_every: int, integrator: str,
              version: str = "") -> RunResult:
        """The finished run in ``folder`` as a :class:`RunResult` (:meth:`read_result`;
        :class:`InstabilityError` for a non-finite state)."""
        data = Yade.read_result(folder, scene.n_spheres, int(steps), int(record_every))
        x, v, w = data["x"], data["v"], data["w"]
        finite = np.isfinite(x).all(axis=(1, 2)) & np.isfinite(v).all(axis=(1, 2)) & np.isfinite(w).all(axis=1)
        if not finite.all():
            limit = scene.stable_dt()
            stable = 0.9 * limit if dt > limit else 0.5 * dt
            check_finite_records("YADE", dt, stable, data["steps"], x, v, w)
        counters = {"contacts_enabled": bool(scene.needs_contacts),
                    "gravity_enabled": scene.gravity is not None and bool(np.any(np.asarray(scene.gravity) != 0)),
                    "rigid_bodies": len(scene.rigid_fibers), "bonds": int(scene.bonds.n),
                    "clump_mass": data["clump_mass"].tolist(), "clump_inertia_z": data["clump_inertia"].tolist()}
        if scene.needs_contacts:
            counters["contact_tensile"] = "cutoff"
        rec_steps = data["steps"].astype(np.int64)
        return RunResult(
            engine=NAME, engine_version=f"YADE {data['yade_version'].item()}", integrator=integrator,
            dt=float(dt), steps=int(steps), t=rec_steps * float(dt), x=x, v=v, w=w,
            loop_s=float(data["loop_s"]), counters=counters,
        )

    name = NAME
    install = INSTALL
    capabilities = CAPABILITIES
    default_integrator = default_integrator
    default_tensile = default_tensile
    style = {"color": "C2", "marker": "v", "label": "YADE"}
    stdout_file = LOG
    stderr_file = None
    #: rough cost, s per step and s per sphere and step (the recording PyRunner is Python)
    cost = (1e-4, 2e-5)

    def _missing(self, scene, integrator=None):
        """The contract's checks, then the beam formulation's: YADE's cohesive interactions take
        the run's start as their reference (shear displacement and relative rotation 0), so the
        spheres' orientations must be 0 and each beam bond at its rest direction."""
        miss = super()._missing(scene, integrator)
        if miss is not None:
            return miss
        return beam_start_miss(scene, BEAM_START_TOL, "YADE's cohesive bonds")

    def available(self) -> bool:
        """Whether :data:`PYTHON` exists and YADE's module folder :data:`YADE_PY` holds ``yade``."""
        return os.access(PYTHON, os.X_OK) and os.path.isfile(os.path.join(YADE_PY, "yade", "__init__.py"))

    def version(self) -> str:
        """``"YADE 2023.02a"`` (asks the system Python once per process, under the probe time limit)."""
        if not self.available():
            raise Yade._not_found()
        return Yade._probe_version(PYTHON, YADE_PY)

    def not_found(self) -> EngineNotFoundError:
        return Yade._not_found()

    def child_env(self, **options) -> dict:
        env = dict(os.environ)
        env["OMP_NUM_THREADS"] = "1"
        for var in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"):  # the venv's settings are not the system Python's
            env.pop(var, None)
        return env

    def write_inputs(self, scene, folder, dt, steps, record_every, checked: bool = False, **options) -> dict:
        paths = Yade._write_inputs(scene, folder, dt, steps, record_every, checked)
        for p in (paths["log"], paths["result"]):
            Path(p).unlink(missing_ok=True)
        return paths

    def command(self, folder, **options) -> list:
        return [PYTHON, SCRIPT]

    def error_line(self, folder, stdout, stderr):
        return None  # a failed script is known by its exit status; the log's last lines are quoted

    def failure_quote(self, returncode, stdout, stderr) -> str:
        how = f"exit status {returncode}" if returncode > 0 else f"killed by signal {-returncode}"
        return f"{how}: {Yade._last_lines(stdout)}"

    def read(self, folder, scene, *, dt, steps, record_every, integrator, version, **options) -> RunResult:
        return Yade._read(folder, scene, dt=dt, steps=steps, record_every=record_every, integrator=integrator)


ENGINE = Yade()

#: the module-level names other modules call: the engine's methods
run = ENGINE.run
build_script = Yade.build_script
read_result = Yade.read_result
available = ENGINE.available
bond_rows = Yade.bond_rows


_TEMPLATE = '''\
#!/usr/bin/python3
"""A YADE script generated by fiberdem {version} (fiberdem.engines.yade) from an engine-neutral scene.

Scene: {summary}.

Run it by hand from its folder (YADE as a module of the system Python; never the `yade` launcher,
which opens network servers):

    OMP_NUM_THREADS=1 {python} script.py

It writes {result} beside itself: steps (n_rec,), x (n_rec, n, 2) m, v (n_rec, n, 2) m/s,
w (n_rec, n) rad/s for every sphere in scene order, loop_s (s, time around O.run), yade_version,
clump_mass (kg) and clump_inertia (kg m^2, about z) of each clump. SI units, the plane is z = 0.
"""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))  # before `from yade import *`, which rebinds __file__
sys.path.insert(0, {yade_py!r})
from yade import *  # noqa: E402,F401,F403  (O and the engine and functor classes)
import math  # noqa: E402
import time  # noqa: E402  (imported after the star import, which must not shadow them)
import numpy as np  # noqa: E402
import yade.config  # noqa: E402
from yade import utils  # noqa: E402
from yade.minieigenHP import Matrix3, Quaternion, Vector3  # noqa: E402

# -- run ----------------------------------------------------------------------------------------------
DT = {dt}  # s
STEPS = {steps}
RECORD_EVERY = {record_every}  # 0: only the initial and the final state

# -- scene ----------------------------------------------------------------------------------------------
# one row per sphere: x (m), y (m), vx (m/s), vy (m/s), wz (rad/s), radius (m), mass (kg),
# inertia about its centre (kg m^2), fixed, pinned (fixed in place, free to turn)
SPHERES = [{spheres}
]
# rigid fibers -> clumps: member sphere indices, CM velocity (m/s), angular velocity (rad/s),
# the scene's mass (kg) and inertia about z (kg m^2) that the clump must reproduce, member kind
RIGID_FIBERS = [{fibers}
]
# bonds (cohesive interactions): i, j, normal stiffness kn (N/m), rest length l0 (m), shear stiffness ks
# (N/m) on the contact point's relative displacement, bending stiffness kr (N m/rad) on the relative rotation
BONDS = [{bonds}
]
MOMENTS = {moments!r}  # whether the bonds carry shear forces and moments (the beam formulation)
# walls: axis (0: x, 1: y), position along the axis (m), sense (+1/-1: the side the spheres are on)
WALLS = [{walls}
]
# the rotating drum: centre (m), angular velocity omega (rad/s) and its standing facets, one triangle
# (3 vertices x, y, z in m) per face of the polygon; or None
DRUM = {drum}
GRAVITY = {gravity}  # (gx, gy) m/s^2, or None
# contact law of a contact: normal stiffness kn (N/m), normal dashpot cn (N s/m), tangential stiffness
# ks (N/m, no tangential dashpot) and Coulomb coefficient mu (0, 0: frictionless)
CONTACT = {contact}
CLUMP_RTOL = {clump_rtol!r}
# point loads: sphere, force (N) x, y: constant forces of fixed direction (permanent forces)
LOADS = [{loads}
]
DRAG = {drag}  # 1/s: a force -DRAG m v and a torque -DRAG I w on every moving sphere (0: none)

# -- materials --------------------------------------------------------------------------------------------
MATERIALS = {{}}


def material(density=1000.0, cohesive=False):
    """The scene's material at a density (kg/m^3). Free spheres get their mass written directly;
    clump members need the density that gives their mass, since YADE computes a clump's mass,
    centre and inertia from its members' volumes and densities. ``cohesive``: the bonds' material
    (with contacts too, a sphere of a bond is made of it until its bonds are made, see below)."""
    cohesive = cohesive or CONTACT is None
    if (density, cohesive) not in MATERIALS:
        if not cohesive:
            # ViscElMat combines two materials in series, 1/(1/a + 1/b): each carries twice the contact value
            # friction: tan(frictionAngle) = mu (the smaller angle of the two materials: the same)
            mat = ViscElMat(kn=2 * CONTACT["kn"], cn=2 * CONTACT["cn"], ks=2 * CONTACT["ks"], cs=0.0,
                            frictionAngle=math.atan(CONTACT["mu"]), density=density)
        else:
            # bonds: cohesive, unbreakable, moments only for beams; kn, ks, kr and unp are set per bond below
            mat = CohFrictMat(isCohesive=True, momentRotationLaw=MOMENTS, normalCohesion=1e100,
                              shearCohesion=1e100, frictionAngle=0.0, poisson=0.0, density=density)
        MATERIALS[density, cohesive] = O.materials.append(mat)
    return MATERIALS[density, cohesive]


SPHERE_MASK, WALL_MASK = 2, 3  # with avoidSelfInteractionMask = 2: spheres touch walls only


BONDED = {{i for bond in BONDS for i in bond[:2]}}  # spheres of a bond


def sphere_body(row, member=False, bonded=False):
    x, y, vx, vy, wz, radius, mass, inertia, fixed, pinned = row
    density = mass / (4.0 / 3.0 * math.pi * radius**3) if member else 1000.0
    b = utils.sphere((x, y, 0.0), radius, material=material(density, cohesive=bonded))
    b.state.mass = mass
    b.state.inertia = Vector3(inertia, inertia, inertia)
    b.state.vel = Vector3(vx, vy, 0.0)  # leapfrog: read as v(-dt/2), i.e. the symplectic Euler v_0
    b.state.angVel = Vector3(0.0, 0.0, wz)
    # the plane z = 0, rotation about z only; fixed: nothing moves; pinned: it only turns
    b.state.blockedDOFs = ("xyzXY" if pinned else "xyzXYZ") if fixed else "zXY"
    if CONTACT is not None and not CONTACT["sphere_sphere"]:
        b.mask = SPHERE_MASK
    return b


# -- bodies, in scene order (sphere i -> body IDS[i]) ------------------------------------------------------
IDS = [None] * len(SPHERES)
CLUMPS = []
fiber_of = {{m: k for k, f in enumerate(RIGID_FIBERS) for m in f[0]}}
for i, row in enumerate(SPHERES):
    if IDS[i] is not None:
        continue
    if i not in fiber_of:
        IDS[i] = O.bodies.append(sphere_body(row, bonded=i in BONDED))
        continue
    members, vel, wz, mass, inertia_z, kind = RIGID_FIBERS[fiber_of[i]]
    cid, mids = O.bodies.appendClumped([sphere_body(SPHERES[m], member=True, bonded=m in BONDED) for m in members])
    for m, mid in zip(members, mids):
        IDS[m] = mid
    c = O.bodies[cid].state
    R = c.ori.toRotationMatrix()  # YADE turned the clump to its principal axes; z is one of them
    axis_z = max(range(3), key=lambda a: abs(R[2, a]))  # the local axis along the global z
    if kind == "disk":
        # members of inertia 1/2 m r^2: YADE's sum uses 2/5 m r^2, so set the one moment that acts
        # in the plane (about z) to the scene's value
        inertia = c.inertia
        inertia[axis_z] = inertia_z
        c.inertia = inertia
    inertia_global = R * Matrix3(c.inertia[0], 0, 0, 0, c.inertia[1], 0, 0, 0, c.inertia[2]) * R.transpose()
    centre = sum((SPHERES[m][6] * Vector3(SPHERES[m][0], SPHERES[m][1], 0.0) for m in members), Vector3.Zero) / mass
    if (abs(c.mass - mass) > CLUMP_RTOL * mass or abs(inertia_global[2, 2] - inertia_z) > CLUMP_RTOL * inertia_z
            or (c.pos - centre).norm() > CLUMP_RTOL * sum(SPHERES[m][5] for m in members)):
        raise RuntimeError(f"clump {{cid}}: YADE's mass {{c.mass!r}} kg, inertia {{inertia_global[2, 2]!r}} kg m^2 "
                           f"and centre {{c.pos}} differ from the scene's {{mass!r}}, {{inertia_z!r}}, {{centre}}")
    c.vel = Vector3(vel[0], vel[1], 0.0)
    c.angVel = Vector3(0.0, 0.0, wz)
    c.angMom = inertia_global * c.angVel  # YADE integrates the angular momentum of aspherical bodies
    c.blockedDOFs = "zXY"
    CLUMPS.append((cid, inertia_global[2, 2]))
for axis, position, sense in WALLS:
    w = utils.wall(position, axis, sense=sense, material=material())
    w.mask = WALL_MASK
    O.bodies.append(w)
# the drum: standing facets carrying the turning drum's rigid-body velocity omega z x (p - c), put back
# in place after every step (NewtonIntegrator moves every body that has a velocity)
DRUM_FACETS = []
if DRUM is not None:
    cx, cy = DRUM["center"]
    omega = DRUM["omega"]
    for tri in DRUM["facets"]:
        f = utils.facet([Vector3(*p) for p in tri], material=material(), fixed=True)
        f.mask = WALL_MASK
        fid = O.bodies.append(f)
        st = O.bodies[fid].state
        st.vel = Vector3(-omega * (st.pos[1] - cy), omega * (st.pos[0] - cx), 0.0)
        st.angVel = Vector3(0.0, 0.0, omega)
        DRUM_FACETS.append((st, Vector3(st.pos), Quaternion(st.ori)))


def restore_drum():
    """Put every drum facet back at its position and orientation (the drum stands; its surface moves)."""
    for st, pos, ori in DRUM_FACETS:
        st.pos = pos
        st.ori = ori


# -- engines ----------------------------------------------------------------------------------------------
N = len(SPHERES)
N_REC = STEPS // RECORD_EVERY + 1 if RECORD_EVERY > 0 else 2
X = np.full((N_REC, N, 2), np.nan)
V = np.full((N_REC, N, 2), np.nan)
W = np.full((N_REC, N), np.nan)
REC_STEPS = np.full(N_REC, -1, dtype=np.int64)
STATES = [O.bodies[i].state for i in IDS]
n_recorded = 0


def record():
    """Store the state after O.iter steps (a PyRunner first in O.engines runs before the step)."""
    global n_recorded
    k = n_recorded
    X[k] = [(s.pos[0], s.pos[1]) for s in STATES]
    V[k] = [(s.vel[0], s.vel[1]) for s in STATES]
    W[k] = [s.angVel[2] for s in STATES]
    REC_STEPS[k] = O.iter
    n_recorded += 1


engines = [PyRunner(command="record()", iterPeriod=RECORD_EVERY)] if RECORD_EVERY > 0 else []
engines.append(ForceResetter())
if CONTACT is not None and BONDS:
    # bonds and contacts: every sphere-sphere geometry is ScGeom6D (the cohesive law needs it; the
    # viscoelastic law reads its ScGeom part, the same as Ig2_Sphere_Sphere_ScGeom's). A bond is the
    # one interaction of its pair, made below with the cohesive materials (CohFrictPhys) and kept by
    # the cohesive law, so the collider never makes a contact of a bonded pair; every other pair,
    # spheres of one fiber too, gets a ViscElPhys contact (the materials are ViscElMat by then)
    engines.append(InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb(), Bo1_Facet_Aabb()],
                                         avoidSelfInteractionMask=0 if CONTACT["sphere_sphere"] else SPHERE_MASK))
    engines.append(InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Wall_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                                   [Ip2_ViscElMat_ViscElMat_ViscElPhys(),
                                    Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True)],
                                   [Law2_ScGeom_ViscElPhys_Basic(), Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]))
elif CONTACT is not None:
    engines.append(InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb(), Bo1_Facet_Aabb()],
                                         avoidSelfInteractionMask=0 if CONTACT["sphere_sphere"] else SPHERE_MASK))
    engines.append(InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                                   [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                                   [Law2_ScGeom_ViscElPhys_Basic()]))
elif BONDS:
    engines.append(InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()],
                                   [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True)],
                                   [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]))
if DRAG:
    engines.append(PyRunner(command="drag()", iterPeriod=1, initRun=True))  # after the forces, before the step; every step
newton = NewtonIntegrator(damping=0.0)  # no numerical damping
if GRAVITY is not None:
    newton.gravity = Vector3(GRAVITY[0], GRAVITY[1], 0.0)
engines.append(newton)
if DRUM_FACETS:
    engines.append(PyRunner(command="restore_drum()", iterPeriod=1, initRun=True))  # after the step; the first too
O.engines = engines
O.dt = DT
for i, fx, fy in LOADS:
    O.forces.setPermF(IDS[i], Vector3(fx, fy, 0.0))
# drag on the spheres that move or turn: (body id, state, gamma m, gamma I)
DRAGGED = [(IDS[i], O.bodies[IDS[i]].state, DRAG * row[6], DRAG * row[7]) for i, row in enumerate(SPHERES)
           if DRAG and (not row[8] or row[9])]


def drag():
    """The drag of the stored velocities (the symplectic Euler v_n), added to this step's forces."""
    for b, s, gm, gi in DRAGGED:
        O.forces.addF(b, Vector3(-gm * s.vel[0], -gm * s.vel[1], 0.0))
        O.forces.addT(b, Vector3(0.0, 0.0, -gi * s.angVel[2]))


# bonds: force kn (delta - unp) with delta = r_i + r_j - l, i.e. a spring of rest length l0 = r_i + r_j - unp
for i, j, k, rest, ks, kr in BONDS:
    inter = utils.createInteraction(IDS[i], IDS[j])
    inter.phys.kn = k
    inter.phys.ks = ks  # shear force ks u_s, u_s the relative displacement of the contact point
    inter.phys.kr = kr  # bending moment kr theta, theta the relative rotation (ScGeom6D.bending)
    inter.phys.ktw = 0.0  # no twist in the plane
    if ks:
        # the shear force is incremental (shearForce -= ks dt v_t, v_t the contact point's tangential
        # velocity): the first step adds dt v_t of the stored velocity v(-dt/2) although the spheres
        # are still where the bond was made. Start the shear force at +ks dt v_t, so that it is 0
        # there, and mark the bond as older than this step (a fresh one has its shear force zeroed)
        geom = inter.geom
        v_rel = geom.incidentVel(inter, True)
        inter.phys.shearForce = ks * DT * (v_rel - geom.normal.dot(v_rel) * geom.normal)
        inter.iterMadeReal = -1
    inter.phys.unp = SPHERES[i][5] + SPHERES[j][5] - rest
if CONTACT is not None:
    # the bonds are made: a sphere of a bond takes the contact material, so that its contacts (with
    # every sphere it has no bond with, and with the walls) are ViscElPhys
    for i in BONDED:
        row = SPHERES[i]
        density = row[6] / (4.0 / 3.0 * math.pi * row[5]**3) if i in fiber_of else 1000.0
        O.bodies[IDS[i]].material = O.materials[material(density)]

# -- run --------------------------------------------------------------------------------------------------
record()
t0 = time.perf_counter()
O.run(STEPS, True)
loop_s = time.perf_counter() - t0
if RECORD_EVERY == 0 or STEPS % RECORD_EVERY == 0:
    record()
if n_recorded != N_REC:
    raise RuntimeError(f"recorded {{n_recorded}} states, expected {{N_REC}}")
tmp = os.path.join(HERE, "result.tmp.npz")
np.savez(tmp, steps=REC_STEPS, x=X, v=V, w=W, loop_s=np.float64(loop_s),
         yade_version=np.str_(yade.config.version),
         clump_mass=np.array([O.bodies[c].state.mass for c, _ in CLUMPS], float),
         clump_inertia=np.array([iz for _, iz in CLUMPS], float))
os.replace(tmp, os.path.join(HERE, {result!r}))
print(f"fiberdem: {{STEPS}} steps in {{loop_s:.3f}} s ({{1e6 * loop_s / max(STEPS, 1):.2f}} us/step), "
      f"{{N_REC}} records written to {result}")
'''
