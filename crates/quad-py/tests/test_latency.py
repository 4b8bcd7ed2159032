"""Transport delays on Scenario and the stability margins from Python."""

import math

import numpy as np
import pytest

import quadctl


def test_delays_are_scenario_attributes_and_keywords():
    s = quadctl.Scenario.builtin("step-1m")
    assert (s.state_delay, s.command_delay) == (0.0, 0.0)
    s.state_delay, s.command_delay = 0.01, 0.005
    assert (s.copy().state_delay, s.copy().command_delay) == (0.01, 0.005)
    p = quadctl.Params.belkheiri2012()
    t = s.trajectory
    s2 = quadctl.Scenario("x", p, t, duration=1.0, command_delay=0.02)
    assert s2.command_delay == 0.02


def test_a_command_delay_shifts_the_rotor_speeds():
    s = quadctl.Scenario.builtin("step-1m")
    s.duration, s.record_rate = 1.0, 1000.0
    s.command_delay = 0.03
    r = quadctl.simulate(s, "lqr")
    # No motor lag: the speed at step k + 1 is the command held at k - 30.
    np.testing.assert_allclose(r.rotor_speeds[531:900], r.rotor_command[500:869], atol=1e-9)


@pytest.mark.parametrize("which", ["state", "command"])
@pytest.mark.parametrize("value", [-0.01, math.nan, math.inf])
def test_bad_delays_raise_delay_error_naming_them(which, value):
    s = quadctl.Scenario.builtin("step-1m")
    setattr(s, f"{which}_delay", value)
    with pytest.raises(quadctl.DelayError) as e:
        quadctl.simulate(s, "lqr")
    assert isinstance(e.value, ValueError)
    assert e.value.which == which
    assert e.value.value == value or (math.isnan(value) and math.isnan(e.value.value))


def test_first_order_margins_in_closed_form():
    # x' = x + u, u = -3 x sampled at T = 0.1 s: L(z) = k g / (z - p).
    a, b, k, t = 1.0, 1.0, 3.0, 0.1
    m = quadctl.loop_margins([[a]], [[b]], [[k]], 1 / t)
    p, g = math.exp(a * t), b * (math.exp(a * t) - 1) / a
    theta = math.acos((1 + p * p - (k * g) ** 2) / (2 * p))
    pm = math.pi - math.atan2(math.sin(theta), math.cos(theta) - p)
    ch = m["channels"][0]
    assert ch["phase_margin"] == pytest.approx(pm, abs=1e-9)
    assert ch["delay_margin"] == pytest.approx(pm / (theta / t), rel=1e-9)
    assert ch["gain_margin"] == pytest.approx((1 + p) / (k * g), rel=1e-9)


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf])
def test_bad_rates_raise_margin_error(rate):
    with pytest.raises(quadctl.MarginError) as e:
        quadctl.loop_margins([[1.0]], [[1.0]], [[3.0]], rate)
    assert e.value.kind == "bad_rate"
    with pytest.raises(quadctl.MarginError):
        quadctl.min_rate([[1.0]], [[1.0]], [[3.0]], rate)


def test_unstable_loops_and_bad_time_constants_are_refused():
    with pytest.raises(quadctl.MarginError) as e:
        quadctl.loop_margins([[1.0]], [[1.0]], [[0.5]], 100.0)
    assert e.value.kind == "unstable" and e.value.value > 1.0
    with pytest.raises(quadctl.MarginError) as e:
        quadctl.loop_margins([[0.0]], [[1.0]], [[1.0]], 100.0, motor_time_constant=-0.02)
    assert e.value.kind == "bad_time_constant" and e.value.value == -0.02
    with pytest.raises(ValueError):
        quadctl.loop_margins(np.eye(3), np.ones((3, 1)), np.ones((1, 3)), 100.0)


def test_hover_and_scenario_margins_agree():
    s = quadctl.Scenario.builtin("wind-gust")
    m = quadctl.scenario_margins(s, "lqr")
    assert [c["input"] for c in m["channels"]] == ["T", "tau_x", "tau_y", "tau_z"]
    assert 0.0 < m["delay_margin"] < 1.0
    assert m["min_rate"] < 1000.0
    assert quadctl.scenario_margins(s, "nmpc") is None
