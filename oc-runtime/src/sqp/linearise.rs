//! Building the QP of one SQP iteration: every interval linearised at the current iterate.
//!
//! With `r_k = y(x_k, u_k, p_k) − y_ref,k` and `J_k = [∂y/∂x, ∂y/∂u]`, the stage cost
//! `dt·½‖r_k‖²_W` has the (exact) gradient `dt·J'W r` and the Gauss–Newton Hessian `dt·J'WJ`; the
//! dynamics `x_{k+1} = F(x_k, u_k)` linearise to `dx_{k+1} = A dx_k + B du_k + (F(x_k, u_k) − x_{k+1})`,
//! and the bounds shift to `lb − z ≤ dz ≤ ub − z`. For the default outputs `y = [x; u]`,
//! `y_N = x` (`LeastSquares::IDENTITY_OUTPUT`) `J = I`: the products are blocks of `W`.
//!
//! With the exact Hessian ([`Hessian::Exact`]) each stage block also holds the curvature of the
//! Lagrangian `L = f + Σ_k π_k'(F(x_k, u_k) − x_{k+1})`: `∇²(π_k'F_k)` at the current dynamics
//! multipliers, and for a non-identity output `∇²((dt·W r_k)'y_k)`.

use std::time::Instant;

use nalgebra::{SMatrix, SVector};

use super::ocp::Ocp;
use super::settings::Hessian;
use crate::adjoint::Tape;
use crate::integrator::{
    output_hessian, output_linearise, rk4, rk4_hessian, rk4_linearise, terminal_output_hessian,
    terminal_output_linearise, to_array, to_vector, Curvature, Linearisation, OutputLinearisation,
};
use crate::model::{Dynamics, LeastSquares};
use crate::qp::OcpQp;

/// Memory of the linearisation: the per-interval cache and the tape of the second derivatives.
#[derive(Debug, Clone)]
pub(crate) struct LinearisationMemory<const NX: usize, const NU: usize, const NP: usize> {
    pub cache: LinearisationCache<NX, NU, NP>,
    pub tape: Tape,
}

impl<const NX: usize, const NU: usize, const NP: usize> LinearisationMemory<NX, NU, NP> {
    /// Memory for `n` intervals; the tape is sized by one second-order evaluation of the model
    /// (so that later ones do not allocate).
    pub fn new<M: Dynamics<NX, NU, NP>>(n: usize, dt: f64, substeps: usize) -> Self {
        let mut tape = Tape::with_capacity(0);
        let (x, u) = (SVector::<f64, NX>::zeros(), SVector::<f64, NU>::zeros());
        let p = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
        let lam = SVector::<f64, NX>::repeat(1.0);
        let (mut lin, mut curv) = (Linearisation::default(), Curvature::default());
        rk4_hessian::<M, NX, NU, NP>(
            &x, &u, &p, dt, substeps, &lam, &mut tape, &mut lin, &mut curv,
        );
        // Headroom for evaluations that branch into more operations.
        tape.reserve(tape.len());
        Self {
            cache: LinearisationCache::new(n),
            tape,
        }
    }
}

/// The intervals' last linearisations and the points they were taken at.
///
/// A full SQP ends by linearising at its solution only to check convergence; after
/// [`LinearisationCache::shift`] (with the solver's shift) intervals `0..N-1` of the next
/// problem sit exactly at points already linearised, so the next solve recomputes one interval
/// instead of `N`. Reuse needs bitwise equality of the state, the control and the parameter
/// slots (and, for the curvature, of the multipliers; `dt` and the substeps are fixed per
/// solver), so it never changes a result.
#[derive(Debug, Clone)]
pub(crate) struct LinearisationCache<const NX: usize, const NU: usize, const NP: usize> {
    entries: Vec<CachedInterval<NX, NU, NP>>,
    reused: usize,
}

#[derive(Debug, Clone, Copy)]
struct CachedInterval<const NX: usize, const NU: usize, const NP: usize> {
    x: SVector<f64, NX>,
    u: SVector<f64, NU>,
    p: SVector<f64, NP>,
    lin: Linearisation<NX, NU>,
    valid: bool,
    /// The multipliers the curvature was taken with, if it was.
    lam: SVector<f64, NX>,
    curv: Curvature<NX, NU>,
    has_curv: bool,
}

