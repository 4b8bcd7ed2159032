//! Comparison tables of runs, one row per run (scenario, controller,
//! outcome, metrics), in the spirit of Beniak and Gudzenko's Table 4.
//!
//! - [`Format::Text`], for a terminal: the criteria of [`KEY_CRITERIA`]
//!   only, runs grouped by scenario, at most [`TEXT_WIDTH`] columns, the
//!   best value of each scenario and criterion marked with [`BEST`] (plain
//!   ASCII, so it survives a pipe). [`summary`] names the best controller
//!   of each scenario and the runs that did not complete.
//! - [`Format::Markdown`], [`Format::Csv`], [`Format::Json`]: every
//!   criterion of [`CRITERIA`]. The CSV has one row per run and one column
//!   per criterion (keys as headers, full precision, an empty cell where a
//!   run has no metrics), the shape `pandas.read_csv` loads as it is.

use crate::error::SimError;
use crate::margins::{self, LinearMargins};
use crate::run::{Criterion, End, Metrics, Run, CRITERIA};
use comfy_table::{presets, CellAlignment, ContentArrangement, Table, TableComponent};
use serde::Serialize;

/// Width of the [`Format::Text`] table and of the [`summary`], in columns.
pub const TEXT_WIDTH: u16 = 120;

/// Appended to the best value of a scenario and criterion in
/// [`Format::Text`].
pub const BEST: char = '*';

/// The criteria of the [`Format::Text`] table, as keys of [`CRITERIA`]
/// with their column headers. Lower is better for each of them.
pub const KEY_CRITERIA: [(&str, &str); 6] = [
    ("distance_rms", "RMS dev\n[m]"),
    ("max_deviation", "max dev\n[m]"),
    ("max_tilt_deg", "max tilt\n[deg]"),
    ("saturation_pct", "saturated\n[%]"),
    ("mean_solve_us", "mean solve\n[us]"),
    ("max_solve_us", "max solve\n[us]"),
];

/// The criterion [`summary`] ranks the controllers of a scenario by.
pub const RANKING: &str = "distance_rms";

/// One row of a table: a run's identity, how it ended and its metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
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

impl Row {
    /// The row of `run`.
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

    /// A row for a run that could not start (setup error).
    pub fn failed(scenario: &str, controller: &str, error: &SimError) -> Self {
        Self {
            scenario: scenario.to_string(),
            controller: controller.to_string(),
            end: error.kind().to_string(),
            error: Some(error.to_string()),
            metrics: None,
        }
    }

    /// `true` if the run flew the scenario's whole duration.
    pub fn completed(&self) -> bool {
        self.end == End::Completed.label()
    }

    /// The value of `c`, if the run has metrics.
    fn value(&self, c: &Criterion) -> Option<f64> {
        self.metrics.as_ref().map(|m| (c.value)(m))
    }
}

/// Output format of a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Aligned plain text for a terminal: the key criteria, best marked.
    Text,
    /// A GitHub-flavoured Markdown table, one row per run.
    Markdown,
    /// Comma-separated values, one row per run, one column per criterion.
    Csv,
    /// A JSON array with one object per run.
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

/// The criterion of [`CRITERIA`] with this key.
///
/// # Panics
/// If no criterion has that key (the keys used here are constants, checked
/// by a test).
fn criterion(key: &str) -> Criterion {
    match CRITERIA.iter().find(|c| c.key == key) {
        Some(c) => *c,
        None => panic!("no criterion `{key}`"),
    }
}

/// The rows grouped by scenario, scenarios in order of first appearance.
fn by_scenario(rows: &[Row]) -> Vec<(&str, Vec<&Row>)> {
    let mut groups: Vec<(&str, Vec<&Row>)> = Vec::new();
    for r in rows {
        match groups.iter_mut().find(|(s, _)| *s == r.scenario) {
            Some((_, g)) => g.push(r),
            None => groups.push((&r.scenario, vec![r])),
        }
    }
    groups
}

/// The lowest finite value of `c` among the completed runs of `group`,
/// with the runs that reach it at display precision ([`format_number`]).
fn best<'a>(group: &[&'a Row], c: &Criterion) -> Option<(f64, Vec<&'a Row>)> {
    let scored: Vec<(f64, &Row)> = group
        .iter()
        .filter(|r| r.completed())
        .filter_map(|r| Some((r.value(c)?, *r)))
        .filter(|(v, _)| v.is_finite())
        .collect();
    let min = scored.iter().map(|s| s.0).min_by(f64::total_cmp)?;
    let shown = format_number(min);
    let winners = scored
        .iter()
        .filter(|(v, _)| format_number(*v) == shown)
        .map(|s| s.1)
        .collect();
    Some((min, winners))
}

