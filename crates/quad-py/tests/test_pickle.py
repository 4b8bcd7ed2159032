"""Pickling Scenario, Params and Trajectory: what sends a customized
scenario to the workers of a process pool, Ray or Dask. A copy must fly
the same bits as the original."""

import copy
import pickle

import numpy as np
import pytest

import quadctl
from conftest import customized_scenario

ATTRS = [
    "name", "description", "plant", "believed", "duration", "plant_rate",
    "controller_rate", "record_rate", "motor_time_constant", "noise", "fault", "stuck",
    "sensor_faults", "estimation", "settle", "floor", "max_distance", "state_delay",
    "command_delay", "seed", "tuning", "controllers",
]
SERIES = ["t", "state", "measured", "reference", "applied", "rotor_command", "rotor_speeds", "wind"]


def same_run(a, b):
    """Two results with every series equal bit for bit (NaN included)."""
    assert a.end == b.end and a.error == b.error and a.steps == b.steps
    for k in SERIES:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), k


def roundtrip(obj):
    return pickle.loads(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))


def test_params_and_trajectories_pickle_exactly():
    for p in [quadctl.Params.belkheiri2012(), quadctl.Params.beniak2016_hoverable(),
              quadctl.Params.belkheiri2012_with_drag().replace(mass=1.3, gravity=9.7)]:
        q = roundtrip(p)
        assert q == p and repr(q) == repr(p)
    ts = np.linspace(0.0, 12.0, 97)
    trajectories = [
        quadctl.Trajectory.setpoint([1, 2, 3], yaw=0.3),
        quadctl.Trajectory.steps([(0, [0, 0, 1]), (2.0, [1, 0, 1], 0.5)], end_time=4.0),
        quadctl.Trajectory.min_jerk([(0, [0, 0, 0]), (3.0, [1, 1, 1], 0.2)]),
        quadctl.Trajectory.circle([0, 0, 1], 2.0, 0.5, "yz", reverse=True, ramp=1.0),
        quadctl.Trajectory.lemniscate([0, 0, 1], 1.0, 0.5, 8.0, initial_phase=0.1),
        quadctl.Trajectory.flip([0, 0, 2], 1.0, beta=-0.5, heading=0.3),
        quadctl.Trajectory.belkheiri_steps(),
        quadctl.Trajectory.belkheiri_smooth(),
        quadctl.Trajectory.beniak_circle(True, lift_off=0.15),
        quadctl.Trajectory.beniak_eight(),
        quadctl.Scenario.builtin("belkheiri-steps").trajectory,
    ]
    for t in trajectories:
        u = roundtrip(t)
        assert repr(u) == repr(t) and u.name == t.name and u.duration == t.duration
        a, b = t.sample_many(ts), u.sample_many(ts)
        assert all(a[k].tobytes() == b[k].tobytes() for k in a), repr(t)


@pytest.mark.parametrize("make", ["builtin", "customized", "constructed"])
def test_a_pickled_scenario_flies_the_same_bits(make):
    if make == "builtin":
        s = quadctl.Scenario.builtin("belkheiri-steps")
        s.duration = 2.0
    elif make == "customized":
        s = customized_scenario()
    else:
        s = quadctl.Scenario(
            "mine", quadctl.Params.beniak2016_hoverable(),
            quadctl.Trajectory.min_jerk([(0, [0, 0, 1]), (1.0, [0.5, 0, 1.2], 0.3)]),
            quadctl.state_at_rest([0, 0, 1]), 1.5, believed=quadctl.Params.beniak2016_hoverable(),
            controller_rate=200.0, record_rate=50.0, wind=[0.3, 0, 0],
            noise={"position": 0.01, "rates": 0.002}, stuck=(2, 1.2, None), settle=True,
            seed=9, tuning="beniak",
        )
    for c in [roundtrip(s), copy.deepcopy(s), pickle.loads(pickle.dumps(s, protocol=2))]:
        assert type(c) is quadctl.Scenario and repr(c) == repr(s)
        for k in ATTRS:
            assert getattr(c, k) == getattr(s, k), k
        assert c.initial.tobytes() == s.initial.tobytes()
        assert c.wind.tobytes() == s.wind.tobytes()
        same_run(quadctl.simulate(c, "lqr"), quadctl.simulate(s, "lqr"))
    # A copy is independent of the original.
    c = roundtrip(s)
    c.seed += 1
    assert c.seed != s.seed


def test_the_customized_scenario_is_really_customized():
    # Guard against a copy that only looks right because nothing changed:
    # the customized scenario does not fly as the shipped one.
    s, base = customized_scenario(), quadctl.Scenario.builtin("step-1m")
    base.duration = s.duration
    a, b = quadctl.simulate(s, "lqr"), quadctl.simulate(base, "lqr")
    assert a.state.tobytes() != b.state.tobytes()
    assert s.estimation == ("ekf", "mocap") and s.noise is not None
