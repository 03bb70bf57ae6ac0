"""The acceptance figures of docs/benchmarks.md: the three paper benchmarks in the native engine.

Two tiers (as LAMMPS' unit tests have them):

- ``physics``: every figure of the benchmark tables of docs/benchmarks.md against the exact references
  (Eq. 14-15, 17, 21 and the discrete models' exact solutions). Each bound is the figure measured
  here on this repository's code (``fiberdem run``, native engine, written beside it) with a stated
  margin, either side: MARGIN = 10 % of the figure for a table cell, 1.5 x the measured value for the
  errors against the exact discrete solution (the time-step error alone, near the reference's own
  fit noise of ~2e-8).
- ``regression``: the measured observables of a fixed set of cases pinned to 1e-9 relative against
  ``tests/data/benchmarks_regression.json`` (its provenance inside); regenerate with
  ``python tests/test_benchmarks.py --regenerate``, which prints old against new.
"""

import json
import sys
from pathlib import Path

import pytest

from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.errors import ParameterError, UnknownNameError

ANGLES = list(range(0, 90, 5))
#: a table cell of docs/benchmarks.md is held to within this fraction of its measured figure, either side
MARGIN = 0.10
#: errors against the exact discrete solution: bound = DISCRETE_MARGIN x the measured value
DISCRETE_MARGIN = 1.5
REGRESSION = Path(__file__).parent / "data" / "benchmarks_regression.json"
REGRESSION_RTOL = 1e-9


def near(figure):
    """The measured ``figure`` with the stated margin, either side."""
    return pytest.approx(figure, rel=MARGIN)


# --- rigid-impact: the table of docs/benchmarks.md (max over beta = 0..85 deg in 5 deg steps) -------
# (settings, run_case keywords, max |dV+|/|V-|, max |domega+|/|omega+| measured vs Eq. 14-15,
#  max of the same two against the exact discrete solution at the case's overlap)
RIGID_ROWS = [
    # docs/benchmarks.md: 5.2 %, 3.6 %: the paper's reading
    ("particle-mass damping, 1 % overlap, T/10", {}, 5.210e-2, 3.633e-2, 1.19e-2, 1.20e-2),
    # docs/benchmarks.md: 1.4 %, 1.6 %
    ("effective mass, 1 % overlap, T/10", {"damping_mass": "effective"}, 1.448e-2, 1.609e-2, 1.30e-2, 1.58e-2),
    # docs/benchmarks.md: 0.39 %, 0.79 %
    ("effective mass, 1 % overlap, T/1000", {"damping_mass": "effective", "dt_fraction": 0.001},
     3.917e-3, 7.906e-3, 7.10e-5, 8.95e-5),
    # docs/benchmarks.md: 0.039 %, 0.075 %
    ("effective mass, 0.1 % overlap, T/1000",
     {"damping_mass": "effective", "dt_fraction": 0.001, "max_overlap": 0.001},
     3.931e-4, 7.458e-4, 7.63e-5, 6.93e-5),
]


@pytest.mark.physics
@pytest.mark.parametrize("row", RIGID_ROWS, ids=[r[0] for r in RIGID_ROWS])
def test_rigid_impact_table_row(row):
    _, kw, dv_fig, dw_fig, dv_disc, dw_disc = row
    cases = [run_case("rigid-impact", angle_deg=b, **kw) for b in ANGLES]
    dv = max(abs(c["rel_error"]["velocity_after"]) for c in cases)
    dw = max(abs(c["rel_error"]["angular_velocity_after"]) for c in cases)
    assert dv == near(dv_fig)
    assert dw == near(dw_fig)
    # against the exact discrete solution (references.py): what remains is the time step's error
    assert max(abs(c["rel_error_discrete"]["velocity_after"]) for c in cases) <= DISCRETE_MARGIN * dv_disc
    assert max(abs(c["rel_error_discrete"]["angular_velocity_after"]) for c in cases) <= DISCRETE_MARGIN * dw_disc


@pytest.mark.physics
def test_rigid_impact_particle_damping_mass_gives_restitution_0954():
    # NOTES.md: with Eq. 6 on the particle mass the bar's restitution is 0.954, not 0.9, at every dt;
    # measured 0.954006 at dt = T/2000; bound: the three digits of docs/benchmarks.md (half a unit of the last)
    c = run_case("rigid-impact", angle_deg=0, dt_fraction=0.0005)
    assert c["measured"]["velocity_after"] / 2.0 == pytest.approx(0.954, abs=5e-4)


