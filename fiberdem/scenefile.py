"""Scene files: a scene of one's own and its run settings, as TOML or JSON (one schema), checked key by
key: the file format only (schema, check, expand into a :class:`~fiberdem.scene.Scene`, write);
``fiberdem simulate`` (:mod:`fiberdem.simulate`) runs one.

A scene file holds (SI units; docs/scene-files.md, "Scene file reference", lists every key, unit,
default and range, from :data:`SCHEMA`):

- ``spheres``, ``bonds``, ``rigid_fibers``, ``flexible_fibers``, ``angles``, ``beams``, ``walls``,
  ``point_loads``, ``gravity``, ``contact``: the scene itself, explicitly, in the shape of
  :meth:`fiberdem.scene.Scene.to_dict` (a file written by :func:`write` reads back to identical arrays);
- ``fibers``: generators for what users write: a straight flexible fiber of N spheres between two
  points (optionally plucked), a flexible fiber along an arc, a rigid fiber; with the axial rigidity
  EA and a prestress or a spring constant and rest length, a mass per sphere or per length, fixed
  ends, an initial velocity, a bending stiffness EI in the ``angle`` or the ``beam`` formulation
  (built as :meth:`fiberdem.scene.Scene.add_flexible_fiber` builds it; ``pinned``: fixed spheres of
  a beam fiber that still turn);
- the contact law from k_n or the allowed overlap (Eq. 7), the damping absolute or from a
  restitution with a damping mass (Eq. 6);
- ``run``: duration or steps, dt or dt_fraction, integrator, record interval.

Spheres are numbered in file order: the ``spheres`` entries first, then each row's spheres, then each
fiber's spheres, fiber by fiber (``bonds`` and ``rigid_fibers.members`` use these numbers). Bonds: the
``bonds`` entries first, then the fibers' bonds.

Every mistake raises :class:`SceneFileError` (a :class:`~fiberdem.errors.SceneError`, exit code 2)
whose one line names the file, the key path (``fibers[2].n_particles``), the value received and what
is allowed; an unknown key is refused with the closest valid key; spheres that touch or overlap at
the start (where contacts act) are reported; a missing file, an empty file and a syntax error each get
their own line. Nothing is run or written before the whole file has been accepted.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import physics
from .errors import ParameterError, SceneError, shown
from .generate import GenerateError, add_fibers
from .run import ALLOW_LARGE_ENV, MAX_MEMORY_ENV, _size, memory_budget
from .scene import (ANGLE, BEAM, BENDING_MODELS, BOND, CONTACT_LAW, DRUM, FLEXIBLE_FIBER, MEMBER_INERTIA, POINT_LOAD,
                    POSITIVE, REQUIRED, RIGID_FIBER, SCENE, SPHERE, WALL, Key, Scene, float_key, int_key, str_key,
                    vec2_key)

#: Suffixes of scene files and the formats they are read as.
FORMATS = {".toml": "TOML", ".json": "JSON"}

#: Suffixes of trajectory files ``fiberdem simulate --out`` writes.
TRAJECTORY_FORMATS = (".csv", ".npz", ".parquet")

#: Records a run keeps when the file gives no record interval (at most this many, plus the first).
DEFAULT_RECORDS = 1000

#: Spheres closer than this fraction of r_i + r_j beyond touching count as touching at the start:
#: engines differ on whether a contact at exactly zero overlap acts (docs/engines.md, LIGGGHTS and YADE).
TOUCH_RTOL = 1e-12

#: The largest magnitude of a number in a scene file (and the smallest of a positive one): beyond it
#: the model's arithmetic (k/m, m r^2, squared distances) overflows or underflows a double.
MAGNITUDE = 1e30

#: The largest integer of a scene file (2^53: every integer up to it is exact as a number).
INT_MAX = 2**53

#: Bytes the reading of a scene file takes per sphere before its arrays exist (the generated rows,
#: their origins and bonds as Python objects): the sphere count is checked against the memory budget
#: before any of them is built.
BUILD_BYTES_PER_SPHERE = 4096


class SceneFileError(SceneError):
    """A scene file is unreadable or holds a bad value: one line starting with the file's name.

    ``name`` is the key path (None for a problem with the whole file: missing, empty, syntax)."""

    def __init__(self, file, name, value=None, allowed: str = "", hint: str = "", *, text: str | None = None):
        self.file = shown(file)
        if text is not None:
            self.name, self.value, self.allowed = name, value, allowed
            Exception.__init__(self, f"{self.file}: {text}")
        else:
            super().__init__(name, value, allowed, hint)
            self.args = (f"{self.file}: {self.args[0]}",)


# -- the schema as data ---------------------------------------------------------------------------------
# The scene's own keys (spheres, bonds, walls, the drum, the contact law, ...) are declared once, in
# fiberdem.scene (SCENE and its sections); a file adds its run settings, its generators and the contact
# law's derived forms.
_f, _i, _v, _s = float_key, int_key, vec2_key, str_key
_POSITIVE = POSITIVE

RUN = (
    _f("duration", "s", None, "simulated time (steps = ceil(duration / dt)); give duration or steps", **_POSITIVE),
    _i("steps", None, "number of steps; give duration or steps", low=0),
    _f("dt", "s", None, "time step; refused beyond the scene's stability limit (`Scene.stable_dt`: docs/speed.md)",
       **_POSITIVE),
    _f("dt_fraction", "", 0.1, "time step as a fraction of the scene's smallest period (paper: 1/10), "
       "used when dt is unset", low=0.0, low_open=True, high=1 / math.pi,
       allowed="0 < dt_fraction <= 1/pi (the stability limit)"),
    _s("integrator", None, "unset: the engine's own (native, YADE: symplectic-euler; LIGGGHTS, "
       "LAMMPS: velocity-verlet); `fiberdem compare` then uses symplectic-euler wherever an engine has it",
       ("symplectic-euler", "velocity-verlet")),
    _i("record_every", None, f"record every this many steps (0: the first and the last state); unset: "
       f"at most {DEFAULT_RECORDS} records", low=0),
    _f("record_interval", "s", None, "record every this much simulated time (rounded to whole steps); "
       "instead of record_every", **_POSITIVE),
)

_LAW = {k.name: k for k in CONTACT_LAW}
CONTACT = (
    replace(_LAW["stiffness"], default=None, doc=_LAW["stiffness"].doc + "; give stiffness or allowed_overlap"),
    _f("allowed_overlap", "r_min", None, "allowed overlap as a fraction of the smallest radius: k_n from "
       "Eq. 7 with the smallest moving sphere's mass, impact_velocity and the restitution (1 if unset)",
       low=0.0, high=0.5, low_open=True),
    _f("impact_velocity", "m/s", None, "the largest normal speed of an impact (Eq. 7); required with "
       "allowed_overlap", **_POSITIVE),
    replace(_LAW["damping"], default=None, doc=_LAW["damping"].doc + "; unset: from restitution, else 0"),
    _f("restitution", "", None, "coefficient of restitution e: v_n from Eq. 6 with damping_mass; instead of "
       "damping", low=0.0, high=1.0, low_open=True),
    Key("damping_mass", "damping_mass", "kg", "particle", "mass in Eq. 6: 'particle' (the smallest moving "
        "sphere's mass, the paper's reading) or a mass in kg (for a rigid fiber's exact restitution its "
        "effective mass 1/(1/M + h^2/I))", allowed_words="'particle' or a mass > 0 (kg)"),
) + tuple(k for k in CONTACT_LAW if k.name not in ("stiffness", "damping"))

ROW = (
    _v("start", "m", REQUIRED, "first sphere's centre"),
    _v("end", "m", REQUIRED, "last sphere's centre"),
    Key("n_particles", "int", "", REQUIRED, "number of spheres, equally spaced", low=2),
    _f("radius", "m", REQUIRED, "radius of each sphere", **_POSITIVE),
    _f("mass", "kg", REQUIRED, "mass of each sphere", **_POSITIVE),
    Key("fixed", "bool", "", False, "whether the spheres are fixed (a row of fixed spheres is a bumpy "
        "surface of finite length, e.g. a step)"),
    _v("velocity", "m/s", [0.0, 0.0], "initial velocity of every sphere (moving rows)"),
)

_FIBER_KIND = _s("kind", REQUIRED, "'flexible' (spheres joined by springs, CFF) or 'rigid' (one rigid "
                 "body, RF)", ("flexible", "rigid"))
_N = _i("n_particles", REQUIRED, "number of spheres", low=2)
_VEL = _v("velocity", "m/s", [0.0, 0.0], "initial velocity of every sphere")

FLEXIBLE = (
    _FIBER_KIND,
    _s("shape", "line", "'line' (start to end) or 'arc' (centre, arc_radius, start and end angles)",
       ("line", "arc")),
    _v("start", "m", REQUIRED, "first sphere's centre (shape line)"),
    _v("end", "m", REQUIRED, "last sphere's centre (shape line)"),
    _v("center", "m", REQUIRED, "centre of the arc (shape arc)"),
    _f("arc_radius", "m", REQUIRED, "radius of the arc through the centres (shape arc)", **_POSITIVE),
    _f("start_angle_deg", "deg", REQUIRED, "angle of the first sphere from +x, counter-clockwise (shape arc)"),
    _f("end_angle_deg", "deg", REQUIRED, "angle of the last sphere (shape arc; within 360 deg of the start, either way)"),
    _N,
    _f("radius", "m", "spacing / 2", "sphere radius (default: neighbours touch)", **_POSITIVE),
    _f("particle_mass", "kg", None, "mass of each sphere; give particle_mass or linear_density", **_POSITIVE),
    _f("linear_density", "kg/m", None, "mass per length: each sphere rho x spacing", **_POSITIVE),
    _f("axial_rigidity", "N", None, "EA: k = (EA + T)/a, l0 = a EA/(EA + T) at the spacing a (Eq. 18 "
       "corrected); give axial_rigidity or stiffness", **_POSITIVE),
    _f("prestress", "N", 0.0, "tension T at the spacing (with axial_rigidity)", low=0.0),
    _f("stiffness", "N/m", None, "spring constant of every bond; instead of axial_rigidity", **_POSITIVE),
    _f("rest_length", "m", "spacing", "rest length of every bond (with stiffness)", **_POSITIVE),
    _f("damping", "N s/m", 0.0, "dashpot of every bond", low=0.0),
    _f("bending_stiffness", "N m^2", 0.0, "EI: bending springs in the formulation bending_model (0: completely "
       "flexible)", low=0.0),
    _s("bending_model", "angle", "'angle': a spring k_b = EI / a on each pair of consecutive bonds, at rest "
       "when straight; 'beam': each bond also carries a moment from the relative rotation of its two spheres "
       "(k_r = EI / a, k_s = 12 EI / a^3; the spheres turn), at rest in the generated shape", BENDING_MODELS),
    Key("fixed", "fixed", "", "none", "fixed spheres: 'none', 'start', 'end', 'both' or a list of sphere "
        "numbers within the fiber (0 .. n_particles - 1); in the beam formulation a fixed sphere that is not "
        "pinned is a clamp (it does not turn)",
        allowed_words="'none', 'start', 'end', 'both' or a list of indices 0 .. n_particles - 1"),
    Key("pinned", "fixed", "", "none", "fixed spheres that still turn (a pinned end), as fixed: a subset of the "
        "fixed spheres; only with bending_model = 'beam'",
        allowed_words="'none', 'start', 'end', 'both' or a list of indices 0 .. n_particles - 1, within fixed"),
    _f("pluck_position", "", None, "shape line: where a triangular pluck peaks, as a fraction of the "
       "length (the bonds are those of the straight fiber)", low=0.0, high=1.0, low_open=True, high_open=True),
    _f("pluck_amplitude", "m", None, "shape line: the pluck's displacement at its peak, to the left of "
       "start -> end; required with pluck_position"),
    _VEL,
)

RIGID = (
    _FIBER_KIND,
    _v("center", "m", REQUIRED, "centre of the fiber (of mass, for equal spheres)"),
    _f("angle_deg", "deg", 0.0, "axis angle from +y towards +x (sphere 0 is the lower end, on the -x side "
       "for angles > 0)"),
    Key("n_particles", "int", "", REQUIRED, "number of touching spheres", low=1),
    _f("diameter", "m", REQUIRED, "sphere diameter d (the spacing)", **_POSITIVE),
    _f("particle_mass", "kg", REQUIRED, "mass of each sphere", **_POSITIVE),
    _VEL,
    _f("angular_velocity", "rad/s", 0.0, "angular velocity about +z"),
    _s("member", "sphere", "member inertia: 'sphere' (2/5 m r^2, the paper's) or 'disk' (1/2 m r^2)",
       MEMBER_INERTIA),
)

GENERATE = (
    _FIBER_KIND,
    _i("n_fibers", REQUIRED, "number of fibers K", low=1),
    _i("n_particles", REQUIRED, "spheres per fiber M (>= 2 flexible); with n_particles_max the smallest", low=1),
    _i("n_particles_max", None, "unset: every fiber has n_particles; else each fiber's count drawn uniformly "
       "from n_particles .. n_particles_max", low=1),
    _f("diameter", "m", REQUIRED, "sphere diameter d", **_POSITIVE),
    _f("spacing", "m", "diameter", "centre distance a of neighbours: d (touching) or less (overlapping); a rigid "
       "fiber's spheres touch", **_POSITIVE),
    _f("angle_deg", "deg", None, "axis angle from +y towards +x; unset: drawn uniformly in [0, 180)"),
    _i("seed", 0, "seed of the draws (numpy.random.default_rng): the same seed gives the same scene", low=0),
    _v("box_min", "m", None, "lower-left corner of the region; unset (with box_max): the inside of the drum"),
    _v("box_max", "m", None, "upper-right corner of the region"),
    _f("clearance", "m", 0.0, "the smallest gap between different fibers' spheres and to walls, the box and the "
       "drum", low=0.0),
    _i("max_attempts", 1000, "draws a fiber may take (random sequential placement) before the file is refused",
       low=1),
    _f("particle_mass", "kg", None, "mass of each sphere; give particle_mass or linear_density", **_POSITIVE),
    _f("linear_density", "kg/m", None, "mass per length: each sphere rho x spacing", **_POSITIVE),
    _f("axial_rigidity", "N", None, "flexible: EA, k = EA / a and l0 = a; give axial_rigidity or stiffness",
       **_POSITIVE),
    _f("stiffness", "N/m", None, "flexible: spring constant of every bond; instead of axial_rigidity", **_POSITIVE),
    _f("rest_length", "m", "spacing", "flexible: rest length of every bond (with stiffness)", **_POSITIVE),
    _f("damping", "N s/m", 0.0, "flexible: dashpot of every bond", low=0.0),
    _f("bending_stiffness", "N m^2", 0.0, "flexible: EI in the formulation bending_model (0: completely flexible)",
       low=0.0),
    _s("bending_model", "angle", "flexible: 'angle' (k_b = EI / a, at rest straight) or 'beam' (k_r = EI / a, "
       "k_s = 12 EI / a^3)", BENDING_MODELS),
    _s("member", "sphere", "rigid: member inertia 'sphere' (2/5 m r^2) or 'disk' (1/2 m r^2)", MEMBER_INERTIA),
    _VEL,
)
_GENERATE_FLEXIBLE_ONLY = ("axial_rigidity", "stiffness", "rest_length", "damping", "bending_stiffness",
                           "bending_model")
_GENERATE_RIGID_ONLY = ("member",)

_ROWS = Key("rows", "tables", "", [], "rows of single spheres, equally spaced between two points")
_FIBERS = Key("fibers", "tables", "", [], "fiber generators (flexible: line or arc; rigid)")
_GENERATE = Key("generate", "tables", "", [], "many fibers placed without overlap from a seed, in a box or the drum "
                "(docs/many-fibers.md); their spheres are numbered after every other sphere")

#: The top level: the file's own keys, then the scene's (:data:`fiberdem.scene.SCENE`, the contact law in its
#: file form :data:`CONTACT`), the generators after the spheres they follow in the numbering.
TOP = (
    Key("title", "str", "", None, "a name for the scene"),
    Key("description", "str", "", None, "what the scene is"),
    Key("run", "table", "", REQUIRED, "run settings"),
) + tuple(k for key in SCENE for k in ((replace(key, fields=CONTACT),) if key.name == "contact" else
                                       (key, _ROWS, _FIBERS) if key.name == "spheres" else (key,))) + (_GENERATE,)

#: Every table of the schema: (heading, key path prefix, keys).
SCHEMA = (
    ("top level", "", TOP),
    ("[run]", "run.", RUN),
    ("[contact]", "contact.", CONTACT),
    ("[[spheres]]", "spheres[k].", SPHERE),
    ("[[rows]]", "rows[k].", ROW),
    ("[[fibers]] kind = 'flexible'", "fibers[k].", FLEXIBLE),
    ("[[fibers]] kind = 'rigid'", "fibers[k].", RIGID),
    ("[[bonds]]", "bonds[k].", BOND),
    ("[[walls]]", "walls[k].", WALL),
    ("[drum]", "drum.", DRUM),
    ("[[rigid_fibers]]", "rigid_fibers[k].", RIGID_FIBER),
    ("[[flexible_fibers]]", "flexible_fibers[k].", FLEXIBLE_FIBER),
    ("[[angles]]", "angles[k].", ANGLE),
    ("[[beams]]", "beams[k].", BEAM),
    ("[[point_loads]]", "point_loads[k].", POINT_LOAD),
    ("[[generate]]", "generate[k].", GENERATE),
)

_LINE_ONLY = ("start", "end", "pluck_position", "pluck_amplitude")
_ARC_ONLY = ("center", "arc_radius", "start_angle_deg", "end_angle_deg")


def schema_table() -> str:
    """The schema as Markdown tables (the reference of docs/scene-files.md is this text)."""
    out = []
    for heading, _prefix, keys in SCHEMA:
        out.append(f"`{heading}`\n")
        out.append("| key | unit | default | allowed | meaning |")
        out.append("|---|---|---|---|---|")
        for k in keys:
            if k.default == REQUIRED:
                default = "required"
            elif k.default is None:
                default = "unset"
            elif isinstance(k.default, bool):
                default = str(k.default).lower()
            elif isinstance(k.default, str) and k.kind in ("str", "fixed", "damping_mass"):
                default = f"'{k.default}'"
            elif isinstance(k.default, list) and not k.default:
                default = "none"
            else:
                default = str(k.default)
            out.append(f"| `{k.name}` | {k.unit} | {default} | {k.allowed()} | {k.doc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


# -- reading ----------------------------------------------------------------------------------------------
def read(path) -> dict:
    """The raw content of a scene file (a dict), or :class:`SceneFileError` for a missing, empty,
    unreadable or malformed file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise SceneFileError(path, None, text=f"not a scene file: expected a .toml or .json file "
                             f"(got the suffix {path.suffix or 'none'!r})")
    if not path.exists():
        raise SceneFileError(path, None, text="no such file: give the path of a scene file (examples/*.toml "
                             "are some)")
    if not path.is_file():
        raise SceneFileError(path, None, text="not a file (a folder?): give the path of a scene file")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneFileError(path, None, text=f"not UTF-8 text (byte {exc.start}): a scene file is "
                             f"{FORMATS[suffix]} text") from None
    except OSError as exc:
        raise SceneFileError(path, None, text=f"cannot be read: {exc.strerror}") from None
    if not text.strip():
        raise SceneFileError(path, None, text="the file is empty: expected a scene (a [run] table and at "
                             "least one sphere or fiber; see examples/)")
    if suffix == ".toml":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneFileError(path, None, text=f"TOML syntax error: {exc}") from None
        except RecursionError:
            raise SceneFileError(path, None, text=_TOO_DEEP) from None
        except ValueError:  # an integer beyond Python's digit limit
            raise SceneFileError(path, None, text=_TOO_LONG) from None
    else:
        try:
            data = json.loads(text, object_pairs_hook=_no_duplicates)
        except json.JSONDecodeError as exc:
            raise SceneFileError(path, None, text=f"JSON syntax error: {exc.msg} (at line {exc.lineno}, "
                                 f"column {exc.colno})") from None
        except _DuplicateKey as exc:
            raise SceneFileError(path, exc.key, exc.value, "each key once in a JSON object (the file gives it "
                                 "twice; TOML refuses that too)") from None
        except RecursionError:
            raise SceneFileError(path, None, text=_TOO_DEEP) from None
        except ValueError:  # an integer beyond Python's digit limit
            raise SceneFileError(path, None, text=_TOO_LONG) from None
        if not isinstance(data, dict):
            raise SceneFileError(path, "(top level)", type(data).__name__, "a JSON object (a table of keys)")
    if not data:
        raise SceneFileError(path, None, text="the file holds no keys: expected a scene (a [run] table and at "
                             "least one sphere or fiber; see examples/)")
    return data


