//! The general constraints `lb ≤ c'x_k + d'u_k ≤ ub` of the interior-point method, with the
//! slacks of their soft sides eliminated row by row (HPIPM's scheme), so that each row adds a
//! rank-one term `w·[c; d][c; d]'` to the stage Hessian and the cost per iteration stays linear
//! in `N`.
//!
//! A finite side with sign `s` (−1 lower, +1 upper) and bound `b` has the slack `t ≥ 0` and the
//! multiplier `λ ≥ 0` of `s(g − b) − σ + t = 0`, with `g = c'x + d'u`; a soft side also has the
//! violation `σ ≥ 0` with multiplier `ν ≥ 0` and the stationarity `l2 σ + l1 − λ − ν = 0` of its
//! penalty; a hard side has `σ = ν = 0`. With `W = λ/t`, `a = (λ r − r_c)/t` (`r` the side's
//! residual, `r_c` its complementarity residual), and for a soft side `W_ν = ν/σ`,
//! `β = −r_{cν}/σ`, `D = l2 + W + W_ν` (`r_σ` the penalty's stationarity residual), the Newton
//! step of `σ` is
//!
//! ```text
//! dσ = (−r_σ + a + β + W s·dg) / D,
//! ```
//!
//! and eliminating it leaves the side's weight and gradient on the row,
//!
//! ```text
//! w = W (l2 + W_ν) / D,    γ = s (a − W (a + β − r_σ) / D)     (hard side: w = W, γ = s a),
//! ```
//!
//! added to the Newton system as `w·[c;d][c;d]'` and `γ·[c;d]`. The steps of `t`, `λ` and `ν`
//! follow from `dg = c'dx + d'du` and `dσ`.
//!
//! A hard equality (`lb = ub = b`) has no slack: its multiplier `ν` is free and its Newton row
//! `c'dx + d'du − δ dν = −(g − b)` carries a small dual regularisation `δ`
//! ([`RiccatiSettings::equality_reg`](super::RiccatiSettings::equality_reg)), which gives the
//! fixed weight `w = 1/δ` and `γ = (g − b)/δ`. As two inequalities its weight would grow
//! without bound as both slacks vanish, and a Riccati recursion through a terminal state
//! pinned in every component loses its cost-to-go Hessian to cancellation; with `δ` the
//! residual after a step is `δ dν`, so a few steps meet it to rounding.

// The two sides `j` index the sides, iterates, steps and residuals together.
#![allow(clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};

use super::factor::NewtonStage;
use super::residuals::DataScale;
use super::variables::StageVars;
use crate::qp::{OcpQp, QpRow, QpSolution, RowSolution};

/// The signs of the two sides: lower, upper.
const SIGN: [f64; 2] = [-1.0, 1.0];

/// One side of a row as the IPM sees it.
#[derive(Debug, Clone, Copy, Default)]
struct Side {
    /// Whether the bound is finite.
    on: bool,
    /// Whether the side is soft.
    soft: bool,
    /// The bound.
    bound: f64,
    /// Linear slack weight.
    l1: f64,
    /// Quadratic slack weight.
    l2: f64,
    /// A hard equality (set on side 0, with the bound `b`; side 1 is off).
    eq: bool,
}

/// The iterate (or step) of one side: `t`, `λ`, and for a soft side `σ`, `ν`.
#[derive(Debug, Clone, Copy, Default)]
struct SideVars {
    t: f64,
    lam: f64,
    sig: f64,
    nu: f64,
}

/// The residuals of one side: its equation and its penalty's stationarity.
#[derive(Debug, Clone, Copy, Default)]
struct SideRes {
    r: f64,
    rs: f64,
}

/// What [`Rows::stage_residual`] adds to the norms of the residuals.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RowNorms {
    /// Largest penalty stationarity residual.
    pub stat: f64,
    /// Largest row equation residual.
    pub ineq: f64,
    /// Sum of the complementarity products.
    pub comp_sum: f64,
    /// Largest complementarity product.
    pub comp_max: f64,
    /// Largest multiplier.
    pub lam_max: f64,
}

