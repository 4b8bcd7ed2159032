"""Controllers: LQR gains against python-control, the controller objects,
the allocator, trajectories."""

import control
import numpy as np
import pytest

import quadctl
from conftest import BELKHEIRI_Q, BELKHEIRI_R, THESIS_Q, THESIS_R

WEIGHTS = {"thesis": (THESIS_Q, THESIS_R), "belkheiri": (BELKHEIRI_Q, BELKHEIRI_R)}
FRAMES = ["belkheiri2012", "beniak2016_hoverable", "belkheiri2012_with_drag"]


def rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("weights", sorted(WEIGHTS))
def test_lqr_gain_matches_python_control(frame, weights):
    p = getattr(quadctl.Params, frame)()
    q, r = WEIGHTS[weights]
    a, b, _ = quadctl.hover_linearization(p)
    k_ref, s_ref, e_ref = control.lqr(a, b, q, r)
    c = quadctl.Lqr(p, weights=weights)
    err = rel(c.gain, k_ref)
    print(f"{frame}/{weights}: |K - K_control| / |K| = {err:.1e}")
    assert err < 1e-8
    assert c.care_residual < 1e-12
    # Explicit Q, R give the same controller as the preset name.
    np.testing.assert_array_equal(quadctl.Lqr(p, q, r).gain, c.gain)
    k, s = quadctl.lqr(a, b, q, r)
    assert rel(s, s_ref) < 1e-8
    # Same closed-loop spectrum (python-control reports it in float32 here).
    for e in np.linalg.eigvals(a - b @ k):
        assert e.real < 0
        assert np.abs(e_ref - e).min() < 1e-5 * max(1.0, abs(e))


SUBSYSTEMS = [([0, 3, 7, 10], 2), ([1, 4, 6, 9], 1), ([2, 5], 0), ([8, 11], 3)]


@pytest.mark.parametrize("weights", sorted(WEIGHTS))
def test_decentralized_lqr_matches_python_control_per_subsystem(weights):
    p = quadctl.Params.belkheiri2012()
    q, r = WEIGHTS[weights]
    a, b, _ = quadctl.hover_linearization(p)
    k = quadctl.DecentralizedLqr(p, weights=weights).gain
    want = np.zeros((4, 12))
    for idx, u in SUBSYSTEMS:
        ks, _, _ = control.lqr(a[np.ix_(idx, idx)], b[idx, u : u + 1], q[np.ix_(idx, idx)], r[u : u + 1, u : u + 1])
        want[u, idx] = ks[0]
    assert rel(k, want) < 1e-8
    # On the symmetric airframe with diagonal weights the subsystems are
    # exactly the blocks of the centralized problem.
    assert rel(k, quadctl.Lqr(p, weights=weights).gain) < 1e-8


def test_feedback_linearization_gains_match_python_control():
    p = quadctl.Params.belkheiri2012()
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    c = quadctl.FlLqr(p)  # Belkheiri Table II
    g = c.gains
    for i, (qp, qv) in enumerate([(10, 10)] * 3 + [(100, 100)] * 3):
        k, _, _ = control.lqr(a, b, np.diag([qp, qv]), np.eye(1))
        np.testing.assert_allclose(g[i], k[0], rtol=1e-10)
    np.testing.assert_allclose(g[0], [np.sqrt(10), np.sqrt(10 + 2 * np.sqrt(10))], rtol=1e-12)
    np.testing.assert_allclose(g[3], [10.0, 10.954], atol=1e-3)
    w = np.array([[4.0, 1.0, 2.0]] * 6)
    g2 = quadctl.FlLqr(p, weights=w).gains
    k, _, _ = control.lqr(a, b, np.diag([4.0, 1.0]), 2.0 * np.eye(1))
    np.testing.assert_allclose(g2[2], k[0], rtol=1e-10)
    np.testing.assert_array_equal(quadctl.FlLqr(p, [[5.0, 10.0]] * 6).gains, [[5.0, 10.0]] * 6)
    agile = quadctl.FlLqr(p, "agile").gains
    k, _, _ = control.lqr(a, b, np.diag([1e4, 100.0]), np.eye(1))
    np.testing.assert_allclose(agile[3], k[0], rtol=1e-10)
    np.testing.assert_allclose(agile[0], g[0], rtol=1e-12)


def all_controllers(p):
    return [
        quadctl.Lqr(p),
        quadctl.DecentralizedLqr(p),
        quadctl.FlLqr(p),
        quadctl.InverseDynamics(p),
        quadctl.Nmpc(p, 10),
    ]


