//! The files of `tests/data/` (reference solutions and example problems).

/// The JSON file `tests/data/NAME` of the repository.
pub fn data_file(name: &str) -> serde_json::Value {
    let path = format!("{}/../tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("tests/data/{name} of the repository: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("tests/data/{name}: {e}"))
}

/// A JSON array of arrays of `D` numbers (a trajectory `U` or `X`).
pub fn trajectory<const D: usize>(v: &serde_json::Value) -> Vec<nalgebra::SVector<f64, D>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| nalgebra::SVector::from_column_slice(&floats(r)))
        .collect()
}

/// A JSON array of numbers.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}
