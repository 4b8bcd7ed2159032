"""quadctl.sweep: quad-sim's Monte Carlo over concurrent.futures executors.

Bit-identical results whatever the executor and the number of workers,
a killed worker retried, partial results kept, bad input refused naming
the argument. Dask's LocalCluster runs when distributed is installed (it
is in requirements-test.txt)."""

import concurrent.futures as cf
import math
import os
import signal
import struct
import threading
import time

import pytest

import quadctl
from conftest import customized_scenario

# Short runs: the point is the plumbing, not the flight.
KW = dict(dispersion={"mass": 0.1, "inertia": 0.1, "wind": 0.5}, runs=24, seed=11, duration=1.0)
SOLVE = {"mean_solve_us", "max_solve_us"}


def exact(result):
    """The runs with every float as its bit pattern, the wall-clock solve
    times (the only non-deterministic fields) dropped."""
    def bits(x):
        return struct.pack("<d", x) if isinstance(x, float) else x

    out = []
    for index, mass, end, error, m in result.raw_runs():
        if m is not None:
            # SWEEP_METRIC_FIELDS: the last two are the solve times.
            flat = list(m[0]) + list(m[1])
            m = tuple(bits(x) for x in flat[:-2])
        out.append((index, bits(mass), end, error, m))
    return out


def stats(result):
    return {k: tuple(struct.pack("<d", x) if isinstance(x, float) else x for x in v)
            for k, v in result.stats.items() if k not in SOLVE}


@pytest.fixture(scope="module")
def reference():
    # In this process, one chunk per run: the finest split there is.
    return quadctl.sweep("step-1m", "lqr", chunk_size=1, **KW)


def test_result_is_quad_sims_table(reference):
    r = reference
    assert len(r) == 24 and r.complete and r.failures == 0
    assert r.text.splitlines()[0] == "step-1m / lqr: 24 runs, 0 failed"
    assert r.runs["index"] == list(range(24))
    assert set(r.runs) >= {"index", "mass", "end", "error", "distance_rms", "max_tilt_deg"}
    assert all(len(v) == 24 for v in r.runs.values())
    # The summary is the nearest-rank statistics of the per-run column.
    col = sorted(r.runs["distance_rms"])
    label, median, p95, worst = r.stats["distance_rms"]
    assert worst == col[-1] and p95 == col[math.ceil(0.95 * 24) - 1]
    assert median == 0.5 * (col[11] + col[12])
    m0 = quadctl.Params.belkheiri2012().mass
    assert all(abs(m / m0 - 1) <= 0.1 + 1e-12 for m in r.runs["mass"])


@pytest.mark.parametrize("workers", [1, 2])
def test_process_pool_is_bit_identical(reference, workers):
    with cf.ProcessPoolExecutor(workers) as ex:
        r = quadctl.sweep("step-1m", "lqr", executor=ex, chunk_size=5, **KW)
    assert exact(r) == exact(reference) and stats(r) == stats(reference)
    assert r.timing["tasks"] == math.ceil(23 / 5)


def test_default_chunking_is_bit_identical_and_reports_overhead(reference):
    with cf.ProcessPoolExecutor(2) as ex:
        r = quadctl.sweep("step-1m", "lqr", executor=ex, **KW)
    assert exact(r) == exact(reference)
    t = r.timing
    assert t["chunk_size"] >= 1 and t["task_overhead"] > 0 and t["overhead_share"] > 0


def test_a_killed_worker_is_retried(reference):
    pools = []

    def make():
        pools.append(cf.ProcessPoolExecutor(2))
        return pools[-1]

    def killer():
        # Kill one worker as soon as the first pool has started them.
        for _ in range(2000):
            procs = dict(getattr(pools[0], "_processes", None) or {}) if pools else {}
            if procs:
                os.kill(next(iter(procs)), signal.SIGKILL)
                return
            time.sleep(0.001)

    th = threading.Thread(target=killer)
    th.start()
    kw = dict(KW, runs=60)
    r = quadctl.sweep("step-1m", "lqr", executor=make, chunk_size=2, **kw)
    th.join()
    assert r.complete and len(r) == 60
    assert len(pools) >= 2  # the broken pool was replaced
    ref = quadctl.sweep("step-1m", "lqr", **kw)
    assert exact(r) == exact(ref)