_TOO_DEEP = "nested too deeply to read (tables or lists inside each other beyond Python's limit): a scene " \
    "file is a few levels deep"


_TOO_LONG = ("unreadable number: an integer of more than 4300 digits (no key takes an integer beyond "
             f"{INT_MAX:.4g})")


class _DuplicateKey(ValueError):
    def __init__(self, key, value):
        self.key, self.value = key, value
        super().__init__(key)


def _no_duplicates(pairs):
    """``json.loads``' object hook: a dict, :class:`_DuplicateKey` for a key given twice."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKey(k, v)
        out[k] = v
    return out


def _parse_path(text: str):
    """``a.b[2].c`` -> ['a', 'b', 2, 'c'] (None if malformed)."""
    import re

    parts = []
    for piece in text.split("."):
        m = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)", piece.strip())
        if not m:
            return None
        parts.append(m.group(1))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return parts


#: a number as ``--set`` takes it: decimal digits, an optional fraction and exponent (not TOML's
#: 0x10, 0o7, 0b1 or 1_000, which would silently be another number than the text reads)
_DECIMAL = r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(inf|nan)"


def _parse_value(text: str):
    """A ``--set`` value: a TOML value (number, true/false, string, array) or else the bare text.
    A number must be written in decimal (``_DECIMAL``); anything else that TOML reads as a number
    (``0x10``, ``1_0``) stays text, and is refused where a number is expected."""
    import re
    import tomllib

    try:
        value = tomllib.loads(f"v = {text}")
    except (tomllib.TOMLDecodeError, RecursionError, ValueError):
        return text
    if set(value) != {"v"}:  # more than the one value (TOML after a line break): the text as given
        return text
    value = value["v"]
    if isinstance(value, (int, float)) and not isinstance(value, bool) and not re.fullmatch(_DECIMAL, text.strip()):
        return text
    if isinstance(value, list) and re.search(r"(?<![\w.])[+-]?0[xob]|\d_\d", text):  # [0x1, 0] likewise
        return text
    return value


def apply_sets(data: dict, sets, file) -> dict:
    """``data`` with each ``KEY.PATH=VALUE`` of ``sets`` applied (a table on the way is created when
    missing; a list index must exist). The values are checked with the rest of the file."""
    for item in sets or ():
        if "=" not in item or any(ch in item for ch in "\n\r"):
            raise ParameterError("--set", item, "KEY.PATH=VALUE on one line, e.g. contact.friction=0.3")
        key, text = (s.strip() for s in item.split("=", 1))
        parts = _parse_path(key)
        if not parts:
            raise ParameterError("--set", item, "a key path such as run.dt, contact.friction or "
                                 "fibers[0].n_particles")
        node, where = data, ""
        for p, nxt in zip(parts[:-1], parts[1:]):
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    size = len(node) if isinstance(node, list) else 0
                    raise SceneFileError(file, f"{where}[{p}]", f"--set {item}",
                                         f"an existing entry: the file has {size} {where or 'entries'}")
                where = f"{where}[{p}]"
                node = node[p]
            else:
                if not isinstance(node, dict):
                    raise SceneFileError(file, where, f"--set {item}", "a table here")
                where = f"{where}.{p}" if where else p
                if p not in node:
                    node[p] = [] if isinstance(nxt, int) else {}
                node = node[p]
        last = parts[-1]
        if isinstance(last, int) or not isinstance(node, dict):
            raise SceneFileError(file, key, f"--set {item}", "a key of a table (KEY.PATH=VALUE)")
        node[last] = _parse_value(text)
    return data


# -- checking values --------------------------------------------------------------------------------------
def _short(v):
    """``v`` for a message: an integer beyond :data:`INT_MAX` as its length (its digits may be
    thousands), a list element by element."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > INT_MAX:
        return f"an integer of about {int(abs(v).bit_length() * 0.30103) + 1} digits"
    if isinstance(v, list):
        return [_short(c) for c in v]
    return v


