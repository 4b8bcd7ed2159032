//! `quad-sim margins`: the stability margins of the linear controllers
//! ([`crate::margins`]) in each scenario: in text and Markdown one row per
//! input channel, in CSV one row per scenario and controller.

use super::{format_arg, load_scenario, positive, w};
use crate::catalog;
use crate::error::SimError;
use crate::margins::{self, linear_margins, LinearMargins, LINEAR_CONTROLLERS};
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
    /// Output format: text, markdown, csv or json.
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
        Format::Json => {
            let v: Vec<serde_json::Value> = rows.iter().map(margins::json).collect();
            format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default())
        }
        Format::Text => margins::text(&rows),
        Format::Markdown => format!("{}\n", margins::markdown(&rows)),
        Format::Csv => csv(&rows)?,
    };
    w(out, &text)
}

/// One row per scenario and controller, the columns of
/// [`margins::csv_header`] after their names.
fn csv(rows: &[LinearMargins]) -> Result<String, SimError> {
    let bad = |e: csv::Error| SimError::LogFormat {
        reason: format!("CSV: {e}"),
    };
    let mut wr = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["scenario".to_string(), "controller".to_string()];
    header.extend(margins::csv_header());
    wr.write_record(&header).map_err(bad)?;
    for r in rows {
        let mut record = vec![r.scenario.clone(), r.controller.clone()];
        record.extend(margins::csv_record(Some(r)));
        wr.write_record(&record).map_err(bad)?;
    }
    let bytes = wr.into_inner().map_err(|e| bad(e.into_error().into()))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}
