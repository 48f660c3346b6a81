//! The open-loop problem of `oc solve` and of the robustness benchmark, in the JSON format of
//! `docs/problem-format.md`, and how it is loaded into the solver of any model.

use std::collections::BTreeMap;

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::LeastSquares;
use oc_runtime::qp::{QpRow, SlackPenalty};
use oc_runtime::sqp::{ConstraintSet, LinearConstraint, Solver, SqpError};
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
    /// A starting point with another number of stages than the horizon's.
    #[error("`initial_guess.{what}` has {got} stages, expected {expected} (N = {n})")]
    GuessStages {
        /// `X` or `U`.
        what: &'static str,
        /// Given.
        got: usize,
        /// Expected (`N + 1` states, `N` controls).
        expected: usize,
        /// The horizon.
        n: usize,
    },
    /// A row named as one of the model's own, given coefficients.
    #[error(
        "`{0}` is the model's own constraint (its function gives the row): give it bounds and \
         softness only, no `x` or `u`"
    )]
    ModelRowCoefficients(String),
    /// The solver rejected the data.
    #[error(transparent)]
    Solver(#[from] SqpError),
}

/// Box bounds on every control (or every state of stages 1..=N); `null` is no bound.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Lower bounds (`null`: −∞).
    #[serde(deserialize_with = "lower_or_none")]
    pub lower: Vec<f64>,
    /// Upper bounds (`null`: +∞).
    #[serde(deserialize_with = "upper_or_none")]
    pub upper: Vec<f64>,
}

fn bounds_or_none<'de, D: serde::Deserializer<'de>>(d: D, none: f64) -> Result<Vec<f64>, D::Error> {
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|b| b.unwrap_or(none)).collect())
}

fn lower_or_none<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    bounds_or_none(d, f64::NEG_INFINITY)
}

fn upper_or_none<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    bounds_or_none(d, f64::INFINITY)
}

/// The slack penalty of a soft constraint: `l1 σ + ½ l2 σ²` (docs/constraints.md).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Soft {
    /// Linear weight (default 0).
    #[serde(default)]
    pub l1: f64,
    /// Quadratic weight (default 0).
    #[serde(default)]
    pub l2: f64,
}

/// One general linear constraint `lower ≤ x'c + u'd ≤ upper` (docs/constraints.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraint {
    /// Its name (unique in its set).
    pub name: String,
    /// State coefficients `c` (default: zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<Vec<f64>>,
    /// Control coefficients `d` (default: zero; none in the terminal set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u: Option<Vec<f64>>,
    /// Lower bound (absent or `null`: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// Upper bound (absent or `null`: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// Both sides soft with this penalty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soft: Option<Soft>,
    /// The lower side soft (overrides `soft` there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soft_lower: Option<Soft>,
    /// The upper side soft (overrides `soft` there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soft_upper: Option<Soft>,
}

/// The general constraints of a problem: the path set (stages 0..N-1) and the terminal set.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// Rows of `(x_k, u_k)` at every stage 0..N-1.
    #[serde(default)]
    pub path: Vec<Constraint>,
    /// Rows of `x_N`.
    #[serde(default)]
    pub terminal: Vec<Constraint>,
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
#[serde(deny_unknown_fields)]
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
    /// State box on stages 1..=N (default: none; `x_0` is fixed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_bounds: Option<Bounds>,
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
    /// General linear constraints (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraints: Option<Constraints>,
    /// Input-rate limits and costs (default: none; docs/constraints.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_rates: Option<InputRates>,
}

/// Limits and a cost on `u_k − u_{k−1}` per interval, with `u_{−1}` the input applied last
/// (the model's `RateModel`: docs/constraints.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputRates {
    /// The input applied last, `u_{−1}` (default: zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub previous: Option<Vec<f64>>,
    /// Lower limits of `u_k − u_{k−1}` (`null`: none; absent: none).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "some_lower_or_none"
    )]
    pub lower: Option<Vec<f64>>,
    /// Upper limits (`null`: none; absent: none).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "some_upper_or_none"
    )]
    pub upper: Option<Vec<f64>>,
    /// Both sides of every limit soft with this penalty (absent: hard).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soft: Option<Soft>,
    /// Diagonal of the rate weight `W_Δ` in the stage cost (default: zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<Vec<f64>>,
}

