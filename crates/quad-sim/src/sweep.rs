//! Monte Carlo over parameter dispersions, in parallel over cores.
//!
//! Run `i` of a sweep with seed `S` disperses the *plant* (the controller
//! keeps believing the nominal airframe, which is the point: robustness to
//! what it does not know) with its own random stream `(S, i)`, and runs with
//! scenario seed `S + i` for sensor noise and turbulence. The result of run
//! `i` depends only on `(S, i)`, never on how runs were spread over threads.
//!
//! Dispersions (uniform factors, so no draw is ever unphysical):
//! - mass `m (1 + u)`, `u` in `[-mass, mass]`;
//! - inertia: the whole tensor times `(1 + u)`, `u` in `[-inertia, inertia]`
//!   (one factor, so the tensor stays physical: scaling each principal
//!   moment on its own could break `I_1 + I_2 >= I_3`);
//! - drag: every aerodynamic coefficient times `(1 + u)`, `u` in
//!   `[-drag, drag]` (no effect on a drag-free airframe);
//! - wind: a constant horizontal wind with independent normal components of
//!   standard deviation `wind` m/s added to the scenario's (acts only
//!   through drag).

use crate::error::SimError;
use crate::registry::Registry;
use crate::rng::Rng;
use crate::run::{Metrics, Run, CRITERIA};
use crate::scenario::Scenario;
use nalgebra::Vector3;
use quad_model::Params;
use serde::Serialize;

/// How far the plant is dispersed (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Dispersion {
    /// Relative half-width of the mass factor.
    pub mass: f64,
    /// Relative half-width of the inertia factor.
    pub inertia: f64,
    /// Relative half-width of the drag factor.
    pub drag: f64,
    /// Standard deviation of each horizontal wind component, m/s.
    pub wind: f64,
}

impl Default for Dispersion {
    /// Mass +-10 %, inertia +-15 %, drag +-30 %, wind 1 m/s.
    fn default() -> Self {
        Self {
            mass: 0.10,
            inertia: 0.15,
            drag: 0.30,
            wind: 1.0,
        }
    }
}

impl Dispersion {
    /// Refuses a spread that is negative, not finite or too wide for the
    /// draw to stay physical ([`SimError::BadNumber`] naming the CLI flag,
    /// `--mass`, ...).
    pub fn validate(&self) -> Result<(), SimError> {
        for (what, v, max) in [
            ("--mass", self.mass, 0.9),
            ("--inertia", self.inertia, 0.9),
            ("--drag", self.drag, 1.0),
            ("--wind", self.wind, 50.0),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(SimError::BadNumber {
                    what: what.to_string(),
                    value: v.to_string(),
                    expected: format!("a number in [0, {max}]"),
                });
            }
        }
        Ok(())
    }
}

/// `scenario` with its plant dispersed by one draw from `rng`.
pub fn disperse(scenario: &Scenario, d: &Dispersion, rng: &mut Rng) -> Result<Scenario, SimError> {
    let mut s = scenario.clone();
    let mut frame = *s.plant.airframe();
    frame.mass *= 1.0 + rng.uniform_in(-d.mass, d.mass);
    frame.inertia *= 1.0 + rng.uniform_in(-d.inertia, d.inertia);
    let k = 1.0 + rng.uniform_in(-d.drag, d.drag);
    let a = &mut frame.aero;
    a.c_a *= k;
    a.c_b *= k;
    a.c_dx *= k;
    a.c_dy *= k;
    a.c_drag *= k;
    a.quadratic *= k;
    s.plant = Params::new(frame)?;
    s.disturbances.wind.constant += Vector3::new(d.wind * rng.normal(), d.wind * rng.normal(), 0.0);
    Ok(s)
}

