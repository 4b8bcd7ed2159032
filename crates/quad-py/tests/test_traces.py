"""Per-run traces of quadctl.sweep (``traces=DIR``): Parquet tables
(pyarrow) or quad-sim's MCAP logs, one file per run, written by the
workers. A trace is the run's recorded series bit for bit, whatever the
executor."""

import concurrent.futures as cf
import os

import numpy as np
import pytest

import quadctl
from conftest import customized_scenario
from test_mcap import read as read_mcap

pa = pytest.importorskip("pyarrow", reason="pyarrow is not installed (quadctl[sweep])")
pq = pytest.importorskip("pyarrow.parquet")

# No dispersion: run i is the scenario flown with seed `seed + i`, which
# simulate() reproduces.
ZERO = {"mass": 0.0, "inertia": 0.0, "drag": 0.0, "wind": 0.0}


def scenario():
    s = quadctl.Scenario.builtin("step-1m")
    s.duration = 0.5
    s.noise = "typical"  # seeded per run: every run differs
    return s


def same_table(a, b):
    assert a.column_names == b.column_names
    for k in a.column_names:
        x, y = a.column(k).to_numpy(), b.column(k).to_numpy()
        assert x.dtype == np.float64 and x.tobytes() == y.tobytes(), k


def test_parquet_traces_are_the_runs_series(tmp_path):
    r = quadctl.sweep(scenario(), "lqr", ZERO, runs=3, seed=5, traces=tmp_path)
    plain = quadctl.sweep(scenario(), "lqr", ZERO, runs=3, seed=5)
    assert r.runs["trace"] == [quadctl.trace_path(tmp_path, i) for i in range(3)]
    assert sorted(os.listdir(tmp_path)) == [f"run-000000{i}.parquet" for i in range(3)]
    # Writing traces changes no metric.
    drop = {"mean_solve_us", "max_solve_us"}
    assert {k: v for k, v in r.runs.items() if k not in drop | {"trace"}} == {
        k: v for k, v in plain.runs.items() if k not in drop
    }
    states = []
    for i in range(3):
        t = pq.read_table(r.runs["trace"][i])
        s = scenario()
        s.seed = 5 + i
        ref = quadctl.simulate(s, "lqr")
        same_table(t, quadctl.trace_table(ref))
        assert t.num_rows == len(ref.t) == 51
        assert t.column_names[:13] == ["t", *quadctl.STATE_LABELS]
        meta = t.schema.metadata
        assert meta[b"index"] == str(i).encode() and meta[b"end"] == b"completed"
        assert meta[b"scenario"] == b"step-1m" and meta[b"controller"] == b"lqr"
        states.append(t.column("x").to_numpy())
    assert states[0].tobytes() != states[1].tobytes()  # the seeds differ


def test_traces_on_a_process_pool_equal_the_threads(tmp_path):
    kw = dict(dispersion={"mass": 0.1, "wind": 0.5}, runs=6, seed=3)
    quadctl.sweep(customized_scenario(), "lqr", traces=tmp_path / "threads", **kw)
    with cf.ProcessPoolExecutor(2) as ex:
        r = quadctl.sweep(customized_scenario(), "lqr", executor=ex, chunk_size=2,
                          traces=tmp_path / "pool", **kw)
    assert r.complete
    for i in range(6):
        same_table(pq.read_table(quadctl.trace_path(tmp_path / "pool", i)),
                   pq.read_table(quadctl.trace_path(tmp_path / "threads", i)))
    # The per-run table, with the trace files, as Arrow and pandas.
    table = r.to_arrow()
    assert table.num_rows == 6 and "trace" in table.column_names


def test_mcap_traces_are_quad_sims_logs(tmp_path):
    r = quadctl.sweep(scenario(), "lqr", ZERO, runs=2, seed=5, traces=tmp_path, trace_format="mcap")
    assert r.runs["trace"] == [quadctl.trace_path(tmp_path, i, "mcap") for i in range(2)]
    for i in range(2):
        s = scenario()
        s.seed = 5 + i
        ref = quadctl.simulate(s, "lqr", mcap=str(tmp_path / f"ref-{i}.mcap"))
        summary, messages = read_mcap(r.runs["trace"][i])
        _, ref_messages = read_mcap(tmp_path / f"ref-{i}.mcap")
        assert set(messages) == set(ref_messages)
        assert {k: len(v) for k, v in messages.items()} == {k: len(v) for k, v in ref_messages.items()}
        # JSON holds the shortest round-trip decimal: positions are bit-exact.
        x = np.array([d["position"]["x"] for *_, d in messages["/state"]])
        assert x.tobytes() == ref.state[:, 0].tobytes()


def test_bad_trace_arguments_name_the_argument(tmp_path):
    with pytest.raises(ValueError, match="trace_format"):
        quadctl.sweep("step-1m", "lqr", runs=2, traces=tmp_path, trace_format="csv")
    with pytest.raises(TypeError, match="traces"):
        quadctl.sweep("step-1m", "lqr", runs=2, traces=3)
