//! `oc model NAME`: what a model declares and one linearisation of its RK4 map.

use nalgebra::{SMatrix, SVector};
use oc_runtime::integrator::{rk4_linearise, Linearisation};
use oc_runtime::model::LeastSquares;
use serde::Serialize;

use super::solve::Num;

/// Options of `oc model`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The model: the name of a file of `models/` (`bluerov2`, `bluerov2_plant`, `cart_pole`, `surface_vessel`, …).
    #[arg(default_value = "bluerov2")]
    pub name: String,
    /// Shooting interval of the linearisation (s).
    #[arg(long, default_value_t = 0.05)]
    pub dt: f64,
    /// State at which to linearise, comma-separated in state order (default: zero).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub x: Option<Vec<f64>>,
    /// Control at which to linearise, comma-separated in control order (default: the midpoint of
    /// the bounds, 0 where unbounded).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub u: Option<Vec<f64>>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

impl Default for Args {
    fn default() -> Self {
        Args {
            name: "bluerov2".into(),
            dt: 0.05,
            x: None,
            u: None,
            json: false,
        }
    }
}

/// Errors of `oc model`.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The name is not a model of `models/`.
    #[error("unknown model `{0}`; known models: {known}", known = generated::MODEL_NAMES.join(", "))]
    Unknown(String),
    /// A vector option has the wrong length.
    #[error("--{what} has {got} values, the model has {expected}")]
    Length {
        /// Which option.
        what: &'static str,
        /// Values given.
        got: usize,
        /// Values expected.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("--{0} contains a value that is not finite")]
    NotFinite(&'static str),
    /// The step is not positive.
    #[error("--dt must be positive and finite, got {0}")]
    Dt(f64),
}

#[derive(Serialize)]
struct Description {
    model: &'static str,
    nx: usize,
    nu: usize,
    np: usize,
    ny: usize,
    nyn: usize,
    rk4_substeps: usize,
    states: Vec<&'static str>,
    /// The states declared `#[angle]` (the observer wraps their innovations).
    angle_states: Vec<&'static str>,
    controls: Vec<Control>,
    params: Vec<Param>,
    outputs: Vec<&'static str>,
    terminal_outputs: Vec<&'static str>,
    /// The model's own rows (`#[path_constraints]`), with their declared defaults.
    path_constraints: Vec<Row>,
    /// The model's own terminal rows (`#[terminal_constraints]`).
    terminal_constraints: Vec<Row>,
    linearisation: Lin,
}

/// A constraint row the model declares.
#[derive(Serialize)]
struct Row {
    name: &'static str,
    /// Default bounds (`null`: none; both `null`: the row is off until bounded).
    lower: Option<f64>,
    upper: Option<f64>,
    /// Default slack penalty of both sides, if soft.
    soft: Option<[f64; 2]>,
}

#[derive(Serialize)]
struct Control {
    name: &'static str,
    lower: Option<f64>,
    upper: Option<f64>,
}

#[derive(Serialize)]
struct Param {
    name: &'static str,
    default: f64,
    doc: &'static str,
}

#[derive(Serialize)]
struct Lin {
    dt: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    /// Non-finite values as `oc solve` writes them (`"nan"`, `"inf"`, `"-inf"`).
    #[serde(serialize_with = "numbers")]
    x_next: Vec<f64>,
    /// Row-major `∂F/∂x`.
    #[serde(serialize_with = "number_rows")]
    a: Vec<Vec<f64>>,
    /// Row-major `∂F/∂u`.
    #[serde(serialize_with = "number_rows")]
    b: Vec<Vec<f64>>,
}

fn numbers<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|&x| Num(x)))
}

fn number_rows<S: serde::Serializer>(m: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(
        m.iter()
            .map(|r| r.iter().map(|&x| Num(x)).collect::<Vec<_>>()),
    )
}

/// Runs `oc model`.
pub fn run(args: &Args) -> Result<(), ModelError> {
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(ModelError::Dt(args.dt));
    }
    // `cart-pole` as well as `cart_pole`: command-line names may use either.
    let name = args.name.replace('-', "_");
    let d = generated::with_model!(name.as_str(), m => describe::<
        m::Model,
        { m::NX },
        { m::NU },
        { m::NP },
        { m::NY },
        { m::NYN },
    >(args)?, other => return Err(ModelError::Unknown(other.to_string())));
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&d).expect("serialisable")
        );
    } else {
        print_text(&d);
    }
    Ok(())
}

fn vector<const N: usize>(
    what: &'static str,
    given: &Option<Vec<f64>>,
    default: impl Fn(usize) -> f64,
) -> Result<SVector<f64, N>, ModelError> {
    match given {
        None => Ok(SVector::from_fn(|i, _| default(i))),
        Some(v) if v.len() != N => Err(ModelError::Length {
            what,
            got: v.len(),
            expected: N,
        }),
        Some(v) if v.iter().any(|x| !x.is_finite()) => Err(ModelError::NotFinite(what)),
        Some(v) => Ok(SVector::from_column_slice(v)),
    }
}

