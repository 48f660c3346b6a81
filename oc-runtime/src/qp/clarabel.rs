//! The generic back end: the QP assembled as a sparse conic problem for clarabel.
//!
//! Decision vector, stage-interleaved: `[x_0; u_0; x_1; u_1; …; x_{N-1}; u_{N-1}; x_N]`.
//! Constraints `A z + s = b`:
//!
//! - zero cone: `x_0 = x0`, then per stage `A_k x_k + B_k u_k − x_{k+1} = −c_k`;
//! - nonnegative cone: one row per finite bound, `z_i + s = ub_i` or `−z_i + s = −lb_i`; one
//!   per finite side of a general constraint, `±(c'x_k + d'u_k) − σ + s = ±bound` (the side's
//!   sign: − lower, + upper), where a soft side's violation `σ` is a decision variable after the
//!   stages, with its penalty in the objective and a row `−σ + s = 0`, and a hard side has none.
//!
//! clarabel's dual `y` enters its Lagrangian as `+ y'(A z − b)`, so the dynamics rows' duals are
//! exactly `pi_k` of the [module convention](super), and the bound rows' duals are the bound
//! multipliers. Clarabel 0.11 has no warm start; a new solver is set up for every solve.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

pub use super::clarabel_settings::ClarabelQpSettings;
use super::{KktResiduals, KktTolerances, OcpQp, QpError, QpInfo, QpSolution, QpSolver, QpStatus};

/// Which multiplier a bound row of the sparse problem belongs to.
#[derive(Debug, Clone, Copy)]
enum BoundRow {
    XLb(usize, usize),
    XUb(usize, usize),
    ULb(usize, usize),
    UUb(usize, usize),
    /// Side `j` (0 lower, 1 upper) of general constraint `i` at stage `k`.
    Row(usize, usize, usize),
    /// The non-negativity of a soft side's violation.
    Slack,
}

/// The clarabel back end for horizon `N`, `NX` states and `NU` inputs.
pub struct ClarabelQpSolver<const NX: usize, const NU: usize> {
    n: usize,
    settings: ClarabelQpSettings,
}

impl<const NX: usize, const NU: usize> ClarabelQpSolver<NX, NU> {
    /// A solver for horizon `n`.
    pub fn new(n: usize, settings: ClarabelQpSettings) -> Self {
        Self { n, settings }
    }

    /// The settings.
    pub fn settings(&self) -> &ClarabelQpSettings {
        &self.settings
    }

    /// The settings, to change between solves.
    pub fn settings_mut(&mut self) -> &mut ClarabelQpSettings {
        &mut self.settings
    }

    const fn ix(k: usize) -> usize {
        k * (NX + NU)
    }

    const fn iu(k: usize) -> usize {
        k * (NX + NU) + NX
    }

    fn clarabel_settings(&self) -> DefaultSettings<f64> {
        let s = self.settings;
        DefaultSettings::<f64> {
            max_iter: u32::try_from(s.max_iter).unwrap_or(u32::MAX),
            verbose: s.verbose,
            tol_gap_abs: s.tol.comp,
            tol_gap_rel: s.tol.comp,
            tol_feas: s.tol.stat.min(s.tol.eq).min(s.tol.ineq),
            ..DefaultSettings::default()
        }
    }
}

/// Appends the upper triangle of the symmetric part of a `D×D` block at `(off, off)`.
fn push_sym_upper<const D: usize>(
    m: &nalgebra::SMatrix<f64, D, D>,
    off: usize,
    trip: &mut Triplets,
) {
    for j in 0..D {
        for i in 0..=j {
            trip.0.push(off + i);
            trip.1.push(off + j);
            trip.2.push(0.5 * (m[(i, j)] + m[(j, i)]));
        }
    }
}