/// What to sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepConfig {
    /// Number of runs.
    pub runs: usize,
    /// Seed of the whole sweep.
    pub seed: u64,
    /// Dispersions.
    pub dispersion: Dispersion,
    /// Worker threads (0: one per core).
    pub threads: usize,
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRun {
    /// Run index.
    pub index: usize,
    /// Plant mass drawn, kg.
    pub mass: f64,
    /// `"completed"` or the error kind.
    pub end: String,
    /// The error message, if it stopped early.
    pub error: Option<String>,
    /// Its metrics.
    pub metrics: Option<Metrics>,
}

/// Summary statistics of one criterion over the completed runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stat {
    /// Criterion key.
    pub key: &'static str,
    /// Criterion label.
    pub label: &'static str,
    /// Median.
    pub median: f64,
    /// 95th percentile (nearest rank; for "flown" the 5th, the bad tail).
    pub p95: f64,
    /// Worst value (largest; smallest for "flown").
    pub worst: f64,
}

/// The outcome of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepResult {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Runs, by index.
    pub runs: Vec<SweepRun>,
    /// Runs that stopped early (crash, divergence, controller error...).
    pub failures: usize,
    /// Statistics over the completed runs, one per criterion.
    pub stats: Vec<Stat>,
}

pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn statistics(runs: &[SweepRun]) -> Vec<Stat> {
    CRITERIA
        .iter()
        .map(|k| {
            let mut v: Vec<f64> = runs
                .iter()
                .filter(|r| r.error.is_none())
                .filter_map(|r| r.metrics.as_ref().map(|m| (k.value)(m)))
                .filter(|x| x.is_finite())
                .collect();
            v.sort_by(|a, b| a.total_cmp(b));
            let higher_is_better = k.key == "duration";
            let median = if v.is_empty() {
                f64::NAN
            } else if v.len() % 2 == 1 {
                v[v.len() / 2]
            } else {
                0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
            };
            let (p95, worst) = if higher_is_better {
                (percentile(&v, 0.05), v.first().copied().unwrap_or(f64::NAN))
            } else {
                (percentile(&v, 0.95), v.last().copied().unwrap_or(f64::NAN))
            };
            Stat {
                key: k.key,
                label: k.label,
                median,
                p95,
                worst,
            }
        })
        .collect()
}

/// Checks a sweep before any run: the dispersions, the run count, the
/// controller's name, and that the scenario and controller can be set up.
///
/// Errors: as [`sweep`].
pub fn check_sweep(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    config: &SweepConfig,
) -> Result<(), SimError> {
    config.dispersion.validate()?;
    if config.runs == 0 {
        return Err(SimError::BadNumber {
            what: "--runs".to_string(),
            value: "0".to_string(),
            expected: "at least 1".to_string(),
        });
    }
    let entry = registry.get(controller)?;
    let rate = scenario.controller_rate.unwrap_or(entry.default_rate);
    scenario.validate(rate)?;
    registry.build(controller, scenario, rate)?;
    Ok(())
}

/// Run `index` of the sweep `config` (see the module documentation): it
/// depends only on `(config.seed, index)`, so any subset of a sweep's runs
/// can be computed anywhere (another thread, process or machine) and
/// assembled by [`summarize`] into the same result as [`sweep`].
pub fn sweep_run(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    config: &SweepConfig,
    index: usize,
) -> SweepRun {
    sweep_run_logged(scenario, controller, registry, config, index, None).0
}

/// [`sweep_run`] streaming the run's recorded samples to `sink` (its trace:
/// an MCAP log with [`crate::log::McapSink`]), and returning the [`Run`]
/// itself with its series (None when the run could not be set up). The
/// [`SweepRun`] is the same as [`sweep_run`]'s: logging does not change the
/// run.
pub fn sweep_run_logged(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    config: &SweepConfig,
    index: usize,
    sink: Option<&mut dyn crate::engine::Sink>,
) -> (SweepRun, Option<Run>) {
    let i = index;
    let mut rng = Rng::stream(config.seed, 1000 + i as u64);
    let drawn = disperse(scenario, &config.dispersion, &mut rng)
        .map(|s| s.with_seed(config.seed.wrapping_add(i as u64)));
    let out = drawn.and_then(|s| {
        let mass = s.plant.mass();
        crate::engine::simulate_logged(&s, controller, registry, sink).map(|r| (mass, r))
    });
    match out {
        Ok((mass, run)) => (
            SweepRun {
                index: i,
                mass,
                end: run.end.label().to_string(),
                error: run.result().err().map(|e| e.to_string()),
                metrics: run.metrics,
            },
            Some(run),
        ),
        Err(e) => (
            SweepRun {
                index: i,
                mass: f64::NAN,
                end: e.kind().to_string(),
                error: Some(e.to_string()),
                metrics: None,
            },
            None,
        ),
    }
}

