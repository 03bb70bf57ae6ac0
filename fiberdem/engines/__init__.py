"""Engines that run a :class:`fiberdem.scene.Scene`, discovered: every module of this folder whose
name does not start with ``_`` (and is not ``base``) is an engine module and defines ``ENGINE``, an
instance of :class:`fiberdem.engines.base.Engine` named like the module. A new engine is one module
here plus its install line; nothing else lists the engines.

:data:`ENGINES` maps each engine's name to its module (found from the file names alone: nothing is
imported until :func:`get_engine` asks, so that the benchmarks never import an engine and a missing
external engine costs nothing until it is used). :func:`get_engine` returns the engine, with the
contract's ``name`` (also ``NAME``), ``version()``, ``available()``, ``install``, ``capabilities``,
``unsupported(scene)``, ``default_integrator``, ``default_tensile``, ``supported_integrators``,
``style``, ``run(scene, *, dt, steps, integrator=None, record_every=1, run_dir=None,
check_stability=True, keep_run=None, time_limit=None, **options) -> RunResult`` and (external
engines) ``write_inputs(scene, folder, dt, steps, record_every)``.
"""

from __future__ import annotations

import importlib
import pkgutil

from ..errors import UnknownNameError
from .base import INTEGRATORS, Engine, RunResult


def _discover() -> dict:
    names = sorted(m.name for m in pkgutil.iter_modules(__path__)
                   if not m.name.startswith("_") and m.name != "base" and not m.ispkg)
    # the native engine first: the reference every other engine is compared with
    names.sort(key=lambda n: n != "native")
    return {name: f"{__name__}.{name}" for name in names}


#: engine name -> module, in display order (native first, then by name)
ENGINES = _discover()


def get_engine(name: str) -> Engine:
    """The engine called ``name`` (one of :data:`ENGINES`); ImportError if its module cannot be
    imported (a missing Python dependency), :class:`UnknownNameError` for an unknown name."""
    if isinstance(name, Engine):
        return name
    if name not in ENGINES:
        raise UnknownNameError("engine", name, ENGINES)
    module = importlib.import_module(ENGINES[name])
    engine = getattr(module, "ENGINE", None)
    if not isinstance(engine, Engine) or engine.name != name:
        raise TypeError(f"{ENGINES[name]} defines no ENGINE = an Engine named {name!r} (got {engine!r})")
    return engine


def engines() -> list[Engine]:
    """Every engine whose module imports, in :data:`ENGINES`' order."""
    out = []
    for name in ENGINES:
        try:
            out.append(get_engine(name))
        except ImportError:
            continue
    return out


__all__ = ["ENGINES", "INTEGRATORS", "Engine", "RunResult", "engines", "get_engine"]
