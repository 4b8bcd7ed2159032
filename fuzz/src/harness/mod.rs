//! The invariant checks of every fuzz target, shared with `cargo test`.
//!
//! Each target is a function from arbitrary bytes to `()` that panics when
//! the contract of the code under test is broken. libFuzzer calls them from
//! `fuzz_targets/*.rs`; the root package's `tests/fuzz_corpus.rs` includes
//! this module with `#[path]` and replays every file of `fuzz/corpus/<target>/`
//! through [`run`], so each corpus file (and each fixed crash added to it)
//! is a regression test on stable Rust. The property tests of quad-model and
//! quad-control include `decode.rs`, `model.rs` and `control.rs` the same way
//! and drive the typed checks with proptest's cases.
//!
//! Everything here depends only on the workspace crates and `std`, so that
//! it compiles unchanged in all three places.

pub mod control;
pub mod decode;
pub mod log;
pub mod model;

/// The fuzz targets, by name (the file names under `fuzz_targets/` and the
/// directories under `corpus/`).
pub const TARGETS: [&str; 5] = ["params", "care", "allocator", "controllers", "mcap_read"];

/// The `params` target: airframe construction and the model on it
/// ([`model::check_params`]), then the controller designs on an airframe
/// that passed ([`control::check_designs`]).
pub fn params(data: &[u8]) {
    if let Some((p, case)) = model::fuzz_params(data) {
        control::check_designs(&p, &case);
    }
}

/// Runs target `name` on `data`.
///
/// # Panics
/// On a broken invariant, and for an unknown target name.
pub fn run(name: &str, data: &[u8]) {
    match name {
        "params" => params(data),
        "care" => control::fuzz_care(data),
        "allocator" => control::fuzz_allocator(data),
        "controllers" => control::fuzz_controllers(data),
        "mcap_read" => log::fuzz_mcap_read(data),
        _ => panic!("unknown fuzz target {name}"),
    }
}
