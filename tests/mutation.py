"""Mutation check: small deliberate bugs, each applied alone to a clean copy of the tree.

For every mutation below the working tree (without .git, .venv, results) is copied to a temporary
folder, one source fragment is replaced, and the relevant fast tests run there with a fresh numba
cache (numba's cache does not follow a changed callee into its callers); the exact references' disk
cache is shared, except for a mutation of the solvers that fill it, which runs with a fresh one. A mutation
is *killed* when a test fails and *survives* when all pass. The unmutated copy runs first: its tests
must pass, else the check stops.

    make mutation                      # every mutation
    python tests/mutation.py NAME ...  # only these
    python tests/mutation.py --list

Not part of ``make test``: one mutation costs the numba compilation (~30-60 s on a busy
machine) plus its tests; the whole check about 15-25 min.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ["tests/test_benchmarks.py", "-m", "not slow"]

#: (name, file, old fragment, new fragment, what it breaks, pytest arguments). The fragment must
#: occur in the file; every occurrence is replaced.
MUTATIONS = [
    # -- the benchmarks' scenes -----------------------------------------------------------------
    ("chain-prestress-off-by-one", "fiberdem/benchmarks/hanging_chain.py",
     "tension = (n - 1 - np.arange(n - 1)) * m * g", "tension = (n - np.arange(n - 1)) * m * g",
     "hanging chain's compensated rest lengths for one sphere too many", BENCH),
    ("chain-edge-length", "fiberdem/benchmarks/hanging_chain.py",
     "((n - 0.5) if", "((n - 0.4) if", "edge convention L = (N - 0.4) a", BENCH),
    ("bond-rest-length", "fiberdem/physics.py",
     "spacing * axial_stiffness / (axial_stiffness + tension)",
     "spacing * axial_stiffness / (axial_stiffness + 1.01 * tension)",
     "bond_for_tension: prestress 1 % low", BENCH),
    ("period-fit-scale", "fiberdem/benchmarks/_signal.py",
     "return float(2.0 * slope)", "return float(2.0 * slope * (1.0 + 1e-6))",
     "zero-crossing period 1e-6 long (measure and exact read alike)", BENCH),
    # -- the physics shared by engine and references ----------------------------------------------
    ("eq6-damping", "fiberdem/physics.py",
     "math.sqrt(4.0 * mass * stiffness / (1.0 + b * b))", "math.sqrt(4.1 * mass * stiffness / (1.0 + b * b))",
     "Eq. 6 dashpot 1.2 % high", BENCH),
    ("eq7-stiffness", "fiberdem/physics.py",
     "math.exp(-math.atan(b) / b)", "math.exp(-0.9 * math.atan(b) / b)",
     "Eq. 7 stiffness factor (k_n 1 % high)", BENCH),
    ("scene-member-inertia", "fiberdem/scene.py",
     'MEMBER_INERTIA = {"sphere": 2.0 / 5.0', 'MEMBER_INERTIA = {"sphere": 1.0 / 2.0',
     "sphere's own inertia 2/5 -> 1/2 m r^2 in the scene", BENCH),
    # -- the analytic references ----------------------------------------------------------------
    ("duffing-coefficient", "fiberdem/analytic.py",
     "b = axial_stiffness / (4.0 * tension) * mp**4", "b = 1.01 * axial_stiffness / (4.0 * tension) * mp**4",
     "Eq. 17 cubic coefficient EA/(4 T0) 1 % high", BENCH),
    ("beaded-string-scaled", "fiberdem/analytic.py",
     "omega = 2.0 * np.sqrt(tension / (m * spacing)) * np.sin(mode * np.pi / (2.0 * (n - 1)))\n"
     "    return float(2.0 * np.pi / omega)",
     "omega = 2.0 * np.sqrt(tension / (m * spacing)) * np.sin(mode * np.pi / (2.0 * (n - 1)))\n"
     "    return float(2.0 * np.pi / omega * (1.0 - 1e-4))",
     "beaded-string period x (1 - 1e-4)", BENCH),
    ("eq15-lever", "fiberdem/analytic.py",
     "v = -restitution * velocity_before + h * omega", "v = -restitution * velocity_before + 0.99 * h * omega",
     "Eq. 15 lever term 1 % low", BENCH),
    ("eq11-member-inertia", "fiberdem/analytic.py",
     '"sphere": 1.0 / 10.0,', '"sphere": 1.0 / 8.0,', "Eq. 11 member term 1/10 -> 1/8", BENCH),
    ("eq21-hanging-string", "fiberdem/analytic.py",
     "return float(4.0 * np.pi / k * np.sqrt(length / abs(gravity)))",
     "return float(4.0 * np.pi / k * np.sqrt(length / abs(gravity)) * (1.0 + 1e-4))",
     "Eq. 21 period x (1 + 1e-4)", BENCH),
    ("chain-eigenproblem", "fiberdem/analytic.py",
     "diag = 2.0 * j - 1.0", "diag = 2.0 * j - 0.999",
     "discrete hanging chain's matrix diagonal +1e-3", BENCH),
    # -- the exact discrete references (references.py) --------------------------------------------
    ("ref-chain-gravity", "fiberdem/references.py",
     "work[n + free[q], 1] * inv_m[q] + g[1]", "work[n + free[q], 1] * inv_m[q] + 1.0001 * g[1]",
     "exact chain solver's gravity 1e-4 high", BENCH),
    ("ref-wall-damping", "fiberdem/references.py",
     "f = k * alpha - c * rates(y)", "f = k * alpha - 1.01 * c * rates(y)",
     "exact rigid-impact solver's dashpot 1 % high", BENCH),
    # -- the native kernels -----------------------------------------------------------------------
    ("kernel-drift-before-kick", "fiberdem/engines/_kernels.py",
     "            vx[s] += kick[s] * fx\n            vy[s] += kick[s] * fy\n"
     "            x[s] += drift[s] * vx[s]\n            y[s] += drift[s] * vy[s]\n    elif mode == LAST_KICK:",
     "            x[s] += drift[s] * vx[s]\n            y[s] += drift[s] * vy[s]\n"
     "            vx[s] += kick[s] * fx\n            vy[s] += kick[s] * fy\n    elif mode == LAST_KICK:",
     "chain path: explicit Euler instead of symplectic Euler", BENCH),
    ("kernel-chain-load", "fiberdem/engines/_kernels.py",
     "            fy = (load_y[s] - bond_fy[s]) + bond_fy[s + 1]\n            vx[s] += kick[s] * fx\n"
     "            vy[s] += kick[s] * fy\n            x[s]",
     "            fy = (1.0001 * load_y[s] - bond_fy[s]) + bond_fy[s + 1]\n            vx[s] += kick[s] * fx\n"
     "            vy[s] += kick[s] * fy\n            x[s]",
     "chain path (symplectic Euler): the external y load (gravity) 1e-4 high", BENCH),
    ("kernel-rigid-rotation", "fiberdem/engines/_kernels.py",
     "th[b] += dt * W[b]", "th[b] += 1.01 * dt * W[b]", "rigid bodies turn 1 % too fast per step", BENCH),
    # -- the beam formulation ---------------------------------------------------------------------
    ("beam-shear-stiffness", "fiberdem/physics.py",
     "12.0 * bending_stiffness / spacing**3", "11.9 * bending_stiffness / spacing**3",
     "beam bond's shear stiffness 12 EI/a^3 -> 11.9 EI/a^3", ["tests/test_beam.py"]),
    ("beam-shear-torque-sign", "fiberdem/physics.py",
     "return -c * dy, c * dx, m - s, -m - s", "return -c * dy, c * dx, m + s, -m - s",
     "beam bond: the shear couple's torque on sphere i of the wrong sign", ["tests/test_beam.py"]),
    ("beam-pinned-spin", "fiberdem/engines/_kernels.py",
     "w[i] += hi_pinned[q] * tq[i]", "w[i] += 0.0 * tq[i]",
     "pinned spheres do not turn (a pinned end clamped)", ["tests/test_beam.py"]),
    ("beam-orientation-drift", "fiberdem/engines/_kernels.py",
     "phi[i] += h_drift * w[i]", "phi[i] += 1.001 * h_drift * w[i]",
     "the spheres' orientations advance 0.1 % too fast", ["tests/test_beam.py"]),
    ("beam-string-rotary-inertia", "fiberdem/analytic.py",
     "def stiff_beam_string_modes(n_particles, length, linear_density, tension, bending_stiffness, mode=1,\n"
     "                            inertia_factor=0.4):",
     "def stiff_beam_string_modes(n_particles, length, linear_density, tension, bending_stiffness, mode=1,\n"
     "                            inertia_factor=0.5):",
     "the beam string's exact modes with disk instead of sphere inertia", ["tests/test_beam.py"]),
    # -- the adapters -----------------------------------------------------------------------------
    ("liggghts-bond-K", "fiberdem/engines/liggghts.py",
     'out.append(f"{t} {_num(k / 2.0)} {_num(rest)}")', 'out.append(f"{t} {_num(k / 2.0 * 1.0001)} {_num(rest)}")',
     "LIGGGHTS harmonic bond K 1e-4 high",
     ["tests/test_liggghts.py", "-k", "periods_agree or harmonic_bond"]),
    ("lammps-bond-K", "fiberdem/engines/lammps.py",
     'out.append(f"{t} {_num(k / 2.0)} {_num(rest)}")', 'out.append(f"{t} {_num(k / 2.0 * 1.0001)} {_num(rest)}")',
     "LAMMPS harmonic bond K 1e-4 high",
     ["tests/test_lammps.py", "-k", "bond_coefficient"]),
    ("yade-contact-kn", "fiberdem/engines/yade.py",
     'kn=2 * CONTACT["kn"]', 'kn=2.02 * CONTACT["kn"]', "YADE contact stiffness 1 % high",
     ["tests/test_yade.py", "-k", "rigid_impact_agrees"]),
]

#: files whose mutation needs a fresh reference cache (they compute the cached exact solutions)
FRESH_RESULTS = {"fiberdem/references.py", "fiberdem/benchmarks/_budget.py"}
IGNORE = shutil.ignore_patterns(".git", ".venv", "results", "__pycache__", "*.pyc", ".pytest_cache", "docs")


def run(name, path, old, new, args, workdir):
    tree = Path(workdir) / name
    # the exact references' disk cache is keyed by the model's arrays, not by the solver's code: shared
    # by the runs that leave the solvers alone, fresh for a mutation of a solver
    results = tree / "results" if path in FRESH_RESULTS else Path(workdir) / "results-shared"
    shutil.copytree(ROOT, tree, ignore=IGNORE)
    if path is not None:
        f = tree / path
        text = f.read_text()
        if old not in text:
            return "not applied", "fragment not in " + path, 0.0
        f.write_text(text.replace(old, new))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tree / ".numba"), FIBERDEM_RESULTS=str(results),
               PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1")
    t0 = time.time()
    # the copy, not the editable install, must be imported: check it first
    probe = subprocess.run([sys.executable, "-c", "import fiberdem; print(fiberdem.__file__)"], cwd=tree, env=env,
                           capture_output=True, text=True)
    if not probe.stdout.strip().startswith(str(tree)):
        raise SystemExit(f"the copy does not import its own fiberdem: {probe.stdout}{probe.stderr}")
    res = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-rf", "-p", "no:cacheprovider", *args],
                         cwd=tree, env=env, capture_output=True, text=True)
    wall = time.time() - t0
    failed = re.findall(r"^FAILED (.+?)(?: - .*)?$", res.stdout, re.M)
    shutil.rmtree(tree, ignore_errors=True)
    if res.returncode == 0:
        return "survived", "", wall
    if failed:
        return "killed", failed[0].split("::", 1)[-1], wall
    tail = (res.stdout + res.stderr).strip().splitlines()[-1:] or ["?"]
    return "killed", f"error: {tail[0][:80]}", wall


def main(argv):
    if "--list" in argv:
        for m in MUTATIONS:
            print(f"{m[0]:28s} {m[1]:36s} {m[4]}")
        return 0
    chosen = [m for m in MUTATIONS if not argv or m[0] in argv]
    with tempfile.TemporaryDirectory(prefix="fiberdem-mutation-") as workdir:
        for args in sorted({tuple(m[5]) for m in chosen}):
            status, detail, wall = run("baseline", None, None, None, list(args), workdir)
            print(f"baseline {' '.join(args)}: {'passes' if status == 'survived' else 'FAILS ' + detail} "
                  f"({wall:.0f} s)", flush=True)
            if status != "survived":
                return 2
        rows = []
        print("| mutation | what it breaks | result | test | s |\n|---|---|---|---|---|", flush=True)
        for name, path, old, new, what, args in chosen:
            status, detail, wall = run(name, path, old, new, args, workdir)
            rows.append((name, status))
            print(f"| `{name}` ({path.split('/')[-1]}) | {what} | {status} | {detail} | {wall:.0f} |", flush=True)
    killed = sum(s == "killed" for _, s in rows)
    print(f"\n{killed} of {len(rows)} killed; survived: {', '.join(n for n, s in rows if s == 'survived') or 'none'}"
          f"; not applied: {', '.join(n for n, s in rows if s == 'not applied') or 'none'}")
    return 0 if killed == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