/// Bitwise equality (NaN never matches, `-0.0` does not match `0.0`).
fn same<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())
        && a.iter().all(|v| !v.is_nan())
}

impl<const NX: usize, const NU: usize, const NP: usize> LinearisationCache<NX, NU, NP> {
    /// An empty cache for `n` intervals.
    pub fn new(n: usize) -> Self {
        let empty = CachedInterval {
            x: SVector::zeros(),
            u: SVector::zeros(),
            p: SVector::zeros(),
            lin: Linearisation::default(),
            valid: false,
            lam: SVector::zeros(),
            curv: Curvature::default(),
            has_curv: false,
        };
        Self {
            entries: vec![empty; n],
            reused: 0,
        }
    }

    /// Moves every entry one interval forward (entry `k` takes entry `k+1`), as the solver's
    /// shift does with the trajectory; the last entry stays.
    pub fn shift(&mut self) {
        if self.entries.len() > 1 {
            self.entries.copy_within(1.., 0);
        }
    }

    /// Adds `t` times the cached curvature of every interval to the stage Hessians of `qp`
    /// (which must have been built at the same point with Gauss–Newton); `false` if an
    /// interval has no curvature cached.
    pub fn add_curvature(&self, qp: &mut OcpQp<NX, NU>, t: f64) -> bool {
        self.add_cached_curvature(qp, t, true)
    }

    /// Adds the curvature cached last for every interval, wherever and with whatever
    /// multipliers it was taken, to the stage Hessians of `qp` (built with Gauss–Newton at the
    /// current iterate): the previous iteration's curvature with this iteration's Jacobians.
    /// `false` (nothing added) if an interval has no linearisation cached.
    pub fn add_previous_curvature(&self, qp: &mut OcpQp<NX, NU>) -> bool {
        self.add_cached_curvature(qp, 1.0, false)
    }

    /// `t` times the cached curvature into `qp`; with `here`, only if every interval's was
    /// taken at its current point.
    fn add_cached_curvature(&self, qp: &mut OcpQp<NX, NU>, t: f64, here: bool) -> bool {
        if !self
            .entries
            .iter()
            .all(|e| e.valid && (e.has_curv || !here))
        {
            return false;
        }
        for (st, e) in qp.stages.iter_mut().zip(&self.entries) {
            st.q += e.curv.xx * t;
            st.s += e.curv.ux * t;
            st.r += e.curv.uu * t;
        }
        true
    }

    /// How many interval linearisations were reused so far.
    #[cfg(test)]
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// The linearisation of interval `k` at `(x, u, p)` and, with `lam`, the curvature of
    /// `lam'F` there: the cached ones if they were taken at exactly this point, else fresh ones
    /// (which replace them).
    #[allow(clippy::too_many_arguments)]
    pub fn linearise<M: Dynamics<NX, NU, NP>>(
        &mut self,
        k: usize,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        p: &SVector<f64, NP>,
        lam: Option<&SVector<f64, NX>>,
        dt: f64,
        substeps: usize,
        tape: &mut Tape,
    ) -> (&Linearisation<NX, NU>, Option<&Curvature<NX, NU>>) {
        let e = &mut self.entries[k];
        let point = e.valid && same(&e.x, x) && same(&e.u, u) && same(&e.p, p);
        match lam {
            None => {
                if point {
                    self.reused += 1;
                } else {
                    rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, substeps, &mut e.lin);
                    e.has_curv = false;
                }
            }
            Some(lam) => {
                if point && e.has_curv && same(&e.lam, lam) {
                    self.reused += 1;
                } else if lam.iter().all(|&l| l == 0.0) {
                    // Zero multipliers: no curvature (the first iteration of a cold start).
                    if !point {
                        rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, substeps, &mut e.lin);
                    }
                    e.curv = Curvature::default();
                    e.lam = *lam;
                    e.has_curv = true;
                } else {
                    rk4_hessian::<M, NX, NU, NP>(
                        x,
                        u,
                        p,
                        dt,
                        substeps,
                        lam,
                        tape,
                        &mut e.lin,
                        &mut e.curv,
                    );
                    e.lam = *lam;
                    e.has_curv = true;
                }
            }
        }
        e.x = *x;
        e.u = *u;
        e.p = *p;
        e.valid = true;
        // The curvature only when it was asked for (a Gauss–Newton build after an exact one
        // must not pick up the cached curvature).
        (&e.lin, (lam.is_some() && e.has_curv).then_some(&e.curv))
    }
}