impl<const NX: usize, const NU: usize> QpSolver<NX, NU> for ClarabelQpSolver<NX, NU> {
    fn solve(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        let n = self.n;
        if qp.horizon() != n {
            return Err(QpError::HorizonMismatch {
                expected: n,
                got: qp.horizon(),
            });
        }
        if !sol.has_horizon(n) {
            return Err(QpError::HorizonMismatch {
                expected: n,
                got: sol.horizon(),
            });
        }
        qp.validate()?;
        let settings = self.clarabel_settings();

        let nz = n * (NX + NU) + NX;
        // Objective.
        let mut p: Triplets = (Vec::new(), Vec::new(), Vec::new());
        let mut q = vec![0.0; nz];
        for (k, st) in qp.stages.iter().enumerate() {
            let (ix, iu) = (Self::ix(k), Self::iu(k));
            push_sym_upper(&st.q, ix, &mut p);
            for i in 0..NX {
                for j in 0..NU {
                    p.0.push(ix + i);
                    p.1.push(iu + j);
                    p.2.push(st.s[(j, i)]);
                }
            }
            push_sym_upper(&st.r, iu, &mut p);
            q[ix..ix + NX].copy_from_slice(st.qv.as_slice());
            q[iu..iu + NU].copy_from_slice(st.rv.as_slice());
        }
        push_sym_upper(&qp.terminal.q, Self::ix(n), &mut p);
        q[Self::ix(n)..].copy_from_slice(qp.terminal.qv.as_slice());

        // Equalities: x_0 = x0, then the dynamics.
        let mut a: Triplets = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        for i in 0..NX {
            a.0.push(i);
            a.1.push(i);
            a.2.push(1.0);
            b.push(qp.x0[i]);
        }
        for (k, st) in qp.stages.iter().enumerate() {
            let row = NX * (k + 1);
            for i in 0..NX {
                for j in 0..NX {
                    a.0.push(row + i);
                    a.1.push(Self::ix(k) + j);
                    a.2.push(st.a[(i, j)]);
                }
                for j in 0..NU {
                    a.0.push(row + i);
                    a.1.push(Self::iu(k) + j);
                    a.2.push(st.b[(i, j)]);
                }
                a.0.push(row + i);
                a.1.push(Self::ix(k + 1) + i);
                a.2.push(-1.0);
                b.push(-st.c[i]);
            }
        }
        let n_eq = b.len();
        // Finite bounds.
        let mut rows = Vec::new();
        // The soft sides' violations: `(stage, row, side, column)`.
        let mut slacks: Vec<(usize, usize, usize, usize)> = Vec::new();
        let mut cols = nz;
        let mut push_bound = |col: usize, sign: f64, rhs: f64, which: BoundRow| {
            a.0.push(b.len());
            a.1.push(col);
            a.2.push(sign);
            b.push(rhs);
            rows.push(which);
        };
        for k in 0..=n {
            let (x_lb, x_ub) = if k < n {
                (&qp.stages[k].x_lb, &qp.stages[k].x_ub)
            } else {
                (&qp.terminal.x_lb, &qp.terminal.x_ub)
            };
            if k > 0 {
                for i in 0..NX {
                    if x_lb[i].is_finite() {
                        push_bound(Self::ix(k) + i, -1.0, -x_lb[i], BoundRow::XLb(k, i));
                    }
                    if x_ub[i].is_finite() {
                        push_bound(Self::ix(k) + i, 1.0, x_ub[i], BoundRow::XUb(k, i));
                    }
                }
            }
            if k < n {
                let st = &qp.stages[k];
                for i in 0..NU {
                    if st.u_lb[i].is_finite() {
                        push_bound(Self::iu(k) + i, -1.0, -st.u_lb[i], BoundRow::ULb(k, i));
                    }
                    if st.u_ub[i].is_finite() {
                        push_bound(Self::iu(k) + i, 1.0, st.u_ub[i], BoundRow::UUb(k, i));
                    }
                }
            }
        }
        for (k, stage_rows) in qp.rows.iter().enumerate() {
            for (i, row) in stage_rows.iter().enumerate() {
                let sides = [(-1.0, row.lb, row.soft_lb), (1.0, row.ub, row.soft_ub)];
                for (j, &(sign, bound, soft)) in sides.iter().enumerate() {
                    if !bound.is_finite() {
                        continue;
                    }
                    let r = b.len();
                    for (col, &v) in row.c.iter().enumerate() {
                        if v != 0.0 {
                            a.0.push(r);
                            a.1.push(Self::ix(k) + col);
                            a.2.push(sign * v);
                        }
                    }
                    if k < n {
                        for (col, &v) in row.d.iter().enumerate() {
                            if v != 0.0 {
                                a.0.push(r);
                                a.1.push(Self::iu(k) + col);
                                a.2.push(sign * v);
                            }
                        }
                    }
                    b.push(sign * bound);
                    rows.push(BoundRow::Row(k, i, j));
                    if let Some(pen) = soft {
                        let col = cols;
                        cols += 1;
                        a.0.push(r);
                        a.1.push(col);
                        a.2.push(-1.0);
                        a.0.push(b.len());
                        a.1.push(col);
                        a.2.push(-1.0);
                        b.push(0.0);
                        rows.push(BoundRow::Slack);
                        p.0.push(col);
                        p.1.push(col);
                        p.2.push(pen.l2);
                        q.push(pen.l1);
                        slacks.push((k, i, j, col));
                    }
                }
            }
        }
        let cs = solve_sparse(cols, p, &q, a, &b, n_eq, settings)?;
        let status = cs.status;
        let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
        let get = |v: &[f64], i: usize| v.get(i).copied().map_or(0.0, fin);

        for k in 0..=n {
            for i in 0..NX {
                sol.x[k][i] = get(&cs.x, Self::ix(k) + i);
            }
            sol.lam_x_lb[k].fill(0.0);
            sol.lam_x_ub[k].fill(0.0);
            if k < n {
                for i in 0..NU {
                    sol.u[k][i] = get(&cs.x, Self::iu(k) + i);
                }
                for i in 0..NX {
                    sol.pi[k][i] = get(&cs.z, NX * (k + 1) + i);
                }
                sol.lam_u_lb[k].fill(0.0);
                sol.lam_u_ub[k].fill(0.0);
            }
        }
        sol.fit_rows(qp);
        for r in sol.rows.iter_mut().flatten() {
            *r = Default::default();
        }
        for (r, which) in rows.iter().enumerate() {
            let y = get(&cs.z, n_eq + r).max(0.0);
            match *which {
                BoundRow::XLb(k, i) => sol.lam_x_lb[k][i] = y,
                BoundRow::XUb(k, i) => sol.lam_x_ub[k][i] = y,
                BoundRow::ULb(k, i) => sol.lam_u_lb[k][i] = y,
                BoundRow::UUb(k, i) => sol.lam_u_ub[k][i] = y,
                BoundRow::Row(k, i, 0) => sol.rows[k][i].lam_lb = y,
                BoundRow::Row(k, i, _) => sol.rows[k][i].lam_ub = y,
                BoundRow::Slack => {}
            }
        }
        for &(k, i, j, col) in &slacks {
            let sigma = get(&cs.x, col).max(0.0);
            if j == 0 {
                sol.rows[k][i].slack_lb = sigma;
            } else {
                sol.rows[k][i].slack_ub = sigma;
            }
        }

        Ok(QpInfo {
            status,
            iterations: cs.iterations,
            kkt: KktResiduals {
                stat: fin(cs.r_dual),
                eq: cs.res_eq,
                ineq: cs.res_ineq,
                comp: cs.res_comp,
            },
            objective: qp.objective(sol),
            active_set_guess: false,
        })
    }

