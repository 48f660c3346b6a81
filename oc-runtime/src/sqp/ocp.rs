//! The data of the OCP that may change between calls: references, weights, bounds, parameters.
//! Every setter validates first and writes only when the input is accepted.

use nalgebra::{SMatrix, SVector};

use super::SqpError;

/// References, weights, bounds and parameters of every stage.
#[derive(Debug, Clone)]
pub struct Ocp<const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
{
    /// Stage references `y_ref,k`, k = 0..N-1.
    pub(crate) y_ref: Vec<SVector<f64, NY>>,
    /// Terminal reference.
    pub(crate) y_ref_n: SVector<f64, NYN>,
    /// Stage weights `W_k`.
    pub(crate) w: Vec<SMatrix<f64, NY, NY>>,
    /// Terminal weight.
    pub(crate) w_n: SMatrix<f64, NYN, NYN>,
    /// Control bounds per stage.
    pub(crate) u_lb: Vec<SVector<f64, NU>>,
    pub(crate) u_ub: Vec<SVector<f64, NU>>,
    /// State bounds per stage 0..=N (stage 0 is ignored: x_0 is fixed).
    pub(crate) x_lb: Vec<SVector<f64, NX>>,
    pub(crate) x_ub: Vec<SVector<f64, NX>>,
    /// Parameters per stage 0..=N (the terminal cost uses stage N).
    pub(crate) p: Vec<SVector<f64, NP>>,
    /// The general constraints per stage 0..=N (`constraints`): the path set's rows at
    /// 0..N-1, the terminal set's at N.
    pub(crate) rows: Vec<Vec<crate::qp::QpRow<NX, NU>>>,
    /// The names of the path set's constraints.
    pub(crate) path_names: Vec<String>,
    /// The names of the terminal set's constraints.
    pub(crate) terminal_names: Vec<String>,
    /// How many of each set's rows (the first ones) are the model's own
    /// ([`crate::model::Constraints`]): path, terminal.
    pub(crate) model_rows: [usize; 2],
    /// How many of the model's path rows, the first ones, depend on the state alone (not
    /// imposed at stage 0).
    pub(crate) model_state_path_rows: usize,
}

fn finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    crate::finite::all_finite(m.as_slice())
}

fn check_stage(what: &'static str, stage: usize, last: usize) -> Result<(), SqpError> {
    if stage > last {
        Err(SqpError::StageOutOfRange { what, stage, last })
    } else {
        Ok(())
    }
}

fn check_weight<const D: usize>(w: &SMatrix<f64, D, D>, stage: usize) -> Result<(), SqpError> {
    if !finite(w) {
        return Err(SqpError::NonFinite {
            what: "weight",
            stage,
        });
    }
    let scale = w.amax().max(1.0);
    let symmetric = (0..D).all(|i| (0..i).all(|j| (w[(i, j)] - w[(j, i)]).abs() <= 1e-12 * scale));
    // PSD: Cholesky of W + εI (allocation free for fixed sizes).
    let shifted = w + SMatrix::<f64, D, D>::identity() * (1e-12 * scale);
    if !symmetric || shifted.cholesky().is_none() {
        return Err(SqpError::InvalidWeight { stage });
    }
    Ok(())
}

/// A bound of magnitude at least this is no bound (IPOPT's `nlp_upper_bound_inf`, 1e19): users
/// write 1e20 for "none", and an interior-point QP cannot scale against such a bound.
const NO_BOUND: f64 = 1e19;

/// `(lb, ub)` with every bound of magnitude at least [`NO_BOUND`] made infinite.
fn effective<const D: usize>(
    lb: &SVector<f64, D>,
    ub: &SVector<f64, D>,
) -> (SVector<f64, D>, SVector<f64, D>) {
    (
        lb.map(|l| effective_bounds(l, 0.0).0),
        ub.map(|u| effective_bounds(0.0, u).1),
    )
}

/// One pair of bounds with a magnitude of at least [`NO_BOUND`] made infinite.
pub(crate) fn effective_bounds(lb: f64, ub: f64) -> (f64, f64) {
    (
        if lb <= -NO_BOUND {
            f64::NEG_INFINITY
        } else {
            lb
        },
        if ub >= NO_BOUND { f64::INFINITY } else { ub },
    )
}

fn check_bounds<const D: usize>(
    lb: &SVector<f64, D>,
    ub: &SVector<f64, D>,
    stage: usize,
) -> Result<(), SqpError> {
    for i in 0..D {
        let (l, u) = (lb[i], ub[i]);
        if l.is_nan() || u.is_nan() {
            return Err(SqpError::NonFinite {
                what: "bounds",
                stage,
            });
        }
        if l > u || l == f64::INFINITY || u == f64::NEG_INFINITY {
            return Err(SqpError::InvalidBounds {
                stage,
                index: i,
                lower: l,
                upper: u,
            });
        }
    }
    Ok(())
}