class _Checker:
    """Checks the tables of one file against :data:`SCHEMA`, raising :class:`SceneFileError`."""

    def __init__(self, file):
        self.file = file

    def error(self, path, value, allowed, hint=""):
        return SceneFileError(self.file, path, value, allowed, hint)

    def table(self, path: str, value, keys, what: str, exclude=()) -> dict:
        """``value`` as a dict whose keys are all in ``keys`` (less ``exclude``); unknown keys are
        refused with the closest valid one."""
        if not isinstance(value, dict):
            raise self.error(path.rstrip(".") or "(top level)", value, f"a table ({what})")
        names = [k.name for k in keys if k.name not in exclude]
        for key in value:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1, cutoff=0.5)
                hint = f"perhaps you meant `{path}{close[0]}`?" if close else ""
                if not close and key in [k.name for k in keys]:
                    hint = f"`{key}` does not apply here"
                raise self.error(f"{path}{key}", value[key], f"a key of {what}: one of {', '.join(names)}", hint)
        return value

    def tables(self, path: str, value) -> list:
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(path, value, "a list of tables ([[...]] in TOML, a list of objects in JSON)")
        return value

    def get(self, table: dict, path: str, key: Key, given=True):
        """The checked value of ``key`` in ``table`` (its default when absent; None when unset)."""
        name = f"{path}{key.name}"
        if key.name not in table:
            if key.default == REQUIRED and given:
                raise self.error(name, "missing", key.allowed(), f"`{key.name}` is required ({key.doc})")
            if isinstance(key.default, str) and key.kind not in ("str", "fixed", "damping_mass"):
                return None  # a default in words ("2/5 m r^2"): the caller computes it
            return list(key.default) if isinstance(key.default, list) else key.default
        return self.value(name, table[key.name], key)

    def number(self, name, v, key: Key):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(name, v, key.allowed())
        if isinstance(v, int) and abs(v) > INT_MAX:  # before float(), which overflows on 400 digits
            raise self.error(name, _short(v), f"{key.allowed()}, at most {INT_MAX:.4g} in magnitude")
        x = float(v)
        if not math.isfinite(x):
            raise self.error(name, v, key.allowed())
        if key.low is not None and (x < key.low or (key.low_open and x == key.low)):
            raise self.error(name, v, key.allowed())
        if key.high is not None and (x > key.high or (key.high_open and x == key.high)):
            raise self.error(name, v, key.allowed())
        if abs(x) > MAGNITUDE or (key.low == 0 and key.low_open and x < 1 / MAGNITUDE):
            raise self.error(name, v, f"{key.allowed()}, between {1 / MAGNITUDE:g} and {MAGNITUDE:g} in magnitude "
                             "(beyond, the model's arithmetic overflows or underflows)")
        return x

    def value(self, name, v, key: Key):
        kind = key.kind
        if kind == "float":
            return self.number(name, v, key)
        if kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):  # 13.0 too: an integer is written as one
                raise self.error(name, v, key.allowed() + (" (written without a decimal point)"
                                                           if isinstance(v, float) else ""))
            self.number(name, v, key)
            return int(v)
        if kind == "bool":
            if not isinstance(v, bool):
                raise self.error(name, v, "true or false")
            return v
        if kind == "str":
            if not isinstance(v, str) or (key.choices and v not in key.choices):
                raise self.error(name, v, key.allowed())
            return v
        if kind == "vec2":
            def finite(c):
                if isinstance(c, bool) or not isinstance(c, (int, float)):
                    return False
                return abs(c) <= INT_MAX if isinstance(c, int) else math.isfinite(c)

            if not (isinstance(v, list) and len(v) == 2 and all(finite(c) for c in v)):
                unit = f" ({key.unit})" if key.unit else ""
                raise self.error(name, _short(v), f"a 2-vector [x, y] of finite numbers{unit}")
            if any(abs(float(c)) > MAGNITUDE for c in v):
                unit = f" ({key.unit})" if key.unit else ""
                raise self.error(name, v, f"a 2-vector [x, y] of numbers of magnitude at most {MAGNITUDE:g}{unit} "
                                 "(beyond, the model's arithmetic overflows)")
            return [float(v[0]), float(v[1])]
        if kind == "indices":
            if not (isinstance(v, list) and v and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0
                                                     for c in v)):
                raise self.error(name, v, "a non-empty list of indices >= 0")
            return [int(c) for c in v]
        if kind == "fixed":
            if isinstance(v, str) and v in ("none", "start", "end", "both"):
                return v
            if isinstance(v, list) and all(isinstance(c, int) and not isinstance(c, bool) for c in v):
                return [int(c) for c in v]
            raise self.error(name, v, key.allowed())
        if kind == "damping_mass":
            if v == "particle":
                return v
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
                return float(v)
            raise self.error(name, v, key.allowed())
        if kind == "table":
            if not isinstance(v, dict):
                raise self.error(name, v, "a table")
            return v
        if kind == "tables":
            return self.tables(name, v)
        raise AssertionError(kind)

    def one_of(self, table, path, a: str, b: str, required: bool, what: str):
        """Which of keys ``a``/``b`` the table gives (never both; one if ``required``)."""
        if a in table and b in table:
            raise self.error(f"{path}{b}", table[b], f"not together with `{path}{a}`: give one of them ({what})")
        if required and a not in table and b not in table:
            raise self.error(f"{path}{a}", "missing", f"`{path}{a}` or `{path}{b}` ({what})")
        return a if a in table else (b if b in table else None)