/// How many stages [`build_qp_until`] linearises between two looks at the clock (a look costs
/// about as much as 1 % of a small model's stage).
const STAGES_PER_CLOCK_LOOK: usize = 8;

/// Fills `qp` with the linearisation at `(xs, us)` and returns the cost there. With
/// [`Hessian::Exact`], the stage blocks include the curvature of the Lagrangian at the dynamics
/// multipliers `pi` (and of non-identity outputs). It stops once the clock passes `deadline`,
/// returning `None` with `qp` only partly built (a solve's budget,
/// [`super::SqpSettings::max_time`], can run out in its first linearisation when `N` is large).
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_qp_until<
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
    pi: &[SVector<f64, NX>],
    hessian: Hessian,
    dt: f64,
    substeps: usize,
    mem: &mut LinearisationMemory<NX, NU, NP>,
    qp: &mut OcpQp<NX, NU>,
    deadline: Option<Instant>,
) -> Option<f64>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let exact = hessian == Hessian::Exact;
    let n = us.len();
    let mut out = OutputLinearisation::<NX, NU, NY>::default();
    let mut out_curv = Curvature::<NX, NU>::default();
    let mut cost = 0.0;
    for k in 0..n {
        if let Some(d) = deadline {
            if k % STAGES_PER_CLOCK_LOOK == 0 && Instant::now() >= d {
                return None;
            }
        }
        let (x, u, p) = (&xs[k], &us[k], &ocp.p[k]);
        let (lin, curv) = mem.cache.linearise::<M>(
            k,
            x,
            u,
            p,
            exact.then_some(&pi[k]),
            dt,
            substeps,
            &mut mem.tape,
        );
        let st = &mut qp.stages[k];
        st.a = lin.a;
        st.b = lin.b;
        st.c = lin.x_next - xs[k + 1];
        let w = &ocp.w[k];
        if M::IDENTITY_OUTPUT && NY == NX + NU {
            // y = [x; u], J = I: the Hessian is dt·W in blocks, the gradient dt·W r.
            let r = SVector::<f64, NY>::from_fn(|i, _| {
                (if i < NX { x[i] } else { u[i - NX] }) - ocp.y_ref[k][i]
            });
            let wr = w * r;
            cost += 0.5 * dt * r.dot(&wr);
            st.q = w.fixed_view::<NX, NX>(0, 0) * dt;
            st.s = w.fixed_view::<NU, NX>(NX, 0) * dt;
            st.r = w.fixed_view::<NU, NU>(NX, NX) * dt;
            st.qv = wr.fixed_rows::<NX>(0) * dt;
            st.rv = wr.fixed_rows::<NU>(NX) * dt;
        } else {
            output_linearise::<M, NX, NU, NP, NY, NYN>(x, u, p, &mut out);
            let r = out.y - ocp.y_ref[k];
            let wr = w * r;
            cost += 0.5 * dt * r.dot(&wr);
            let wcx: SMatrix<f64, NY, NX> = w * out.dydx;
            let wcu: SMatrix<f64, NY, NU> = w * out.dydu;
            st.q = out.dydx.tr_mul(&wcx) * dt;
            st.s = out.dydu.tr_mul(&wcx) * dt;
            st.r = out.dydu.tr_mul(&wcu) * dt;
            st.qv = out.dydx.tr_mul(&wr) * dt;
            st.rv = out.dydu.tr_mul(&wr) * dt;
            if exact {
                output_hessian::<M, NX, NU, NP, NY, NYN>(
                    x,
                    u,
                    p,
                    &(wr * dt),
                    &mut mem.tape,
                    &mut out_curv,
                );
                add_curvature(st, &out_curv);
            }
        }
        if let Some(c) = curv {
            add_curvature(st, c);
        }
        st.u_lb = ocp.u_lb[k] - u;
        st.u_ub = ocp.u_ub[k] - u;
        st.x_lb = ocp.x_lb[k] - x;
        st.x_ub = ocp.x_ub[k] - x;
    }
    let (x, p) = (&xs[n], &ocp.p[n]);
    let t = &mut qp.terminal;
    if M::IDENTITY_TERMINAL_OUTPUT && NYN == NX {
        let rn = SVector::<f64, NYN>::from_fn(|i, _| x[i] - ocp.y_ref_n[i]);
        let wrn = ocp.w_n * rn;
        cost += 0.5 * rn.dot(&wrn);
        t.q = ocp.w_n.fixed_view::<NX, NX>(0, 0).into_owned();
        t.qv = wrn.fixed_rows::<NX>(0).into_owned();
    } else {
        let mut yn = SVector::<f64, NYN>::zeros();
        let mut cn = SMatrix::<f64, NYN, NX>::zeros();
        terminal_output_linearise::<M, NX, NU, NP, NY, NYN>(x, p, &mut yn, &mut cn);
        let rn = yn - ocp.y_ref_n;
        let wrn = ocp.w_n * rn;
        cost += 0.5 * rn.dot(&wrn);
        t.q = cn.tr_mul(&(ocp.w_n * cn));
        t.qv = cn.tr_mul(&wrn);
        if exact {
            t.q += terminal_output_hessian::<M, NX, NU, NP, NY, NYN>(x, p, &wrn, &mut mem.tape);
        }
    }
    t.x_lb = ocp.x_lb[n] - x;
    t.x_ub = ocp.x_ub[n] - x;
    Some(cost)
}

