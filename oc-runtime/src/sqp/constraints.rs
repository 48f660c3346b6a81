//! General linear constraints of the OCP, `lb ≤ c'x_k + d'u_k ≤ ub`: a path set (the same rows
//! at stages `0..N-1`, bounds and softness per stage) and a terminal set (`c'x_N`). Each row is
//! hard or soft on each side; a soft side's violation `σ = max(lb − g, 0)` (or `g − ub`) costs
//! `l1 σ + ½ l2 σ²` in the objective, not multiplied by `dt`.
//!
//! At stage 0, where `x_0 = x̂_0` is fixed, a path row without input coefficients has nothing to
//! decide and is not imposed (as the state bounds are not); a row with input coefficients
//! constrains `u_0` given `x̂_0`.
//!
//! The QP at the iterate `z̄` takes each row with its bounds shifted by `g(z̄)`
//! (`lb − g(z̄) ≤ c'dx + d'du ≤ ub − g(z̄)`); its slack is the soft side's new violation itself
//! (the penalty is quadratic, so the QP's model of it is exact). The NLP keeps no slack
//! iterate: at any point the optimal slack is the violation, so the objective the
//! globalisation sees is the cost plus the penalties of the violations, and its infeasibility
//! `θ` counts the violations of the hard sides.

use nalgebra::SVector;

use super::ocp::{effective_bounds as effective, Ocp};
use super::SqpError;
use crate::qp::{OcpQp, QpRow, QpSolution, SlackPenalty};

/// The two sets of general constraints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ConstraintSet {
    /// Rows of `(x_k, u_k)` at every stage `0..N-1`.
    Path,
    /// Rows of `x_N`.
    Terminal,
}

impl ConstraintSet {
    /// `"path"` or `"terminal"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Path => "path",
            Self::Terminal => "terminal",
        }
    }
}

/// A named general linear constraint: its row, with the default bounds and softness of every
/// stage (changed per stage by the solver's setters).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint<const NX: usize, const NU: usize> {
    /// The name reports use (unique in its set).
    pub name: String,
    /// The row `lb ≤ c'x + d'u ≤ ub` and its softness.
    pub row: QpRow<NX, NU>,
}

impl<const NX: usize, const NU: usize> LinearConstraint<NX, NU> {
    /// A named row.
    pub fn new(name: impl Into<String>, row: QpRow<NX, NU>) -> Self {
        Self {
            name: name.into(),
            row,
        }
    }
}

/// The soft constraint violated most at an iterate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SoftViolation {
    /// Its set.
    pub set: ConstraintSet,
    /// Its index in the set (its name: `Solver::constraint_name`).
    pub index: usize,
    /// The stage (`N` for the terminal set).
    pub stage: usize,
    /// The violation `σ` (in the row's units).
    pub amount: f64,
}

/// Whether the row is imposed at stage `k` (not a pure state row at the fixed stage 0).
fn imposed<const NX: usize, const NU: usize>(row: &QpRow<NX, NU>, k: usize) -> bool {
    k > 0 || row.d.iter().any(|&v| v != 0.0)
}

/// The violations of the row's two sides at value `g` (`[lb − g, g − ub]`, negative inside).
fn violations<const NX: usize, const NU: usize>(row: &QpRow<NX, NU>, g: f64) -> [f64; 2] {
    [row.lb - g, g - row.ub]
}

impl<const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Ocp<NX, NU, NP, NY, NYN>
{
    /// The stages a set lives at.
    fn stages_of(&self, set: ConstraintSet) -> std::ops::Range<usize> {
        let n = self.horizon();
        match set {
            ConstraintSet::Path => 0..n,
            ConstraintSet::Terminal => n..n + 1,
        }
    }

    /// The number of constraints of a set.
    pub fn constraint_count(&self, set: ConstraintSet) -> usize {
        match set {
            ConstraintSet::Path => self.path_names.len(),
            ConstraintSet::Terminal => self.terminal_names.len(),
        }
    }

    /// The name of constraint `index` of `set`.
    pub fn constraint_name(&self, set: ConstraintSet, index: usize) -> Option<&str> {
        match set {
            ConstraintSet::Path => self.path_names.get(index),
            ConstraintSet::Terminal => self.terminal_names.get(index),
        }
        .map(String::as_str)
    }

    /// The row of constraint `index` of `set` at stage `k` (as set, before the shift).
    pub fn constraint(&self, set: ConstraintSet, index: usize, k: usize) -> Option<&QpRow<NX, NU>> {
        if !self.stages_of(set).contains(&k) {
            return None;
        }
        self.rows.get(k)?.get(index)
    }

