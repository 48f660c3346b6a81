//! The general constraints of the OCP: a path set (the same rows at stages `0..N-1`, bounds and
//! softness per stage) and a terminal set (rows of `x_N`). Each set starts with the model's own
//! nonlinear rows `h(x_k, u_k, p_k)` ([`crate::model::Constraints`], declared in the model) and
//! continues with the linear rows `c'x_k + d'u_k` given at run time
//! ([`LinearConstraint`]); both kinds have the same setters. Each row is hard or soft on each
//! side; a soft side's violation `σ = max(lb − g, 0)` (or `g − ub`) costs
//! `l1 σ + ½ l2 σ²` in the objective, not multiplied by `dt`.
//!
//! At stage 0, where `x_0 = x̂_0` is fixed, a path row without input coefficients has nothing to
//! decide and is not imposed (as the state bounds are not); a row with input coefficients
//! constrains `u_0` given `x̂_0`. The model's rows are imposed there if their function takes the
//! controls ([`crate::model::Constraints::STATE_PATH_ROWS`]).
//!
//! The QP at the iterate `z̄` takes each row linearised there, with its bounds shifted by its
//! value `g(z̄)` (`lb − g(z̄) ≤ ∇g(z̄)'dz ≤ ub − g(z̄)`; for a linear row `∇g = [c; d]`); its slack is the soft side's new violation itself
//! (the penalty is quadratic, so the QP's model of it is exact). The NLP keeps no slack
//! iterate: at any point the optimal slack is the violation, so the objective the
//! globalisation sees is the cost plus the penalties of the violations, and its infeasibility
//! `θ` counts the violations of the hard sides.

use nalgebra::SVector;

use super::ocp::{effective_bounds as effective, Ocp};
use super::SqpError;
use crate::constraint_derivatives::{
    path_constraints_linearise, terminal_constraints_linearise, RowEntry,
};
use crate::integrator::to_array;
use crate::model::{Constraints, DeclaredConstraint};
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

/// Whether the linear row is imposed at stage `k` (not a pure state row at the fixed stage 0).
fn imposed<const NX: usize, const NU: usize>(row: &QpRow<NX, NU>, k: usize) -> bool {
    k > 0 || row.d.iter().any(|&v| v != 0.0)
}

/// The bounds `(lb, ub)` of row `index` at `stage` as the solver keeps them (a magnitude of at
/// least 1e19 made infinite), or why they are invalid (NaN, out of order, `lb = +inf`,
/// `ub = −inf`).
pub(crate) fn row_bounds(
    lb: f64,
    ub: f64,
    stage: usize,
    index: usize,
) -> Result<(f64, f64), SqpError> {
    let (lb, ub) = effective(lb, ub);
    if lb.is_nan() || ub.is_nan() {
        return Err(SqpError::NonFinite {
            what: "constraint bounds",
            stage,
        });
    }
    if lb > ub || lb == f64::INFINITY || ub == f64::NEG_INFINITY {
        return Err(SqpError::InvalidBounds {
            stage,
            index,
            lower: lb,
            upper: ub,
        });
    }
    Ok((lb, ub))
}

/// Whether a row has a finite side.
fn bounded<const NX: usize, const NU: usize>(r: &QpRow<NX, NU>) -> bool {
    r.lb.is_finite() || r.ub.is_finite()
}

/// A declared row's defaults as a row (its coefficients are the model's Jacobian, filled at
/// each linearisation).
fn declared_row<const NX: usize, const NU: usize>(c: &DeclaredConstraint) -> QpRow<NX, NU> {
    let (lb, ub) = effective(c.lower, c.upper);
    let soft = c.soft.map(|[l1, l2]| SlackPenalty { l1, l2 });
    QpRow {
        c: SVector::zeros(),
        d: SVector::zeros(),
        lb,
        ub,
        // Both sides keep the marking: an infinite side is off, and soft once a bound is set.
        soft_lb: soft,
        soft_ub: soft,
    }
}

