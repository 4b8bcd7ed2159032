//! Fuzz target `controllers`; the checks are in `src/harness` (shared with
//! `cargo test`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| quad_fuzz::harness::control::fuzz_controllers(data));
