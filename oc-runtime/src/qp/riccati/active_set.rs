//! The active-set guess of the Riccati back end (see the module docs of [`super`]): the input
//! bounds active in the warm start held as equalities, one Riccati factorisation and solve,
//! and up to [`RiccatiSettings::guess_rounds`](super::RiccatiSettings::guess_rounds) − 1
//! primal–dual active-set corrections, accepted only if the point meets every KKT condition to
//! the absolute tolerances.

use super::factor::{self, FixedInputs};
use super::kernels;
use super::variables::BoxVars;
use super::{info, RiccatiSolver};
use crate::qp::{OcpQp, QpInfo, QpSolution, QpStatus};

impl<const NX: usize, const NU: usize> RiccatiSolver<NX, NU> {
    /// Sets `self.fixed` to the active set of the warm start in `sol` (the input bounds with a
    /// positive multiplier); `false` if the guess holds a state bound or a general constraint
    /// (not tried).
    pub(super) fn guess_active_set(&mut self, sol: &QpSolution<NX, NU>) -> bool {
        let n = self.n;
        let threshold = self.settings.active_multiplier;
        let active = |l: f64| l > threshold;
        self.rows_declined = !self.rows.inactive_in(sol, threshold);
        if self.rows_declined {
            return false;
        }
        for k in 1..=n {
            if self.bx[k].active
                && (sol.lam_x_lb[k].iter().any(|&l| active(l))
                    || sol.lam_x_ub[k].iter().any(|&l| active(l)))
            {
                return false;
            }
        }
        for k in 0..n {
            let (b, f) = (&self.bu[k], &mut self.fixed[k]);
            *f = FixedInputs::none();
            for i in 0..NU {
                if b.m_lb[i] > 0.0 && active(sol.lam_u_lb[k][i]) {
                    f.fix(i, b.lb[i]);
                } else if b.m_ub[i] > 0.0 && active(sol.lam_u_ub[k][i]) {
                    f.fix(i, b.ub[i]);
                }
            }
        }
        true
    }

    /// The active set of the warm start in `sol`, held as equalities and corrected by up to
    /// [`RiccatiSettings::guess_rounds`](super::RiccatiSettings::guess_rounds) − 1 primal–dual active-set updates. Returns the solution's statistics
    /// if a round satisfies the KKT conditions, else `None` with `sol` untouched.
    pub(super) fn solve_on_guessed_active_set(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
        m: usize,
    ) -> Option<QpInfo> {
        if !self.guess_active_set(sol) {
            return None;
        }
        let reg = self.factorize_on_active_set(qp, factor::ALL)?;
        self.active_set_rounds(qp, sol, m, reg)
    }

    /// The rounds of [`RiccatiSolver::solve_on_guessed_active_set`] once `self.fixed` is
    /// factorised (with regularisation `reg`).
    pub(super) fn active_set_rounds(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
        m: usize,
        mut reg: f64,
    ) -> Option<QpInfo> {
        let mut rounds = 0;
        loop {
            rounds += 1;
            self.solve_on_active_set(qp);
            // Violated bounds and wrong-signed multipliers become residuals the check sees.
            for v in self.it.iter_mut() {
                v.bx.clamp_nonnegative();
                v.bu.clamp_nonnegative();
            }
            self.rows.clamp_nonnegative();
            let nr = self.residuals(qp, m);
            if nr.absolute_ratio(&self.settings.tol) <= 1.0 {
                self.last_reg = reg;
                self.write_solution(sol);
                return Some(info(QpStatus::Solved, rounds, &nr, qp.objective(sol), true));
            }
            if rounds == self.settings.guess_rounds {
                return None;
            }
            let changed = self.update_active_set()?;
            reg = self.factorize_on_active_set(qp, changed)?;
        }
    }

    /// The Riccati factorisation of the QP with the inputs of `self.fixed` held (no bound
    /// terms: the Hessian at the zero point). It does not depend on `qp.x0`. `changed`: the
    /// last stage whose held inputs changed since the last factorisation of this QP
    /// ([`factor::ALL`] for a new one; see [`factor::factorize`]). Returns the regularisation
    /// used.
    pub(super) fn factorize_on_active_set(
        &mut self,
        qp: &OcpQp<NX, NU>,
        changed: usize,
    ) -> Option<f64> {
        for h in self.rhs.iter_mut() {
            h.dx = nalgebra::SVector::zeros();
            h.du = nalgebra::SVector::zeros();
        }
        factor::factorize(
            qp,
            &self.data,
            &self.rhs,
            self.settings.reg,
            self.settings.max_reg,
            Some(&self.fixed),
            None,
            &mut self.fac,
            changed,
        )
        .ok()
    }