/// The general constraints of every stage and their iterates, steps and residuals; all empty
/// for a QP without rows, which then costs nothing.
#[derive(Debug, Clone)]
pub(crate) struct Rows {
    /// Whether any stage has a row.
    pub any: bool,
    sides: Vec<Vec<[Side; 2]>>,
    it: Vec<Vec<[SideVars; 2]>>,
    aff: Vec<Vec<[SideVars; 2]>>,
    step: Vec<Vec<[SideVars; 2]>>,
    res: Vec<Vec<[SideRes; 2]>>,
    /// The condensed weight `w` of each row in the last assembly.
    w: Vec<Vec<f64>>,
    /// The dual regularisation `δ` of the equalities.
    eq_reg: f64,
}

/// `(W, a, a + β − r_σ, D)` of a side for the complementarity residuals `rc`, `rcs` (the last
/// two zero for a hard side).
#[inline]
fn condensed(sd: &Side, v: &SideVars, r: &SideRes, rc: f64, rcs: f64) -> (f64, f64, f64, f64) {
    let big_w = v.lam / v.t;
    let a = (v.lam * r.r - rc) / v.t;
    if sd.soft {
        let wn = v.nu / v.sig;
        let beta = -rcs / v.sig;
        let d = sd.l2 + big_w + wn;
        (big_w, a, a + beta - r.rs, d)
    } else {
        (big_w, a, 0.0, 0.0)
    }
}