    /// Replaces the constraints of `set` (validated; on `Err` nothing changes). Allocates: a
    /// configuration call, not one of the loop.
    pub(crate) fn set_constraints(
        &mut self,
        set: ConstraintSet,
        constraints: &[LinearConstraint<NX, NU>],
    ) -> Result<(), SqpError> {
        let terminal = set == ConstraintSet::Terminal;
        let mut rows = Vec::with_capacity(constraints.len());
        for (i, c) in constraints.iter().enumerate() {
            let bad = |reason| SqpError::InvalidConstraint {
                set: set.name(),
                index: i,
                reason,
            };
            if c.name.trim().is_empty() {
                return Err(bad("an empty name"));
            }
            if constraints[..i].iter().any(|o| o.name == c.name) {
                return Err(bad("a name used twice in the set"));
            }
            let mut row = c.row;
            (row.lb, row.ub) = effective(row.lb, row.ub);
            crate::qp::problem::check_row(&row, 0, i, terminal).map_err(|e| match e {
                crate::qp::QpError::InvalidRow { reason, .. } => bad(reason),
                _ => bad("invalid"),
            })?;
            rows.push(row);
        }
        for k in self.stages_of(set) {
            self.rows[k].clone_from(&rows);
        }
        let names = constraints.iter().map(|c| c.name.clone()).collect();
        match set {
            ConstraintSet::Path => self.path_names = names,
            ConstraintSet::Terminal => self.terminal_names = names,
        }
        Ok(())
    }

    /// The stages a per-stage setter addresses (`None`: all of the set's), checked.
    fn addressed(
        &self,
        set: ConstraintSet,
        stage: Option<usize>,
        index: usize,
    ) -> Result<std::ops::Range<usize>, SqpError> {
        let count = self.constraint_count(set);
        if index >= count {
            return Err(SqpError::UnknownConstraint {
                set: set.name(),
                index,
                count,
            });
        }
        let all = self.stages_of(set);
        match stage {
            None => Ok(all),
            Some(k) if all.contains(&k) => Ok(k..k + 1),
            Some(k) => Err(SqpError::StageOutOfRange {
                what: "constraint",
                stage: k,
                last: all.end - 1,
            }),
        }
    }

    /// The bounds of constraint `index` of `set` at `stage` (`None`: every stage of the set).
    pub(crate) fn set_constraint_bounds(
        &mut self,
        set: ConstraintSet,
        stage: Option<usize>,
        index: usize,
        lb: f64,
        ub: f64,
    ) -> Result<(), SqpError> {
        let stages = self.addressed(set, stage, index)?;
        let (lb, ub) = effective(lb, ub);
        if lb.is_nan() || ub.is_nan() {
            return Err(SqpError::NonFinite {
                what: "constraint bounds",
                stage: stages.start,
            });
        }
        if lb > ub || lb == f64::INFINITY || ub == f64::NEG_INFINITY {
            return Err(SqpError::InvalidBounds {
                stage: stages.start,
                index,
                lower: lb,
                upper: ub,
            });
        }
        for k in stages {
            let row = &mut self.rows[k][index];
            row.lb = lb;
            row.ub = ub;
        }
        Ok(())
    }

    /// Which sides of constraint `index` of `set` are soft at `stage` (`None`: every stage of
    /// the set), with their penalties; `None` makes a side hard.
    pub(crate) fn set_constraint_softness(
        &mut self,
        set: ConstraintSet,
        stage: Option<usize>,
        index: usize,
        soft_lb: Option<SlackPenalty>,
        soft_ub: Option<SlackPenalty>,
    ) -> Result<(), SqpError> {
        let stages = self.addressed(set, stage, index)?;
        if ![soft_lb, soft_ub]
            .into_iter()
            .flatten()
            .all(|p| p.is_valid())
        {
            return Err(SqpError::InvalidConstraint {
                set: set.name(),
                index,
                reason: "a slack penalty that is negative or not finite",
            });
        }
        for k in stages {
            let row = &mut self.rows[k][index];
            row.soft_lb = soft_lb;
            row.soft_ub = soft_ub;
        }
        Ok(())
    }

    /// Whether any stage has a constraint.
    pub(crate) fn has_constraints(&self) -> bool {
        !(self.path_names.is_empty() && self.terminal_names.is_empty())
    }

