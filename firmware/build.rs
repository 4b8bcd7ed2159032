//! Writes `memory.x` (from `memory.in.x`) where the linker (cortex-m-rt's
//! `link.x`) finds it, and rebuilds when it changes. (The source is not
//! named `memory.x`: the linker would find that one first, in the
//! package directory it runs in.)

use std::env;
use std::fs;
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let memory = fs::read_to_string("memory.in.x").expect("memory.in.x is readable");
    fs::write(out.join("memory.x"), memory).expect("OUT_DIR is writable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.in.x");
    println!("cargo:rerun-if-changed=build.rs");
}
