//! The opt-in log of the full SQP's iterations, as IPOPT prints them: per iterate its cost, its
//! four KKT residuals, then what the iteration did from there (the Hessian, the QP's work, the
//! step length and which policy acted). [`SqpSettings::log_iterations`](super::SqpSettings)
//! switches it on; its memory is taken then (one record per allowed iteration), so a logged solve
//! does not allocate either, and an unlogged one does nothing for it.

use crate::kkt::KktResiduals;

/// What acted in an iteration, the most drastic first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Policy {
    /// The QP's step, accepted by the globalisation (possibly shortened).
    Step,
    /// The step, after a second-order correction was tried.
    CorrectedStep,
    /// The exact Hessian's QP or line search failed and the Gauss–Newton one was taken, or the
    /// exact Hessian was not convex enough and its Gauss–Newton fallback was used.
    GaussNewton,
    /// The iterate stepped back to a fraction of the last step (the QP at its end failed).
    StepBack,
    /// The states were restored by the rollout of the controls.
    Restoration,
    /// The solve ended at this iterate (the record's status is the solve's).
    Stop,
}

impl Policy {
    /// The policy's snake-case name (as in JSON).
    pub fn name(self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::CorrectedStep => "corrected_step",
            Self::GaussNewton => "gauss_newton",
            Self::StepBack => "step_back",
            Self::Restoration => "restoration",
            Self::Stop => "stop",
        }
    }
}

/// One iteration of the full SQP.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct IterationRecord {
    /// The iteration counter at the iterate (0: the guess).
    pub iteration: usize,
    /// The objective at the iterate (with the soft constraints' penalties).
    pub cost: f64,
    /// The KKT residuals at the iterate, unscaled.
    pub kkt: KktResiduals,
    /// The same, scaled as the termination test sees them.
    pub kkt_scaled: KktResiduals,
    /// The step length taken from the iterate (0 if none).
    pub step: f64,
    /// QP iterations spent in the iteration (every QP it solved).
    pub qp_iterations: usize,
    /// Whether the iteration built the exact Hessian.
    pub exact_hessian: bool,
    /// The largest Hessian regularisation of the solve so far.
    pub regularisation: f64,
    /// What acted.
    pub policy: Policy,
}

/// The records of the last solve, in memory taken when logging is switched on.
#[derive(Debug, Clone, Default)]
pub(crate) struct IterationLog {
    enabled: bool,
    records: Vec<IterationRecord>,
}

impl IterationLog {
    /// A log for solves of at most `max_iter` iterations, or none.
    pub fn new(enabled: bool, max_iter: usize) -> Self {
        let mut log = Self::default();
        log.configure(enabled, max_iter);
        log
    }

    /// Switches the log on (taking room for `max_iter` iterations and the final iterate) or
    /// off. Allocates: a configuration call.
    pub fn configure(&mut self, enabled: bool, max_iter: usize) {
        self.enabled = enabled;
        self.records.clear();
        if enabled {
            self.records
                .reserve(max_iter.saturating_add(1).min(1 << 20));
        } else {
            self.records.shrink_to_fit();
        }
    }

    /// Whether records are kept.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Forgets the last solve's records.
    pub fn clear(&mut self) {
        self.records.clear();
    }

    /// Appends a record while there is room (never allocates).
    pub fn push(&mut self, r: IterationRecord) {
        if self.enabled && self.records.len() < self.records.capacity() {
            self.records.push(r);
        }
    }

    /// The records of the last solve.
    pub fn records(&self) -> &[IterationRecord] {
        &self.records
    }
}

/// The counters of the statistics that say what an iteration did, taken at its start.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Counters {
    qp_iterations: usize,
    soc_steps: usize,
    gauss_newton_steps: usize,
    step_backs: usize,
    restorations: usize,
}

impl Counters {
    /// The counters of `s` now.
    pub fn of(s: &super::SolveStats) -> Self {
        Self {
            qp_iterations: s.qp_iterations,
            soc_steps: s.soc_steps,
            gauss_newton_steps: s.gauss_newton_steps,
            step_backs: s.step_backs,
            restorations: s.restorations,
        }
    }

    /// The QP iterations since, and the most drastic policy that acted since (`Step` if none).
    pub fn since(&self, s: &super::SolveStats) -> (usize, Policy) {
        let policy = if s.restorations > self.restorations {
            Policy::Restoration
        } else if s.step_backs > self.step_backs {
            Policy::StepBack
        } else if s.gauss_newton_steps > self.gauss_newton_steps {
            Policy::GaussNewton
        } else if s.soc_steps > self.soc_steps {
            Policy::CorrectedStep
        } else {
            Policy::Step
        };
        (s.qp_iterations - self.qp_iterations, policy)
    }
}