class FlakyExecutor(cf.Executor):
    """Runs tasks inline; the task of the chunk starting at `bad` fails
    `times` times (then works)."""

    def __init__(self, bad, times):
        self.bad, self.times, self.calls = bad, times, 0

    def submit(self, fn, *args, **kwargs):
        f = cf.Future()
        if len(args) > 4 and args[4] == self.bad and self.times > 0:
            self.times -= 1
            f.set_exception(RuntimeError("worker lost its mind"))
        else:
            f.set_result(fn(*args, **kwargs))
        return f


def test_a_failing_task_is_retried_then_reported_with_the_finished_runs(reference):
    r = quadctl.sweep("step-1m", "lqr", executor=FlakyExecutor(bad=6, times=2), chunk_size=5, **KW)
    assert exact(r) == exact(reference)
    with pytest.raises(quadctl.SweepError, match="executor.*6\\.\\.11.*worker lost its mind") as e:
        quadctl.sweep("step-1m", "lqr", executor=FlakyExecutor(bad=6, times=9), chunk_size=5, **KW)
    part = e.value.result
    assert e.value.chunk == (6, 11) and not part.complete and part.requested == 24
    assert 0 < len(part) < 24 and not set(part.runs["index"]) & set(range(6, 11))


class RaisingExecutor(cf.Executor):
    def submit(self, fn, *args, **kwargs):
        raise RuntimeError("cluster unreachable")


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="runs"):
        quadctl.sweep("step-1m", "lqr", runs=0)
    with pytest.raises(TypeError, match="runs"):
        quadctl.sweep("step-1m", "lqr", runs=2.5)
    with pytest.raises(ValueError, match="seed"):
        quadctl.sweep("step-1m", "lqr", seed=-1)
    with pytest.raises(quadctl.ParameterError, match="dispersion") as e:
        quadctl.sweep("step-1m", "lqr", {"mass": -0.1}, runs=2)
    assert e.value.name == "dispersion.mass" and e.value.value == -0.1
    with pytest.raises(ValueError, match="dispersion"):
        quadctl.sweep("step-1m", "lqr", {"weight": 0.1}, runs=2)
    with pytest.raises(ValueError, match="nope"):
        quadctl.sweep("step-1m", "nope", runs=2)
    with pytest.raises(ValueError, match="no-such"):
        quadctl.sweep("no-such", "lqr", runs=2)
    with pytest.raises(TypeError, match="controller"):
        quadctl.sweep("step-1m", quadctl.Lqr(quadctl.Params.belkheiri2012()), runs=2)
    with pytest.raises(TypeError, match="executor"):
        quadctl.sweep("step-1m", "lqr", runs=2, executor="pool")
    with pytest.raises(quadctl.SweepError, match="executor.*cluster unreachable") as e:
        quadctl.sweep("step-1m", "lqr", runs=3, duration=0.5, executor=RaisingExecutor())
    assert len(e.value.result) == 1  # run 0, timed here before any task
    with pytest.raises(TypeError, match="scenario"):
        quadctl.sweep(3, "lqr", runs=2)


def test_a_scenario_object_in_this_process(reference):
    s = quadctl.Scenario.builtin("step-1m")
    s.duration = 1.0
    kw = {k: v for k, v in KW.items() if k != "duration"}
    assert exact(quadctl.sweep(s, "lqr", **kw)) == exact(reference)


# A customized scenario (it pickles) and its runs on this process's threads.
CUSTOM_KW = {k: v for k, v in KW.items() if k != "duration"}


@pytest.fixture(scope="module")
def custom_reference():
    return quadctl.sweep(customized_scenario(), "lqr", chunk_size=1, **CUSTOM_KW)


