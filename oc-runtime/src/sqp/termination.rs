//! KKT residuals of the NLP at an iterate, and their scaling for the termination test.
//!
//! The residuals come from the QP data built at the iterate (`linearise`): the QP's gradients
//! are the NLP's exact cost gradients, its `c_k` the dynamics defects and its shifted bounds the
//! slacks. Sign convention as in [`crate::qp`]:
//!
//! ```text
//! ∇_u_k L = r_k + B_k'π_k + λ^u_ub − λ^u_lb
//! ∇_x_k L = q_k + A_k'π_k − π_{k−1} + λ^x_ub − λ^x_lb      (k = 1..N−1; x_N without A'π)
//! ```
//!
//! # Scaling
//!
//! An absolute stationarity tolerance is not reachable when the multipliers are large (a cost
//! of 1e3–1e4 gives multipliers of that size, and `∇L` sums terms of their size). As IPOPT does
//! (Wächter & Biegler 2006, eq. 5), the termination test divides
//!
//! - stationarity by `s_d = max(s_max, mean |π, λ|) / s_max`, the mean over the dynamics
//!   multipliers and the multipliers of the finite bounds;
//! - complementarity by `s_c = max(s_max, mean |λ|) / s_max`;
//!
//! with `s_max = 100` ([`S_MAX`]): problems whose multipliers are on average below 100 are tested
//! on absolute residuals. The dynamics residual and the bound violation stay absolute (state and
//! input units). Every reduction propagates NaN: a non-finite residual never passes a test.

use std::time::Instant;

use nalgebra::SVector;

use crate::kkt::KktResiduals;
use crate::qp::{OcpQp, QpSolution};

/// IPOPT's `s_max`: the mean multiplier size from which residuals are scaled.
pub const S_MAX: f64 = 100.0;

/// `max` that propagates NaN (`f64::max` drops it).
#[inline]
pub(crate) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// ∞-norm that propagates NaN.
#[inline]
pub(crate) fn amax<const D: usize>(v: &SVector<f64, D>) -> f64 {
    v.iter().fold(0.0, |m, x| nan_max(m, x.abs()))
}

/// The unscaled residuals, and the scaled ones the termination test uses.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Residuals {
    pub raw: KktResiduals,
    pub scaled: KktResiduals,
}

/// The residuals for multipliers `m` (π, λ) at the point where `qp` was built, with the
/// initial-state embedding `qp.x0` counted as a dynamics residual.
pub(crate) fn kkt_residuals<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    m: &QpSolution<NX, NU>,
) -> Residuals {
    let n = qp.stages.len();
    let mut res = KktResiduals {
        eq: amax(&qp.x0),
        ..KktResiduals::default()
    };
    // Sums of |π| and |λ| (finite bounds) and their counts, for the scales.
    let (mut sum_pi, mut sum_lam, mut n_lam) = (0.0_f64, 0.0_f64, 0usize);
    let mut bound = |lb: f64, ub: f64, l_lb: f64, l_ub: f64, res: &mut KktResiduals| {
        // lb, ub are the shifted bounds: lb = lower − z ≤ 0 and ub = upper − z ≥ 0 when feasible.
        if lb.is_finite() {
            res.ineq = nan_max(res.ineq, lb);
            res.comp = nan_max(res.comp, (l_lb * lb).abs());
            sum_lam += l_lb.abs();
            n_lam += 1;
        }
        if ub.is_finite() {
            res.ineq = nan_max(res.ineq, -ub);
            res.comp = nan_max(res.comp, (l_ub * ub).abs());
            sum_lam += l_ub.abs();
            n_lam += 1;
        }
    };
    let rows = qp.has_rows();
    for k in 0..n {
        let st = &qp.stages[k];
        res.eq = nan_max(res.eq, amax(&st.c));
        let btpi = st.b.tr_mul(&m.pi[k]);
        let lam_u = m.lam_u_ub[k] - m.lam_u_lb[k];
        let mut gu = st.rv + btpi + lam_u;
        let (fx, fu) = if rows {
            row_forces(qp, m, k)
        } else {
            (SVector::zeros(), SVector::zeros())
        };
        if rows {
            gu += fu;
        }
        res.stat = nan_max(res.stat, amax(&gu));
        sum_pi += m.pi[k].lp_norm(1);
        for i in 0..NU {
            bound(
                st.u_lb[i],
                st.u_ub[i],
                m.lam_u_lb[k][i],
                m.lam_u_ub[k][i],
                &mut res,
            );
        }
        if k > 0 {
            let atpi = st.a.tr_mul(&m.pi[k]);
            let lam_x = m.lam_x_ub[k] - m.lam_x_lb[k];
            let mut gx = st.qv + atpi - m.pi[k - 1] + lam_x;
            if rows {
                gx += fx;
            }
            res.stat = nan_max(res.stat, amax(&gx));
            for i in 0..NX {
                bound(
                    st.x_lb[i],
                    st.x_ub[i],
                    m.lam_x_lb[k][i],
                    m.lam_x_ub[k][i],
                    &mut res,
                );
            }
        }
    }
    let t = &qp.terminal;
    let prev = if n > 0 { m.pi[n - 1] } else { SVector::zeros() };
    let lam_x = m.lam_x_ub[n] - m.lam_x_lb[n];
    let mut gx = t.qv - prev + lam_x;
    if rows {
        gx += row_forces(qp, m, n).0;
    }
    res.stat = nan_max(res.stat, amax(&gx));
    if n > 0 {
        for i in 0..NX {
            bound(
                t.x_lb[i],
                t.x_ub[i],
                m.lam_x_lb[n][i],
                m.lam_x_ub[n][i],
                &mut res,
            );
        }
    }
    if rows {
        let (s, c) = row_residuals(qp, m, &mut res);
        sum_lam += s;
        n_lam += c;
    }
    // NaN sums propagate through the divisions below (`f64::max` would drop them).
    let mean = |sum: f64, count: usize| if count == 0 { 0.0 } else { sum / count as f64 };
    let scale = |m: f64| {
        if m.is_nan() {
            f64::NAN
        } else {
            m.max(S_MAX) / S_MAX
        }
    };
    let s_d = scale(mean(sum_pi + sum_lam, n * NX + n_lam));
    let s_c = scale(mean(sum_lam, n_lam));
    let scaled = KktResiduals {
        stat: res.stat / s_d,
        eq: res.eq,
        ineq: res.ineq,
        comp: res.comp / s_c,
    };
    Residuals { raw: res, scaled }
}

