//! The structure-exploiting back end: a primal–dual interior-point method (Mehrotra
//! predictor–corrector) whose Newton step is a backward Riccati recursion and a forward rollout
//! over the stages, `O(N (nx+nu)^3)` per iteration.
//!
//! Only finite bounds become inequalities, each with a slack `s >= 0` and a multiplier
//! `lam >= 0` (`z − ub + s = 0`, `lb − z + s = 0`). Every iteration
//!
//! 1. computes the KKT residuals (`residuals.rs`) and `μ = lam's / m`, and stops if all are
//!    below the tolerances;
//! 2. condenses the bounds into the Hessian diagonal and gradient and factorises the Newton
//!    system by the Riccati recursion (`factor.rs`);
//! 3. solves for the affine (predictor) step, takes its step length and `μ_aff`, and sets the
//!    centring `σ = (μ_aff/μ)^3`;
//! 4. solves for the combined step with the Mehrotra correction, reusing the factorisation;
//! 5. takes the largest step that keeps `s, lam > 0` (fraction to the boundary 0.995).
//!
//! With [`RiccatiSettings::active_set_guess`], a solve first tries the active set of the warm
//! start: the input bounds whose multipliers in the guess are positive are held as equalities,
//! the rest are dropped, and one Riccati factorisation and solve give the primal point and, by
//! stationarity, the multipliers of the held bounds. If that point satisfies every KKT condition
//! to the tolerances (bounds, signs of the multipliers, stationarity, complementarity), it is
//! the solution; otherwise the interior-point loop runs from a cold start (the warm start's
//! active set was wrong, and pushed into the interior it is a worse start than the cold one).
//! Successive MPC problems mostly share their active set, so this replaces ~4 interior-point
//! iterations by the cost of about one.
//!
//! All workspace is sized in [`RiccatiSolver::new`]; [`QpSolver::solve`] does not allocate.

mod active_set;
pub(crate) mod factor;
mod inertia;
mod infeasibility;
pub(crate) mod kernels;
pub(crate) mod residuals;
mod rows;
pub(crate) mod variables;

use self::factor::{FixedInputs, NewtonStage, StageData, StageFactor};
pub use self::inertia::ReducedHessianCheck;
use self::residuals::{DataScale, ResNorms, StageRes};
use self::rows::Rows;
use self::variables::{BoxData, StageVars};

use super::{
    Convexity, KktResiduals, KktTolerances, OcpQp, QpError, QpInfo, QpRow, QpSolution, QpSolver,
    QpStatus,
};

/// The rows the interior point works with: the QP's, or the local copy (the QP's and the pinned
/// box components; none when every row is off).
fn rows_of<'a, const NX: usize, const NU: usize>(
    qp: &'a OcpQp<NX, NU>,
    local: &'a [Vec<QpRow<NX, NU>>],
    use_local: bool,
) -> &'a [Vec<QpRow<NX, NU>>] {
    if use_local {
        local
    } else {
        &qp.rows
    }
}

/// The state-box components of `qp` (stages 1..=N) with a finite `lb = ub`, per stage into
/// `pins`; whether there is one. (An input pinned by its box is left to the box and the
/// active-set guess, which holds it exactly: no recursion passes through it.) Allocates only
/// the first time a stage has a pin.
fn pins_of<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    pins: &mut [Vec<(bool, usize)>],
) -> bool {
    let n = qp.horizon();
    let mut any = false;
    for (k, p) in pins.iter_mut().enumerate() {
        p.clear();
        let pinned = |l: f64, u: f64| l == u && l.is_finite();
        if k > 0 {
            let (lb, ub) = if k < n {
                (&qp.stages[k].x_lb, &qp.stages[k].x_ub)
            } else {
                (&qp.terminal.x_lb, &qp.terminal.x_ub)
            };
            for i in 0..NX {
                if pinned(lb[i], ub[i]) {
                    p.push((true, i));
                }
            }
        }
        any |= !p.is_empty();
    }
    any
}

