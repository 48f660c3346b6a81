//! The QP data ([`OcpQp`]) and its solution ([`QpSolution`]).

use nalgebra::{SMatrix, SVector};

use super::QpError;

/// One stage `k = 0..N-1` of the QP:
/// `min ½[x;u]'[Q S';S R][x;u] + [q;r]'[x;u]  s.t.  x_{k+1} = A x_k + B u_k + c_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpStage<const NX: usize, const NU: usize> {
    /// Dynamics matrix `A_k`.
    pub a: SMatrix<f64, NX, NX>,
    /// Input matrix `B_k`.
    pub b: SMatrix<f64, NX, NU>,
    /// Dynamics offset `c_k`.
    pub c: SVector<f64, NX>,
    /// State Hessian `Q_k` (symmetric; only used as given, not symmetrised).
    pub q: SMatrix<f64, NX, NX>,
    /// Cross Hessian `S_k` (input × state).
    pub s: SMatrix<f64, NU, NX>,
    /// Input Hessian `R_k` (symmetric).
    pub r: SMatrix<f64, NU, NU>,
    /// State gradient `q_k`.
    pub qv: SVector<f64, NX>,
    /// Input gradient `r_k`.
    pub rv: SVector<f64, NU>,
    /// State lower bounds (ignored at stage 0, where `x_0` is fixed); `-INFINITY` = none.
    pub x_lb: SVector<f64, NX>,
    /// State upper bounds (ignored at stage 0); `INFINITY` = none.
    pub x_ub: SVector<f64, NX>,
    /// Input lower bounds; `-INFINITY` = none.
    pub u_lb: SVector<f64, NU>,
    /// Input upper bounds; `INFINITY` = none.
    pub u_ub: SVector<f64, NU>,
}

impl<const NX: usize, const NU: usize> Default for QpStage<NX, NU> {
    fn default() -> Self {
        Self {
            a: SMatrix::zeros(),
            b: SMatrix::zeros(),
            c: SVector::zeros(),
            q: SMatrix::zeros(),
            s: SMatrix::zeros(),
            r: SMatrix::zeros(),
            qv: SVector::zeros(),
            rv: SVector::zeros(),
            x_lb: SVector::repeat(f64::NEG_INFINITY),
            x_ub: SVector::repeat(f64::INFINITY),
            u_lb: SVector::repeat(f64::NEG_INFINITY),
            u_ub: SVector::repeat(f64::INFINITY),
        }
    }
}

/// The terminal stage `N`: cost `½ x_N' Q_N x_N + q_N' x_N` and bounds on `x_N`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpTerminal<const NX: usize> {
    /// Terminal Hessian `Q_N`.
    pub q: SMatrix<f64, NX, NX>,
    /// Terminal gradient `q_N`.
    pub qv: SVector<f64, NX>,
    /// Terminal state lower bounds; `-INFINITY` = none.
    pub x_lb: SVector<f64, NX>,
    /// Terminal state upper bounds; `INFINITY` = none.
    pub x_ub: SVector<f64, NX>,
}

impl<const NX: usize> Default for QpTerminal<NX> {
    fn default() -> Self {
        Self {
            q: SMatrix::zeros(),
            qv: SVector::zeros(),
            x_lb: SVector::repeat(f64::NEG_INFINITY),
            x_ub: SVector::repeat(f64::INFINITY),
        }
    }
}

/// The penalty of the slack `σ ≥ 0` of one soft side of a [`QpRow`]: `l1·σ + ½·l2·σ²` in the
/// objective (acados' `zl`/`Zl`, `zu`/`Zu`).
///
/// With `l1` above the side's multiplier in the hard problem, the soft problem has the hard
/// one's solution wherever the hard one is feasible (an exact penalty); `l2` alone moves the
/// solution by `λ/l2` into the violation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlackPenalty {
    /// Linear weight (`≥ 0`).
    pub l1: f64,
    /// Quadratic weight (`≥ 0`).
    pub l2: f64,
}

