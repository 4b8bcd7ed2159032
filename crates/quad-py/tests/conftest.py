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