/// Options of [`RiccatiSolver`]. The defaults of the interior-point parameters are what the
/// random QPs of `oc-runtime/tests/` and the BlueROV2 problems were measured with
/// (docs/solver.md, "The Riccati back end").
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RiccatiSettings {
    /// Tolerances on the infinity norms of stationarity, the dynamics residual and the bound
    /// residual, and on the largest complementarity product `λ_i s_i` (absolute first, then
    /// relative to the data once the iterates stagnate).
    pub tol: KktTolerances,
    /// Maximum number of interior-point iterations.
    pub max_iter: usize,
    /// Start from the primal–dual guess passed in the solution (pushed into the interior)
    /// instead of a cold start. With [`RiccatiSettings::active_set_guess`] the guess is used for
    /// the active set instead, and if that does not hold the interior point starts cold.
    pub warm_start: bool,
    /// Try the active set of the guess in the solution first (see the module docs); a guess
    /// with an active state bound is not tried, and one with an active general constraint
    /// neither (the interior point then starts from the warm start).
    pub active_set_guess: bool,
    /// Regularisation added to the diagonal of every reduced input Hessian `R + B'PB` (in the
    /// interior-point iterations at least [`RiccatiSettings::newton_prox`]); raised
    /// automatically (up to [`RiccatiSettings::max_reg`]) if a Cholesky factorisation fails.
    pub reg: f64,
    /// Largest regularisation tried before a factorisation fails, relative to `1 + max |diag|`.
    pub max_reg: f64,
    /// Smallest regularisation of the interior-point Newton matrix (a proximal term, as OSQP's
    /// `σ`): the residuals stay exact, but a Newton step along an input with near-zero curvature
    /// stays bounded. Fitted on the BlueROV2 (Table II's input weights in newtons, 4.4e-6).
    pub newton_prox: f64,
    /// Fraction to the boundary `τ` of every step. In `(0, 1)`.
    pub fraction_to_boundary: f64,
    /// How far a warm start is pushed into the interior (slacks and multipliers at least this).
    pub warm_push: f64,
    /// The complementarity of a cold start relative to the size of the Hessian and gradient:
    /// multipliers `μ_0 / s` make the barrier's curvature comparable to the QP's, so first
    /// steps are not cut short in narrow boxes.
    pub cold_mu: f64,
    /// Smallest centring target `σμ`, relative to `tol.comp` (tiny slacks make the condensed
    /// Hessian ill-conditioned).
    pub mu_floor: f64,
    /// A step shorter than this counts as stalled ...
    pub stall_step: f64,
    /// ... and this many stalled iterations in a row end the solve.
    pub stall_iters: usize,
    /// The relative tolerances end a solve once an iteration has not reduced the largest
    /// absolute residual ratio below this fraction of its value two iterations before.
    pub stagnation: f64,
    /// Multipliers above this (relative to the gradients) while the primal residual is not met:
    /// primal infeasible, if a Farkas certificate confirms it.
    pub infeasible_multiplier: f64,
    /// Primal iterates above this: unbounded (dual infeasible).
    pub unbounded_iterate: f64,
    /// A bound multiplier above this in the warm start puts the bound in the guessed active set.
    pub active_multiplier: f64,
    /// Equality-constrained solves the active-set guess may take (the guess and its primal–dual
    /// corrections) before the interior-point method takes over; each costs one
    /// factorisation. Fitted on the BlueROV2 (the full SQP's QPs from far starts).
    pub guess_rounds: usize,
    /// The dual regularisation `δ` of the hard equality rows (`lb = ub`): their Newton rows
    /// get the weight `1/δ`, and each step leaves a residual of `δ` times the multiplier's
    /// step (the module `rows`).
    pub equality_reg: f64,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        Self {
            tol: KktTolerances::uniform(1e-8),
            max_iter: 50,
            warm_start: false,
            active_set_guess: false,
            reg: 1e-12,
            max_reg: 1e-4,
            newton_prox: 1e-6,
            fraction_to_boundary: 0.995,
            warm_push: 1e-2,
            cold_mu: 1e2,
            mu_floor: 0.1,
            stall_step: 1e-8,
            stall_iters: 3,
            stagnation: 0.5,
            infeasible_multiplier: 1e10,
            unbounded_iterate: 1e12,
            active_multiplier: 1e-6,
            guess_rounds: 12,
            equality_reg: 1e-9,
        }
    }
}

