"""Engines that run a :class:`fiberdem.scene.Scene`: ``native``, ``liggghts``, ``yade``.

Each engine module exposes ``NAME``, ``version() -> str``, ``available() -> bool``,
``default_integrator`` and ``run(scene, *, dt, steps, integrator=None, record_every=1,
run_dir=None, check_stability=True) -> RunResult``. They are imported by name, lazily, so that the
benchmarks never import an engine and a missing external engine costs nothing until it is asked for.
"""

from __future__ import annotations

import importlib

from ..errors import UnknownNameError
from .base import INTEGRATORS, RunResult

ENGINES = {
    "native": "fiberdem.engines.native",
    "liggghts": "fiberdem.engines.liggghts",
    "yade": "fiberdem.engines.yade",
}


def get_engine(name: str):
    """The engine module called ``name`` (``native``, ``liggghts``, ``yade``)."""
    if name not in ENGINES:
        raise UnknownNameError("engine", name, ENGINES)
    return importlib.import_module(ENGINES[name])


__all__ = ["ENGINES", "INTEGRATORS", "RunResult", "get_engine"]