impl Rows {
    /// No rows, for a horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            any: false,
            sides: vec![Vec::new(); n + 1],
            it: vec![Vec::new(); n + 1],
            aff: vec![Vec::new(); n + 1],
            step: vec![Vec::new(); n + 1],
            res: vec![Vec::new(); n + 1],
            w: vec![Vec::new(); n + 1],
            eq_reg: 1e-9,
        }
    }

    /// Takes the rows of `qp` (validated, of this horizon); returns the number of
    /// complementarity pairs they add (one per hard finite side, two per soft one). Allocates
    /// only where a stage has more rows than before.
    pub fn setup<const NX: usize, const NU: usize>(
        &mut self,
        qrows: &[Vec<QpRow<NX, NU>>],
        eq_reg: f64,
    ) -> usize {
        let mut m = 0;
        self.any = false;
        self.eq_reg = eq_reg;
        for (k, rows) in qrows.iter().enumerate() {
            let len = rows.len();
            self.any |= len > 0;
            self.sides[k].clear();
            for row in rows {
                let side = |bound: f64, soft: Option<crate::qp::SlackPenalty>| {
                    let on = bound.is_finite();
                    let p = soft.filter(|_| on);
                    Side {
                        on,
                        soft: p.is_some(),
                        bound: if on { bound } else { 0.0 },
                        l1: p.map_or(0.0, |p| p.l1),
                        l2: p.map_or(0.0, |p| p.l2),
                        eq: false,
                    }
                };
                let hard = row.soft_lb.is_none() && row.soft_ub.is_none();
                let sd = if hard && row.lb == row.ub {
                    let eq = Side {
                        bound: row.lb,
                        eq: true,
                        ..Side::default()
                    };
                    [eq, Side::default()]
                } else {
                    [side(row.lb, row.soft_lb), side(row.ub, row.soft_ub)]
                };
                for s in &sd {
                    m += usize::from(s.on) + usize::from(s.soft);
                }
                self.sides[k].push(sd);
            }
            self.it[k].resize(len, Default::default());
            self.aff[k].resize(len, Default::default());
            self.step[k].resize(len, Default::default());
            self.res[k].resize(len, Default::default());
            self.w[k].resize(len, 0.0);
        }
        m
    }

    /// The sizes of the rows' bounds and penalties, into the data scale.
    pub fn scale(&self, d: &mut DataScale) {
        for sd in self
            .sides
            .iter()
            .flatten()
            .flatten()
            .filter(|s| s.on || s.eq)
        {
            d.bound = d.bound.max(sd.bound.abs());
            d.grad = d.grad.max(sd.l1);
            d.hess = d.hess.max(sd.l2);
        }
    }

    /// The initial slacks and multipliers at the primal point of `it`: a cold start (slacks at
    /// least 1, a violated soft side's violation taken up by `σ`, multipliers at least
    /// `max(1, mu0/t)`) or the guess in `sol` pushed at least `push` into the interior.
    pub fn initialise<const NX: usize, const NU: usize>(
        &mut self,
        qrows: &[Vec<QpRow<NX, NU>>],
        it: &[StageVars<NX, NU>],
        sol: &QpSolution<NX, NU>,
        warm: bool,
        push: f64,
        mu0: f64,
    ) {
        if !self.any {
            return;
        }
        for (k, rows) in qrows.iter().enumerate() {
            for (i, row) in rows.iter().enumerate() {
                let g = row.value(&it[k].x, &it[k].u);
                let guess = sol
                    .rows
                    .get(k)
                    .and_then(|r| r.get(i))
                    .copied()
                    .unwrap_or_default();
                let gl = [
                    (guess.lam_lb, guess.slack_lb),
                    (guess.lam_ub, guess.slack_ub),
                ];
                if self.sides[k][i][0].eq {
                    let nu = if warm {
                        guess.lam_ub - guess.lam_lb
                    } else {
                        0.0
                    };
                    self.it[k][i] = [
                        SideVars {
                            t: 1.0,
                            lam: nu,
                            ..SideVars::default()
                        },
                        SideVars {
                            t: 1.0,
                            ..SideVars::default()
                        },
                    ];
                    continue;
                }
                for j in 0..2 {
                    let sd = &self.sides[k][i][j];
                    let v = &mut self.it[k][i][j];
                    *v = SideVars {
                        t: 1.0,
                        lam: 0.0,
                        sig: 0.0,
                        nu: 0.0,
                    };
                    if !sd.on {
                        continue;
                    }
                    let viol = SIGN[j] * (g - sd.bound);
                    let (lam_g, sig_g) = gl[j];
                    if warm {
                        if sd.soft {
                            v.sig = sig_g.max(push);
                            v.t = (v.sig - viol).max(push);
                            v.lam = lam_g.max(push);
                            v.nu = (sd.l1 + sd.l2 * v.sig - v.lam).max(push);
                        } else {
                            v.t = (-viol).max(push);
                            v.lam = lam_g.max(push);
                        }
                    } else {
                        if sd.soft {
                            v.sig = viol.max(0.0) + 1.0;
                            v.t = v.sig - viol;
                            v.nu = (mu0 / v.sig).max(1.0);
                        } else {
                            v.t = (-viol).max(1.0);
                        }
                        v.lam = (mu0 / v.t).max(1.0);
                    }
                }
            }
        }
    }

    /// The residuals of stage `k`'s rows at `v`; adds the rows' forces `Σ (λ_ub − λ_lb)[c; d]`
    /// to the stationarity residuals (`with_x`: the state's, absent at stage 0; `with_u`: the
    /// input's, absent at the terminal stage).
    #[allow(clippy::too_many_arguments)]
    pub fn stage_residual<const NX: usize, const NU: usize>(
        &mut self,
        k: usize,
        rows: &[QpRow<NX, NU>],
        v: &StageVars<NX, NU>,
        stat_x: &mut SVector<f64, NX>,
        stat_u: &mut SVector<f64, NU>,
        with_x: bool,
        with_u: bool,
    ) -> RowNorms {
        let mut nr = RowNorms::default();
        if rows.is_empty() {
            return nr;
        }
        for (i, row) in rows.iter().enumerate() {
            let g = row.value(&v.x, &v.u);
            let mut force = 0.0;
            if self.sides[k][i][0].eq {
                let nu = self.it[k][i][0].lam;
                let r = g - self.sides[k][i][0].bound;
                self.res[k][i] = [SideRes { r, rs: 0.0 }, SideRes::default()];
                force = nu;
                nr.ineq = nr.ineq.max(r.abs());
                nr.lam_max = nr.lam_max.max(nu.abs());
            }
            for j in (0..2).filter(|_| !self.sides[k][i][0].eq) {
                let sd = &self.sides[k][i][j];
                let rv = &self.it[k][i][j];
                let r = &mut self.res[k][i][j];
                if !sd.on {
                    *r = SideRes::default();
                    continue;
                }
                r.r = SIGN[j] * (g - sd.bound) - rv.sig + rv.t;
                r.rs = if sd.soft {
                    sd.l2 * rv.sig + sd.l1 - rv.lam - rv.nu
                } else {
                    0.0
                };
                force += SIGN[j] * rv.lam;
                nr.stat = nr.stat.max(r.rs.abs());
                nr.ineq = nr.ineq.max(r.r.abs());
                let c1 = rv.lam * rv.t;
                let c2 = rv.nu * rv.sig;
                nr.comp_sum += c1 + c2;
                nr.comp_max = nr.comp_max.max(c1.abs()).max(c2.abs());
                nr.lam_max = nr.lam_max.max(rv.lam).max(rv.nu);
            }
            if with_x {
                stat_x.axpy(force, &row.c, 1.0);
            }
            if with_u {
                stat_u.axpy(force, &row.d, 1.0);
            }
        }
        nr
    }

    /// The complementarity residuals `(λt + corr − σμ, νσ + corr − σμ)` of a side, with the
    /// Mehrotra correction of the affine step if `corrector`.
    #[inline]
    fn comp(&self, k: usize, i: usize, j: usize, sigma_mu: f64, corrector: bool) -> (f64, f64) {
        let v = &self.it[k][i][j];
        let mut rc = v.lam * v.t - sigma_mu;
        let mut rcs = if self.sides[k][i][j].soft {
            v.nu * v.sig - sigma_mu
        } else {
            0.0
        };
        if corrector {
            let a = &self.aff[k][i][j];
            rc += a.lam * a.t;
            rcs += a.nu * a.sig;
        }
        (rc, rcs)
    }

    /// Condenses stage `k`'s rows into the Newton system: their weights into `self.w` (for
    /// [`Rows::add_hessian`]) and their gradients `γ[c; d]` into `h`.
    pub fn assemble<const NX: usize, const NU: usize>(
        &mut self,
        k: usize,
        rows: &[QpRow<NX, NU>],
        sigma_mu: f64,
        corrector: bool,
        h: &mut NewtonStage<NX, NU>,
    ) {
        for (i, row) in rows.iter().enumerate() {
            let (mut w, mut gamma) = (0.0, 0.0);
            if self.sides[k][i][0].eq {
                w = 1.0 / self.eq_reg;
                gamma = self.res[k][i][0].r / self.eq_reg;
            }
            for j in 0..2 {
                let sd = self.sides[k][i][j];
                if !sd.on {
                    continue;
                }
                let (rc, rcs) = self.comp(k, i, j, sigma_mu, corrector);
                let (v, r) = (&self.it[k][i][j], &self.res[k][i][j]);
                let (big_w, a, e, d) = condensed(&sd, v, r, rc, rcs);
                if sd.soft {
                    w += big_w * (sd.l2 + v.nu / v.sig) / d;
                    gamma += SIGN[j] * (a - big_w * e / d);
                } else {
                    w += big_w;
                    gamma += SIGN[j] * a;
                }
            }
            self.w[k][i] = w;
            h.gx.axpy(gamma, &row.c, 1.0);
            h.gu.axpy(gamma, &row.d, 1.0);
        }
    }

    /// The multiplier `ν` of equality row `i` at stage `k`.
    pub fn equality_multiplier(&self, k: usize, i: usize) -> f64 {
        self.it[k][i][0].lam
    }

    /// The condensed weights of the last assembly (stages 0..=N, one per row), for
    /// [`add_hessian`].
    pub fn weights(&self) -> &[Vec<f64>] {
        &self.w
    }
}

