"""Shared fixtures and Hypothesis settings for the quadctl tests."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import quadctl

# Deterministic in CI (same examples every run); QUADCTL_HYPOTHESIS=dev
# explores new ones and QUADCTL_HYPOTHESIS_EXAMPLES sets how many.
settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=int(os.environ.get("QUADCTL_HYPOTHESIS_EXAMPLES", "60")),
    suppress_health_check=[HealthCheck.too_slow],
    print_blob=True,
)
settings.register_profile("dev", deadline=None, max_examples=300, database=None)
settings.load_profile(os.environ.get("QUADCTL_HYPOTHESIS", "ci"))

# The thesis's and Belkheiri's LQR weights (quad_control::lqr::LqrWeights).
THESIS_Q = np.diag([10.0, 10, 30, 0, 0, 0, 10, 10, 10, 0, 0, 0])
THESIS_R = np.eye(4)
BELKHEIRI_Q = 0.1 * np.eye(12)
BELKHEIRI_R = np.diag([0.1, 10.0, 100.0, 10.0])


@pytest.fixture
def belkheiri():
    return quadctl.Params.belkheiri2012()


@pytest.fixture
def beniak():
    return quadctl.Params.beniak2016_hoverable()


AIRFRAMES = {
    "belkheiri2012": quadctl.Params.belkheiri2012,
    "belkheiri2012_with_drag": quadctl.Params.belkheiri2012_with_drag,
    "beniak2016_hoverable": quadctl.Params.beniak2016_hoverable,
}


def customized_scenario():
    """A shipped scenario changed through every kind of attribute Python
    offers (airframes, trajectory, wind, noise, estimation, faults,
    delays, envelope, seed): what pickling must carry to the workers."""
    s = quadctl.Scenario.builtin("step-1m")
    s.name = "step-1m-custom"
    s.duration = 1.0
    s.plant = s.plant.replace(mass=1.1, com=[0.002, -0.001, 0.0])
    s.believed = quadctl.Params.belkheiri2012_with_drag()
    s.trajectory = quadctl.Trajectory.circle([0, 0, 1], 0.3, 1.5, "xz", initial_phase=0.2, ramp=0.3)
    s.initial = quadctl.state_at_rest([0.1, -0.1, 0.9], yaw=0.05)
    s.wind = [0.4, -0.2, 0.1]
    s.noise = "typical"
    s.estimation = "ekf"
    s.fault = (1, 0.6, 0.9)
    s.sensor_faults = [(0.3, 0.02, "stale")]
    s.settle = None
    s.floor = -5.0
    s.max_distance = 20.0
    s.state_delay = 0.002
    s.command_delay = 0.001
    s.motor_time_constant = 0.02
    s.seed = 12345
    return s
