//! The files of `tests/data/` (reference solutions and example problems) and the comparisons the
//! solver tests make with them. Include with `#[path = "common/data.rs"] mod data;`.

#![allow(dead_code)] // each test file uses a part

use nalgebra::SVector;

/// The JSON file `tests/data/NAME` of the repository.
pub fn data_file(name: &str) -> serde_json::Value {
    let path = format!("{}/../tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("tests/data/{name} of the repository: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("tests/data/{name}: {e}"))
}

/// A JSON array of numbers.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Largest entry-wise difference between two trajectories.
pub fn max_diff<const D: usize>(a: &[SVector<f64, D>], b: &[SVector<f64, D>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).amax())
        .fold(0.0, f64::max)
}