/// A table without borders: columns two spaces apart, a rule under the
/// header, at most [`TEXT_WIDTH`] wide (long cells wrap).
pub(crate) fn terminal_table(header: Vec<String>) -> Table {
    let mut t = Table::new();
    t.load_preset(presets::NOTHING)
        .set_style(TableComponent::HeaderLines, '-')
        .set_style(TableComponent::MiddleHeaderIntersections, ' ')
        .set_content_arrangement(ContentArrangement::Dynamic)
        .set_width(TEXT_WIDTH)
        .set_header(header);
    for c in t.column_iter_mut() {
        c.set_padding((0, 1));
    }
    t
}

/// The terminal table: one row per run, the key criteria, best marked.
fn text(rows: &[Row]) -> String {
    let keys: Vec<Criterion> = KEY_CRITERIA.iter().map(|k| criterion(k.0)).collect();
    let mut header: Vec<String> = ["scenario", "controller", "outcome"]
        .map(String::from)
        .to_vec();
    header.extend(KEY_CRITERIA.iter().map(|k| k.1.to_string()));
    let mut t = terminal_table(header);
    for (g, (scenario, group)) in by_scenario(rows).into_iter().enumerate() {
        if g > 0 {
            t.add_row(vec![String::new(); 3 + keys.len()]);
        }
        // A mark only where it tells runs apart: not when every completed
        // run shows the same value.
        let marked: Vec<Vec<&Row>> = keys
            .iter()
            .map(|c| match best(&group, c) {
                Some((_, w)) if w.len() < group.iter().filter(|r| r.completed()).count() => w,
                _ => Vec::new(),
            })
            .collect();
        for (i, r) in group.iter().enumerate() {
            let mut cells = vec![
                if i == 0 { scenario } else { "" }.to_string(),
                r.controller.clone(),
                r.end.clone(),
            ];
            for (c, m) in keys.iter().zip(&marked) {
                let mark = if m.iter().any(|w| std::ptr::eq(*w, *r)) {
                    BEST
                } else {
                    ' '
                };
                cells.push(match r.value(c) {
                    Some(v) => format!("{}{mark}", format_number(v)),
                    None => "- ".to_string(),
                });
            }
            t.add_row(cells);
        }
    }
    for c in t.column_iter_mut().skip(3) {
        c.set_cell_alignment(CellAlignment::Right);
    }
    format!(
        "{}\n{BEST} lowest among the scenario's completed runs; solve times are wall-clock\n",
        t.trim_fmt()
    )
}

/// The end of the terminal output: per scenario the best controller (by
/// [`RANKING`] among the completed runs), then the runs that did not
/// complete and why.
pub fn summary(rows: &[Row]) -> String {
    let rank = criterion(RANKING);
    let mut t = terminal_table(
        ["scenario", "best controller", rank.label]
            .map(String::from)
            .to_vec(),
    );
    for (scenario, group) in by_scenario(rows) {
        let (who, value) = match best(&group, &rank) {
            Some((v, w)) => {
                let names: Vec<&str> = w.iter().map(|r| r.controller.as_str()).collect();
                (names.join(", "), format_number(v))
            }
            None => ("(no run completed)".to_string(), "-".to_string()),
        };
        t.add_row(vec![scenario.to_string(), who, value]);
    }
    if let Some(c) = t.column_mut(2) {
        c.set_cell_alignment(CellAlignment::Right);
    }
    let mut out = format!(
        "Best controller per scenario (lowest {} among completed runs):\n{}\n",
        rank.label,
        t.trim_fmt()
    );
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.completed()).collect();
    if failed.is_empty() {
        out.push_str(&format!("\nAll {} runs completed.\n", rows.len()));
        return out;
    }
    let mut t = terminal_table(
        ["scenario", "controller", "reason"]
            .map(String::from)
            .to_vec(),
    );
    for r in &failed {
        let reason = r.error.clone().unwrap_or_else(|| r.end.clone());
        t.add_row(vec![r.scenario.clone(), r.controller.clone(), reason]);
    }
    out.push_str(&format!(
        "\n{} of {} runs did not complete:\n{}\n",
        failed.len(),
        rows.len(),
        t.trim_fmt()
    ));
    out
}