def test_every_controller_holds_hover_at_the_set_point(belkheiri):
    x = quadctl.state_at_rest([0.0, 0.0, 1.0])
    for c in all_controllers(belkheiri):
        assert isinstance(c, quadctl.Controller)
        cmd = c.update(0.0, x, [0.0, 0.0, 1.0])
        np.testing.assert_allclose(cmd.achieved, [9.81, 0, 0, 0], atol=1e-6, err_msg=c.name)
        np.testing.assert_allclose(cmd.rotor_speeds, belkheiri.hover(), rtol=1e-6, err_msg=c.name)
        assert not cmd.limits.any
        assert set(c.diagnostics) >= {"iterations", "cost_after"}
        c.reset()


def test_controllers_are_stateful_and_step_towards_the_reference(belkheiri):
    """Closing the loop from Python: every controller brings the vehicle
    towards a set point 0.5 m away."""
    target = quadctl.Reference([0.5, 0.0, 1.0])
    for c in all_controllers(belkheiri):
        x = quadctl.state_at_rest([0.0, 0.0, 1.0])
        dt = 0.01
        for k in range(300):
            cmd = c.update(k * dt, x, target)
            x = quadctl.rk4_step(belkheiri, x, cmd.rotor_speeds, dt)
        assert abs(x[0] - 0.5) < 0.1, (c.name, x[:3])
        assert abs(x[2] - 1.0) < 0.1, (c.name, x[:3])


def test_controller_errors(belkheiri):
    c = quadctl.Lqr(belkheiri)
    with pytest.raises(ValueError, match=r"state must have shape \(12,\)"):
        c.update(0.0, np.zeros(3))
    with pytest.raises(ValueError, match="reference must be a quadctl.Reference or a position"):
        c.update(0.0, np.zeros(12), [1.0, 2.0])
    with pytest.raises(ValueError, match="state contains NaN"):
        c.update(0.0, np.full(12, np.nan))
    with pytest.raises(ValueError, match="hover infeasible"):
        quadctl.Lqr(quadctl.Params.beniak2016())
    with pytest.raises(quadctl.CareError) as info:
        quadctl.Lqr(belkheiri, R=-np.eye(4))
    assert info.value.kind == "r_not_positive_definite"
    with pytest.raises(ValueError, match="weights must be"):
        quadctl.Lqr(belkheiri, weights="mine")
    with pytest.raises(ValueError, match=r"Q must have shape \(12, 12\)"):
        quadctl.Lqr(belkheiri, Q=np.eye(4))
    with pytest.raises(ValueError, match="max_tilt"):
        quadctl.FlLqr(belkheiri, max_tilt=2.0)
    with pytest.raises(ValueError, match="gains must be positive"):
        quadctl.InverseDynamics(belkheiri, c1=-1.0)
    with pytest.raises(TypeError):
        quadctl.Controller()


