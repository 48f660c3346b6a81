//! Convexity of the QP with the exact Hessian: inertia correction on the reduced Hessian.
//!
//! The exact Hessian `∇²L` of a stage can be indefinite (the dynamics' curvature weighted by the
//! multipliers has either sign). The QP is still strictly convex, and its step a descent
//! direction of the merit function, as long as the Hessian is positive definite on the null
//! space of the linearised dynamics: with `x_0` fixed, on the controls, which the Riccati
//! recursion tests pivot by pivot ([`ReducedHessianCheck`]). Only when a pivot fails is the
//! Hessian shifted, by `δ I` on every stage's `Q_k`, `R_k` and on `Q_N`, with `δ` raised until
//! the recursion succeeds — IPOPT's inertia correction (Wächter & Biegler 2006, §3.1) on the
//! Riccati pivots, as fatrop does:
//!
//! ```text
//! δ_0 = max(δ_min, δ_last / 3) if a shift was needed before, else δ_first;   δ ← 8 δ (100 δ
//! the first time) until the reduced Hessian is positive definite
//! ```
//!
//! A generic conic back end (clarabel) needs more: the whole Hessian positive semidefinite, not
//! only its reduced form. For it ([`Convexity::Stagewise`]) the test is that every stage block
//! `[Q S'; S R]` is positive definite (`R ≻ 0` and its Schur complement `Q − S'R⁻¹S ≻ 0`, by
//! Cholesky) and `Q_N ≻ 0`; the shift is the same.
//!
//! # Inputs at their bounds
//!
//! A minimum with saturated inputs often has negative curvature along them (the cost would
//! keep decreasing beyond the bound), and second-order sufficiency asks for positive curvature
//! only on the directions the active bounds leave free. A shift of the whole Hessian large
//! enough to hide that curvature would slow the SQP to a crawl exactly on the saturated problems.
//! So the correction first shifts only the diagonal of `R_k` at the inputs that sit at one of
//! their bounds at the linearisation point (within [`InertiaSettings::active_tol`] of the bound's
//! width) and are held there by a multiplier above [`InertiaSettings::held_multiplier`]: while
//! such an input stays at its bound its step is 0 and the shift does not change the QP's
//! solution; if it leaves the bound, its step is damped. Only if that does not make the QP
//! convex is the whole Hessian shifted — by the RTI preparation, which has one QP per sample.
//! The full SQP, in a run of non-convex iterations, first tries the shift at every input the
//! last QP held at a bound, wherever the iterate is ([`Pins::Held`]: after a step the line
//! search cut, those inputs lie short of the bound). Otherwise it takes the Gauss–Newton
//! Hessian plus the largest fraction (1/2, 1/4, …, 1/32) of the dynamics' curvature that
//! passes the test, or plain Gauss–Newton (positive
//! semidefinite by construction), and keeps the exact one for the iterations where it is
//! convex, which near a strict local minimum is all of them. Measured on 300 random BlueROV2 problems
//! (`oc bench robustness --count 300 --hessian exact`, cold start): Gauss–Newton fallback 99.0 %
//! converged, a whole-Hessian shift of at most 1e-4 (relative) 98.3 %, at most 1e-2 84.3 %
//! (the shifted steps are short and the SQP runs into its iteration limit).
//!
//! `δ` is relative to the size of the Hessian (`1 + max |diag|`). Near a strict local minimum the
//! exact Hessian's reduced form is positive definite, so no shift is applied there and the SQP
//! converges quadratically. Per-stage eigenvalue projection (acados' `PROJECT`) would convexify
//! every stage block even where the whole problem is convex, changing the Newton step exactly
//! where it should be kept.

use nalgebra::{SMatrix, SVector};

use super::settings::InertiaSettings;
use crate::qp::{Convexity, OcpQp, QpSolution, ReducedHessianCheck};

/// Room for the grid of shifts at the held inputs: 0 and `first_shift · 100^j` below
/// `max_shift` (eight with the defaults).
const HELD_GRID: usize = 32;

