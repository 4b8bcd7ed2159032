//! The `quad-sim` command line: `list`, `run`, `compare`, `margins`,
//! `sweep`, `recovery`, `plot`.
//!
//! [`main`] parses the arguments, runs the command and returns the process
//! exit code: 0 on success (a run that ends in a reported crash is a
//! result, not a failure), 1 when the request cannot be carried out
//! (unknown name, bad value, unwritable path), 2 for a malformed command
//! line.

use crate::autopilot::{compare_levels, levels_table, simulate_autopilot, AutopilotOptions};
use crate::catalog;
use crate::engine::{simulate_logged, Sink};
use crate::error::SimError;
use crate::log::{read_log, McapSink};
use crate::plot::{plot_series, PlotLabels};
use crate::registry::Registry;
use crate::report::{format_number, summary, table_with_margins, Format, Row};
use crate::run::{End, Run, CRITERIA};
use crate::scenario::Scenario;
use clap::{Args, Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

mod margins;
mod sweeps;
use margins::{margins_cmd, MarginsArgs};
use sweeps::{recovery_cmd, sweep_cmd, RecoveryArgs, SweepArgs};

/// Closed-loop quadrotor simulation of the seed papers' scenarios.
#[derive(Parser, Debug)]
#[command(
    name = "quad-sim",
    version,
    about = "Closed-loop quadrotor simulation: the seed papers' scenarios, every controller, MCAP logs and plots",
    after_help = "Examples:\n  quad-sim list\n  quad-sim run --scenario step-1m --controller lqr --out step.mcap\n  quad-sim compare --out out\n  quad-sim sweep --scenario wind-gust --controller lqr --runs 200 --seed 7\n  quad-sim plot step.mcap --out plots"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the shipped scenarios and the registered controllers.
    #[command(after_help = "Example:\n  quad-sim list")]
    List,
    /// Run one scenario with one controller and print its metrics.
    #[command(
        after_help = "Examples:\n  quad-sim run --scenario hover-recovery --controller lqr\n  quad-sim run --scenario beniak-eight --controller id --out eight.mcap --json\n  quad-sim run --scenario motor-fault --controller lqr --duration 4 --plots fault"
    )]
    Run(RunArgs),
    /// Run a grid of scenarios x controllers and print a Table-4-style comparison.
    #[command(
        after_help = "Examples:\n  quad-sim compare\n  quad-sim compare --out out\n  quad-sim compare --scenarios step-1m,beniak-circle --controllers lqr,id --format markdown\n  quad-sim compare --scenarios wind-gust --controllers lqr,dlqr,nmpc --margins"
    )]
    Compare(CompareArgs),
    /// Gain, phase and delay margins and the lowest stable rate of the linear controllers.
    #[command(
        after_help = "Examples:\n  quad-sim margins\n  quad-sim margins --scenarios wind-gust --controllers lqr --rate 250\n  quad-sim margins --format json"
    )]
    Margins(MarginsArgs),
    /// Monte Carlo over mass, inertia, drag and wind dispersions.
    #[command(
        after_help = "Examples:\n  quad-sim sweep --scenario wind-gust --controller lqr --runs 200 --seed 7\n  quad-sim sweep --scenario step-1m --controller id --runs 50 --seed 1 --mass 0.2 --format json"
    )]
    Sweep(SweepArgs),
    /// Recovery from attitudes uniform on SO(3) with random body rates.
    #[command(
        after_help = "Examples:\n  quad-sim recovery --controllers geometric --starts 10000\n  quad-sim recovery --controllers geometric,pid-cascade,lqr --starts 1000 --max-rate 5 --format json"
    )]
    Recovery(RecoveryArgs),
    /// Draw PNG plots from an MCAP log written by `run` or `compare`.
    #[command(after_help = "Example:\n  quad-sim plot step.mcap --out plots")]
    Plot(PlotArgs),
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a positive, finite number")),
    }
}

