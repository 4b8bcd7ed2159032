//! Replays the fuzz corpus (`fuzz/corpus/<target>/*`) through the fuzz
//! harness (`quad_testkit::harness`, the same checks libFuzzer runs) on
//! stable Rust, so that every seed and every crash that was fixed and added
//! to the corpus stays a regression test of `cargo test`. Each target is
//! one test, which names every file that fails.

use quad_testkit::harness;
use std::path::{Path, PathBuf};

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs every corpus file of `target`, collecting failures so that one
/// broken input does not hide the others.
fn replay(target: &str) {
    let files = corpus(target);
    assert!(
        files.len() >= 3,
        "fuzz/corpus/{target} should hold a seed corpus, found {} files",
        files.len()
    );
    let mut failed = Vec::new();
    for f in &files {
        let data = std::fs::read(f).expect("corpus file");
        let r = std::panic::catch_unwind(|| harness::run(target, &data));
        if r.is_err() {
            failed.push(f.display().to_string());
        }
    }
    assert!(
        failed.is_empty(),
        "{target}: {} of {} corpus files fail:\n{}",
        failed.len(),
        files.len(),
        failed.join("\n")
    );
}

#[test]
fn every_target_has_a_corpus_and_a_runner() {
    for t in harness::TARGETS {
        assert!(!corpus(t).is_empty(), "{t}");
    }
}

#[test]
fn corpus_params() {
    replay("params");
}

#[test]
fn corpus_care() {
    replay("care");
}

#[test]
fn corpus_allocator() {
    replay("allocator");
}

#[test]
fn corpus_controllers() {
    replay("controllers");
}

#[test]
fn corpus_construction() {
    replay("construction");
}

#[test]
fn corpus_mcap_read() {
    replay("mcap_read");
}

#[test]
fn corpus_estimator() {
    replay("estimator");
}

/// GIVEN the closed loop of fuzz/corpus/care/regress-marginal-closed-loop
/// (gains of 3e9 on dynamics of 1e2, its slowest closed-loop pair at
/// -0.081) WHEN its nonzero entries of A and B move by up to 4 ulps THEN
/// the harness never calls the solver's certified closed loop unstable.
/// The one-hour fuzz run found it through a build whose rounding differed
/// from this one's; before the harness balanced F, 246 of 3,000 such
/// perturbations read the pair as +0.077 here.
#[test]
fn care_check_reads_badly_scaled_closed_loops_right() {
    use quad_testkit::harness::care::{check_care, CareCase};
    use quad_testkit::harness::decode::Bytes;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/care");
    let data = std::fs::read(dir.join("regress-marginal-closed-loop")).expect("corpus file");
    // Byte 0 picks the size (5: n = 12, m = 4), as in `fuzz_care`.
    assert_eq!(data[0] % 6, 5);
    let base = CareCase::<12, 4>::decode(&mut Bytes::new(&data[1..]));
    let mut rng = quad_testkit::rng::Rng::new(1);
    let mut failed = 0;
    for _ in 0..600 {
        let mut c = base;
        for v in c.a.iter_mut().chain(c.b.iter_mut()).filter(|v| **v != 0.0) {
            let k = (rng.next_u64() % 9) as i64 - 4;
            *v = f64::from_bits((v.to_bits() as i64 + k) as u64);
        }
        if std::panic::catch_unwind(|| check_care(&c)).is_err() {
            failed += 1;
        }
    }
    assert_eq!(
        failed, 0,
        "{failed} of 600 perturbed cases failed the check"
    );
}