/// The declared row's checks: bounds in order and not both infinite the wrong way, finite
/// penalties of a soft side.
fn check_declared<const NX: usize, const NU: usize>(
    row: &QpRow<NX, NU>,
    i: usize,
    terminal: bool,
) -> Result<(), &'static str> {
    crate::qp::problem::check_row(row, 0, i, terminal).map_err(|e| match e {
        crate::qp::QpError::InvalidRow { reason, .. } => reason,
        _ => "invalid",
    })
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

    /// The row of constraint `index` of `set` at stage `k` (as set, before the shift). A
    /// model's own row carries its bounds and softness here, and zero coefficients: its values
    /// come from the model's function.
    pub fn constraint(&self, set: ConstraintSet, index: usize, k: usize) -> Option<&QpRow<NX, NU>> {
        if !self.stages_of(set).contains(&k) {
            return None;
        }
        self.rows.get(k)?.get(index)
    }

    /// The set of the rows at stage `k` and how many of them are the model's.
    /// The first of the model's rows imposed at stage `k`: at stage 0 the state rows are not
    /// (`x_0` is fixed).
    fn first_imposed_model_row(&self, k: usize) -> usize {
        if k == 0 && k < self.horizon() {
            self.model_state_path_rows
        } else {
            0
        }
    }

    fn model_rows_at(&self, k: usize) -> usize {
        if k == self.horizon() {
            self.model_rows[1]
        } else {
            self.model_rows[0]
        }
    }

    /// Installs the model's declared rows with their defaults (at construction, before any
    /// linear row). The macro has checked the declarations; a bad hand-written one (a name
    /// twice, bounds out of order, an invalid penalty) is an error here.
    pub(crate) fn install_model_constraints<M: Constraints<NX, NU, NP>>(
        &mut self,
    ) -> Result<(), SqpError> {
        for (set, declared) in [
            (ConstraintSet::Path, M::PATH_CONSTRAINTS),
            (ConstraintSet::Terminal, M::TERMINAL_CONSTRAINTS),
        ] {
            let terminal = set == ConstraintSet::Terminal;
            let mut rows = Vec::with_capacity(declared.len());
            for (i, c) in declared.iter().enumerate() {
                let bad = |reason| SqpError::InvalidConstraint {
                    set: set.name(),
                    index: i,
                    reason,
                };
                if c.name.trim().is_empty() || declared[..i].iter().any(|o| o.name == c.name) {
                    return Err(bad("an empty name or a name used twice"));
                }
                let row = declared_row::<NX, NU>(c);
                check_declared(&row, i, terminal).map_err(bad)?;
                rows.push(row);
            }
            for k in self.stages_of(set) {
                self.rows[k].clone_from(&rows);
            }
            let names = declared.iter().map(|c| c.name.to_string()).collect();
            match set {
                ConstraintSet::Path => self.path_names = names,
                ConstraintSet::Terminal => self.terminal_names = names,
            }
        }
        self.model_rows = [M::PATH_CONSTRAINTS.len(), M::TERMINAL_CONSTRAINTS.len()];
        self.model_state_path_rows = M::STATE_PATH_ROWS.min(M::PATH_CONSTRAINTS.len());
        Ok(())
    }

    /// Replaces the linear constraints of `set` (validated; on `Err` nothing changes); the
    /// model's own rows stay first, with their settings. Allocates: a configuration call, not
    /// one of the loop.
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
            let own = match set {
                ConstraintSet::Path => &self.path_names,
                ConstraintSet::Terminal => &self.terminal_names,
            };
            let model = self.model_rows[usize::from(terminal)];
            if constraints[..i].iter().any(|o| o.name == c.name) || own[..model].contains(&c.name) {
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
        let model = self.model_rows[usize::from(terminal)];
        for k in self.stages_of(set) {
            self.rows[k].truncate(model);
            self.rows[k].extend_from_slice(&rows);
        }
        let names = match set {
            ConstraintSet::Path => &mut self.path_names,
            ConstraintSet::Terminal => &mut self.terminal_names,
        };
        names.truncate(model);
        names.extend(constraints.iter().map(|c| c.name.clone()));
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
        let (lb, ub) = row_bounds(lb, ub, stages.start, index)?;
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

    /// Whether any of the model's own rows has a finite bound at some stage (only then does
    /// its curvature enter the Hessian).
    pub(crate) fn model_rows_bounded(&self) -> bool {
        self.rows.iter().enumerate().any(|(k, rows)| {
            rows[..self.model_rows_at(k).min(rows.len())]
                .iter()
                .any(bounded)
        })
    }

    /// Whether any row of any stage has a finite bound (rows that are all off constrain
    /// nothing, and the QP built with them needs no refill).
    pub(crate) fn rows_bounded(&self) -> bool {
        self.rows.iter().flatten().any(bounded)
    }

    /// Whether any stage has a constraint.
    pub(crate) fn has_constraints(&self) -> bool {
        !(self.path_names.is_empty() && self.terminal_names.is_empty())
    }

    /// The penalties of the soft sides' violations and the ℓ1 norm of the hard sides'
    /// violations at `(xs, us)`.
    pub(crate) fn constraint_terms<M: Constraints<NX, NU, NP>>(
        &self,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
    ) -> (f64, f64) {
        let (mut penalty, mut violation) = (0.0, 0.0);
        if !self.has_constraints() {
            return (penalty, violation);
        }
        for k in 0..self.rows.len() {
            self.imposed_values::<M>(k, xs, us, |_, row, g| {
                for (viol, soft) in violations(row, g)
                    .into_iter()
                    .zip([row.soft_lb, row.soft_ub])
                {
                    let viol = viol.max(0.0);
                    match soft {
                        Some(p) => penalty += p.cost(viol),
                        None => violation += viol,
                    }
                }
            });
        }
        (penalty, violation)
    }

    /// `f(i, row, g)` for every row imposed at stage `k`, with its value `g` at `(xs, us)`
    /// (the model's rows evaluated by its functions).
    fn imposed_values<M: Constraints<NX, NU, NP>>(
        &self,
        k: usize,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
        mut f: impl FnMut(usize, &QpRow<NX, NU>, f64),
    ) {
        let rows = &self.rows[k];
        let model = self.model_rows_at(k);
        let first = self.first_imposed_model_row(k);
        let u = us.get(k).copied().unwrap_or_else(SVector::zeros);
        // Rows that are off (unbounded) have no violation: the model is not evaluated for them.
        if rows[first.min(model)..model.min(rows.len())]
            .iter()
            .any(bounded)
        {
            let (xa, pa) = (to_array(&xs[k]), to_array(&self.p[k]));
            let mut each = |i: usize, g: f64| {
                if let Some(row) = rows.get(i).filter(|_| i >= first && i < model) {
                    f(i, row, g);
                }
            };
            if k == self.horizon() {
                M::terminal_constraints(&xa, &pa, &mut each);
            } else {
                M::path_constraints(&xa, &to_array(&u), &pa, &mut each);
            }
        }
        for (i, row) in rows.iter().enumerate().skip(model) {
            if imposed(row, k) {
                f(i, row, row.value(&xs[k], &u));
            }
        }
    }

    /// The soft side violated most at `(xs, us)`, if any is violated.
    pub(crate) fn worst_soft_violation<M: Constraints<NX, NU, NP>>(
        &self,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
    ) -> Option<SoftViolation> {
        let n = self.horizon();
        let mut worst: Option<SoftViolation> = None;
        for k in 0..self.rows.len() {
            self.imposed_values::<M>(k, xs, us, |i, row, g| {
                let v = violations(row, g);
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
            });
        }
        worst
    }
}