/// Adds a stage's rows with weights `w`, `Σ w [c; d][c; d]'`, to the Riccati stage Hessian:
/// `huu += w d d'`, `hxu += w c d'`, and `hxx += w c c'` where given.
pub(crate) fn add_hessian<const NX: usize, const NU: usize>(
    rows: &[QpRow<NX, NU>],
    w: &[f64],
    huu: Option<&mut SMatrix<f64, NU, NU>>,
    hxu: Option<&mut SMatrix<f64, NX, NU>>,
    hxx: Option<&mut SMatrix<f64, NX, NX>>,
) {
    {
        if let Some(huu) = huu {
            for (row, &w) in rows.iter().zip(w) {
                huu.ger(w, &row.d, &row.d, 1.0);
            }
        }
        if let Some(hxu) = hxu {
            for (row, &w) in rows.iter().zip(w) {
                hxu.ger(w, &row.c, &row.d, 1.0);
            }
        }
        if let Some(hxx) = hxx {
            for (row, &w) in rows.iter().zip(w) {
                hxx.ger(w, &row.c, &row.c, 1.0);
            }
        }
    }
}

/// The curvature the rows of `qp` add to its Hessian wherever the interior-point method is, for
/// the convexity test ([`super::ReducedHessianCheck`]), into `w`: `1/δ` for a hard equality
/// (its fixed weight in every Newton system, with `δ = eq_reg`), `l2` for a soft side violated
/// at the point the QP was built at (the curvature of its penalty there), 0 otherwise (an
/// inequality that may leave its bound).
pub(crate) fn test_weights<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    eq_reg: f64,
    w: &mut [Vec<f64>],
) {
    for (w, rows) in w.iter_mut().zip(&qp.rows) {
        w.clear();
        for row in rows {
            let hard = row.soft_lb.is_none() && row.soft_ub.is_none();
            let v = if hard && row.lb == row.ub {
                1.0 / eq_reg
            } else {
                // Shifted bounds: the lower side is violated where `lb > 0`, the upper where
                // `ub < 0`.
                let lo = row.soft_lb.filter(|_| row.lb > 0.0).map_or(0.0, |p| p.l2);
                let up = row.soft_ub.filter(|_| row.ub < 0.0).map_or(0.0, |p| p.l2);
                lo + up
            };
            w.push(v);
        }
    }
}