fn add_curvature<const NX: usize, const NU: usize>(
    st: &mut crate::qp::QpStage<NX, NU>,
    c: &Curvature<NX, NU>,
) {
    st.q += c.xx;
    st.s += c.ux;
    st.r += c.uu;
}

/// Cost and ℓ1 norm of the dynamics defects at `(xs, us)` (with the initial-state embedding
/// `x̂_0 − x_0`), without derivatives (line search); each interval's defect into `defects`.
/// With general constraints, the cost has the soft sides' penalties and the norm the hard
/// sides' violations (`constraints`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn cost_and_defects<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    x0: &SVector<f64, NX>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    substeps: usize,
    mut defects: Option<&mut [SVector<f64, NX>]>,
) -> (f64, f64)
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let n = us.len();
    let mut cost = 0.0;
    let mut l1 = (x0 - xs[0]).lp_norm(1);
    for k in 0..n {
        let (xa, ua, pa) = (to_array(&xs[k]), to_array(&us[k]), to_array(&ocp.p[k]));
        let d = to_vector(&rk4::<M, f64, NX, NU, NP>(&xa, &ua, &pa, dt, substeps)) - xs[k + 1];
        l1 += d.lp_norm(1);
        if let Some(out) = defects.as_deref_mut() {
            out[k] = d;
        }
        let r = to_vector(&M::output(&xa, &ua, &pa)) - ocp.y_ref[k];
        cost += 0.5 * dt * r.dot(&(ocp.w[k] * r));
    }
    let rn = to_vector(&M::terminal_output(&to_array(&xs[n]), &to_array(&ocp.p[n]))) - ocp.y_ref_n;
    cost += 0.5 * rn.dot(&(ocp.w_n * rn));
    if ocp.has_constraints() && ocp.rows_bounded() {
        let (penalty, violation) = ocp.constraint_terms::<M>(xs, us);
        cost += penalty;
        l1 += violation;
    }
    (cost, l1)
}

