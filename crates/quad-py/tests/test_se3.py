"""The SO(3) controllers from Python: the geometric controller against an
independent implementation of the same law, rotorpy's ``SE3Control``
(rotorpy 3.0.0, ``rotorpy/controllers/quadrotor_control.py``), and the
P/PID cascade's loop rates.

rotorpy's law is ``F = m(-kp_pos e_x - kd_pos e_v + a_d + g e3)``,
``u1 = F . R e3``, ``R_des`` from ``F`` and the yaw,
``e_R = 1/2 vee(R_des' R - R' R_des)``, ``u2 = J(-kp_att e_R - kd_att (W -
[0, 0, yaw_dot])) + W x J W``: ours with uniform attitude gains, the
paper's error and no lift floor (``attitude_error="paper"``,
``min_lift=None``). rotorpy takes the yaw rate as a body rate and has no
jerk or snap feed-forward (its comment: "this is oversimplified"), so the
flat outputs here have zero jerk, snap and yaw rate, where the two laws
are the same; the feed-forward itself is checked against finite
differences in quad-control's own tests (``flatness.rs``).
"""

import warnings

import numpy as np
import pytest

import quadctl

rotorpy_control = pytest.importorskip("rotorpy.controllers.quadrotor_control")
from scipy.spatial.transform import Rotation  # noqa: E402

CASES = 1000


def rotorpy_se3(p, kp_pos, kd_pos, kp_att, kd_att):
    """rotorpy's SE3Control for the airframe ``p`` (mass, inertia, gravity)."""
    from rotorpy.vehicles.hummingbird_params import quad_params

    q = dict(quad_params)
    J = p.inertia
    q.update(
        mass=p.mass,
        Ixx=J[0, 0],
        Iyy=J[1, 1],
        Izz=J[2, 2],
        Ixy=J[0, 1],
        Ixz=J[0, 2],
        Iyz=J[1, 2],
        kp_att=kp_att,
        kd_att=kd_att,
    )
    c = rotorpy_control.SE3Control(q)
    c.g = p.gravity
    c.kp_pos = np.array(kp_pos, dtype=float)
    c.kd_pos = np.array(kd_pos, dtype=float)
    # rotorpy builds J from Ixy etc. (symmetric by construction); ours may
    # differ from symmetric by rounding (Beniak's products of inertia).
    assert np.allclose(c.inertia, J, rtol=0.0, atol=1e-15)
    c.inertia = np.array(J)
    return c