def test_allocator(belkheiri):
    a = quadctl.Allocator(belkheiri)
    trim = belkheiri.hover()
    out = a.allocate(belkheiri.hover_wrench)
    np.testing.assert_allclose(out.rotor_speeds, trim, rtol=1e-12)
    assert not out.limits and out.roll_pitch_scale == 1.0
    w = belkheiri.wrench(trim * [1.1, 0.9, 1.05, 0.95])
    np.testing.assert_allclose(quadctl.allocate(belkheiri, w).achieved, w, rtol=1e-9)
    big = a.allocate([9.81, 0.0, 0.0, 5.0])
    assert big.limits.yaw_scaled and np.all(big.rotor_speeds <= 400.0)
    with pytest.raises(ValueError, match="wrench contains NaN"):
        a.allocate([np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"wrench must have shape \(4,\)"):
        a.allocate([1.0, 2.0])


def test_trajectories():
    c = quadctl.Trajectory.circle([0, 0, 1], 2.0, 0.5, ramp=3.0)
    r = c.sample(10.0)
    assert np.linalg.norm(r.velocity) == pytest.approx(1.0)
    assert c.duration is None and c.name == "circle"
    s = c.sample_many(np.linspace(0, 20, 101))
    assert s["position"].shape == (101, 3) and s["yaw"].shape == (101,)
    np.testing.assert_allclose(np.linalg.norm(s["position"][:, :2], axis=1), 2.0, rtol=1e-12)
    steps = quadctl.Trajectory.steps([(0.0, [0, 0, 1]), (1.0, [1, 0, 1], 0.5)], end_time=3.0)
    assert steps.sample(2.0).position.tolist() == [1.0, 0.0, 1.0] and steps.sample(2.0).yaw == 0.5
    assert steps.duration == 3.0
    mj = quadctl.Trajectory.min_jerk([(0, [0, 0, 0]), (2, [1, 0, 0])])
    assert mj.sample(1.0).position[0] == pytest.approx(0.5)
    for t in (
        quadctl.Trajectory.setpoint([0, 0, 1]),
        quadctl.Trajectory.lemniscate([0, 0, 1], 1.0, 0.5, 8.0, "xz"),
        quadctl.Trajectory.belkheiri_steps(),
        quadctl.Trajectory.belkheiri_smooth(),
        quadctl.Trajectory.beniak_circle(),
        quadctl.Trajectory.beniak_eight(smooth=True),
    ):
        assert np.all(np.isfinite(t.sample(1.0).position)), t
    # Beniak's published circle has a velocity jump at t_s, the smoothed one not.
    ts = quadctl.Trajectory.beniak_lap_end() - 5.0
    pub = quadctl.Trajectory.beniak_circle()
    assert pub.sample(ts).velocity[2] == pytest.approx(2 * pub.sample(ts - 1e-6).velocity[2])
    sm = quadctl.Trajectory.beniak_circle(smooth=True)
    assert np.linalg.norm(sm.sample(ts + 1e-6).velocity - sm.sample(ts - 1e-6).velocity) < 1e-4
    with pytest.raises(ValueError, match="radius"):
        quadctl.Trajectory.circle([0, 0, 0], -1.0, 0.5)
    with pytest.raises(ValueError, match="increase strictly"):
        quadctl.Trajectory.steps([(1.0, [0, 0, 0]), (0.5, [1, 0, 0])])
    with pytest.raises(ValueError, match="capacity is 64"):
        quadctl.Trajectory.min_jerk([(float(i), [0, 0, 0]) for i in range(65)])
    with pytest.raises(ValueError, match="non-finite time"):
        c.sample(float("nan"))
    with pytest.raises(ValueError, match="plane"):
        quadctl.Trajectory.circle([0, 0, 0], 1.0, 0.5, "xw")


def test_flip_trajectory():
    f = quadctl.Trajectory.flip([0, 0, 2], 1.0)
    assert f.name == "flip" and f.duration == pytest.approx(3.0)
    for t in (0.0, 0.99):
        r = f.sample(t)
        assert r.position.tolist() == [0.0, 0.0, 2.0] and not r.velocity.any()
    # The roll enters at the climb speed g (1 - I) / 2, I the mean of
    # cos(2 pi s(u)) over the septic smoothstep s, and leaves at its opposite.
    u = np.linspace(0.0, 1.0, 200_001)
    s = u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
    i = np.trapezoid(np.cos(2 * np.pi * s), u)
    assert f.sample(1.5).velocity[2] == pytest.approx(9.81 * (1 - i) / 2, rel=1e-9)
    assert f.sample(2.5 - 1e-12).velocity[2] == pytest.approx(-9.81 * (1 - i) / 2, rel=1e-9)
    # The sampled position is the double integral of the sampled acceleration.
    t = np.linspace(0.0, 4.0, 40_001)
    d = f.sample_many(t)
    v = d["velocity"][0] + np.concatenate(
        [np.zeros((1, 3)), np.cumsum((d["acceleration"][1:] + d["acceleration"][:-1]) / 2, axis=0) * 1e-4]
    )
    np.testing.assert_allclose(v, d["velocity"], atol=1e-6)
    p = d["position"][0] + np.concatenate(
        [np.zeros((1, 3)), np.cumsum((d["velocity"][1:] + d["velocity"][:-1]) / 2, axis=0) * 1e-4]
    )
    np.testing.assert_allclose(p, d["position"], atol=1e-6)
    # Upside down half way, back at 2 m at the end, drifted 0.35 m along -y.
    assert d["acceleration"][20_000, 2] == pytest.approx(-1.3 * 9.81)
    end = f.sample(3.0).position
    assert end[2] == pytest.approx(2.0, abs=1e-12) and end[1] == pytest.approx(-0.3487, abs=1e-4)
    about_y = quadctl.Trajectory.flip([0, 0, 2], 1.0, heading=np.pi / 2)
    assert about_y.sample(3.0).position[0] == pytest.approx(0.3487, abs=1e-4)
    assert about_y.sample(2.0).yaw == pytest.approx(np.pi / 2)
    for bad, match in (
        (dict(flip_time=0.0), "flip time"),
        (dict(climb_time=-1.0), "climb time"),
        (dict(beta=-1.0), "beta"),
        (dict(beta=0.2), "beta"),
        (dict(heading=float("nan")), "heading"),
        (dict(gravity=0.0), "gravity"),
    ):
        with pytest.raises(ValueError, match=match):
            quadctl.Trajectory.flip([0, 0, 2], **bad)
    with pytest.raises(ValueError, match="start time"):
        quadctl.Trajectory.flip([0, 0, 2], -1.0)
    with pytest.raises(ValueError, match="start"):
        quadctl.Trajectory.flip([0, float("inf"), 2])


def test_time_varying_lqr():
    p = quadctl.Params.beniak2016_hoverable()
    circle = quadctl.Trajectory.beniak_circle(smooth=True)
    c = quadctl.TvLqr(p, circle, quadctl.state_at_rest([0.0, 0.0, -1.0]), horizon=2.0, max_iterations=3)
    rep = c.report
    phi = rep["functional"]
    assert all(b <= a for a, b in zip(phi, phi[1:])) and len(phi) == rep["accepted"] + 1
    assert rep["stop"] in {"converged", "no_predicted_decrease", "line_search_failed", "iteration_cap"}
    n = round(c.horizon / c.control_period)
    assert c.gains.shape == (n, 4, 12) and c.nominal_states.shape == (n, 12) and c.nominal_wrenches.shape == (n, 4)
    assert c.control_period == 0.005 and c.name == "tvlqr"
    cmd = c.update(0.0, c.nominal_states[0], None)
    np.testing.assert_allclose(cmd.wrench, c.nominal_wrenches[0], rtol=1e-12)
    with pytest.raises(ValueError, match="outside the synthesized horizon"):
        c.update(c.horizon + 1.0, c.nominal_states[0])
    # Flown by the simulator at its design rate, it follows the plan.
    s = quadctl.Scenario("circle", p, circle, quadctl.state_at_rest([0.0, 0.0, -1.0]), 1.9, controller_rate=200.0)
    r = quadctl.simulate(s, c)
    assert r.completed, r.error
    assert r.metrics["distance_rms"] < 0.1
    with pytest.raises(ValueError, match=r"Q must have shape \(12,\)"):
        quadctl.TvLqr(p, circle, horizon=1.0, Q=np.eye(3))


def test_supervisor_moves_its_controllers_and_falls_back(belkheiri):
    primary = quadctl.Nmpc(belkheiri, 10)
    fallback = quadctl.Lqr(belkheiri)
    sup = quadctl.Supervisor(belkheiri, primary, fallback, dwell=0.5)
    assert sup.status == {"active": "primary", "switches": 0, "last_switch": None, "held": 0}
    x = quadctl.state_at_rest([0.0, 0.0, 1.0])
    cmd = sup.update(0.0, x, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(cmd.achieved, [9.81, 0, 0, 0], atol=1e-6)
    tilted = x.copy()
    tilted[6] = 1.2
    sup.update(0.01, tilted)
    st = sup.status
    assert st["active"] == "fallback" and st["switches"] == 1 and st["last_switch"] == (0.01, "tilt envelope")
    # A NaN estimate shortly after is answered with the last good command,
    # a later one raises.
    glitch = x.copy()
    glitch[3] = np.nan
    held = sup.update(0.02, glitch)
    assert np.all(np.isfinite(held.rotor_speeds)) and sup.status["held"] == 1
    with pytest.raises(ValueError, match="state"):
        sup.update(0.5, glitch)
    with pytest.raises(ValueError, match="max_hold"):
        quadctl.Supervisor(belkheiri, quadctl.Lqr(belkheiri), quadctl.Lqr(belkheiri), max_hold=-1.0)
    # The objects passed in were moved into the supervisor.
    with pytest.raises(ValueError, match="moved into a Supervisor"):
        primary.update(0.0, x)
    with pytest.raises(ValueError, match="moved into a Supervisor"):
        _ = primary.inputs
    with pytest.raises(ValueError, match="already moved"):
        quadctl.Supervisor(belkheiri, primary, quadctl.Lqr(belkheiri))
    c = quadctl.Lqr(belkheiri)
    with pytest.raises(ValueError, match="different objects"):
        quadctl.Supervisor(belkheiri, c, c)
    with pytest.raises(ValueError, match="recover_tilt"):
        quadctl.Supervisor(belkheiri, quadctl.Lqr(belkheiri), c, recover_tilt=2.0)
    assert c.update(0.0, x).rotor_speeds.shape == (4,)  # a failed construction moves nothing
    # It flies in the simulator like any controller.
    s = quadctl.Scenario.builtin("hover-recovery")
    s.duration = 2.0
    s.controller_rate = 100.0
    r = quadctl.simulate(s, quadctl.Supervisor(s.believed, quadctl.Nmpc(s.believed, 20), quadctl.Lqr(s.believed)))
    assert r.completed, r.error