impl RiccatiSettings {
    /// Rejects settings that cannot work; the message names the setting.
    pub fn validate(&self) -> Result<(), &'static str> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !self.tol.is_valid() {
            return Err("the Riccati tolerances must be finite and positive");
        }
        if self.max_iter == 0 {
            return Err("the Riccati iteration limit must be at least 1");
        }
        if !(non_negative(self.reg) && positive(self.max_reg) && non_negative(self.newton_prox)) {
            return Err("reg, max_reg and newton_prox must be finite and non-negative");
        }
        if !(self.fraction_to_boundary > 0.0 && self.fraction_to_boundary < 1.0) {
            return Err("fraction_to_boundary must lie in (0, 1)");
        }
        if !(positive(self.warm_push) && positive(self.cold_mu) && non_negative(self.mu_floor)) {
            return Err("warm_push and cold_mu must be positive, mu_floor non-negative");
        }
        if !(non_negative(self.stall_step) && self.stall_iters >= 1) {
            return Err("stall_step must be non-negative and stall_iters at least 1");
        }
        if !(self.stagnation > 0.0 && self.stagnation <= 1.0) {
            return Err("stagnation must lie in (0, 1]");
        }
        if !(positive(self.infeasible_multiplier) && positive(self.unbounded_iterate)) {
            return Err("infeasible_multiplier and unbounded_iterate must be positive");
        }
        if !(positive(self.equality_reg) && self.equality_reg <= 1e-3) {
            return Err("equality_reg must lie in (0, 1e-3]");
        }
        if !(non_negative(self.active_multiplier) && self.guess_rounds >= 1) {
            return Err("active_multiplier must be non-negative and guess_rounds at least 1");
        }
        Ok(())
    }
}

/// The Riccati interior-point QP solver for horizon `N`, `NX` states and `NU` inputs.
pub struct RiccatiSolver<const NX: usize, const NU: usize> {
    n: usize,
    settings: RiccatiSettings,
    bx: Vec<BoxData<NX>>,
    bu: Vec<BoxData<NU>>,
    it: Vec<StageVars<NX, NU>>,
    aff: Vec<StageVars<NX, NU>>,
    step: Vec<StageVars<NX, NU>>,
    res: Vec<StageRes<NX, NU>>,
    rhs: Vec<NewtonStage<NX, NU>>,
    fac: Vec<StageFactor<NX, NU>>,
    data: Vec<StageData<NX, NU>>,
    fixed: Vec<FixedInputs<NU>>,
    /// The general constraints and their slacks and multipliers.
    rows: Rows,
    /// Whether the last active-set guess was declined because a row is active in the warm
    /// start (then the interior point starts from the warm start).
    rows_declined: bool,
    /// With a state-box component pinned (`lb = ub`): the QP's rows followed, per stage, by the
    /// pinned components as unit equality rows (the box itself leaves them out), and which
    /// component each of those is (`(true, i)`: state `i`; inputs are not pinned).
    local_rows: Vec<Vec<QpRow<NX, NU>>>,
    /// Whether the interior point takes `local_rows` instead of the QP's rows: with pinned
    /// components, or with no row of a finite bound (a model's rows that are off; then
    /// `local_rows` are empty and the rows' multipliers zero).
    use_local: bool,
    pins: Vec<Vec<(bool, usize)>>,
    /// Whether any component is pinned (then `local_rows` holds them after the QP's rows).
    pinned: bool,
    last_reg: f64,
    /// The sizes of the QP's data that scale the tolerances (reset with the bounds, computed
    /// when first needed).
    scale: Option<DataScale>,
    /// Set by [`RiccatiSolver::prepare`] for [`RiccatiSolver::solve_prepared`].
    prepared: Option<Prepared>,
}

/// What [`RiccatiSolver::prepare`] leaves for [`RiccatiSolver::solve_prepared`].
#[derive(Debug, Clone, Copy)]
struct Prepared {
    /// Number of finite bounds.
    m: usize,
    /// The regularisation of the factorisation on the guessed active set, if there is one.
    factorised: Option<f64>,
}

