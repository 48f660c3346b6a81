//! Iterates of the interior-point method: primal variables, dynamics multipliers, and the slacks
//! and multipliers of the box bounds, per stage; and the box operations the IPM is built from.
//!
//! Every bound is stored for every component; a mask (1.0 for a finite bound, 0.0 for an
//! infinite one) switches it on. A masked-out component keeps slack 1 and multiplier 0 and
//! contributes nothing to residuals, Hessian, or step lengths.

use nalgebra::SVector;

use super::kernels;

/// The bounds of one vector of dimension `D` as the IPM sees them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoxData<const D: usize> {
    /// Lower bounds, 0 where there is none.
    pub lb: SVector<f64, D>,
    /// Upper bounds, 0 where there is none.
    pub ub: SVector<f64, D>,
    /// 1 where the lower bound is finite, else 0.
    pub m_lb: SVector<f64, D>,
    /// 1 where the upper bound is finite, else 0.
    pub m_ub: SVector<f64, D>,
    /// Whether any bound is finite. Without one, the slacks stay 1 and the multipliers 0, every
    /// residual and step is zero, and the box operations below return at once (most states
    /// have no bounds).
    pub active: bool,
}

impl<const D: usize> BoxData<D> {
    /// The largest finite bound in magnitude (0 without one).
    pub fn bound_max(&self) -> f64 {
        if !self.active {
            return 0.0;
        }
        let mut m = 0.0_f64;
        for i in 0..D {
            if self.m_lb[i] > 0.0 {
                m = m.max(self.lb[i].abs());
            }
            if self.m_ub[i] > 0.0 {
                m = m.max(self.ub[i].abs());
            }
        }
        m
    }

    /// `z` moved into the box: the midpoint where both bounds are finite and `z` is not well
    /// inside (in the inner half of the box), `bound ± 1` past a single bound it violates.
    /// A cold start there meets the bounds, so the first Newton steps are not cut short by
    /// slacks that must absorb offsets of the size of the bounds themselves.
    pub fn centre(&self, z: &SVector<f64, D>) -> SVector<f64, D> {
        let mut c = *z;
        if !self.active {
            return c;
        }
        for i in 0..D {
            let (lo, hi) = (self.m_lb[i] > 0.0, self.m_ub[i] > 0.0);
            let (lb, ub) = (self.lb[i], self.ub[i]);
            c[i] = match (lo, hi) {
                (true, true) => {
                    let q = 0.25 * (ub - lb);
                    if z[i] > lb + q && z[i] < ub - q {
                        z[i]
                    } else {
                        0.5 * (lb + ub)
                    }
                }
                (true, false) if z[i] < lb + 1.0 => lb + 1.0,
                (false, true) if z[i] > ub - 1.0 => ub - 1.0,
                _ => z[i],
            };
        }
        c
    }

    /// No bounds.
    pub fn none() -> Self {
        Self {
            lb: SVector::zeros(),
            ub: SVector::zeros(),
            m_lb: SVector::zeros(),
            m_ub: SVector::zeros(),
            active: false,
        }
    }

    /// Component `i` without bounds (a pinned component, held as an equality row instead).
    pub fn unset(&mut self, i: usize) {
        self.lb[i] = 0.0;
        self.ub[i] = 0.0;
        self.m_lb[i] = 0.0;
        self.m_ub[i] = 0.0;
        self.active = self.m_lb.iter().chain(self.m_ub.iter()).any(|&m| m > 0.0);
    }

    /// The bounds `lb <= z <= ub`, infinite entries masked out. Returns the number of finite
    /// bounds.
    pub fn set(&mut self, lb: &SVector<f64, D>, ub: &SVector<f64, D>) -> usize {
        let mut count = 0;
        for i in 0..D {
            let (l, u) = (lb[i], ub[i]);
            let (fl, fu) = (l.is_finite(), u.is_finite());
            self.lb[i] = if fl { l } else { 0.0 };
            self.ub[i] = if fu { u } else { 0.0 };
            self.m_lb[i] = if fl { 1.0 } else { 0.0 };
            self.m_ub[i] = if fu { 1.0 } else { 0.0 };
            count += usize::from(fl) + usize::from(fu);
        }
        self.active = count > 0;
        count
    }
}

