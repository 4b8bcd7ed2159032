//! The committed C header and the generated `f32` entry points are up to
//! date: cbindgen (as a library, so no tool needs installing) regenerates
//! `include/quad.h` from the crate, and `src/api_f32.rs` and `src/eskf_f32.rs` are regenerated
//! from their `_f64` files; each test fails when the committed file differs.
//! `QUAD_FFI_BLESS=1` rewrites the files instead.

use std::path::{Path, PathBuf};

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bless() -> bool {
    std::env::var_os("QUAD_FFI_BLESS").is_some_and(|v| v == "1")
}

/// Compares `path` with `want`, or writes it when blessing.
fn check(path: &Path, want: &str) {
    let have = std::fs::read_to_string(path).unwrap_or_default();
    if have == want {
        return;
    }
    if bless() {
        std::fs::write(path, want).unwrap();
        return;
    }
    let line = have
        .lines()
        .zip(want.lines())
        .position(|(a, b)| a != b)
        .unwrap_or(have.lines().count().min(want.lines().count()));
    panic!(
        "{} is stale (first difference at line {}); regenerate with \
         QUAD_FFI_BLESS=1 cargo test -p quad-ffi --test header",
        path.display(),
        line + 1
    );
}

/// The `float` file from the `double` one named `source` (`api_f64.rs`,
/// `eskf_f64.rs`): the first line says it is generated, then the scalar's
/// names are replaced.
fn f32_api(source: &str, f64_api: &str) -> String {
    let body = f64_api.split_once('\n').map_or("", |(_, b)| b);
    let mut s = format!(
        "//! GENERATED from `{source}` by `tests/header.rs`: edit that file, then \
         `QUAD_FFI_BLESS=1 cargo test -p quad-ffi --test header`.\n",
    );
    s.push_str(
        &body
            .replace("f64", "f32")
            .replace("F64", "F32")
            .replace("double", "float"),
    );
    s
}

#[test]
fn f32_entry_points_are_generated_from_f64() {
    let dir = crate_dir().join("src");
    for (source, generated) in [("api_f64.rs", "api_f32.rs"), ("eskf_f64.rs", "eskf_f32.rs")] {
        let f64_api = std::fs::read_to_string(dir.join(source)).unwrap();
        check(&dir.join(generated), &f32_api(source, &f64_api));
    }
}

#[test]
fn header_is_up_to_date() {
    let dir = crate_dir();
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen parses the crate");
    let mut out = Vec::new();
    bindings.write(&mut out);
    check(
        &dir.join("include/quad.h"),
        &String::from_utf8(out).expect("the header is UTF-8"),
    );
}