# -- the scene --------------------------------------------------------------------------------------------
@dataclass
class SceneFile:
    """A checked scene file: the scene, its run settings and where each sphere came from.

    Attributes
    ----------
    path : Path; data : dict, the file's content (after ``--set``)
    scene : Scene (validated)
    run : dict, the run settings as given (``duration``/``steps``, ``dt``/``dt_fraction``,
        ``integrator`` or None, ``record_every``/``record_interval``)
    origins : list of str, per sphere the key path it came from (``spheres[3]``, ``fibers[1] sphere 4``)
    """

    path: Path
    data: dict
    scene: Scene
    run: dict
    origins: list = field(default_factory=list)

    @property
    def title(self) -> str:
        return str(self.data.get("title") or self.path.stem)

    def plan(self, integrator: str | None = None) -> dict:
        """``{"dt", "steps", "record_every", "integrator"}``: dt resolved against the scene's
        stability limit, steps from the duration, the record interval in steps. ``integrator``: the
        one to use when the file leaves it unset."""
        run, scene = self.run, self.scene
        try:
            dt = scene.resolve_dt(dt=run.get("dt"), dt_fraction=run.get("dt_fraction"))
        except SceneError as exc:
            key = "run.dt" if run.get("dt") is not None else "run.dt_fraction"
            raise SceneFileError(self.path, key, exc.value, exc.allowed,
                                 str(exc).split("; ", 1)[1] if "; " in str(exc) else "") from None
        if run.get("steps") is not None:
            steps = int(run["steps"])
        else:
            if run["duration"] < dt * (1 - 1e-9):  # one step would run longer than asked: not rounded up
                raise SceneFileError(self.path, "run.duration", run["duration"], f"at least one step, "
                                     f"duration >= dt = {dt:.4g} s", "give a longer duration or a smaller dt")
            steps = max(1, int(math.ceil(run["duration"] / dt - 1e-9)))
        if run.get("record_every") is not None:
            every = int(run["record_every"])
            if every > steps:  # the last state would not be recorded, and the first be taken for it
                raise SceneFileError(self.path, "run.record_every", every, f"at most the run's steps ({steps}; "
                                     "0 records the first and the last state)")
        elif run.get("record_interval") is not None:
            every = max(1, int(round(run["record_interval"] / dt)))
            if every > max(steps, 1):
                raise SceneFileError(self.path, "run.record_interval", run["record_interval"], f"at most the "
                                     f"run's duration ({steps * dt:.4g} s)")
        else:
            every = max(1, int(math.ceil(steps / DEFAULT_RECORDS)))
        return {"dt": float(dt), "steps": steps, "record_every": every,
                "integrator": run.get("integrator") or integrator}

    def length_scale(self) -> float:
        """The scene's size (m): the diagonal of the box around every sphere at the start."""
        return length_scale(self.scene)


def length_scale(scene: Scene) -> float:
    """The diagonal (m) of the bounding box of every sphere (centre +- radius) at the start."""
    sp = scene.spheres
    lo = (sp.position - sp.radius[:, None]).min(0)
    hi = (sp.position + sp.radius[:, None]).max(0)
    return float(np.hypot(*(hi - lo)))