impl SlackPenalty {
    /// `l1·σ + ½·l2·σ²`.
    pub fn new(l1: f64, l2: f64) -> Self {
        Self { l1, l2 }
    }

    /// The penalty of a slack of `sigma`.
    pub fn cost(&self, sigma: f64) -> f64 {
        self.l1 * sigma + 0.5 * self.l2 * sigma * sigma
    }

    /// Whether both weights are finite and non-negative.
    pub fn is_valid(&self) -> bool {
        self.l1.is_finite() && self.l2.is_finite() && self.l1 >= 0.0 && self.l2 >= 0.0
    }
}

/// One general constraint of a stage, `lb ≤ c'x_k + d'u_k ≤ ub` (a row of `C_k x_k + D_k u_k`).
///
/// `±INFINITY` means no bound on that side, `lb = ub` an equality. A soft side allows a
/// violation `σ ≥ 0` at the price of its [`SlackPenalty`]: `c'x + d'u ≥ lb − σ_lb`,
/// `c'x + d'u ≤ ub + σ_ub`. At the terminal stage `d` must be zero; at stage 0, where `x_0` is
/// fixed, a row constrains `u_0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpRow<const NX: usize, const NU: usize> {
    /// The state coefficients `c`.
    pub c: SVector<f64, NX>,
    /// The input coefficients `d`.
    pub d: SVector<f64, NU>,
    /// Lower bound; `-INFINITY` = none.
    pub lb: f64,
    /// Upper bound; `INFINITY` = none.
    pub ub: f64,
    /// The lower side's slack penalty, `None` for a hard side.
    pub soft_lb: Option<SlackPenalty>,
    /// The upper side's slack penalty, `None` for a hard side.
    pub soft_ub: Option<SlackPenalty>,
}

impl<const NX: usize, const NU: usize> QpRow<NX, NU> {
    /// The hard row `lb ≤ c'x + d'u ≤ ub`.
    pub fn new(c: SVector<f64, NX>, d: SVector<f64, NU>, lb: f64, ub: f64) -> Self {
        Self {
            c,
            d,
            lb,
            ub,
            soft_lb: None,
            soft_ub: None,
        }
    }

    /// The bound `lb ≤ x_i ≤ ub` on one state as a row (soft with [`QpRow::soft`]: a soft state
    /// bound, acados' `idxsbx`).
    pub fn state(i: usize, lb: f64, ub: f64) -> Self {
        let c = SVector::from_fn(|j, _| f64::from(u8::from(i == j)));
        Self::new(c, SVector::zeros(), lb, ub)
    }

    /// The bound `lb ≤ u_i ≤ ub` on one input as a row (soft with [`QpRow::soft`]: acados'
    /// `idxsbu`).
    pub fn input(i: usize, lb: f64, ub: f64) -> Self {
        let d = SVector::from_fn(|j, _| f64::from(u8::from(i == j)));
        Self::new(SVector::zeros(), d, lb, ub)
    }

    /// The row with both sides soft at `penalty`.
    pub fn soft(mut self, penalty: SlackPenalty) -> Self {
        self.soft_lb = Some(penalty);
        self.soft_ub = Some(penalty);
        self
    }

    /// `c'x + d'u`.
    pub fn value(&self, x: &SVector<f64, NX>, u: &SVector<f64, NU>) -> f64 {
        self.c.dot(x) + self.d.dot(u)
    }
}

/// The optimal-control QP (see the [module docs](super) for the formulation and signs).
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQp<const NX: usize, const NU: usize> {
    /// The fixed initial state `x_0`.
    pub x0: SVector<f64, NX>,
    /// Stages `0..N-1`.
    pub stages: Vec<QpStage<NX, NU>>,
    /// Terminal stage `N`.
    pub terminal: QpTerminal<NX>,
    /// The general constraints of stages `0..=N` (`N + 1` entries, most often empty).
    pub rows: Vec<Vec<QpRow<NX, NU>>>,
}