/// The inertia correction's state: its workspace and the last shift.
#[derive(Debug, Clone)]
pub(crate) struct InertiaCorrection<const NX: usize, const NU: usize> {
    check: ReducedHessianCheck<NX, NU>,
    last: f64,
    /// The diagonals of the `R_k` before the shift of the inputs at their bounds.
    r_diag: Vec<SVector<f64, NU>>,
    /// Per stage and input: at a bound and held there by its multiplier (shifted in phase 1).
    pins: Vec<[bool; NU]>,
    /// Per stage 0..=N and general constraint: a hard side at its bound and held there, the
    /// rows' counterpart of `pins` (phase 1 adds `δ [c; d][c; d]'`).
    row_pins: Vec<Vec<bool>>,
    /// The blocks `(Q_k, S_k, R_k)` before phase 1 shifted a stage with a pinned row, and
    /// `Q_N`.
    saved: Vec<(
        SMatrix<f64, NX, NX>,
        SMatrix<f64, NU, NX>,
        SMatrix<f64, NU, NU>,
    )>,
    saved_qn: SMatrix<f64, NX, NX>,
    /// Whether phase 1 refuses a shift that only the largest allowed passes (see
    /// [`InertiaCorrection::refuse_largest_shift`]).
    refuse_largest: bool,
}

impl<const NX: usize, const NU: usize> InertiaCorrection<NX, NU> {
    /// Whether phase 1 refuses (returns `None` for) a shift of the held inputs that only the
    /// largest allowed makes pass. Such a shift freezes the held inputs where they are; with
    /// the curvature of a model's own rows in the Hessian it left the stationarity of the
    /// BlueROV2 around an obstacle converging by 1 % per iteration (50 iterations from 2e-3 to
    /// 1.3e-3), where the fallback converges. Pinned rows are always refused so.
    pub fn refuse_largest_shift(&mut self, refuse: bool) {
        self.refuse_largest = refuse;
    }