/// Slacks and multipliers of the bounds of one vector (or their steps):
/// `z - ub + s_ub = 0`, `lb - z + s_lb = 0`, `s, lam >= 0`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoxVars<const D: usize> {
    /// Slack of the lower bound.
    pub s_lb: SVector<f64, D>,
    /// Slack of the upper bound.
    pub s_ub: SVector<f64, D>,
    /// Multiplier of the lower bound.
    pub lam_lb: SVector<f64, D>,
    /// Multiplier of the upper bound.
    pub lam_ub: SVector<f64, D>,
}

impl<const D: usize> BoxVars<D> {
    /// All zero (a step).
    pub fn zeros() -> Self {
        Self {
            s_lb: SVector::zeros(),
            s_ub: SVector::zeros(),
            lam_lb: SVector::zeros(),
            lam_ub: SVector::zeros(),
        }
    }

    /// Slacks 1 and multipliers 0: no bound holds any force.
    pub fn unit() -> Self {
        Self {
            s_lb: SVector::repeat(1.0),
            s_ub: SVector::repeat(1.0),
            lam_lb: SVector::zeros(),
            lam_ub: SVector::zeros(),
        }
    }

    /// Slacks that close the bound equations at `z` exactly (`s_lb = z − lb`, `s_ub = ub − z`;
    /// 1 for masked-out entries); multipliers unchanged.
    pub fn set_slacks(&mut self, z: &SVector<f64, D>, bd: &BoxData<D>) {
        if !bd.active {
            return;
        }
        for i in 0..D {
            self.s_lb[i] = if bd.m_lb[i] > 0.0 {
                z[i] - bd.lb[i]
            } else {
                1.0
            };
            self.s_ub[i] = if bd.m_ub[i] > 0.0 {
                bd.ub[i] - z[i]
            } else {
                1.0
            };
        }
    }

    /// Slacks and multipliers clamped at 0 from below.
    pub fn clamp_nonnegative(&mut self) {
        for v in [
            &mut self.s_lb,
            &mut self.s_ub,
            &mut self.lam_lb,
            &mut self.lam_ub,
        ] {
            v.iter_mut().for_each(|a| *a = a.max(0.0));
        }
    }

    /// Slacks and multipliers pushed at least `thr` into the interior for the primal point `z`:
    /// `s = max(gap, thr)`, `lam = max(lam_guess, thr)`; masked-out entries get `s = 1`,
    /// `lam = 0`. With `mu0 > 0` (a cold start) also `lam ≥ mu0 / s`.
    #[allow(clippy::too_many_arguments)]
    pub fn init(
        &mut self,
        z: &SVector<f64, D>,
        bd: &BoxData<D>,
        lam_lb: &SVector<f64, D>,
        lam_ub: &SVector<f64, D>,
        thr_s: f64,
        thr_lam: f64,
        mu0: f64,
    ) {
        for i in 0..D {
            if bd.m_lb[i] > 0.0 {
                self.s_lb[i] = (z[i] - bd.lb[i]).max(thr_s);
                self.lam_lb[i] = lam_lb[i].max(thr_lam).max(mu0 / self.s_lb[i]);
            } else {
                self.s_lb[i] = 1.0;
                self.lam_lb[i] = 0.0;
            }
            if bd.m_ub[i] > 0.0 {
                self.s_ub[i] = (bd.ub[i] - z[i]).max(thr_s);
                self.lam_ub[i] = lam_ub[i].max(thr_lam).max(mu0 / self.s_ub[i]);
            } else {
                self.s_ub[i] = 1.0;
                self.lam_ub[i] = 0.0;
            }
        }
    }

    /// Residuals of the bound equations at `z`: `(r_lb, r_ub)`, masked.
    pub fn residual(
        &self,
        z: &SVector<f64, D>,
        bd: &BoxData<D>,
    ) -> (SVector<f64, D>, SVector<f64, D>) {
        if !bd.active {
            return (SVector::zeros(), SVector::zeros());
        }
        let r_lb = (bd.lb - z + self.s_lb).component_mul(&bd.m_lb);
        let r_ub = (z - bd.ub + self.s_ub).component_mul(&bd.m_ub);
        (r_lb, r_ub)
    }