def random_case(rng):
    """A state (attitude uniform on SO(3), as rotorpy's quaternion and our
    Z-Y-X Euler angles) and flat outputs without jerk, snap or yaw rate."""
    rot = Rotation.random(random_state=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gimbal-lock warnings near pitch +-90
        yaw, pitch, roll = rot.as_euler("ZYX")
    pos = rng.uniform(-3, 3, 3)
    vel = rng.uniform(-3, 3, 3)
    w = rng.uniform(-5, 5, 3)
    x = np.concatenate([pos, vel, [roll, pitch, yaw], w])
    ref_p = rng.uniform(-3, 3, 3)
    ref_v = rng.uniform(-2, 2, 3)
    ref_a = rng.uniform(-4, 4, 3)
    ref_yaw = rng.uniform(-np.pi, np.pi)
    state = {"x": pos, "v": vel, "q": rot.as_quat(), "w": w}
    flat = {
        "x": ref_p,
        "x_dot": ref_v,
        "x_ddot": ref_a,
        "x_dddot": np.zeros(3),
        "x_ddddot": np.zeros(3),
        "yaw": ref_yaw,
        "yaw_dot": 0.0,
    }
    ref = quadctl.Reference(ref_p, ref_v, ref_a, ref_yaw)
    return x, ref, state, flat


def gains(rng, default):
    if default:
        return [6.5, 6.5, 15.0], [4.0, 4.0, 9.0], 544.0, 46.64
    return (
        list(rng.uniform(1, 20, 3)),
        list(rng.uniform(1, 10, 3)),
        float(rng.uniform(50, 800)),
        float(rng.uniform(5, 80)),
    )


@pytest.mark.parametrize("frame", ["belkheiri2012", "beniak2016_hoverable"])
def test_thrust_and_moment_equal_rotorpys_se3control(frame):
    p = getattr(quadctl.Params, frame)()
    rng = np.random.default_rng(20101215)
    worst = 0.0
    compared_saturated = 0
    for k in range(CASES):
        kp_pos, kd_pos, kp_att, kd_att = gains(rng, default=k % 2 == 0)
        theirs = rotorpy_se3(p, kp_pos, kd_pos, kp_att, kd_att)
        kr = [kp_att] * 3
        kw = [kd_att] * 3
        paper = quadctl.Geometric(
            p, kp_pos, kd_pos, kr, kw, attitude_error="paper", min_lift=None
        )
        x, ref, state, flat = random_case(rng)
        out = theirs.update(0.0, state, flat)
        want = np.concatenate([[out["cmd_thrust"]], out["cmd_moment"]])
        got = paper.wrench(0.0, x, ref)
        err = np.max(np.abs(got - want))
        worst = max(worst, err)
        assert err <= 1e-9, (k, got, want)
        # Our default (saturated error, lift floor) is the same law wherever
        # the attitude error is under a quarter turn and the feedback keeps
        # 0.1 g of lift.
        r_des = Rotation.from_quat(out["cmd_q"]).as_matrix()
        r = Rotation.from_quat(state["q"]).as_matrix()
        lift = out["cmd_acc"][2]
        if np.trace(r_des.T @ r) > 1.0 + 1e-6 and lift > 0.1 * p.gravity + 1e-6:
            ours = quadctl.Geometric(p, kp_pos, kd_pos, kr, kw)
            assert np.max(np.abs(ours.wrench(0.0, x, ref) - want)) <= 1e-9, k
            compared_saturated += 1
    print(f"{frame}: {CASES} states, worst |ours - rotorpy| = {worst:.2e}")
    print(f"{frame}: default law compared on {compared_saturated} of them")
    assert compared_saturated >= CASES // 20


def test_the_saturated_error_differs_from_rotorpy_only_beyond_a_quarter_turn(belkheiri):
    """Upside down at rest: rotorpy's (and the paper's) error is zero, so
    its moment is only the rate term; the saturated error asks for a full
    turn-over torque."""
    x = np.zeros(12)
    x[2] = 2.0
    x[6] = np.pi
    ref = [0.0, 0.0, 2.0]
    paper = quadctl.Geometric(belkheiri, attitude_error="paper", min_lift=None)
    assert np.abs(paper.wrench(0.0, x, ref)[1:]).max() < 1e-12
    sat = quadctl.Geometric(belkheiri).wrench(0.0, x, ref)
    assert abs(sat[1]) > 1.0 and abs(sat[2]) < 1e-12


def test_geometric_gains_presets_and_bad_input(belkheiri, beniak):
    g = quadctl.Geometric(belkheiri).gains
    assert g["kr"].tolist() == [400.0, 400.0, 64.0] and g["attitude_error"] == "saturated"
    assert g["min_lift"] == 0.1
    b = quadctl.Geometric(beniak, gains="beniak").gains
    assert b["kr"].tolist() == [36.0, 36.0, 16.0]
    with pytest.raises(ValueError, match="attitude_error"):
        quadctl.Geometric(belkheiri, attitude_error="nope")
    with pytest.raises(ValueError, match="gains"):
        quadctl.Geometric(belkheiri, kr=[1.0, -1.0, 1.0])
    c = quadctl.Geometric(belkheiri)
    x = np.zeros(12)
    x[7] = np.nan
    with pytest.raises(ValueError, match="state"):
        c.update(0.0, x)
    with pytest.raises(ValueError):
        c.update(0.0, np.zeros(12), quadctl.Reference([0.0, 0.0, 1.0], jerk=[np.inf, 0.0, 0.0]))


def test_pid_cascade_runs_its_loops_on_divisors(belkheiri):
    c = quadctl.PidCascade(belkheiri, rate=500.0, attitude_rate=250.0, position_rate=50.0)
    assert c.rates == (500.0, 2, 10)
    # At the set point: hover thrust and no torque at every call.
    x = np.zeros(12)
    x[2] = 1.0
    for _ in range(12):
        w = c.wrench(0.0, x, [0.0, 0.0, 1.0])
        assert abs(w[0] - 9.81) < 1e-9 and np.abs(w[1:]).max() < 1e-9
    with pytest.raises(ValueError, match="rate"):
        quadctl.PidCascade(belkheiri, rate=0.0)


def test_both_fly_in_the_simulator():
    s = quadctl.Scenario.builtin("hover-recovery")
    for name in ["geometric", "pid-cascade"]:
        r = quadctl.simulate(s, name)
        assert r.completed, name