    /// For horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            check: ReducedHessianCheck::new(n),
            last: 0.0,
            r_diag: vec![SVector::zeros(); n],
            pins: vec![[false; NU]; n],
            row_pins: vec![Vec::new(); n + 1],
            saved: vec![(SMatrix::zeros(), SMatrix::zeros(), SMatrix::zeros()); n],
            saved_qn: SMatrix::zeros(),
            refuse_largest: false,
        }
    }

    /// Forgets the last shift (a new problem).
    pub fn reset(&mut self) {
        self.last = 0.0;
    }

    /// Makes the reduced Hessian of `qp` positive definite, shifting it only if needed: first at
    /// the inputs held at their bounds by the multipliers `mult` (which `pins` selects), then,
    /// with `whole`, the whole Hessian by at most `settings.max_shift` (relative to its size).
    /// Returns the absolute shift applied (0 if none), or `None` (and the Hessian as it was) if
    /// no allowed shift made it positive definite.
    pub fn apply(
        &mut self,
        qp: &mut OcpQp<NX, NU>,
        mult: &QpSolution<NX, NU>,
        convexity: Convexity,
        settings: &InertiaSettings,
        whole: bool,
        pins: Pins,
    ) -> Option<f64> {
        self.check.set_pivot_tol(settings.pivot_tol);
        // Non-finite data never passes the test: no shift helps.
        let scale = hessian_scale(qp);
        if !scale.is_finite() {
            return None;
        }
        let mut any_held = false;
        for (k, (p, st)) in self.pins.iter_mut().zip(&qp.stages).enumerate() {
            for (i, held_i) in p.iter_mut().enumerate() {
                *held_i = held(
                    st.u_lb[i],
                    st.u_ub[i],
                    mult.lam_u_lb[k][i],
                    mult.lam_u_ub[k][i],
                    pins,
                    settings,
                );
                any_held |= *held_i;
            }
        }
        let rows_held = qp.has_rows() && pin_rows(&mut self.row_pins, qp, mult, pins, settings);
        if rows_held {
            for (sv, st) in self.saved.iter_mut().zip(&qp.stages) {
                *sv = (st.q, st.s, st.r);
            }
            self.saved_qn = qp.terminal.q;
        }
        // The shifts at inputs and of the whole Hessian change only diagonals of `Q_k` and
        // `R_k`: after the first test the check keeps its transposes of `A_k`, `B_k`, `S_k`. A
        // pinned row with state and input coefficients changes `S_k` too.
        let mut tested = false;
        let mut convex = |qp: &OcpQp<NX, NU>| match convexity {
            Convexity::Reduced if !rows_held && std::mem::replace(&mut tested, true) => {
                self.check.positive_definite_same_coupling(qp)
            }
            Convexity::Reduced => self.check.positive_definite(qp),
            Convexity::Stagewise => stages_positive_definite(qp),
        };
        let set_pinned =
            |qp: &mut OcpQp<NX, NU>, d: f64, r_diag: &[SVector<f64, NU>], pins: &[[bool; NU]]| {
                if rows_held {
                    set_pinned_rows(qp, d, &self.saved, &self.saved_qn, pins, &self.row_pins);
                } else {
                    set_pinned(qp, d, r_diag, pins);
                }
            };
        if any_held || rows_held {
            // Phase 1: the inputs at their bounds only. The shift adds a positive semidefinite
            // term, so whether the reduced Hessian is positive definite is monotone in it: the
            // largest shift is tested first (if it fails, so do the smaller ones and no shift at
            // all, as at every Gauss–Newton fallback), then the smallest of the grid `0,
            // δ_first·100^j` that works is found from `held_search_start`. The shifts are set
            // from the saved diagonal, which is restored exactly.
            for (d, st) in self.r_diag.iter_mut().zip(&qp.stages) {
                *d = st.r.diagonal();
            }
            let max = settings.max_shift * scale;
            set_pinned(qp, max, &self.r_diag, &self.pins);
            if convex(qp) {
                let mut grid = [0.0; HELD_GRID];
                let mut len = 1;
                let mut delta = settings.first_shift * scale;
                while delta < max && len < HELD_GRID {
                    grid[len] = delta;
                    len += 1;
                    delta *= 100.0;
                }
                let mut works = |j: usize, qp: &mut OcpQp<NX, NU>| {
                    set_pinned(qp, grid[j], &self.r_diag, &self.pins);
                    convex(qp)
                };
                let mut j = settings.held_search_start.min(len - 1);
                let found = if works(j, qp) {
                    while j > 0 && works(j - 1, qp) {
                        j -= 1;
                    }
                    Some(j)
                } else {
                    j += 1;
                    while j < len && !works(j, qp) {
                        j += 1;
                    }
                    (j < len).then_some(j)
                };
                // With pinned rows, a shift that only the largest allowed passes freezes the
                // rows where they are (their multipliers and the stationarity then converge
                // linearly at best): the fallback takes over instead.
                if found.is_none() && (rows_held || self.refuse_largest) {
                    set_pinned(qp, 0.0, &self.r_diag, &self.pins);
                    return None;
                }
                let delta = found.map_or(max, |j| grid[j]);
                set_pinned(qp, delta, &self.r_diag, &self.pins);
                if delta == 0.0 {
                    self.last = 0.0;
                }
                return Some(delta);
            }
            set_pinned(qp, 0.0, &self.r_diag, &self.pins);
        } else if convex(qp) {
            self.last = 0.0;
            return Some(0.0);
        }
        if !whole {
            return None;
        }
        // Phase 2: the whole Hessian, up to `max_shift` (relative).
        let mut delta = if self.last > 0.0 {
            (self.last / 3.0).max(settings.min_shift * scale)
        } else {
            settings.first_shift * scale
        };
        let growth = if self.last > 0.0 { 8.0 } else { 100.0 };
        let mut applied = 0.0;
        loop {
            shift(qp, delta - applied);
            applied = delta;
            if convex(qp) {
                self.last = delta;
                return Some(delta);
            }
            delta *= growth;
            if delta > settings.max_shift * scale {
                shift(qp, -applied);
                return None;
            }
        }
    }
}

/// Whether every stage block `[Q S'; S R]` and `Q_N` is positive definite (to a relative margin
/// of 1e-12 of the Hessian's size).
fn stages_positive_definite<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> bool {
    let eps = 1e-12 * hessian_scale(qp);
    let pd = |mut m: SMatrix<f64, NX, NX>| {
        for i in 0..NX {
            m[(i, i)] -= eps;
        }
        m.cholesky().is_some()
    };
    qp.stages.iter().all(|st| {
        let mut r = st.r;
        for i in 0..NU {
            r[(i, i)] -= eps;
        }
        match r.cholesky() {
            Some(ch) => pd(st.q - st.s.transpose() * ch.solve(&st.s)),
            None => false,
        }
    }) && pd(qp.terminal.q)
}

/// `1 + max |diagonal entry|` of the stage Hessians.
fn hessian_scale<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> f64 {
    let mut m = 0.0_f64;
    for st in &qp.stages {
        for i in 0..NX {
            m = m.max(st.q[(i, i)].abs());
        }
        for i in 0..NU {
            m = m.max(st.r[(i, i)].abs());
        }
    }
    for i in 0..NX {
        m = m.max(qp.terminal.q[(i, i)].abs());
    }
    1.0 + m
}