fn describe<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    args: &Args,
) -> Result<Description, ModelError>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let x = vector::<NX>("x", &args.x, |_| 0.0)?;
    let u = vector::<NU>("u", &args.u, |i| {
        let (lo, hi) = (M::CONTROL_LOWER[i], M::CONTROL_UPPER[i]);
        if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            0.0
        }
    })?;
    let p = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
    let mut lin = Linearisation::<NX, NU>::default();
    rk4_linearise::<M, NX, NU, NP>(&x, &u, &p, args.dt, M::SUBSTEPS, &mut lin);
    let rows = |m: &dyn Fn(usize, usize) -> f64, r: usize, c: usize| -> Vec<Vec<f64>> {
        (0..r).map(|i| (0..c).map(|j| m(i, j)).collect()).collect()
    };
    let a: SMatrix<f64, NX, NX> = lin.a;
    let b: SMatrix<f64, NX, NU> = lin.b;
    let finite = |v: f64| v.is_finite().then_some(v);
    Ok(Description {
        model: M::NAME,
        nx: NX,
        nu: NU,
        np: NP,
        ny: NY,
        nyn: NYN,
        rk4_substeps: M::SUBSTEPS,
        states: M::STATE_NAMES.to_vec(),
        angle_states: (0..NX)
            .filter(|&i| M::ANGLE_STATES[i])
            .map(|i| M::STATE_NAMES[i])
            .collect(),
        controls: (0..NU)
            .map(|i| Control {
                name: M::CONTROL_NAMES[i],
                lower: finite(M::CONTROL_LOWER[i]),
                upper: finite(M::CONTROL_UPPER[i]),
            })
            .collect(),
        params: (0..NP)
            .map(|i| Param {
                name: M::PARAM_NAMES[i],
                default: M::PARAM_DEFAULTS[i],
                doc: M::PARAM_DOCS[i],
            })
            .collect(),
        outputs: M::OUTPUT_NAMES.to_vec(),
        terminal_outputs: M::TERMINAL_OUTPUT_NAMES.to_vec(),
        path_constraints: M::PATH_CONSTRAINTS.iter().map(row).collect(),
        terminal_constraints: M::TERMINAL_CONSTRAINTS.iter().map(row).collect(),
        linearisation: Lin {
            dt: args.dt,
            x: x.iter().copied().collect(),
            u: u.iter().copied().collect(),
            x_next: lin.x_next.iter().copied().collect(),
            a: rows(&|i, j| a[(i, j)], NX, NX),
            b: rows(&|i, j| b[(i, j)], NX, NU),
        },
    })
}

fn row(d: &oc_runtime::model::DeclaredConstraint) -> Row {
    let finite = |v: f64| v.is_finite().then_some(v);
    Row {
        name: d.name,
        lower: finite(d.lower),
        upper: finite(d.upper),
        soft: d.soft,
    }
}

fn print_text(d: &Description) {
    outln!(
        "model {}: nx = {}, nu = {}, np = {}, ny = {}, nyn = {}, RK4 substeps = {}",
        d.model,
        d.nx,
        d.nu,
        d.np,
        d.ny,
        d.nyn,
        d.rk4_substeps
    );
    outln!("states:   {}", d.states.join(", "));
    if !d.angle_states.is_empty() {
        outln!("angles:   {} (#[angle])", d.angle_states.join(", "));
    }
    outln!("controls:");
    for c in &d.controls {
        let f = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), |v| format!("{v}"));
        outln!(
            "  {:<8} in [{}, {}]",
            c.name,
            f(c.lower, "-inf"),
            f(c.upper, "inf")
        );
    }
    outln!("parameter slots:");
    for p in &d.params {
        outln!("  {:<8} = {:>9}   {}", p.name, p.default, p.doc);
    }
    outln!("stage output:    {}", d.outputs.join(", "));
    outln!("terminal output: {}", d.terminal_outputs.join(", "));
    for (what, rows) in [
        ("path constraints", &d.path_constraints),
        ("terminal constraints", &d.terminal_constraints),
    ] {
        if rows.is_empty() {
            continue;
        }
        outln!("{what} (the model's own rows, with their defaults):");
        for r in rows {
            let f = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), |v| format!("{v}"));
            let soft = r.soft.map_or("hard".to_string(), |[l1, l2]| {
                format!("soft (l1 {l1}, l2 {l2})")
            });
            let off = if r.lower.is_none() && r.upper.is_none() {
                ", off until bounded"
            } else {
                ""
            };
            outln!(
                "  {:<12} in [{}, {}], {soft}{off}",
                r.name,
                f(r.lower, "-inf"),
                f(r.upper, "inf")
            );
        }
    }
    let l = &d.linearisation;
    outln!(
        "\nRK4 map over dt = {} s at x = {:?}, u = {:?} (default parameters):",
        l.dt,
        l.x,
        l.u
    );
    outln!("x_next = {:?}", l.x_next);
    let mat = |name: &str, m: &Vec<Vec<f64>>| {
        outln!("{name} =");
        for (row, state) in m.iter().zip(&d.states) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:>9.4}")).collect();
            outln!("  {:<6} [{}]", state, cells.join(" "));
        }
    };
    mat("A = dF/dx", &l.a);
    mat("B = dF/du", &l.b);
}