    /// The solve of the factorised equality-constrained QP: the Newton step from the zero
    /// point (where no bound holds any force) solves it exactly. Leaves the point in
    /// `self.it`: slacks from the primal point, and the held bounds' multipliers from
    /// stationarity (`stat_u = … + lam_ub − lam_lb`), both unclamped.
    fn solve_on_active_set(&mut self, qp: &OcpQp<NX, NU>) {
        let n = self.n;
        for (k, v) in self.it.iter_mut().enumerate() {
            v.x = if k == 0 {
                qp.x0
            } else {
                nalgebra::SVector::zeros()
            };
            v.u = nalgebra::SVector::zeros();
            v.pi = nalgebra::SVector::zeros();
            v.bx = BoxVars::unit();
            v.bu = BoxVars::unit();
        }
        // The Newton system at the zero point: the QP's own gradients and dynamics offsets (its
        // residuals there).
        for (k, h) in self.rhs.iter_mut().enumerate() {
            if k < n {
                let st = &qp.stages[k];
                h.gx = if k == 0 {
                    nalgebra::SVector::zeros()
                } else {
                    st.qv
                };
                h.gu = st.rv;
                h.c = st.c;
                if k == 0 {
                    h.gu += st.s * qp.x0;
                    h.c += st.a * qp.x0;
                }
            } else {
                h.gx = if n > 0 {
                    qp.terminal.qv
                } else {
                    nalgebra::SVector::zeros()
                };
                h.gu = nalgebra::SVector::zeros();
                h.c = nalgebra::SVector::zeros();
            }
        }
        factor::solve(qp, &self.data, &self.rhs, &mut self.fac, &mut self.step);
        for (k, (v, d)) in self.it.iter_mut().zip(&self.step).enumerate() {
            if k > 0 {
                v.x += d.x;
            }
            v.u += d.u;
            if let Some(f) = self.fixed.get(k).filter(|f| f.any) {
                // Exactly on the bound (the regularisation of `Luu` perturbs it by ~1e-12).
                v.u = v.u.component_mul(&f.free()) + f.value.component_mul(&f.mask);
            }
            v.pi += d.pi;
            v.bx.set_slacks(&v.x, &self.bx[k]);
            v.bu.set_slacks(&v.u, &self.bu[k]);
        }
        let rows = super::rows_of(qp, &self.local_rows, self.use_local);
        self.rows.set_from_primal(rows, &self.it);
        for k in 0..n {
            let f = &self.fixed[k];
            if !f.any {
                continue;
            }
            // Stationarity without bound forces, `R u + S x + B'π + r` (only where it is needed).
            let (st, it) = (&qp.stages[k], &self.it[k]);
            let mut stat_u = st.rv + st.r * it.u + st.s * it.x;
            kernels::gemm_acc(&mut stat_u, &self.data[k].bt, &it.pi);
            let (v, b) = (&mut self.it[k].bu, &self.bu[k]);
            for i in 0..NU {
                if f.mask[i] == 0.0 {
                    continue;
                }
                let stat = stat_u[i];
                let at_lb = b.m_lb[i] > 0.0 && f.value[i] == b.lb[i];
                let at_ub = b.m_ub[i] > 0.0 && f.value[i] == b.ub[i];
                // An equality bound (`lb = ub`) takes the force on the side its sign asks for.
                if at_lb && (stat >= 0.0 || !at_ub) {
                    v.lam_lb[i] = stat;
                    v.s_lb[i] = 0.0;
                } else {
                    v.lam_ub[i] = -stat;
                    v.s_ub[i] = 0.0;
                }
            }
        }
    }

    /// The primal–dual active-set update from the last point, after the clamp and with its
    /// residuals: a held bound whose multiplier came out negative (clamped to 0, leaving a
    /// stationarity residual) is released, a free input beyond a bound is held there. Returns
    /// the last stage whose held inputs changed, `None` if none did.
    fn update_active_set(&mut self) -> Option<usize> {
        let (tol_lam, tol_s) = (self.settings.tol.stat, self.settings.tol.ineq);
        let mut changed = None;
        for k in 0..self.n {
            let (v, r, b, f) = (&self.it[k], &self.res[k], &self.bu[k], &mut self.fixed[k]);
            for i in 0..NU {
                if f.mask[i] > 0.0 {
                    let at_lb = f.value[i] == b.lb[i] && b.m_lb[i] > 0.0;
                    let lam = if at_lb {
                        v.bu.lam_lb[i]
                    } else {
                        v.bu.lam_ub[i]
                    };
                    let wrong_sign = lam == 0.0 && r.stat_u[i].abs() > tol_lam;
                    if wrong_sign {
                        f.release(i);
                        changed = Some(k);
                    }
                } else if b.m_lb[i] > 0.0 && v.u[i] < b.lb[i] - tol_s {
                    f.fix(i, b.lb[i]);
                    changed = Some(k);
                } else if b.m_ub[i] > 0.0 && v.u[i] > b.ub[i] + tol_s {
                    f.fix(i, b.ub[i]);
                    changed = Some(k);
                }
            }
        }
        changed
    }
}
