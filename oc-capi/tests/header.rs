//! The checked-in headers (`include/oc_<model>.h`) are what the models generate today, declare
//! exactly the functions the library exports, and compile as C and C++ together.
//! `OC_UPDATE_HEADERS=1 cargo test -p oc-capi --test header` rewrites them.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::{compile, include_dir};

/// Every model's name and C header, from `c_api!` expanded as the library expands it.
fn headers() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    macro_rules! push {
        ($name:ident, $model:path) => {{
            oc_runtime::c_api!($name, $model);
            out.push((stringify!($name), $name::header()));
        }};
    }
    generated::call_for_each_model!(push);
    out
}

#[test]
fn the_checked_in_headers_are_fresh() {
    let update = std::env::var_os("OC_UPDATE_HEADERS").is_some();
    let mut stale = Vec::new();
    for (name, text) in headers() {
        let path = include_dir().join(format!("oc_{name}.h"));
        if update {
            std::fs::write(&path, &text).expect("the header is writable");
            continue;
        }
        match std::fs::read_to_string(&path) {
            Ok(old) if old == text => {}
            _ => stale.push(path.display().to_string()),
        }
    }
    assert!(
        stale.is_empty(),
        "these headers differ from a fresh generation (or are missing): {stale:?}; read the \
         change, then `OC_UPDATE_HEADERS=1 cargo test -p oc-capi --test header`"
    );
    // No header of a model that is gone.
    let names: BTreeSet<String> = headers()
        .into_iter()
        .map(|(n, _)| format!("oc_{n}.h"))
        .collect();
    for entry in std::fs::read_dir(include_dir()).expect("include/ is readable") {
        let file = entry
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .to_string();
        assert!(names.contains(&file), "include/{file} belongs to no model");
    }
}

/// The function names `text` declares for `prefix` (`int32_t oc_m_solve(` → `solve`).
fn declared(text: &str, prefix: &str) -> BTreeSet<String> {
    text.match_indices(prefix)
        .filter_map(|(i, _)| {
            let rest = &text[i + prefix.len()..];
            let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))?;
            rest[end..]
                .starts_with('(')
                .then(|| rest[..end].to_string())
        })
        .collect()
}

#[test]
fn every_header_declares_exactly_the_exported_functions() {
    // The functions `c_api!` exports, from its source: `concat!("oc_", stringify!($name), "_f")`.
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../oc-runtime/src/capi/mod.rs"),
    )
    .expect("the macro's source is readable");
    let exported: BTreeSet<String> = src
        .split("stringify!($name), \"_")
        .skip(1)
        .map(|rest| rest.split('"').next().expect("a name").to_string())
        .collect();
    assert!(exported.len() > 20, "{exported:?}");
    for (name, text) in headers() {
        let prefix = format!("oc_{name}_");
        assert_eq!(declared(&text, &prefix), exported, "header of {name}");
    }
}

#[test]
fn every_header_compiles_as_c_and_cpp_together() {
    let dir = common::scratch("headers");
    let includes: String = headers()
        .iter()
        .map(|(n, _)| format!("#include \"oc_{n}.h\"\n"))
        .collect();
    let body = "int main(void) { return oc_status_is_usable(OC_STATUS_CONVERGED) ? 0 : 1; }\n";
    let c = dir.join("all.c");
    std::fs::write(&c, format!("{includes}{body}")).expect("writable");
    let cpp = dir.join("all.cpp");
    std::fs::write(&cpp, format!("{includes}{body}")).expect("writable");
    compile(
        "cc",
        &["-std=c99", "-pedantic"],
        &c,
        &dir.join("all_c"),
        None,
    );
    compile(
        "c++",
        &["-std=c++17", "-pedantic"],
        &cpp,
        &dir.join("all_cpp"),
        None,
    );
}
