//! The checked-in headers (`include/oc_common.h` and `include/oc_<model>.h`) are what the
//! header writer and the models generate today, declare exactly the functions the library
//! exports, and compile as C and C++ together, the common one also on its own.
//! `OC_UPDATE_HEADERS=1 cargo test -p oc-capi --test header` rewrites them.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::{compile, include_dir};

/// Every model's name and C header, from `c_api!` expanded as the library expands it.
fn model_headers() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    macro_rules! push {
        ($name:ident, $model:path) => {{
            oc_capi::c_api!($name, $model);
            out.push((stringify!($name), $name::header()));
        }};
    }
    generated::call_for_each_model!(push);
    // As `oc-capi-lib` adds it: the BlueROV2 with its input rates.
    push!(bluerov2_rates, generated::bluerov2::rates);
    out
}

/// Every checked-in header: its file name and its fresh text.
fn headers() -> Vec<(String, String)> {
    let mut out = vec![("oc_common.h".to_string(), oc_capi::common_header())];
    out.extend(
        model_headers()
            .into_iter()
            .map(|(n, text)| (format!("oc_{n}.h"), text)),
    );
    out
}

#[test]
fn the_checked_in_headers_are_fresh() {
    let update = std::env::var_os("OC_UPDATE_HEADERS").is_some();
    let mut stale = Vec::new();
    for (file, text) in headers() {
        let path = include_dir().join(&file);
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
    let names: BTreeSet<String> = headers().into_iter().map(|(file, _)| file).collect();
    for entry in std::fs::read_dir(include_dir()).expect("include/ is readable") {
        let file = entry
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .to_string();
        assert!(names.contains(&file), "include/{file} belongs to no model");
    }
}

#[test]
fn each_model_header_includes_the_common_one_and_repeats_none_of_it() {
    let common = oc_capi::common_header();
    for (name, text) in model_headers() {
        assert!(
            text.contains("\n#include \"oc_common.h\"\n"),
            "oc_{name}.h includes oc_common.h"
        );
        for shared in [
            "#define OC_OK ",
            "#define OC_STATUS_CONVERGED ",
            "#define OC_HESSIAN_EXACT ",
            "typedef struct oc_kkt",
            "} oc_stats;",
            "oc_status_is_usable(int32_t status)",
        ] {
            assert!(common.contains(shared), "oc_common.h has {shared}");
            assert!(!text.contains(shared), "oc_{name}.h repeats {shared}");
        }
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
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"))
        .expect("the macro's source is readable");
    let exported: BTreeSet<String> = src
        .split("stringify!($name), \"_")
        .skip(1)
        .map(|rest| rest.split('"').next().expect("a name").to_string())
        .collect();
    assert!(exported.len() > 20, "{exported:?}");
    for (name, text) in model_headers() {
        let prefix = format!("oc_{name}_");
        assert_eq!(declared(&text, &prefix), exported, "header of {name}");
    }
}

#[test]
fn every_header_compiles_as_c_and_cpp_together() {
    let dir = common::scratch("headers");
    let body = "int main(void) { return oc_status_is_usable(OC_STATUS_CONVERGED) ? 0 : 1; }\n";
    // Every model's header (each includes the common one), and the common one alone.
    let all: String = model_headers()
        .iter()
        .map(|(n, _)| format!("#include \"oc_{n}.h\"\n"))
        .collect();
    let alone = "#include \"oc_common.h\"\n".to_string();
    for (what, includes) in [("all", all), ("common", alone)] {
        let c = dir.join(format!("{what}.c"));
        std::fs::write(&c, format!("{includes}{body}")).expect("writable");
        let cpp = dir.join(format!("{what}.cpp"));
        std::fs::write(&cpp, format!("{includes}{body}")).expect("writable");
        compile(
            "cc",
            &["-std=c99", "-pedantic"],
            &c,
            &dir.join(format!("{what}_c")),
            None,
        );
        compile(
            "c++",
            &["-std=c++17", "-pedantic"],
            &cpp,
            &dir.join(format!("{what}_cpp")),
            None,
        );
    }
}

/// Every field of the shared structs, in declaration order, as (struct, field, offset) in Rust.
fn rust_layout() -> Vec<(&'static str, &'static str, usize)> {
    use oc_capi::{OcConfig, OcKkt, OcSettings, OcStats};
    use std::mem::{offset_of, size_of};
    macro_rules! fields {
        ($c:literal, $t:ty, [$($f:ident),*]) => {
            vec![$(($c, stringify!($f), offset_of!($t, $f)),)* ($c, "sizeof", size_of::<$t>())]
        };
    }
    let mut v = fields!("oc_kkt", OcKkt, [stat, eq, ineq, comp]);
    v.extend(fields!(
        "oc_settings",
        OcSettings,
        [
            max_iter,
            hessian,
            rti_hessian,
            line_search,
            qp_warm_start,
            qp_active_set_guess,
            tol,
            acceptable_tol,
            armijo,
            min_step,
            max_time
        ]
    ));
    v.extend(fields!(
        "oc_config",
        OcConfig,
        [horizon, substeps, qp, qp_max_iter, dt, qp_tol, sqp]
    ));
    v.extend(fields!(
        "oc_stats",
        OcStats,
        [
            status,
            qp_status,
            iterations,
            qp_iterations,
            qp_active_set_hits,
            soc_steps,
            gauss_newton_steps,
            step_backs,
            restorations,
            kkt,
            kkt_scaled,
            cost,
            step,
            regularisation,
            time_linearise,
            time_qp,
            time_total
        ]
    ));
    v
}

#[test]
fn the_headers_structs_have_the_rust_layout() {
    let layout = rust_layout();
    let mut c = String::from(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"oc_common.h\"\nint main(void) {\n",
    );
    for (s, f, _) in &layout {
        if *f == "sizeof" {
            c.push_str(&format!("    printf(\"%zu\\n\", sizeof({s}));\n"));
        } else {
            c.push_str(&format!("    printf(\"%zu\\n\", offsetof({s}, {f}));\n"));
        }
    }
    c.push_str("    return 0;\n}\n");
    let dir = common::scratch("layout");
    let src = dir.join("layout.c");
    std::fs::write(&src, c).expect("writable");
    let exe = dir.join("layout");
    compile("cc", &["-std=c99"], &src, &exe, None);
    let out = common::run(&exe, &[]);
    let got: Vec<usize> = out.lines().map(|l| l.parse().expect("a number")).collect();
    assert_eq!(got.len(), layout.len());
    for ((s, f, want), got) in layout.iter().zip(got) {
        assert_eq!(got, *want, "{s}.{f}: C says {got}, Rust {want}");
    }
}
