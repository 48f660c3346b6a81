//! The real-time iteration (Diehl et al., as acados' `ocp_nlp_sqp_rti`): one SQP iteration per
//! control period, split into the preparation, which needs no measurement, and the feedback.

use std::time::Instant;

use nalgebra::SVector;

use super::core::Core;
use super::regularise::{InertiaCorrection, Pins};
use super::settings::{Convexification, Hessian, RtiSettings};
use super::statistics::{SolveStats, SqpStatus};
use super::SqpError;
use crate::model::LeastSquares;
use crate::qp::QpSolver;

/// Where the preparation stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Preparation {
    /// None, or the problem changed since: the feedback prepares first.
    Stale,
    /// The QP is built at the current iterate and its back end prepared.
    Ready,
    /// The preparation failed for this reason; the feedback reports it and takes no step.
    Failed(SqpStatus),
}

/// The RTI's settings and state.
#[derive(Debug, Clone)]
pub(crate) struct Rti<const NX: usize, const NU: usize> {
    pub settings: RtiSettings,
    inertia: InertiaCorrection<NX, NU>,
    preparation: Preparation,
    prepare_time: f64,
}

impl<const NX: usize, const NU: usize> Rti<NX, NU> {
    /// Memory for horizon `n`.
    pub fn new(n: usize, settings: RtiSettings) -> Self {
        Self {
            settings,
            inertia: InertiaCorrection::new(n),
            preparation: Preparation::Stale,
            prepare_time: 0.0,
        }
    }

    /// The problem or the iterate changed: the next feedback prepares again.
    pub fn invalidate(&mut self) {
        self.preparation = Preparation::Stale;
    }

    /// Forgets what the last problem taught (its last convexifying shift).
    pub fn reset(&mut self) {
        self.inertia.reset();
        self.invalidate();
    }

    /// Whether the preparation is current.
    pub fn is_prepared(&self) -> bool {
        self.preparation != Preparation::Stale
    }

