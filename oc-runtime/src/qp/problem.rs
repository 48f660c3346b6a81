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

/// The optimal-control QP (see the [module docs](super) for the formulation and signs).
#[derive(Debug, Clone, PartialEq)]
pub struct OcpQp<const NX: usize, const NU: usize> {
    /// The fixed initial state `x_0`.
    pub x0: SVector<f64, NX>,
    /// Stages `0..N-1`.
    pub stages: Vec<QpStage<NX, NU>>,
    /// Terminal stage `N`.
    pub terminal: QpTerminal<NX>,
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

impl<const NX: usize, const NU: usize> OcpQp<NX, NU> {
    /// A QP of horizon `n` with all data zero and no bounds.
    pub fn new(n: usize) -> Self {
        Self {
            x0: SVector::zeros(),
            stages: vec![QpStage::default(); n],
            terminal: QpTerminal::default(),
        }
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
        f + 0.5 * xn.dot(&(self.terminal.q * xn)) + self.terminal.qv.dot(xn)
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
        }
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
    }
}
