//! The Rust half of `quadctl.sweep` (the Python half, in
//! `python/quadctl/sweep.py`, spreads chunks of runs over an executor).
//!
//! Run `i` of a sweep is [`quad_sim::sweep::sweep_run`], which depends only
//! on the seed and `i`; a chunk is a range of indices run in one task, and
//! the summary is [`quad_sim::sweep::summarize`] over the runs collected, so
//! the result is the `quad-sim sweep` result whatever the executor and the
//! number of workers. Runs cross process boundaries as plain tuples
//! (`(index, mass, end, error, metrics)` with the metrics as a tuple in
//! [`METRIC_FIELDS`] order), which pickle exactly.

use crate::convert::{guarded, value_error};
use crate::errors;
use crate::sim::{Scenario, SimResult};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use quad_sim::log::McapSink;
use quad_sim::run::Metrics;
use quad_sim::scenario::Scenario as RScenario;
use quad_sim::sweep::{
    check_sweep, summarize, sweep_run_logged, Dispersion, SweepConfig, SweepRun,
};
use quad_sim::{Registry, Run, SimError};
use std::path::{Path, PathBuf};

/// The fields of a run's metrics tuple, in order.
pub const METRIC_FIELDS: [&str; 18] = [
    "duration",
    "phi",
    "phi_state",
    "phi_control",
    "distance_mean",
    "distance_rms",
    "distance_std",
    "max_deviation",
    "max_deviation_time",
    "rmse_x",
    "rmse_y",
    "rmse_z",
    "max_tilt",
    "control_energy",
    "saturation_share",
    "controller_updates",
    "mean_solve_time",
    "max_solve_time",
];

type MetricsTuple = (
    (f64, f64, f64, f64, f64, f64, f64, f64, f64),
    (f64, f64, f64, f64, f64, f64, u64, f64, f64),
);

fn metrics_tuple(m: &Metrics) -> MetricsTuple {
    (
        (
            m.duration,
            m.phi,
            m.phi_state,
            m.phi_control,
            m.distance_mean,
            m.distance_rms,
            m.distance_std,
            m.max_deviation,
            m.max_deviation_time,
        ),
        (
            m.rmse[0],
            m.rmse[1],
            m.rmse[2],
            m.max_tilt,
            m.control_energy,
            m.saturation_share,
            m.controller_updates,
            m.mean_solve_time,
            m.max_solve_time,
        ),
    )
}

fn metrics_from(t: &MetricsTuple) -> Metrics {
    let (a, b) = t;
    Metrics {
        duration: a.0,
        phi: a.1,
        phi_state: a.2,
        phi_control: a.3,
        distance_mean: a.4,
        distance_rms: a.5,
        distance_std: a.6,
        max_deviation: a.7,
        max_deviation_time: a.8,
        rmse: [b.0, b.1, b.2],
        max_tilt: b.3,
        control_energy: b.4,
        saturation_share: b.5,
        controller_updates: b.6,
        mean_solve_time: b.7,
        max_solve_time: b.8,
    }
}

/// A run as it crosses process boundaries.
type RunTuple = (usize, f64, String, Option<String>, Option<MetricsTuple>);

/// The scenario argument: a shipped name or a `Scenario` (also the gym's).
pub(crate) fn scenario_arg(obj: &Bound<'_, PyAny>) -> PyResult<RScenario> {
    if let Ok(name) = obj.extract::<String>() {
        return quad_sim::catalog::scenario(&name).map_err(errors::sim);
    }
    match obj.cast::<Scenario>() {
        Ok(s) => Ok(s.borrow().inner.clone()),
        Err(_) => Err(crate::convert::type_error(
            "scenario must be a shipped scenario name (str) or a quadctl.Scenario",
        )),
    }
}

/// The scenario a sweep flies: the argument, with its duration overridden
/// when one is given.
fn swept_scenario(obj: &Bound<'_, PyAny>, duration: Option<f64>) -> PyResult<RScenario> {
    let mut s = scenario_arg(obj)?;
    if let Some(d) = duration {
        s.duration = crate::convert::finite(d, "duration")?;
    }
    Ok(s)
}