def _fiber_positions(c: _Checker, f: dict, p: str):
    """(positions (N, 2), the spacing a of its bonds) of a flexible fiber (a plucked line: its bonds
    are the straight line's)."""
    shape = c.get(f, p, FLEXIBLE[1])
    keys = {k.name: k for k in FLEXIBLE}
    n = c.get(f, p, keys["n_particles"])
    other = _ARC_ONLY if shape == "line" else _LINE_ONLY
    for name in other:
        if name in f:
            raise c.error(f"{p}{name}", f[name], f"a key of a flexible fiber of shape {shape!r} "
                          f"(not {name}: that is shape {'arc' if shape == 'line' else 'line'})")
    if shape == "line":
        start = np.array(c.get(f, p, keys["start"]))
        end = np.array(c.get(f, p, keys["end"]))
        length = float(np.hypot(*(end - start)))
        if length == 0:
            raise c.error(f"{p}end", end.tolist(), f"a point different from `{p}start`")
        s = np.arange(n) / (n - 1)
        straight = start[None, :] + s[:, None] * (end - start)[None, :]
        pos = straight
        if "pluck_position" in f or "pluck_amplitude" in f:
            if "pluck_position" not in f or "pluck_amplitude" not in f:
                missing = "pluck_amplitude" if "pluck_position" in f else "pluck_position"
                raise c.error(f"{p}{missing}", "missing", f"`{p}pluck_position` and `{p}pluck_amplitude` together")
            peak = c.get(f, p, keys["pluck_position"])
            amp = c.get(f, p, keys["pluck_amplitude"])
            e = (end - start) / length
            left = np.array([-e[1], e[0]])
            shape_s = np.where(s <= peak, s / peak, (1 - s) / (1 - peak))
            pos = straight + amp * shape_s[:, None] * left[None, :]
        return pos, length / (n - 1)
    center = np.array(c.get(f, p, keys["center"]))
    radius = c.get(f, p, keys["arc_radius"])
    a0 = c.get(f, p, keys["start_angle_deg"])
    a1 = c.get(f, p, keys["end_angle_deg"])
    if not (0 < abs(a1 - a0) < 360):
        raise c.error(f"{p}end_angle_deg", a1,
                      f"0 < |end_angle_deg - start_angle_deg| < 360 (start_angle_deg = {a0:g})")
    th = np.radians(a0 + (a1 - a0) * np.arange(n) / (n - 1))
    pos = center[None, :] + radius * np.stack([np.cos(th), np.sin(th)], 1)
    return pos, float(2 * radius * math.sin(abs(math.radians(a1 - a0)) / (n - 1) / 2))


def _spheres_of(c: _Checker, f: dict, p: str, key: Key, n: int) -> np.ndarray:
    """(n,) bool: the spheres a ``fixed``-like key of a fiber generator names ('none', 'start', 'end',
    'both' or a list of indices within the fiber)."""
    which = c.get(f, p, key)
    mask = np.zeros(n, bool)
    if which in ("start", "both"):
        mask[0] = True
    if which in ("end", "both"):
        mask[-1] = True
    if isinstance(which, list):
        bad = [i for i in which if not 0 <= i < n]
        if bad:
            raise c.error(f"{p}{key.name}", which, f"'none', 'start', 'end', 'both' or indices 0 .. {n - 1} "
                          f"(n_particles = {n})")
        mask[which] = True
    return mask


def _flexible(c: _Checker, f: dict, p: str, first: int):
    """(sphere rows, bond rows with indices from ``first``, bending) of a flexible fiber generator, built
    by :meth:`Scene.add_flexible_fiber` at the nominal spacing a (the line's, or the arc's chord):
    bending None for a completely flexible fiber, else (its ``flexible_fibers`` entry's
    ``bending_stiffness`` and ``bending_model``, its angle rows, its beam rows)."""
    keys = {k.name: k for k in FLEXIBLE}
    c.table(p, f, FLEXIBLE, "a flexible fiber")
    pos, spacing = _fiber_positions(c, f, p)
    n = len(pos)
    radius = c.get(f, p, keys["radius"]) or 0.5 * spacing
    which = c.one_of(f, p, "particle_mass", "linear_density", True, "kg per sphere or kg/m")
    mass = c.get(f, p, keys[which]) * (1.0 if which == "particle_mass" else spacing)
    which = c.one_of(f, p, "axial_rigidity", "stiffness", True, "EA in N, or a spring constant in N/m")
    straight_len = np.full(n - 1, spacing)  # every bond the nominal spacing (the line's or the arc's chord)
    if which == "axial_rigidity":
        if "rest_length" in f:
            raise c.error(f"{p}rest_length", f["rest_length"], f"not together with `{p}axial_rigidity` (the rest "
                          "length follows from EA and the prestress; or give stiffness and rest_length)")
        ea = c.get(f, p, keys["axial_rigidity"])
        tension = c.get(f, p, keys["prestress"])
        k_l0 = [physics.bond_for_tension(ea, float(a), tension) for a in straight_len]
        k = [kl[0] for kl in k_l0]
        l0 = [kl[1] for kl in k_l0]
    else:
        if "prestress" in f:
            raise c.error(f"{p}prestress", f["prestress"], f"not together with `{p}stiffness` (give axial_rigidity "
                          "and prestress, or stiffness and rest_length)")
        k = [c.get(f, p, keys["stiffness"])] * (n - 1)
        rest = c.get(f, p, keys["rest_length"])
        l0 = [float(a) for a in straight_len] if rest is None else [rest] * (n - 1)
    damping = c.get(f, p, keys["damping"])
    is_fixed = _spheres_of(c, f, p, keys["fixed"], n)
    is_pinned = _spheres_of(c, f, p, keys["pinned"], n)
    if is_pinned.any():
        ei = c.get(f, p, keys["bending_stiffness"])
        model = c.get(f, p, keys["bending_model"])
        if not (ei and model == "beam"):
            now = f"bending_model = {model!r}" if ei else "bending_stiffness = 0"
            raise c.error(f"{p}pinned", f["pinned"], f"'none' for a fiber without beam bending (here {now}; only "
                          "the spheres of a beam fiber turn)", "set bending_model = 'beam' and bending_stiffness > 0, "
                          "or leave pinned out (fixed alone fixes the spheres)")
        loose = np.flatnonzero(is_pinned & ~is_fixed)
        if len(loose):
            raise c.error(f"{p}pinned", f["pinned"], f"fixed spheres only (a pinned sphere is a fixed one that turns; "
                          f"`{p}fixed` = {f.get('fixed', 'none')!r} does not fix sphere {int(loose[0])})",
                          f"add sphere {int(loose[0])} to `{p}fixed`")
    vel = c.get(f, p, keys["velocity"])
    ei = c.get(f, p, keys["bending_stiffness"])
    model = c.get(f, p, keys["bending_model"])
    if ei and model == "angle" and n < 3:
        raise c.error(f"{p}bending_stiffness", ei, f"0 for a fiber of {n} spheres (angle bending needs at least 3; "
                      "bending_model = 'beam' needs 2)")
    built = Scene()
    built.add_flexible_fiber(pos, radius, mass, np.asarray(k, float), np.asarray(l0, float), damping, fixed=is_fixed,
                             velocities=np.where(is_fixed[:, None], 0.0, np.asarray(vel, float)[None, :]),
                             bending_stiffness=float(ei or 0.0), bending_model=model, spacing=float(spacing),
                             pinned=is_pinned)
    rows = built.to_dict()
    spheres = [{"angle": 0.0, "pinned": False, **row} for row in rows["spheres"]]
    bonds = [{**row, "i": first + row["i"], "j": first + row["j"]} for row in rows["bonds"]]
    if not ei:
        return spheres, bonds, None
    fiber = rows["flexible_fibers"][0]
    entry = {"bending_stiffness": fiber["bending_stiffness"], "bending_model": fiber["bending_model"]}
    angles = [{**row, **{q: first + row[q] for q in "ijk"}} for row in rows.get("angles", [])]
    beams = [{**row, "i": first + row["i"], "j": first + row["j"]} for row in rows.get("beams", [])]
    return spheres, bonds, (entry, angles, beams)


def _rigid(c: _Checker, f: dict, p: str):
    """(sphere rows, rigid fiber row without members) of a rigid fiber generator, built by
    :meth:`Scene.add_rigid_fiber`."""
    keys = {k.name: k for k in RIGID}
    c.table(p, f, RIGID, "a rigid fiber")
    got = {name: c.get(f, p, key) for name, key in keys.items() if name != "kind"}
    built = Scene()
    built.add_rigid_fiber(np.asarray(got["center"], float), math.radians(got["angle_deg"]), got["n_particles"],
                          got["diameter"], got["particle_mass"], velocity=np.asarray(got["velocity"], float),
                          angular_velocity=got["angular_velocity"], member=got["member"])
    rows = built.to_dict()
    fiber = rows["rigid_fibers"][0]
    del fiber["members"]
    return rows["spheres"], fiber