fn some_lower_or_none<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<Vec<f64>>, D::Error> {
    lower_or_none(d).map(Some)
}

fn some_upper_or_none<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<Vec<f64>>, D::Error> {
    upper_or_none(d).map(Some)
}

/// An object `{"X": …, "U": …}` is a starting point (both members, nothing else); a string (a
/// note) or `null` means the cold start, as docs/problem-format.md says.
fn guess_or_nothing<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Guess>, D::Error> {
    let v = serde_json::Value::deserialize(d)?;
    match v {
        serde_json::Value::Object(_) => serde_json::from_value(v)
            .map(Some)
            .map_err(|e| serde::de::Error::custom(format!("initial_guess: {e}"))),
        serde_json::Value::String(_) | serde_json::Value::Null => Ok(None),
        _ => Err(serde::de::Error::custom(
            "initial_guess: expected {\"X\": …, \"U\": …}, or a string (a note) for the cold start",
        )),
    }
}

/// The members of a problem object.
const MEMBERS: [&str; 15] = [
    "model",
    "N",
    "dt_s",
    "x0",
    "control_bounds",
    "state_bounds",
    "W_diag",
    "W_N_diag",
    "y_ref",
    "x_ref_terminal",
    "params",
    "initial_guess",
    "constraints",
    "input_rates",
    "notes",
];

/// Members that document a problem for a reader and are not read (besides `notes` and any
/// member whose name ends in `_note`).
const DOCUMENTATION: [&str; 7] = [
    "description",
    "model_description",
    "state_order",
    "control_order",
    "integrator",
    "stage_cost",
    "terminal_cost",
];

/// Levenshtein distance of two short names (case-insensitive).
fn distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (
        a.to_lowercase().chars().collect(),
        b.to_lowercase().chars().collect(),
    );
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The member a misspelt `name` most likely meant, if one is close: one that begins with it (or
/// it with the member), else the nearest by edit distance.
fn suggestion(name: &str) -> Option<&'static str> {
    let lower = name.to_lowercase();
    let prefix = |m: &str| {
        let m = m.to_lowercase();
        lower.len() >= 2 && m.len() >= 2 && (m.starts_with(&lower) || lower.starts_with(&m))
    };
    MEMBERS
        .iter()
        .map(|m| (!prefix(m), distance(name, m), *m))
        .filter(|(not_prefix, d, m)| !not_prefix || *d <= 2.max(m.len() / 4))
        .min()
        .map(|(_, _, m)| m)
}

/// Rejects members of a problem object that are neither read nor documentation, naming the
/// closest member.
pub fn check_members(problem: &serde_json::Map<String, serde_json::Value>) -> Result<(), String> {
    for name in problem.keys() {
        let known = MEMBERS.contains(&name.as_str())
            || DOCUMENTATION.contains(&name.as_str())
            || name.ends_with("_note");
        if !known {
            let hint = suggestion(name)
                .map(|m| format!(" (did you mean `{m}`?)"))
                .unwrap_or_default();
            return Err(format!(
                "unknown member `{name}` of the problem{hint}; notes for a reader go in `notes` \
                 or a member whose name ends in `_note` (docs/problem-format.md)"
            ));
        }
    }
    Ok(())
}

/// The problem of a file's JSON: its `problem` member (the file's other members are free), or
/// the whole object. Unknown members of the problem are rejected ([`check_members`]); every
/// error names the member.
pub fn parse(v: serde_json::Value) -> Result<Problem, String> {
    let serde_json::Value::Object(mut file) = v else {
        return Err("expected a JSON object (a problem, or a file with a `problem` member)".into());
    };
    let (problem, context) = match file.remove("problem") {
        Some(serde_json::Value::Object(p)) => (p, "`problem`"),
        Some(_) => return Err("`problem` is not an object".into()),
        None => (file, "the problem"),
    };
    check_members(&problem).map_err(|e| e.replace("the problem", context))?;
    serde_json::from_value(serde_json::Value::Object(problem))
        .map_err(|e| format!("{context}: {e}"))
}