# --- taut-string: the table of docs/benchmarks.md ---------------------------------------------------
# period error vs Eq. 17 (Duffing, closed form), measured; docs/benchmarks.md prints it in %
TAUT = {
    (13, 0.001): 2.8477e-3, (13, 0.003): 2.8462e-3, (13, 0.01): 2.8299e-3, (13, 0.03): 2.7320e-3,
    (13, 0.1): 5.5877e-3,
    (25, 0.001): 7.1068e-4, (25, 0.003): 7.0854e-4, (25, 0.01): 6.8494e-4, (25, 0.03): 5.2525e-4,
    (25, 0.1): 2.8815e-3,
    (49, 0.001): 1.7739e-4, (49, 0.003): 1.7509e-4, (49, 0.01): 1.4969e-4, (49, 0.03): -2.5319e-5,
    (49, 0.1): 2.2061e-3,
}
# vs the beaded string's exact linear period at A = 0.001 L (docs/benchmarks.md's column: -3.2e-5,
# -2.2e-5, -2.0e-5)
TAUT_LINEAR = {13: -3.228e-5, 25: -2.213e-5, 49: -1.962e-5}
# vs the exact discrete solution at the case's amplitude: the time-step error, max over A (~ N^-2)
TAUT_DISCRETE = {13: 3.372e-5, 25: 8.365e-6, 49: 2.093e-6}


@pytest.mark.physics
@pytest.mark.parametrize("n, amp", list(TAUT), ids=[f"N{n}-A{a}" for n, a in TAUT])
def test_taut_string_table_cell(n, amp):
    c = run_case("taut-string", n_particles=n, amplitude=amp)
    assert c["rel_error"]["period"] == near(TAUT[n, amp])
    assert abs(c["rel_error"]["period"]) < 0.02  # the paper's claim (Fig. 10: "less than 2%")
    assert abs(c["rel_error_discrete"]["period"]) <= DISCRETE_MARGIN * TAUT_DISCRETE[n]
    if amp == 0.001:
        assert c["rel_error_linear"]["period"] == near(TAUT_LINEAR[n])


@pytest.mark.physics
def test_taut_string_converges_monotonically_in_n():
    # Fig. 10: the error decreases monotonically with N (dispersion ~ (pi/(2(N-1)))^2/6)
    errs = [abs(run_case("taut-string", n_particles=n, amplitude=0.01)["rel_error"]["period"])
            for n in (13, 19, 25, 37, 49)]
    assert all(a > b for a, b in zip(errs, errs[1:])), errs


# --- hanging-chain: the table of docs/benchmarks.md -------------------------------------------------
# period error vs Eq. 21, measured, modes 1-4; docs/benchmarks.md prints it in %
CHAIN = {
    (13, "edge"): (-2.5245e-4, -1.9053e-3, -4.9132e-3, -9.3526e-3),
    (25, "edge"): (-6.5652e-5, -4.9173e-4, -1.2522e-3, -2.3441e-3),
    (49, "edge"): (-1.6746e-5, -1.2301e-4, -3.0521e-4, -5.5276e-4),
    (97, "edge"): (-4.0720e-6, -2.8726e-5, -6.3479e-5, -9.7015e-5),
    (13, "span"): (2.0363e-2, 1.8677e-2, 1.5615e-2, 1.1107e-2),
    (25, "span"): (1.0297e-2, 9.8665e-3, 9.1018e-3, 8.0131e-3),
    (49, "span"): (5.1780e-3, 5.0714e-3, 4.8902e-3, 4.6487e-3),
    (97, "span"): (2.5965e-3, 2.5721e-3, 2.5382e-3, 2.5080e-3),
}
# vs the exact discrete solution at the case's amplitude: the time-step error, max over modes and
# conventions (falls as N^-2)
CHAIN_DISCRETE = {13: 2.010e-6, 25: 4.874e-7, 49: 1.201e-7, 97: 4.334e-8}
# vs the discrete eigenproblem (linear): docs/benchmarks.md "every case is within 7e-5" (measured max 6.90e-5,
# N = 25 span mode 4)
CHAIN_LINEAR = 7e-5
CHAIN_CASES = [pytest.param(n, conv, m, id=f"N{n}-{conv}-mode{m}",
                            marks=[pytest.mark.slow] if n == 97 else [])
               for (n, conv) in CHAIN for m in (1, 2, 3, 4)]


@pytest.mark.physics
@pytest.mark.parametrize("n, conv, mode", CHAIN_CASES)
def test_hanging_chain_table_cell(n, conv, mode):
    c = run_case("hanging-chain", n_particles=n, mode=mode, length_convention=conv)
    assert c["rel_error"]["period"] == near(CHAIN[n, conv][mode - 1])
    assert abs(c["rel_error_discrete"]["period"]) <= DISCRETE_MARGIN * CHAIN_DISCRETE[n]
    assert abs(c["rel_error_linear"]["period"]) <= CHAIN_LINEAR
    if conv == "span" and n >= 25:
        assert abs(c["rel_error"]["period"]) < 0.05  # the paper's "within 5 %" for sufficient N


