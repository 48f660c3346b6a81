//! Every file of `models/` is expanded in this crate (listed in `MODEL_FILES` and included).

#[test]
fn every_model_file_is_expanded() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".rs"))
        .collect();
    files.sort();
    let mut listed: Vec<String> = generated::MODEL_FILES
        .iter()
        .map(|s| s.to_string())
        .collect();
    listed.sort();
    assert_eq!(files, listed, "add new models to generated/src/lib.rs");
    let lib = include_str!("../src/lib.rs");
    for f in &files {
        assert!(
            lib.contains(&format!("include!(\"../../models/{f}\")")),
            "{f} is not included"
        );
    }
}