    /// The penalties of the soft sides' violations and the ℓ1 norm of the hard sides'
    /// violations at `(xs, us)`.
    pub(crate) fn constraint_terms(
        &self,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
    ) -> (f64, f64) {
        let (mut penalty, mut violation) = (0.0, 0.0);
        if !self.has_constraints() {
            return (penalty, violation);
        }
        for (k, rows) in self.rows.iter().enumerate() {
            let u = us.get(k).copied().unwrap_or_else(SVector::zeros);
            for row in rows.iter().filter(|r| imposed(r, k)) {
                let v = violations(row, row.value(&xs[k], &u));
                for (viol, soft) in v.into_iter().zip([row.soft_lb, row.soft_ub]) {
                    let viol = viol.max(0.0);
                    match soft {
                        Some(p) => penalty += p.cost(viol),
                        None => violation += viol,
                    }
                }
            }
        }
        (penalty, violation)
    }

    /// The soft side violated most at `(xs, us)`, if any is violated.
    pub(crate) fn worst_soft_violation(
        &self,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
    ) -> Option<SoftViolation> {
        let n = self.horizon();
        let mut worst: Option<SoftViolation> = None;
        for (k, rows) in self.rows.iter().enumerate() {
            let u = us.get(k).copied().unwrap_or_else(SVector::zeros);
            for (i, row) in rows.iter().enumerate().filter(|(_, r)| imposed(r, k)) {
                let v = violations(row, row.value(&xs[k], &u));
                for (viol, soft) in v.into_iter().zip([row.soft_lb, row.soft_ub]) {
                    if soft.is_some() && viol > worst.map_or(0.0, |w| w.amount) {
                        worst = Some(SoftViolation {
                            set: if k == n {
                                ConstraintSet::Terminal
                            } else {
                                ConstraintSet::Path
                            },
                            index: i,
                            stage: k,
                            amount: viol,
                        });
                    }
                }
            }
        }
        worst
    }
}

/// The constraints into the QP built at `(xs, us)`: each row with its bounds shifted by its
/// value there (a row not imposed gets none). Allocates only where a stage has more rows than
/// the QP has held before.
pub(crate) fn fill_qp_rows<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    qp: &mut OcpQp<NX, NU>,
) {
    for (k, (dst, rows)) in qp.rows.iter_mut().zip(&ocp.rows).enumerate() {
        dst.clear();
        let u = us.get(k).copied().unwrap_or_else(SVector::zeros);
        for row in rows {
            let mut r = *row;
            if imposed(row, k) {
                let g = row.value(&xs[k], &u);
                r.lb -= g;
                r.ub -= g;
            } else {
                r.lb = f64::NEG_INFINITY;
                r.ub = f64::INFINITY;
            }
            dst.push(r);
        }
    }
}

/// What the rows of the QP built at a point say of that point ([`qp_constraint_terms`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct QpConstraintTerms {
    /// The hard sides' violation (ℓ1).
    pub violation: f64,
    /// The soft sides' penalties of their violations `σ̄`.
    pub penalty: f64,
    /// The first-order change of the penalties along the QP step `d`,
    /// `Σ (l1 + l2 σ̄)(σ_d − σ̄)` (`σ_d` the step's slack; with no step, `σ_d = 0`).
    pub slope: f64,
}

/// The rows' terms at the point where `qp` was built, from its shifted bounds (the rows'
/// values there are in them: nothing is evaluated again).
pub(crate) fn qp_constraint_terms<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    d: Option<&QpSolution<NX, NU>>,
) -> QpConstraintTerms {
    let mut t = QpConstraintTerms::default();
    for (k, rows) in qp.rows.iter().enumerate() {
        for (i, row) in rows.iter().enumerate() {
            // Shifted: `lb − g(z̄)` is the lower side's violation, `−(ub − g(z̄))` the upper's.
            let v = [row.lb.max(0.0), (-row.ub).max(0.0)];
            let step = d.and_then(|d| d.rows.get(k)).and_then(|r| r.get(i));
            let slacks = step.map_or([0.0; 2], |s| [s.slack_lb, s.slack_ub]);
            for ((viol, soft), sigma) in v.into_iter().zip([row.soft_lb, row.soft_ub]).zip(slacks) {
                match soft {
                    Some(p) => {
                        t.penalty += p.cost(viol);
                        t.slope += (p.l1 + p.l2 * viol) * (sigma - viol);
                    }
                    None => t.violation += viol,
                }
            }
        }
    }
    t
}