/// Whether an input with shifted bounds `lb = lower − u`, `ub = upper − u` is to be shifted by
/// phase 1 under `pins`: held by a bound's multiplier above `held_multiplier`, and for
/// [`Pins::AtBound`] also at that bound (within `active_tol` of its width). An input at its
/// bound whose multiplier is zero is pushed off it by the gradient, and its curvature decides
/// the step: shifting it would only damp that step (an input 7e-6 from its bound with a zero
/// multiplier, shifted, moved 1.4e-6 per iteration for 50 iterations).
fn held(lb: f64, ub: f64, lam_lb: f64, lam_ub: f64, pins: Pins, s: &InertiaSettings) -> bool {
    let tol_lam = s.held_multiplier;
    match pins {
        Pins::AtBound => {
            let tol = s.active_tol * (ub - lb).clamp(1.0, 1e300);
            (lb >= -tol && lam_lb > tol_lam) || (ub <= tol && lam_ub > tol_lam)
        }
        Pins::Held => lam_lb > tol_lam || lam_ub > tol_lam,
    }
}

/// Sets `row_pins` to the hard sides of the general constraints that [`held`] would pin were
/// they inputs (the shifted bound and the multiplier of the side); whether any is. A hard
/// equality is not pinned: the back end's Newton systems always hold its weight, and the test
/// has it.
fn pin_rows<const NX: usize, const NU: usize>(
    row_pins: &mut [Vec<bool>],
    qp: &OcpQp<NX, NU>,
    mult: &QpSolution<NX, NU>,
    pins: Pins,
    s: &InertiaSettings,
) -> bool {
    {
        let mut any = false;
        for (k, (p, rows)) in row_pins.iter_mut().zip(&qp.rows).enumerate() {
            p.clear();
            let lam = mult.rows.get(k).map_or(&[][..], Vec::as_slice);
            for (i, row) in rows.iter().enumerate() {
                let l = lam.get(i).copied().unwrap_or_default();
                let hard = row.soft_lb.is_none() && row.soft_ub.is_none() && row.lb < row.ub;
                let pinned = hard && held(row.lb, row.ub, l.lam_lb, l.lam_ub, pins, s);
                any |= pinned;
                p.push(pinned);
            }
        }
        any
    }
}

/// Phase 1's shift with pinned rows: every block restored from `saved`, then
/// `d Σ [c; d][c; d]'` over the stage's pinned rows and `d` on the diagonal of `R_k` at the
/// pinned inputs.
fn set_pinned_rows<const NX: usize, const NU: usize>(
    qp: &mut OcpQp<NX, NU>,
    d: f64,
    saved: &[(
        SMatrix<f64, NX, NX>,
        SMatrix<f64, NU, NX>,
        SMatrix<f64, NU, NU>,
    )],
    saved_qn: &SMatrix<f64, NX, NX>,
    pins: &[[bool; NU]],
    row_pins: &[Vec<bool>],
) {
    let n = qp.horizon();
    for (k, (st, sv)) in qp.stages.iter_mut().zip(saved).enumerate() {
        (st.q, st.s, st.r) = *sv;
        for (row, _) in qp.rows[k].iter().zip(&row_pins[k]).filter(|(_, &p)| p) {
            st.q.ger(d, &row.c, &row.c, 1.0);
            st.s.ger(d, &row.d, &row.c, 1.0);
            st.r.ger(d, &row.d, &row.d, 1.0);
        }
        for (i, _) in pins[k].iter().enumerate().filter(|(_, &p)| p) {
            st.r[(i, i)] += d;
        }
    }
    qp.terminal.q = *saved_qn;
    for (row, _) in qp.rows[n].iter().zip(&row_pins[n]).filter(|(_, &p)| p) {
        qp.terminal.q.ger(d, &row.c, &row.c, 1.0);
    }
}

/// Which inputs phase 1 shifts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pins {
    /// Those at one of their bounds and held there by its multiplier.
    AtBound,
    /// Those the last QP held at a bound (a positive multiplier), wherever the iterate is: after
    /// a step the line search cut, an input the QP sent to its bound lies short of it, and its
    /// curvature decides the convexity test although the next QP will likely hold it again.
    /// The full SQP tries this only in a run of non-convex iterations
    /// ([`super::ConvexFallbackSettings::held_pins_after`]): the shift damps such an input's way
    /// to the bound.
    Held,
}