fn check_finite<const R: usize, const C: usize>(
    m: &SMatrix<f64, R, C>,
    what: &'static str,
    stage: usize,
) -> Result<(), QpError> {
    if crate::finite::all_finite(m.as_slice()) {
        Ok(())
    } else {
        Err(QpError::NonFinite { what, stage })
    }
}

fn check_bounds<const D: usize>(
    lb: &SVector<f64, D>,
    ub: &SVector<f64, D>,
    what_lb: &'static str,
    what_ub: &'static str,
    stage: usize,
    index_offset: usize,
) -> Result<(), QpError> {
    for i in 0..D {
        let (l, u) = (lb[i], ub[i]);
        if l.is_nan() {
            return Err(QpError::NonFinite {
                what: what_lb,
                stage,
            });
        }
        if u.is_nan() {
            return Err(QpError::NonFinite {
                what: what_ub,
                stage,
            });
        }
        if l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return Err(QpError::InvalidBounds {
                stage,
                index: index_offset + i,
                lower: l,
                upper: u,
            });
        }
    }
    Ok(())
}

/// Rejects a row with non-finite coefficients, NaN or inconsistent bounds, a negative or
/// non-finite slack penalty, or (at the terminal stage) input coefficients.
pub(crate) fn check_row<const NX: usize, const NU: usize>(
    row: &QpRow<NX, NU>,
    stage: usize,
    index: usize,
    terminal: bool,
) -> Result<(), QpError> {
    let bad = |reason| {
        Err(QpError::InvalidRow {
            stage,
            index,
            reason,
        })
    };
    if !(crate::finite::all_finite(row.c.as_slice()) && crate::finite::all_finite(row.d.as_slice()))
    {
        return bad("non-finite coefficients");
    }
    if terminal && row.d.iter().any(|&v| v != 0.0) {
        return bad("input coefficients at the terminal stage, which has no input");
    }
    let (l, u) = (row.lb, row.ub);
    if l.is_nan() || u.is_nan() {
        return bad("a NaN bound");
    }
    if l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
        return bad("lower bound above the upper bound");
    }
    if ![row.soft_lb, row.soft_ub]
        .into_iter()
        .flatten()
        .all(|p| p.is_valid())
    {
        return bad("a slack penalty that is negative or not finite");
    }
    Ok(())
}

impl<const NX: usize, const NU: usize> OcpQp<NX, NU> {
    /// A QP of horizon `n` with all data zero and no bounds.
    pub fn new(n: usize) -> Self {
        Self {
            x0: SVector::zeros(),
            stages: vec![QpStage::default(); n],
            terminal: QpTerminal::default(),
            rows: vec![Vec::new(); n + 1],
        }
    }

    /// Whether any stage has a general constraint with a finite bound (a row without one, such
    /// as a model's row that is off, constrains nothing and is skipped by the checks that ask).
    pub fn has_rows(&self) -> bool {
        self.rows
            .iter()
            .flatten()
            .any(|r| r.lb.is_finite() || r.ub.is_finite())
    }

    /// The horizon `N` (number of stages with an input).
    pub fn horizon(&self) -> usize {
        self.stages.len()
    }

    /// Checks the data: every matrix and vector finite, bounds not NaN (but possibly infinite),
    /// no lower bound above its upper bound. The state bounds of stage 0 are ignored.
    /// Does not allocate.
    pub fn validate(&self) -> Result<(), QpError> {
        check_finite(&self.x0, "x0", 0)?;
        for (k, st) in self.stages.iter().enumerate() {
            check_finite(&st.a, "a", k)?;
            check_finite(&st.b, "b", k)?;
            check_finite(&st.c, "c", k)?;
            check_finite(&st.q, "q", k)?;
            check_finite(&st.s, "s", k)?;
            check_finite(&st.r, "r", k)?;
            check_finite(&st.qv, "qv", k)?;
            check_finite(&st.rv, "rv", k)?;
            if k > 0 {
                check_bounds(&st.x_lb, &st.x_ub, "x_lb", "x_ub", k, 0)?;
            }
            check_bounds(&st.u_lb, &st.u_ub, "u_lb", "u_ub", k, NX)?;
        }
        let n = self.horizon();
        let t = &self.terminal;
        check_finite(&t.q, "terminal q", n)?;
        check_finite(&t.qv, "terminal qv", n)?;
        check_bounds(&t.x_lb, &t.x_ub, "terminal x_lb", "terminal x_ub", n, 0)?;
        if self.rows.len() != n + 1 {
            return Err(QpError::HorizonMismatch {
                expected: n + 1,
                got: self.rows.len(),
            });
        }
        // Rows that are all off (no finite bound anywhere) are not read by the back ends.
        if self.has_rows() {
            for (k, rows) in self.rows.iter().enumerate() {
                for (i, row) in rows.iter().enumerate() {
                    check_row(row, k, i, k == n)?;
                }
            }
        }
        Ok(())
    }

