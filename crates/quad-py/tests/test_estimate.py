"""The disturbance observer and the hover-thrust estimator through
quadctl: convergence on a simulated plant against the disturbance and the
hover thrust put into it, and bad input raising ParameterError naming the
value."""

import math

import numpy as np
import pytest

import quadctl

P = quadctl.Params.belkheiri2012()
DT = 0.01


def hover_run(observer, push, steps):
    """The plant at trim rotor speeds under ``push``, ``steps`` of DT, with
    ``observer`` fed every step; returns the estimates after each step."""
    w = P.hover()
    x = np.zeros(12)
    out = []
    for _ in range(steps):
        x1 = quadctl.plant_step(P, x, w, w, DT, push)[0]
        est = observer.update(DT, x, x1, P.hover_wrench, P.rotor_momentum(w))
        out.append(np.concatenate([est.force, est.torque]))
        x = x1
    return np.array(out)


def test_observer_converges_on_a_constant_force_and_torque():
    # GIVEN a constant external force and torque on the hovering vehicle
    force = np.array([0.3, -0.2, 0.5])
    torque = np.array([2e-3, -1e-3, 5e-4])
    push = quadctl.Disturbance(force=force, torque=torque)
    obs = quadctl.DisturbanceObserver(P)
    assert obs.config["force_bandwidth"] == 10.0
    # WHEN observed for 1.5 s (15 time constants of 10 rad/s)
    est = hover_run(obs, push, 150)
    # THEN the estimate is the disturbance put in
    np.testing.assert_allclose(obs.force, force, atol=1e-4)
    np.testing.assert_allclose(obs.torque, torque, atol=1e-6)
    # and after one time constant (10 steps) it has covered 1 - 1/e of the
    # way: the first-order law F' = K (F - F^) sampled exactly.
    np.testing.assert_allclose(est[9, :3], (1 - math.exp(-1)) * force, rtol=2e-3)
    obs.reset()
    np.testing.assert_array_equal(obs.force, np.zeros(3))


def test_observer_sees_a_heavier_plant_as_a_downward_force():
    # The observer believes 1 kg; the plant weighs 1.25 kg at the same
    # rotor speeds and falls with a_z = m g / 1.25 kg - g: the believed
    # model expects no acceleration, so the force is m a_z
    # (= -(m_true - m) (g + a_z), the module's formula).
    heavy = P.replace(mass=1.25)
    obs = quadctl.DisturbanceObserver(P)
    w = P.hover()
    x = np.zeros(12)
    for _ in range(150):
        x1 = quadctl.plant_step(heavy, x, w, w, DT)[0]
        obs.update(DT, x, x1, P.hover_wrench)
        x = x1
    a_z = P.mass * P.gravity / heavy.mass - P.gravity
    np.testing.assert_allclose(obs.force, [0.0, 0.0, P.mass * a_z], atol=1e-4)
    assert P.mass * a_z == pytest.approx(-(heavy.mass - P.mass) * (P.gravity + a_z))


def test_hover_thrust_estimator_converges_to_the_heavier_weight():
    # GIVEN a plant 25 % heavier than the airframe the filter starts from
    # (its first guess m g = 9.81 N) flown with a thrust varying about the
    # true hover thrust
    heavy = P.replace(mass=1.25)
    truth = heavy.mass * heavy.gravity
    hte = quadctl.HoverThrustEstimator(P)
    assert hte.hover_thrust == pytest.approx(P.mass * P.gravity)
    rng = np.random.default_rng(3)
    x = np.zeros(12)
    x[2] = 10.0
    for k in range(3000):
        thrust = truth * (1.0 + 0.1 * math.sin(2.0 * k * DT))
        # Equal speeds giving that thrust (k_thrust of every rotor 54.2e-6).
        w = np.full(4, math.sqrt(thrust / (4 * 54.2e-6)))
        x1 = quadctl.plant_step(heavy, x, w, w, DT)[0]
        # WHEN the measured vertical acceleration (with 0.3 m/s^2 noise) and
        # the vertical thrust are fused
        acc_z = (x1[5] - x[5]) / DT + 0.3 * rng.standard_normal()
        hte.predict(DT)
        hte.fuse(acc_z, thrust)
        x = x1
    # THEN the estimate is the true hover thrust (1 % of it)
    assert abs(hte.hover_thrust - truth) < 0.01 * truth, (hte.hover_thrust, truth)
    assert 0.0 < hte.variance < 1.0
    hte.reset()
    assert hte.hover_thrust == pytest.approx(P.mass * P.gravity)


def test_hover_thrust_gate_rejects_an_outlier():
    hte = quadctl.HoverThrustEstimator()
    hte.predict(DT)
    status = hte.fuse(500.0, 0.5)
    assert not status["fused"] and status["test_ratio"] > 1.0
    assert hte.hover_thrust == 0.5


@pytest.mark.parametrize(
    "make, name, value",
    [
        (lambda: quadctl.DisturbanceObserver(P, force_bandwidth=-1.0), "force_bandwidth", -1.0),
        (lambda: quadctl.DisturbanceObserver(P, max_torque=0.0), "max_torque", 0.0),
        (lambda: quadctl.DisturbanceObserver(P, torque_bandwidth=math.inf), "torque_bandwidth", math.inf),
        (lambda: quadctl.HoverThrustEstimator(gate=-3.0), "gate", -3.0),
        (lambda: quadctl.HoverThrustEstimator(initial=0.95), "initial", 0.95),
        (lambda: quadctl.HoverThrustEstimator().predict(-0.01), "dt", -0.01),
        (lambda: quadctl.DisturbanceObserver(P).update(0.0, np.zeros(12), np.zeros(12), P.hover_wrench), "dt", 0.0),
    ],
)
def test_bad_numbers_raise_parameter_error_naming_the_value(make, name, value):
    with pytest.raises(quadctl.ParameterError) as e:
        make()
    assert e.value.name == name and e.value.value == value
    assert f"{name} = {value:g}" in str(e.value)
    assert isinstance(e.value, ValueError)


def test_nan_and_wrong_shapes_are_refused_without_changing_the_estimate():
    hte = quadctl.HoverThrustEstimator()
    with pytest.raises(quadctl.ParameterError) as e:
        hte.predict(math.nan)
    assert e.value.name == "dt" and math.isnan(e.value.value)
    with pytest.raises(ValueError, match="NaN or infinity"):
        hte.fuse(math.nan, 0.5)
    assert hte.hover_thrust == 0.5
    obs = quadctl.DisturbanceObserver(P)
    bad = np.zeros(12)
    bad[4] = math.nan
    with pytest.raises(ValueError, match="state contains NaN"):
        obs.update(DT, np.zeros(12), bad, P.hover_wrench)
    with pytest.raises(ValueError, match=r"x_to must have shape \(12,\)"):
        obs.update(DT, np.zeros(12), np.zeros(11), P.hover_wrench)
    with pytest.raises(ValueError, match=r"wrench must have shape \(4,\)"):
        obs.update(DT, np.zeros(12), np.zeros(12), [9.81])
    np.testing.assert_array_equal(obs.force, np.zeros(3))
