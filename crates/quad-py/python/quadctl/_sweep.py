"""Monte Carlo sweeps over any ``concurrent.futures.Executor`` (``quadctl.sweep``)."""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import statistics
import time
from typing import Any, Callable, Dict, List, Optional, Union

from . import _quadctl as _ext

__all__ = ["sweep", "SweepResult", "SweepError", "RayExecutor", "trace_path", "trace_table"]

# Per-task overhead allowed, as a share of the task's run time.
_OVERHEAD_SHARE = 0.05


# The trace formats of ``sweep(traces=...)`` and their file extensions.
TRACE_FORMATS = {"parquet": "parquet", "mcap": "mcap"}


def trace_path(directory, index, fmt="parquet"):
    """The file of run ``index``'s trace in ``directory``
    (``run-0000042.parquet``), as :func:`sweep` names them."""
    return os.path.join(os.fspath(directory), f"run-{index:07d}.{TRACE_FORMATS[fmt]}")


def trace_table(result, **metadata):
    """A run's series (a :class:`SimResult`) as a ``pyarrow.Table``, one
    row per recorded sample: ``t``, the state (``x`` ... ``r``, true
    plant), the reference position (``ref_x``, ``ref_y``, ``ref_z``), the
    wrench the rotors produce (``T``, ``tau_x``, ``tau_y``, ``tau_z``),
    the commanded and actual rotor speeds (``rotor_command_0`` ...,
    ``rotor_speed_0`` ..., rad/s) and the wind (``wind_x`` ...), float64;
    ``metadata`` (and the run's ``end``, ``scenario``, ``controller``) as
    the schema's metadata (strings). Needs pyarrow."""
    import pyarrow as pa

    from . import STATE_LABELS, WRENCH_LABELS

    cols = {"t": result.t}
    for name, arr, labels in [
        ("state", result.state, STATE_LABELS),
        ("reference_position", result.reference_position, ("ref_x", "ref_y", "ref_z")),
        ("applied", result.applied, WRENCH_LABELS),
        ("rotor_command", result.rotor_command, [f"rotor_command_{i}" for i in range(4)]),
        ("rotor_speeds", result.rotor_speeds, [f"rotor_speed_{i}" for i in range(4)]),
        ("wind", result.wind, ("wind_x", "wind_y", "wind_z")),
    ]:
        for j, label in enumerate(labels):
            cols[label] = arr[:, j]
    meta = {"scenario": result.scenario, "controller": result.controller, "end": result.end}
    meta.update(metadata)
    table = pa.table(cols)
    return table.replace_schema_metadata({str(k): str(v) for k, v in meta.items()})


def _write_parquet(path, table):
    """Writes atomically: a task rerun after a lost worker never leaves a
    half-written file behind."""
    import pyarrow.parquet as pq

    tmp = f"{path}.{os.getpid()}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _task(scenario, controller, runs, seed, start, stop, dispersion, duration, traces=None):
    """One chunk of runs (what the workers execute); returns the runs and
    the time they took in the worker, s. ``traces``: None or ``(directory,
    format)``, each run's trace written there (see :func:`sweep`)."""
    t0 = time.perf_counter()
    args = (scenario, controller, runs, seed, start, stop, dispersion, duration)
    if traces is None:
        rows = _ext._sweep_chunk(*args)
    else:
        directory, fmt = traces
        os.makedirs(directory, exist_ok=True)
        if fmt == "mcap":
            rows = _ext._sweep_chunk(*args, mcap=directory)
        else:
            rows = []
            for row, res in _ext._sweep_chunk_series(*args):
                rows.append(row)
                if res is not None:
                    table = trace_table(res, index=row[0], seed=seed, mass=repr(row[1]))
                    _write_parquet(trace_path(directory, row[0], fmt), table)
    return rows, time.perf_counter() - t0


def _noop():
    return None