#: :func:`fiberdem.generate.add_fibers`' parameter names that are another key in a ``[[generate]]`` table.
_GENERATE_NAMES = {"angle": "angle_deg", "box": "box_min"}


def _generated(c: _Checker, tables: list, spheres: list, walls: list, drum: dict | None, n_bonds: int) -> dict:
    """The ``[[generate]]`` entries as :meth:`Scene.to_dict` rows numbered after ``spheres`` and ``n_bonds``
    bonds: each entry's fibers placed by :func:`fiberdem.generate.add_fibers` (built by the scene's
    builders) in a scene holding the file's spheres, walls and drum, and the entries before it."""
    scratch = Scene()
    for row in spheres:
        scratch.add_sphere(row["position"], row["radius"], row["mass"])
    for w in walls:
        scratch.add_wall(w["point"], w["normal"])
    if drum is not None:
        scratch.add_drum(drum["center"], drum["radius"], facets=drum["facets"])
    keys = {k.name: k for k in GENERATE}
    origins = []
    for k, g in enumerate(tables):
        p = f"generate[{k}]."
        if "kind" not in g:
            raise c.error(f"{p}kind", "missing", "'flexible' or 'rigid'", "every generator says its kind")
        kind = c.value(f"{p}kind", g["kind"], _FIBER_KIND)
        c.table(p, g, GENERATE, f"a generator of {kind} fibers",
                exclude=_GENERATE_RIGID_ONLY if kind == "flexible" else _GENERATE_FLEXIBLE_ONLY)
        got = {name: c.get(g, p, key) for name, key in keys.items()}
        d = got["diameter"]
        a = d if got["spacing"] is None else got["spacing"]
        which = c.one_of(g, p, "particle_mass", "linear_density", True, "kg per sphere or kg/m")
        mass = got[which] * (1.0 if which == "particle_mass" else a)
        extra = {}
        if kind == "flexible":
            which = c.one_of(g, p, "axial_rigidity", "stiffness", True, "EA in N, or a spring constant in N/m")
            if which == "axial_rigidity":
                if "rest_length" in g:
                    raise c.error(f"{p}rest_length", g["rest_length"], f"not together with `{p}axial_rigidity` (the "
                                  "rest length is the spacing; or give stiffness and rest_length)")
                k_bond, l0 = physics.bond_for_tension(got["axial_rigidity"], a, 0.0)
            else:
                k_bond, l0 = got["stiffness"], got["rest_length"]
            extra = dict(stiffness=k_bond, rest_length=l0, damping=got["damping"],
                         bending_stiffness=got["bending_stiffness"], bending_model=got["bending_model"])
        else:
            extra = dict(member=got["member"])
        if (got["box_min"] is None) != (got["box_max"] is None):
            name = "box_max" if got["box_max"] is None else "box_min"
            raise c.error(f"{p}{name}", "missing", f"`{p}box_min` and `{p}box_max` together (or neither: the drum)")
        box = None if got["box_min"] is None else (got["box_min"], got["box_max"])
        try:
            placed = add_fibers(scratch, got["n_fibers"], got["n_particles"], d, mass, kind=kind,
                                spacing=got["spacing"],
                                n_particles_max=got["n_particles_max"],
                                angle=None if got["angle_deg"] is None else math.radians(got["angle_deg"]),
                                seed=got["seed"], box=box, velocity=got["velocity"], clearance=got["clearance"],
                                max_attempts=got["max_attempts"], **extra)
        except GenerateError as exc:
            name = _GENERATE_NAMES.get(exc.name, exc.name)
            value = g.get(name, exc.value) if name != exc.name else exc.value
            if exc.name == "box":
                value = "missing" if box is None else [got["box_min"], got["box_max"]]
            raise c.error(f"{p}{name}", value, exc.allowed, exc.hint) from None
        for f, m in enumerate(placed.n_particles):
            origins += [f"generate[{k}] fiber {f} sphere {i}" for i in range(int(m))]
    data = scratch.to_dict()
    n0 = len(spheres)
    new = data["spheres"][n0:]
    for row in new:
        row.setdefault("angle", 0.0)
        row.setdefault("pinned", False)
    for row in data["flexible_fibers"]:
        row["bonds"] = [b + n_bonds for b in row["bonds"]]
    return {"spheres": new, "origins": origins, "bonds": data["bonds"], "rigid_fibers": data["rigid_fibers"],
            "flexible_fibers": data["flexible_fibers"], "angles": data.get("angles", []),
            "beams": data.get("beams", [])}


def _contact(c: _Checker, table: dict, spheres: list) -> dict:
    p = "contact."
    keys = {k.name: k for k in CONTACT}
    c.table(p, table, CONTACT, "[contact]")
    got = {k: c.get(table, p, keys[k]) for k in keys}
    moving = [s for s in spheres if not s["fixed"]] or spheres
    m_min = min(s["mass"] for s in moving)
    r_min = min(s["radius"] for s in spheres)
    e = got["restitution"]
    if c.one_of(table, p, "stiffness", "allowed_overlap", True, "k_n in N/m, or the allowed overlap as a fraction "
                "of the smallest radius (Eq. 7)") == "stiffness":
        if "impact_velocity" in table:
            raise c.error(f"{p}impact_velocity", table["impact_velocity"], "only with `contact.allowed_overlap`")
        kn = got["stiffness"]
    else:
        if got["impact_velocity"] is None:
            raise c.error(f"{p}impact_velocity", "missing", "a speed > 0 (m/s) together with `contact.allowed_overlap` "
                          "(Eq. 7 limits the overlap of an impact at this speed)")
        kn = physics.stiffness_for_overlap(m_min, got["impact_velocity"], got["allowed_overlap"] * r_min,
                                           1.0 if e is None else e)
    if c.one_of(table, p, "damping", "restitution", False, "") == "restitution":
        dm = got["damping_mass"]
        cn = physics.damping_coefficient(kn, e, m_min if dm == "particle" else dm)
    else:
        if "damping_mass" in table:
            raise c.error(f"{p}damping_mass", table["damping_mass"], "only with `contact.restitution`")
        cn = got["damping"] or 0.0
    return {"stiffness": float(kn), "damping": float(cn), "tangential_stiffness": got["tangential_stiffness"],
            "friction": got["friction"], "tensile": got["tensile"], "sphere_sphere": got["sphere_sphere"],
            "friction_limit": got["friction_limit"], "lever_arm": got["lever_arm"], "history": got["history"]}


