//! The invariant checks of every fuzz target, shared with `cargo test`.
//!
//! Each target is a function from arbitrary bytes to `()` that panics when
//! the contract of the code under test is broken. libFuzzer calls them from
//! `fuzz/fuzz_targets/*.rs`; the root package's `tests/fuzz_corpus.rs`
//! replays every file of `fuzz/corpus/<target>/` through `run` (feature
//! `sim`), so each corpus file (and each fixed crash added to it) is a
//! regression test on stable Rust. The property tests of quad-model and
//! quad-control drive the typed checks with proptest's cases.
//!
//! | target         | one input                                             |
//! |----------------|-------------------------------------------------------|
//! | `params`       | an airframe, the model on it, a quaternion, an allocation |
//! | `care`         | one CARE problem and its options                      |
//! | `allocator`    | a preset and up to 16 wrenches                        |
//! | `controllers`  | a prebuilt controller and a sequence of updates       |
//! | `construction` | an airframe and one controller design on it           |
//! | `estimator`    | a stream of IMU samples and measurements (any stamps) |
//! | `mcap_read`    | bytes read as an MCAP log (feature `sim`)             |
//!
//! Everything here depends only on the workspace crates and `std` (no
//! libFuzzer), so that it builds on stable for the tests.

pub mod allocator;
pub mod care;
pub mod construction;
pub mod controllers;
pub mod decode;
pub mod estimator;
#[cfg(feature = "sim")]
pub mod log;
pub mod model;
pub mod quaternion;

/// The fuzz targets, by name (the file names under `fuzz/fuzz_targets/`
/// and the directories under `fuzz/corpus/`).
pub const TARGETS: [&str; 7] = [
    "params",
    "care",
    "allocator",
    "controllers",
    "construction",
    "mcap_read",
    "estimator",
];

/// The `params` target: airframe construction and the model on it
/// ([`model::check_params`]), a raw quaternion through the SO(3) state
/// ([`quaternion::check_quaternion`]), then an allocation on an airframe that
/// passed ([`allocator::check_allocation`]). The controller designs on the
/// airframe are the `construction` target's.
pub fn params(data: &[u8]) {
    if let Some((p, case)) = model::fuzz_params(data) {
        let a = quad_control::Allocator::new(&p);
        allocator::check_allocation(&p, &a, &case.wrench);
    }
}

/// Runs target `name` on `data`.
///
/// # Panics
/// On a broken invariant, and for an unknown target name.
#[cfg(feature = "sim")]
pub fn run(name: &str, data: &[u8]) {
    match name {
        "params" => params(data),
        "care" => care::fuzz_care(data),
        "allocator" => allocator::fuzz_allocator(data),
        "controllers" => controllers::fuzz_controllers(data),
        "construction" => construction::fuzz_construction(data),
        "mcap_read" => log::fuzz_mcap_read(data),
        "estimator" => estimator::fuzz_estimator(data),
        _ => panic!("unknown fuzz target {name}"),
    }
}
