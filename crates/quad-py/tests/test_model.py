"""quad-model through quadctl: presets, validation, dynamics, RK4 and the
analytic linearization against numpy."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import quadctl
from conftest import AIRFRAMES
from reference_model import NumpyModel


def random_state(rng, scale=1.0):
    x = rng.normal(size=12) * scale
    x[6:8] = np.clip(x[6:8], -1.2, 1.2)  # away from the Euler singularity
    return x


# --- presets and validation -------------------------------------------------


def test_presets_hover_is_an_equilibrium():
    for name, make in AIRFRAMES.items():
        p = make()
        w = p.hover()
        assert w.shape == (4,)
        xdot = quadctl.dynamics(p, np.zeros(12), w)
        assert np.abs(xdot).max() < 1e-12, name
        assert np.allclose(p.wrench(w), p.hover_wrench, atol=1e-12)
    np.testing.assert_allclose(quadctl.Params.belkheiri2012().hover(), 212.718, atol=1e-3)


def test_published_beniak_cannot_hover():
    p = quadctl.Params.beniak2016()
    with pytest.raises(ValueError, match="above its maximum"):
        p.hover()
    with pytest.raises(ValueError, match="hover infeasible: rotor 1 needs 3398.4 rad/s"):
        quadctl.hover(p)


def test_params_round_trip_and_custom_airframes(belkheiri):
    d = belkheiri.to_dict()
    rotors = [
        quadctl.Rotor(r["position"], r["spin"], r["k_thrust"], r["k_torque"], r["speed_min"], r["speed_max"], r["inertia"])
        for r in d["rotors"]
    ]
    again = quadctl.Params(d["mass"], d["inertia"], rotors, com=d["com"], gravity=d["gravity"])
    assert again == belkheiri
    plus = quadctl.Params.symmetric_plus(1.0, [8.1e-3, 8.1e-3, 14.2e-3], 0.24, 54.2e-6, 4.1e-6, 0.0, 400.0, rotor_inertia=6e-5)
    np.testing.assert_allclose(plus.effectiveness, belkheiri.effectiveness, rtol=1e-15)
    x = quadctl.Params.symmetric_x(1.0, [8e-3, 8e-3, 14e-3], 0.25, 5e-5, 1e-6, 0.0, 500.0)
    assert np.all(x.hover() > 0)
    heavy = belkheiri.replace(mass=1.25)
    assert heavy.mass == 1.25 and belkheiri.mass == 1.0
    drag = belkheiri.replace(aero=quadctl.Aero.thesis_typical())
    assert drag == quadctl.Params.belkheiri2012_with_drag()


def test_asymmetric_builder():
    assert quadctl.Params.asymmetric() == quadctl.Params.beniak2016_hoverable()
    p = quadctl.Params.asymmetric(alpha=np.pi / 2, l1=0.3)  # arms square and centred
    assert abs(p.com[0]) < 1e-12 and abs(p.com[1]) < 1e-12
    published = quadctl.Params.asymmetric(1.485e-7, 7.426e-7)
    assert published == quadctl.Params.beniak2016()
    with pytest.raises(ValueError, match="must not be negative"):
        quadctl.Params.asymmetric(m1=-0.1)
    with pytest.raises(ValueError, match="arms are parallel"):
        quadctl.Params.asymmetric(alpha=0.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'wings'"):
        quadctl.Params.asymmetric(wings=2.0)


@pytest.mark.parametrize(
    "edit, message",
    [
        (dict(mass=-1.0), "mass must be positive, got -1"),
        (dict(mass=float("nan")), "mass must be finite"),
        (dict(gravity=0.0), "gravity must be positive, got 0"),
        (dict(inertia=[[1e-2, 1e-3, 0], [0, 1e-2, 0], [0, 0, 1e-2]]), "inertia tensor must be symmetric"),
        (dict(inertia=[1e-2, 1e-2, -1e-2]), "inertia tensor must be positive definite"),
        (dict(inertia=[1e-3, 1e-3, 1e-1]), "triangle inequality"),
        (dict(com=[0.0, float("inf"), 0.0]), "centre-of-mass offset must be finite"),
    ],
)
def test_validation_errors_are_value_errors_with_the_rust_message(belkheiri, edit, message):
    with pytest.raises(ValueError, match=message):
        belkheiri.replace(**edit)


def test_rotor_validation(belkheiri):
    rotors = belkheiri.rotors
    bad = quadctl.Rotor(rotors[1].position, "cw", rotors[1].k_thrust, rotors[1].k_torque, 300.0, 200.0)
    with pytest.raises(ValueError, match="rotor 2 speed limits must satisfy 0 <= min < max, got min 300, max 200"):
        belkheiri.replace(rotors=[rotors[0], bad, rotors[2], rotors[3]])
    zero = quadctl.Rotor(rotors[0].position, "ccw", 0.0, 1e-6, 0.0, 400.0)
    with pytest.raises(ValueError, match="rotor 1 thrust coefficient must be positive"):
        belkheiri.replace(rotors=[zero] + rotors[1:])
    with pytest.raises(ValueError, match="exactly four"):
        belkheiri.replace(rotors=rotors[:3])
    with pytest.raises(TypeError, match=r"rotors\[2\] must be a quadctl.Rotor"):
        belkheiri.replace(rotors=[rotors[0], rotors[1], "nope", rotors[3]])
    with pytest.raises(ValueError, match="spin"):
        quadctl.Rotor([0, 0, 0], "sideways", 1e-5, 1e-6, 0, 100)
    # Four rotors in a line cannot produce roll torque: singular mixer.
    line = [quadctl.Rotor([0.1 * i, 0, 0], "ccw" if i % 2 else "cw", 1e-5, 1e-6, 0, 500) for i in range(4)]
    with pytest.raises(ValueError, match="singular effectiveness matrix"):
        belkheiri.replace(rotors=line)


# --- dynamics and RK4 against the numpy model -------------------------------


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_dynamics_matches_numpy_model(name):
    p = AIRFRAMES[name]()
    ref = NumpyModel(p)
    rng = np.random.default_rng(1)
    trim = p.hover()
    for _ in range(50):
        x = random_state(rng)
        w = trim * rng.uniform(0.5, 1.5, size=4)
        got = quadctl.dynamics(p, x, w)
        want = ref.dynamics(x, w)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        u = rng.normal(size=4) + [p.mass * p.gravity, 0, 0, 0]
        h = rng.normal() * 1e-2
        np.testing.assert_allclose(
            quadctl.dynamics_wrench(p, x, u, h), ref.dynamics_wrench(x, u, h), rtol=1e-12, atol=1e-12
        )


def test_disturbance_enters_as_documented():
    p = quadctl.Params.belkheiri2012_with_drag()
    ref = NumpyModel(p)
    x = np.zeros(12)
    x[3:6] = [1.0, -0.5, 0.2]
    d = quadctl.Disturbance(force=[0.1, 0.2, -0.3], torque=[1e-3, -2e-3, 5e-4], wind=[2.0, 0.0, 0.0])
    w = p.hover()
    got = quadctl.dynamics(p, x, w, d)
    want = ref.dynamics(x, w, force=d.force, torque=d.torque, wind=d.wind)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
    # Wind is felt only through drag: a drag-free airframe ignores it.
    q = quadctl.Params.belkheiri2012()
    np.testing.assert_array_equal(
        quadctl.dynamics(q, x, w, quadctl.Disturbance(wind=[5.0, 0, 0])), quadctl.dynamics(q, x, w)
    )


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_rk4_matches_numpy_rk4(name):
    p = AIRFRAMES[name]()
    ref = NumpyModel(p)
    rng = np.random.default_rng(2)
    trim = p.hover()
    x = np.zeros(12)
    xs = [x]
    ws = trim * rng.uniform(0.95, 1.05, size=(200, 4))
    for w in ws:
        x = ref.rk4_step(x, w, 0.002)
        xs.append(x)
    got = quadctl.rk4_rollout(p, np.zeros(12), ws, 0.002)
    np.testing.assert_allclose(got, np.array(xs), rtol=1e-10, atol=1e-11)
    # The rollout is exactly repeated rk4_step.
    y = np.zeros(12)
    for i, w in enumerate(ws[:20]):
        y = quadctl.rk4_step(p, y, w, 0.002)
        np.testing.assert_array_equal(y, got[i + 1])


def test_batched_calls_match_row_by_row(belkheiri):
    rng = np.random.default_rng(3)
    xs = np.array([random_state(rng, 0.3) for _ in range(7)])
    ws = belkheiri.hover() * rng.uniform(0.9, 1.1, size=(7, 4))
    d = quadctl.dynamics(belkheiri, xs, ws)
    s = quadctl.rk4_step(belkheiri, xs, ws, 0.01)
    assert d.shape == s.shape == (7, 12)
    for i in range(7):
        np.testing.assert_array_equal(d[i], quadctl.dynamics(belkheiri, xs[i], ws[i]))
        np.testing.assert_array_equal(s[i], quadctl.rk4_step(belkheiri, xs[i], ws[i], 0.01))
    # One input broadcast over many states.
    d1 = quadctl.dynamics(belkheiri, xs, ws[0])
    np.testing.assert_array_equal(d1[3], quadctl.dynamics(belkheiri, xs[3], ws[0]))
    with pytest.raises(ValueError, match="state has 7 rows but rotor_speeds has 6"):
        quadctl.dynamics(belkheiri, xs, ws[:6])


def test_plant_step_clamps_and_follows_the_motor_lag(belkheiri):
    lagged = belkheiri.replace(
        rotors=[
            quadctl.Rotor(r.position, r.spin, r.k_thrust, r.k_torque, r.speed_min, r.speed_max, r.inertia, 0.02)
            for r in belkheiri.rotors
        ]
    )
    trim = belkheiri.hover()
    x, w = quadctl.plant_step(lagged, np.zeros(12), trim, [1000.0, 1000.0, 1000.0, 1000.0], 0.01)
    np.testing.assert_allclose(w, 400.0 + (trim - 400.0) * np.exp(-0.5), rtol=1e-12)
    assert x[5] > 0.0
    _, w0 = quadctl.plant_step(belkheiri, np.zeros(12), trim, [-5.0, 0, 0, 0], 0.01)
    assert w0[0] == 0.0


# --- linearization against numerical differentiation --------------------------


def numerical_jacobian(f, x0, h):
    """Central differences with one Richardson extrapolation (error O(h^4))."""
    x0 = np.asarray(x0, dtype=float)
    cols = []
    for k in range(x0.size):
        e = np.zeros_like(x0)
        step = h * max(1.0, abs(x0[k]))
        e[k] = step
        d1 = (f(x0 + e) - f(x0 - e)) / (2 * step)
        d2 = (f(x0 + 2 * e) - f(x0 - 2 * e)) / (4 * step)
        cols.append((4 * d1 - d2) / 3)
    return np.array(cols).T


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_linearize_matches_numerical_differentiation(name):
    p = AIRFRAMES[name]()
    rng = np.random.default_rng(4)
    trim = p.hover()
    worst = 0.0
    for i in range(20):
        x = np.zeros(12) if i == 0 else random_state(rng, 0.7)
        w = trim if i == 0 else trim * rng.uniform(0.7, 1.3, size=4)
        a, b = quadctl.linearize(p, x, w)
        na = numerical_jacobian(lambda z: quadctl.dynamics(p, z, w), x, 1e-4)
        nb = numerical_jacobian(lambda v: quadctl.dynamics(p, x, v), w, 1e-4)
        # |v| v drag is only C1 at v = 0, where Richardson extrapolation
        # loses an order: a looser bound there.
        tol = 1e-6 if i == 0 and "drag" in name else 1e-7
        for got, want in ((a, na), (b, nb)):
            scale = max(np.abs(want).max(), 1e-12)
            err = np.abs(got - want).max() / scale
            worst = max(worst, err)
            assert err < tol, (name, i, err)
        # Wrench input: B with respect to [T, tau_x, tau_y, tau_z].
        u = p.wrench(w)
        h = p.rotor_momentum(w)
        aw, bw = quadctl.linearize(p, x, wrench=u, rotor_momentum=h)
        np.testing.assert_allclose(aw, a, rtol=1e-12, atol=1e-12)
        nbw = numerical_jacobian(lambda v: quadctl.dynamics_wrench(p, x, v, h), u, 1e-5)
        assert np.abs(bw - nbw).max() <= 1e-7 * np.abs(nbw).max()
    print(f"{name}: worst relative Jacobian error {worst:.1e}")


def test_linearize_with_drag_and_wind():
    p = quadctl.Params.belkheiri2012_with_drag()
    d = quadctl.Disturbance(wind=[1.5, -0.5, 0.3])
    x = np.zeros(12)
    x[3:6] = [2.0, 1.0, -0.5]
    x[6:9] = [0.2, -0.1, 0.7]
    x[9:12] = [0.3, -0.2, 0.1]
    w = p.hover() * 1.1
    a, b = quadctl.linearize(p, x, w, disturbance=d)
    na = numerical_jacobian(lambda z: quadctl.dynamics(p, z, w, d), x, 1e-4)
    assert np.abs(a - na).max() < 1e-7 * np.abs(na).max()


def test_hover_linearization_couples_tilt_into_acceleration(belkheiri):
    a, b, trim = quadctl.hover_linearization(belkheiri)
    assert a.shape == (12, 12) and b.shape == (12, 4)
    assert a[3, 7] == pytest.approx(9.81) and a[4, 6] == pytest.approx(-9.81)
    np.testing.assert_allclose(b[5, 0], 1.0)  # dvz'/dT = 1/m
    np.testing.assert_allclose(trim, belkheiri.hover())


# --- argument checking ----------------------------------------------------------


@pytest.mark.parametrize(
    "call, exc, message",
    [
        (lambda p: quadctl.dynamics(p, np.zeros(11), p.hover()), ValueError, r"state must have shape \(12,\) or \(k, 12\), got \(11,\)"),
        (lambda p: quadctl.dynamics(p, np.zeros(12), [1, 2, 3]), ValueError, r"rotor_speeds must have shape \(4,\)"),
        (lambda p: quadctl.dynamics(p, np.zeros((2, 2, 12)), p.hover()), ValueError, "state must have shape"),
        (lambda p: quadctl.dynamics(p, np.zeros(12, dtype=complex), p.hover()), TypeError, "state must hold real numbers.*complex128"),
        (lambda p: quadctl.dynamics(p, ["a"] * 12, p.hover()), TypeError, "state must hold real numbers"),
        (lambda p: quadctl.dynamics(p, None, p.hover()), TypeError, "state must be an array of real numbers, got None"),
        (lambda p: quadctl.dynamics(p, [[1, 2], [3]], p.hover()), ValueError, "state must be an array of real numbers"),
        (lambda p: quadctl.rk4_step(p, np.zeros(12), p.hover(), 0.0), ValueError, "time step must be positive and finite, got 0"),
        (lambda p: quadctl.rk4_step(p, np.full(12, np.nan), p.hover(), 0.01), ValueError, "state contains NaN or infinity"),
        (lambda p: quadctl.dynamics(p, np.r_[np.zeros(7), np.pi / 2, np.zeros(4)], p.hover()), ValueError, "Euler-angle singularity"),
        (lambda p: quadctl.linearize(p, np.zeros(12)), ValueError, "exactly one of rotor_speeds and wrench"),
        (lambda p: quadctl.rk4_rollout(p, np.zeros(12), p.hover(), 0.01), ValueError, "steps is required"),
        (lambda p: quadctl.Disturbance(wind=[1, 2]), ValueError, r"wind must have shape \(3,\), got \(2,\)"),
        (lambda p: quadctl.Params(1.0, np.eye(2), p.rotors), ValueError, r"inertia must have shape \(3,\)"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(belkheiri, call, exc, message):
    with pytest.raises(exc, match=message):
        call(belkheiri)


def test_accepted_array_flavours_give_the_same_answer(belkheiri):
    x = np.zeros(12)
    x[6] = 0.1
    w = belkheiri.hover()
    want = quadctl.dynamics(belkheiri, x, w)
    for xx in (x.tolist(), tuple(x), x.astype(np.float32), np.asfortranarray(x), np.zeros(24)[::2] + x):
        np.testing.assert_allclose(quadctl.dynamics(belkheiri, xx, w), want, rtol=1e-7)
    xi = np.zeros(12, dtype=np.int64)
    np.testing.assert_array_equal(quadctl.dynamics(belkheiri, xi, w), quadctl.dynamics(belkheiri, np.zeros(12), w))


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=12, max_size=12))
def test_no_input_crashes_the_model(values):
    """Any numbers at all: a result or a ValueError, never a crash."""
    p = quadctl.Params.belkheiri2012()
    for f in (
        lambda: quadctl.dynamics(p, values, p.hover()),
        lambda: quadctl.rk4_step(p, values, p.hover(), 0.01),
        lambda: quadctl.linearize(p, values, p.hover()),
        lambda: quadctl.rk4_step(p, np.zeros(12), values[:4], values[4]),
    ):
        try:
            out = f()
        except ValueError:
            continue
        for o in out if isinstance(out, tuple) else (out,):
            assert np.all(np.isfinite(o))
