//! The C program `c/closed_loop.c`, compiled by the host C compiler
//! against the static library, flies the self-test's LQR hover recovery
//! through the ABI and reproduces the Rust closed loop
//! (`quad_selftest::HoverRecovery::standard`) bit for bit, in `f64` and
//! `f32`.
//!
//! The compiler is `$CC` or `cc`; without one the test is skipped with a
//! message, unless `QUAD_FFI_REQUIRE_CC=1` (set by scripts/test and
//! scripts/test-ffi, which install gcc first), when it fails.

use quad_control::lqr::{Lqr, LqrWeights};
use quad_model::scalar::Real;
use quad_model::Params;
use quad_selftest::HoverRecovery;
use std::path::PathBuf;
use std::process::Command;

fn compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let found = Command::new(&cc).arg("--version").output().is_ok();
    found.then_some(cc)
}

/// The static library cargo built for this test (beside the test binary
/// in `deps/`).
fn staticlib() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    for dir in [deps, deps.parent().unwrap()] {
        let lib = dir.join("libquad_ffi.a");
        if lib.exists() {
            return lib;
        }
    }
    panic!("no libquad_ffi.a beside {}", exe.display());
}

/// Compiles and runs `c/closed_loop.c`; its standard output.
fn run_c(cc: &str, f32: bool) -> String {
    run_c_file(cc, "closed_loop.c", f32)
}

/// Compiles and runs `c/<file>`; its standard output.
fn run_c_file(cc: &str, file: &str, f32: bool) -> String {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = std::env::temp_dir().join(format!(
        "quad-ffi-{}-{}-{}",
        file.trim_end_matches(".c"),
        if f32 { "f32" } else { "f64" },
        std::process::id()
    ));
    let mut build = Command::new(cc);
    build
        .args([
            "-std=c11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffp-contract=off",
        ])
        .arg("-I")
        .arg(dir.join("include"))
        .arg(dir.join("c").join(file))
        .arg(staticlib())
        // What the Rust standard library of a host staticlib needs
        // (`rustc --print native-static-libs`).
        .args([
            "-lgcc_s",
            "-lutil",
            "-lrt",
            "-lpthread",
            "-lm",
            "-ldl",
            "-lc",
        ])
        .arg("-o")
        .arg(&exe);
    if f32 {
        build.arg("-DQUAD_F32");
    }
    let out = build.output().expect("the C compiler runs");
    assert!(
        out.status.success(),
        "C build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().expect("the C program runs");
    let _ = std::fs::remove_file(&exe);
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(run.status.success(), "the C program failed:\n{stdout}");
    stdout
}

/// A C99 hex float (`%a`: `-0x1.8p+1`, `0x0p+0`), exactly.
fn hex_float(s: &str) -> f64 {
    let (neg, s) = s.strip_prefix('-').map_or((false, s), |r| (true, r));
    let s = s.strip_prefix("0x").expect("hex float");
    let (mant, exp) = s.split_once('p').expect("binary exponent");
    let mut e: i32 = exp.parse().unwrap();
    let mut m: u64 = 0;
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    for ch in int.chars().chain(frac.chars()) {
        m = m * 16 + u64::from(ch.to_digit(16).unwrap());
    }
    e -= 4 * frac.len() as i32;
    let v = m as f64 * 2f64.powi(e);
    if neg {
        -v
    } else {
        v
    }
}

fn field<'a>(out: &'a str, key: &str) -> Vec<&'a str> {
    let line = out
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no `{key}` in:\n{out}"));
    line[key.len()..].split_whitespace().collect()
}

fn same_as_rust<T: Real>(out: &str) {
    let params = Params::<T>::belkheiri2012();
    let mut lqr = Lqr::new(&params, &LqrWeights::thesis()).unwrap();
    let r = HoverRecovery::<T>::standard()
        .run(&params, &mut lqr)
        .unwrap();
    let to64 = |x: T| quad_model::scalar::to_f64(x);
    let state: Vec<f64> = field(out, "hex state").into_iter().map(hex_float).collect();
    let want: Vec<f64> = r.final_state.to_vector().iter().map(|&x| to64(x)).collect();
    assert_eq!(state.len(), 12);
    for (i, (c, rust)) in state.iter().zip(&want).enumerate() {
        assert_eq!(
            c.to_bits(),
            rust.to_bits(),
            "state[{i}]: C {c:e}, Rust {rust:e}"
        );
    }
    let pos = hex_float(field(out, "hex position_error")[0]);
    assert_eq!(pos.to_bits(), to64(r.final_position_error).to_bits());
    let tilt = hex_float(field(out, "hex max_tilt")[0]);
    assert_eq!(tilt.to_bits(), to64(r.max_tilt).to_bits());
    let sat = format!("{} saturated", r.saturated_updates);
    assert!(out.contains(&sat), "want `{sat}` in:\n{out}");
    assert!(out.contains("C CLOSED LOOP PASS"));
}

#[test]
fn c_closed_loop_reproduces_rust_bit_for_bit() {
    let Some(cc) = compiler() else {
        let required = std::env::var_os("QUAD_FFI_REQUIRE_CC").is_some_and(|v| v == "1");
        assert!(!required, "no C compiler and QUAD_FFI_REQUIRE_CC=1");
        eprintln!("SKIPPED: no C compiler (set CC or install gcc; scripts/test-ffi does)");
        return;
    };
    assert_eq!(hex_float("-0x1.8p+1"), -3.0);
    assert_eq!(hex_float("0x0p+0"), 0.0);
    let out64 = run_c(&cc, false);
    print!("{out64}");
    same_as_rust::<f64>(&out64);
    let out32 = run_c(&cc, true);
    print!("{out32}");
    same_as_rust::<f32>(&out32);
}

#[test]
fn the_readme_example_is_c_example_c_and_runs() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let example = std::fs::read_to_string(dir.join("c/example.c")).unwrap();
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(
        readme.contains(&format!("```c\n{example}```")),
        "README.md does not show c/example.c verbatim"
    );
    let Some(cc) = compiler() else {
        let required = std::env::var_os("QUAD_FFI_REQUIRE_CC").is_some_and(|v| v == "1");
        assert!(!required, "no C compiler and QUAD_FFI_REQUIRE_CC=1");
        eprintln!("SKIPPED: no C compiler");
        return;
    };
    let out = run_c_file(&cc, "example.c", false);
    let line = out.lines().next().unwrap_or_default();
    assert!(
        readme.contains(&format!("It prints `{line}`")),
        "README: {line}"
    );
}
