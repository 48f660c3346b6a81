//! Snapshot tests of the expansion of every model in `models/`: a change to the generated code
//! shows up as a reviewed diff (`cargo insta review`), and a new model gets its snapshot.

use quote::ToTokens;
use syn::{Item, Meta};

/// Expands the `#[oc::model]` module of a model file and pretty-prints the result.
fn expand_file(src: &str) -> String {
    let file: syn::File = syn::parse_str(src).expect("model file parses");
    let is_model =
        |a: &syn::Attribute| a.path().segments.last().is_some_and(|s| s.ident == "model");
    let mut module = file
        .items
        .into_iter()
        .find_map(|item| match item {
            Item::Mod(m) if m.attrs.iter().any(is_model) => Some(m),
            _ => None,
        })
        .expect("model file holds a module with #[oc::model]");
    let at = module.attrs.iter().position(is_model).unwrap();
    let attr = module.attrs.remove(at);
    let args = match attr.meta {
        Meta::List(list) => list.tokens,
        _ => proc_macro2::TokenStream::new(),
    };
    let out = crate::expand(args, module.to_token_stream());
    let file: syn::File = syn::parse2(out).expect("expansion parses as a file");
    prettyplease::unparse(&file)
}

/// The `.rs` files of `dir` (relative to this crate) whose name starts with `prefix`, sorted.
fn rust_files(dir: &str, prefix: &str) -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{} exists: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "rs"))
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    files.sort();
    files
}

/// Expands every file and compares it with its snapshot.
fn pin_expansions(files: Vec<std::path::PathBuf>) {
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let src = std::fs::read_to_string(&path).unwrap();
        let expanded = expand_file(&src);
        assert!(
            !expanded.contains("compile_error"),
            "{name} expands with errors:\n{expanded}"
        );
        insta::assert_snapshot!(name, expanded);
    }
}

#[test]
fn every_model_expansion_is_pinned() {
    let files = rust_files("../models", "");
    assert!(
        files.len() >= 2,
        "models/ holds at least the BlueROV2 and a second model"
    );
    pin_expansions(files);
}

/// The models of `generated/tests/dsl_*.rs` (the DSL's conveniences, compiled there under
/// `#![deny(warnings)]`): their expansions show what the macro adds.
#[test]
fn every_dsl_test_model_expansion_is_pinned() {
    let files = rust_files("../generated/tests", "dsl_");
    assert!(!files.is_empty(), "generated/tests/dsl_*.rs exist");
    pin_expansions(files);
}

/// Errors of `check` are reported at once and each at its token.
#[test]
fn errors_are_collected_not_first_only() {
    let src = r#"
        mod bad {
            #[states] pub struct State<S> { pub a: S }
            #[controls] pub struct Control<S> { #[bounds(1.0, -1.0)] pub a: S }
            #[params] pub struct Params<S> { #[default(x)] pub k: S }
        }
    "#;
    let module: syn::ItemMod = syn::parse_str(src).unwrap();
    let out = crate::expand(proc_macro2::TokenStream::new(), module.to_token_stream()).to_string();
    let count = out.matches("compile_error").count();
    assert_eq!(
        count, 4,
        "bounds, default, duplicate name, missing dynamics: {out}"
    );
    assert!(out.contains("greater than its upper bound"));
    assert!(out.contains("expected a number"));
    assert!(out.contains("duplicated name `a`"));
    assert!(out.contains("no `dynamics` function"));
}

/// `crate = "…"` replaces `::oc` in every path of the expansion (the runtime's traits and
/// functions, `Scalar`, `nalgebra`), and the default is `::oc`. Compared as token strings
/// (`:: oc ::`), since the pretty-printer breaks lines by length.
#[test]
fn crate_argument_names_the_runtime() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../generated/tests/dsl_numbers_left.rs");
    let src = std::fs::read_to_string(path).unwrap();
    let file: syn::File = syn::parse_str(&src).unwrap();
    let Some(Item::Mod(mut module)) = file.items.into_iter().find(|i| matches!(i, Item::Mod(_)))
    else {
        panic!("the file holds a module")
    };
    module.attrs.retain(|a| a.path().segments.len() == 1); // without `#[oc::model]`
    let expand =
        |args: &str| crate::expand(args.parse().unwrap(), module.to_token_stream()).to_string();
    let default = expand("");
    let renamed = expand("crate = \"::wrap::oc\"");
    assert!(!renamed.contains("compile_error"), "{renamed}");
    // The model's own `use oc::Scalar;` is the user's code and stays; every generated path moves.
    let runtime_paths = default.matches(":: oc ::").count();
    assert!(runtime_paths > 10, "{default}");
    assert_eq!(renamed.matches(":: wrap :: oc ::").count(), runtime_paths);
    assert_eq!(
        renamed.matches(":: oc ::").count(),
        runtime_paths,
        "only below `wrap`"
    );
    // Nothing else changes.
    assert_eq!(renamed.replace(":: wrap :: oc ::", ":: oc ::"), default);
}