class SweepResult:
    """The outcome of :func:`quadctl.sweep`: the table ``quad-sim sweep``
    prints (``text``, ``str(result)``), ``stats`` (criterion key ->
    ``(label, median, p95, worst)``; p95 is the 5th percentile and worst the
    smallest for ``duration``), ``failures``, and ``runs``: one row per run
    as a dict of equal-length columns (``index``, ``mass``, ``end``,
    ``error`` and every criterion), ready for ``pandas.DataFrame(result.runs)``
    (:meth:`to_pandas`) or ``pyarrow.table(result.runs)`` (:meth:`to_arrow`).
    With ``sweep(traces=...)``, ``runs["trace"]`` is each run's trace
    file (None for a run that could not be set up).
    ``complete`` is False for the partial result of an interrupted
    campaign (``len(result)`` runs of ``requested``). ``timing``: chunk
    size, number of tasks, mean task time in the workers, the measured
    per-task overhead (a no-op task's round trip) and its share of a
    task's time, and the wall time, s.
    """

    def __init__(self, name, controller, rows, requested, timing, traces=None):
        s = _ext._sweep_summary(name, controller, rows)
        rows = sorted(rows, key=lambda r: r[0])
        self.scenario = name
        self.controller = controller
        self.text: str = s["text"]
        self.failures: int = s["failures"]
        self.stats: Dict[str, tuple] = s["stats"]
        self.requested = requested
        self.complete = len(rows) == requested
        self.timing: Dict[str, Any] = timing
        runs: Dict[str, list] = {
            "index": [r[0] for r in rows],
            "mass": [r[1] for r in rows],
            "end": [r[2] for r in rows],
            "error": [r[3] for r in rows],
        }
        runs.update(s["criteria"])
        if traces is not None:
            # A run that could not be set up has no trace.
            runs["trace"] = [
                trace_path(traces[0], r[0], traces[1]) if r[4] is not None else None for r in rows
            ]
        self.runs = runs
        self._rows = rows

    def __len__(self):
        return len(self._rows)

    def __str__(self):
        return self.text

    def __repr__(self):
        return (
            f"SweepResult({self.scenario!r}, {self.controller!r}, runs={len(self)}"
            f"/{self.requested}, failures={self.failures})"
        )

    def to_pandas(self):
        """The per-run table as a ``pandas.DataFrame`` (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.runs)

    def to_arrow(self):
        """The per-run table as a ``pyarrow.Table`` (needs pyarrow)."""
        import pyarrow as pa

        return pa.table(self.runs)

    def raw_runs(self) -> List[tuple]:
        """The runs as exchanged with the workers: ``(index, mass, end,
        error, metrics)``, metrics a pair of tuples in
        ``SWEEP_METRIC_FIELDS`` order (or None), exactly as computed."""
        return list(self._rows)


class SweepError(RuntimeError):
    """A campaign that could not finish: a chunk kept failing on the
    executor (after the retries), or the campaign was interrupted.
    ``result`` is the :class:`SweepResult` of the runs that finished
    (``complete`` False), ``chunk`` the ``(start, stop)`` run range that
    failed (None for an interruption)."""

    def __init__(self, msg, result, chunk=None):
        super().__init__(msg)
        self.result = result
        self.chunk = chunk


class RayExecutor(cf.Executor):
    """A ``concurrent.futures.Executor`` over Ray tasks, for
    :func:`quadctl.sweep` on a Ray cluster (Ray has no executor of its
    own): ``submit`` runs the function as a Ray task (``ray.remote`` with
    ``options``, by default ``max_retries=3``, so a task whose worker dies
    is rerun by Ray) and returns ``ObjectRef.future()``. Call
    ``ray.init(...)`` first (``ray.init(address="auto")`` on a cluster).

    >>> import ray, quadctl                                  # doctest: +SKIP
    >>> ray.init(address="auto")                             # doctest: +SKIP
    >>> quadctl.sweep("step-1m", "lqr", runs=10**6, executor=quadctl.RayExecutor())  # doctest: +SKIP
    """

    def __init__(self, **options):
        import ray

        self._ray = ray
        self._options = {"max_retries": 3, **options}
        self._remote = {}

    def submit(self, fn, /, *args, **kwargs):
        """Runs ``fn(*args, **kwargs)`` as a Ray task; returns its
        ``concurrent.futures.Future``."""
        r = self._remote.get(fn)
        if r is None:
            r = self._remote[fn] = self._ray.remote(**self._options)(fn)
        return r.remote(*args, **kwargs).future()


def _int_arg(v, name, lo):
    if isinstance(v, bool) or not isinstance(v, int):
        try:
            import numpy as np

            if isinstance(v, np.integer):
                v = int(v)
            else:
                raise TypeError
        except TypeError:
            raise TypeError(f"{name} must be an integer, got {v!r}") from None
    if v < lo:
        raise ValueError(f"{name} must be at least {lo}, got {v}")
    return v


def _workers(ex) -> int:
    return getattr(ex, "_max_workers", None) or os.cpu_count() or 1


def _replacement(ex, factory):
    """A fresh executor for one broken by a lost worker, or None."""
    if factory is not None:
        return factory()
    if isinstance(ex, cf.ProcessPoolExecutor):
        return cf.ProcessPoolExecutor(max_workers=ex._max_workers, mp_context=ex._mp_context)
    return None


def sweep(
    scenario,
    controller: str,
    dispersion: Optional[Dict[str, float]] = None,
    runs: int = 100,
    seed: int = 0,
    executor: Union[cf.Executor, Callable[[], cf.Executor], None] = None,
    *,
    chunk_size: Optional[int] = None,
    duration: Optional[float] = None,
    retries: int = 2,
    traces=None,
    trace_format: str = "parquet",
) -> SweepResult:
    """Monte Carlo over parameter dispersions: ``runs`` closed-loop runs of
    ``scenario`` (a shipped name such as ``"step-1m"``, or a
    :class:`Scenario`, customized or not: it pickles, so it goes to the
    workers of any executor and runs there the same bits) flown by the
    registered ``controller`` (``"lqr"``, ...) on plants dispersed by
    ``dispersion`` (``mass``, ``inertia``, ``drag``: relative half-widths;
    ``wind``: m/s; missing entries at quad-sim's defaults 0.1, 0.15, 0.3,
    1.0), exactly as ``quad-sim sweep``: run ``i`` depends only on
    ``(seed, i)``, so the result is the same bit for bit whatever the
    executor and its number of workers (the wall-clock solve-time columns
    aside). ``duration`` (s) overrides the scenario's.

    ``executor``: any ``concurrent.futures.Executor`` (a
    ``ProcessPoolExecutor``, ``distributed.Client(...).get_executor()``, an
    executor over Ray tasks...), or a callable that makes one (then it is
    also used to replace an executor broken by a lost worker, and shut down
    at the end). None runs the chunks on this process's cores (threads; the
    runs release the GIL). Runs are sent in chunks of ``chunk_size``
    (default: measured, so that the per-task overhead, timed with a no-op
    task, stays under 5 % of a task's run time). A chunk whose task raises
    is resubmitted up to ``retries`` times; a ``ProcessPoolExecutor``
    broken by a killed worker is replaced by a new pool of the same size.
    If a chunk still fails, or the campaign is interrupted, a
    :class:`SweepError` is raised whose ``result`` holds the runs that
    finished.

    Only per-run metrics come back. ``traces`` (a directory, created if
    missing; on a cluster, one every worker can write to) also writes each
    run's recorded series there, one file per run named by
    :func:`trace_path` (``run-0000042.parquet``) as the worker finishes
    it, so a large campaign never holds its trajectories in memory:
    ``trace_format="parquet"`` (the default; needs pyarrow on the
    workers): the table of :func:`trace_table`; ``"mcap"``: quad-sim's
    MCAP log of the run (as ``simulate(..., mcap=...)`` writes it).

    Returns a :class:`SweepResult`. Bad input raises before any run:
    ``ValueError`` (``ParameterError`` for a dispersion out of range,
    naming it: ``dispersion.mass``), ``TypeError`` for wrong types, both
    naming the argument.

    >>> import quadctl
    >>> r = quadctl.sweep("step-1m", "lqr", {"mass": 0.1}, runs=4, seed=1, duration=1.0)
    >>> len(r), r.failures, sorted(r.runs)[:3]
    (4, 0, ['control_energy', 'distance_mean', 'distance_rms'])
    >>> print(r.text.splitlines()[0])
    step-1m / lqr: 4 runs, 0 failed
    """
    runs = _int_arg(runs, "runs", 1)
    seed = _int_arg(seed, "seed", 0) % (1 << 64)
    retries = _int_arg(retries, "retries", 0)
    if chunk_size is not None:
        chunk_size = _int_arg(chunk_size, "chunk_size", 1)
    if not isinstance(controller, str):
        raise TypeError(
            f"controller must be a registered controller name (str), got {type(controller).__name__}"
        )
    if dispersion is not None and not isinstance(dispersion, dict):
        raise TypeError(f"dispersion must be a dict or None, got {type(dispersion).__name__}")
    factory = None
    if executor is not None and not isinstance(executor, cf.Executor):
        if not callable(executor):
            raise TypeError(
                "executor must be a concurrent.futures.Executor, a callable returning one, "
                f"or None, got {type(executor).__name__}"
            )
        factory = executor
    if trace_format not in TRACE_FORMATS:
        raise ValueError(
            f"trace_format must be one of {', '.join(map(repr, TRACE_FORMATS))}, got {trace_format!r}"
        )
    if traces is not None:
        if not isinstance(traces, (str, os.PathLike)):
            raise TypeError(f"traces must be a directory (str or os.PathLike) or None, got {type(traces).__name__}")
        traces = (os.path.abspath(os.fspath(traces)), trace_format)
        if trace_format == "parquet":
            import pyarrow  # noqa: F401 - fail here, not in every worker
        os.makedirs(traces[0], exist_ok=True)
    name = _ext._sweep_check(scenario, controller, runs, seed, dispersion, duration)

    wall0 = time.perf_counter()
    owned = []
    if factory is not None:
        ex = factory()
        if not isinstance(ex, cf.Executor):
            raise TypeError(f"executor() must return a concurrent.futures.Executor, got {type(ex).__name__}")
        owned.append(ex)
    elif executor is None:
        ex = cf.ThreadPoolExecutor(max_workers=os.cpu_count() or 1)
        owned.append(ex)
    else:
        ex = executor
    args = (scenario, controller, runs, seed)
    rows: List[tuple] = []
    task_times: List[float] = []
    timing: Dict[str, Any] = {}

    def partial(msg, chunk=None):
        timing["wall"] = time.perf_counter() - wall0
        res = SweepResult(name, controller, rows, runs, timing, traces)
        err = SweepError(msg, res, chunk)
        return err

    try:
        # The cost of one run here and one no-op task on the executor (the
        # first no-op also starts the workers, so it is not counted).
        first, t_run = _task(*args, 0, 1, dispersion, duration, traces)
        rows.extend(first)
        for attempt in range(retries + 2):
            try:
                ex.submit(_noop).result()
                rts = []
                for _ in range(3):
                    t0 = time.perf_counter()
                    ex.submit(_noop).result()
                    rts.append(time.perf_counter() - t0)
                break
            except cf.BrokenExecutor as e:
                new = _replacement(ex, factory)
                if new is None or attempt > retries:
                    raise partial(f"executor is broken: {type(e).__name__}: {e}") from e
                if ex in owned:
                    ex.shutdown(wait=False)
                ex = new
                owned.append(ex)
            except Exception as e:  # noqa: BLE001 - any executor failure
                raise partial(f"executor failed on a no-op task: {type(e).__name__}: {e}") from e
        overhead = statistics.median(rts)
        if chunk_size is None:
            # Twice what 5 % needs: the overhead measured idle grows when
            # the workers are busy.
            chunk_size = max(1, math.ceil(2 * overhead / (_OVERHEAD_SHARE * max(t_run, 1e-9))))
            chunk_size = min(chunk_size, max(1, math.ceil((runs - 1) / _workers(ex))))
        chunks = [(a, min(a + chunk_size, runs)) for a in range(1, runs, chunk_size)]
        attempts = {c: 0 for c in chunks}
        pending: Dict[cf.Future, tuple] = {}

        def submit(c):
            pending[ex.submit(_task, *args, c[0], c[1], dispersion, duration, traces)] = c

        for c in chunks:
            submit(c)
        while pending:
            done, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            broken = False
            failed = []
            for f in done:
                c = pending.pop(f)
                try:
                    out, t = f.result()
                except cf.BrokenExecutor:
                    broken = True
                    failed.append(c)
                    continue
                except Exception as e:  # noqa: BLE001 - retried, then reported
                    attempts[c] += 1
                    if attempts[c] > retries:
                        for g in pending:
                            g.cancel()
                        raise partial(
                            f"executor: runs {c[0]}..{c[1]} failed {attempts[c]} times, last with "
                            f"{type(e).__name__}: {e}",
                            c,
                        ) from e
                    failed.append(c)
                    continue
                rows.extend(out)
                task_times.append(t)
            if broken:
                # Every other task of a broken pool fails too: collect them
                # and start over on a new executor.
                failed += list(pending.values())
                pending.clear()
                new = _replacement(ex, factory)
                if new is None:
                    raise partial(
                        f"executor is broken (a worker was lost) and {type(ex).__name__} "
                        "cannot be replaced: pass a callable that makes the executor"
                    )
                for c in failed:
                    attempts[c] += 1
                    if attempts[c] > retries + 1:
                        raise partial(f"executor: runs {c[0]}..{c[1]} lost {attempts[c]} times", c)
                if ex in owned:
                    ex.shutdown(wait=False)
                ex = new
                owned.append(ex)
            for c in failed:
                submit(c)
    except SweepError:
        raise
    except BaseException as e:
        raise partial(f"sweep interrupted by {type(e).__name__}: {e}") from e
    finally:
        for e in owned:
            e.shutdown(wait=False, cancel_futures=True)
    mean_task = statistics.fmean(task_times) if task_times else t_run
    timing.update(
        chunk_size=chunk_size,
        tasks=len(task_times),
        run_time=t_run,
        mean_task_time=mean_task,
        task_overhead=overhead,
        overhead_share=overhead / mean_task if mean_task > 0 else float("nan"),
        wall=time.perf_counter() - wall0,
    )
    return SweepResult(name, controller, rows, runs, timing, traces)