/// Every criterion of every run as a Markdown table.
fn markdown(rows: &[Row]) -> String {
    let mut t = Table::new();
    t.load_preset(presets::ASCII_MARKDOWN);
    let mut header = vec!["Scenario", "Controller", "Outcome"];
    header.extend(CRITERIA.iter().map(|k| k.label));
    t.set_header(header);
    for r in rows {
        let mut cells = vec![r.scenario.clone(), r.controller.clone(), r.end.clone()];
        cells.extend(
            CRITERIA
                .iter()
                .map(|k| r.value(k).map_or_else(|| "-".to_string(), format_number)),
        );
        t.add_row(cells);
    }
    for c in t.column_iter_mut().skip(3) {
        c.set_cell_alignment(CellAlignment::Right);
    }
    format!("{}\n", t.trim_fmt())
}

/// Every criterion of every run as CSV: identity, outcome, error, then one
/// column per criterion key, then, with `margins`, the columns of
/// [`margins::csv_header`] (empty for a controller without margins).
fn csv(rows: &[Row], margins: Option<&[LinearMargins]>) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = ["scenario", "controller", "end", "error"]
        .map(String::from)
        .to_vec();
    header.extend(CRITERIA.iter().map(|k| k.key.to_string()));
    if margins.is_some() {
        header.extend(margins::csv_header());
    }
    w.write_record(&header)?;
    for r in rows {
        let mut record = vec![
            r.scenario.clone(),
            r.controller.clone(),
            r.end.clone(),
            r.error.clone().unwrap_or_default(),
        ];
        // `{}` of an f64 is the shortest text that reads back to it.
        record.extend(
            CRITERIA
                .iter()
                .map(|k| r.value(k).map(|v| v.to_string()).unwrap_or_default()),
        );
        if let Some(m) = margins {
            record.extend(margins::csv_record(margins_of(m, r)));
        }
        w.write_record(&record)?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

#[derive(Serialize)]
struct JsonRow<'a> {
    scenario: &'a str,
    controller: &'a str,
    end: &'a str,
    error: &'a Option<String>,
    criteria: serde_json::Map<String, serde_json::Value>,
    metrics: &'a Option<Metrics>,
    /// With margins asked for: [`margins::json`], or null for a
    /// controller without margins.
    #[serde(skip_serializing_if = "Option::is_none")]
    margins: Option<serde_json::Value>,
}

/// The margins of `row`'s scenario and controller, if among `margins`.
fn margins_of<'a>(margins: &'a [LinearMargins], row: &Row) -> Option<&'a LinearMargins> {
    margins
        .iter()
        .find(|m| m.scenario == row.scenario && m.controller == row.controller)
}

fn json(rows: &[Row], margins: Option<&[LinearMargins]>) -> String {
    let rows: Vec<JsonRow<'_>> = rows
        .iter()
        .map(|r| JsonRow {
            scenario: &r.scenario,
            controller: &r.controller,
            end: &r.end,
            error: &r.error,
            criteria: CRITERIA
                .iter()
                .filter_map(|k| Some((k.key.to_string(), serde_json::json!(r.value(k)?))))
                .collect(),
            metrics: &r.metrics,
            margins: margins
                .map(|m| margins_of(m, r).map_or(serde_json::Value::Null, margins::json)),
        })
        .collect();
    let mut out = serde_json::to_string_pretty(&rows).unwrap_or_else(|_| "[]".to_string());
    out.push('\n');
    out
}

/// Renders `rows` as a table in `format`.
pub fn table(rows: &[Row], format: Format) -> Result<String, SimError> {
    table_with_margins(rows, None, format)
}

