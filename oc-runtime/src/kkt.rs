//! The KKT residuals and their tolerances: one vocabulary for the SQP and every QP back end
//! (stationarity, dynamics, bounds, complementarity), so a tolerance set on the solver means the
//! same thing at each level.

/// ∞-norms of the KKT conditions at an iterate and its multipliers (of the NLP in the SQP's
/// statistics).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct KktResiduals {
    /// Stationarity of the Lagrangian.
    pub stat: f64,
    /// Dynamics (continuity) residual, with the initial-state embedding.
    pub eq: f64,
    /// Bound violation.
    pub ineq: f64,
    /// Complementarity (largest `λ_i · slack_i`).
    pub comp: f64,
}

impl KktResiduals {
    /// Every residual NaN: not evaluated (a solve whose budget ran out before its first
    /// linearisation ended).
    pub const NAN: Self = Self {
        stat: f64::NAN,
        eq: f64::NAN,
        ineq: f64::NAN,
        comp: f64::NAN,
    };

    /// Whether every residual is finite and at most its tolerance (NaN never is).
    pub fn within(&self, tol: &KktTolerances) -> bool {
        self.stat <= tol.stat && self.eq <= tol.eq && self.ineq <= tol.ineq && self.comp <= tol.comp
    }

    /// Whether every residual is finite.
    pub fn is_finite(&self) -> bool {
        self.stat.is_finite()
            && self.eq.is_finite()
            && self.ineq.is_finite()
            && self.comp.is_finite()
    }
}

/// Tolerances on the four KKT residuals ([`KktResiduals`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct KktTolerances {
    /// Stationarity.
    pub stat: f64,
    /// Dynamics residual.
    pub eq: f64,
    /// Bound violation.
    pub ineq: f64,
    /// Complementarity.
    pub comp: f64,
}

impl KktTolerances {
    /// All four at `tol`.
    pub const fn uniform(tol: f64) -> Self {
        Self {
            stat: tol,
            eq: tol,
            ineq: tol,
            comp: tol,
        }
    }

    /// Every tolerance multiplied by `factor`.
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            stat: self.stat * factor,
            eq: self.eq * factor,
            ineq: self.ineq * factor,
            comp: self.comp * factor,
        }
    }

    /// The tighter of `self` and `other`, tolerance by tolerance.
    pub fn min(self, other: Self) -> Self {
        Self {
            stat: self.stat.min(other.stat),
            eq: self.eq.min(other.eq),
            ineq: self.ineq.min(other.ineq),
            comp: self.comp.min(other.comp),
        }
    }

    /// Whether every tolerance is finite and positive.
    pub fn is_valid(&self) -> bool {
        [self.stat, self.eq, self.ineq, self.comp]
            .iter()
            .all(|t| t.is_finite() && *t > 0.0)
    }
}