def expand(data: dict, file="scene") -> tuple[dict, dict, list]:
    """The file's ``data`` as :meth:`Scene.to_dict` data, its run settings and the sphere origins;
    every key checked (:class:`SceneFileError`)."""
    c = _Checker(file)
    c.table("", data, TOP, "a scene file")
    top = {k.name: k for k in TOP}
    for k in TOP:
        c.get(data, "", k)
    run = c.table("run.", data["run"], RUN, "[run]")
    run_keys = {k.name: k for k in RUN}
    c.one_of(run, "run.", "duration", "steps", True, "the simulated time in s, or a number of steps")
    c.one_of(run, "run.", "dt", "dt_fraction", False, "")
    c.one_of(run, "run.", "record_every", "record_interval", False, "")
    run = {k: c.get(run, "run.", run_keys[k]) for k in run_keys if k in run or k == "dt_fraction"}
    _check_count(c, data)

    spheres, origins = [], []
    for k, s in enumerate(c.get(data, "", top["spheres"])):
        p = f"spheres[{k}]."
        c.table(p, s, SPHERE, "a sphere")
        keys = {key.name: key for key in SPHERE}
        row = {name: c.get(s, p, keys[name]) for name in keys}
        if row["inertia"] is None:
            row["inertia"] = MEMBER_INERTIA["sphere"] * row["mass"] * row["radius"] ** 2
        spheres.append(row)
        origins.append(f"spheres[{k}]")
    n_single = len(spheres)
    for k, row in enumerate(c.get(data, "", top["rows"])):
        p = f"rows[{k}]."
        c.table(p, row, ROW, "a row of spheres")
        keys = {key.name: key for key in ROW}
        got = {name: c.get(row, p, keys[name]) for name in keys}
        start, end = np.array(got["start"]), np.array(got["end"])
        if np.array_equal(start, end):
            raise c.error(f"{p}end", got["end"], f"a point different from `{p}start`")
        s_ = np.arange(got["n_particles"]) / (got["n_particles"] - 1)
        pos = start[None, :] + s_[:, None] * (end - start)[None, :]
        inertia = MEMBER_INERTIA["sphere"] * got["mass"] * got["radius"] ** 2
        for i, (x, y) in enumerate(pos):
            spheres.append({"position": [float(x), float(y)],
                            "velocity": [0.0, 0.0] if got["fixed"] else list(got["velocity"]),
                            "angular_velocity": 0.0, "radius": got["radius"], "mass": got["mass"],
                            "inertia": float(inertia), "fixed": got["fixed"]})
            origins.append(f"rows[{k}] sphere {i}")

    gen_bonds, rigid_gen, flexible_gen = [], [], []
    for k, f in enumerate(c.get(data, "", top["fibers"])):
        p = f"fibers[{k}]."
        if "kind" not in f:
            raise c.error(f"{p}kind", "missing", "'flexible' or 'rigid'", "every fiber says its kind")
        kind = c.value(f"{p}kind", f["kind"], _FIBER_KIND)
        first = len(spheres)
        if kind == "flexible":
            rows, bonds, bending = _flexible(c, f, p, first)
            flexible_gen.append((list(range(first, first + len(rows))), len(gen_bonds), len(bonds), bending))
            gen_bonds += bonds
        else:
            rows, fib = _rigid(c, f, p)
            fib["members"] = list(range(first, first + len(rows)))
            rigid_gen.append(fib)
        spheres += rows
        origins += [f"fibers[{k}] sphere {i}" for i in range(len(rows))]
    n = len(spheres)
    if n == 0 and not data.get("generate"):
        raise c.error("spheres", "none", "at least one sphere: a [[spheres]], [[rows]], [[fibers]] or [[generate]] "
                      "entry")

    def index(path, i, upto=n, what="a sphere"):
        if not 0 <= i < upto:
            order = " (spheres count `spheres` first, then each row's, then each fiber's spheres)"
            raise c.error(path, i, f"{what} number in 0 .. {upto - 1}" + (order if what == "a sphere" else ""))
        return i

    bonds = []
    for k, b in enumerate(c.get(data, "", top["bonds"])):
        p = f"bonds[{k}]."
        c.table(p, b, BOND, "a bond")
        keys = {key.name: key for key in BOND}
        row = {name: c.get(b, p, keys[name]) for name in keys}
        index(f"{p}i", row["i"])
        index(f"{p}j", row["j"])
        if row["i"] == row["j"]:
            raise c.error(f"{p}j", row["j"], f"a sphere other than i = {row['i']}")
        dist = float(np.hypot(*(np.subtract(spheres[row["j"]]["position"], spheres[row["i"]]["position"]))))
        if dist == 0:
            raise c.error(f"{p}j", row["j"], f"a sphere at another position than sphere {row['i']}")
        if row["rest_length"] is None:
            row["rest_length"] = dist
        bonds.append(row)
    n_explicit_bonds = len(bonds)
    bonds += gen_bonds

    rigid = []
    used = {}
    for k, f in enumerate(c.get(data, "", top["rigid_fibers"])):
        p = f"rigid_fibers[{k}]."
        c.table(p, f, RIGID_FIBER, "a rigid fiber of listed spheres")
        keys = {key.name: key for key in RIGID_FIBER}
        row = {name: c.get(f, p, keys[name]) for name in keys}
        for i in row["members"]:
            index(f"{p}members", i)
        rigid.append(row)
    rigid += rigid_gen
    for k, fib in enumerate(rigid):
        for i in fib["members"]:
            if i in used:
                raise c.error(f"rigid_fibers[{k}].members", fib["members"], f"spheres of no other rigid fiber "
                              f"(sphere {i}, {origins[i]}, is also in rigid fiber {used[i]})")
            used[i] = k
            if spheres[i]["fixed"]:
                raise c.error(f"{origins[i]}.fixed", True, "false for a member of a rigid fiber")
    for k, fib in enumerate(rigid[:len(rigid) - len(rigid_gen)]):
        _check_rigid_motion(c, f"rigid_fibers[{k}]", fib, spheres)

    flexible = []
    for k, f in enumerate(c.get(data, "", top["flexible_fibers"])):
        p = f"flexible_fibers[{k}]."
        c.table(p, f, FLEXIBLE_FIBER, "a chain of listed spheres and bonds")
        keys = {key.name: key for key in FLEXIBLE_FIBER}
        row = {name: c.get(f, p, keys[name]) for name in keys}
        for i in row["particles"]:
            index(f"{p}particles", i)
        for i in row["bonds"]:
            index(f"{p}bonds", i, len(bonds), "a bond")
        flexible.append(row)
    angles = []
    for k, a in enumerate(c.get(data, "", top["angles"])):
        p = f"angles[{k}]."
        c.table(p, a, ANGLE, "a bending spring")
        keys = {key.name: key for key in ANGLE}
        row = {name: c.get(a, p, keys[name]) for name in keys}
        for name in "ijk":
            index(f"{p}{name}", row[name])
        if len({row["i"], row["j"], row["k"]}) < 3:
            raise c.error(f"{p}k", row["k"], "three different spheres i, j, k")
        angles.append(row)
    beams = []
    for k, a in enumerate(c.get(data, "", top["beams"])):
        p = f"beams[{k}]."
        c.table(p, a, BEAM, "a beam bond")
        row = {key.name: c.get(a, p, key) for key in BEAM}
        index(f"{p}i", row["i"])
        index(f"{p}j", row["j"])
        if row["i"] == row["j"]:
            raise c.error(f"{p}j", row["j"], f"a sphere other than i = {row['i']}")
        beams.append(row)
    for particles, b0, nb, bending in flexible_gen:
        row = {"particles": particles, "bonds": list(range(n_explicit_bonds + b0, n_explicit_bonds + b0 + nb))}
        if bending is not None:
            row.update(bending[0])
            angles += bending[1]
            beams += bending[2]
        flexible.append(row)
    on_beam = {i for b in beams for i in (b["i"], b["j"])}
    for k, s in enumerate(spheres[:n_single]):
        if s["pinned"] and not s["fixed"]:
            raise c.error(f"spheres[{k}].pinned", True, "false for a sphere that is not fixed (a pinned sphere is a "
                          "fixed one that still turns)", f"set spheres[{k}].fixed = true, or pinned = false")
        if s["pinned"] and k not in on_beam:
            raise c.error(f"spheres[{k}].pinned", True, "false for a sphere of no beam bond (only the spheres of "
                          "beam bonds turn under a moment)")

    walls = []
    for k, w in enumerate(c.get(data, "", top["walls"])):
        p = f"walls[{k}]."
        c.table(p, w, WALL, "a wall")
        point = c.get(w, p, WALL[0])
        given = c.get(w, p, WALL[1])
        normal = np.array(given)
        big = float(np.abs(normal).max())
        if big == 0:
            raise c.error(f"{p}normal", given, "a non-zero vector")
        if float(np.hypot(*normal)) != 1.0:
            normal = normal / big  # scaled first: the norm of [1e30, 1e30] squared would overflow
            normal = normal / np.hypot(*normal)
        walls.append({"point": point, "normal": [float(normal[0]), float(normal[1])]})

    out = {"spheres": spheres, "bonds": bonds, "rigid_fibers": rigid, "flexible_fibers": flexible, "walls": walls}
    drum = c.get(data, "", top["drum"])
    if drum is not None:
        c.table("drum.", drum, DRUM, "the drum")
        out["drum"] = {key.name: c.get(drum, "drum.", key) for key in DRUM}
        if out["drum"]["facets"] in (1, 2):
            raise c.error("drum.facets", out["drum"]["facets"], "0 (the exact circle) or an integer >= 3")
    generated = c.get(data, "", top["generate"])
    if generated:
        more = _generated(c, generated, spheres, walls, out.get("drum"), len(bonds))
        spheres += more["spheres"]
        origins += more["origins"]
        bonds += more["bonds"]
        rigid += more["rigid_fibers"]
        flexible += more["flexible_fibers"]
        angles += more["angles"]
        beams += more["beams"]
    if angles:
        out["angles"] = angles
    if beams:
        out["beams"] = beams
    loads = []
    for k, q in enumerate(c.get(data, "", top["point_loads"])):
        p = f"point_loads[{k}]."
        c.table(p, q, POINT_LOAD, "a point load")
        row = {key.name: c.get(q, p, key) for key in POINT_LOAD}
        index(f"{p}sphere", row["sphere"])
        loads.append(row)
    if loads:
        out["point_loads"] = loads
    drag = c.get(data, "", top["drag"])
    if drag:
        out["drag"] = drag
    gravity = c.get(data, "", top["gravity"])
    if gravity is not None:
        out["gravity"] = gravity
    if data.get("contact") is not None:
        out["contact"] = _contact(c, data["contact"], spheres)
    return out, run, origins