/// The general constraints' forces `Σ (λ_ub − λ_lb)[c; d]` at stage `k` (multipliers missing
/// from `m` count as zero).
fn row_forces<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    m: &QpSolution<NX, NU>,
    k: usize,
) -> (SVector<f64, NX>, SVector<f64, NU>) {
    let (mut fx, mut fu) = (SVector::zeros(), SVector::zeros());
    let lam = m.rows.get(k).map_or(&[][..], Vec::as_slice);
    for (row, l) in qp.rows[k].iter().zip(lam) {
        let f = l.lam_ub - l.lam_lb;
        fx += row.c * f;
        fu += row.d * f;
    }
    (fx, fu)
}

/// The general constraints' bound violation, complementarity and (for a soft side, whose slack
/// is its violation `σ̄`) the penalty's stationarity `λ ≤ l1 + l2 σ̄`, into `res`, from the
/// shifted bounds of `qp`; returns the sum and the count of their multipliers (for the scales).
fn row_residuals<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    m: &QpSolution<NX, NU>,
    res: &mut KktResiduals,
) -> (f64, usize) {
    let (mut sum, mut count) = (0.0, 0);
    for (k, rows) in qp.rows.iter().enumerate() {
        let lam = m.rows.get(k).map_or(&[][..], Vec::as_slice);
        for (i, row) in rows.iter().enumerate() {
            let l = lam.get(i).copied().unwrap_or_default();
            // Shifted bounds: `viol = lb − g(z̄)` (lower), `g(z̄) − ub` (upper).
            let sides = [
                (row.lb, row.soft_lb, l.lam_lb),
                (-row.ub, row.soft_ub, l.lam_ub),
            ];
            for (viol, soft, lam) in sides {
                if viol == f64::NEG_INFINITY {
                    continue;
                }
                sum += lam.abs();
                count += 1;
                match soft {
                    None => {
                        res.ineq = nan_max(res.ineq, viol);
                        res.comp = nan_max(res.comp, (lam * viol).abs());
                    }
                    Some(p) => {
                        let sigma = viol.max(0.0);
                        // The gap with the slack, `g − lb + σ̄`, is `σ̄ − viol`.
                        res.comp = nan_max(res.comp, (lam * (sigma - viol)).abs());
                        let room = p.l1 + p.l2 * sigma - lam;
                        res.comp = nan_max(res.comp, (room * sigma).abs());
                        res.stat = nan_max(res.stat, (-room).max(0.0));
                    }
                }
            }
        }
    }
    (sum, count)
}

/// The wall-clock budget of one solve. An iteration is started only if one more of the length
/// of the longest so far fits (a QP solve cannot be interrupted), so a solve ends before its
/// budget unless one iteration takes longer than all before it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clock {
    start: Instant,
    max_time: f64,
    longest: f64,
    iteration_start: f64,
}

impl Clock {
    /// Starts the clock of a solve with budget `max_time` (s; infinite for none).
    pub fn start(max_time: f64) -> Self {
        let start = Instant::now();
        Self {
            start,
            max_time,
            longest: 0.0,
            iteration_start: start.elapsed().as_secs_f64(),
        }
    }

    /// Seconds since the start.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// At the start of an iteration (`first`: the solve's first): whether one as long as the
    /// longest so far still fits in the budget.
    pub fn next_iteration_fits(&mut self, first: bool) -> bool {
        let now = self.elapsed();
        if !first {
            self.longest = self.longest.max(now - self.iteration_start);
        }
        self.iteration_start = now;
        !(self.max_time.is_finite() && self.elapsed() + self.longest >= self.max_time)
    }

    /// The instant the budget runs out; `None` for none (or one past what the clock can
    /// hold).
    pub fn deadline(&self) -> Option<Instant> {
        let budget = std::time::Duration::try_from_secs_f64(self.max_time).ok()?;
        self.start.checked_add(budget)
    }

    /// Whether the budget has run out.
    pub fn expired(&self) -> bool {
        self.max_time.is_finite() && self.elapsed() >= self.max_time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_is_never_dropped() {
        assert!(nan_max(1.0, f64::NAN).is_nan());
        assert!(nan_max(f64::NAN, 1.0).is_nan());
        assert!(amax(&SVector::<f64, 3>::new(1.0, f64::NAN, -5.0)).is_nan());
        assert_eq!(amax(&SVector::<f64, 3>::new(1.0, 2.0, -5.0)), 5.0);
        let mut qp = OcpQp::<2, 1>::new(2);
        let m = QpSolution::<2, 1>::new(2);
        qp.stages[1].qv[0] = f64::NAN;
        let r = kkt_residuals(&qp, &m);
        assert!(r.raw.stat.is_nan() && r.scaled.stat.is_nan());
        assert!(!r.scaled.within(&super::super::KktTolerances::uniform(1.0)));
    }
}
