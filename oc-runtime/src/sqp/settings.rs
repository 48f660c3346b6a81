//! Construction-time configuration and per-solve options.

use crate::qp::QpBackend;

/// Options of the SQP iteration; may be changed between calls through [`super::Solver::settings_mut`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// Maximum SQP iterations of [`super::Solver::solve`].
    pub max_iter: usize,
    /// Tolerance on the stationarity residual (∞-norm of ∇L).
    pub tol_stat: f64,
    /// Tolerance on the dynamics residual (∞-norm of `F(x_k, u_k) − x_{k+1}`).
    pub tol_eq: f64,
    /// Tolerance on bound violations.
    pub tol_ineq: f64,
    /// Tolerance on complementarity (∞-norm of λ·slack).
    pub tol_comp: f64,
    /// Backtracking line search on the ℓ1 merit function in `solve` (RTI always takes full steps).
    pub line_search: bool,
    /// Armijo sufficient-decrease constant.
    pub armijo: f64,
    /// Smallest step length tried before the step is accepted anyway (and reported).
    pub min_step: f64,
    /// Warm start the QP from its previous solution (multipliers and primal guess, pushed into
    /// the interior). On by default: in the closed loop of `oc bench` it takes fewer
    /// interior-point iterations than a cold start (`oc bench --qp-cold-start`), with the same
    /// tracking; every test passes either way.
    pub qp_warm_start: bool,
    /// With the warm start, first try the QP's previous active set (`riccati` back end,
    /// [`crate::qp::RiccatiSettings::active_set_guess`]): when it still holds, one Riccati
    /// solve replaces the interior-point iterations; the result is checked against the QP's
    /// KKT conditions either way. On by default.
    pub qp_active_set_guess: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        SqpSettings {
            max_iter: 50,
            tol_stat: 1e-6,
            tol_eq: 1e-8,
            tol_ineq: 1e-8,
            tol_comp: 1e-6,
            line_search: true,
            armijo: 1e-4,
            min_step: 1e-3,
            qp_warm_start: true,
            qp_active_set_guess: true,
        }
    }
}

impl SqpSettings {
    /// All four KKT tolerances set to `tol` (the `oc solve --tol` option).
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol_stat = tol;
        self.tol_eq = tol;
        self.tol_ineq = tol;
        self.tol_comp = tol;
        self
    }
}

/// What a [`super::Solver`] is built from: everything that fixes its memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Horizon N (number of shooting intervals).
    pub horizon: usize,
    /// Shooting interval (s).
    pub dt: f64,
    /// RK4 substeps per interval; `None` takes the model's `#[oc::model(substeps = …)]`.
    pub substeps: Option<usize>,
    /// QP back end.
    pub qp: QpBackend,
    /// QP tolerance.
    pub qp_tol: f64,
    /// QP iteration limit.
    pub qp_max_iter: usize,
    /// SQP options.
    pub sqp: SqpSettings,
}

impl SolverConfig {
    /// A configuration with horizon `n` and interval `dt`, defaults elsewhere.
    pub fn new(horizon: usize, dt: f64) -> Self {
        SolverConfig {
            horizon,
            dt,
            substeps: None,
            qp: QpBackend::Riccati,
            qp_tol: 1e-9,
            qp_max_iter: 100,
            sqp: SqpSettings::default(),
        }
    }

    /// Selects the QP back end.
    pub fn with_qp(mut self, qp: QpBackend) -> Self {
        self.qp = qp;
        self
    }
}