def _check_count(c: _Checker, data: dict) -> int:
    """The number of spheres the file asks for (``spheres`` entries, each row's and fiber's
    ``n_particles``), counted before any is built and refused beyond the memory budget at
    :data:`BUILD_BYTES_PER_SPHERE` each (as the run's own cost check: ``$FIBERDEM_MAX_MEMORY``, opt in
    with ``$FIBERDEM_ALLOW_LARGE=1``)."""
    import os

    n, where = 0, []
    top = {k.name: k for k in TOP}
    n += len(c.get(data, "", top["spheres"]))
    for k, entry in enumerate(c.get(data, "", top["generate"])):
        if isinstance(entry, dict) and "n_fibers" in entry and "n_particles" in entry:
            count = c.value(f"generate[{k}].n_fibers", entry["n_fibers"], GENERATE[1]) * c.value(
                f"generate[{k}].n_particles_max" if "n_particles_max" in entry else f"generate[{k}].n_particles",
                entry.get("n_particles_max", entry["n_particles"]), GENERATE[2])
            n += count
            where.append((count, f"generate[{k}].n_fibers"))
    for kind, keys in (("rows", ROW), ("fibers", None)):
        for k, entry in enumerate(c.get(data, "", top[kind])):
            key = next(key for key in (keys or (RIGID if entry.get("kind") == "rigid" else FLEXIBLE))
                       if key.name == "n_particles")
            if "n_particles" in entry:
                count = c.value(f"{kind}[{k}].n_particles", entry["n_particles"], key)
                n += count
                where.append((count, f"{kind}[{k}].n_particles"))
    if os.environ.get(ALLOW_LARGE_ENV, "").strip().lower() in ("1", "yes", "true", "on"):
        return n
    budget = memory_budget()
    if n * BUILD_BYTES_PER_SPHERE > budget:
        count, name = max(where) if where else (n, "spheres")
        raise c.error(name, count, f"a scene within {_size(budget)} (half this machine's RAM; ${MAX_MEMORY_ENV}): "
                      f"its {n:.3g} spheres take about {_size(n * BUILD_BYTES_PER_SPHERE)} to build",
                      f"fewer spheres, or opt in with ${ALLOW_LARGE_ENV}=1")
    return n


def _check_rigid_motion(c: _Checker, path, fib, spheres):
    """The members' velocities of an explicit rigid fiber are its rigid motion v + w x (x - x_cm)."""
    idx = fib["members"]
    m = np.array([spheres[i]["mass"] for i in idx])
    x = np.array([spheres[i]["position"] for i in idx])
    v = np.array([spheres[i]["velocity"] for i in idx])
    cm = (m[:, None] * x).sum(0) / m.sum()
    rel = x - cm
    w = fib["angular_velocity"]
    expect = np.asarray(fib["velocity"]) + w * np.stack([-rel[:, 1], rel[:, 0]], 1)
    scale = float(np.abs(expect).max() + abs(w) * np.abs(rel).max() + 1e-300)
    bad = np.abs(v - expect).max(1) > 1e-9 * scale
    if bad.any():
        i = idx[int(np.argmax(bad))]
        raise c.error(f"spheres[{i}].velocity", spheres[i]["velocity"],
                      f"the rigid motion of {path}: {[float(a) for a in expect[int(np.argmax(bad))]]} "
                      f"(velocity + angular_velocity x (x - x_cm))")


def check_start(scene: Scene, origins, file) -> None:
    """Refuse spheres that touch or overlap at the start where contacts act: two spheres of different
    bodies (not bonded, not both fixed) when sphere-sphere contacts are on, a moving sphere and a wall.
    Touching counts (within :data:`TOUCH_RTOL`): engines differ on a contact at zero overlap."""
    c = scene.contact
    if c is None:
        return
    sp = scene.spheres
    fixed = sp.fixed
    for k, wall in enumerate(scene.walls):
        gap = (sp.position - wall.point) @ wall.normal - sp.radius
        bad = np.nonzero((gap <= TOUCH_RTOL * sp.radius) & ~fixed)[0]
        if len(bad):
            i = int(bad[np.argmin(gap[bad])])
            what = "overlaps" if gap[i] < 0 else "touches"
            raise SceneFileError(file, f"{origins[i]}", f"a sphere at {sp.position[i].tolist()} (radius "
                                 f"{sp.radius[i]:g} m)", f"a sphere clear of walls[{k}] at the start: it {what} it"
                                 + (f" by {-gap[i]:.3g} m" if gap[i] < 0 else ""),
                                 "move it into the allowed half-plane, with a small gap (engines differ on a "
                                 "contact at zero overlap)")
    if not (c.sphere_sphere and sp.n > 1):
        return
    from scipy.spatial import cKDTree

    pairs = cKDTree(sp.position).query_pairs(2 * float(sp.radius.max()) * (1 + 1e-9), output_type="ndarray")
    if not len(pairs):
        return
    i, j = pairs[:, 0], pairs[:, 1]
    body = scene.body_of()
    same_body = (body[i] >= 0) & (body[i] == body[j])
    bonded = set(zip(scene.bonds.i.tolist(), scene.bonds.j.tolist()))
    bonded |= {(b, a) for a, b in bonded}
    is_bonded = np.array([(a, b) in bonded for a, b in zip(i.tolist(), j.tolist())], bool)
    gap = np.linalg.norm(sp.position[j] - sp.position[i], axis=1) - sp.radius[i] - sp.radius[j]
    bad = (gap <= TOUCH_RTOL * (sp.radius[i] + sp.radius[j])) & ~same_body & ~is_bonded & ~(fixed[i] & fixed[j])
    if bad.any():
        k = int(np.nonzero(bad)[0][np.argmin(gap[bad])])
        a, b = int(i[k]), int(j[k])
        what = f"overlap by {-gap[k]:.3g} m" if gap[k] < 0 else "touch"
        raise SceneFileError(file, origins[a], f"a sphere at {sp.position[a].tolist()}",
                             f"spheres apart at the start: it and {origins[b]} (at {sp.position[b].tolist()}) "
                             f"{what}", "move them apart (engines differ on a contact at zero overlap), or set "
                             "contact.sphere_sphere = false")


def load(path, sets=()) -> SceneFile:
    """Read, override (``sets``: ``KEY.PATH=VALUE``), check and build a scene file."""
    path = Path(path)
    data = apply_sets(read(path), sets, path)
    scene_data, run, origins = expand(data, path)
    scene = Scene.from_dict(scene_data)
    try:
        scene.validate()
    except SceneError as exc:
        raise SceneFileError(path, exc.name, exc.value, exc.allowed) from None
    check_start(scene, origins, path)
    return SceneFile(path=path, data=data, scene=scene, run=run, origins=origins)


# -- writing ----------------------------------------------------------------------------------------------
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(data: dict) -> str:
    """``data`` (a scene file's dict) as TOML: scalars and lists first (a list of tables one inline
    table per line), then one ``[table]`` per dict. Floats are written with ``repr`` (exact)."""
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            lines.append(f"{key} = [")
            lines += [f"  {_toml_value(v)}," for v in value]
            lines.append("]")
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for key, table in tables:
        lines += ["", f"[{key}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def scene_file_data(scene: Scene, run: dict, title: str | None = None) -> dict:
    """The content of a scene file holding ``scene`` explicitly and the ``run`` settings (keys of
    :data:`RUN`; None values are left out)."""
    data = {}
    if title:
        data["title"] = title
    data.update({k: v for k, v in scene.to_dict().items() if v != []})
    data["run"] = {k: v for k, v in run.items() if v is not None}
    return data


def write(path, scene: Scene, run: dict, title: str | None = None) -> Path:
    """Write ``scene`` and its ``run`` settings to ``path`` (.toml or .json); :func:`load` reads it
    back to identical arrays."""
    path = Path(path)
    data = scene_file_data(scene, run, title)
    if path.suffix.lower() == ".json":
        text = json.dumps(data, indent=1) + "\n"
    elif path.suffix.lower() == ".toml":
        text = dumps_toml(data)
    else:
        raise ParameterError("path", str(path), "a .toml or .json file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


__all__ = ["SCHEMA", "SceneFile", "SceneFileError", "apply_sets", "dumps_toml", "expand", "length_scale", "load",
           "read", "schema_table", "write"]
