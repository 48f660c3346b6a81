//! Building the C and C++ programs of the tests with the system compilers against the library
//! cargo built for these tests (`liboc_capi.a` / `liboc_capi.so` beside the test's `deps/`).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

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

/// The folder with the libraries of this build (`target/<profile>/`).
pub fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its path");
    // target/<profile>/deps/<test> → target/<profile>
    exe.parent()
        .and_then(Path::parent)
        .expect("the test runs from target/<profile>/deps")
        .to_path_buf()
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
