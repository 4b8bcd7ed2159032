//! The C program `c/closed_loop.c`, compiled by the host C compiler
//! against the static library, flies the self-test's LQR hover recovery
//! through the ABI and reproduces the Rust closed loop
//! (`quad_selftest::HoverRecovery::standard`) bit for bit, in `f64` and
//! `f32`.
//!
//! `c/estimated_loop.c` flies the LQR on the error-state EKF's estimate
//! (a simulated IMU propagating it, mocap poses fused) and reproduces the
//! same loop written here in Rust on quad-estimate's `Eskf`, bit for bit;
//! its device build (QEMU, f32) is held to the same loop when
//! `scripts/test-ffi device` passes its output in
//! `QUAD_FFI_DEVICE_ESTIMATED_LOG`.
//!
//! The compiler is `$CC` or `cc`; without one the test is skipped with a
//! message, unless `QUAD_FFI_REQUIRE_CC=1` (set by scripts/test and
//! scripts/test-ffi, which install gcc first), when it fails.

use nalgebra::Vector3;
use quad_control::lqr::{Lqr, LqrWeights};
use quad_control::{Controller, Reference};
use quad_estimate::{Config, Eskf, Fusion, ImuSample, Measurement, Nominal, Uncertainty};
use quad_model::scalar::{c, Real};
use quad_model::{Disturbance, Params, RigidState, State};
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

