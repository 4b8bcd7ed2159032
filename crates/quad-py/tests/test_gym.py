"""quadctl.gym: the Gymnasium environments over quadctl.VecPlant.

Gymnasium's own env_checker, bit-for-bit determinism (same seed, any
thread count), vector env with N = 1 against the single env, termination
on quad-sim's envelope with the reason, domain randomization, bad input."""

import doctest
import warnings

import numpy as np
import pytest

import quadctl

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import quadctl.gym as qgym  # noqa: E402
from quadctl.gym import QuadEnv, QuadVectorEnv  # noqa: E402

TASKS = ["hover", "track", "min-jerk"]
ACTIONS = ["rotor-speeds", "normalized-wrench", "ctbr"]


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("action", ACTIONS)
def test_env_checker_passes(task, action):
    env = QuadEnv(task=task, action=action)
    with warnings.catch_warnings():
        # The observation is unbounded (velocities and rates have no a
        # priori limit); the checker warns about infinite Box bounds.
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env, skip_render_check=True)


def rollout(env, seed, steps, n, action_seed=0):
    """Observations, rewards, flags and reasons of `steps` random steps."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs.copy()]
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 4))
        o, r, te, tr, info = env.step(a)
        out += [o.copy(), r.copy(), te.copy(), tr.copy(), info["reason"].copy()]
    return out


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if x.dtype == object:
            assert (x == y).all()
        else:
            # Bit for bit: compare the bytes, so -0.0 != 0.0 and NaN == NaN.
            assert x.tobytes() == y.tobytes()


def test_same_seed_same_trajectory_bit_for_bit_any_thread_count():
    # 600 vehicles: more than one thread's worth (256), so threads=2 splits
    # them; short episodes so that autoresets happen inside the window.
    kw = dict(task="hover", action="ctbr", episode_duration=0.5,
              dispersion={"mass": 0.1, "inertia": 0.1, "wind": 1.0, "latency": 0.01})
    a = rollout(QuadVectorEnv(600, threads=1, **kw), seed=42, steps=120, n=600)
    b = rollout(QuadVectorEnv(600, threads=2, **kw), seed=42, steps=120, n=600)
    same(a, b)
    # The window saw episode ends (truncation after 50 steps at least).
    assert any(x.dtype == bool and x.any() for x in a[1:])
    # A different seed gives a different trajectory.
    c = rollout(QuadVectorEnv(600, threads=1, **kw), seed=43, steps=2, n=600)
    assert a[0].tobytes() != c[0].tobytes()


def fly_in_lockstep(kw, seed, action_seed, steps, check=None):
    """Flies ``QuadEnv(**kw)`` and ``QuadVectorEnv(1, **kw)`` on the same
    random actions, asserting the same observations, rewards, ends and
    reasons bit for bit at every step (``check(reward, terminated)`` on
    each of the single env's steps); returns the number of episodes
    ended."""
    single, vec = QuadEnv(**kw), QuadVectorEnv(1, **kw)
    o1, _ = single.reset(seed=seed)
    o2, _ = vec.reset(seed=seed)
    assert o1.tobytes() == o2[0].tobytes()
    rng = np.random.default_rng(action_seed)
    ends = 0
    for _ in range(steps):
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        o1, r1, te1, tr1, i1 = single.step(a)
        o2, r2, te2, tr2, i2 = vec.step(a[None])
        assert o1.tobytes() == o2[0].tobytes()
        assert r1 == r2[0] and te1 == te2[0] and tr1 == tr2[0] and i1["reason"] == i2["reason"][0]
        if check is not None:
            check(r1, te1)
        if te1 or tr1:
            ends += 1
            # The single env is reset by hand; the vector env by its next
            # step (next-step autoreset): the same next episode.
            o1, _ = single.reset()
            o2, r2, te2, tr2, _ = vec.step(a[None])
            assert o1.tobytes() == o2[0].tobytes() and r2[0] == 0.0 and not te2[0]
    return ends


@pytest.mark.parametrize("action", ACTIONS)
def test_vector_env_with_one_vehicle_is_the_single_env(action):
    kw = dict(task="min-jerk", action=action, episode_duration=0.3,
              dispersion={"mass": 0.1, "drag": 0.3, "motor": 0.2})

    def reward_in_range(r, terminated):
        # Positive and at most 1 while flying: ending early never pays.
        assert (0.0 < r <= 1.0) if not terminated else r == qgym.TERMINATION_PENALTY

    assert fly_in_lockstep(kw, 7, 1, 200, reward_in_range) >= 5


def test_termination_on_the_envelope_with_the_reason():
    # Rotors at their lower limit: it falls to the floor of hover-recovery.
    env = QuadVectorEnv(3, task="hover", action="rotor-speeds")
    env.reset(seed=0)
    a = -np.ones((3, 4))
    reasons, rewards = [None] * 3, [None] * 3
    for _ in range(300):
        _, r, te, tr, info = env.step(a)
        assert not tr.any()
        for i in np.flatnonzero(te):
            if reasons[i] is None:
                reasons[i], rewards[i] = info["reason"][i], r[i]
    assert reasons == ["crashed"] * 3
    assert rewards == [qgym.TERMINATION_PENALTY] * 3
    # Divergence: a 0.1 m envelope is left at once from a 1 m start spread.
    s = quadctl.Scenario.builtin("hover-recovery")
    s.max_distance = 0.1
    env = QuadEnv(scenario=s, start={"position": [1.0, 1.0, 0.5]})
    env.reset(seed=3)
    _, _, te, _, info = env.step(np.zeros(4))
    assert te and info["reason"] == "diverged"


def test_truncation_after_the_episode_duration():
    env = QuadEnv(task="hover", action="ctbr", episode_duration=0.2,
                  start={"position": [0, 0, 0], "velocity": 0, "tilt": 0, "yaw": 0, "rates": 0})
    env.reset(seed=0)
    hover = 2 * 9.81 * env.plant.masses()[0] / quadctl.Adapter(quadctl.Params.belkheiri2012()).max_thrust - 1
    for k in range(20):
        _, r, te, tr, info = env.step(np.array([hover, 0, 0, 0], dtype=np.float32))
        assert not te, info
        assert r > 0.9  # at the reference, level, at rest
    assert tr and info["reason"] == "" and info["time"] == pytest.approx(0.2)


def test_domain_randomization_is_the_sweeps_and_reproducible():
    kw = dict(dispersion={"mass": 0.1, "latency": 0.005})
    a = QuadVectorEnv(200, **kw)
    a.reset(seed=9)
    m = a.plant.masses()
    m0 = quadctl.Params.belkheiri2012().mass
    assert np.all(np.abs(m / m0 - 1) <= 0.1 + 1e-12) and np.ptp(m) > 0.1 * m0
    d = np.array(a.plant.command_delays())
    assert d.min() == 0 and d.max() == 5
    b = QuadVectorEnv(200, **kw)
    b.reset(seed=9)
    assert b.plant.masses().tobytes() == m.tobytes()
    # No dispersion: every vehicle has the nominal mass.
    c = QuadVectorEnv(4)
    c.reset(seed=9)
    assert (c.plant.masses() == m0).all()


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="num_envs"):
        QuadVectorEnv(0)
    with pytest.raises(ValueError, match="task"):
        QuadEnv(task="loop")
    with pytest.raises(ValueError, match="action"):
        QuadEnv(action="thrust-attitude")
    with pytest.raises(quadctl.ParameterError, match="dispersion.mass") as e:
        QuadEnv(dispersion={"mass": -0.1})
    assert e.value.name == "dispersion.mass" and e.value.value == -0.1
    with pytest.raises(ValueError, match="dispersion"):
        QuadEnv(dispersion={"mas": 0.1})
    with pytest.raises(ValueError, match="control_rate"):
        QuadEnv(control_rate=300.0)
    env = QuadVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        env.step(np.array([[0.0, np.nan, 0, 0], [0, 0, 0, 0]]))
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros((3, 4)))
    with pytest.raises(TypeError, match="actions"):
        env.step(np.array([["a"] * 4] * 2))


def test_registered_ids_and_make_vec():
    env = gym.make("quadctl/Hover-v0", action="normalized-wrench")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (13,)
    venv = gym.make_vec("quadctl/Track-v0", num_envs=5, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (5, 13)


def test_module_docstring_examples():
    res = doctest.testmod(qgym, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted >= 4 and res.failed == 0


def test_ppo_example_smoke():
    """The PPO example's smoke version (seconds): it trains and evaluates.
    Skipped without stable-baselines3 and torch, which are not test
    requirements (torch is hundreds of MB); the full run is by hand."""
    pytest.importorskip("stable_baselines3")
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).parents[1] / "examples" / "ppo_hover.py"
    spec = importlib.util.spec_from_file_location("ppo_hover", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--smoke", "--envs", "2"])
    # Two full rollouts of 64 steps per environment were collected and
    # trained on (the smoke version's floor, whatever the machine's speed).
    assert out.steps >= 2 * 64 * 2
    assert out.updates >= 2 * 10  # two train() calls of 10 epochs each
    # Training moved the policy, to finite numbers.
    assert out.initial.shape == out.final.shape and out.final.size > 1000
    assert np.isfinite(out.final).all()
    assert np.abs(out.final - out.initial).max() > 1e-6
    # The evaluation flew its two episodes, each at least one step and at
    # most the 3 s episode (300 steps at 100 Hz).
    assert len(out.lengths) == 2 and all(1 <= n <= 300 for n in out.lengths)
    assert out.rate in (0.0, 0.5, 1.0) and out.wall > 0.0