def test_a_customized_scenario_on_a_process_pool_is_bit_identical(custom_reference):
    with cf.ProcessPoolExecutor(2) as ex:
        r = quadctl.sweep(customized_scenario(), "lqr", executor=ex, chunk_size=5, **CUSTOM_KW)
    assert r.scenario == "step-1m-custom" and r.failures == custom_reference.failures
    assert exact(r) == exact(custom_reference) and stats(r) == stats(custom_reference)


class KillAfter(cf.Executor):
    """Submits to `inner`; once `after` chunk tasks have finished (so the
    campaign is under way, other chunks queued or running), calls `kill`
    once, from another thread (a lost worker mid-campaign)."""

    def __init__(self, inner, after, kill):
        self.inner, self.after, self.kill = inner, after, kill
        self.finished, self.killed, self.lock = 0, None, threading.Lock()

    def _done(self, _):
        with self.lock:
            self.finished += 1
            go = self.finished == self.after
        if go:
            threading.Thread(target=self._kill).start()

    def _kill(self):
        self.killed = self.kill()

    def submit(self, fn, *args, **kwargs):
        f = self.inner.submit(fn, *args, **kwargs)
        if getattr(fn, "__name__", "") == "_task":
            f.add_done_callback(self._done)
        return f


# The worker-loss campaigns: enough chunks that some are still queued when
# the worker dies after the second one.
LOSS_KW = dict(CUSTOM_KW, runs=40)


@pytest.fixture(scope="module")
def loss_reference():
    return quadctl.sweep(customized_scenario(), "lqr", **LOSS_KW)


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        yield client


def test_dask_local_cluster_is_bit_identical(reference, dask_client):
    r = quadctl.sweep("step-1m", "lqr", executor=dask_client.get_executor(), chunk_size=4, **KW)
    assert exact(r) == exact(reference) and stats(r) == stats(reference)


def test_dask_a_killed_worker_is_retried(loss_reference, dask_client):
    pids = sorted(dask_client.run(os.getpid).values())
    assert len(pids) == 2

    def kill():
        os.kill(pids[0], signal.SIGKILL)
        return pids[0]

    ex = KillAfter(dask_client.get_executor(), 2, kill)
    r = quadctl.sweep(customized_scenario(), "lqr", executor=ex, chunk_size=2, **LOSS_KW)
    assert ex.killed == pids[0] and ex.finished >= 19  # every chunk came back
    assert r.complete and exact(r) == exact(loss_reference)
    # The nanny replaced the worker: the killed process is gone.
    dask_client.wait_for_workers(2, timeout=60)
    assert pids[0] not in dask_client.run(os.getpid).values()


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray", reason="Ray is not installed")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def test_ray_local_cluster_is_bit_identical(reference, ray_cluster):
    r = quadctl.sweep("step-1m", "lqr", executor=quadctl.RayExecutor(), chunk_size=4, **KW)
    assert exact(r) == exact(reference) and stats(r) == stats(reference)


def ray_task_workers():
    """Ray worker processes running a sweep chunk (Ray titles a worker
    with the task it runs: ``ray::_task``)."""
    import psutil

    out = []
    for p in psutil.process_iter(["pid", "cmdline"]):
        cmd = p.info["cmdline"] or []
        if cmd and cmd[0].startswith("ray::_task"):
            out.append(p.info["pid"])
    return out


def test_ray_a_killed_worker_is_retried(loss_reference, ray_cluster):
    def kill():
        for _ in range(2000):
            pids = ray_task_workers()
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                return pids[0]
            time.sleep(0.001)
        return None

    ex = KillAfter(quadctl.RayExecutor(), 2, kill)
    r = quadctl.sweep(customized_scenario(), "lqr", executor=ex, chunk_size=2, **LOSS_KW)
    assert ex.killed is not None  # a worker died while running a chunk
    assert r.complete and exact(r) == exact(loss_reference)