impl<const NX: usize, const NU: usize> RiccatiSolver<NX, NU> {
    /// A solver for horizon `n`; all memory is taken here.
    pub fn new(n: usize, settings: RiccatiSettings) -> Self {
        Self {
            n,
            settings,
            bx: vec![BoxData::none(); n + 1],
            bu: vec![BoxData::none(); n + 1],
            it: vec![StageVars::zeros(); n + 1],
            aff: vec![StageVars::zeros(); n + 1],
            step: vec![StageVars::zeros(); n + 1],
            res: vec![StageRes::zeros(); n + 1],
            rhs: vec![NewtonStage::zeros(); n + 1],
            fac: vec![StageFactor::new(); n + 1],
            data: vec![StageData::zeros(); n],
            fixed: vec![FixedInputs::none(); n],
            rows: Rows::new(n),
            rows_declined: false,
            local_rows: vec![Vec::new(); n + 1],
            use_local: false,
            pins: vec![Vec::new(); n + 1],
            pinned: false,
            last_reg: 0.0,
            scale: None,
            prepared: None,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &RiccatiSettings {
        &self.settings
    }

    /// The settings, to change between solves.
    pub fn settings_mut(&mut self) -> &mut RiccatiSettings {
        &mut self.settings
    }

    /// The largest regularisation of a reduced Hessian in the last factorisation.
    pub fn last_regularisation(&self) -> f64 {
        self.last_reg
    }

    /// The part of the next solve of `qp` that does not depend on its initial state `qp.x0`
    /// (the RTI preparation): the bounds and stage data, and with
    /// [`RiccatiSettings::active_set_guess`] the factorisation on the active set of the warm
    /// start in `sol`. [`RiccatiSolver::solve_prepared`] then needs only the solve. On `Err`
    /// (bad input) nothing is prepared.
    fn prepare_impl(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &QpSolution<NX, NU>,
    ) -> Result<(), QpError> {
        self.prepared = None;
        self.check(qp, sol)?;
        self.rows_declined = false;
        let m = self.setup_bounds(qp);
        factor::setup(qp, &mut self.data);
        let factorised = if self.settings.active_set_guess && m > 0 && self.guess_active_set(sol) {
            self.factorize_on_active_set(qp, factor::ALL)
        } else {
            None
        };
        self.prepared = Some(Prepared { m, factorised });
        Ok(())
    }

    /// Solves the QP that [`RiccatiSolver::prepare`] was called with, in which only `qp.x0`
    /// may have changed since; without a preparation it is [`QpSolver::solve`]. If the guessed
    /// active set does not hold, the interior-point method runs as in `solve`.
    fn solve_prepared_impl(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        let Some(p) = self.prepared else {
            return self.solve(qp, sol);
        };
        if qp.horizon() != self.n || !sol.has_horizon(self.n) {
            return self.solve(qp, sol);
        }
        if !crate::finite::all_finite(qp.x0.as_slice()) {
            return Err(QpError::NonFinite {
                what: "x0",
                stage: 0,
            });
        }
        self.prepared = None;
        sol.fit_rows(qp);
        if let Some(reg) = p.factorised {
            if let Some(info) = self.active_set_rounds(qp, sol, p.m, reg) {
                return Ok(info);
            }
        }
        let warm = self.warm_interior_point(p.m);
        Ok(self.interior_point(qp, sol, p.m, warm))
    }

    /// Rejects a QP or a solution of the wrong horizon, and non-finite or inconsistent data.
    fn check(&self, qp: &OcpQp<NX, NU>, sol: &QpSolution<NX, NU>) -> Result<(), QpError> {
        if qp.horizon() != self.n {
            return Err(QpError::HorizonMismatch {
                expected: self.n,
                got: qp.horizon(),
            });
        }
        if !sol.has_horizon(self.n) {
            return Err(QpError::HorizonMismatch {
                expected: self.n,
                got: sol.horizon(),
            });
        }
        qp.validate()
    }

    /// Copies the bounds into the masked form; returns the number of finite bounds. A state-box
    /// component with `lb = ub` (pinned) becomes an equality row instead: as two bounds its
    /// slacks would both vanish and the Riccati recursion through a pinned terminal state fail
    /// by cancellation, as with equality rows (module `rows`).
    fn setup_bounds(&mut self, qp: &OcpQp<NX, NU>) -> usize {
        let n = self.n;
        let mut m = 0;
        self.pinned = pins_of(qp, &mut self.pins);
        let rows_off = !qp.has_rows();
        if rows_off && !self.pinned {
            self.local_rows.iter_mut().for_each(Vec::clear);
        }
        self.use_local = self.pinned || rows_off;
        for k in 0..=n {
            if k == 0 {
                self.bx[0] = BoxData::none();
            } else if k < n {
                m += self.bx[k].set(&qp.stages[k].x_lb, &qp.stages[k].x_ub);
            } else {
                m += self.bx[k].set(&qp.terminal.x_lb, &qp.terminal.x_ub);
            }
            if k < n {
                m += self.bu[k].set(&qp.stages[k].u_lb, &qp.stages[k].u_ub);
            } else {
                self.bu[k] = BoxData::none();
            }
        }
        if self.pinned {
            m -= self.unpin_boxes(qp);
        }
        let rows = rows_of(qp, &self.local_rows, self.use_local);
        m += self.rows.setup(rows, self.settings.equality_reg);
        self.scale = None;
        m
    }

    /// The pinned components out of the boxes and into `local_rows` (after the QP's rows);
    /// returns the number of bounds that left the boxes.
    fn unpin_boxes(&mut self, qp: &OcpQp<NX, NU>) -> usize {
        let n = self.n;
        let mut removed = 0;
        for k in 0..=n {
            let local = &mut self.local_rows[k];
            local.clone_from(&qp.rows[k]);
            for &(state, i) in &self.pins[k] {
                let (bd, b) = if state {
                    let lb = if k < n {
                        qp.stages[k].x_lb[i]
                    } else {
                        qp.terminal.x_lb[i]
                    };
                    let bd = &mut self.bx[k];
                    (bd.m_lb[i] + bd.m_ub[i], lb)
                } else {
                    let bd = &mut self.bu[k];
                    (bd.m_lb[i] + bd.m_ub[i], qp.stages[k].u_lb[i])
                };
                removed += bd as usize;
                if state {
                    self.bx[k].unset(i);
                    local.push(QpRow::state(i, b, b));
                } else {
                    self.bu[k].unset(i);
                    local.push(QpRow::input(i, b, b));
                }
            }
        }
        removed
    }

    /// The initial iterate: a cold start (the primal point zero moved into the boxes
    /// ([`BoxData::centre`]), zero dual, slacks at least 1 and multipliers scaled by [`RiccatiSettings::cold_mu`]) or
    /// the guess in `sol`, pushed into the interior.
    fn initialise(&mut self, qp: &OcpQp<NX, NU>, sol: &QpSolution<NX, NU>, warm: bool) {
        let n = self.n;
        let mu0 = if warm {
            0.0
        } else {
            let scale = self.data_scale(qp);
            self.settings.cold_mu * scale.hess.max(scale.grad).max(1.0)
        };
        let zx = nalgebra::SVector::<f64, NX>::zeros();
        let zu = nalgebra::SVector::<f64, NU>::zeros();
        for k in 0..=n {
            let v = &mut self.it[k];
            v.x = if k == 0 {
                qp.x0
            } else if warm {
                sol.x[k]
            } else {
                zx
            };
            v.u = if k < n && warm { sol.u[k] } else { zu };
            if !warm {
                if k > 0 {
                    v.x = self.bx[k].centre(&v.x);
                }
                v.u = self.bu[k].centre(&v.u);
            }
            v.pi = if k < n && warm { sol.pi[k] } else { zx };
            if warm {
                let (ulb, uub) = if k < n {
                    (sol.lam_u_lb[k], sol.lam_u_ub[k])
                } else {
                    (zu, zu)
                };
                v.bx.init(
                    &v.x,
                    &self.bx[k],
                    &sol.lam_x_lb[k],
                    &sol.lam_x_ub[k],
                    self.settings.warm_push,
                    self.settings.warm_push,
                    0.0,
                );
                let push = self.settings.warm_push;
                v.bu.init(&v.u, &self.bu[k], &ulb, &uub, push, push, 0.0);
            } else {
                v.bx.init(&v.x, &self.bx[k], &zx, &zx, 1.0, 1.0, mu0);
                v.bu.init(&v.u, &self.bu[k], &zu, &zu, 1.0, 1.0, mu0);
            }
        }
        let push = self.settings.warm_push;
        let rows = rows_of(qp, &self.local_rows, self.use_local);
        self.rows.initialise(rows, &self.it, sol, warm, push, mu0);
    }

    /// Condenses the bounds into `rhs` for the complementarity target `σμ` (and the Mehrotra
    /// correction of `self.aff` if `corrector`).
    fn assemble(&mut self, qp: &OcpQp<NX, NU>, sigma_mu: f64, corrector: bool) {
        let n = self.n;
        for k in 0..=n {
            let v = &self.it[k];
            let r = &self.res[k];
            let aff = if corrector { Some(&self.aff[k]) } else { None };
            let (rc_lb, rc_ub) = v.bx.comp_rhs(&self.bx[k], aff.map(|a| &a.bx), sigma_mu);
            let (dx, gx) =
                v.bx.condense(&self.bx[k], &r.rx_lb, &r.rx_ub, &rc_lb, &rc_ub);
            let (rc_lb, rc_ub) = v.bu.comp_rhs(&self.bu[k], aff.map(|a| &a.bu), sigma_mu);
            let (du, gu) =
                v.bu.condense(&self.bu[k], &r.ru_lb, &r.ru_ub, &rc_lb, &rc_ub);
            let h = &mut self.rhs[k];
            h.dx = dx;
            h.gx = r.stat_x + gx;
            h.du = du;
            h.gu = r.stat_u + gu;
            h.c = r.eq;
            let rows = rows_of(qp, &self.local_rows, self.use_local);
            if !rows[k].is_empty() {
                self.rows.assemble(k, &rows[k], sigma_mu, corrector, h);
            }
        }
    }

    /// Solves the factorised Newton system into `self.step` (or `self.aff` for the predictor),
    /// with the slack and multiplier steps; returns the largest feasible step length `<= cap`.
    fn newton_step(&mut self, qp: &OcpQp<NX, NU>, sigma_mu: f64, corrector: bool, cap: f64) -> f64 {
        let out = if corrector {
            &mut self.step
        } else {
            &mut self.aff
        };
        factor::solve(qp, &self.data, &self.rhs, &mut self.fac, out);
        let mut alpha = cap;
        let (out, aff): (&mut [StageVars<NX, NU>], Option<&[StageVars<NX, NU>]>) = if corrector {
            (&mut self.step, Some(&self.aff))
        } else {
            (&mut self.aff, None)
        };
        for (k, d) in out.iter_mut().enumerate() {
            let v = &self.it[k];
            let r = &self.res[k];
            let a = aff.map(|a| &a[k]);
            let (rc_lb, rc_ub) = v.bx.comp_rhs(&self.bx[k], a.map(|a| &a.bx), sigma_mu);
            let dx = d.x;
            v.bx.expand(
                &self.bx[k],
                &dx,
                &r.rx_lb,
                &r.rx_ub,
                &rc_lb,
                &rc_ub,
                &mut d.bx,
            );
            let (rc_lb, rc_ub) = v.bu.comp_rhs(&self.bu[k], a.map(|a| &a.bu), sigma_mu);
            let du = d.u;
            v.bu.expand(
                &self.bu[k],
                &du,
                &r.ru_lb,
                &r.ru_ub,
                &rc_lb,
                &rc_ub,
                &mut d.bu,
            );
            alpha = v.bx.max_step(&self.bx[k], &d.bx, alpha);
            alpha = v.bu.max_step(&self.bu[k], &d.bu, alpha);
            let rows = rows_of(qp, &self.local_rows, self.use_local);
            if !rows[k].is_empty() {
                alpha = self
                    .rows
                    .expand(k, &rows[k], &dx, &du, sigma_mu, corrector, alpha);
            }
        }
        alpha
    }

    fn step_is_finite(&self) -> bool {
        self.step.iter().all(StageVars::is_finite) && self.rows.step_is_finite()
    }

    fn write_solution(&self, sol: &mut QpSolution<NX, NU>) {
        let n = self.n;
        for k in 0..=n {
            let v = &self.it[k];
            sol.x[k] = v.x;
            if k == 0 {
                sol.lam_x_lb[0].fill(0.0);
                sol.lam_x_ub[0].fill(0.0);
            } else {
                sol.lam_x_lb[k] = v.bx.lam_lb;
                sol.lam_x_ub[k] = v.bx.lam_ub;
            }
            if k < n {
                sol.u[k] = v.u;
                sol.pi[k] = v.pi;
                sol.lam_u_lb[k] = v.bu.lam_lb;
                sol.lam_u_ub[k] = v.bu.lam_ub;
            }
        }
        self.rows.write(sol);
        if self.pinned {
            for (k, pins) in self.pins.iter().enumerate() {
                let first = sol.rows[k].len();
                for (j, &(state, i)) in pins.iter().enumerate() {
                    let nu = self.rows.equality_multiplier(k, first + j);
                    let (lb, ub) = if state {
                        (&mut sol.lam_x_lb[k][i], &mut sol.lam_x_ub[k][i])
                    } else {
                        (&mut sol.lam_u_lb[k][i], &mut sol.lam_u_ub[k][i])
                    };
                    *lb = (-nu).max(0.0);
                    *ub = nu.max(0.0);
                }
            }
        }
    }

    /// The residuals of the current iterate into `self.res`, and their norms.
    fn residuals(&mut self, qp: &OcpQp<NX, NU>, m: usize) -> ResNorms {
        residuals::compute(
            qp,
            &self.data,
            &self.bx,
            &self.bu,
            &self.it,
            &mut self.res,
            rows_of(qp, &self.local_rows, self.use_local),
            &mut self.rows,
            m,
        )
    }

    /// The sizes of the data that scale the relative tolerances, computed when first needed
    /// after the setup (a pass over every Hessian block: not on the RTI's usual path).
    fn data_scale(&mut self, qp: &OcpQp<NX, NU>) -> DataScale {
        *self.scale.get_or_insert_with(|| {
            let mut d = DataScale::of(qp, &self.bx, &self.bu);
            self.rows.scale(&mut d);
            d
        })
    }

    fn converged(&mut self, qp: &OcpQp<NX, NU>, nr: &ResNorms) -> bool {
        let scale = self.data_scale(qp);
        nr.meet(&self.settings.tol, &scale)
    }

    fn primal_converged(&mut self, qp: &OcpQp<NX, NU>, nr: &ResNorms) -> bool {
        let scale = self.data_scale(qp);
        nr.primal_meet(&self.settings.tol, &scale)
    }

    /// The interior-point loop, on validated data of the right horizon.
    fn run(&mut self, qp: &OcpQp<NX, NU>, sol: &mut QpSolution<NX, NU>) -> QpInfo {
        self.rows_declined = false;
        let m = self.setup_bounds(qp);
        factor::setup(qp, &mut self.data);
        if self.settings.active_set_guess && m > 0 {
            if let Some(info) = self.solve_on_guessed_active_set(qp, sol, m) {
                return info;
            }
        }
        let warm = self.warm_interior_point(m);
        self.interior_point(qp, sol, m, warm)
    }

    /// Whether the interior point starts from the warm start: only if no active-set guess was
    /// made. After a guess that failed (or was declined), the warm start's active set is not the
    /// QP's, and the guess pushed into the interior is a worse start than the cold one: on the
    /// random problems of `oc bench robustness` (2000, `auto`) the full SQP's QPs took 8.5
    /// interior-point iterations per SQP iteration instead of 11.4, at the same convergence; the
    /// closed loop of `oc bench`, whose QPs keep their active set, is unchanged.
    fn warm_interior_point(&self, m: usize) -> bool {
        self.settings.warm_start
            && (!(self.settings.active_set_guess && m > 0) || self.rows_declined)
    }

    /// The interior-point loop from the guess in `sol` (`warm`) or cold, after the setup.
    fn interior_point(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
        m: usize,
        warm: bool,
    ) -> QpInfo {
        self.initialise(qp, sol, warm);
        let mut iterations = 0;
        let mut stalled = 0;
        let mut last_reg = 0.0_f64;
        // The absolute residual ratios of the last two iterations (for [`RiccatiSettings::stagnation`]).
        let mut ratios = [f64::INFINITY; 2];
        let (status, nr) = loop {
            let nr = self.residuals(qp, m);
            let ratio = nr.absolute_ratio(&self.settings.tol);
            // Absolute tolerances while they are reachable; the relative ones (`ResNorms::meet`)
            // once the iterates stop improving, or at the iteration limit.
            let stagnant = ratio > self.settings.stagnation * ratios[0]
                || iterations >= self.settings.max_iter;
            if ratio <= 1.0 || (stagnant && self.converged(qp, &nr)) {
                break (QpStatus::Solved, nr);
            }
            ratios = [ratios[1], ratio];
            if !(nr.stat.is_finite() && nr.eq.is_finite() && nr.ineq.is_finite()) {
                break (QpStatus::NumericalFailure, nr);
            }
            if self.may_be_infeasible()
                && nr.lam_max
                    > self.settings.infeasible_multiplier * self.data_scale(qp).grad.max(1.0)
                && !self.primal_converged(qp, &nr)
            {
                break (self.infeasible_or_failed(qp), nr);
            }
            if nr.z_max > self.settings.unbounded_iterate {
                break (QpStatus::DualInfeasible, nr);
            }
            if stalled >= self.settings.stall_iters {
                let status = if self.primal_converged(qp, &nr) {
                    QpStatus::NumericalFailure
                } else {
                    self.infeasible_or_failed(qp)
                };
                break (status, nr);
            }
            if iterations >= self.settings.max_iter {
                break (QpStatus::MaxIterations, nr);
            }
            iterations += 1;

            // Predictor.
            self.assemble(qp, 0.0, false);
            match factor::factorize(
                qp,
                &self.data,
                &self.rhs,
                self.settings.reg.max(self.settings.newton_prox),
                self.settings.max_reg,
                None,
                Some((
                    rows_of(qp, &self.local_rows, self.use_local),
                    self.rows.weights(),
                ))
                .filter(|_| self.rows.any),
                &mut self.fac,
                factor::ALL,
            ) {
                Ok(r) => last_reg = last_reg.max(r),
                // With general constraints, multipliers that grew until the Newton matrix broke
                // down are the sign of an infeasible QP as often as of a numerical failure: the
                // certificate decides. (Box-only QPs keep their documented behaviour.)
                Err(_) if self.rows.any_hard() => break (self.infeasible_or_failed(qp), nr),
                Err(_) => break (QpStatus::NumericalFailure, nr),
            }
            let alpha = if m == 0 {
                // No inequalities: one Newton step of the equality-constrained QP (the bound
                // parts of the step come out zero).
                self.newton_step(qp, 0.0, true, 1.0)
            } else {
                let alpha_aff = self.newton_step(qp, 0.0, false, 1.0);
                let mut comp_aff = 0.0;
                for k in 0..=self.n {
                    let (v, a) = (&self.it[k], &self.aff[k]);
                    comp_aff += v.bx.comp_after(&self.bx[k], &a.bx, alpha_aff);
                    comp_aff += v.bu.comp_after(&self.bu[k], &a.bu, alpha_aff);
                }
                comp_aff += self.rows.comp_after_affine(alpha_aff);
                let mu_aff = comp_aff / m as f64;
                let sigma = if nr.mu > 0.0 {
                    (mu_aff / nr.mu).powi(3).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                // Corrector.
                // Do not drive complementarity far below its tolerance: tiny slacks make the
                // condensed Hessian ill-conditioned and stall stationarity.
                let sigma_mu = (sigma * nr.mu).max(self.settings.mu_floor * self.settings.tol.comp);
                self.assemble(qp, sigma_mu, true);
                let tau = self.settings.fraction_to_boundary;
                tau * self.newton_step(qp, sigma_mu, true, 1.0 / tau)
            };
            if !self.step_is_finite() || !alpha.is_finite() {
                break (QpStatus::NumericalFailure, nr);
            }
            stalled = if alpha < self.settings.stall_step {
                stalled + 1
            } else {
                0
            };
            for (k, (v, d)) in self.it.iter_mut().zip(&self.step).enumerate() {
                if k > 0 {
                    v.x.axpy(alpha, &d.x, 1.0);
                }
                if k < self.n {
                    v.u.axpy(alpha, &d.u, 1.0);
                    v.pi.axpy(alpha, &d.pi, 1.0);
                }
                v.bx.axpy(&self.bx[k], alpha, &d.bx);
                v.bu.axpy(&self.bu[k], alpha, &d.bu);
            }
            self.rows.axpy(alpha);
        };
        self.last_reg = last_reg;
        self.write_solution(sol);
        info(status, iterations, &nr, qp.objective(sol), false)
    }
}

/// The statistics of a solve that ended with `status` at residuals `nr`.
fn info(
    status: QpStatus,
    iterations: usize,
    nr: &ResNorms,
    objective: f64,
    active_set_guess: bool,
) -> QpInfo {
    QpInfo {
        status,
        iterations,
        kkt: KktResiduals {
            stat: nr.stat,
            eq: nr.eq,
            ineq: nr.ineq,
            comp: nr.comp_max,
        },
        objective,
        active_set_guess,
    }
}

impl<const NX: usize, const NU: usize> QpSolver<NX, NU> for RiccatiSolver<NX, NU> {
    fn solve(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        self.check(qp, sol)?;
        self.prepared = None;
        sol.fit_rows(qp);
        Ok(self.run(qp, sol))
    }

    /// The RTI preparation: the bounds and stage data, and with
    /// [`RiccatiSettings::active_set_guess`] the factorisation on the active set of the warm
    /// start in `sol`, so that [`QpSolver::solve_prepared`] needs only the solve.
    fn prepare(&mut self, qp: &OcpQp<NX, NU>, sol: &QpSolution<NX, NU>) -> Result<(), QpError> {
        self.prepare_impl(qp, sol)
    }

    /// If the guessed active set does not hold, the interior-point method runs as in `solve`.
    fn solve_prepared(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        self.solve_prepared_impl(qp, sol)
    }

    fn set_warm_start(&mut self, warm_start: bool, active_set_guess: bool) {
        self.settings.warm_start = warm_start;
        self.settings.active_set_guess = warm_start && active_set_guess;
    }

    fn set_tolerances(&mut self, tol: KktTolerances) {
        self.settings.tol = tol;
    }

    fn horizon(&self) -> usize {
        self.n
    }

    /// The recursion's pivots are the reduced Hessian's: it needs no more than that.
    fn convexity(&self) -> Convexity {
        Convexity::Reduced
    }
}