    fn set_tolerances(&mut self, tol: KktTolerances) {
        self.settings.tol = tol;
    }

    fn horizon(&self) -> usize {
        self.n
    }
}

/// What [`solve_sparse`] returns: clarabel's solution and the residuals of the sparse problem.
struct SparseSolution {
    status: QpStatus,
    x: Vec<f64>,
    z: Vec<f64>,
    iterations: usize,
    r_dual: f64,
    res_eq: f64,
    res_ineq: f64,
    res_comp: f64,
}

/// Triplets `(rows, columns, values)` of a sparse matrix.
type Triplets = (Vec<usize>, Vec<usize>, Vec<f64>);

/// Solves `min ½ z'Pz + q'z` s.t. `A z + s = b`, `s` in the zero cone for the first `n_eq` rows
/// and in the nonnegative cone for the rest (`P` upper triangle, `nz` columns).
///
/// Not generic, and never inlined, on purpose: every call of clarabel is here, so clarabel's
/// solver (generic over its float type) is compiled once, with oc-runtime. Called from the
/// generic back end directly, it was compiled again in every crate that instantiates a solver:
/// about 200 KB of code optimised again after each edit of a model.
#[inline(never)]
fn solve_sparse(
    nz: usize,
    p: Triplets,
    q: &[f64],
    a: Triplets,
    b: &[f64],
    n_eq: usize,
    settings: DefaultSettings<f64>,
) -> Result<SparseSolution, QpError> {
    let m = b.len();
    let p = CscMatrix::new_from_triplets(nz, nz, p.0, p.1, p.2);
    let amat = CscMatrix::new_from_triplets(m, nz, a.0, a.1, a.2);
    let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(n_eq)];
    if m > n_eq {
        cones.push(NonnegativeConeT(m - n_eq));
    }
    let mut solver = DefaultSolver::new(&p, q, &amat, b, &cones, settings)
        .map_err(|e| QpError::Backend(format!("clarabel setup: {e}")))?;
    solver.solve();
    let cs = &mut solver.solution;
    let status = match cs.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            QpStatus::PrimalInfeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            QpStatus::DualInfeasible
        }
        SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
        _ => QpStatus::NumericalFailure,
    };
    let (res_eq, res_ineq, res_comp) = bound_residuals(&amat, b, n_eq, &cs.x, &cs.z);
    let (iterations, r_dual) = (cs.iterations as usize, cs.r_dual);
    Ok(SparseSolution {
        status,
        iterations,
        r_dual,
        x: std::mem::take(&mut cs.x),
        z: std::mem::take(&mut cs.z),
        res_eq,
        res_ineq,
        res_comp,
    })
}

/// `(‖A_eq z − b_eq‖∞, ‖max(A_in z − b_in, 0)‖∞, max |y_i (b − A z)_i|)` of the sparse problem.
fn bound_residuals(
    a: &CscMatrix<f64>,
    b: &[f64],
    n_eq: usize,
    x: &[f64],
    y: &[f64],
) -> (f64, f64, f64) {
    let mut ax = vec![0.0; b.len()];
    for (col, xc) in x.iter().enumerate().take(a.n) {
        for idx in a.colptr[col]..a.colptr[col + 1] {
            ax[a.rowval[idx]] += a.nzval[idx] * xc;
        }
    }
    let (mut eq, mut ineq, mut comp) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (i, (axi, bi)) in ax.iter().zip(b).enumerate() {
        let r = axi - bi;
        if i < n_eq {
            eq = eq.max(r.abs());
        } else {
            ineq = ineq.max(r.max(0.0));
            comp = comp.max((y.get(i).copied().unwrap_or(0.0) * r).abs());
        }
    }
    (eq, ineq, comp)
}
