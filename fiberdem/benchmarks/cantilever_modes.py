"""``cantilever-modes``: a fiber with bending stiffness clamped at one end, free at the other,
against the Euler-Bernoulli cantilever.

Scene. N spheres of mass rho a on the x axis (spacing a, radius a/2: neighbours touch), bonds of
stiffness EA/a at rest length a, bending stiffness EI in the formulation ``bending_model``; no
gravity, no prestress, no dashpots.

- ``angle``: the clamp is spheres 0 and 1 fixed; a three-body spring k_b = EI/a at spheres
  1..N-2. The chain stands for a cantilever from midway between the fixed spheres to the outer edge
  of the last sphere: L = (N - 1) a (:func:`fiberdem.analytic.cantilever_length`), which makes the
  discrete-vs-continuous error second order (with L = (N - 3/2) a it is first order, -2.1 % at
  N = 49).
- ``beam``: the clamp is sphere 0 fixed, its rotation too (a fixed sphere that is not pinned);
  every bond a beam bond (k_r = EI/a, k_s = 12 EI/a^3: the cubic Hermite element when linearised),
  the spheres turn (rotary inertia 2/5 m r^2). The chain stands for a cantilever from the centre
  of sphere 0 to the outer edge of the last sphere: L = (N - 1/2) a (the last sphere's mass
  stands for the half spacing beyond it), second order: mode 1 -1.3e-6, mode 3 -1.1e-3 at N = 49
  in the frequency, most of it the spheres' rotary inertia (a Rayleigh beam of radius of gyration
  sqrt(0.1) a: -(beta_n a)^2 / 20 for large n).

The parameter ``length`` is L; the spacing follows from it.

Start: straight, with the velocity of the exact discrete mode ``mode``
(:func:`fiberdem.analytic.cantilever_chain_modes`) whose free-end displacement amplitude is
A = ``amplitude`` L: v_j = A omega_n phi_j (and, for ``beam``, the spin A omega_n of the mode's
rotations: the engines take a beam bond's state at creation as its rest state, so every beam start
is straight). Only that mode is excited (up to the amplitude's
geometric coupling: at A = 1e-3 L it lengthens the period of mode 3 by 2.6e-4, at 1e-4 L by
2.6e-6; hence A = 1e-4 L by default). Observable: the period of the projection q(t) = sum_j y_j phi_j on the mode
shape (equal masses), from its zero crossings over ``cycles`` periods.

References: Euler-Bernoulli, omega_n = (beta_n L)^2 sqrt(EI / (rho L^4)), beta_n L = 1.87510,
4.69409, 7.85476 (:func:`fiberdem.analytic.cantilever_period`); the exact linear period of the
discrete chain (the eigenproblem of :func:`fiberdem.analytic.cantilever_chain_modes`). Measured
discretisation error (discrete vs continuous): angle, N = 49: -2.3e-4 (mode 1), -5.3e-4 (mode 3),
in the frequency; it falls as 1/N^2. Against the discrete reference the error is the amplitude's
(above) and the time step's, -(omega dt)^2/24 in the period (symplectic Euler and velocity Verlet).

Defaults: L = 1 m, rho = 0.01 kg/m, EI = 1e-3 N m^2 (T_1 = 5.65 s), EA = 10 N (the axial
frequencies of a fiber about as thick as its spheres: EA/EI = 1e4 m^-2), N = 25, mode 1,
A = 1e-4 L, 10 cycles.
"""

from __future__ import annotations

import numpy as np

from .. import analytic
from ..errors import ParameterError
from ..scene import Scene
from . import Benchmark, Param, _bending_claims, steps_for
from ._signal import period_from_zero_crossings

BENDING_MODELS = ("angle", "beam")


def spacing(p, load="modes") -> float:
    """The spacing a of the chain that stands for a cantilever of length ``p["length"]``."""
    return p["length"] / analytic.cantilever_length(p["n_particles"], 1.0, p["bending_model"], load)