/// The single-shooting trajectory of the controls `us` from `x0` into `xs`
/// (`x_0 = x0`, `x_{k+1} = F(x_k, u_k)`): a point without dynamics defects. `false` if a state
/// came out non-finite (then `xs` holds the partial rollout).
pub(crate) fn rollout<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    x0: &SVector<f64, NX>,
    xs: &mut [SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    substeps: usize,
) -> bool
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    xs[0] = *x0;
    for k in 0..us.len() {
        let (xa, ua, pa) = (to_array(&xs[k]), to_array(&us[k]), to_array(&ocp.p[k]));
        xs[k + 1] = to_vector(&rk4::<M, f64, NX, NU, NP>(&xa, &ua, &pa, dt, substeps));
        if !crate::finite::all_finite(xs[k + 1].as_slice()) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_model::{Unicycle, UnicycleGeneralOutput, UnicycleHeading, NP, NU, NX};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const DT: f64 = 0.1;

    fn random<const D: usize>(rng: &mut ChaCha8Rng, scale: f64) -> SVector<f64, D> {
        SVector::from_fn(|_, _| rng.random_range(-scale..scale))
    }

    fn dense_psd<const D: usize>(rng: &mut ChaCha8Rng) -> SMatrix<f64, D, D> {
        let a = SMatrix::<f64, D, D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        a.transpose() * a + SMatrix::identity() * 0.1
    }

    /// A random OCP of horizon `n` with dense weights, and a random iterate with multipliers.
    #[allow(clippy::type_complexity)]
    fn problem<const NY: usize, const NYN: usize>(
        n: usize,
        seed: u64,
    ) -> (
        Ocp<NX, NU, NP, NY, NYN>,
        Vec<SVector<f64, NX>>,
        Vec<SVector<f64, NU>>,
        Vec<SVector<f64, NX>>,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ocp = Ocp::new(
            n,
            SVector::repeat(-2.0),
            SVector::repeat(2.0),
            SVector::repeat(0.3),
        );
        for k in 0..n {
            ocp.w[k] = dense_psd(&mut rng);
            ocp.y_ref[k] = random(&mut rng, 1.0);
        }
        ocp.w_n = dense_psd(&mut rng);
        ocp.y_ref_n = random(&mut rng, 1.0);
        let xs = (0..=n).map(|_| random(&mut rng, 1.0)).collect();
        let us = (0..n).map(|_| random(&mut rng, 1.5)).collect();
        let pi = (0..n).map(|_| random(&mut rng, 2.0)).collect();
        (ocp, xs, us, pi)
    }

    fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= tol * (1.0 + y.abs()),
                "{what}[{i}]: {x} vs {y}"
            );
        }
    }

    #[test]
    fn rollout_is_the_analytic_trajectory_and_has_no_defects() {
        // No drag, constant acceleration, no turning: `p(t) = (v0 t + a t²/2)(cos θ0, sin θ0)`,
        // a polynomial of degree 2, which RK4 integrates exactly.
        let n = 8;
        let mut ocp = Ocp::<NX, NU, NP, 6, 4>::new(
            n,
            SVector::repeat(-2.0),
            SVector::repeat(2.0),
            SVector::repeat(0.0),
        );
        ocp.p.iter_mut().for_each(|p| *p = SVector::zeros());
        let (th0, v0, a) = (0.7_f64, 0.5, 1.5);
        let x0 = SVector::<f64, NX>::new(0.2, -0.1, th0, v0);
        let us = vec![SVector::<f64, NU>::new(a, 0.0); n];
        let mut xs = vec![SVector::<f64, NX>::repeat(9.0); n + 1];
        assert!(rollout::<Unicycle, NX, NU, NP, 6, 4>(
            &ocp, &x0, &mut xs, &us, DT, 1
        ));
        for (k, x) in xs.iter().enumerate() {
            let t = k as f64 * DT;
            let d = v0 * t + 0.5 * a * t * t;
            let exact =
                SVector::<f64, NX>::new(0.2 + d * th0.cos(), -0.1 + d * th0.sin(), th0, v0 + a * t);
            assert!((x - exact).amax() < 1e-13, "k = {k}: {x} vs {exact}");
        }
        let (_, defects) =
            cost_and_defects::<Unicycle, NX, NU, NP, 6, 4>(&ocp, &x0, &xs, &us, DT, 1, None);
        assert!(defects < 1e-13, "{defects}");
    }

    #[test]
    fn the_identity_output_shortcut_builds_the_same_qp_as_the_dual_number_path() {
        let n = 6;
        let (ocp, xs, us, pi) = problem::<6, 4>(n, 7);
        for hessian in [Hessian::GaussNewton, Hessian::Exact] {
            let mut fast = OcpQp::<NX, NU>::new(n);
            let mut general = OcpQp::<NX, NU>::new(n);
            let mut m1 = LinearisationMemory::new::<Unicycle>(n, DT, 1);
            let mut m2 = LinearisationMemory::new::<UnicycleGeneralOutput>(n, DT, 1);
            let c1 = build_qp_until::<Unicycle, NX, NU, NP, 6, 4>(
                &ocp, &xs, &us, &pi, hessian, DT, 1, &mut m1, &mut fast, None,
            )
            .expect("no deadline");
            let c2 = build_qp_until::<UnicycleGeneralOutput, NX, NU, NP, 6, 4>(
                &ocp,
                &xs,
                &us,
                &pi,
                hessian,
                DT,
                1,
                &mut m2,
                &mut general,
                None,
            )
            .expect("no deadline");
            assert!((c1 - c2).abs() <= 1e-12 * c2.abs(), "cost {c1} vs {c2}");
            for k in 0..n {
                let (a, b) = (&fast.stages[k], &general.stages[k]);
                close(a.q.as_slice(), b.q.as_slice(), 1e-12, "Q");
                close(a.s.as_slice(), b.s.as_slice(), 1e-12, "S");
                close(a.r.as_slice(), b.r.as_slice(), 1e-12, "R");
                close(a.qv.as_slice(), b.qv.as_slice(), 1e-12, "q");
                close(a.rv.as_slice(), b.rv.as_slice(), 1e-12, "r");
                close(a.a.as_slice(), b.a.as_slice(), 1e-12, "A");
                close(a.b.as_slice(), b.b.as_slice(), 1e-12, "B");
            }
            close(
                fast.terminal.q.as_slice(),
                general.terminal.q.as_slice(),
                1e-12,
                "Q_N",
            );
            close(
                fast.terminal.qv.as_slice(),
                general.terminal.qv.as_slice(),
                1e-12,
                "q_N",
            );
        }
    }

    /// The QP of [`UnicycleHeading`] (two RK4 substeps) built fresh at `(xs, us, pi)`.
    fn heading_qp(
        ocp: &Ocp<NX, NU, NP, 7, 4>,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
        pi: &[SVector<f64, NX>],
        hessian: Hessian,
    ) -> OcpQp<NX, NU> {
        let n = us.len();
        let mut qp = OcpQp::<NX, NU>::new(n);
        let mut mem = LinearisationMemory::new::<UnicycleHeading>(n, DT, 2);
        build_qp_until::<UnicycleHeading, NX, NU, NP, 7, 4>(
            ocp, xs, us, pi, hessian, DT, 2, &mut mem, &mut qp, None,
        )
        .expect("no deadline");
        qp
    }

    /// The gradient of the Lagrangian `L = f + Σ π_k'(F_k − x_{k+1})` in `(x_k, u_k)`, from the
    /// Gauss–Newton QP (whose gradient and Jacobians are exact): `(q + A'π, r + B'π)`.
    fn lagrangian_gradient(
        ocp: &Ocp<NX, NU, NP, 7, 4>,
        xs: &[SVector<f64, NX>],
        us: &[SVector<f64, NU>],
        pi: &[SVector<f64, NX>],
        k: usize,
    ) -> SVector<f64, 6> {
        let qp = heading_qp(ocp, xs, us, pi, Hessian::GaussNewton);
        let st = &qp.stages[k];
        let gx = st.qv + st.a.tr_mul(&pi[k]);
        let gu = st.rv + st.b.tr_mul(&pi[k]);
        SVector::from_fn(|i, _| if i < NX { gx[i] } else { gu[i - NX] })
    }

    #[test]
    fn the_exact_hessian_is_the_finite_difference_of_the_lagrangian_gradient() {
        let n = 4;
        for seed in 0..5 {
            let (ocp, xs, us, pi) = problem::<7, 4>(n, 100 + seed);
            let qp = heading_qp(&ocp, &xs, &us, &pi, Hessian::Exact);
            let h = 1e-6;
            for k in 0..n {
                let st = &qp.stages[k];
                for j in 0..NX + NU {
                    let (mut xp, mut xm) = (xs.clone(), xs.clone());
                    let (mut up, mut um) = (us.clone(), us.clone());
                    if j < NX {
                        xp[k][j] += h;
                        xm[k][j] -= h;
                    } else {
                        up[k][j - NX] += h;
                        um[k][j - NX] -= h;
                    }
                    let col = (lagrangian_gradient(&ocp, &xp, &up, &pi, k)
                        - lagrangian_gradient(&ocp, &xm, &um, &pi, k))
                        / (2.0 * h);
                    for i in 0..NX + NU {
                        let exact = match (i < NX, j < NX) {
                            (true, true) => st.q[(i, j)],
                            (false, true) => st.s[(i - NX, j)],
                            (true, false) => st.s[(j - NX, i)],
                            (false, false) => st.r[(i - NX, j - NX)],
                        };
                        assert!(
                            (exact - col[i]).abs() <= 1e-6 * (1.0 + exact.abs()),
                            "seed {seed} stage {k} entry ({i}, {j}): {exact} vs fd {}",
                            col[i]
                        );
                    }
                }
            }
            // Terminal: the Hessian of ½‖y_N − ref‖²_W exactly, against differences of q_N.
            let grad_n = |x: SVector<f64, NX>| {
                let mut xs2 = xs.clone();
                xs2[n] = x;
                heading_qp(&ocp, &xs2, &us, &pi, Hessian::GaussNewton)
                    .terminal
                    .qv
            };
            for j in 0..NX {
                let (mut a, mut b) = (xs[n], xs[n]);
                a[j] += h;
                b[j] -= h;
                let col = (grad_n(a) - grad_n(b)) / (2.0 * h);
                for i in 0..NX {
                    let exact = qp.terminal.q[(i, j)];
                    assert!(
                        (exact - col[i]).abs() <= 1e-6 * (1.0 + exact.abs()),
                        "terminal ({i}, {j}): {exact} vs {}",
                        col[i]
                    );
                }
            }
        }
    }

    #[test]
    fn cached_qps_are_the_fresh_ones_and_a_shift_reuses_all_but_the_last_interval() {
        let n = 8;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut ocp, mut xs, mut us, mut pi) = problem::<6, 4>(n, 3);
        for hessian in [Hessian::GaussNewton, Hessian::Exact] {
            ocp.p[2][0] = 0.3;
            let mut mem = LinearisationMemory::new::<Unicycle>(n, DT, 1);
            let before = mem.cache.reused();
            let check = |ocp: &Ocp<NX, NU, NP, 6, 4>,
                         xs: &[SVector<f64, NX>],
                         us: &[SVector<f64, NU>],
                         pi: &[SVector<f64, NX>],
                         mem: &mut LinearisationMemory<NX, NU, NP>| {
                let mut fresh_mem = LinearisationMemory::new::<Unicycle>(n, DT, 1);
                let (mut fresh, mut cached) = (OcpQp::<NX, NU>::new(n), OcpQp::<NX, NU>::new(n));
                let c1 = build_qp_until::<Unicycle, NX, NU, NP, 6, 4>(
                    ocp,
                    xs,
                    us,
                    pi,
                    hessian,
                    DT,
                    1,
                    &mut fresh_mem,
                    &mut fresh,
                    None,
                )
                .expect("no deadline");
                let c2 = build_qp_until::<Unicycle, NX, NU, NP, 6, 4>(
                    ocp,
                    xs,
                    us,
                    pi,
                    hessian,
                    DT,
                    1,
                    mem,
                    &mut cached,
                    None,
                )
                .expect("no deadline");
                assert_eq!(c1.to_bits(), c2.to_bits());
                assert_eq!(fresh, cached);
            };
            check(&ocp, &xs, &us, &pi, &mut mem);
            assert_eq!(mem.cache.reused() - before, 0);
            // The same point again: every interval reused.
            check(&ocp, &xs, &us, &pi, &mut mem);
            assert_eq!(mem.cache.reused() - before, n);
            // The solver's shift: stage k takes stage k+1, a new last control and state.
            xs.rotate_left(1);
            us.rotate_left(1);
            pi.rotate_left(1);
            us[n - 1] = random(&mut rng, 1.5);
            xs[n] = random(&mut rng, 1.0);
            mem.cache.shift();
            check(&ocp, &xs, &us, &pi, &mut mem);
            assert_eq!(mem.cache.reused() - before, n + (n - 1));
            // New parameter slots at one stage: that interval is linearised again.
            ocp.p[2][0] = 0.7;
            check(&ocp, &xs, &us, &pi, &mut mem);
            assert_eq!(mem.cache.reused() - before, n + 2 * (n - 1));
            if hessian == Hessian::Exact {
                // New multipliers at one stage: its curvature is taken again.
                pi[4][1] += 0.5;
                check(&ocp, &xs, &us, &pi, &mut mem);
                assert_eq!(mem.cache.reused() - before, n + 3 * (n - 1));
            }
        }
    }
}
