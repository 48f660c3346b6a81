//! The open-loop problem of `oc solve` and of the robustness benchmark, in the JSON format of
//! `docs/problem-format.md`, and how it is loaded into the solver of any model.

use std::collections::BTreeMap;

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::LeastSquares;
use oc_runtime::sqp::{Solver, SqpError};
use serde::{Deserialize, Serialize};

/// Errors in a problem's data.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// A vector of the wrong length.
    #[error("`{what}` has {got} values, expected {expected} (model {model})")]
    Length {
        /// The model.
        model: &'static str,
        /// Field.
        what: &'static str,
        /// Given.
        got: usize,
        /// Expected.
        expected: usize,
    },
    /// A parameter slot that the model does not have.
    #[error("unknown parameter slot `{1}` (see `oc model {0}`)")]
    UnknownParam(&'static str, String),
    /// `y_ref` per stage without `N` vectors.
    #[error("`y_ref` must be one vector or N = {0} vectors")]
    Reference(usize),
    /// The solver rejected the data.
    #[error(transparent)]
    Solver(#[from] SqpError),
}

/// Box bounds on every control.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

/// The stage reference: one vector for all stages, or one per stage.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Reference {
    /// The same reference on every stage.
    Constant(Vec<f64>),
    /// One reference per stage.
    PerStage(Vec<Vec<f64>>),
}

/// A starting point of the SQP.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Guess {
    /// States `x_0 … x_N`.
    #[serde(rename = "X")]
    pub x: Vec<Vec<f64>>,
    /// Controls `u_0 … u_{N−1}`.
    #[serde(rename = "U")]
    pub u: Vec<Vec<f64>>,
}

/// One open-loop OCP (docs/problem-format.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Problem {
    /// Horizon.
    pub N: usize,
    /// Shooting interval (s).
    pub dt_s: f64,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Control box (default: the model's bounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_bounds: Option<Bounds>,
    /// Diagonal of the stage weight.
    pub W_diag: Vec<f64>,
    /// Diagonal of the terminal weight.
    pub W_N_diag: Vec<f64>,
    /// Stage reference.
    pub y_ref: Reference,
    /// Terminal reference.
    pub x_ref_terminal: Vec<f64>,
    /// The model (`oc model` lists them); absent means `bluerov2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Parameter slots by name (the others keep the model's defaults).
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    /// Starting point (default: `x_k = x0`, `u_k` = the point of the bounds nearest 0).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "guess_or_nothing"
    )]
    pub initial_guess: Option<Guess>,
}

/// `{"X": …, "U": …}` is a starting point; any other value (a note, `null`) means the cold
/// start, as docs/problem-format.md says.
fn guess_or_nothing<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Guess>, D::Error> {
    let v = serde_json::Value::deserialize(d)?;
    if v.get("X").is_some() || v.get("U").is_some() {
        serde_json::from_value(v)
            .map(Some)
            .map_err(serde::de::Error::custom)
    } else {
        Ok(None)
    }
}

fn vector<const D: usize>(
    model: &'static str,
    what: &'static str,
    v: &[f64],
) -> Result<SVector<f64, D>, ProblemError> {
    if v.len() != D {
        return Err(ProblemError::Length {
            model,
            what,
            got: v.len(),
            expected: D,
        });
    }
    Ok(SVector::from_column_slice(v))
}

impl Problem {
    /// The model the problem names (`bluerov2` if none).
    pub fn model_name(&self) -> &str {
        self.model.as_deref().unwrap_or("bluerov2")
    }

    /// The parameter slots of every stage: the model's defaults with `params` applied.
    pub fn slots<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &self,
    ) -> Result<SVector<f64, NP>, ProblemError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let mut p = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
        for (name, value) in &self.params {
            let i = M::PARAM_NAMES
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| ProblemError::UnknownParam(M::NAME, name.clone()))?;
            p[i] = *value;
        }
        Ok(p)
    }

    /// Writes the problem's data into `s` (a solver of horizon `N`): x0, bounds, weights,
    /// references and slots. The starting point is left to [`Problem::apply_guess`].
    pub fn apply<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &self,
        s: &mut Solver<M, NX, NU, NP, NY, NYN>,
    ) -> Result<(), ProblemError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let m = M::NAME;
        s.set_x0(&vector::<NX>(m, "x0", &self.x0)?)?;
        if let Some(b) = &self.control_bounds {
            s.set_control_bounds_all(
                &vector::<NU>(m, "control_bounds.lower", &b.lower)?,
                &vector::<NU>(m, "control_bounds.upper", &b.upper)?,
            )?;
        }
        let w = vector::<NY>(m, "W_diag", &self.W_diag)?;
        s.set_weight_all(&SMatrix::from_diagonal(&w))?;
        let wn = vector::<NYN>(m, "W_N_diag", &self.W_N_diag)?;
        s.set_terminal_weight(&SMatrix::from_diagonal(&wn))?;
        match &self.y_ref {
            Reference::Constant(y) => s.set_reference_all(&vector::<NY>(m, "y_ref", y)?)?,
            Reference::PerStage(r) => {
                if r.len() != self.N {
                    return Err(ProblemError::Reference(self.N));
                }
                for (k, y) in r.iter().enumerate() {
                    s.set_reference(k, &vector::<NY>(m, "y_ref[k]", y)?)?;
                }
            }
        }
        s.set_terminal_reference(&vector::<NYN>(m, "x_ref_terminal", &self.x_ref_terminal)?)?;
        s.set_params_all(&self.slots::<M, NX, NU, NP, NY, NYN>()?)?;
        Ok(())
    }

    /// The cold start (`x_k = x0`, `u_k` nearest 0 in the bounds) or the problem's
    /// `initial_guess`.
    pub fn apply_guess<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &self,
        s: &mut Solver<M, NX, NU, NP, NY, NYN>,
    ) -> Result<(), ProblemError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let m = M::NAME;
        s.cold_start();
        if let Some(g) = &self.initial_guess {
            if g.x.len() != self.N + 1 || g.u.len() != self.N {
                return Err(ProblemError::Length {
                    model: m,
                    what: "initial_guess (stages)",
                    got: g.u.len(),
                    expected: self.N,
                });
            }
            for (k, x) in g.x.iter().enumerate() {
                s.set_state_guess(k, &vector::<NX>(m, "initial_guess.X", x)?)?;
            }
            for (k, u) in g.u.iter().enumerate() {
                s.set_control_guess(k, &vector::<NU>(m, "initial_guess.U", u)?)?;
            }
        }
        Ok(())
    }
}