/// The result of a sweep of `scenario` with `controller` from its runs
/// (in index order): failures and the statistics of every criterion.
pub fn summarize(scenario: &str, controller: &str, runs: Vec<SweepRun>) -> SweepResult {
    let failures = runs.iter().filter(|r| r.error.is_some()).count();
    SweepResult {
        scenario: scenario.to_string(),
        controller: controller.to_string(),
        stats: statistics(&runs),
        failures,
        runs,
    }
}

/// Runs the sweep. `on_done` is called after each run (from worker
/// threads), e.g. to advance a progress bar.
///
/// Errors: bad dispersions or run count, an unknown controller, or a
/// scenario or controller that cannot be set up (checked once, before the
/// workers start).
pub fn sweep(
    scenario: &Scenario,
    controller: &str,
    registry: &Registry,
    config: &SweepConfig,
    on_done: &(dyn Fn() + Sync),
) -> Result<SweepResult, SimError> {
    check_sweep(scenario, controller, registry, config)?;
    let one = |i: usize| sweep_run(scenario, controller, registry, config, i);
    let runs = crate::parallel::map_indices(config.runs, config.threads, one, on_done);
    Ok(summarize(&scenario.name, controller, runs))
}

impl SweepResult {
    /// Aligned text: one row per criterion with median, p95 and worst.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let f = crate::report::format_number;
        let mut out = format!(
            "{} / {}: {} runs, {} failed\n",
            self.scenario,
            self.controller,
            self.runs.len(),
            self.failures
        );
        let w = self.stats.iter().map(|s| s.label.len()).max().unwrap_or(0);
        let _ = writeln!(
            out,
            "{:<w$}  {:>10}  {:>10}  {:>10}",
            "criterion", "median", "p95", "worst"
        );
        for s in &self.stats {
            let _ = writeln!(
                out,
                "{:<w$}  {:>10}  {:>10}  {:>10}",
                s.label,
                f(s.median),
                f(s.p95),
                f(s.worst)
            );
        }
        let mut kinds: Vec<(&str, usize)> = Vec::new();
        for r in self.runs.iter().filter(|r| r.error.is_some()) {
            match kinds.iter_mut().find(|(k, _)| *k == r.end) {
                Some(e) => e.1 += 1,
                None => kinds.push((&r.end, 1)),
            }
        }
        for (k, n) in kinds {
            let _ = writeln!(out, "failures: {n} x {k}");
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.95), 95.0);
        assert_eq!(percentile(&v, 0.05), 5.0);
        assert_eq!(percentile(&[3.0], 0.95), 3.0);
        assert!(percentile(&[], 0.5).is_nan());
    }

    #[test]
    fn dispersion_stays_in_bounds_and_is_reproducible() {
        let s = crate::catalog::scenario("wind-gust").unwrap();
        let d = Dispersion::default();
        let a = disperse(&s, &d, &mut Rng::new(5)).unwrap();
        let b = disperse(&s, &d, &mut Rng::new(5)).unwrap();
        assert_eq!(a.plant, b.plant);
        let m0 = s.plant.mass();
        for i in 0..200 {
            let x = disperse(&s, &d, &mut Rng::new(i)).unwrap();
            assert!((x.plant.mass() / m0 - 1.0).abs() <= 0.1 + 1e-12);
        }
        let bad = Dispersion {
            mass: -0.1,
            ..Dispersion::default()
        };
        assert!(bad.validate().is_err());
    }
}
