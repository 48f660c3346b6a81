//! The real-time iteration (Diehl et al., as acados' `ocp_nlp_sqp_rti`): one SQP iteration per
//! control period, split into the preparation, which needs no measurement, and the feedback.

use std::time::Instant;

use nalgebra::SVector;

use super::settings::Hessian;
use super::solver::Solver;
use super::statistics::{SolveStats, SqpStatus};
use super::SqpError;
use crate::model::LeastSquares;
use crate::qp::QpSolver;

impl<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// RTI preparation: linearise and build the QP at the current (shifted) guess with
    /// [`super::SqpSettings::rti_hessian`], and let the QP back end prepare it (the `riccati`
    /// back end with the active-set guess factorises it on the guessed active set). Everything
    /// that does not need the new measurement. A QP the back end rejects is reported by the
    /// feedback.
    pub fn prepare(&mut self) {
        let t = Instant::now();
        let hessian = self.settings.rti_hessian;
        self.build(hessian);
        self.prepare_ok = true;
        if hessian == Hessian::Exact && self.convexify(super::regularise::DELTA_MAX).is_none() {
            self.prepare_ok = false;
        }
        // `x0` only enters in the feedback.
        self.sync_qp_settings();
        if self.prepare_ok && self.qp_solver.prepare(&self.qp, &self.qp_sol).is_err() {
            self.prepare_ok = false;
        }
        self.prepared = true;
        self.prepare_time = t.elapsed().as_secs_f64();
    }

    /// RTI feedback: embed the measured state `x0`, solve the prepared QP and take the full step.
    /// Calls [`Solver::prepare`] first if the problem changed since the last preparation.
    /// On a rejected `x0` nothing changes.
    pub fn feedback(&mut self, x0: &SVector<f64, NX>) -> Result<SolveStats, SqpError> {
        if !crate::finite::all_finite(x0.as_slice()) {
            return Err(SqpError::NonFinite {
                what: "x0",
                stage: 0,
            });
        }
        let start = Instant::now();
        let mut stats = SolveStats::new();
        if !self.prepared {
            self.prepare();
        }
        stats.time_linearise = self.prepare_time;
        self.x0 = *x0;
        self.qp.x0 = self.x0 - self.xs[0];
        let res = self.residuals();
        stats.kkt = res.raw;
        stats.kkt_scaled = res.scaled;
        stats.status = SqpStatus::RtiStep;
        let step = if self.prepare_ok {
            self.qp_solve(&mut stats, true, false)
        } else {
            Err(SqpStatus::NonFiniteIterate)
        };
        match step {
            Ok(()) => {
                self.take_step(1.0);
                stats.iterations = 1;
                stats.step = 1.0;
            }
            Err(status) => stats.status = status,
        }
        self.prepared = false;
        stats.time_total = start.elapsed().as_secs_f64() + self.prepare_time;
        self.prepare_time = 0.0;
        self.stats = stats;
        Ok(stats)
    }
}