fn fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{s}` is not a finite number >= 0")),
    }
}

fn level_arg(s: &str) -> Result<quad_control::setpoint::Level, String> {
    AutopilotOptions::parse_level(s).map_err(|e| e.to_string())
}

/// Flying a controller through a setpoint level (`--level`).
#[derive(Args, Debug, Clone)]
struct LevelArgs {
    /// Fly the controller through this output level over the rate loop:
    /// rotor-speeds, normalized-wrench, ctbr or thrust-attitude.
    #[arg(long, value_parser = level_arg, value_name = "LEVEL")]
    level: Option<quad_control::setpoint::Level>,
    /// With --level: the controller's (outer-loop) rate, Hz (must divide the rate-loop rate).
    #[arg(long, default_value_t = 100.0, value_parser = positive, allow_negative_numbers = true, value_name = "HZ")]
    outer_rate: f64,
    /// With --level: the rate loop's rate, Hz (must divide the plant rate).
    #[arg(long, default_value_t = 1000.0, value_parser = positive, allow_negative_numbers = true, value_name = "HZ")]
    rate_loop_rate: f64,
}

impl LevelArgs {
    fn options(&self) -> Option<AutopilotOptions> {
        self.level.map(|level| AutopilotOptions {
            level,
            outer_rate: self.outer_rate,
            rate_loop_rate: self.rate_loop_rate,
        })
    }
}

/// A delay, s: any number here, so that a negative or non-finite one is
/// refused by [`Scenario::validate`] with [`SimError::InvalidDelay`], the
/// same error as from Rust and Python.
fn delay(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .map_err(|_| format!("`{s}` is not a number of seconds"))
}

/// The transport delays of `run` and `compare` ([`crate::latency`]).
#[derive(Args, Debug, Default)]
struct DelayArgs {
    /// Delay of the state the controller sees, s (rounded to whole plant steps).
    #[arg(long, value_parser = delay, allow_negative_numbers = true, value_name = "S")]
    state_delay: Option<f64>,
    /// Delay of the command on its way to the rotors, s (rounded to whole plant steps).
    #[arg(long, value_parser = delay, allow_negative_numbers = true, value_name = "S")]
    command_delay: Option<f64>,
}

impl DelayArgs {
    /// Overrides the scenario's delays with those given.
    fn apply(&self, s: &mut Scenario) {
        if let Some(d) = self.state_delay {
            s.latency.state = d;
        }
        if let Some(d) = self.command_delay {
            s.latency.command = d;
        }
    }
}

/// Flying on an estimate (`--estimator`, [`crate::estimation`]).
#[derive(Args, Debug, Default)]
struct EstimatorArgs {
    /// Fly on this estimator's estimate from simulated sensors instead of
    /// the true state: `ekf`. With `compare`: each cell flown on the
    /// perfect state and estimated, their RMS deviations side by side.
    #[arg(long, value_name = "NAME")]
    estimator: Option<String>,
    /// The sensors the estimator fuses: `mocap` (IMU 1 kHz, mocap 100 Hz
    /// with 10 ms latency) or `gps` (IMU, GPS 10 Hz with 100 ms, barometer).
    /// Default `mocap`; only with `--estimator`.
    #[arg(long, value_name = "SUITE", requires = "estimator")]
    sensors: Option<String>,
}

impl EstimatorArgs {
    /// The estimation asked for, if any (an unknown name is an error).
    fn estimation(&self) -> Result<Option<crate::estimation::Estimation>, SimError> {
        match &self.estimator {
            Some(e) => Ok(Some(crate::estimation::Estimation::named(
                e,
                self.sensors.as_deref().unwrap_or("mocap"),
            )?)),
            None => Ok(None),
        }
    }
}

fn format_arg(s: &str) -> Result<Format, String> {
    s.parse::<Format>().map_err(|e| e.to_string())
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Scenario name (see `quad-sim list`).
    #[arg(long, short)]
    scenario: String,
    /// Controller name: lqr, dlqr, lqi, dlqi, fl-lqr, id, tvlqr or nmpc (those registered).
    #[arg(long, short)]
    controller: String,
    /// Stream the run to this MCAP file.
    #[arg(long, short, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Override the scenario's duration, s.
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "S")]
    duration: Option<f64>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// Override the scenario's seed (noise, turbulence).
    #[arg(long)]
    seed: Option<u64>,
    /// Controller rate, Hz (must divide the plant rate).
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "HZ")]
    rate: Option<f64>,
    /// Recording and logging rate, Hz (must divide the plant rate).
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "HZ")]
    log_rate: Option<f64>,
    /// Also write PNG plots into this folder.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Run even if the scenario does not list the controller.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    level: LevelArgs,
    #[command(flatten)]
    delays: DelayArgs,
    #[command(flatten)]
    estimator: EstimatorArgs,
}

#[derive(Args, Debug)]
struct CompareArgs {
    /// Scenarios, comma-separated (default: all shipped).
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<String>,
    /// Controllers, comma-separated (default: all registered). Each scenario
    /// runs the ones it lists as applicable.
    #[arg(long, value_delimiter = ',')]
    controllers: Vec<String>,
    /// Write one MCAP per run and its plots into this folder, plus the table.
    #[arg(long, short, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Table format: text, markdown, csv or json.
    #[arg(long, short, default_value = "text", value_parser = format_arg)]
    format: Format,
    /// Override every scenario's duration, s.
    #[arg(long, value_parser = positive, allow_negative_numbers = true, value_name = "S")]
    duration: Option<f64>,
    /// With --out: write the MCAP logs but no plots.
    #[arg(long)]
    no_plots: bool,
    /// Worker threads (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Also the gain, phase and delay margins and the lowest stable rate of
    /// each linear controller (lqr, dlqr), as `quad-sim margins` gives them:
    /// a table after the criteria, more columns in csv, a field in json.
    #[arg(long)]
    margins: bool,
    /// With --level: instead of the criteria table, each cell's RMS
    /// deviation flown directly and through the level, and their ratio.
    #[command(flatten)]
    level: LevelArgs,
    #[command(flatten)]
    delays: DelayArgs,
    #[command(flatten)]
    estimator: EstimatorArgs,
}

#[derive(Args, Debug)]
struct PlotArgs {
    /// An MCAP file written by `quad-sim run --out` or `compare --out`.
    #[arg(value_name = "RUN.mcap")]
    log: PathBuf,
    /// Folder for the PNG files (created if missing).
    #[arg(long, short, value_name = "DIR")]
    out: PathBuf,
}

/// Parses `args` (program name first), runs the command and returns the
/// exit code. Output goes to stdout, errors to stderr.
pub fn main<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let registry = Registry::builtin();
    let mut out = std::io::stdout().lock();
    let result = match cli.command {
        Command::List => list(&registry, &mut out),
        Command::Run(a) => run(&registry, a, &mut out),
        Command::Compare(a) => compare(&registry, a, &mut out),
        Command::Margins(a) => margins_cmd(&registry, a, &mut out),
        Command::Sweep(a) => sweep_cmd(&registry, a, &mut out),
        Command::Recovery(a) => recovery_cmd(&registry, a, &mut out),
        Command::Plot(a) => plot(a, &mut out),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            let _ = out.flush();
            eprintln!("error: {e}");
            if matches!(e, SimError::NotApplicable { .. }) {
                eprintln!("hint: `quad-sim run --force` runs it anyway");
            }
            1
        }
    }
}

fn w(out: &mut dyn Write, s: &str) -> Result<(), SimError> {
    out.write_all(s.as_bytes())
        .map_err(|e| SimError::io(std::path::Path::new("<stdout>"), e))
}

fn list(registry: &Registry, out: &mut dyn Write) -> Result<(), SimError> {
    let mut s = String::from("Scenarios:\n");
    let width = catalog::SCENARIOS
        .iter()
        .map(|e| e.name.len())
        .max()
        .unwrap_or(0);
    for e in catalog::SCENARIOS {
        let sc = catalog::scenario(e.name)?;
        s.push_str(&format!(
            "  {:<width$}  {}\n  {:<width$}  [{:.1} s; controllers: {}]\n",
            e.name,
            e.summary,
            "",
            sc.duration,
            sc.controllers.join(", ")
        ));
    }
    s.push_str("\nControllers registered in this build:\n");
    for e in registry.entries() {
        s.push_str(&format!(
            "  {:<8} {} ({} Hz)\n",
            e.name, e.summary, e.default_rate
        ));
    }
    let missing: Vec<&str> = crate::scenario::ALL_CONTROLLERS
        .iter()
        .filter(|c| registry.get(c).is_err())
        .copied()
        .collect();
    if !missing.is_empty() {
        s.push_str(&format!(
            "  named by scenarios but not registered: {}\n",
            missing.join(", ")
        ));
    }
    w(out, &s)
}

fn load_scenario(
    name: &str,
    duration: Option<f64>,
    seed: Option<u64>,
) -> Result<Scenario, SimError> {
    let mut s = catalog::scenario(name)?;
    if let Some(d) = duration {
        s.duration = d;
    }
    if let Some(seed) = seed {
        s.seed = seed;
    }
    Ok(s)
}

fn check_applicable(s: &Scenario, controller: &str, registry: &Registry) -> Result<(), SimError> {
    registry.get(controller)?;
    if s.applies_to(controller) {
        Ok(())
    } else {
        Err(SimError::NotApplicable {
            controller: controller.to_string(),
            scenario: s.name.clone(),
            applicable: s.controllers.clone(),
        })
    }
}

fn labels(s: &Scenario, controller: &str) -> PlotLabels {
    PlotLabels {
        title: format!("{} / {controller}", s.name),
        speed_limits: Some((s.plant.speed_min().into(), s.plant.speed_max().into())),
    }
}

/// Runs one cell, streaming to `log` when given.
fn run_one(
    s: &Scenario,
    controller: &str,
    registry: &Registry,
    log: Option<&Path>,
    level: Option<&AutopilotOptions>,
) -> Result<Run, SimError> {
    let fly = |sink: Option<&mut dyn Sink>| match level {
        Some(o) => simulate_autopilot(s, controller, registry, o, sink),
        None => simulate_logged(s, controller, registry, sink),
    };
    let Some(path) = log else {
        return fly(None);
    };
    // Refuse what can be refused before a file is created.
    let entry = registry.get(controller)?;
    match level {
        Some(o) => {
            o.validate(s.plant_rate)?;
            s.validate(o.rate_loop_rate)?;
        }
        None => {
            s.validate(s.controller_rate.unwrap_or(entry.default_rate))?;
        }
    }
    let mut sink = McapSink::create(path)?;
    let r = fly(Some(&mut sink as &mut dyn Sink));
    if r.is_err() {
        // The controller could not be built: no run, so no log.
        let _ = sink.finish();
        let _ = std::fs::remove_file(path);
    }
    r
}

fn metrics_text(run: &Run) -> String {
    let mut s = format!(
        "{} / {}: {}",
        run.scenario,
        run.controller,
        match &run.end {
            End::Completed => "completed".to_string(),
            End::Stopped { error, .. } => format!("stopped: {error}"),
        }
    );
    s.push_str(&format!(
        " ({} steps, {:.0}x real time)\n",
        run.steps,
        run.real_time_factor()
    ));
    if let Some(m) = &run.metrics {
        let wd = CRITERIA.iter().map(|k| k.label.len()).max().unwrap_or(0);
        for k in CRITERIA {
            s.push_str(&format!(
                "  {:<wd$}  {}\n",
                k.label,
                format_number((k.value)(m))
            ));
        }
    }
    s
}

fn run(registry: &Registry, a: RunArgs, out: &mut dyn Write) -> Result<(), SimError> {
    let mut s = load_scenario(&a.scenario, a.duration, a.seed)?;
    if !a.force {
        check_applicable(&s, &a.controller, registry)?;
    }
    if let Some(r) = a.rate {
        s.controller_rate = Some(r);
    }
    if let Some(r) = a.log_rate {
        s.record_rate = r;
    }
    a.delays.apply(&mut s);
    s.estimation = a.estimator.estimation()?;
    let options = a.level.options();
    if options.is_some() && a.rate.is_some() {
        return Err(SimError::invalid(
            "--rate sets the rate of a controller flown directly; with --level use --outer-rate and --rate-loop-rate",
        ));
    }
    let run = run_one(
        &s,
        &a.controller,
        registry,
        a.out.as_deref(),
        options.as_ref(),
    )?;
    let mut plots = Vec::new();
    if let Some(dir) = &a.plots {
        plots = plot_series(&run.series, &labels(&s, &a.controller), dir)?;
    }
    if a.json {
        let v = serde_json::json!({
            "scenario": run.scenario,
            "controller": run.controller,
            "end": run.end.label(),
            "error": run.result().err().map(|e| e.to_string()),
            "stop_time": match &run.end { End::Stopped { time, .. } => Some(*time), End::Completed => None },
            "steps": run.steps,
            "wall_time": run.wall_time,
            "real_time_factor": run.real_time_factor(),
            "metrics": run.metrics,
            "log": a.out.as_ref().map(|p| p.display().to_string()),
            "plots": plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        w(
            out,
            &format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default()),
        )
    } else {
        let mut t = metrics_text(&run);
        if let Some(p) = &a.out {
            t.push_str(&format!("log: {}\n", p.display()));
        }
        if let Some(d) = &a.plots {
            t.push_str(&format!("plots: {}\n", d.display()));
        }
        w(out, &t)
    }
}

fn compare(registry: &Registry, a: CompareArgs, out: &mut dyn Write) -> Result<(), SimError> {
    let names = if a.scenarios.is_empty() {
        catalog::names()
    } else {
        a.scenarios.clone()
    };
    let mut scenarios = Vec::new();
    for n in &names {
        let mut s = load_scenario(n, a.duration, None)?;
        a.delays.apply(&mut s);
        // A bad delay is the request's fault, not one run's: refuse it
        // before anything runs.
        s.latency.steps(1.0 / s.plant_rate)?;
        scenarios.push(s);
    }
    let controllers = if a.controllers.is_empty() {
        registry.names()
    } else {
        for c in &a.controllers {
            registry.get(c)?;
        }
        a.controllers.clone()
    };
    let mut cells: Vec<(usize, String)> = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        for c in &controllers {
            if s.applies_to(c) {
                cells.push((i, c.clone()));
            }
        }
    }
    if cells.is_empty() {
        return Err(SimError::invalid(
            "no scenario lists any of the requested controllers",
        ));
    }
    if let Some(estimation) = a.estimator.estimation()? {
        if a.level.options().is_some() || a.margins || a.out.is_some() {
            return Err(SimError::invalid(
                "compare --estimator prints the perfect-state and estimated table only; drop --level, --margins and --out",
            ));
        }
        for s in &scenarios {
            estimation.validate(s.plant_rate)?;
        }
        let cells: Vec<(Scenario, String)> = cells
            .iter()
            .map(|(i, c)| (scenarios[*i].clone(), c.clone()))
            .collect();
        let rows = crate::estimation::compare_estimated(
            &cells,
            registry,
            &estimation,
            a.threads.unwrap_or(0),
        );
        return w(out, &crate::estimation::estimates_table(&rows));
    }
    if let Some(options) = a.level.options() {
        if a.margins {
            return Err(SimError::invalid(
                "--margins are those of the controllers flown directly; drop --level",
            ));
        }
        return compare_through_level(&cells, &scenarios, registry, &a, &options, out);
    }
    // Cheap, and refused before anything runs if they cannot be computed.
    let margins = if a.margins {
        Some(cell_margins(&cells, &scenarios, registry)?)
    } else {
        None
    };
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, e))?;
    }
    let started = std::time::Instant::now();
    let rows = run_cells(&cells, &scenarios, registry, &a)?;
    write_compare(
        &rows,
        margins.as_deref(),
        &a,
        started.elapsed().as_secs_f64(),
        out,
    )
}

/// The margins of every cell whose controller is linear
/// ([`crate::margins::linear_margins`]), in cell order.
fn cell_margins(
    cells: &[(usize, String)],
    scenarios: &[Scenario],
    registry: &Registry,
) -> Result<Vec<crate::margins::LinearMargins>, SimError> {
    let mut m = Vec::new();
    for (i, c) in cells {
        if let Some(lm) = crate::margins::linear_margins(&scenarios[*i], c, registry)? {
            m.push(lm);
        }
    }
    Ok(m)
}

/// `compare --level`: every cell flown directly and through the level,
/// as a Markdown table of RMS deviations and their ratio.
fn compare_through_level(
    cells: &[(usize, String)],
    scenarios: &[Scenario],
    registry: &Registry,
    a: &CompareArgs,
    options: &AutopilotOptions,
    out: &mut dyn Write,
) -> Result<(), SimError> {
    for s in scenarios {
        options.validate(s.plant_rate)?;
    }
    if a.out.is_some() {
        return Err(SimError::invalid(
            "compare --level prints a table only; drop --out",
        ));
    }
    let cells: Vec<(Scenario, String)> = cells
        .iter()
        .map(|(i, c)| (scenarios[*i].clone(), c.clone()))
        .collect();
    let rows = compare_levels(&cells, registry, options, a.threads.unwrap_or(0));
    w(out, &levels_table(&rows, options))
}

/// Runs every (scenario index, controller) cell on a pool of threads, in
/// the order given. A run that cannot start becomes a failed row; an I/O
/// failure (unwritable folder) stops the whole command.
fn run_cells(
    cells: &[(usize, String)],
    scenarios: &[Scenario],
    registry: &Registry,
    a: &CompareArgs,
) -> Result<Vec<Row>, SimError> {
    let threads = a
        .threads
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(cells.len());
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Row, SimError>>>> = Mutex::new(vec![None; cells.len()]);
    let bar = progress(cells.len() as u64);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= cells.len() {
                    break;
                }
                let (i, c) = &cells[k];
                let s = &scenarios[*i];
                bar.set_message(format!("{} / {c}", s.name));
                let res = compare_cell(s, c, registry, a.out.as_deref(), !a.no_plots);
                if let Ok(mut v) = results.lock() {
                    v[k] = Some(res);
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (k, r) in results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .enumerate()
    {
        match r {
            Some(Ok(r)) => rows.push(r),
            Some(Err(
                e @ (SimError::Io { .. } | SimError::Mcap { .. } | SimError::Plot { .. }),
            )) => return Err(e),
            Some(Err(e)) => {
                let (i, c) = &cells[k];
                rows.push(Row::failed(&scenarios[*i].name, c, &e));
            }
            None => {}
        }
    }
    Ok(rows)
}

/// Prints the comparison in the chosen format (text: the table, the
/// summary and a closing line) and writes every format under `--out`.
fn write_compare(
    rows: &[Row],
    margins: Option<&[crate::margins::LinearMargins]>,
    a: &CompareArgs,
    wall: f64,
    out: &mut dyn Write,
) -> Result<(), SimError> {
    let report = |f: Format| -> Result<String, SimError> {
        let t = table_with_margins(rows, margins, f)?;
        Ok(match f {
            Format::Text => format!("{t}\n{}", summary(rows)),
            _ => t,
        })
    };
    if let Some(dir) = &a.out {
        for (name, f) in [
            ("table.txt", Format::Text),
            ("table.md", Format::Markdown),
            ("table.csv", Format::Csv),
            ("table.json", Format::Json),
        ] {
            let p = dir.join(name);
            std::fs::write(&p, report(f)?).map_err(|e| SimError::io(&p, e))?;
        }
    }
    w(out, &report(a.format)?)?;
    if a.format == Format::Text {
        let mut end = format!("\n{} runs in {wall:.1} s", rows.len());
        if let Some(dir) = &a.out {
            end.push_str(&format!(
                "; MCAP logs{} and tables (every criterion: table.csv, .md, .json) in {}",
                if a.no_plots { "" } else { ", plots" },
                dir.display()
            ));
        }
        w(out, &format!("{end}\n"))?;
    }
    Ok(())
}

fn compare_cell(
    s: &Scenario,
    controller: &str,
    registry: &Registry,
    dir: Option<&Path>,
    plots: bool,
) -> Result<Row, SimError> {
    let stem = format!("{}__{}", s.name, controller);
    let log = dir.map(|d| d.join(format!("{stem}.mcap")));
    let run = run_one(s, controller, registry, log.as_deref(), None)?;
    if let (Some(d), true) = (dir, plots) {
        if run.series.len() >= 2 {
            plot_series(&run.series, &labels(s, controller), d.join(&stem))?;
        }
    }
    Ok(Row::of(&run))
}

/// A progress bar on stderr when it is a terminal; hidden when stderr is
/// piped or redirected, so nothing but the results reaches a file. It
/// names the run last started and ticks on its own, so the elapsed time
/// moves during a long run too.
fn progress(n: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar =
        indicatif::ProgressBar::with_draw_target(Some(n), indicatif::ProgressDrawTarget::stderr());
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} runs, eta {eta}  {wide_msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(250));
    bar
}

fn plot(a: PlotArgs, out: &mut dyn Write) -> Result<(), SimError> {
    let log = read_log(&a.log)?;
    let labels = match &log.info {
        Some(i) => PlotLabels {
            title: format!("{} / {}", i.scenario, i.controller),
            speed_limits: Some((i.speed_min, i.speed_max)),
        },
        None => PlotLabels::default(),
    };
    let files = plot_series(&log.series, &labels, &a.out)?;
    let mut s = String::new();
    for f in files {
        s.push_str(&format!("{}\n", f.display()));
    }
    w(out, &s)
}