/// The constraints into the QP built at `(xs, us)`: each row linearised there (the model's rows
/// by their exact Jacobians), with its bounds shifted by its value (a row not imposed gets
/// none). Allocates only where a stage has more rows than the QP has held before.
pub(crate) fn fill_qp_rows<
    M,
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
) where
    M: Constraints<NX, NU, NP>,
{
    let n = ocp.horizon();
    for (k, (dst, rows)) in qp.rows.iter_mut().zip(&ocp.rows).enumerate() {
        dst.clear();
        dst.extend_from_slice(rows);
        let u = us.get(k).copied().unwrap_or_else(SVector::zeros);
        let model = ocp.model_rows_at(k);
        let first = ocp.first_imposed_model_row(k);
        // A stage whose model rows are all off (unbounded) skips their Jacobians.
        let model_imposed = rows[first.min(model)..model.min(rows.len())]
            .iter()
            .any(bounded);
        // The model's rows: Jacobian into `c`, `d`, value into the bounds' shift.
        let mut entry = |i: usize, e: RowEntry| {
            let Some(r) = dst.get_mut(i).filter(|_| i < model) else {
                return;
            };
            match e {
                RowEntry::Value(g) => {
                    r.lb -= g;
                    r.ub -= g;
                }
                RowEntry::Derivative { column, value } if column < NX => r.c[column] = value,
                RowEntry::Derivative { column, value } => r.d[column - NX] = value,
            }
        };
        if model > 0 && model_imposed {
            if k == n {
                terminal_constraints_linearise::<M, NX, NU, NP>(&xs[k], &ocp.p[k], &mut entry);
            } else {
                path_constraints_linearise::<M, NX, NU, NP>(&xs[k], &u, &ocp.p[k], &mut entry);
            }
        }
        for (i, r) in dst.iter_mut().enumerate() {
            if i < model {
                if !model_imposed || i < first {
                    r.lb = f64::NEG_INFINITY;
                    r.ub = f64::INFINITY;
                }
            } else if imposed(r, k) {
                let g = r.value(&xs[k], &u);
                r.lb -= g;
                r.ub -= g;
            } else {
                r.lb = f64::NEG_INFINITY;
                r.ub = f64::INFINITY;
            }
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

#[cfg(test)]
mod tests {
    use nalgebra::{SMatrix, SVector};

    use super::ConstraintSet;
    use crate::qp::QpBackend;
    use crate::sqp::{Hessian, SolverConfig, SqpStatus};
    use crate::test_model::{UnicycleObstacle, NP, NU, NX};

    type Solver = crate::sqp::Solver<UnicycleObstacle, NX, NU, NP, 6, 4>;

    /// From rest at the origin to `(2, 0.4)` past the obstacle at `(1, 0.2)`, with the model's
    /// rows: a clearance active over several stages, the terminal speed and heading.
    fn solver(hessian: Hessian, qp: QpBackend) -> Solver {
        let mut config = SolverConfig::new(30, 0.1);
        config.sqp.hessian = hessian;
        config.sqp.max_iter = 200;
        config.qp = qp;
        let mut s = Solver::new(config).expect("valid");
        s.set_x0(&SVector::from([0.0, 0.0, 0.0, 0.5]))
            .expect("finite");
        s.set_reference_all(&SVector::from([2.0, 0.4, 0.0, 0.0, 0.0, 0.0]))
            .expect("finite");
        let w = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from([5.0, 5.0, 0.1, 0.1, 0.1, 0.1]));
        s.set_weight_all(&w).expect("psd");
        s.set_terminal_reference(&SVector::from([2.0, 0.4, 0.0, 0.0]))
            .expect("finite");
        s.set_terminal_weight(&SMatrix::from_diagonal(&SVector::from([
            50.0, 50.0, 1.0, 1.0,
        ])))
        .expect("psd");
        s
    }

    fn clearance(x: &SVector<f64, NX>) -> f64 {
        (x[0] - 1.0).powi(2) + (x[1] - 0.2).powi(2)
    }

    #[test]
    fn the_models_rows_are_named_first_and_met_at_the_solution() {
        for (hessian, qp) in [
            (Hessian::Exact, QpBackend::Riccati),
            (Hessian::GaussNewton, QpBackend::Riccati),
            (Hessian::Auto, QpBackend::Riccati),
            (Hessian::Exact, QpBackend::Clarabel),
        ] {
            let mut s = solver(hessian, qp);
            assert_eq!(s.constraint_name(ConstraintSet::Path, 0), Some("clearance"));
            assert_eq!(
                s.constraint_name(ConstraintSet::Terminal, 1),
                Some("heading")
            );
            let stats = s.solve();
            assert_eq!(
                stats.status,
                SqpStatus::Converged,
                "{hessian:?} {qp:?}: {stats:?}"
            );
            let xs = s.states();
            let us = s.controls();
            let min = xs[1..30]
                .iter()
                .map(clearance)
                .fold(f64::INFINITY, f64::min);
            assert!(min >= 0.09 - 1e-7, "{hessian:?}: clearance {min}");
            assert!(min <= 0.09 + 1e-6, "the obstacle is in the way: {min}");
            for k in 0..30 {
                assert!((xs[k][3] * us[k][1]).abs() <= 1.0 + 1e-7);
            }
            assert!(xs[30][3].powi(2) <= 0.01 + 1e-7);
            assert!(xs[30][2].sin().abs() <= 0.1 + 1e-7);
            // The clearance's multipliers are those of a lower side (the vehicle pushes on it).
            let lam = s.constraint_multipliers();
            assert!(lam[1..30].iter().any(|r| r[0].lam_lb > 1e-3));
            assert!(lam[1..30].iter().all(|r| r[0].lam_ub == 0.0));
        }
    }

    #[test]
    fn the_exact_and_the_gauss_newton_hessian_reach_the_same_point() {
        let (mut exact, mut gn) = (
            solver(Hessian::Exact, QpBackend::Riccati),
            solver(Hessian::GaussNewton, QpBackend::Riccati),
        );
        let (a, b) = (exact.solve(), gn.solve());
        assert_eq!(
            (a.status, b.status),
            (SqpStatus::Converged, SqpStatus::Converged)
        );
        assert!(
            (a.cost - b.cost).abs() <= 1e-6 * a.cost.abs(),
            "{} vs {}",
            a.cost,
            b.cost
        );
        for (x, y) in exact.controls().iter().zip(gn.controls()) {
            assert!((x - y).amax() < 1e-4);
        }
    }
}