impl Rows {
    /// The steps of stage `k`'s slacks and multipliers from the primal step `(dx, du)` (into
    /// the affine step, or the combined one if `corrector`); returns the largest step length
    /// `≤ alpha` that keeps them non-negative.
    #[allow(clippy::too_many_arguments)]
    pub fn expand<const NX: usize, const NU: usize>(
        &mut self,
        k: usize,
        rows: &[QpRow<NX, NU>],
        dx: &SVector<f64, NX>,
        du: &SVector<f64, NU>,
        sigma_mu: f64,
        corrector: bool,
        mut alpha: f64,
    ) -> f64 {
        for (i, row) in rows.iter().enumerate() {
            let dg = row.value(dx, du);
            if self.sides[k][i][0].eq {
                // Free: no step length limit.
                let st = SideVars {
                    lam: (dg + self.res[k][i][0].r) / self.eq_reg,
                    ..SideVars::default()
                };
                let out = if corrector {
                    &mut self.step[k][i]
                } else {
                    &mut self.aff[k][i]
                };
                *out = [st, SideVars::default()];
                continue;
            }
            for j in 0..2 {
                let sd = self.sides[k][i][j];
                if !sd.on {
                    if corrector {
                        self.step[k][i][j] = SideVars::default();
                    } else {
                        self.aff[k][i][j] = SideVars::default();
                    }
                    continue;
                }
                let (rc, rcs) = self.comp(k, i, j, sigma_mu, corrector);
                let (v, r) = (self.it[k][i][j], self.res[k][i][j]);
                let sdg = SIGN[j] * dg;
                let (dsig, dnu) = if sd.soft {
                    let (big_w, _, e, d) = condensed(&sd, &v, &r, rc, rcs);
                    let dsig = (e + big_w * sdg) / d;
                    (dsig, (-rcs - v.nu * dsig) / v.sig)
                } else {
                    (0.0, 0.0)
                };
                let dt = -sdg + dsig - r.r;
                let dlam = (-rc - v.lam * dt) / v.t;
                let st = SideVars {
                    t: dt,
                    lam: dlam,
                    sig: dsig,
                    nu: dnu,
                };
                alpha = max_step(v.t, st.t, alpha);
                alpha = max_step(v.lam, st.lam, alpha);
                if sd.soft {
                    alpha = max_step(v.sig, st.sig, alpha);
                    alpha = max_step(v.nu, st.nu, alpha);
                }
                if corrector {
                    self.step[k][i][j] = st;
                } else {
                    self.aff[k][i][j] = st;
                }
            }
        }
        alpha
    }