def clamped(p) -> np.ndarray:
    """(N,) bool: the fixed spheres that make the clamp of ``p["bending_model"]``."""
    fixed = np.zeros(p["n_particles"], bool)
    fixed[:2 if p["bending_model"] == "angle" else 1] = True
    return fixed


def straight_fiber(p, load="modes") -> Scene:
    """The straight clamped fiber of ``p`` at rest (the scene of this benchmark and of
    ``cantilever-static`` before their start or load)."""
    n = p["n_particles"]
    a = spacing(p, load)
    pos = np.stack([a * np.arange(n), np.zeros(n)], 1)
    scene = Scene()
    scene.add_flexible_fiber(pos, radius=a / 2, mass=p["linear_density"] * a, stiffness=p["axial_stiffness"] / a,
                             rest_length=a, fixed=clamped(p), bending_stiffness=p["bending_stiffness"],
                             bending_model=p["bending_model"], spacing=a)
    return scene


class CantileverModes(Benchmark):
    name = "cantilever-modes"
    title = "Clamped-free fiber with bending stiffness vs the Euler-Bernoulli cantilever"
    order = 11
    bench_case = None
    params = (
        Param("n_particles", 25, "", "spheres including the clamped ones", int, low=5),
        Param("length", 1.0, "m", "cantilever length L (see the module: which L a chain stands for)",
              low=1e-4, high=1e4),
        Param("linear_density", 0.01, "kg/m", "mass per length rho", low=1e-9, high=1e6),
        Param("bending_stiffness", 1e-3, "N m^2", "bending stiffness EI", low=1e-12, high=1e9),
        Param("axial_stiffness", 10.0, "N", "axial rigidity EA", low=1e-9, high=1e12),
        Param("mode", 1, "", "mode number n (1..3 against beta_n L)", int, low=1, high=3),
        Param("amplitude", 1e-4, "L", "free-end displacement amplitude of the start, as a fraction of L",
              low=0.0, high=0.05, low_open=True),
        Param("bending_model", "angle", "", "formulation of the bending stiffness", str, choices=BENDING_MODELS),
        Param("cycles", 10.0, "", "run length in periods of the mode (at most 2000: 1.36e4 steps a period at "
              "about 1 us each, 1000 periods took 13 s; 1e4 ran past 120 s)", low=2.0, high=2000.0),
    )

    def check(self, p):
        if p["mode"] > p["n_particles"] - 3:
            raise ParameterError("mode", p["mode"], f"1 <= mode <= n_particles - 3 = {p['n_particles'] - 3}")

    def _modes(self, p):
        return analytic.cantilever_chain_modes(p["n_particles"], spacing(p), p["linear_density"],
                                               p["bending_stiffness"], p["mode"], p["bending_model"])

    def build(self, p):
        scene = straight_fiber(p)
        periods, shapes = self._modes(p)
        speed = p["amplitude"] * p["length"] * 2 * np.pi / periods[-1]
        if p["bending_model"] == "beam":
            scene.spheres.velocity[:, 1] = speed * shapes[-1][:, 0]
            scene.spheres.angular_velocity[:] = speed * shapes[-1][:, 1]
        else:
            scene.spheres.velocity[:, 1] = speed * shapes[-1]
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        period = self.references(p)[1]["period"]
        steps = steps_for(p["cycles"] * period, dt)
        return {"dt": dt, "steps": steps, "record_every": max(1, int(period / (80 * dt)))}

    def measure(self, result, scene, p):
        _, shapes = self._modes(p)
        shape = shapes[-1][:, 0] if p["bending_model"] == "beam" else shapes[-1]
        return {"period": period_from_zero_crossings(result.t, result.x[:, :, 1] @ shape)}

    def references(self, p):
        ref = analytic.cantilever_period(p["length"], p["linear_density"], p["bending_stiffness"], p["mode"])
        disc = self._modes(p)[0][-1]
        return {"period": float(ref)}, {"period": float(disc)}

    def claims(self, df):
        """The acceptance figures checked on this benchmark's sweep table ``df``, one row per claim,
        variant and formulation (:func:`fiberdem.benchmarks._bending_claims.cantilever_modes`)."""
        return _bending_claims.cantilever_modes(self, df)
