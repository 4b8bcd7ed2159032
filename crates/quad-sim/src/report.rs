//! Comparison tables in the shape of Beniak and Gudzenko's Table 4:
//! criteria as rows, one column per scenario and controller, as aligned
//! text, Markdown, CSV or JSON.

use crate::error::SimError;
use crate::run::{End, Metrics, Run, CRITERIA};
use serde::Serialize;
use std::fmt::Write as _;

/// One column of a table: a run's identity, how it ended and its metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Column {
    /// Scenario name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// `"completed"` or the kind of error that stopped the run.
    pub end: String,
    /// The stop's message and time, if it stopped early.
    pub error: Option<String>,
    /// The metrics, if the run lasted at least one plant step.
    pub metrics: Option<Metrics>,
}

impl Column {
    /// The column of `run`.
    pub fn of(run: &Run) -> Self {
        Self {
            scenario: run.scenario.clone(),
            controller: run.controller.clone(),
            end: run.end.label().to_string(),
            error: match &run.end {
                End::Completed => None,
                End::Stopped { error, .. } => Some(error.to_string()),
            },
            metrics: run.metrics,
        }
    }

    /// A column for a run that could not start (setup error).
    pub fn failed(scenario: &str, controller: &str, error: &SimError) -> Self {
        Self {
            scenario: scenario.to_string(),
            controller: controller.to_string(),
            end: error.kind().to_string(),
            error: Some(error.to_string()),
            metrics: None,
        }
    }
}

/// Output format of a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Aligned plain text.
    Text,
    /// A GitHub-flavoured Markdown table.
    Markdown,
    /// Comma-separated values, one row per criterion.
    Csv,
    /// A JSON array with one object per column.
    Json,
}

impl std::str::FromStr for Format {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        match s {
            "text" => Ok(Format::Text),
            "markdown" | "md" => Ok(Format::Markdown),
            "csv" => Ok(Format::Csv),
            "json" => Ok(Format::Json),
            _ => Err(SimError::BadNumber {
                what: "--format".to_string(),
                value: s.to_string(),
                expected: "text, markdown, csv or json".to_string(),
            }),
        }
    }
}

/// A number with four significant digits, in scientific notation when
/// very large or small.
pub fn format_number(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.3e}");
    }
    let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.digits$}")
}

fn cells(c: &Column) -> Vec<String> {
    CRITERIA
        .iter()
        .map(|k| match &c.metrics {
            Some(m) => format_number((k.value)(m)),
            None => "-".to_string(),
        })
        .collect()
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[derive(Serialize)]
struct JsonColumn<'a> {
    scenario: &'a str,
    controller: &'a str,
    end: &'a str,
    error: &'a Option<String>,
    criteria: serde_json::Map<String, serde_json::Value>,
    metrics: &'a Option<Metrics>,
}

/// Renders `columns` as a table in `format`.
pub fn table(columns: &[Column], format: Format) -> String {
    let body: Vec<Vec<String>> = columns.iter().map(cells).collect();
    let mut out = String::new();
    match format {
        Format::Json => {
            let rows: Vec<JsonColumn<'_>> = columns
                .iter()
                .map(|c| JsonColumn {
                    scenario: &c.scenario,
                    controller: &c.controller,
                    end: &c.end,
                    error: &c.error,
                    criteria: CRITERIA
                        .iter()
                        .filter_map(|k| {
                            let v = (k.value)(c.metrics.as_ref()?);
                            Some((k.key.to_string(), serde_json::json!(v)))
                        })
                        .collect(),
                    metrics: &c.metrics,
                })
                .collect();
            out = serde_json::to_string_pretty(&rows).unwrap_or_else(|_| "[]".to_string());
            out.push('\n');
        }
        Format::Csv => {
            out.push_str("criterion");
            for c in columns {
                let _ = write!(
                    out,
                    ",{}",
                    csv_field(&format!("{}/{}", c.scenario, c.controller))
                );
            }
            out.push('\n');
            out.push_str("end");
            for c in columns {
                let _ = write!(out, ",{}", csv_field(&c.end));
            }
            out.push('\n');
            for (r, k) in CRITERIA.iter().enumerate() {
                out.push_str(k.key);
                for col in &body {
                    let _ = write!(out, ",{}", col[r]);
                }
                out.push('\n');
            }
        }
        Format::Markdown => {
            out.push_str("| Criterion |");
            for c in columns {
                let _ = write!(out, " {} / {} |", c.scenario, c.controller);
            }
            out.push_str("\n|---|");
            for _ in columns {
                out.push_str("---:|");
            }
            out.push_str("\n| Outcome |");
            for c in columns {
                let _ = write!(out, " {} |", c.end);
            }
            out.push('\n');
            for (r, k) in CRITERIA.iter().enumerate() {
                let _ = write!(out, "| {} |", k.label);
                for col in &body {
                    let _ = write!(out, " {} |", col[r]);
                }
                out.push('\n');
            }
        }
        Format::Text => {
            let label_w = CRITERIA
                .iter()
                .map(|k| k.label.len())
                .chain(
                    ["scenario", "controller", "outcome"]
                        .iter()
                        .map(|s| s.len()),
                )
                .max()
                .unwrap_or(0);
            let widths: Vec<usize> = columns
                .iter()
                .zip(&body)
                .map(|(c, col)| {
                    col.iter()
                        .map(|s| s.len())
                        .chain([c.scenario.len(), c.controller.len(), c.end.len()])
                        .max()
                        .unwrap_or(0)
                })
                .collect();
            let mut row = |label: &str, vals: Vec<&str>| {
                let _ = write!(out, "{label:<label_w$}");
                for (v, w) in vals.iter().zip(&widths) {
                    let _ = write!(out, "  {v:>w$}");
                }
                out.push('\n');
            };
            row(
                "scenario",
                columns.iter().map(|c| c.scenario.as_str()).collect(),
            );
            row(
                "controller",
                columns.iter().map(|c| c.controller.as_str()).collect(),
            );
            row("outcome", columns.iter().map(|c| c.end.as_str()).collect());
            for (r, k) in CRITERIA.iter().enumerate() {
                row(k.label, body.iter().map(|col| col[r].as_str()).collect());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(format_number(0.0), "0");
        assert_eq!(format_number(1.23456), "1.235");
        assert_eq!(format_number(0.0123456), "0.01235");
        assert_eq!(format_number(123.456), "123.5");
        assert_eq!(format_number(12345.6), "12346");
        assert_eq!(format_number(1.5e-5), "1.500e-5");
    }

    #[test]
    fn csv_has_one_row_per_criterion() {
        let c = Column {
            scenario: "s".into(),
            controller: "c".into(),
            end: "completed".into(),
            error: None,
            metrics: None,
        };
        let t = table(&[c.clone(), c], Format::Csv);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 2 + CRITERIA.len());
        assert_eq!(lines[0], "criterion,s/c,s/c");
        assert!(lines[2].starts_with("phi,-,-"));
    }
}
