//! Bad models are compile errors that point at the offending token (trybuild; the expected
//! messages are the `.stderr` files next to each case in `tests/ui/`).

#[test]
fn bad_models_are_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}

// The cases use `extern crate oc_macros as oc;`: a model with errors expands to the errors alone,
// so the runtime is not needed to test them (and trybuild stays fast).