/// Sets the diagonal of `R_k` to `r_diag[k] + d` at every input of `pins`.
fn set_pinned<const NX: usize, const NU: usize>(
    qp: &mut OcpQp<NX, NU>,
    d: f64,
    r_diag: &[SVector<f64, NU>],
    pins: &[[bool; NU]],
) {
    for ((st, r), p) in qp.stages.iter_mut().zip(r_diag).zip(pins) {
        for i in 0..NU {
            if p[i] {
                st.r[(i, i)] = r[i] + d;
            }
        }
    }
}

/// Adds `d` to the diagonals of every `Q_k`, `R_k` and `Q_N`.
fn shift<const NX: usize, const NU: usize>(qp: &mut OcpQp<NX, NU>, d: f64) {
    for st in &mut qp.stages {
        for i in 0..NX {
            st.q[(i, i)] += d;
        }
        for i in 0..NU {
            st.r[(i, i)] += d;
        }
    }
    for i in 0..NX {
        qp.terminal.q[(i, i)] += d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::{QpRow, RowSolution};

    const S: InertiaSettings = InertiaSettings {
        first_shift: 1e-8,
        min_shift: 1e-12,
        max_shift: 1e6,
        held_search_start: 3,
        active_tol: 1e-6,
        held_multiplier: 1e-8,
        pivot_tol: 1e-12,
    };

    #[test]
    fn the_test_settings_are_the_defaults() {
        assert_eq!(S, InertiaSettings::default());
    }

    /// One stage, one state, one input at its lower bound (`u_lb = 0` in the shifted bounds)
    /// with negative curvature `R = −1`, and `Q = Q_N = 1`, `A = 1`, `B = 0`: the reduced
    /// Hessian is `R`, so only a shift of the input makes it positive definite.
    fn qp_at_bound() -> OcpQp<1, 1> {
        let mut qp = OcpQp::<1, 1>::new(1);
        let st = &mut qp.stages[0];
        st.a[(0, 0)] = 1.0;
        st.q[(0, 0)] = 1.0;
        st.r[(0, 0)] = -1.0;
        st.u_lb[0] = 0.0;
        st.u_ub[0] = 2.0;
        qp.terminal.q[(0, 0)] = 1.0;
        qp
    }

    #[test]
    fn an_input_held_by_the_last_qp_but_off_its_bound_is_shifted_only_when_asked() {
        // The input sits 0.5 above its lower bound (a cut step), which the last QP held.
        let mut qp = qp_at_bound();
        qp.stages[0].u_lb[0] = -0.5;
        let mut mult = QpSolution::<1, 1>::new(1);
        mult.lam_u_lb[0][0] = 0.5;
        let mut ic = InertiaCorrection::<1, 1>::new(1);
        assert_eq!(
            ic.apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound),
            None
        );
        assert_eq!(qp.stages[0].r[(0, 0)], -1.0, "left as it was");
        let delta = ic
            .apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::Held)
            .expect("the shift at the held input makes it convex");
        assert!((delta - 2.0).abs() < 1e-12, "{delta}");
        // Without a multiplier it is not held under either rule.
        let mut qp = qp_at_bound();
        qp.stages[0].u_lb[0] = -0.5;
        let free = QpSolution::<1, 1>::new(1);
        assert_eq!(
            ic.apply(&mut qp, &free, Convexity::Reduced, &S, false, Pins::Held),
            None
        );
    }

    #[test]
    fn an_input_held_at_its_bound_is_shifted_and_restored() {
        let mut qp = qp_at_bound();
        let mut mult = QpSolution::<1, 1>::new(1);
        mult.lam_u_lb[0][0] = 0.5;
        let mut ic = InertiaCorrection::<1, 1>::new(1);
        let delta = ic
            .apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound)
            .expect("the shift at the held input makes it convex");
        // The smallest of δ = 1e-8 · 100^j (relative to 1 + max |diag| = 2) above 1: 2e-8 · 1e8.
        assert!((delta - 2.0).abs() < 1e-12, "{delta}");
        assert_eq!(qp.stages[0].r[(0, 0)], -1.0 + delta);
    }

    #[test]
    fn the_shift_at_held_inputs_is_the_smallest_of_its_grid_that_works() {
        // One stage, `x_1 = x_0 + 0·u`: the reduced Hessian is `R`, positive definite exactly
        // when `R + δ > 0`. The grid is 0 and `(1 + max |diag|) · 1e-8 · 100^j`; the search
        // starts in its middle and must find the same shift as a scan from below, on either
        // side of its start.
        for r in [-3e3, -1.0, -1e-3, -1e-5, -1e-7, -1e-9, 0.5] {
            let mut qp = qp_at_bound();
            qp.stages[0].r[(0, 0)] = r;
            let scale = 1.0 + r.abs().max(1.0);
            let expected = if r > 0.0 {
                0.0
            } else {
                (0..7)
                    .map(|j| scale * 1e-8 * 100f64.powi(j))
                    .find(|d| r + d > 1e-9 * scale)
                    .expect("a grid shift above -r")
            };
            let mut mult = QpSolution::<1, 1>::new(1);
            mult.lam_u_lb[0][0] = 0.5;
            let mut ic = InertiaCorrection::<1, 1>::new(1);
            let delta = ic
                .apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound)
                .expect("a shift at the held input makes it convex");
            assert!(
                (delta - expected).abs() <= 1e-12 * expected,
                "R = {r}: {delta} against {expected}"
            );
            assert_eq!(qp.stages[0].r[(0, 0)], r + delta, "R = {r}");
        }
    }

    #[test]
    fn a_pinned_row_with_state_and_input_coefficients_is_tested_with_its_coupling() {
        // The unicycle's exact Hessian with indefinite multipliers, and at every stage two hard
        // rows on both `x_k` and `u_k` (a rate row's shape: their pins change `S_k`) at their
        // upper bounds and held there. The shift found must be the smallest of the grid that
        // makes the reduced Hessian positive definite by a dense eigenvalue check of
        // `H + δ Σ [c; d][c; d]'`.
        use super::super::settings::Hessian;
        use super::super::test_problem::{
            core_at, indefinite_multipliers, min_eigenvalue, reduced_hessian, some_controls, N,
        };
        let mut core = core_at(&some_controls());
        indefinite_multipliers(&mut core);
        core.build(Hessian::Exact);
        let mut qp = core.qp.clone();
        assert!(min_eigenvalue(&reduced_hessian(&qp)) < 0.0, "test premise");
        let rows = [
            (
                SVector::<f64, 4>::new(0.0, 0.0, 1.0, -0.5),
                SVector::<f64, 2>::new(1.0, 0.0),
            ),
            (
                SVector::<f64, 4>::new(0.3, 0.0, 0.0, 1.0),
                SVector::<f64, 2>::new(0.0, -1.0),
            ),
        ];
        let mut mult = QpSolution::<4, 2>::new(N);
        for k in 0..N {
            for (c, d) in rows {
                qp.rows[k].push(QpRow::new(c, d, -1.0, 0.0));
                mult.rows[k].push(RowSolution {
                    lam_ub: 1.0,
                    ..RowSolution::default()
                });
            }
        }
        let original = qp.clone();
        let dense_pd = |t: f64| {
            let mut q = original.clone();
            for st in &mut q.stages {
                for (c, d) in &rows {
                    st.q.ger(t, c, c, 1.0);
                    st.s.ger(t, d, c, 1.0);
                    st.r.ger(t, d, d, 1.0);
                }
            }
            min_eigenvalue(&reduced_hessian(&q)) > 0.0
        };
        let first = S.first_shift * hessian_scale(&original);
        let mut ic = InertiaCorrection::<4, 2>::new(N);
        let delta = ic
            .apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound)
            .expect("a shift along the rows makes this Hessian convex");
        assert!(delta > 0.0, "the rows are needed");
        assert!(dense_pd(delta), "δ = {delta} passes the dense check");
        let below = if delta <= first * (1.0 + 1e-12) {
            0.0
        } else {
            delta / 100.0
        };
        assert!(!dense_pd(below), "δ = {delta} is the smallest that passes");
    }

    #[test]
    fn an_input_at_its_bound_with_a_zero_multiplier_is_not_shifted() {
        // The gradient pushes it off the bound: its negative curvature must not be hidden.
        let mut qp = qp_at_bound();
        let mult = QpSolution::<1, 1>::new(1);
        let mut ic = InertiaCorrection::<1, 1>::new(1);
        assert_eq!(
            ic.apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound),
            None
        );
        assert_eq!(
            qp,
            qp_at_bound(),
            "a failed correction leaves the QP as it was"
        );
        // The same input away from its bound is not shifted either.
        let mut qp = qp_at_bound();
        qp.stages[0].u_lb[0] = -1.0;
        let mut mult = QpSolution::<1, 1>::new(1);
        mult.lam_u_lb[0][0] = 0.5;
        assert_eq!(
            ic.apply(&mut qp, &mult, Convexity::Reduced, &S, false, Pins::AtBound),
            None
        );
    }
}
