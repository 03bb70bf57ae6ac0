"""``cantilever-static``: the clamped fiber of ``cantilever-modes`` under a tip load of fixed
direction, settled, against the elastica.

Scene. The straight clamped fiber of ``cantilever-modes`` (N spheres of mass rho a, bonds EA/a at
rest length a, bending stiffness EI in the formulation ``bending_model``, the clamp of that
formulation), no gravity, and a constant force P along -y on the last sphere (a point load of
fixed direction, perpendicular to the undeformed fiber). Which L the chain stands for
(:func:`fiberdem.analytic.cantilever_length`, load ``static``): the load acts at the last sphere's
centre, so for ``angle`` (clamp midway between the two fixed spheres) L = (N - 3/2) a; the
unloaded half spacing beyond the load carries no moment; for ``beam`` (clamp at the centre of
sphere 0) L = (N - 1) a, and the Hermite element is exact in the linear limit (the discrete
deflection is P L^3/(3 EI) to 1.3e-9 at P L^2/EI = 0.01, N = 49). With this L the tip deflection's error is
second order: exactly P L^3/(3 EI) (1 - (N - 1) a^3 / (4 L^3) + ...) in the linear limit,
-1.2e-4 at N = 49 and P L^2/EI = 1.

Settling: the load is applied at once and a viscous drag gamma = 2 omega_1 (``Scene.drag``,
omega_1 the first linear frequency of the chain: critical damping of mode 1, every other mode
decaying at the rate gamma/2 too) removes the motion; its equilibrium is the undamped one. The
run lasts ``cycles`` periods T_1 = 2 pi/omega_1: the linear residual is (1 + 8 pi) e^(-8 pi) =
3e-10 of the deflection after 4. Measured: against the discrete equilibrium, 2e-12 (N = 25,
P L^2/EI = 1 and 10) to 4e-11 (N = 49).

Measured: ``tip_deflection`` (m): the last sphere's displacement along the load; ``tip_angle``
(rad): the rotation of the fiber's end towards the load (the direction of the last bond).

Extensibility: the continuum elastica is inextensible; the bonds (EA/a) lengthen the loaded fiber
by about P/EA, which the discrete reference includes (+7.7e-4 against the elastica at N = 49,
P L^2/EI = 10, P/EA = 1e-3).

References: the elastica (:func:`fiberdem.analytic.elastica_tip`: scipy's BVP solver, checked
against Bisshopp & Drucker 1945: tip deflection 0.30172 L and shortening 0.05643 L at
P L^2/EI = 1), which tends to P L^3/(3 EI) and P L^2/(2 EI) for small loads; the exact equilibrium
of the discrete chain (:func:`fiberdem.analytic.discrete_elastica_angle`,
:func:`fiberdem.analytic.discrete_elastica_beam`, finite EA included).

Defaults: those of ``cantilever-modes`` (L = 1 m, rho = 0.01 kg/m, EI = 1e-3 N m^2, EA = 10 N,
N = 25) and P = 1e-3 N (P L^2/EI = 1).
"""

from __future__ import annotations

import math

from .. import analytic
from ..errors import ParameterError
from . import Benchmark, Param, _bending_claims, steps_for
from .cantilever_modes import BENDING_MODELS, spacing, straight_fiber


class CantileverStatic(Benchmark):
    name = "cantilever-static"
    title = "Clamped fiber under a tip load vs the elastica (Bisshopp & Drucker 1945)"
    order = 12
    bench_case = None
    params = (
        Param("n_particles", 25, "", "spheres including the clamped ones (at most 300: steps grow as N^2 and "
              "a step's cost as N, 193 in the sweep; 200 took 12 s of run, 300 37 s, 2000 ran past 120 s)", int,
              low=5, high=300),
        Param("length", 1.0, "m", "cantilever length L from the clamp to the loaded sphere", low=1e-4, high=1e4),
        Param("linear_density", 0.01, "kg/m", "mass per length rho", low=1e-9, high=1e6),
        Param("bending_stiffness", 1e-3, "N m^2", "bending stiffness EI", low=1e-12, high=1e9),
        Param("axial_stiffness", 10.0, "N", "axial rigidity EA", low=1e-9, high=1e12),
        Param("tip_load", 1e-3, "N", "tip load P (along -y; P L^2 / EI is the elastica's parameter)",
              low=1e-12, high=1e9),
        Param("bending_model", "angle", "", "formulation of the bending stiffness", str, choices=BENDING_MODELS),
        Param("cycles", 4.0, "", "settling time in periods of the linear cantilever's mode 1", low=1.0, high=100.0),
    )

    def check(self, p):
        alpha = self.load_parameter(p)
        if alpha > 20:
            raise ParameterError("tip_load", p["tip_load"], f"tip_load <= 20 EI / L^2 = "
                                 f"{20 * p['bending_stiffness'] / p['length'] ** 2:.4g} N (P L^2 / EI <= 20)")

    @staticmethod
    def load_parameter(p) -> float:
        """P L^2 / EI."""
        return p["tip_load"] * p["length"] ** 2 / p["bending_stiffness"]

    def _omega1(self, p) -> float:
        """The first linear frequency of the chain built (:func:`fiberdem.analytic.cantilever_chain_modes`;
        its dynamic length, (N - 1) a for ``angle``, exceeds the loaded L by a/2)."""
        periods, _ = analytic.cantilever_chain_modes(p["n_particles"], spacing(p, "static"), p["linear_density"],
                                                     p["bending_stiffness"], 1, p["bending_model"])
        return 2 * math.pi / float(periods[0])

    def build(self, p):
        scene = straight_fiber(p, load="static")
        scene.add_point_load(p["n_particles"] - 1, (0.0, -p["tip_load"]))
        scene.drag = 2.0 * self._omega1(p)
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        steps = steps_for(p["cycles"] * 2 * math.pi / self._omega1(p), dt)
        return {"dt": dt, "steps": steps, "record_every": 0}

    def measure(self, result, scene, p):
        x = result.x[-1]
        tip, last = x[-1], x[-1] - x[-2]
        return {"tip_deflection": float(scene.spheres.position[-1, 1] - tip[1]),
                "tip_angle": float(-math.atan2(last[1], last[0]))}

    def references(self, p):
        L = p["length"]
        deflection, _, angle = analytic.elastica_tip(self.load_parameter(p))
        solve = analytic.discrete_elastica_beam if p["bending_model"] == "beam" else analytic.discrete_elastica_angle
        d, _, a = solve(p["n_particles"], spacing(p, "static"), p["bending_stiffness"], p["axial_stiffness"],
                        p["tip_load"])[:3]
        return ({"tip_deflection": deflection * L, "tip_angle": angle},
                {"tip_deflection": float(abs(d)), "tip_angle": float(abs(a))})

    def claims(self, df):
        """The acceptance figures checked on this benchmark's sweep table ``df``, one row per claim,
        variant and formulation (:func:`fiberdem.benchmarks._bending_claims.cantilever_static`)."""
        return _bending_claims.cantilever_static(self, df)