    /// `lam_ub - lam_lb`, the bounds' contribution to stationarity.
    pub fn lam_net(&self) -> SVector<f64, D> {
        self.lam_ub - self.lam_lb
    }

    /// Complementarity residuals `r_c = lam∘s + corr∘ − σμ` (masked), where `corr` is the
    /// Mehrotra second-order term `dlam_aff∘ds_aff` of the affine step `aff` if given.
    pub fn comp_rhs(
        &self,
        bd: &BoxData<D>,
        aff: Option<&BoxVars<D>>,
        sigma_mu: f64,
    ) -> (SVector<f64, D>, SVector<f64, D>) {
        if !bd.active {
            return (SVector::zeros(), SVector::zeros());
        }
        let mut rc_lb = self.lam_lb.component_mul(&self.s_lb);
        let mut rc_ub = self.lam_ub.component_mul(&self.s_ub);
        if let Some(a) = aff {
            rc_lb += a.lam_lb.component_mul(&a.s_lb);
            rc_ub += a.lam_ub.component_mul(&a.s_ub);
        }
        rc_lb.add_scalar_mut(-sigma_mu);
        rc_ub.add_scalar_mut(-sigma_mu);
        (rc_lb.component_mul(&bd.m_lb), rc_ub.component_mul(&bd.m_ub))
    }

    /// Condensing: the diagonal `lam_lb/s_lb + lam_ub/s_ub` the bounds add to the Hessian, and
    /// the term `(lam_ub∘r_ub − rc_ub)/s_ub + (rc_lb − lam_lb∘r_lb)/s_lb` they add to the
    /// gradient of the Newton system.
    pub fn condense(
        &self,
        bd: &BoxData<D>,
        r_lb: &SVector<f64, D>,
        r_ub: &SVector<f64, D>,
        rc_lb: &SVector<f64, D>,
        rc_ub: &SVector<f64, D>,
    ) -> (SVector<f64, D>, SVector<f64, D>) {
        if !bd.active {
            return (SVector::zeros(), SVector::zeros());
        }
        // Masked-out entries have `lam = 0`, `s = 1` and zero residuals, so they contribute
        // exact zeros without a branch.
        let mut diag = SVector::<f64, D>::zeros();
        let mut grad = SVector::<f64, D>::zeros();
        for i in 0..D {
            let (il, iu) = (1.0 / self.s_lb[i], 1.0 / self.s_ub[i]);
            diag[i] = self.lam_lb[i] * il + self.lam_ub[i] * iu;
            grad[i] = (rc_lb[i] - self.lam_lb[i] * r_lb[i]) * il
                + (self.lam_ub[i] * r_ub[i] - rc_ub[i]) * iu;
        }
        (diag, grad)
    }

    /// Expansion: the steps of slacks and multipliers (written into `step`) from the primal
    /// step `dz`.
    #[allow(clippy::too_many_arguments)]
    pub fn expand(
        &self,
        bd: &BoxData<D>,
        dz: &SVector<f64, D>,
        r_lb: &SVector<f64, D>,
        r_ub: &SVector<f64, D>,
        rc_lb: &SVector<f64, D>,
        rc_ub: &SVector<f64, D>,
        step: &mut BoxVars<D>,
    ) {
        if !bd.active {
            *step = BoxVars::zeros();
            return;
        }
        // Branch free: masked-out entries have `lam = 0`, `s = 1`, zero residuals and a zero
        // mask, so their steps come out exactly zero.
        for i in 0..D {
            let ds = bd.m_lb[i] * (dz[i] - r_lb[i]);
            step.s_lb[i] = ds;
            step.lam_lb[i] = (-rc_lb[i] - self.lam_lb[i] * ds) / self.s_lb[i];
            let ds = -bd.m_ub[i] * (dz[i] + r_ub[i]);
            step.s_ub[i] = ds;
            step.lam_ub[i] = (-rc_ub[i] - self.lam_ub[i] * ds) / self.s_ub[i];
        }
    }

