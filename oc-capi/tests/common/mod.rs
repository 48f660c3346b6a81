//! Building the C and C++ programs of the tests with the system compilers against the library.
//!
//! The library of every model is the package `oc-capi-lib`, a `staticlib` and `cdylib` that
//! `cargo test -p oc-capi` does not build, so the tests build it themselves: `cargo build -p
//! oc-capi-lib --profile edit` into the same target directory (the `edit` profile's folder has a
//! lock of its own, so this does not wait for the `cargo test` that runs it; it is release-grade
//! code without LTO, and CI builds the runtime in that profile anyway).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The checked-in headers.
pub fn include_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

/// The examples' sources.
pub fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// A fresh directory for one test's programs.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("oc-capi-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the scratch directory can be made");
    dir
}

/// The target directory of this build (the test runs from `<target>/<profile>/deps/`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its path");
    exe.ancestors()
        .nth(3)
        .expect("the test runs from <target>/<profile>/deps")
        .to_path_buf()
}

/// The folder with `liboc_capi.a` and `liboc_capi.so`, built (once per test program) from the
/// sources as they are now.
pub fn library_dir() -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let target = target_dir();
            let output = Command::new(cargo)
                .args(["build", "-p", "oc-capi-lib", "--profile", "edit", "--lib"])
                .arg("--manifest-path")
                .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
                .arg("--target-dir")
                .arg(&target)
                .output()
                .expect("cargo can be run");
            assert!(
                output.status.success(),
                "cargo build -p oc-capi-lib failed:\n{}",
                String::from_utf8_lossy(&output.stderr)
            );
            target.join("edit")
        })
        .clone()
}

/// How a program links the library.
#[derive(Clone, Copy)]
pub enum Link {
    /// `liboc_capi.a` and the system libraries Rust's standard library needs.
    Static,
    /// `liboc_capi.so`, found at run time by the rpath.
    Shared,
}

/// Compiles `src` into `out` with warnings as errors; links the library if `link` says so.
pub fn compile(compiler: &str, flags: &[&str], src: &Path, out: &Path, link: Option<Link>) {
    let mut cmd = Command::new(compiler);
    cmd.args(["-Wall", "-Wextra", "-Werror", "-O1"])
        .args(flags)
        .arg("-I")
        .arg(include_dir())
        .arg(src)
        .arg("-o")
        .arg(out);
    let lib = library_dir();
    match link {
        None => {}
        Some(Link::Static) => {
            cmd.arg(lib.join("liboc_capi.a"))
                .args(["-lpthread", "-ldl", "-lm"]);
        }
        Some(Link::Shared) => {
            cmd.arg(format!("-L{}", lib.display()))
                .arg(format!("-Wl,-rpath,{}", lib.display()))
                .args(["-loc_capi", "-lm"]);
        }
    }
    let output = cmd
        .output()
        .unwrap_or_else(|e| panic!("{compiler} cannot be run: {e}"));
    assert!(
        output.status.success(),
        "{compiler} failed on {}:\n{}",
        src.display(),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Runs a program; its standard output.
pub fn run(program: &Path, args: &[&str]) -> String {
    let output = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{} cannot be run: {e}", program.display()));
    assert!(
        output.status.success(),
        "{} failed ({}):\n{}\n{}",
        program.display(),
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8 output")
}