@pytest.mark.physics
def test_hanging_chain_span_mode2_better_than_mode1():
    # the paper's Fig. 12 observation, explained in NOTES.md (negative next-order term)
    e1 = run_case("hanging-chain", n_particles=25, mode=1, length_convention="span")["rel_error"]["period"]
    e2 = run_case("hanging-chain", n_particles=25, mode=2, length_convention="span")["rel_error"]["period"]
    assert 0 < e2 < e1


# --- regression tier: measured observables pinned -----------------------------------------------
REGRESSION_CASES = {
    "rigid-impact beta=40": ("rigid-impact", {"angle_deg": 40}),
    "rigid-impact beta=70 effective T/1000": ("rigid-impact", {"angle_deg": 70, "damping_mass": "effective",
                                                                "dt_fraction": 0.001}),
    "taut-string default": ("taut-string", {}),
    "taut-string N=13 A=0.1": ("taut-string", {"n_particles": 13, "amplitude": 0.1}),
    "hanging-chain default": ("hanging-chain", {}),
    "hanging-chain N=13 span mode 3": ("hanging-chain", {"n_particles": 13, "mode": 3, "length_convention": "span"}),
}


def _measure_regression():
    out = {}
    for key, (bench, kw) in REGRESSION_CASES.items():
        c = run_case(bench, **kw)
        out[key] = {"measured": c["measured"], "reference_discrete": c["reference_discrete"],
                    "engine_version": c["engine_version"], "git_commit": c["git_commit"]}
    return out


@pytest.mark.regression
@pytest.mark.parametrize("key", list(REGRESSION_CASES))
def test_regression_pinned(key):
    stored = json.loads(REGRESSION.read_text())["cases"][key]
    bench, kw = REGRESSION_CASES[key]
    c = run_case(bench, **kw)
    for part in ("measured", "reference_discrete"):
        for name, value in stored[part].items():
            assert c[part][name] == pytest.approx(value, rel=REGRESSION_RTOL), (part, name)


def test_case_result_has_every_field():
    c = run_case("taut-string", n_particles=13)
    for key in ("benchmark", "engine", "engine_version", "params", "measured", "reference", "rel_error",
                "reference_discrete", "rel_error_discrete", "reference_linear", "rel_error_linear",
                "error_budget", "dt", "steps", "wall_s", "git_commit"):
        assert key in c
    assert set(c["measured"]) == set(c["reference"]) == set(c["rel_error"]) == {"period"}
    assert c["params"]["integrator"] == "symplectic-euler" and c["params"]["n_particles"] == 13


@pytest.mark.parametrize("bench, over, name", [
    ("taut-string", {"n_particles": 2}, "n_particles"),
    ("taut-string", {"linear_density": 0}, "linear_density"),
    ("taut-string", {"length": -1}, "length"),
    ("taut-string", {"axial_stiffness": 0}, "axial_stiffness"),
    ("taut-string", {"dt": 0}, "dt"),
    ("taut-string", {"dt": 1.0}, "dt"),
    ("taut-string", {"dt_fraction": 0.5}, "dt_fraction"),
    ("taut-string", {"amplitude": 0.6}, "amplitude"),
    ("taut-string", {"mode": 30}, "mode"),
    ("hanging-chain", {"amplitude": 0.2}, "amplitude"),
    ("rigid-impact", {"restitution": 0}, "restitution"),
    ("rigid-impact", {"restitution": 1.2}, "restitution"),
    ("rigid-impact", {"particle_mass": -1}, "particle_mass"),
    ("rigid-impact", {"velocity": 2.0}, "velocity"),
    ("rigid-impact", {"damping_mass": "fiber"}, "damping_mass"),
])
def test_bad_parameters_are_refused_by_name(bench, over, name):
    with pytest.raises(ParameterError, match=f"`{name}`"):
        run_case(bench, **over)


def test_unknown_names():
    with pytest.raises(UnknownNameError, match="perhaps you meant `taut-string`"):
        get_benchmark("taut_string")
    with pytest.raises(UnknownNameError, match="n_particles"):
        run_case("taut-string", n_particle=13)
    with pytest.raises(UnknownNameError, match="engine"):
        run_case("taut-string", engine="lampps")


if __name__ == "__main__" and "--regenerate" in sys.argv:
    # python tests/test_benchmarks.py --regenerate: re-measure the regression cases, print old against new
    old = json.loads(REGRESSION.read_text())["cases"] if REGRESSION.exists() else {}
    new = _measure_regression()
    for key, rec in new.items():
        for part in ("measured", "reference_discrete"):
            for name, value in rec[part].items():
                was = old.get(key, {}).get(part, {}).get(name)
                rel = "" if was is None else f"{(value - was) / abs(was):+.3e}"
                print(f"{key:40s} {part:18s} {name:22s} old {was!s:>22} new {value!r:>22} {rel}")
    REGRESSION.parent.mkdir(exist_ok=True)
    REGRESSION.write_text(json.dumps({"provenance": "python tests/test_benchmarks.py --regenerate; native engine; "
                                      "engine_version and git_commit per case", "cases": new}, indent=1) + "\n")
