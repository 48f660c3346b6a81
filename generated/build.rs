//! Registers every model of `models/`: adding a model to this repository is adding its file.
//!
//! Writes `$OUT_DIR/models.rs`, which `src/lib.rs` includes: one `include!` per `models/*.rs`
//! (sorted by name), the list `MODEL_NAMES`, and the macros `with_model!`, `for_each_model!` and
//! `call_for_each_model!` through which the CLI, the tests and the C library (`oc-capi-lib`)
//! reach every model without naming it.
//! A model file must hold `pub mod <file stem>` (the module name is the model's name in problem
//! files and on the command line); the build fails with a message that says so otherwise.

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = Path::new(&manifest).join("../models");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("the models folder {} cannot be read: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .collect();
    files.sort();
    let mut names = Vec::new();
    for path in &files {
        println!("cargo:rerun-if-changed={}", path.display());
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_else(|| panic!("{}: the file name is not UTF-8", path.display()));
        let src = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("{} cannot be read: {e}", path.display()));
        let declared = src
            .lines()
            .any(|l| l.trim_start().starts_with(&format!("pub mod {stem} ")));
        assert!(
            declared,
            "models/{stem}.rs must declare its model as `pub mod {stem} {{ … }}` (the module \
             name is the model's name in problem files and on the command line)"
        );
        names.push(stem.to_string());
    }
    assert!(!names.is_empty(), "{} holds no model", dir.display());

    let mut out = String::new();
    for path in &files {
        let canonical = path.canonicalize().expect("a listed file exists");
        writeln!(out, "include!({:?});", canonical.display().to_string()).unwrap();
    }
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    let n = names.len();
    writeln!(
        out,
        "\n/// The name of every model expanded here (its module in this crate and the `model` of a \
         problem file), sorted.\npub const MODEL_NAMES: [&str; {n}] = [{}];",
        quoted.join(", ")
    )
    .unwrap();
    let arms: String = names
        .iter()
        .map(|m| format!("            \"{m}\" => {{ use $crate::{m} as $m; $body }}\n"))
        .collect();
    let calls: String = names
        .iter()
        .map(|m| format!("        $($mac)::+!({m}, $crate::{m});\n"))
        .collect();
    let blocks: String = names
        .iter()
        .map(|m| format!("        {{ use $crate::{m} as $m; $body }}\n"))
        .collect();
    writeln!(
        out,
        r#"
/// Runs an expression with the module of the model named by a string: `with_model!(name, m =>
/// body, other => fallback)` evaluates `body` with `m` standing for `generated::<name>` (so
/// `m::Model`, `{{ m::NX }}`, `m::Solver`), or `fallback` with the name bound to `other` when no
/// model has that name. One arm per file of `models/` (written by the build script).
#[macro_export]
macro_rules! with_model {{
    ($name:expr, $m:ident => $body:expr, $other:ident => $fallback:expr) => {{
        match $name {{
{arms}            $other => $fallback,
        }}
    }};
}}

/// Runs a block once per model of `models/`, with `m` standing for the model's module:
/// `for_each_model!(m => {{ check::<m::Model, {{ m::NX }}, …>() }})`.
#[macro_export]
macro_rules! for_each_model {{
    ($m:ident => $body:block) => {{
{blocks}    }};
}}

/// Invokes a macro once per model of `models/` with the model's name and module:
/// `call_for_each_model!(oc_capi::c_api)` expands to `oc_capi::c_api!(bluerov2,
/// ::generated::bluerov2); …` (items or statements, as the macro makes them).
#[macro_export]
macro_rules! call_for_each_model {{
    ($($mac:ident)::+) => {{
{calls}    }};
}}"#
    )
    .unwrap();
    let dest = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("models.rs");
    std::fs::write(&dest, out)
        .unwrap_or_else(|e| panic!("{} cannot be written: {e}", dest.display()));
}