/// The loop of `c/estimated_loop.c`, statement for statement, in Rust:
/// `(hex figures by name, counts)` as the C program prints them.
fn estimated_loop_in_rust<T: Real>() -> (Vec<(&'static str, Vec<f64>)>, Vec<u32>) {
    let to64 = |x: T| quad_model::scalar::to_f64(x);
    let params = Params::<T>::belkheiri2012();
    let mut lqr = Lqr::new(&params, &LqrWeights::thesis()).unwrap();
    let mass = params.mass();
    let r = Reference::hover_at(Vector3::new(T::zero(), T::zero(), c(2.0)), c(0.5));
    let mut x = State::<T> {
        position: r.position + Vector3::new(c(0.3), -c::<T>(0.2), c(0.3)),
        euler: Vector3::new(c(0.1), c(-0.1), r.yaw + c(0.1)),
        ..State::default()
    };
    let r0 = RigidState::from_euler(&x).unwrap();
    let start = Nominal {
        position: r0.position,
        velocity: r0.velocity,
        attitude: r0.attitude,
        ..Nominal::default()
    };
    let mut eskf = Eskf::new(Config::default(), start, Uncertainty::default()).unwrap();
    let mut gyro = r0.rates;
    let mut nis_average = T::one();
    let mut average = |nis: T, dim: f64| {
        nis_average += c::<T>(0.1) * (nis / c::<T>(dim) - nis_average);
        nis_average
    };
    let dt: T = c(1e-3);
    let mut w = params.hover().unwrap();
    let mut cmd = w;
    let mut thrust = T::zero();
    let mut est = x;
    let mut counts = [0u32; 3];
    let mut health_avg = T::one();
    for k in 0..3000u32 {
        let t = dt * c(f64::from(k));
        if k % 5 == 0 {
            est = eskf
                .nominal()
                .rigid(&gyro)
                .to_euler_near(&est.euler)
                .unwrap();
            let u = lqr.update(t, &est, &r).unwrap();
            cmd = u.rotor_speeds;
            thrust = u.achieved.to_vector()[0];
        }
        let (x2, w2) =
            quad_model::plant_step(&params, &x, &w, &cmd, &Disturbance::none(), dt).unwrap();
        x = x2;
        w = w2;
        let imu = ImuSample::new(x.rates, Vector3::new(T::zero(), T::zero(), thrust / mass));
        eskf.propagate(&imu, dt).unwrap();
        gyro = imu.gyro;
        if (k + 1) % 10 == 0 {
            let q = RigidState::from_euler(&x).unwrap().attitude;
            let pose = Measurement::Pose {
                position: x.position,
                attitude: q,
            };
            let f = eskf.fuse(&pose).unwrap();
            match f {
                Fusion::Accepted { .. } => counts[0] += 1,
                Fusion::Rejected { .. } => counts[1] += 1,
                Fusion::Reset { .. } => counts[2] += 1,
            }
            if let Some(nis) = f.nis() {
                health_avg = average(nis, 6.0);
            }
        }
    }
    let est_final = eskf
        .nominal()
        .rigid(&gyro)
        .to_euler_near(&est.euler)
        .unwrap();
    let p = *eskf.covariance();
    let dev: Vec<T> = (0..15).map(|i| p[(i, i)].max(T::zero()).sqrt()).collect();
    let max3 = |k: usize| dev[k].max(dev[k + 1]).max(dev[k + 2]);
    let n = *eskf.nominal();
    let q = n.attitude.quaternion();
    let nominal: Vec<T> = [
        n.position.as_slice(),
        n.velocity.as_slice(),
        &[q.w, q.i, q.j, q.k],
        n.gyro_bias.as_slice(),
        n.accel_bias.as_slice(),
    ]
    .concat();
    let far = x.position + Vector3::new(c(20.0), T::zero(), T::zero());
    let outcome = |f: &Fusion<T>| match f {
        Fusion::Accepted { .. } => 0,
        Fusion::Rejected { .. } => 1,
        Fusion::Reset { .. } => 2,
    };
    let mut verdicts = Vec::new();
    let mut outcomes = Vec::new();
    for (m, dim) in [
        (Measurement::GpsPosition(far), Some(3.0)),
        (Measurement::GpsVelocity(x.velocity), None),
        (Measurement::Baro(x.position.z - c(20.0)), None),
    ] {
        let f = eskf.fuse(&m).unwrap();
        if let (Some(d), Some(nis)) = (dim, f.nis()) {
            average(nis, d);
        }
        verdicts.push(f.nis().unwrap_or(T::zero()));
        outcomes.push(outcome(&f));
    }
    let v = |xs: &[T]| xs.iter().map(|&x| to64(x)).collect::<Vec<f64>>();
    let rejections = quad_estimate::Source::ALL
        .iter()
        .map(|&s| eskf.rejections(s))
        .max()
        .unwrap();
    let figures = vec![
        ("state", v(x.to_vector().as_slice())),
        ("estimate", v(est_final.to_vector().as_slice())),
        ("deviations", v(&dev)),
        ("nominal", v(&nominal)),
        ("health", v(&[health_avg, max3(0), max3(6), nis_average])),
        ("verdicts", v(&verdicts)),
    ];
    let mut all = counts.to_vec();
    all.extend(outcomes);
    all.push(rejections);
    (figures, all)
}

fn same_estimated_loop_as_rust<T: Real>(out: &str) {
    let (figures, counts) = estimated_loop_in_rust::<T>();
    for (name, want) in figures {
        let have: Vec<f64> = field(out, &format!("hex {name} "))
            .into_iter()
            .map(hex_float)
            .collect();
        assert_eq!(have.len(), want.len(), "{name}");
        for (i, (c, rust)) in have.iter().zip(&want).enumerate() {
            assert_eq!(
                c.to_bits(),
                rust.to_bits(),
                "{name}[{i}]: C {c:e}, Rust {rust:e}"
            );
        }
    }
    let have: Vec<u32> = field(out, "counts ")
        .into_iter()
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(have[..counts.len()], counts[..], "counts");
    // Poses fused, none rejected; the GPS fix and the barometer 20 m off
    // rejected, the GPS velocity fused; the supervisor on reason 6 (the
    // estimator's health) after the fix, not before.
    assert_eq!(counts[..3], [300, 0, 0]);
    assert_eq!(counts[3..6], [1, 0, 1]);
    assert_eq!(have[counts.len()..], [0, 6]);
    assert!(out.contains("C ESTIMATED LOOP PASS"));
}

#[test]
fn c_estimated_loop_reproduces_rust_bit_for_bit() {
    let Some(cc) = compiler() else {
        let required = std::env::var_os("QUAD_FFI_REQUIRE_CC").is_some_and(|v| v == "1");
        assert!(!required, "no C compiler and QUAD_FFI_REQUIRE_CC=1");
        eprintln!("SKIPPED: no C compiler (set CC or install gcc; scripts/test-ffi does)");
        return;
    };
    let out64 = run_c_file(&cc, "estimated_loop.c", false);
    print!("{out64}");
    same_estimated_loop_as_rust::<f64>(&out64);
    let out32 = run_c_file(&cc, "estimated_loop.c", true);
    print!("{out32}");
    same_estimated_loop_as_rust::<f32>(&out32);
}

/// The device build of `c/estimated_loop.c` (`-DQUAD_DEVICE -DQUAD_F32`,
/// linked against the thumbv7em static library, run under QEMU
/// mps2-an386 by `scripts/test-ffi device`, which points
/// `QUAD_FFI_DEVICE_ESTIMATED_LOG` at its output) reproduces the same loop
/// in Rust on the host, bit for bit. Without the variable there is no
/// device output to check and the test says so.
#[test]
fn device_estimated_loop_reproduces_rust_bit_for_bit() {
    let Some(log) = std::env::var_os("QUAD_FFI_DEVICE_ESTIMATED_LOG") else {
        eprintln!("SKIPPED: no device output (scripts/test-ffi device sets QUAD_FFI_DEVICE_ESTIMATED_LOG)");
        return;
    };
    let out = std::fs::read_to_string(&log).unwrap_or_else(|e| panic!("{log:?}: {e}"));
    print!("{out}");
    same_estimated_loop_as_rust::<f32>(&out);
}
