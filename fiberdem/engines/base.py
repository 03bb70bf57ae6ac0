"""The result every engine returns, whichever engine made it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, SceneError

#: Integrator names. ``symplectic-euler`` is the paper's "Euler's method" (semi-implicit: v then x
#: with the new v; YADE's leapfrog is the same scheme); ``velocity-verlet`` is LIGGGHTS' and LAMMPS'.
INTEGRATORS = ("symplectic-euler", "velocity-verlet")


def check_integrator(integrator: str, supported=INTEGRATORS) -> str:
    if integrator not in supported:
        raise ParameterError("integrator", integrator, " or ".join(repr(s) for s in supported))
    return integrator


@dataclass
class RunResult:
    """A recorded run: the state of every sphere at the recorded times.

    Attributes
    ----------
    engine, engine_version : str
    integrator : str, one of :data:`INTEGRATORS`
    dt : float, s; steps : int, steps taken
    t : (n_rec,) float, s
    x : (n_rec, n, 2) float, m, sphere centres (members of rigid fibers included)
    v : (n_rec, n, 2) float, m/s
    w : (n_rec, n) float, rad/s, angular velocities about +z
    wall_s : float, whole run in seconds (set-up, start-up and compilation included)
    loop_s : float, the stepping loop alone (s)
    counters : dict, engine-specific counts (contact searches, ...)
    run_dir : str or None, the kept run folder of an external engine
    """

    engine: str
    engine_version: str
    integrator: str
    dt: float
    steps: int
    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    wall_s: float = 0.0
    loop_s: float = 0.0
    counters: dict = field(default_factory=dict)
    run_dir: str | None = None

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.loop_s / max(self.steps, 1)


def check_run(scene, integrator, steps, record_every, default, supported=INTEGRATORS) -> str:
    """The checks every engine's ``run`` makes before it starts: a valid scene, a supported
    integrator (``None``: the engine's ``default``), ``steps`` and ``record_every`` integers >= 0.
    Returns the integrator's name."""
    scene.validate()
    integrator = check_integrator(integrator or default, supported)
    if not (isinstance(steps, (int, np.integer)) and steps >= 0):
        raise SceneError("steps", steps, "an integer >= 0")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 0):
        raise SceneError("record_every", record_every, "an integer >= 0")
    return integrator