impl Constraint {
    /// The bounds and softness of the model's row `index` of `set`, as written (no `soft`:
    /// hard), at every stage.
    fn model_row<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &self,
        s: &mut Solver<M, NX, NU, NP, NY, NYN>,
        set: ConstraintSet,
        index: usize,
    ) -> Result<(), ProblemError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        if self.x.is_some() || self.u.is_some() {
            return Err(ProblemError::ModelRowCoefficients(self.name.clone()));
        }
        let (lower, upper) = self.bounds();
        s.set_constraint_bounds(set, None, index, lower, upper)?;
        let (lo, up) = self.penalties();
        s.set_constraint_softness(set, None, index, lo, up)?;
        Ok(())
    }

    /// The bounds as written (absent: none).
    fn bounds(&self) -> (f64, f64) {
        (
            self.lower.unwrap_or(f64::NEG_INFINITY),
            self.upper.unwrap_or(f64::INFINITY),
        )
    }

    /// The slack penalties of the lower and the upper side (`soft_lower`/`soft_upper` over
    /// `soft`; none: hard).
    fn penalties(&self) -> (Option<SlackPenalty>, Option<SlackPenalty>) {
        let pen = |s: Option<Soft>| s.map(|s| SlackPenalty::new(s.l1, s.l2));
        (
            pen(self.soft_lower.or(self.soft)),
            pen(self.soft_upper.or(self.soft)),
        )
    }

    /// The row for the solver; coefficient vectors are checked for length (`what` names the
    /// set).
    fn linear<const NX: usize, const NU: usize>(
        &self,
        model: &'static str,
        what: &'static str,
    ) -> Result<LinearConstraint<NX, NU>, ProblemError> {
        let coefficients = |v: &Option<Vec<f64>>, field| -> Result<_, ProblemError> {
            match v {
                Some(v) if v.len() != field => Err(ProblemError::Length {
                    model,
                    what,
                    got: v.len(),
                    expected: field,
                }),
                Some(v) => Ok(Some(v.clone())),
                None => Ok(None),
            }
        };
        let c = coefficients(&self.x, NX)?.map_or(SVector::zeros(), SVector::from_vec);
        let d = coefficients(&self.u, NU)?.map_or(SVector::zeros(), SVector::from_vec);
        let (lower, upper) = self.bounds();
        let mut row = QpRow::new(c, d, lower, upper);
        (row.soft_lb, row.soft_ub) = self.penalties();
        Ok(LinearConstraint::new(self.name.clone(), row))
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
    /// The model the problem names (`bluerov2` if none), spelt as its module (`cart-pole` and
    /// `cart_pole` name the same model, as in `oc model`).
    pub fn model_name(&self) -> String {
        self.model
            .as_deref()
            .unwrap_or("bluerov2")
            .replace('-', "_")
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
        if let Some(b) = &self.state_bounds {
            s.set_state_bounds_all(
                &vector::<NX>(m, "state_bounds.lower", &b.lower)?,
                &vector::<NX>(m, "state_bounds.upper", &b.upper)?,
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
        if let Some(c) = &self.constraints {
            for (set, rows, what, declared) in [
                (
                    ConstraintSet::Path,
                    &c.path,
                    "constraints.path",
                    M::PATH_CONSTRAINTS,
                ),
                (
                    ConstraintSet::Terminal,
                    &c.terminal,
                    "constraints.terminal",
                    M::TERMINAL_CONSTRAINTS,
                ),
            ] {
                // A row named as one of the model's own sets that row; the others are linear.
                let own = |r: &Constraint| declared.iter().position(|d| d.name == r.name);
                let linear = rows
                    .iter()
                    .filter(|r| own(r).is_none())
                    .map(|r| r.linear::<NX, NU>(m, what))
                    .collect::<Result<Vec<_>, _>>()?;
                s.set_constraints(set, &linear)?;
                for r in rows {
                    if let Some(index) = own(r) {
                        r.model_row(s, set, index)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// The problem of the model's `RateModel` (states `[x; u_prev]`, outputs `[y; u − u_prev]`)
    /// that this problem's `input_rates` describe, checked against the model `M`'s sizes: `x0`
    /// with `previous`, the weights with the rate weight, the references with zero rates, the
    /// state bounds and rows' state coefficients with none on the held input, a guess with
    /// each stage's input before, and the limits as the rows `<control>_rate`.
    pub fn with_input_rates<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &self,
    ) -> Result<Problem, ProblemError>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let m = M::NAME;
        let Some(r) = &self.input_rates else {
            return Ok(self.clone());
        };
        let zeros = vec![0.0; NU];
        let previous = r.previous.clone().unwrap_or_else(|| zeros.clone());
        vector::<NU>(m, "input_rates.previous", &previous)?;
        let join = |a: &[f64], b: &[f64]| [a, b].concat();
        let mut pb = self.clone();
        pb.input_rates = None;
        vector::<NX>(m, "x0", &self.x0)?;
        pb.x0 = join(&self.x0, &previous);
        vector::<NY>(m, "W_diag", &self.W_diag)?;
        let weight = r.weight.clone().unwrap_or_else(|| zeros.clone());
        vector::<NU>(m, "input_rates.weight", &weight)?;
        pb.W_diag = join(&self.W_diag, &weight);
        pb.y_ref = match &self.y_ref {
            Reference::Constant(y) => {
                vector::<NY>(m, "y_ref", y)?;
                Reference::Constant(join(y, &zeros))
            }
            Reference::PerStage(ys) => Reference::PerStage(
                ys.iter()
                    .map(|y| vector::<NY>(m, "y_ref[k]", y).map(|_| join(y, &zeros)))
                    .collect::<Result<_, _>>()?,
            ),
        };
        if let Some(b) = &self.state_bounds {
            vector::<NX>(m, "state_bounds.lower", &b.lower)?;
            vector::<NX>(m, "state_bounds.upper", &b.upper)?;
            pb.state_bounds = Some(Bounds {
                lower: join(&b.lower, &[f64::NEG_INFINITY; NU]),
                upper: join(&b.upper, &[f64::INFINITY; NU]),
            });
        }
        let mut rows = self.constraints.clone().unwrap_or_default();
        for (set, what) in [
            (&mut rows.path, "constraints.path"),
            (&mut rows.terminal, "constraints.terminal"),
        ] {
            for c in set.iter_mut() {
                if let Some(x) = &c.x {
                    vector::<NX>(m, what, x)?;
                    c.x = Some(join(x, &zeros));
                }
            }
        }
        let lower = r
            .lower
            .clone()
            .unwrap_or_else(|| vec![f64::NEG_INFINITY; NU]);
        let upper = r.upper.clone().unwrap_or_else(|| vec![f64::INFINITY; NU]);
        vector::<NU>(m, "input_rates.lower", &lower)?;
        vector::<NU>(m, "input_rates.upper", &upper)?;
        for (i, name) in M::CONTROL_NAMES.iter().enumerate() {
            let finite = |b: f64| Some(b).filter(|b| b.is_finite());
            rows.path.push(Constraint {
                name: format!("{name}_rate"),
                x: None,
                u: None,
                lower: finite(lower[i]),
                upper: finite(upper[i]),
                soft: r.soft,
                soft_lower: None,
                soft_upper: None,
            });
        }
        pb.constraints = Some(rows);
        if let Some(g) = &self.initial_guess {
            let mut x = Vec::with_capacity(g.x.len());
            for (k, xk) in g.x.iter().enumerate() {
                vector::<NX>(m, "initial_guess.X", xk)?;
                let held = if k == 0 {
                    &previous
                } else {
                    g.u.get(k - 1).unwrap_or(&previous)
                };
                x.push(join(xk, held));
            }
            pb.initial_guess = Some(Guess { x, u: g.u.clone() });
        }
        Ok(pb)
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
            for (what, got, expected) in [("X", g.x.len(), self.N + 1), ("U", g.u.len(), self.N)] {
                if got != expected {
                    return Err(ProblemError::GuessStages {
                        what,
                        got,
                        expected,
                        n: self.N,
                    });
                }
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