impl<const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Ocp<NX, NU, NP, NY, NYN>
{
    /// Horizon `n`: zero references, identity weights, the given default bounds and parameters.
    pub(crate) fn new(
        n: usize,
        u_lb: SVector<f64, NU>,
        u_ub: SVector<f64, NU>,
        p: SVector<f64, NP>,
    ) -> Self {
        Ocp {
            y_ref: vec![SVector::zeros(); n],
            y_ref_n: SVector::zeros(),
            w: vec![SMatrix::identity(); n],
            w_n: SMatrix::identity(),
            u_lb: vec![u_lb; n],
            u_ub: vec![u_ub; n],
            x_lb: vec![SVector::from_element(f64::NEG_INFINITY); n + 1],
            x_ub: vec![SVector::from_element(f64::INFINITY); n + 1],
            p: vec![p; n + 1],
            rows: vec![Vec::new(); n + 1],
            path_names: Vec::new(),
            terminal_names: Vec::new(),
            model_rows: [0, 0],
            model_state_path_rows: 0,
        }
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.y_ref.len()
    }

    /// Stage reference of stage `k`.
    pub fn y_ref(&self, k: usize) -> &SVector<f64, NY> {
        &self.y_ref[k]
    }

    /// Terminal reference.
    pub fn y_ref_terminal(&self) -> &SVector<f64, NYN> {
        &self.y_ref_n
    }

    /// Parameters of stage `k` (0..=N).
    pub fn params(&self, k: usize) -> &SVector<f64, NP> {
        &self.p[k]
    }

    /// Control bounds of stage `k`.
    pub fn u_bounds(&self, k: usize) -> (&SVector<f64, NU>, &SVector<f64, NU>) {
        (&self.u_lb[k], &self.u_ub[k])
    }

    pub(crate) fn set_y_ref(&mut self, k: usize, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        check_stage("y_ref", k, self.horizon().saturating_sub(1))?;
        if !finite(y) {
            return Err(SqpError::NonFinite {
                what: "y_ref",
                stage: k,
            });
        }
        self.y_ref[k] = *y;
        Ok(())
    }

    pub(crate) fn set_y_ref_all(&mut self, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        if !finite(y) {
            return Err(SqpError::NonFinite {
                what: "y_ref",
                stage: 0,
            });
        }
        self.y_ref.iter_mut().for_each(|r| *r = *y);
        Ok(())
    }

    pub(crate) fn set_y_ref_terminal(&mut self, y: &SVector<f64, NYN>) -> Result<(), SqpError> {
        if !finite(y) {
            return Err(SqpError::NonFinite {
                what: "y_ref_terminal",
                stage: self.horizon(),
            });
        }
        self.y_ref_n = *y;
        Ok(())
    }

    pub(crate) fn set_weight(
        &mut self,
        k: Option<usize>,
        w: &SMatrix<f64, NY, NY>,
    ) -> Result<(), SqpError> {
        match k {
            Some(k) => {
                check_stage("weight", k, self.horizon().saturating_sub(1))?;
                check_weight(w, k)?;
                self.w[k] = *w;
            }
            None => {
                check_weight(w, 0)?;
                self.w.iter_mut().for_each(|m| *m = *w);
            }
        }
        Ok(())
    }

    pub(crate) fn set_weight_terminal(
        &mut self,
        w: &SMatrix<f64, NYN, NYN>,
    ) -> Result<(), SqpError> {
        check_weight(w, self.horizon())?;
        self.w_n = *w;
        Ok(())
    }

    pub(crate) fn set_u_bounds(
        &mut self,
        k: Option<usize>,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let n = self.horizon();
        let (lb, ub) = &effective(lb, ub);
        match k {
            Some(k) => {
                check_stage("control bounds", k, n.saturating_sub(1))?;
                check_bounds(lb, ub, k)?;
                self.u_lb[k] = *lb;
                self.u_ub[k] = *ub;
            }
            None => {
                check_bounds(lb, ub, 0)?;
                self.u_lb.iter_mut().for_each(|b| *b = *lb);
                self.u_ub.iter_mut().for_each(|b| *b = *ub);
            }
        }
        Ok(())
    }

    pub(crate) fn set_x_bounds(
        &mut self,
        k: Option<usize>,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        let n = self.horizon();
        let (lb, ub) = &effective(lb, ub);
        match k {
            Some(0) => return Err(SqpError::InitialStateBounds),
            Some(k) => {
                check_stage("state bounds", k, n)?;
                check_bounds(lb, ub, k)?;
                self.x_lb[k] = *lb;
                self.x_ub[k] = *ub;
            }
            None => {
                check_bounds(lb, ub, 1)?;
                self.x_lb.iter_mut().for_each(|b| *b = *lb);
                self.x_ub.iter_mut().for_each(|b| *b = *ub);
            }
        }
        Ok(())
    }

    pub(crate) fn set_params(
        &mut self,
        k: Option<usize>,
        p: &SVector<f64, NP>,
    ) -> Result<(), SqpError> {
        let n = self.horizon();
        if !finite(p) {
            return Err(SqpError::NonFinite {
                what: "params",
                stage: k.unwrap_or(0),
            });
        }
        match k {
            Some(k) => {
                check_stage("params", k, n)?;
                self.p[k] = *p;
            }
            None => self.p.iter_mut().for_each(|q| *q = *p),
        }
        Ok(())
    }
}
