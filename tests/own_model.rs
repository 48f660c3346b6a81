//! A model in a user's own crate: `examples/own_model/` is a package outside this workspace with
//! `oc` as its only oc dependency. It is built and run here with the cargo that runs the tests;
//! its program checks its own answers (finite-difference optimality of the full SQP, the RTI
//! loop reaching its setpoint) and exits non-zero when one fails.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repository() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn example() -> PathBuf {
    repository().join("examples/own_model")
}

#[test]
fn own_model_crate_builds_runs_and_passes_its_checks() {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // A target directory of its own (under this build's target directory): the outer
    // `cargo test` holds the lock of its own while the tests run.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("own-model");
    let out = Command::new(cargo)
        .args(["run", "--locked", "--offline", "--manifest-path"])
        .arg(example().join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .env_remove("CARGO_TARGET_DIR")
        .current_dir(repository())
        .output()
        .expect("cargo starts");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "examples/own_model failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    assert!(
        stdout.contains("own_model: all checks passed"),
        "the program ran to its end:\n{stdout}"
    );
}

/// `(name, version)` of every package of a Cargo.lock.
fn locked_packages(lock: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut name = None;
    for line in lock.lines() {
        if let Some(v) = line.strip_prefix("name = ") {
            name = Some(v.trim_matches('"').to_string());
        } else if let Some(v) = line.strip_prefix("version = ") {
            if let Some(n) = name.take() {
                out.push((n, v.trim_matches('"').to_string()));
            }
        }
    }
    out
}

/// The example builds offline because every crate it locks is one the workspace locks too (and so
/// has downloaded): a dependency update of the workspace must be made in the example's lock too
/// (`cp Cargo.lock examples/own_model/ && cargo update -w --offline --manifest-path
/// examples/own_model/Cargo.toml`).
#[test]
fn own_model_lock_is_a_part_of_the_workspace_lock() {
    let read =
        |p: PathBuf| std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let workspace = locked_packages(&read(repository().join("Cargo.lock")));
    let example = locked_packages(&read(example().join("Cargo.lock")));
    assert!(
        example.iter().any(|(n, _)| n == "nalgebra") && example.iter().any(|(n, _)| n == "oc"),
        "the example locks oc and its dependencies: {example:?}"
    );
    // A crate that asks `oc` for nothing more compiles neither the generic QP back end nor serde.
    for unasked in ["clarabel", "serde"] {
        assert!(
            !example.iter().any(|(n, _)| n == unasked),
            "examples/own_model/Cargo.lock locks {unasked}, which oc's default features leave out"
        );
    }
    // The example itself is no package of the workspace.
    let missing: Vec<_> = example
        .iter()
        .filter(|p| p.0 != "own_model" && !workspace.contains(p))
        .collect();
    assert!(
        missing.is_empty(),
        "examples/own_model/Cargo.lock has packages the workspace does not lock: {missing:?}"
    );
}

/// The model of the README's "Writing a model" (compiled there as a doc-test of `oc`) is the one
/// of the example, character for character.
#[test]
fn readme_model_is_the_example_model() {
    let module = |text: &str, what: &str| {
        let start = 1 + text
            .find("\n#[oc::model]\n")
            .unwrap_or_else(|| panic!("{what} has a line `#[oc::model]`"));
        let len = text[start..]
            .find("\n}\n")
            .unwrap_or_else(|| panic!("{what}: the module ends with a `}}` line"));
        text[start..start + len + 2].to_string()
    };
    let readme = std::fs::read_to_string(repository().join("README.md")).unwrap();
    let section = &readme[readme
        .find("## Writing a model")
        .expect("README has the section")..];
    let main = std::fs::read_to_string(example().join("src/main.rs")).unwrap();
    assert_eq!(
        module(section, "the README's \"Writing a model\""),
        module(&main, "examples/own_model/src/main.rs")
    );
}

/// The normal dependencies of `oc` with the given features, one package name per line.
fn oc_dependencies(features: &[&str]) -> Vec<String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["tree", "--locked", "--offline", "-p", "oc", "-e", "normal"])
        .args(["--prefix", "none", "--format", "{p}", "--manifest-path"])
        .arg(repository().join("Cargo.toml"))
        .args(features.iter().flat_map(|f| ["--features", f]))
        .current_dir(repository())
        .output()
        .expect("cargo starts");
    assert!(
        out.status.success(),
        "cargo tree failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

/// A crate that depends on `oc` without its feature `capi` compiles none of the C ABI: `oc-capi`
/// is no dependency of it then, and is one with the feature.
#[test]
fn oc_depends_on_the_c_abi_only_with_its_feature_capi() {
    let plain = oc_dependencies(&[]);
    assert!(plain.iter().any(|p| p == "oc-runtime"), "{plain:?}");
    assert!(!plain.iter().any(|p| p.starts_with("oc-capi")), "{plain:?}");
    let with = oc_dependencies(&["capi"]);
    assert!(with.iter().any(|p| p == "oc-capi"), "{with:?}");
}
