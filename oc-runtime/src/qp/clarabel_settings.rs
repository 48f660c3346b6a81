//! The clarabel back end's settings.

use crate::kkt::KktTolerances;

/// Options of the clarabel back end (`ClarabelQpSolver`, with the feature `clarabel`). Always
/// compiled, so that a configuration has the same fields with or without the back end.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ClarabelQpSettings {
    /// Tolerances: clarabel's primal and dual feasibility tests take the smallest of
    /// stationarity, dynamics and bounds, its absolute and relative gap tests complementarity.
    pub tol: KktTolerances,
    /// Maximum number of clarabel iterations.
    pub max_iter: usize,
    /// Print clarabel's log.
    pub verbose: bool,
}

impl Default for ClarabelQpSettings {
    fn default() -> Self {
        Self {
            tol: KktTolerances::uniform(1e-8),
            max_iter: 100,
            verbose: false,
        }
    }
}