/// The plant dispersions of a dispersion dict: any of ``mass``,
/// ``inertia``, ``drag``, ``wind`` over `base` (the missing ones keep its
/// values), checked by quad-sim's [`Dispersion::validate`]. Keys in
/// `extra` are the caller's to read (the gym's ``motor``, ``latency``);
/// any other key is refused. Shared by the sweep and the gym.
pub(crate) fn dispersion_arg(
    d: Option<&Bound<'_, PyDict>>,
    base: Dispersion,
    extra: &[&str],
) -> PyResult<Dispersion> {
    let mut out = base;
    let Some(d) = d else { return Ok(out) };
    for (k, v) in d.iter() {
        let key: String = k.extract().unwrap_or_default();
        let slot = match key.as_str() {
            "mass" => &mut out.mass,
            "inertia" => &mut out.inertia,
            "drag" => &mut out.drag,
            "wind" => &mut out.wind,
            k if extra.contains(&k) => continue,
            _ => {
                let mut known = vec!["mass", "inertia", "drag", "wind"];
                known.extend_from_slice(extra);
                return Err(value_error(format!(
                    "dispersion has no entry {key:?} (known: {})",
                    known.join(", ")
                )));
            }
        };
        *slot = v.extract::<f64>().map_err(|_| {
            crate::convert::type_error(format!("dispersion[{key:?}] must be a number"))
        })?;
    }
    out.validate().map_err(|e| match e {
        SimError::BadNumber {
            what,
            value,
            expected,
        } => {
            let name = what.trim_start_matches('-');
            let msg = format!("dispersion.{name} must be {expected}, got {value}");
            let err = crate::errors::ParameterError::new_err(msg);
            Python::attach(|py| {
                let v = err.value(py);
                let _ = v.setattr("name", format!("dispersion.{name}"));
                let _ = v.setattr("value", value.parse::<f64>().unwrap_or(f64::NAN));
            });
            err
        }
        e => errors::sim(e),
    })?;
    Ok(out)
}

fn config(runs: usize, seed: u64, dispersion: Option<&Bound<'_, PyDict>>) -> PyResult<SweepConfig> {
    Ok(SweepConfig {
        runs,
        seed,
        dispersion: dispersion_arg(dispersion, Dispersion::default(), &[])?,
        threads: 1,
    })
}

/// Checks a sweep before any run (dispersions, run count, controller name,
/// scenario and controller setup); raises as :func:`quadctl.sweep` does.
#[pyfunction]
#[pyo3(signature = (scenario, controller, runs, seed, dispersion = None, duration = None))]
pub fn _sweep_check(
    scenario: &Bound<'_, PyAny>,
    controller: &str,
    runs: usize,
    seed: u64,
    dispersion: Option<&Bound<'_, PyDict>>,
    duration: Option<f64>,
) -> PyResult<String> {
    guarded(|| {
        let s = swept_scenario(scenario, duration)?;
        let cfg = config(runs, seed, dispersion)?;
        check_sweep(&s, controller, &Registry::builtin(), &cfg).map_err(errors::sim)?;
        Ok(s.name.clone())
    })
}

fn run_tuple(r: SweepRun) -> RunTuple {
    (
        r.index,
        r.mass,
        r.end,
        r.error,
        r.metrics.as_ref().map(metrics_tuple),
    )
}

/// The file of run `index`'s trace in `dir`, with extension `ext`
/// (``run-0000042.mcap``; `quadctl.sweep` names them the same way).
pub fn trace_path(dir: &Path, index: usize, ext: &str) -> PathBuf {
    dir.join(format!("run-{index:07}.{ext}"))
}

/// Runs ``start..stop`` of a sweep, without the GIL: each run's MCAP log
/// written to `mcap` (a directory) if given, each run's [`Run`] kept if
/// `keep`.
#[allow(clippy::too_many_arguments)]
fn chunk(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: &str,
    runs: usize,
    seed: u64,
    (start, stop): (usize, usize),
    dispersion: Option<&Bound<'_, PyDict>>,
    duration: Option<f64>,
    mcap: Option<&Path>,
    keep: bool,
) -> PyResult<Vec<(SweepRun, Option<Run>)>> {
    let s = swept_scenario(scenario, duration)?;
    let cfg = config(runs, seed, dispersion)?;
    if !(start <= stop && stop <= runs) {
        return Err(value_error(format!(
            "chunk {start}..{stop} is not inside 0..{runs}"
        )));
    }
    let registry = Registry::builtin();
    py.detach(|| {
        (start..stop)
            .map(|i| {
                let Some(dir) = mcap else {
                    let (r, run) = sweep_run_logged(&s, controller, &registry, &cfg, i, None);
                    return Ok((r, run.filter(|_| keep)));
                };
                let mut sink = McapSink::create(trace_path(dir, i, "mcap"))?;
                let (r, run) =
                    sweep_run_logged(&s, controller, &registry, &cfg, i, Some(&mut sink));
                sink.finish()?;
                Ok((r, run.filter(|_| keep)))
            })
            .collect::<Result<Vec<_>, SimError>>()
    })
    .map_err(errors::sim)
}

