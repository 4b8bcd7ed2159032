"""``Nmpc(..., method="rti")``: the real-time iteration against IPOPT's
optimum and the gradient method's closed loop, and its refusals."""

import numpy as np
import pytest

import quadctl
from casadi_ocp import CasadiNmpc
from reference_model import NumpyModel

N = 20
TARGET = quadctl.Reference([1.0, 1.0, 1.0])


@pytest.fixture(scope="module")
def params():
    return quadctl.Params.belkheiri2012()


def closed_loop(params, mpc, seconds=4.0):
    """Step to (1, 1, 1) from hover at the origin: the controller at
    1 / dt, an independent numpy RK4 plant at 1 kHz. Returns the positions
    at the controller's samples."""
    model = NumpyModel(params)
    dt = mpc.dt
    sub = int(round(dt * 1000))
    x = np.zeros(12)
    pos = [x[:3].copy()]
    for k in range(int(round(seconds / dt))):
        u = mpc.update(k * dt, x, TARGET).wrench
        for _ in range(sub):
            x = model.rk4_step_wrench(x, u, 1e-3)
        pos.append(x[:3].copy())
    return np.array(pos)


def test_rti_converges_to_ipopts_optimum(params):
    """GIVEN the first OCP of the step, WHEN the Gauss-Newton SQP is
    iterated at the same initial state, THEN its simulated cost is IPOPT's
    optimum (tolerance 1e-12) to 1e-6 relative."""
    mpc = quadctl.Nmpc(params, N, method="rti", sqp_iterations=30, qp_iterations=20)
    ip = CasadiNmpc(
        params,
        mpc,
        "ipopt",
        {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": 0, "ipopt.max_iter": 3000, "ipopt.sb": "yes"},
    )
    cost, u_ip, _, stats = ip.solve(np.zeros(12), np.tile(TARGET.state_vector(), (N, 1)), warm=False)
    assert stats["success"], stats["return_status"]
    rep = mpc.solve(np.zeros(12), TARGET)
    assert rep["sqp_iterations"] == 30 and rep["stop"] == "converged"
    assert mpc.cost(mpc.inputs) == pytest.approx(cost, rel=1e-6)
    np.testing.assert_allclose(mpc.inputs, u_ip, atol=1e-3)


def test_rti_closed_loop_matches_the_gradient_method(params):
    """GIVEN the step to (1, 1, 1), WHEN flown by one real-time iteration
    per update and by the gradient method at its default cap, THEN the two
    position traces differ by less than 1 % of the gradient's tracking RMSE
    (RMS of the pointwise distance) and both settle."""
    grad = closed_loop(params, quadctl.Nmpc(params, N, terminal="stage"))
    rti = closed_loop(params, quadctl.Nmpc(params, N, terminal="stage", method="rti"))
    target = np.array([1.0, 1.0, 1.0])
    rmse_grad = np.sqrt(np.mean(np.sum((grad - target) ** 2, axis=1)))
    rmse_rti = np.sqrt(np.mean(np.sum((rti - target) ** 2, axis=1)))
    gap = np.sqrt(np.mean(np.sum((grad - rti) ** 2, axis=1)))
    assert gap < 0.01 * rmse_grad, (gap, rmse_grad)
    assert abs(rmse_rti / rmse_grad - 1) < 0.005, (rmse_rti, rmse_grad)
    assert np.linalg.norm(rti[-1] - target) < 0.02


def test_rti_interface(params):
    """Everything the gradient Nmpc offers works with the RTI or says why
    not."""
    mpc = quadctl.Nmpc(params, 10, quadctl.Trajectory.setpoint([1.0, 1.0, 1.0]), method="rti", qp_iterations=3)
    cmd = mpc.update(0.0, np.zeros(12), TARGET)
    assert cmd.achieved[0] > params.mass * params.gravity  # climbs
    lo, hi = mpc.bounds
    assert np.all(mpc.inputs >= lo - 1e-12) and np.all(mpc.inputs <= hi + 1e-12)
    assert mpc.predicted.shape == (11, 12)
    rep = mpc.report
    assert rep["sqp_iterations"] == 1 and 1 <= rep["iterations"] <= 3
    assert mpc.diagnostics["iterations"] == rep["iterations"]
    cfg = mpc.config
    assert cfg["method"] == "rti" and cfg["sqp_iterations"] == 1 and cfg["qp_iterations"] == 3
    np.testing.assert_allclose(mpc.terminal_weight, quadctl.Nmpc(params, 10).terminal_weight)
    # The exact gradient of the same cost, against central differences.
    mpc.set_problem(np.zeros(12), TARGET)
    u0 = np.tile(mpc.hover_input, (10, 1)) + 0.01
    j, g = mpc.cost_and_gradient(u0)
    assert j == pytest.approx(mpc.cost(u0))
    e = np.zeros((10, 4))
    e[3, 1] = 1e-6
    assert g[3, 1] == pytest.approx((mpc.cost(u0 + e) - mpc.cost(u0 - e)) / 2e-6, rel=1e-5)
    mpc.set_inputs(u0)
    np.testing.assert_allclose(mpc.inputs, u0)
    # Warm start off: the same answer as a fresh controller's.
    a = mpc.solve(np.zeros(12), TARGET, warm_start=False)
    b = quadctl.Nmpc(params, 10, method="rti", qp_iterations=3).solve(np.zeros(12), TARGET)
    assert a["cost_after"] == pytest.approx(b["cost_after"], rel=1e-12)
    with pytest.raises(ValueError, match="preconditioner"):
        mpc.scaling


def test_rti_refuses_bad_options(params):
    with pytest.raises(ValueError, match="sqp_iterations must be at least 1"):
        quadctl.Nmpc(params, 10, method="rti", sqp_iterations=0)
    with pytest.raises(ValueError, match="qp_iterations must be at least 1"):
        quadctl.Nmpc(params, 10, method="rti", qp_iterations=0)
    with pytest.raises(OverflowError):
        quadctl.Nmpc(params, 10, method="rti", qp_iterations=-1)
    with pytest.raises(ValueError, match="max_iterations applies to the gradient methods"):
        quadctl.Nmpc(params, 10, method="rti", max_iterations=5)
    with pytest.raises(ValueError, match="apply to method=\"rti\" only"):
        quadctl.Nmpc(params, 10, qp_iterations=5)
    with pytest.raises(ValueError, match="or \"rti\", got \"sqp\""):
        quadctl.Nmpc(params, 10, method="sqp")
    with pytest.raises(ValueError, match="horizon must be one of"):
        quadctl.Nmpc(params, 7, method="rti")
    with pytest.raises(ValueError, match="NaN or infinity"):
        quadctl.Nmpc(params, 10, method="rti").solve(np.full(12, np.nan), TARGET)


def test_qp_error_is_typed(params):
    """GIVEN a position so far out (1e308 m) that the QP's state-cost
    gradient overflows, WHEN the RTI solves, THEN it raises
    quadctl.QpError (an ArithmeticError) naming the datum and the stage."""
    assert issubclass(quadctl.QpError, ArithmeticError)
    mpc = quadctl.Nmpc(params, 10, method="rti")
    x = np.zeros(12)
    x[0] = 1e308
    with pytest.raises(quadctl.QpError, match="not finite") as e:
        mpc.solve(x, TARGET)
    assert (e.value.kind, e.value.stage, e.value.what) == ("non_finite", 0, "state cost")