    /// The objective value of `sol` (the constraints are not checked).
    pub fn objective(&self, sol: &QpSolution<NX, NU>) -> f64 {
        let mut f = 0.0;
        for (k, st) in self.stages.iter().enumerate() {
            let (Some(x), Some(u)) = (sol.x.get(k), sol.u.get(k)) else {
                return f64::NAN;
            };
            f += 0.5 * x.dot(&(st.q * x)) + u.dot(&(st.s * x)) + 0.5 * u.dot(&(st.r * u));
            f += st.qv.dot(x) + st.rv.dot(u);
        }
        let Some(xn) = sol.x.get(self.horizon()) else {
            return f64::NAN;
        };
        f += 0.5 * xn.dot(&(self.terminal.q * xn)) + self.terminal.qv.dot(xn);
        let rows_on = self.has_rows();
        for (rows, rs) in self.rows.iter().zip(&sol.rows).filter(|_| rows_on) {
            for (row, r) in rows.iter().zip(rs) {
                f += row.soft_lb.map_or(0.0, |p| p.cost(r.slack_lb));
                f += row.soft_ub.map_or(0.0, |p| p.cost(r.slack_ub));
            }
        }
        f
    }
}

/// Primal solution and multipliers of an [`OcpQp`] (signs as in the [module docs](super)).
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution<const NX: usize, const NU: usize> {
    /// States `x_0..x_N` (`N+1` entries, `x[0] = x0`).
    pub x: Vec<SVector<f64, NX>>,
    /// Inputs `u_0..u_{N-1}` (`N` entries).
    pub u: Vec<SVector<f64, NU>>,
    /// Multipliers of the dynamics `x_{k+1} = A_k x_k + B_k u_k + c_k` (`N` entries).
    pub pi: Vec<SVector<f64, NX>>,
    /// Multipliers of the input lower bounds (`N` entries, `>= 0`).
    pub lam_u_lb: Vec<SVector<f64, NU>>,
    /// Multipliers of the input upper bounds (`N` entries, `>= 0`).
    pub lam_u_ub: Vec<SVector<f64, NU>>,
    /// Multipliers of the state lower bounds (`N+1` entries, `>= 0`, entry 0 unused and zero).
    pub lam_x_lb: Vec<SVector<f64, NX>>,
    /// Multipliers of the state upper bounds (`N+1` entries, `>= 0`, entry 0 unused and zero).
    pub lam_x_ub: Vec<SVector<f64, NX>>,
    /// Multipliers and slacks of the general constraints (`N+1` entries, one per
    /// [`QpRow`] of the stage; the solvers shape it to the QP's rows).
    pub rows: Vec<Vec<RowSolution>>,
}

/// Multipliers and slacks of one [`QpRow`] (all `≥ 0`; zero for an infinite or hard side's
/// slack).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RowSolution {
    /// Multiplier of the lower side.
    pub lam_lb: f64,
    /// Multiplier of the upper side.
    pub lam_ub: f64,
    /// Slack (violation) of the lower side: `c'x + d'u ≥ lb − slack_lb`.
    pub slack_lb: f64,
    /// Slack (violation) of the upper side: `c'x + d'u ≤ ub + slack_ub`.
    pub slack_ub: f64,
}

