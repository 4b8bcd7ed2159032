//! The `quad-sim` binary, run as a user would.

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::PathBuf;

fn quad_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quad-sim"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quad-sim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn list_shows_scenarios_with_descriptions_and_controllers() {
    quad_sim()
        .arg("list")
        .assert()
        .success()
        .stdout(predicate::str::contains("hover-recovery"))
        .stdout(predicate::str::contains("beniak-eight-smooth"))
        .stdout(predicate::str::contains("motor-fault"))
        .stdout(predicate::str::contains("wind-gust"))
        .stdout(predicate::str::contains("Controllers registered"))
        .stdout(predicate::str::contains("lqr"));
}

#[test]
fn run_prints_metrics_and_writes_a_log() {
    let dir = temp_dir("run");
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("step.mcap");
    quad_sim()
        .args([
            "run",
            "--scenario",
            "step-1m",
            "--controller",
            "lqr",
            "--duration",
            "1.5",
        ])
        .arg("--out")
        .arg(&log)
        .assert()
        .success()
        .stdout(predicate::str::contains("step-1m / lqr: completed"))
        .stdout(predicate::str::contains("RMS deviation [m]"));
    assert!(std::fs::metadata(&log).unwrap().len() > 1000);

    let out = quad_sim()
        .args([
            "run",
            "-s",
            "hover-recovery",
            "-c",
            "lqr",
            "--duration",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["end"], "completed");
    assert!(v["metrics"]["distance_rms"].as_f64().unwrap() > 0.0);

    // plot reads the log back.
    let plots = dir.join("plots");
    quad_sim()
        .arg("plot")
        .arg(&log)
        .arg("--out")
        .arg(&plots)
        .assert()
        .success()
        .stdout(predicate::str::contains("position.png"));
    for f in quad_sim::plot::PLOT_FILES {
        let bytes = std::fs::read(plots.join(f)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{f}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_csv_has_criteria_rows_and_a_column_per_run() {
    let out = quad_sim()
        .args([
            "compare",
            "--scenarios",
            "step-1m,hover-recovery",
            "--controllers",
            "lqr,dlqr",
            "--duration",
            "1",
            "--format",
            "csv",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "criterion,step-1m/lqr,step-1m/dlqr,hover-recovery/lqr,hover-recovery/dlqr"
    );
    assert_eq!(lines[1], "end,completed,completed,completed,completed");
    assert_eq!(lines.len(), 2 + quad_sim::CRITERIA.len());
    assert!(lines.iter().any(|l| l.starts_with("distance_rms,")));
}

#[test]
fn compare_out_writes_logs_plots_and_tables() {
    let dir = temp_dir("compare");
    quad_sim()
        .args([
            "compare",
            "--scenarios",
            "step-1m",
            "--controllers",
            "lqr",
            "--duration",
            "1",
        ])
        .arg("--out")
        .arg(&dir)
        .assert()
        .success()
        .stdout(predicate::str::contains("Functional Phi"));
    assert!(dir.join("step-1m__lqr.mcap").exists());
    assert!(dir.join("step-1m__lqr").join("path.png").exists());
    assert!(dir.join("table.md").exists() && dir.join("table.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sweep_prints_statistics() {
    quad_sim()
        .args([
            "sweep",
            "--scenario",
            "wind-gust",
            "--controller",
            "lqr",
            "--runs",
            "4",
            "--seed",
            "3",
            "--duration",
            "1",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("4 runs, 0 failed"))
        .stdout(predicate::str::contains("median"));
}

#[test]
fn bad_scenario_name_is_a_clear_error() {
    quad_sim()
        .args(["run", "--scenario", "no-such", "--controller", "lqr"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("unknown scenario `no-such`"))
        .stderr(predicate::str::contains("hover-recovery"));
}

#[test]
fn unknown_controller_lists_the_available_ones() {
    quad_sim()
        .args(["run", "--scenario", "step-1m", "--controller", "pid"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("controller `pid`"))
        .stderr(predicate::str::contains("available: lqr"));
}

#[test]
fn bad_path_is_a_clear_error() {
    quad_sim()
        .args([
            "run",
            "--scenario",
            "step-1m",
            "--controller",
            "lqr",
            "--out",
            "/nonexistent-dir/run.mcap",
        ])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("/nonexistent-dir/run.mcap"));
    quad_sim()
        .args(["plot", "/nonexistent-dir/run.mcap", "--out", "/tmp"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("/nonexistent-dir/run.mcap"));
}

#[test]
fn unwritable_compare_folder_is_a_clear_error() {
    // A folder below a regular file cannot be created, even by root.
    let dir = temp_dir("unwritable");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("out");
    quad_sim()
        .args([
            "compare",
            "--scenarios",
            "step-1m",
            "--controllers",
            "lqr",
            "--duration",
            "0.5",
        ])
        .arg("--out")
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(out.display().to_string()));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_numbers_are_refused() {
    quad_sim()
        .args([
            "run",
            "--scenario",
            "step-1m",
            "--controller",
            "lqr",
            "--duration",
            "-1",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a positive"));
    quad_sim()
        .args([
            "run",
            "--scenario",
            "step-1m",
            "--controller",
            "lqr",
            "--rate",
            "300",
        ])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("must divide the plant rate"));
    quad_sim()
        .args(["sweep", "-s", "step-1m", "-c", "lqr", "--runs", "abc"])
        .assert()
        .code(2);
}

#[test]
fn help_everywhere_with_examples() {
    for sub in [
        vec![],
        vec!["list"],
        vec!["run"],
        vec!["compare"],
        vec!["sweep"],
        vec!["plot"],
    ] {
        let mut args = sub.clone();
        args.push("--help");
        quad_sim()
            .args(&args)
            .assert()
            .success()
            .stdout(predicate::str::contains("Example"));
    }
}