/// Renders `rows` as a table in `format` and, if given, the stability
/// margins of their linear controllers ([`crate::margins`]): in
/// [`Format::Text`] and [`Format::Markdown`] their own table after the
/// criteria, in [`Format::Csv`] more columns on each run's row, in
/// [`Format::Json`] a `margins` field on each run.
pub fn table_with_margins(
    rows: &[Row],
    margins: Option<&[LinearMargins]>,
    format: Format,
) -> Result<String, SimError> {
    let title = "Stability margins of the linear controllers:";
    Ok(match (format, margins) {
        (Format::Text, None) => text(rows),
        (Format::Text, Some(m)) => format!("{}\n{title}\n{}", text(rows), margins::text(m)),
        (Format::Markdown, None) => markdown(rows),
        (Format::Markdown, Some(m)) => {
            format!("{}\n{title}\n\n{}\n", markdown(rows), margins::markdown(m))
        }
        (Format::Csv, m) => csv(rows, m).map_err(|e| SimError::LogFormat {
            reason: format!("CSV: {e}"),
        })?,
        (Format::Json, m) => json(rows, m),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(rms: f64, tilt_deg: f64) -> Metrics {
        Metrics {
            duration: 1.0,
            phi: 1.0,
            phi_state: 0.5,
            phi_control: 0.5,
            distance_mean: rms,
            distance_rms: rms,
            distance_std: 0.0,
            max_deviation: 2.0 * rms,
            max_deviation_time: 0.5,
            rmse: [rms, 0.0, 0.0],
            max_tilt: tilt_deg.to_radians(),
            control_energy: 10.0,
            saturation_share: 0.0,
            controller_updates: 100,
            mean_solve_time: 1e-6,
            max_solve_time: 2e-6,
        }
    }

    fn row(scenario: &str, controller: &str, m: Option<Metrics>, error: Option<&str>) -> Row {
        Row {
            scenario: scenario.into(),
            controller: controller.into(),
            end: if error.is_some() {
                "crashed"
            } else {
                "completed"
            }
            .into(),
            error: error.map(String::from),
            metrics: m,
        }
    }

    fn sample() -> Vec<Row> {
        vec![
            row("a", "lqr", Some(metrics(0.5, 10.0)), None),
            row("a", "id", Some(metrics(0.25, 20.0)), None),
            // Smaller still, but it crashed: not a candidate.
            row(
                "a",
                "nmpc",
                Some(metrics(0.125, 1.0)),
                Some("crashed at t = 1 s, below the floor"),
            ),
            row("b", "lqr", Some(metrics(0.3, 5.0)), None),
            row("b", "dlqr", Some(metrics(0.3, 5.0)), None),
            row("b", "id", None, Some("no metrics")),
        ]
    }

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
    fn key_criteria_and_ranking_name_criteria() {
        for (k, _) in KEY_CRITERIA {
            assert_eq!(criterion(k).key, k);
        }
        assert_eq!(criterion(RANKING).key, RANKING);
    }

    #[test]
    fn text_marks_the_best_completed_value_per_scenario() {
        let t = table(&sample(), Format::Text).unwrap();
        let line = |s: &str| t.lines().find(|l| l.contains(s)).unwrap().to_string();
        // Scenario a: id has the lower RMS, lqr the lower tilt; nmpc's
        // lower values do not count (it crashed).
        let (lqr, id, nmpc) = (line(" lqr "), line(" id "), line("nmpc"));
        assert!(id.contains("0.2500*") && lqr.contains("0.5000 "), "{t}");
        assert!(lqr.contains("10.00*") && id.contains("20.00 "), "{t}");
        assert!(!nmpc.contains(BEST), "{t}");
        // Scenario b: lqr and dlqr tie on everything: nothing to mark.
        let b: Vec<&str> = t.lines().skip_while(|l| !l.starts_with("b ")).collect();
        assert!(
            b.len() >= 3 && b[..3].iter().all(|l| !l.contains(BEST)),
            "{t}"
        );
        assert!(t.lines().all(|l| l.len() <= TEXT_WIDTH as usize), "{t}");
    }

    #[test]
    fn summary_names_the_best_and_the_failed() {
        let s = summary(&sample());
        let line = |p: &str| s.lines().find(|l| l.starts_with(p)).unwrap().to_string();
        assert!(
            line("a ").contains("id") && !line("a ").contains("nmpc"),
            "{s}"
        );
        assert!(line("b ").contains("lqr, dlqr"), "{s}");
        assert!(s.contains("2 of 6 runs did not complete"), "{s}");
        assert!(s.contains("crashed at t = 1 s, below the floor"), "{s}");
        assert!(s.contains("no metrics"), "{s}");
        let only_failed = [row("c", "lqr", None, Some("boom"))];
        assert!(summary(&only_failed).contains("(no run completed)"));
    }

    #[test]
    fn csv_has_one_row_per_run_and_a_column_per_criterion() {
        let t = table(&sample(), Format::Csv).unwrap();
        let mut r = csv::Reader::from_reader(t.as_bytes());
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(header[..4], ["scenario", "controller", "end", "error"]);
        assert_eq!(header.len(), 4 + CRITERIA.len());
        let records: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(records.len(), 6);
        let rms = header.iter().position(|h| h == "distance_rms").unwrap();
        assert_eq!(records[1][rms].parse::<f64>().unwrap(), 0.25);
        // A field with a comma is quoted, and reads back whole.
        assert!(t.contains("\"crashed at t = 1 s, below the floor\""));
        assert_eq!(&records[2][3], "crashed at t = 1 s, below the floor");
        assert_eq!(&records[5][rms], "");
    }

    #[test]
    fn markdown_has_a_row_per_run() {
        let t = table(&sample(), Format::Markdown).unwrap();
        assert_eq!(t.lines().count(), 2 + 6);
        assert!(t.lines().nth(1).unwrap().starts_with("|-"));
        assert!(t.contains("Functional Phi"));
    }
}