    /// The preparation: linearise and build the QP at the current (shifted) guess with the RTI's
    /// Hessian, convexify an exact one (the held inputs, then the whole Hessian), and let the QP
    /// back end prepare it (the Riccati back end factorises it on the warm start's active set).
    /// Everything that does not need the new measurement.
    pub fn prepare<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
    ) where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let t = Instant::now();
        let s = self.settings;
        let hessian = match s.hessian {
            Hessian::Exact => Hessian::Exact,
            _ => Hessian::GaussNewton,
        };
        core.build(hessian);
        self.preparation = Preparation::Ready;
        if hessian == Hessian::Exact && s.convexification == Convexification::InertiaCorrection {
            let convexity = core.backend.convexity();
            let shift = self.inertia.apply(
                &mut core.qp,
                &core.mult,
                convexity,
                &s.inertia,
                true,
                Pins::AtBound,
            );
            if shift.is_none() {
                self.preparation = Preparation::Failed(SqpStatus::HessianNotConvex);
            }
        }
        // `x0` only enters in the feedback.
        core.set_qp_policy(core.qp_tol, s.qp_warm_start, s.qp_active_set_guess);
        if self.preparation == Preparation::Ready {
            if let Err(e) = core.backend.prepare(&core.qp, &core.qp_sol) {
                self.preparation = Preparation::Failed(SqpStatus::from_qp_error(&e));
            }
        }
        self.prepare_time = t.elapsed().as_secs_f64();
    }

    /// The feedback: embed the measured state `x0`, solve the prepared QP and take the full
    /// step (preparing first if the preparation is stale). On a rejected `x0` nothing changes.
    pub fn feedback<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        x0: &SVector<f64, NX>,
    ) -> Result<SolveStats, SqpError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        if !crate::finite::all_finite(x0.as_slice()) {
            return Err(SqpError::NonFinite {
                what: "x0",
                stage: 0,
            });
        }
        let start = Instant::now();
        let mut stats = SolveStats::default();
        if self.preparation == Preparation::Stale {
            self.prepare(core);
        }
        stats.time_linearise = self.prepare_time;
        core.x0 = *x0;
        core.qp.x0 = core.x0 - core.xs[0];
        let res = core.residuals();
        stats.kkt = res.raw;
        stats.kkt_scaled = res.scaled;
        stats.status = SqpStatus::RtiStep;
        let step = match self.preparation {
            Preparation::Failed(status) => Err(status),
            Preparation::Ready | Preparation::Stale => core.solve_prepared_qp(&mut stats),
        };
        match step {
            Ok(()) => {
                core.take_step(1.0);
                core.clamp_controls();
                stats.iterations = 1;
                stats.step = 1.0;
            }
            Err(status) => stats.status = status,
        }
        self.preparation = Preparation::Stale;
        stats.time_total = start.elapsed().as_secs_f64() + self.prepare_time;
        self.prepare_time = 0.0;
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problem::{core_at, indefinite_multipliers, some_controls};
    use super::*;

    #[test]
    fn a_hessian_no_allowed_shift_convexifies_fails_the_preparation_with_its_cause() {
        let mut c = core_at(&some_controls());
        indefinite_multipliers(&mut c);
        let mut settings = RtiSettings {
            hessian: Hessian::Exact,
            ..RtiSettings::default()
        };
        settings.inertia.max_shift = 1e-10;
        let mut rti = Rti::new(c.horizon(), settings);
        rti.prepare(&mut c);
        assert_eq!(
            rti.preparation,
            Preparation::Failed(SqpStatus::HessianNotConvex)
        );
        let (xs, us) = (c.xs.clone(), c.us.clone());
        let x0 = c.x0;
        let stats = rti.feedback(&mut c, &x0).expect("a finite x0");
        assert_eq!(stats.status, SqpStatus::HessianNotConvex);
        assert_eq!((stats.iterations, &c.xs, &c.us), (0, &xs, &us));
        // With room to shift, the same preparation succeeds and the step is taken.
        settings.inertia.max_shift = 1e6;
        let mut rti = Rti::new(c.horizon(), settings);
        indefinite_multipliers(&mut c);
        rti.prepare(&mut c);
        assert_eq!(rti.preparation, Preparation::Ready);
        let stats = rti.feedback(&mut c, &x0).expect("a finite x0");
        assert_eq!((stats.status, stats.iterations), (SqpStatus::RtiStep, 1));
        assert_ne!(c.us, us);
    }

    #[test]
    fn the_applied_controls_keep_their_box_from_absurd_measurements() {
        // The unicycle measured up to 3e6 m from its target: the QP's scale lets a back end's
        // tolerance leave the step outside the input box; the controls the RTI returns must
        // not be.
        use super::super::settings::SolverConfig;
        use super::super::test_problem::{UnicycleCore, DT, N};
        use crate::qp::QpBackend;
        for qp in [QpBackend::Riccati, QpBackend::Clarabel] {
            let mut config = SolverConfig::new(N, DT);
            config.qp = qp;
            let mut c = UnicycleCore::new(&config).expect("no constraints");
            let mut rti = Rti::new(c.horizon(), RtiSettings::default());
            let mut worst = 0.0_f64;
            for (i, d) in [1e5, 3e5, 1e6, 3e6, -2e6].into_iter().enumerate() {
                let x0 = SVector::<f64, 4>::new(d, -0.5 * d, 0.3 * i as f64, 1.0);
                let stats = rti.feedback(&mut c, &x0).expect("a finite x0");
                if !stats.status.is_usable() {
                    continue;
                }
                for (u, (lb, ub)) in c.us.iter().zip(c.ocp.u_lb.iter().zip(&c.ocp.u_ub)) {
                    for j in 0..2 {
                        worst = worst.max(lb[j] - u[j]).max(u[j] - ub[j]);
                    }
                }
            }
            assert!(worst <= 0.0, "{qp:?}: a control outside its box by {worst}");
        }
    }

    #[test]
    fn a_non_finite_measurement_is_rejected_and_changes_nothing() {
        let mut c = core_at(&some_controls());
        let mut rti = Rti::new(c.horizon(), RtiSettings::default());
        rti.prepare(&mut c);
        let us = c.us.clone();
        let bad = SVector::<f64, 4>::new(0.0, f64::NAN, 0.0, 0.0);
        assert!(rti.feedback(&mut c, &bad).is_err());
        assert_eq!(c.us, us);
        assert!(rti.is_prepared());
    }
}
