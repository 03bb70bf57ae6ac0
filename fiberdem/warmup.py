"""``fiberdem warmup`` (run by ``make setup``): compile every kernel path of the native engine into
its on-disk cache once, and the exact chain solver of :mod:`fiberdem.references` into its own, and
solve the exact references of the benchmarks' default cases (cached under the results folder), so
that the first real run is as fast as the second.

The native engine has four stepping paths (chain, rigid, general, bending;
:mod:`fiberdem.engines.native`), each one compiled function for both integrators. :func:`warm` runs
a tiny scene through each path with each integrator (the bending path once per formulation, angle
and beam, with a point load and a drag); a path whose kernels are already cached loads them (well
under a second), one that is not compiles them (15-25 s each on a 2-core machine) and stores them
in the cache folder of :mod:`fiberdem.engines._numba_cache` (per user, one per version of the
kernel sources).

Dask (and any other pool of workers): a worker on the same machine and user finds the same folder;
one on another machine either shares it (``NUMBA_CACHE_DIR`` on a shared file system, set in the
worker's environment) or warms its own: ``client.run(fiberdem.warmup.warm)`` once before the cases.
"""

from __future__ import annotations

import io
import sys
import time

from . import paths
from .benchmarks import benchmark_names, get_benchmark
from .errors import FiberdemError
from .run import make_plan, run
from .scene import ContactLaw, Scene

#: Integrators of the native engine (velocity Verlet and symplectic Euler share one compiled function
#: per path; both are run so that each is known to work).
INTEGRATORS = ("symplectic-euler", "velocity-verlet")


def scenes():
    """(path, scene) pairs: one tiny scene per stepping path of the native engine (the bending path
    once per formulation, ``"bending (beam)"`` the beam's)."""
    import numpy as np

    r, m, k = 0.01, 0.01, 1e4
    chain = Scene(gravity=(0.0, -9.81))
    chain.add_flexible_fiber(np.stack([np.arange(5) * 2 * r, np.zeros(5)], 1), r, m, k, 2 * r)
    rigid = Scene(contact=ContactLaw(stiffness=k))
    rigid.add_rigid_fiber((0.0, 0.05), 0.3, 5, 2 * r, m, velocity=(0.0, -1.0))
    rigid.add_wall((0.0, 0.0), (0.0, 1.0))
    general = Scene(gravity=(0.0, -9.81), contact=ContactLaw(stiffness=k, tangential_stiffness=k, friction=0.3))
    general.add_rigid_fiber((0.0, 0.05), 0.3, 5, 2 * r, m, velocity=(0.0, -1.0))
    general.add_sphere((0.03, 0.1), r, m, velocity=(0.0, -1.0))
    general.add_wall((0.0, 0.0), (0.0, 1.0))
    out = [("chain", chain), ("rigid", rigid), ("general", general)]
    # the bending path in each formulation (its kernels for the angle springs, and the beam bonds with
    # the spheres' rotations), with a point load and the settling drag of the static benchmark
    pos = np.stack([np.arange(5) * 2 * r, np.zeros(5)], 1)
    fixed = np.array([True, True, False, False, False])
    for model in ("angle", "beam"):
        bent = Scene()
        bent.add_flexible_fiber(pos, r, m, k, 2 * r, fixed=fixed, bending_stiffness=1e-4, bending_model=model,
                                spacing=2 * r)
        bent.add_point_load(4, (0.0, -1e-3))
        bent.drag = 1.0
        out.append(("bending" if model == "angle" else "bending (beam)", bent))
    return tuple(out)


def warm(log=print) -> dict:
    """Compile (or load) every kernel path; returns {path: (wall seconds, "compiled" or "cached")}."""
    from .engines import _numba_cache, native

    t0 = time.perf_counter()
    log(f"fiberdem warmup: the native engine's kernels, cached in {_numba_cache.cache_dir()}")
    out = {}
    for path, scene in scenes():
        t, cpu = time.perf_counter(), time.process_time()
        kernel = path.split()[0]
        with _numba_cache.announce_compilation(kernel, stream=io.StringIO()) as listener:
            for integrator in INTEGRATORS:
                res = run(scene, native.ENGINE, make_plan(scene, native.ENGINE, dt=scene.resolve_dt(dt_fraction=0.1),
                                                          steps=3, integrator=integrator))
                if res.counters["kernel"] != kernel:
                    raise RuntimeError(f"warm-up scene of the {path} path ran on the {res.counters['kernel']} "
                                       "path; fix fiberdem.warmup.scenes")
        took = time.perf_counter() - t
        out[path] = (took, "compiled" if listener.compiled else "cached")
        log(f"  {path:<14} {out[path][1]:<9} {took:6.1f} s (CPU {time.process_time() - cpu:.1f} s)")
    t, cpu = time.perf_counter(), time.process_time()
    with _numba_cache.announce_compilation("reference", stream=io.StringIO()) as listener:
        if _warm_references():
            took = time.perf_counter() - t
            out["reference"] = (took, "compiled" if listener.compiled else "cached")
            log(f"  {'reference':<14} {out['reference'][1]:<9} {took:6.1f} s (CPU {time.process_time() - cpu:.1f} s)"
                "  the exact chain solver of fiberdem.references")
    t, cpu = time.perf_counter(), time.process_time()
    names = _warm_default_references()
    out["defaults"] = (time.perf_counter() - t, "solved")
    log(f"  {'defaults':<14} {'solved':<9} {out['defaults'][0]:6.1f} s (CPU {time.process_time() - cpu:.1f} s)"
        f"  the exact references of the default cases ({', '.join(names)}), cached under "
        f"{_reference_cache()}")
    log(f"fiberdem warmup: done in {time.perf_counter() - t0:.1f} s")
    return out


def _reference_cache():
    return paths.reference_cache() if hasattr(paths, "reference_cache") else paths.results()


def _warm_default_references() -> list[str]:
    """Solve the exact reference of every benchmark's default case (as the native engine runs it):
    the exact discrete chain takes about a second and is cached per case under the results folder,
    so the first ``fiberdem run <benchmark>`` in this folder finds it. Returns the benchmarks."""
    done = []
    for name in benchmark_names():
        bench = get_benchmark(name)
        try:
            bench.references(bench.resolve({}, engine="native"))
        except FiberdemError:  # a default case the native engine does not run: nothing to cache
            continue
        done.append(name)
    return done


def _warm_references() -> bool:
    """Compile the exact chain solver of :mod:`fiberdem.references` (numba, cached by that module):
    the taut string's and the hanging chain's first case would compile it (about 5 s). False when
    the module is not there."""
    try:
        from . import references
    except ImportError:
        return False
    import numpy as np

    x = np.array([[0.0, 0.0], [0.5, 0.01], [1.0, 0.0]])
    references.chain_signal(x, np.full(3, 0.01), np.array([True, False, True]), np.array([0, 1]), np.array([1, 2]),
                            np.full(2, 100.0), np.full(2, 0.45), projection=np.array([0.0, 1.0, 0.0]), axis=1,
                            t_end=0.01, sample_dt=0.001)
    return True


def main(args=None) -> int:
    warm(log=(lambda msg: None) if getattr(args, "quiet", False) else (lambda msg: print(msg, flush=True)))
    return 0


def add_cli(subparsers) -> None:
    p = subparsers.add_parser("warmup", help="compile the native engine's kernels into their cache (make setup)")
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(func=main)


if __name__ == "__main__":
    sys.exit(main())
