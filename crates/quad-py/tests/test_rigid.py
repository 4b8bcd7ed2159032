"""The rigid body on SO(3) from Python: conversions, agreement with the Euler
plant, and the quaternion policy on arbitrary floats.

Rotation matrices are built here with numpy from the textbook formulas
(Rz Ry Rx for Z-Y-X Euler angles; the homogeneous quaternion formula
divided by |q|^2), independently of the Rust code under test.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import quadctl

EPS = np.finfo(float).eps
P = quadctl.Params.belkheiri2012()


def euler_matrix(phi, theta, psi):
    cf, sf, ct, st_, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, st_], [0, 1, 0], [-st_, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def quaternion_matrix(q):
    """The rotation of any finite non-zero quaternion, scaled by a power of
    two first (exact), so that huge and tiny ones are safe."""
    q = np.asarray(q, dtype=float)
    _, e = np.frexp(np.abs(q).max())
    w, x, y, z = np.ldexp(q, -e)
    r = np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )
    return r / (w * w + x * x + y * y + z * z)


def random_euler_states(rng, n, pitch=1.5):
    s = np.zeros((n, 12))
    s[:, 0:3] = rng.uniform(-2, 2, (n, 3))
    s[:, 3:6] = rng.uniform(-3, 3, (n, 3))
    s[:, 6] = rng.uniform(-np.pi, np.pi, n)
    s[:, 7] = rng.uniform(-pitch, pitch, n)
    s[:, 8] = rng.uniform(-np.pi, np.pi, n)
    s[:, 9:12] = rng.uniform(-1, 1, (n, 3))
    return s


# --- conversions --------------------------------------------------------------------


def test_euler_rigid_euler_round_trip():
    rng = np.random.default_rng(3)
    s = random_euler_states(rng, 2000)
    x = quadctl.rigid_from_euler(s)
    assert x.shape == (2000, 13)
    np.testing.assert_array_equal(x[:, 0:6], s[:, 0:6])
    np.testing.assert_array_equal(x[:, 10:13], s[:, 9:12])
    assert np.abs(np.linalg.norm(x[:, 6:10], axis=1) - 1).max() <= 2 * EPS
    for xi, si in zip(x[:50], s[:50]):
        assert np.abs(quaternion_matrix(xi[6:10]) - euler_matrix(*si[6:9])).max() < 1e-15
    back = quadctl.rigid_to_euler(x)
    # As the Rust round trip (quad-model tests/rigid.rs): the angles to
    # 1e-12 (pitch up to 1.5 rad, where the conditioning costs digits).
    assert np.abs(back - s).max() < 1e-12
    np.testing.assert_array_equal(quadctl.quaternion_from_euler(s[:, 6:9]), x[:, 6:10])
    np.testing.assert_array_equal(quadctl.euler_from_quaternion(x[:, 6:10]), back[:, 6:9])


def test_any_attitude_converts_and_near_keeps_the_branch():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(500, 4))
    e = quadctl.euler_from_quaternion(q)
    assert np.all(np.isfinite(e)) and np.abs(e[:, 1]).max() <= np.pi / 2
    for qi, ei in zip(q, e):
        assert np.abs(euler_matrix(*ei) - quaternion_matrix(qi)).max() < 1e-14
    # Continued from angles a turn away, the same attitude on that branch.
    shifted = e + 2 * np.pi
    near = quadctl.euler_from_quaternion(q, near=shifted)
    assert np.abs(near - shifted).max() < 1e-12
    # Gimbal lock: pitch up, yaw 0 and the rest in roll; with near, yaw kept.
    lock = quadctl.quaternion_from_euler([0.7, np.pi / 2, -0.4])
    np.testing.assert_allclose(quadctl.euler_from_quaternion(lock), [1.1, np.pi / 2, 0.0], atol=1e-8)
    np.testing.assert_allclose(quadctl.euler_from_quaternion(lock, near=[0, 1.5, -0.4]), [0.7, np.pi / 2, -0.4], atol=1e-8)


def test_batches_match_row_by_row():
    rng = np.random.default_rng(8)
    x = quadctl.rigid_from_euler(random_euler_states(rng, 5))
    w = P.hover() + rng.uniform(-20, 20, (5, 4))
    near = rng.uniform(-1, 1, (5, 3))
    for f, args in [
        (quadctl.rigid_dynamics, (P, x, w)),
        (quadctl.rigid_rk4_step, (P, x, w, 0.01)),
        (quadctl.rigid_to_euler, (x, near)),
        (quadctl.unit_quaternion, (3 * x[:, 6:10],)),
    ]:
        batch = f(*args)
        rows = [f(*[a[i] if isinstance(a, np.ndarray) and a.ndim == 2 else a for a in args]) for i in range(5)]
        np.testing.assert_array_equal(batch, np.array(rows))
    # A single vector goes with every row of the other argument.
    np.testing.assert_array_equal(quadctl.rigid_dynamics(P, x[0], w)[3], quadctl.rigid_dynamics(P, x[0], w[3]))


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: quadctl.rigid_to_euler(np.zeros(12)), r"state must have shape \(13,\) or \(k, 13\), got \(12,\)"),
        (lambda: quadctl.rigid_from_euler(np.zeros(13)), r"state must have shape \(12,\) or \(k, 12\)"),
        (lambda: quadctl.rigid_dynamics(P, np.zeros((2, 13)), np.zeros((3, 4))), "2 rows but rotor_speeds has 3"),
        (lambda: quadctl.rigid_plant_step(P, np.zeros(12), P.hover(), P.hover(), 1e-3), r"state must have shape \(13,\)"),
        (lambda: quadctl.rigid_to_euler(np.eye(13)[6], near=[0.0, 0.0]), r"near must have shape \(3,\)"),
        (lambda: quadctl.unit_quaternion([1.0, 0.0, 0.0]), r"quaternion must have shape \(4,\)"),
        (lambda: quadctl.rigid_to_euler(np.eye(13)[6], near=[0.0, np.nan, 0.0]), "previous Euler angles contains NaN"),
        (lambda: quadctl.quaternion_from_euler([0.0, np.inf, 0.0]), "euler contains NaN or infinity"),
        (lambda: quadctl.rigid_rk4_step(P, np.eye(13)[6], P.hover(), 0.0), "time step must be positive"),
    ],
)
def test_bad_arguments_raise_value_errors(call, message):
    with pytest.raises(ValueError, match=message) as info:
        call()
    assert not isinstance(info.value, quadctl.QuaternionError)


def test_degenerate_quaternions_raise_quaternion_error():
    x = np.zeros(13)
    for q in ([0.0, 0.0, 0.0, 0.0], [-0.0, 5e-324, 0.0, -5e-324], [1e-17, 0.0, 0.0, 0.0]):
        x[6:10] = q
        for call in (
            lambda: quadctl.unit_quaternion(q),
            lambda: quadctl.rigid_to_euler(x),
            lambda: quadctl.rigid_dynamics(P, x, P.hover()),
            lambda: quadctl.rigid_rk4_step(P, x, P.hover(), 1e-3),
            lambda: quadctl.rigid_plant_step(P, x, P.hover(), P.hover(), 1e-3),
        ):
            with pytest.raises(quadctl.QuaternionError, match="too small to give an attitude") as info:
                call()
            assert info.value.kind == "degenerate" and 0.0 <= info.value.norm < 1e-16
            assert isinstance(info.value, ValueError)


# --- agreement with the Euler plant --------------------------------------------------


def test_rigid_dynamics_is_the_euler_dynamics_in_the_quaternion_chart():
    """Same translation and rates; the quaternion rate is the derivative of
    the quaternion of the Euler angles along their rates (central
    differences, truncation h^2 ~ 1e-12)."""
    rng = np.random.default_rng(13)
    p = quadctl.Params.belkheiri2012_with_drag()
    d = quadctl.Disturbance(force=[0.3, -0.2, 0.1], torque=[0.01, 0, -0.02], wind=[2.0, 1.0, 0.0])
    s = random_euler_states(rng, 200, pitch=1.2)
    w = p.hover() + rng.uniform(-30, 30, (200, 4))
    de = quadctl.dynamics(p, s, w, d)
    dx = quadctl.rigid_dynamics(p, quadctl.rigid_from_euler(s), w, d)
    np.testing.assert_allclose(dx[:, 0:6], de[:, 0:6], rtol=0, atol=1e-13)
    np.testing.assert_allclose(dx[:, 10:13], de[:, 9:12], rtol=0, atol=1e-13)
    h = 1e-6
    qdot = (quadctl.quaternion_from_euler(s[:, 6:9] + h * de[:, 6:9]) - quadctl.quaternion_from_euler(s[:, 6:9] - h * de[:, 6:9])) / (2 * h)
    assert np.abs(dx[:, 6:10] - qdot).max() < 1e-8


def fly_both(s0, w, dt, t_end):
    """Both plants from `s0` holding rotor speeds `w`; the largest
    difference of the states (the SO(3) one read on the Euler branch)."""
    n = round(t_end / dt)
    euler = quadctl.rk4_rollout(P, s0, w, dt, steps=n)
    x = quadctl.rigid_from_euler(s0)
    rigid = [x]
    for _ in range(n):
        x = quadctl.rigid_rk4_step(P, x, w, dt)
        rigid.append(x)
    seen = quadctl.rigid_to_euler(np.array(rigid), near=euler[:, 6:9])
    # The rotational equation does not depend on the attitude: the rates
    # agree bit for bit, only the charts' attitude truncation differs.
    np.testing.assert_array_equal(seen[:, 9:12], euler[:, 9:12])
    assert np.abs(euler[:, 7]).max() < 1.2
    return np.abs(seen - euler).max()


def test_rigid_rk4_step_agrees_with_rk4_step():
    """Away from the singularity (|pitch| < 1.2 rad on the way) the two
    plants differ only by the RK4 truncation of the attitude in two
    charts, which falls as dt^4 (next test; there 9e-13 at 1 ms for rates
    of 1 rad/s). These gentler cases (rates up to 0.5 rad/s, speeds held
    within 1 rad/s of the trim, 1 s at 1 kHz) differ by at most 1.3e-13;
    the bound 1e-11 leaves room for rounding on other machines and is
    below quad-model's tests/agreement.rs figure for 10 s of changing
    commands (1.3e-9)."""
    rng = np.random.default_rng(21)
    for s0 in random_euler_states(rng, 8, pitch=0.5):
        s0[9:12] *= 0.5
        w = P.hover() + rng.uniform(-1, 1, 4)
        assert fly_both(s0, w, 1e-3, 1.0) < 1e-11


def test_the_difference_is_fourth_order_truncation():
    """Halving the step divides the difference by 2^4 (2.4e-10, 1.5e-11,
    9.3e-13 at 4, 2, 1 ms): it is truncation, not a difference in the
    physics."""
    s0 = np.zeros(12)
    s0[6:9] = [0.3, -0.2, 0.5]
    s0[9:12] = [0.5, -0.4, 1.0]
    w = P.hover() + np.array([0.0, 4.0, 0.0, -3.0])
    d = [fly_both(s0, w, dt, 1.0) for dt in (4e-3, 2e-3, 1e-3)]
    orders = np.log2(np.array(d[:-1]) / np.array(d[1:]))
    assert np.all((orders > 3.5) & (orders < 4.5)), (d, orders)


def test_rigid_plant_step_matches_plant_step():
    rng = np.random.default_rng(34)
    for s0 in random_euler_states(rng, 20, pitch=1.0):
        w0 = P.hover() + rng.uniform(-20, 20, 4)
        cmd = P.hover() + rng.uniform(-50, 50, 4)
        e, we = quadctl.plant_step(P, s0, w0, cmd, 1e-3)
        x, wx = quadctl.rigid_plant_step(P, quadctl.rigid_from_euler(s0), w0, cmd, 1e-3)
        np.testing.assert_array_equal(wx, we)
        # One step: the charts' local truncation, dt^5 scale.
        assert np.abs(quadctl.rigid_to_euler(x, near=e[6:9]) - e).max() < 1e-13


# --- the quaternion policy on arbitrary floats ----------------------------------------

COMPONENT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
    st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1e-17, EPS, 1e-300, 1e308, -1e308, 1.7976931348623157e308]),
    st.floats(-2.0, 2.0),
)
QUATERNION = st.lists(COMPONENT, min_size=4, max_size=4).map(np.array)


def refused(q, call):
    """Runs `call`; checks that a refusal is the documented one for `q`.
    Returns the result, or None when refused."""
    finite = bool(np.all(np.isfinite(q)))
    try:
        out = call()
    except quadctl.QuaternionError as e:
        assert finite and np.abs(q).max() < EPS, (q, e)
        assert e.kind == "degenerate"
        return None
    except ValueError as e:
        assert not finite and "NaN or infinity" in str(e), (q, e)
        return None
    assert finite and np.abs(q).max() >= EPS, q
    parts = out if isinstance(out, tuple) else (out,)
    assert all(np.all(np.isfinite(a)) for a in parts), (q, out)
    return out


@given(QUATERNION)
def test_unit_quaternion_renormalizes_or_refuses(q):
    u = refused(q, lambda: quadctl.unit_quaternion(q))
    if u is None:
        return
    assert abs(np.linalg.norm(u) - 1) <= 4 * EPS, (q, u)
    # The same rotation and the same sign: a positive multiple of q.
    assert np.abs(quaternion_matrix(u) - quaternion_matrix(q)).max() <= 8 * EPS, q
    assert np.dot(u, np.ldexp(q, -np.frexp(np.abs(q).max())[1])) > 0


@given(QUATERNION, st.sampled_from([None, (0.0, 0.0, 0.0), (7.0, -1.0, -7.0)]))
def test_rigid_functions_on_arbitrary_quaternions(q, near):
    x = np.zeros(13)
    x[2], x[3], x[10:13] = 1.0, 0.5, [0.3, -0.2, 0.1]
    x[6:10] = q
    e = refused(q, lambda: quadctl.rigid_to_euler(x, near=near))
    if e is None:
        for call in (
            lambda: quadctl.rigid_dynamics(P, x, P.hover()),
            lambda: quadctl.rigid_rk4_step(P, x, P.hover(), 1e-3),
            lambda: quadctl.rigid_plant_step(P, x, P.hover(), P.hover(), 1e-3),
        ):
            assert refused(q, call) is None
        return
    assert np.abs(euler_matrix(*e[6:9]) - quaternion_matrix(q)).max() < 1e-14, (q, e)
    xdot = refused(q, lambda: quadctl.rigid_dynamics(P, x, P.hover()))
    u = quadctl.unit_quaternion(q)
    assert abs(np.dot(xdot[6:10], u)) < 1e-15  # the rate is tangent to the sphere
    for nx in (
        refused(q, lambda: quadctl.rigid_rk4_step(P, x, P.hover(), 1e-3)),
        refused(q, lambda: quadctl.rigid_plant_step(P, x, P.hover(), P.hover(), 1e-3))[0],
    ):
        assert abs(np.linalg.norm(nx[6:10]) - 1) <= 4 * EPS
        assert np.abs(nx[6:10] - u).max() < 1e-3  # 1 ms at 0.4 rad/s