/// A value of `crate` that is not a plain path is an error that says what to write.
#[test]
fn crate_argument_must_be_a_path() {
    let module: syn::ItemMod = syn::parse_str("mod m {}").unwrap();
    let must = "`crate` must be the path of the oc crate";
    for (bad, says) in [
        ("crate = \"1 + 2\"", must),
        ("crate = \"::oc<f64>\"", "it takes no generic arguments"),
        ("crate = \"\"", must),
        ("crate = ::oc", "expected string literal"),
        (
            "crate = \"::a\", crate = \"::b\"",
            "duplicate model argument `crate`",
        ),
    ] {
        let args: proc_macro2::TokenStream = bad.parse().unwrap();
        let out = crate::expand(args, module.to_token_stream()).to_string();
        assert!(out.contains(says), "{bad}: {out}");
    }
}

/// The constraint declarations' mistakes, each reported at its token with what to write.
#[test]
fn bad_constraint_declarations_say_what_to_write() {
    let base = |extra: &str| {
        format!(
            r#"
            mod m {{
                #[states] pub struct State<S> {{ pub a: S }}
                #[controls] pub struct Control<S> {{ pub f: S }}
                #[params] pub struct Params<S> {{ #[default(1.0)] pub k: S }}
                pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {{
                    State {{ a: u.f * p.k + x.a }}
                }}
                {extra}
            }}
        "#
        )
    };
    let path_fn = "pub fn path_constraints<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> H<S> { H { h: x.a } }";
    for (extra, says) in [
        (
            format!("#[path_constraints] pub struct H<S> {{ pub h: S }} {path_fn}"),
            "constraint `h` has no bound",
        ),
        (
            format!("#[path_constraints] pub struct H<S> {{ #[bounds(0.0, 1.0)] #[lower(0.0)] pub h: S }} {path_fn}"),
            "has `#[bounds]` already",
        ),
        (
            format!("#[path_constraints] pub struct H<S> {{ #[lower(2.0)] #[upper(1.0)] pub h: S }} {path_fn}"),
            "lower bound 2 of constraint `h` is greater than its upper bound 1",
        ),
        (
            format!("#[path_constraints] pub struct H<S> {{ #[lower(0.0)] #[soft(l1 = -1.0, l2 = 0.0)] pub h: S }} {path_fn}"),
            "must be finite and not negative",
        ),
        (
            format!("#[path_constraints] pub struct H<S> {{ #[lower(0.0)] #[soft(l1 = 1.0)] pub h: S }} {path_fn}"),
            "both slack weights are needed",
        ),
        (
            format!("#[path_constraints] pub struct H<S> {{ #[lower(0.0)] #[soft(l3 = 1.0, l2 = 1.0)] pub h: S }} {path_fn}"),
            "unknown slack weight",
        ),
        (
            "#[path_constraints] pub struct H<S> { #[lower(0.0)] pub h: S }".to_string(),
            "`#[path_constraints]` struct `H` but no `path_constraints` function",
        ),
        (
            path_fn.to_string(),
            "`path_constraints` but no `#[path_constraints]` struct",
        ),
        (
            "#[terminal_constraints] pub struct T<S> { #[upper(1.0)] pub t: S }
             pub fn terminal_constraints<S: Scalar>(x: &State<S>, u: &Control<S>) -> T<S> { T { t: x.a } }"
                .to_string(),
            "wrong argument type in `terminal_constraints`: expected `&Params<S>`",
        ),
        (
            "#[terminal_constraints] pub struct T<S> { #[upper(1.0)] pub t: S }
             pub fn terminal_constraints<S: Scalar>(x: &State<S>, p: &Params<S>) -> State<S> { x.clone() }"
                .to_string(),
            "wrong return type of `terminal_constraints`: expected T<S>",
        ),
    ] {
        let module: syn::ItemMod = syn::parse_str(&base(&extra)).unwrap();
        let out = crate::expand(proc_macro2::TokenStream::new(), module.to_token_stream()).to_string();
        assert!(out.contains("compile_error"), "{extra}: no error");
        assert!(out.contains(says), "{extra}: {out}");
    }
    // A row attribute elsewhere is placed wrong.
    let module: syn::ItemMod = syn::parse_str(&base("").replace(
        "pub struct State<S> { pub a: S }",
        "pub struct State<S> { #[lower(0.0)] pub a: S }",
    ))
    .unwrap();
    let out = crate::expand(proc_macro2::TokenStream::new(), module.to_token_stream()).to_string();
    assert!(
        out.contains("belongs on a row of a `#[path_constraints]`"),
        "{out}"
    );
}