    /// `Σ (t + α dt)(λ + α dλ) + (σ + α dσ)(ν + α dν)` over every side, for the affine step.
    pub fn comp_after_affine(&self, alpha: f64) -> f64 {
        let mut sum = 0.0;
        if !self.any {
            return sum;
        }
        for (sides, (it, aff)) in self.sides.iter().zip(self.it.iter().zip(&self.aff)) {
            for (sd, (v, a)) in sides.iter().zip(it.iter().zip(aff)) {
                for j in 0..2 {
                    if !sd[j].on {
                        continue;
                    }
                    let (v, a) = (&v[j], &a[j]);
                    sum += (v.t + alpha * a.t) * (v.lam + alpha * a.lam);
                    if sd[j].soft {
                        sum += (v.sig + alpha * a.sig) * (v.nu + alpha * a.nu);
                    }
                }
            }
        }
        sum
    }

    /// `it += alpha · step`.
    pub fn axpy(&mut self, alpha: f64) {
        if !self.any {
            return;
        }
        for (it, step) in self.it.iter_mut().zip(&self.step) {
            for (v, d) in it.iter_mut().zip(step) {
                for j in 0..2 {
                    v[j].t += alpha * d[j].t;
                    v[j].lam += alpha * d[j].lam;
                    v[j].sig += alpha * d[j].sig;
                    v[j].nu += alpha * d[j].nu;
                }
            }
        }
    }

    /// Whether every entry of the combined step is finite.
    pub fn step_is_finite(&self) -> bool {
        self.step
            .iter()
            .flatten()
            .flatten()
            .all(|s| s.t.is_finite() && s.lam.is_finite() && s.sig.is_finite() && s.nu.is_finite())
    }

    /// The multipliers and slacks into `sol` (shaped for the QP).
    pub fn write<const NX: usize, const NU: usize>(&self, sol: &mut QpSolution<NX, NU>) {
        for ((out, it), sides) in sol.rows.iter_mut().zip(&self.it).zip(&self.sides) {
            // Rows the interior point did not take (all off) have no multipliers.
            for o in out.iter_mut().skip(it.len()) {
                *o = RowSolution::default();
            }
            for ((o, v), sd) in out.iter_mut().zip(it).zip(sides) {
                *o = if sd[0].eq {
                    RowSolution {
                        lam_lb: (-v[0].lam).max(0.0),
                        lam_ub: v[0].lam.max(0.0),
                        ..RowSolution::default()
                    }
                } else {
                    RowSolution {
                        lam_lb: v[0].lam,
                        lam_ub: v[1].lam,
                        slack_lb: v[0].sig,
                        slack_ub: v[1].sig,
                    }
                };
            }
        }
    }

    /// Whether no row is active in the guess `sol` (a multiplier above `threshold`): the
    /// active-set guess holds input bounds only.
    pub fn inactive_in<const NX: usize, const NU: usize>(
        &self,
        sol: &QpSolution<NX, NU>,
        threshold: f64,
    ) -> bool {
        // An equality is always active: the guess, which drops the rows, cannot hold it.
        let equality = self.sides.iter().flatten().any(|s| s[0].eq);
        !self.any
            || !equality
                && sol
                    .rows
                    .iter()
                    .flatten()
                    .all(|r| r.lam_lb <= threshold && r.lam_ub <= threshold)
    }

