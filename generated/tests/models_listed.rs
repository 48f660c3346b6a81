//! Every file of `models/` is expanded in this crate (by `build.rs`), under its file's name.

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
    let names: Vec<String> = files.iter().map(|f| f.replace(".rs", "")).collect();
    assert_eq!(names, generated::MODEL_NAMES);
}

/// `with_model!` reaches every listed model by its name, and only those.
#[test]
fn with_model_dispatches_by_name() {
    use oc::model::Dynamics;
    for name in generated::MODEL_NAMES {
        let names = generated::with_model!(name, m => m::Model::STATE_NAMES.len(), other => panic!("{other} not dispatched"));
        assert!(names > 0, "{name}");
    }
    let unknown = generated::with_model!("submarine", m => Some(m::NX), _other => None);
    assert_eq!(unknown, None);
    let mut count = 0;
    generated::for_each_model!(m => {
        let _ = m::NX;
        count += 1;
    });
    assert_eq!(count, generated::MODEL_NAMES.len());
}