    /// Largest `alpha <= alpha` with `s + alpha ds >= 0` and `lam + alpha dlam >= 0`.
    pub fn max_step(&self, bd: &BoxData<D>, step: &BoxVars<D>, alpha: f64) -> f64 {
        if !bd.active {
            return alpha;
        }
        kernels::max_step(
            [
                (&self.s_lb, &step.s_lb),
                (&self.s_ub, &step.s_ub),
                (&self.lam_lb, &step.lam_lb),
                (&self.lam_ub, &step.lam_ub),
            ],
            alpha,
        )
    }

    /// `Σ (s + alpha ds)∘(lam + alpha dlam)` over the finite bounds.
    pub fn comp_after(&self, bd: &BoxData<D>, step: &BoxVars<D>, alpha: f64) -> f64 {
        if !bd.active {
            return 0.0;
        }
        let lb = (self.s_lb + step.s_lb * alpha)
            .component_mul(&(self.lam_lb + step.lam_lb * alpha))
            .dot(&bd.m_lb);
        let ub = (self.s_ub + step.s_ub * alpha)
            .component_mul(&(self.lam_ub + step.lam_ub * alpha))
            .dot(&bd.m_ub);
        lb + ub
    }

    /// `self += alpha step`.
    pub fn axpy(&mut self, bd: &BoxData<D>, alpha: f64, step: &BoxVars<D>) {
        if !bd.active {
            return;
        }
        self.s_lb.axpy(alpha, &step.s_lb, 1.0);
        self.s_ub.axpy(alpha, &step.s_ub, 1.0);
        self.lam_lb.axpy(alpha, &step.lam_lb, 1.0);
        self.lam_ub.axpy(alpha, &step.lam_ub, 1.0);
    }

    /// `(Σ lam∘s, max lam∘s, max lam)` over the finite bounds.
    pub fn comp_stats(&self, bd: &BoxData<D>) -> (f64, f64, f64) {
        if !bd.active {
            return (0.0, 0.0, 0.0);
        }
        // Masked-out entries have `lam = 0`: they add nothing to the sum or the maxima.
        let cl = self.lam_lb.component_mul(&self.s_lb);
        let cu = self.lam_ub.component_mul(&self.s_ub);
        let sum = cl.sum() + cu.sum();
        let max = kernels::amax(&cu, kernels::amax(&cl, 0.0));
        let lmax = kernels::amax(&self.lam_ub, kernels::amax(&self.lam_lb, 0.0));
        (sum, max, lmax)
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        let fin = |v: &SVector<f64, D>| crate::finite::all_finite(v.as_slice());
        fin(&self.s_lb) & fin(&self.s_ub) & fin(&self.lam_lb) & fin(&self.lam_ub)
    }
}

/// The iterate (or a step) of one stage `k = 0..=N`. At `k = N` only `x` and the state bounds
/// are used; at `k = 0` the state bounds are empty.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StageVars<const NX: usize, const NU: usize> {
    /// State `x_k`.
    pub x: SVector<f64, NX>,
    /// Input `u_k`.
    pub u: SVector<f64, NU>,
    /// Multiplier `pi_k` of the dynamics from `k` to `k+1`.
    pub pi: SVector<f64, NX>,
    /// Slacks and multipliers of the state bounds.
    pub bx: BoxVars<NX>,
    /// Slacks and multipliers of the input bounds.
    pub bu: BoxVars<NU>,
}

impl<const NX: usize, const NU: usize> StageVars<NX, NU> {
    /// All zero.
    pub fn zeros() -> Self {
        Self {
            x: SVector::zeros(),
            u: SVector::zeros(),
            pi: SVector::zeros(),
            bx: BoxVars::zeros(),
            bu: BoxVars::zeros(),
        }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        let fin = crate::finite::all_finite;
        fin(self.x.as_slice())
            & fin(self.u.as_slice())
            & fin(self.pi.as_slice())
            & self.bx.is_finite()
            & self.bu.is_finite()
    }
}