    /// The slacks that close the rows' equations at the primal point of `it`, with zero
    /// multipliers (the active-set guess drops the rows): a violated soft side takes its
    /// violation into `σ` with `ν = l1 + l2 σ`, a violated hard side gets a negative slack.
    pub fn set_from_primal<const NX: usize, const NU: usize>(
        &mut self,
        qrows: &[Vec<QpRow<NX, NU>>],
        it: &[StageVars<NX, NU>],
    ) {
        if !self.any {
            return;
        }
        for (k, rows) in qrows.iter().enumerate() {
            for (i, row) in rows.iter().enumerate() {
                let g = row.value(&it[k].x, &it[k].u);
                for j in 0..2 {
                    let sd = &self.sides[k][i][j];
                    let v = &mut self.it[k][i][j];
                    *v = SideVars {
                        t: 1.0,
                        ..SideVars::default()
                    };
                    if !sd.on {
                        continue;
                    }
                    let viol = SIGN[j] * (g - sd.bound);
                    if sd.soft {
                        v.sig = viol.max(0.0);
                        v.nu = sd.l1 + sd.l2 * v.sig;
                    }
                    v.t = v.sig - viol;
                }
            }
        }
    }

    /// Slacks and multipliers clamped at 0 from below.
    pub fn clamp_nonnegative(&mut self) {
        // An equality's multiplier (side 0's `lam`) is free: its rows are left as they are.
        for (it, sides) in self.it.iter_mut().zip(&self.sides) {
            for (v, _) in it.iter_mut().zip(sides).filter(|(_, sd)| !sd[0].eq) {
                for v in v.iter_mut() {
                    v.t = v.t.max(0.0);
                    v.lam = v.lam.max(0.0);
                    v.sig = v.sig.max(0.0);
                    v.nu = v.nu.max(0.0);
                }
            }
        }
    }

    /// Whether any side is hard (only hard sides can make the QP infeasible).
    pub fn any_hard(&self) -> bool {
        self.any
            && self
                .sides
                .iter()
                .flatten()
                .flatten()
                .any(|s| (s.on && !s.soft) || s.eq)
    }

    /// For a Farkas certificate at stage `k`: the rows' forces `Σ (λ_ub − λ_lb)[c; d]`, their
    /// value `Σ λ_lb lb − λ_ub ub`, the largest multiplier of a soft side (which a certificate
    /// cannot use: its penalty's stationarity needs `λ = −ν ≤ 0`) and the largest multiplier.
    pub fn farkas<const NX: usize, const NU: usize>(
        &self,
        k: usize,
        rows: &[QpRow<NX, NU>],
    ) -> (SVector<f64, NX>, SVector<f64, NU>, f64, f64, f64) {
        let (mut fx, mut fu) = (SVector::<f64, NX>::zeros(), SVector::<f64, NU>::zeros());
        let (mut value, mut soft_max, mut lam_max) = (0.0, 0.0_f64, 0.0_f64);
        for (i, row) in rows.iter().enumerate() {
            let mut force = 0.0;
            if self.sides[k][i][0].eq {
                let (b, nu) = (self.sides[k][i][0].bound, self.it[k][i][0].lam);
                force = nu;
                value -= nu * b;
                lam_max = lam_max.max(nu.abs());
            }
            for j in 0..2 {
                let (sd, v) = (&self.sides[k][i][j], &self.it[k][i][j]);
                if !sd.on {
                    continue;
                }
                force += SIGN[j] * v.lam;
                value -= SIGN[j] * v.lam * sd.bound;
                lam_max = lam_max.max(v.lam.abs());
                if sd.soft {
                    soft_max = soft_max.max(v.lam.abs());
                }
            }
            fx.axpy(force, &row.c, 1.0);
            fu.axpy(force, &row.d, 1.0);
        }
        (fx, fu, value, soft_max, lam_max)
    }
}

/// Largest `α' ≤ alpha` with `v + α' d ≥ 0` (for `v > 0`).
#[inline]
fn max_step(v: f64, d: f64, alpha: f64) -> f64 {
    if d < 0.0 {
        alpha.min(-v / d)
    } else {
        alpha
    }
}