impl<const NX: usize, const NU: usize> QpSolution<NX, NU> {
    /// An all-zero solution of horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            x: vec![SVector::zeros(); n + 1],
            u: vec![SVector::zeros(); n],
            pi: vec![SVector::zeros(); n],
            lam_u_lb: vec![SVector::zeros(); n],
            lam_u_ub: vec![SVector::zeros(); n],
            lam_x_lb: vec![SVector::zeros(); n + 1],
            lam_x_ub: vec![SVector::zeros(); n + 1],
            rows: vec![Vec::new(); n + 1],
        }
    }

    /// An all-zero solution shaped for `qp` (its horizon and rows).
    pub fn for_qp(qp: &OcpQp<NX, NU>) -> Self {
        let mut s = Self::new(qp.horizon());
        s.fit_rows(qp);
        s
    }

    /// Gives every stage as many [`RowSolution`]s as `qp` has rows there (new ones zero).
    /// Allocates only where a stage has more rows than this solution has held before.
    pub fn fit_rows(&mut self, qp: &OcpQp<NX, NU>) {
        self.rows.resize_with(qp.rows.len(), Vec::new);
        for (s, r) in self.rows.iter_mut().zip(&qp.rows) {
            s.resize(r.len(), RowSolution::default());
        }
    }

    /// Whether the rows have `qp`'s shape.
    pub fn fits_rows(&self, qp: &OcpQp<NX, NU>) -> bool {
        self.rows.len() == qp.rows.len()
            && self
                .rows
                .iter()
                .zip(&qp.rows)
                .all(|(s, r)| s.len() == r.len())
    }

    /// The horizon `N` of this solution (`u.len()`).
    pub fn horizon(&self) -> usize {
        self.u.len()
    }

    /// Whether every vector has the length horizon `n` requires.
    pub fn has_horizon(&self, n: usize) -> bool {
        self.x.len() == n + 1
            && self.u.len() == n
            && self.pi.len() == n
            && self.lam_u_lb.len() == n
            && self.lam_u_ub.len() == n
            && self.lam_x_lb.len() == n + 1
            && self.lam_x_ub.len() == n + 1
            && self.rows.len() == n + 1
    }

    /// Copies `other` into `self` without allocating (both of the same horizon; entries beyond
    /// the shorter of the two are left as they are).
    pub fn copy_from(&mut self, other: &Self) {
        fn copy<T: Copy>(a: &mut [T], b: &[T]) {
            let n = a.len().min(b.len());
            a[..n].copy_from_slice(&b[..n]);
        }
        copy(&mut self.x, &other.x);
        copy(&mut self.u, &other.u);
        copy(&mut self.pi, &other.pi);
        copy(&mut self.lam_u_lb, &other.lam_u_lb);
        copy(&mut self.lam_u_ub, &other.lam_u_ub);
        copy(&mut self.lam_x_lb, &other.lam_x_lb);
        copy(&mut self.lam_x_ub, &other.lam_x_ub);
        let n = self.rows.len().min(other.rows.len());
        for (a, b) in self.rows[..n].iter_mut().zip(&other.rows[..n]) {
            a.clone_from(b);
        }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        let fin = crate::finite::all_finite;
        self.x.iter().all(|v| fin(v.as_slice()))
            && self.u.iter().all(|v| fin(v.as_slice()))
            && self.pi.iter().all(|v| fin(v.as_slice()))
            && self.lam_u_lb.iter().all(|v| fin(v.as_slice()))
            && self.lam_u_ub.iter().all(|v| fin(v.as_slice()))
            && self.lam_x_lb.iter().all(|v| fin(v.as_slice()))
            && self.lam_x_ub.iter().all(|v| fin(v.as_slice()))
            && self.rows.iter().flatten().all(|r| {
                r.lam_lb.is_finite()
                    && r.lam_ub.is_finite()
                    && r.slack_lb.is_finite()
                    && r.slack_ub.is_finite()
            })
    }
}
