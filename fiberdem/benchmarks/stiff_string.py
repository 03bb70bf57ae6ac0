"""``stiff-string``: the taut string of ``taut-string`` with bending stiffness, pinned ends, against
the stiff string of Fletcher (1964).

Scene. That of ``taut-string`` (N spheres from x = 0 to L, spacing a = L/(N-1), both ends fixed,
free masses rho a, bonds of k = (EA + T0)/a and rest length a EA/(EA + T0), no dashpots, no
gravity), plus bending stiffness EI in the formulation ``bending_model``:

- ``angle``: a three-body spring k_b = EI/a at each of the N-2 interior spheres (on the two bonds
  that meet there), at rest when straight. The ends carry none: zero moment, a pinned end.
- ``beam``: every bond a beam bond (k_r = EI/a, k_s = 12 EI/a^3), the spheres turn (rotary
  inertia 2/5 m r^2); the two end spheres pinned (fixed position, free rotation).

Start (``angle``): at rest on y = A sin(m pi x / L), the spheres at equal chord lengths along the curve (as in
``taut-string``). The sine is an exact mode of the linearised discrete model (the missing end
springs are those an odd continuation of the sine would give zero), so only mode m is excited.

Start (``beam``): straight, with the velocity and spin of the discrete model's exact mode m
(:func:`fiberdem.analytic.stiff_beam_string_modes`) of displacement amplitude A: the engines take a
beam bond's state at creation as its rest state, so a beam start cannot be bent. The mode is
nearly but not exactly the sine (the pinned end spheres' rotary inertia), and the observable
projects on its own displacements. Mode m is the eigenmode whose displacements carry the largest
share of the sine (where the spheres' rotations mix with the string's modes, at small EI/(T0 a^2),
two eigenmodes share it; a case where no eigenmode carries more than half is refused).

Observable: the period of the modal coordinate q(t) = sum_j y_j(t) sin(m pi j/(N-1)), from its
zero crossings over ``cycles`` periods.

References: the linear pinned stiff string, f_m = m c/(2L) sqrt(1 + B m^2), c = sqrt(T0/rho),
B = pi^2 EI/(T0 L^2) (:func:`fiberdem.analytic.stiff_string_period`; exact for the linear pinned
Euler-Bernoulli string); the exact linear period of the discrete model
(:func:`fiberdem.analytic.stiff_beaded_string_period`), against which the error is the amplitude's
and the time step's. Amplitude: the Kirchhoff stiffening of ``taut-string`` (a period error of
-1.9e-5 at A = 1e-3 L for mode 1, quadratic in A: hence A = 1e-4 L by default). Time step:
symplectic Euler and velocity Verlet both turn omega into (2/dt) asin(omega dt/2), a period error of
-(omega dt)^2/24 (measured: N = 13, B = 1, mode 3: -4.0e-4 at dt = T_min/10, -1.6e-5 at T_min/50,
-9.8e-7 at T_min/200).

The beam model adds the spheres' rotary inertia, a second-order effect of the same size as the
dispersion (N = 49, B = 9.9e-3, mode 1: -4.0e-4 against the continuum, the angle model -1.8e-4;
at B = 1 the beam is closer, mode 3 -2.2e-3 against -3.0e-3).

The discrete model's dispersion is second order, -(m pi/(N-1))^2 (1 + 2 B m^2)/(24 (1 + B m^2)) in
the frequency: at N = 49 and B = 1e-2, -0.018 % for mode 1 and -0.45 % for mode 5.

Defaults: those of ``taut-string`` (L = 1 m, rho = 0.01 kg/m, T0 = 10 N, EA = 200 N, N = 25, mode 1)
with A = 1e-4 L and EI = 0.01 N m^2 (B = 9.9e-3).
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import ParameterError
from ..scene import Scene
from . import Benchmark, Param, _bending_claims, steps_for
from ._signal import period_from_zero_crossings
from .taut_string import equal_chord_sine


class StiffString(Benchmark):
    name = "stiff-string"
    title = "Pinned string with bending stiffness vs the stiff string (Fletcher 1964)"
    order = 10
    bench_sizes = (1000, 10_000)
    bench_case = {"n_particles": 1000}
    params = (
        Param("n_particles", 25, "", "spheres including both fixed ends", int, low=4),
        Param("length", 1.0, "m", "string length L", low=1e-4, high=1e4),
        Param("linear_density", 0.01, "kg/m", "mass per length rho", low=1e-9, high=1e6),
        Param("tension", 10.0, "N", "prestress T0", low=1e-9, high=1e9),
        Param("axial_stiffness", 200.0, "N", "axial rigidity EA (unstretched; at most 1e9: the bending kernel's "
              "1 us a step follows the axial modes, 3e7 steps at 1e9, 9.6e7 and 97 s at 1e10, 9.6e8 at 1e12)",
              low=1e-9, high=1e9),
        Param("bending_stiffness", 0.01, "N m^2", "bending stiffness EI (B = pi^2 EI / (T0 L^2))",
              low=0.0, high=1e9, low_open=True),
        Param("bending_model", "angle", "", "formulation of the bending stiffness", str, choices=("angle", "beam")),
        Param("amplitude", 1e-4, "L", "initial amplitude A as a fraction of L", low=0.0, high=0.05,
              low_open=True),
        Param("mode", 1, "", "mode number m of the sinusoidal start", int, low=1, high=100_000),
        Param("cycles", 20.0, "", "run length in periods of the mode", low=2.0, high=1e4),
    )

    def check(self, p):
        if p["mode"] > p["n_particles"] - 2:
            raise ParameterError("mode", p["mode"], f"1 <= mode <= n_particles - 2 = {p['n_particles'] - 2}")
        if p["bending_model"] == "beam":
            try:
                self._beam_mode(p)
            except ValueError as e:
                raise ParameterError("mode", p["mode"], "a mode of the beam string that one eigenmode carries",
                                     str(e)) from None

    @staticmethod
    def _beam_mode(p):
        """(period s, shape (N, 2)) of the beam string's exact linear mode ``p["mode"]``."""
        return analytic.stiff_beam_string_modes(p["n_particles"], p["length"], p["linear_density"], p["tension"],
                                                p["bending_stiffness"], p["mode"])

    def build(self, p):
        n, L = p["n_particles"], p["length"]
        a = L / (n - 1)
        k, rest = physics.bond_for_tension(p["axial_stiffness"], a, p["tension"])
        beam = p["bending_model"] == "beam"
        pos = (np.stack([a * np.arange(n), np.zeros(n)], 1) if beam
               else equal_chord_sine(n, L, p["amplitude"] * L, p["mode"]))
        fixed = np.zeros(n, bool)
        fixed[[0, -1]] = True
        scene = Scene()
        scene.add_flexible_fiber(pos, radius=a / 2, mass=p["linear_density"] * a, stiffness=k,
                                 rest_length=rest, fixed=fixed, bending_stiffness=p["bending_stiffness"],
                                 bending_model=p["bending_model"], spacing=a, pinned=fixed if beam else False)
        if beam:
            period, shape = self._beam_mode(p)
            speed = p["amplitude"] * L * 2 * np.pi / period
            scene.spheres.velocity[:, 1] = speed * shape[:, 0]
            scene.spheres.angular_velocity[:] = speed * shape[:, 1]
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        period = self.references(p)[1]["period"]
        steps = steps_for(p["cycles"] * period, dt)
        return {"dt": dt, "steps": steps, "record_every": max(1, int(period / (80 * dt)))}

    def measure(self, result, scene, p):
        n = p["n_particles"]
        if p["bending_model"] == "beam":
            phi = self._beam_mode(p)[1][:, 0]
        else:
            phi = np.sin(p["mode"] * np.pi * np.arange(n) / (n - 1))
        return {"period": period_from_zero_crossings(result.t, result.x[:, :, 1] @ phi)}

    def references(self, p):
        args = (p["length"], p["linear_density"], p["tension"], p["bending_stiffness"])
        ref = analytic.stiff_string_period(*args, p["mode"])
        if p["bending_model"] == "beam":
            disc = self._beam_mode(p)[0]
        else:
            disc = analytic.stiff_beaded_string_period(p["n_particles"], *args, p["mode"])
        return {"period": float(ref)}, {"period": float(disc)}

    @staticmethod
    def inharmonicity(p) -> float:
        """B = pi^2 EI / (T0 L^2)."""
        return math.pi**2 * p["bending_stiffness"] / (p["tension"] * p["length"] ** 2)

    def claims(self, df):
        """The acceptance figures checked on this benchmark's sweep table ``df``, one row per claim,
        variant and formulation (:func:`fiberdem.benchmarks._bending_claims.stiff_string`)."""
        return _bending_claims.stiff_string(self, df)
