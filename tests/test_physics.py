"""Force laws and parameter rules (Eq. 2-8, 18) against exact solutions."""

import math

import pytest
from scipy.integrate import solve_ivp

from fiberdem import physics
from fiberdem.errors import ParameterError


def _bounce(k, c, m, v0, cutoff=False):
    """Exact 1D contact of a mass m hitting a wall at v0 < 0 with the damped linear spring of Eq. 2:
    returns (exit velocity, max overlap), integrated to 1e-12."""

    def rhs(t, y):
        overlap, vel = -y[0], y[1]  # y[0] = position (negative inside the wall)
        f = physics.normal_force(overlap, vel, k, c, cutoff)  # dv_c.n = vel: n points into the wall (-y)
        return [vel, f / m]

    ev = lambda t, y: y[0]  # noqa: E731
    ev.terminal, ev.direction = True, 1
    turn = lambda t, y: y[1]  # noqa: E731  (deepest point: velocity crosses zero upwards)
    turn.direction = 1
    sol = solve_ivp(rhs, (0, 10 * math.pi * math.sqrt(m / k)), [0.0, v0], events=[ev, turn],
                    rtol=1e-12, atol=1e-15, max_step=math.sqrt(m / k) / 50)
    return sol.y_events[0][0][1], -sol.y_events[1][0][0]


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9, 0.99])
def test_eq6_damping_gives_the_restitution_exactly(e):
    # exact: a linear spring-dashpot contact with the tensile tail has e = exp(-zeta pi / sqrt(1-zeta^2))
    m, k, v0 = 0.0886, 1e5, -2.0
    c = physics.damping_coefficient(k, e, m)
    v_out, _ = _bounce(k, c, m, v0)
    assert v_out / -v0 == pytest.approx(e, rel=1e-6)


def test_cutoff_releases_early_and_raises_restitution():
    # YADE's law clips tension: the bounce is more elastic than Eq. 6 says (measured: 0.902 for 0.9)
    m, k = 0.0886, 1e5
    c = physics.damping_coefficient(k, 0.9, m)
    v_out, _ = _bounce(k, c, m, -2.0, cutoff=True)
    assert 0.9 < v_out / 2.0 < 0.91


@pytest.mark.parametrize("e", [0.1, 0.9, 1.0])
def test_eq7_stiffness_limits_the_overlap(e):
    # Eq. 7 inverts the exact maximum overlap of the damped oscillator
    m, v0, r = 0.0886, -2.0, 0.0053
    k = physics.stiffness_for_overlap(m, v0, 0.01 * r, e)
    c = physics.damping_coefficient(k, e, m)
    _, overlap = _bounce(k, c, m, v0)
    assert overlap == pytest.approx(0.01 * r, rel=1e-6)


def test_normal_force_tail_and_cutoff():
    assert physics.normal_force(-1e-6, -1.0, 1e5, 10.0) == 0.0
    # receding fast at small overlap: tensile with the tail, zero with the cutoff
    assert physics.normal_force(1e-6, 1.0, 1e5, 10.0) == pytest.approx(1e5 * 1e-6 - 10.0)
    assert physics.normal_force(1e-6, 1.0, 1e5, 10.0, cutoff=True) == 0.0


def test_tangential_spring_then_coulomb_slip():
    f, xi = physics.tangential_force(0.0, 0.1, 1e-3, normal=10.0, stiffness=1e4, friction=0.5)
    assert f == pytest.approx(1.0) and xi == pytest.approx(1e-4)  # elastic: k_s xi < mu F_n
    f, xi = physics.tangential_force(xi, 1.0, 1e-3, normal=10.0, stiffness=1e4, friction=0.5)
    assert f == pytest.approx(5.0) and xi == pytest.approx(5e-4)  # slides at mu F_n, extension reset


def test_bond_for_tension_eq18():
    # k (a - l0) = T and k l0 = EA (EA referred to the unstretched length)
    k, l0 = physics.bond_for_tension(200.0, 1 / 24, 10.0)
    assert k * (1 / 24 - l0) == pytest.approx(10.0)
    assert k * l0 == pytest.approx(200.0)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, float("nan")])
def test_restitution_out_of_range_is_refused(bad):
    with pytest.raises(ParameterError, match="restitution"):
        physics.damping_coefficient(1e5, bad, 1.0)
