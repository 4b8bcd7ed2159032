//! The Monte Carlo commands: `sweep` (parameter dispersions) and
//! `recovery` (starts uniform on SO(3)).

use super::{check_applicable, format_arg, fraction, load_scenario, positive, progress, w};
use crate::error::SimError;
use crate::recovery::{recovery_sweep, recovery_table, RecoveryConfig, Tolerance};
use crate::registry::Registry;
use crate::report::Format;
use crate::sweep::{sweep, Dispersion, SweepConfig};
use clap::Args;
use std::io::Write;

#[derive(Args, Debug)]
pub(super) struct SweepArgs {
    /// Scenario name.
    #[arg(long, short)]
    scenario: String,
    /// Controller name.
    #[arg(long, short)]
    controller: String,
    /// Number of runs.
    #[arg(long, short = 'n', default_value_t = 100)]
    runs: usize,
    /// Seed of the sweep.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Relative half-width of the plant mass dispersion.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true, default_value_t = 0.10)]
    mass: f64,
    /// Relative half-width of the inertia dispersion.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true, default_value_t = 0.15)]
    inertia: f64,
    /// Relative half-width of the drag dispersion.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true, default_value_t = 0.30)]
    drag: f64,
    /// Standard deviation of the horizontal wind, m/s.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true, default_value_t = 1.0)]
    wind: f64,
    #[command(flatten)]
    run: MonteCarloArgs,
}

/// What every Monte Carlo command takes besides its own options.
#[derive(Args, Debug)]
pub(super) struct MonteCarloArgs {
    /// Override the scenario's duration, s.
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "S")]
    duration: Option<f64>,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Output: text, or json with every run.
    #[arg(long, short, default_value = "text", value_parser = format_arg)]
    format: Format,
}

#[derive(Args, Debug)]
pub(super) struct RecoveryArgs {
    /// Scenario whose start position, reference and envelope are flown.
    #[arg(long, short, default_value = "inverted-recovery")]
    scenario: String,
    /// Comma-separated controllers (default: every one the scenario lists).
    #[arg(long, short, value_delimiter = ',')]
    controllers: Vec<String>,
    /// Number of starts per controller.
    #[arg(long, short = 'n', default_value_t = 10_000)]
    starts: usize,
    /// Seed of the sweep (the same seed gives every controller the same starts).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Radius of the ball of initial body rates, rad/s.
    #[arg(long, value_parser = fraction, allow_negative_numbers = true, default_value_t = 5.0)]
    max_rate: f64,
    /// Attitude error from hover that counts as recovered, rad.
    #[arg(long, value_parser = positive, allow_negative_numbers = true, default_value_t = 0.05)]
    attitude_tolerance: f64,
    /// Distance from the reference that counts as recovered, m.
    #[arg(long, value_parser = positive, allow_negative_numbers = true, default_value_t = 0.1)]
    distance_tolerance: f64,
    #[command(flatten)]
    run: MonteCarloArgs,
}

pub(super) fn sweep_cmd(
    registry: &Registry,
    a: SweepArgs,
    out: &mut dyn Write,
) -> Result<(), SimError> {
    let s = load_scenario(&a.scenario, a.run.duration, None)?;
    check_applicable(&s, &a.controller, registry)?;
    let config = SweepConfig {
        runs: a.runs,
        seed: a.seed,
        dispersion: Dispersion {
            mass: a.mass,
            inertia: a.inertia,
            drag: a.drag,
            wind: a.wind,
        },
        threads: a.run.threads.unwrap_or(0),
    };
    let bar = progress(a.runs as u64);
    bar.set_message(format!("{} / {}", s.name, a.controller));
    let result = sweep(&s, &a.controller, registry, &config, &|| bar.inc(1));
    bar.finish_and_clear();
    let result = result?;
    match a.run.format {
        Format::Json => w(
            out,
            &format!(
                "{}\n",
                serde_json::to_string_pretty(&result).unwrap_or_default()
            ),
        ),
        _ => w(out, &result.text()),
    }
}

pub(super) fn recovery_cmd(
    registry: &Registry,
    a: RecoveryArgs,
    out: &mut dyn Write,
) -> Result<(), SimError> {
    let s = load_scenario(&a.scenario, a.run.duration, None)?;
    let controllers = if a.controllers.is_empty() {
        s.controllers.clone()
    } else {
        a.controllers.clone()
    };
    for c in &controllers {
        check_applicable(&s, c, registry)?;
    }
    let config = RecoveryConfig {
        starts: a.starts,
        seed: a.seed,
        max_rate: a.max_rate,
        tolerance: Tolerance {
            attitude: a.attitude_tolerance,
            distance: a.distance_tolerance,
        },
        threads: a.run.threads.unwrap_or(0),
    };
    let bar = progress((a.starts * controllers.len()) as u64);
    let mut results = Vec::new();
    for c in &controllers {
        bar.set_message(format!("{} / {c}", s.name));
        let r = recovery_sweep(&s, c, registry, &config, &|| bar.inc(1));
        if r.is_err() {
            bar.finish_and_clear();
        }
        results.push(r?);
    }
    bar.finish_and_clear();
    match a.run.format {
        Format::Json => w(
            out,
            &format!(
                "{}\n",
                serde_json::to_string_pretty(&results).unwrap_or_default()
            ),
        ),
        _ => w(out, &recovery_table(&results)),
    }
}
