//! `quad-sim margins`: the stability margins of the linear controllers
//! ([`crate::margins`]) in each scenario, one row per input channel.

use super::{format_arg, load_scenario, positive, w};
use crate::catalog;
use crate::error::SimError;
use crate::margins::{linear_margins, LinearMargins, CHANNELS, LINEAR_CONTROLLERS};
use crate::registry::Registry;
use crate::report::Format;
use clap::Args;
use std::io::Write;

#[derive(Args, Debug)]
pub(super) struct MarginsArgs {
    /// Scenarios, comma-separated (default: all shipped).
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<String>,
    /// Controllers, comma-separated (default: the linear ones, lqr and dlqr).
    #[arg(long, value_delimiter = ',')]
    controllers: Vec<String>,
    /// Controller rate, Hz (default: the scenario's, else the controller's).
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "HZ")]
    rate: Option<f64>,
    /// Output format: text or json.
    #[arg(long, short, default_value = "text", value_parser = format_arg)]
    format: Format,
}

pub(super) fn margins_cmd(
    registry: &Registry,
    a: MarginsArgs,
    out: &mut dyn Write,
) -> Result<(), SimError> {
    let names = if a.scenarios.is_empty() {
        catalog::names()
    } else {
        a.scenarios.clone()
    };
    let controllers: Vec<String> = if a.controllers.is_empty() {
        LINEAR_CONTROLLERS.iter().map(|c| c.to_string()).collect()
    } else {
        a.controllers.clone()
    };
    let mut rows = Vec::new();
    for n in &names {
        let mut s = load_scenario(n, None, None)?;
        if let Some(r) = a.rate {
            s.controller_rate = Some(r);
        }
        for c in &controllers {
            if !s.applies_to(c) {
                continue;
            }
            match linear_margins(&s, c, registry)? {
                Some(m) => rows.push(m),
                None => {
                    return Err(SimError::invalid(format!(
                        "`{c}` is not a linear controller; margins exist for: {}",
                        LINEAR_CONTROLLERS.join(", ")
                    )))
                }
            }
        }
    }
    let text = match a.format {
        Format::Json => json(&rows),
        Format::Text => text(&rows),
        _ => return Err(SimError::invalid("`quad-sim margins` writes text or json")),
    };
    w(out, &text)
}

fn opt(v: Option<f64>, scale: f64, digits: usize) -> String {
    match v {
        Some(v) => format!("{:.digits$}", v * scale),
        None => "inf".to_string(),
    }
}

/// One line per channel; 96 columns.
fn text(rows: &[LinearMargins]) -> String {
    let mut s = format!(
        "{:<22} {:<6} {:>6} {:<6} {:>7} {:>7} {:>7} {:>9} {:>8} {:>9}\n",
        "scenario", "ctrl", "Hz", "input", "GM", "GM low", "PM deg", "wc rad/s", "DM ms", "min Hz"
    );
    for r in rows {
        for (i, ch) in r.margins.channels.iter().enumerate() {
            s.push_str(&format!(
                "{:<22} {:<6} {:>6} {:<6} {:>7} {:>7} {:>7} {:>9} {:>8} {:>9}\n",
                r.scenario,
                r.controller,
                r.margins.rate,
                CHANNELS[i],
                opt(ch.gain_margin, 1.0, 2),
                ch.gain_reduction_margin
                    .map_or("-".to_string(), |g| format!("{g:.2}")),
                opt(ch.phase_margin, 180.0 / std::f64::consts::PI, 1),
                opt(ch.crossover, 1.0, 2),
                opt(ch.delay_margin, 1e3, 1),
                r.min_rate.map_or("-".to_string(), |f| format!("{f:.1}")),
            ));
        }
    }
    s.push_str(
        "\nLoop-at-a-time margins at the plant input (one wrench channel broken, the others \
         closed),\nsampled with a zero-order hold at the controller rate, motor lag included. \
         GM: gain margin\n(factor), GM low: gain reduction margin, PM: phase margin, wc: its \
         crossover, DM: delay\nmargin, min Hz: lowest controller rate with a stable loop.\n",
    );
    s
}

fn json(rows: &[LinearMargins]) -> String {
    let v: Vec<_> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "scenario": r.scenario,
                "controller": r.controller,
                "rate": r.margins.rate,
                "spectral_radius": r.margins.spectral_radius,
                "min_rate": r.min_rate,
                "delay_margin": r.margins.delay_margin().map(|d| d.1),
                "channels": r.margins.channels.iter().enumerate().map(|(i, c)| serde_json::json!({
                    "input": CHANNELS[i],
                    "gain_margin": c.gain_margin,
                    "gain_reduction_margin": c.gain_reduction_margin,
                    "phase_crossover": c.phase_crossover,
                    "phase_margin": c.phase_margin,
                    "crossover": c.crossover,
                    "delay_margin": c.delay_margin,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default())
}