/// Runs ``start <= i < stop`` of a sweep of ``runs`` runs (one task of
/// :func:`quadctl.sweep`), in this thread without the GIL; returns them
/// as tuples ``(index, mass, end, error, metrics)``. With ``mcap`` (a
/// directory), each run's trace is written there as quad-sim's MCAP log
/// (``run-0000042.mcap``).
#[pyfunction]
#[pyo3(signature = (scenario, controller, runs, seed, start, stop, dispersion = None, duration = None, mcap = None))]
#[allow(clippy::too_many_arguments)]
pub fn _sweep_chunk(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: &str,
    runs: usize,
    seed: u64,
    start: usize,
    stop: usize,
    dispersion: Option<&Bound<'_, PyDict>>,
    duration: Option<f64>,
    mcap: Option<PathBuf>,
) -> PyResult<Vec<RunTuple>> {
    guarded(|| {
        let out = chunk(
            py,
            scenario,
            controller,
            runs,
            seed,
            (start, stop),
            dispersion,
            duration,
            mcap.as_deref(),
            false,
        )?;
        Ok(out.into_iter().map(|(r, _)| run_tuple(r)).collect())
    })
}

/// :func:`_sweep_chunk` keeping each run's series: a list of ``(run
/// tuple, SimResult or None)`` (None for a run that could not be set up),
/// for the Parquet traces of :func:`quadctl.sweep`.
#[pyfunction]
#[pyo3(signature = (scenario, controller, runs, seed, start, stop, dispersion = None, duration = None))]
#[allow(clippy::too_many_arguments)]
pub fn _sweep_chunk_series(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    controller: &str,
    runs: usize,
    seed: u64,
    start: usize,
    stop: usize,
    dispersion: Option<&Bound<'_, PyDict>>,
    duration: Option<f64>,
) -> PyResult<Vec<(RunTuple, Option<SimResult>)>> {
    guarded(|| {
        let out = chunk(
            py,
            scenario,
            controller,
            runs,
            seed,
            (start, stop),
            dispersion,
            duration,
            None,
            true,
        )?;
        Ok(out
            .into_iter()
            .map(|(r, run)| (run_tuple(r), run.map(SimResult::from_run)))
            .collect())
    })
}

/// The summary of a sweep's runs (tuples from :func:`_sweep_chunk`, any
/// order): ``text`` (the table ``quad-sim sweep`` prints), ``failures``,
/// ``stats`` (key -> ``(label, median, p95, worst)``) and ``criteria``
/// (key -> per-run values, index order; NaN for a run without metrics).
#[pyfunction]
pub fn _sweep_summary<'py>(
    py: Python<'py>,
    scenario: &str,
    controller: &str,
    runs: Vec<RunTuple>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let mut rs: Vec<SweepRun> = runs
            .into_iter()
            .map(|(index, mass, end, error, m)| SweepRun {
                index,
                mass,
                end,
                error,
                metrics: m.as_ref().map(metrics_from),
            })
            .collect();
        rs.sort_by_key(|r| r.index);
        let res = summarize(scenario, controller, rs);
        let d = PyDict::new(py);
        d.set_item("text", res.text())?;
        d.set_item("failures", res.failures)?;
        let stats = PyDict::new(py);
        for s in &res.stats {
            stats.set_item(
                s.key,
                PyTuple::new(
                    py,
                    [
                        s.label.into_pyobject(py)?.into_any(),
                        s.median.into_pyobject(py)?.into_any(),
                        s.p95.into_pyobject(py)?.into_any(),
                        s.worst.into_pyobject(py)?.into_any(),
                    ],
                )?,
            )?;
        }
        d.set_item("stats", stats)?;
        let crit = PyDict::new(py);
        for c in quad_sim::CRITERIA.iter() {
            let v: Vec<f64> = res
                .runs
                .iter()
                .map(|r| r.metrics.as_ref().map_or(f64::NAN, |m| (c.value)(m)))
                .collect();
            crit.set_item(c.key, v)?;
        }
        d.set_item("criteria", crit)?;
        Ok(d)
    })
}
