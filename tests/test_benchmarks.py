"""The acceptance figures of the README: the three benchmarks in the native engine against exact references.

Every bound below is the issue's acceptance figure; the figure measured here (``fiberdem run``,
native engine, this repository) is written beside it.
"""

import numpy as np
import pytest

from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.errors import ParameterError, UnknownNameError

ANGLES = list(range(0, 90, 5))


def test_rigid_impact_accurate_settings_within_0p1_percent():
    # effective-mass damping, 0.1 % overlap, dt = T/1000: measured max |dV|/|V-| = 3.9e-4 and
    # max |d omega|/omega = 7.5e-4 over beta = 0..85 deg (bound 1e-3)
    for beta in ANGLES:
        c = run_case("rigid-impact", angle_deg=beta, damping_mass="effective", max_overlap=0.001,
                     dt_fraction=0.001)
        assert abs(c["rel_error"]["velocity_after"]) <= 1e-3, beta
        assert abs(c["rel_error"]["angular_velocity_after"]) <= 1e-3, beta


def test_rigid_impact_particle_damping_mass_gives_restitution_0954():
    # NOTES.md: with Eq. 6 on the particle mass the bar's restitution is 0.954, not 0.9, at every dt
    # (measured 0.95401 at dt = T/2000)
    c = run_case("rigid-impact", angle_deg=0, dt_fraction=0.0005)
    assert c["measured"]["velocity_after"] / 2.0 == pytest.approx(0.954, abs=1e-3)


def test_rigid_impact_paper_settings_errors_near_the_papers():
    # the paper's 1 % overlap and dt = T/10 with effective-mass damping: measured max errors 1.4 %
    # (V+) and 1.6 % (omega+), the paper's "maximum of approximately 2 %" (a contact resolved in
    # only 5-11 steps: the error jumps between neighbouring angles)
    errs = [run_case("rigid-impact", angle_deg=b, damping_mass="effective")["rel_error"] for b in ANGLES]
    dv = np.abs([e["velocity_after"] for e in errs])
    dw = np.abs([e["angular_velocity_after"] for e in errs])
    assert 0.01 < dv.max() < 0.03 and 0.01 < dw.max() < 0.03


@pytest.mark.parametrize("n", [13, 25, 49])
@pytest.mark.parametrize("amp", [0.001, 0.01, 0.1])
def test_taut_string_vs_duffing_within_2_percent(n, amp):
    # measured: at most 0.56 % (N = 13, A = 0.1 L); bound 2 %: the paper's claim
    c = run_case("taut-string", n_particles=n, amplitude=amp)
    assert abs(c["rel_error"]["period"]) < 0.02


@pytest.mark.parametrize("n", [25, 49])
@pytest.mark.parametrize("amp", [0.001, 0.003, 0.01, 0.03])
def test_taut_string_vs_duffing_within_0p15_percent(n, amp):
    # measured: at most 7.1e-4 (N = 25, A = 0.001 L); bound 1.5e-3
    c = run_case("taut-string", n_particles=n, amplitude=amp)
    assert abs(c["rel_error"]["period"]) <= 1.5e-3


@pytest.mark.parametrize("n", [13, 25, 49])
def test_taut_string_vs_exact_beaded_string(n):
    # measured: -3.2e-5 (N = 13), -2.2e-5 (25), -2.0e-5 (49) at A = 1e-3 L; bound 1e-4
    c = run_case("taut-string", n_particles=n, amplitude=0.001)
    assert abs(c["rel_error_discrete"]["period"]) <= 1e-4


def test_taut_string_converges_monotonically_in_n():
    # Fig. 10: the error decreases monotonically with N (dispersion ~ (pi/(2(N-1)))^2/6)
    errs = [abs(run_case("taut-string", n_particles=n, amplitude=0.01)["rel_error"]["period"])
            for n in (13, 19, 25, 37, 49)]
    assert all(a > b for a, b in zip(errs, errs[1:]))


@pytest.mark.parametrize("mode", [1, 2, 3, 4])
def test_hanging_chain(mode):
    # span convention, N >= 25: measured <= 1.03 % (paper: within 5 %);
    # edge convention, N = 49: measured <= 5.5e-4 for mode 4 (bound 1e-3);
    # vs the discrete eigenproblem: measured <= 6.9e-5 (bound 1e-4)
    for n in (25, 49):
        span = run_case("hanging-chain", n_particles=n, mode=mode, length_convention="span")
        assert abs(span["rel_error"]["period"]) < 0.05
        assert abs(span["rel_error_discrete"]["period"]) <= 1e-4
    edge = run_case("hanging-chain", n_particles=49, mode=mode)
    assert abs(edge["rel_error"]["period"]) <= 1e-3
    assert abs(edge["rel_error_discrete"]["period"]) <= 1e-4


def test_hanging_chain_span_mode2_better_than_mode1():
    # the paper's Fig. 12 observation, explained in NOTES.md (negative next-order term)
    e1 = run_case("hanging-chain", n_particles=25, mode=1, length_convention="span")["rel_error"]["period"]
    e2 = run_case("hanging-chain", n_particles=25, mode=2, length_convention="span")["rel_error"]["period"]
    assert 0 < e2 < e1


def test_case_result_has_every_field():
    c = run_case("taut-string", n_particles=13)
    for key in ("benchmark", "engine", "engine_version", "params", "measured", "reference", "rel_error",
                "reference_discrete", "rel_error_discrete", "dt", "steps", "wall_s", "git_commit"):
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
