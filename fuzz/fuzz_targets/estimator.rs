//! Fuzz target `estimator`; the checks are in `quad_testkit::harness` (shared
//! with `cargo test`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| quad_testkit::harness::estimator::fuzz_estimator(data));
