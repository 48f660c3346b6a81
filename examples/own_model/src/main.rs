//! A model in a crate of its own, with `oc` as its only oc dependency: a point mass in the plane
//! with quadratic drag, written with `#[oc::model]`; a full SQP to convergence and an RTI closed
//! loop, each checked against a computation of its own. Exits with status 1 when a check fails.
//!
//! - The full SQP (no bound active at its solution) is a stationary point of the single-shooting
//!   cost `J(U)`, computed here from `Model::rk4` alone: every central finite difference of `J`
//!   over the controls vanishes, while at the start they do not; the solver's states are the
//!   rollout of its controls and its cost is `J`.
//! - The RTI loop, on a plant integrated ten times finer, reaches a farther setpoint with the
//!   force bounds active at the start and never exceeded.
//! - The model's C ABI (`oc::c_api!`, with `oc`'s feature `capi`), called as C calls it, solves
//!   the full SQP's problem to the same controls, bit for bit, and its header declares the
//!   functions and includes the common header.
//! - The model's own constraint, a speed limit `vx² + vy² ≤ v_max²` declared off
//!   (`#[bounds(-inf, inf)]`) and switched on at run time: the full SQP's rollout, by
//!   `Model::rk4` alone, keeps the limit at every stage and reaches it, and the constrained cost
//!   is above the unconstrained one.
//! - The same RTI loop with the force's rate limited (`point_mass::RateSolver`, the model with
//!   the last applied input as states; `set_rate_bounds`): every applied force differs from the
//!   one before by at most the limit, the limit is reached, and the loop still reaches the
//!   setpoint.

use oc::nalgebra::{SMatrix, SVector};
use oc::sqp::{SolverConfig, SqpStatus};

#[oc::model]
pub mod point_mass {
    use oc::Scalar;

    /// Position (m) and velocity (m/s) in the plane.
    #[states]
    pub struct State<S> {
        pub px: S,
        pub py: S,
        pub vx: S,
        pub vy: S,
    }

    /// Force (N) along x and y.
    #[controls]
    pub struct Control<S> {
        #[bounds(-5.0, 5.0)]
        pub fx: S,
        #[bounds(-5.0, 5.0)]
        pub fy: S,
    }

    #[params]
    pub struct Params<S> {
        /// Mass (kg).
        #[default(2.0)]
        pub mass: S,
        /// Quadratic drag coefficient (N s²/m²).
        #[default(0.5)]
        pub drag: S,
    }

    /// A speed limit, off until its bound is set at run time.
    #[path_constraints]
    pub struct Limits<S> {
        /// Squared speed (m²/s²).
        #[bounds(-inf, inf)]
        pub speed_sq: S,
    }

    /// The squared speed (a state row: the control argument is unused).
    pub fn path_constraints<S: Scalar>(x: &State<S>, _u: &Control<S>, _p: &Params<S>) -> Limits<S> {
        Limits {
            speed_sq: x.vx * x.vx + x.vy * x.vy,
        }
    }

    /// Newton's law with the drag `−c ‖v‖ v` (the speed smoothed at rest).
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        let speed = (x.vx * x.vx + x.vy * x.vy + 1e-6).sqrt();
        State {
            px: x.vx,
            py: x.vy,
            vx: (u.fx - p.drag * speed * x.vx) / p.mass,
            vy: (u.fy - p.drag * speed * x.vy) / p.mass,
        }
    }
}

use point_mass::{Control, Model, Params, Solver, State, NP, NU, NX, NY, NYN};

const HORIZON: usize = 30;
const DT: f64 = 0.1;
/// Weights of `y = [px, py, vx, vy, fx, fy]` and of the terminal `y_N = x`.
const W: [f64; NY] = [10.0, 10.0, 1.0, 1.0, 1.0, 1.0];
const W_N: [f64; NYN] = [20.0, 20.0, 2.0, 2.0];

type Failure = Box<dyn std::error::Error>;

fn check(ok: bool, what: String) -> Result<(), Failure> {
    if ok {
        println!("ok: {what}");
        Ok(())
    } else {
        Err(format!("check failed: {what}").into())
    }
}

/// A solver with the weights above and the reference "at rest at `target`".
fn solver_to(target: [f64; 2]) -> Result<Solver, Failure> {
    let mut solver = Solver::new(SolverConfig::new(HORIZON, DT))?;
    solver.set_params_all(&Params::DEFAULTS.to_vector())?;
    solver.set_weight_all(&SMatrix::from_diagonal(&SVector::from(W)))?;
    solver.set_terminal_weight(&SMatrix::from_diagonal(&SVector::from(W_N)))?;
    let rest = State {
        px: target[0],
        py: target[1],
        vx: 0.0,
        vy: 0.0,
    };
    let mut y_ref = SVector::<f64, NY>::zeros();
    y_ref.fixed_rows_mut::<NX>(0).copy_from(&rest.to_vector());
    solver.set_reference_all(&y_ref)?;
    solver.set_terminal_reference(&rest.to_vector())?;
    Ok(solver)
}

/// The single-shooting cost of the controls `us` from `x0`, as the solver defines it
/// (`Σ dt·½‖y_k − y_ref‖²_W + ½‖x_N − x_ref‖²_{W_N}`), by `Model::rk4` alone.
fn single_shooting_cost(x0: &State<f64>, us: &[[f64; NU]], target: [f64; 2]) -> f64 {
    let rest = [target[0], target[1], 0.0, 0.0];
    let p = Params::DEFAULTS;
    let mut x = *x0;
    let mut cost = 0.0;
    for u in us {
        let u = Control::from_array(*u);
        let (xa, ua) = (x.to_array(), u.to_array());
        for i in 0..NX {
            cost += DT * 0.5 * W[i] * (xa[i] - rest[i]).powi(2);
        }
        for i in 0..NU {
            cost += DT * 0.5 * W[NX + i] * ua[i].powi(2);
        }
        x = Model::rk4(&x, &u, &p, DT);
    }
    let xa = x.to_array();
    cost + (0..NX)
        .map(|i| 0.5 * W_N[i] * (xa[i] - rest[i]).powi(2))
        .sum::<f64>()
}

/// Central finite differences of the single-shooting cost over every control, `∞`-norm.
fn gradient_norm(x0: &State<f64>, us: &[[f64; NU]], target: [f64; 2]) -> f64 {
    let h = 1e-6;
    let mut largest = 0.0_f64;
    let mut trial = us.to_vec();
    for k in 0..us.len() {
        for i in 0..NU {
            trial[k][i] = us[k][i] + h;
            let up = single_shooting_cost(x0, &trial, target);
            trial[k][i] = us[k][i] - h;
            let down = single_shooting_cost(x0, &trial, target);
            trial[k][i] = us[k][i];
            largest = largest.max(((up - down) / (2.0 * h)).abs());
        }
    }
    largest
}

/// The full SQP from rest at the origin to rest at (1, −0.5) m.
fn full_sqp() -> Result<(), Failure> {
    let target = [1.0, -0.5];
    let x0 = State {
        px: 0.0,
        py: 0.0,
        vx: 0.0,
        vy: 0.0,
    };
    let mut solver = solver_to(target)?;
    solver.set_x0(&x0.to_vector())?;
    let start: Vec<[f64; NU]> = solver
        .controls()
        .iter()
        .map(|u| Control::from_vector(u).to_array())
        .collect();
    let stats = solver.solve();
    println!(
        "full SQP: {} after {} iterations, cost {:.6}, first force {:?} N",
        stats.status.name(),
        stats.iterations,
        solver.cost(),
        solver.first_control().as_slice()
    );
    check(
        stats.status == SqpStatus::Converged,
        format!("the SQP converges ({})", stats.status.name()),
    )?;
    let us: Vec<[f64; NU]> = solver
        .controls()
        .iter()
        .map(|u| Control::from_vector(u).to_array())
        .collect();

    // First-order optimality holds in this form only with every bound inactive.
    let largest_force = us.iter().flatten().fold(0.0_f64, |m, f| m.max(f.abs()));
    check(
        largest_force < Control::UPPER.fx - 1e-3,
        format!("no force bound is active (largest |force| {largest_force:.3} N)"),
    )?;

    // The multiple-shooting states are the rollout of the controls.
    let mut x = x0;
    let mut defect = 0.0_f64;
    for (k, u) in us.iter().enumerate() {
        x = Model::rk4(&x, &Control::from_array(*u), &Params::DEFAULTS, DT);
        defect = defect.max((solver.states()[k + 1] - x.to_vector()).amax());
    }
    check(
        defect < 1e-8,
        format!("the states are the rollout of the controls (largest gap {defect:.1e})"),
    )?;

    let cost = single_shooting_cost(&x0, &us, target);
    check(
        (cost - solver.cost()).abs() <= 1e-9 * cost.max(1.0),
        format!(
            "the solver's cost {:.9} is the single-shooting cost {cost:.9}",
            solver.cost()
        ),
    )?;

    let at_start = gradient_norm(&x0, &start, target);
    let at_solution = gradient_norm(&x0, &us, target);
    check(
        at_start > 1.0 && at_solution < 1e-6,
        format!(
            "finite-difference gradient of the cost over the controls: {at_start:.2e} at the \
             start, {at_solution:.1e} at the solution"
        ),
    )?;
    Ok(())
}

/// SQP-RTI in a closed loop from rest at the origin to rest at (2, −1) m.
fn rti_loop() -> Result<(), Failure> {
    let target = [2.0, -1.0];
    let mut solver = solver_to(target)?;
    let p = Params::DEFAULTS;
    let mut x = State {
        px: 0.0,
        py: 0.0,
        vx: 0.0,
        vy: 0.0,
    };
    let (mut failures, mut largest_force) = (0, 0.0_f64);
    solver.prepare();
    for _ in 0..100 {
        let stats = solver.feedback(&x.to_vector())?; // measurement in, control out
        if !stats.status.is_usable() {
            failures += 1;
        }
        let u = Control::from_vector(solver.first_control());
        largest_force = largest_force.max(u.fx.abs()).max(u.fy.abs());
        for _ in 0..10 {
            x = Model::rk4(&x, &u, &p, DT / 10.0); // the plant, integrated finely
        }
        solver.shift();
        solver.prepare(); // linearise for the next period while the plant moves
    }
    let miss = (x.px - target[0]).hypot(x.py - target[1]);
    let speed = x.vx.hypot(x.vy);
    println!(
        "RTI loop, 10 s: at ({:.4}, {:.4}) m, speed {speed:.1e} m/s, largest |force| {largest_force:.4} N",
        x.px, x.py
    );
    check(
        failures == 0,
        format!("every RTI step is usable ({failures} failed)"),
    )?;
    check(
        miss < 1e-2 && speed < 1e-2,
        format!("the loop reaches the setpoint (miss {miss:.1e} m, speed {speed:.1e} m/s)"),
    )?;
    check(
        (largest_force - Control::UPPER.fx).abs() < 1e-6,
        format!("the force bound is reached and kept ({largest_force:.6} N)"),
    )?;
    Ok(())
}

// The C ABI of the model: `oc_point_mass_c_create`, `oc_point_mass_c_solve`, … (docs/embedding.md);
// a C program links them from this crate built as a `staticlib`.
oc::c_api!(point_mass_c, crate::point_mass);

/// The full SQP's problem through the C functions, against the Rust API.
fn c_abi() -> Result<(), Failure> {
    use oc::capi::OcConfig;
    let (target, x0) = ([1.0, -0.5], [0.0; NX]);
    let mut rust = solver_to(target)?;
    rust.set_x0(&SVector::from(x0))?;
    let rust_status = rust.solve().status;
    let mut w = [0.0; NY * NY];
    for (i, wi) in W.iter().enumerate() {
        w[i * NY + i] = *wi;
    }
    let mut w_n = [0.0; NYN * NYN];
    for (i, wi) in W_N.iter().enumerate() {
        w_n[i * NYN + i] = *wi;
    }
    let mut y_ref = [0.0; NY];
    y_ref[..2].copy_from_slice(&target);
    let p = Params::DEFAULTS.to_vector();
    let mut u = vec![0.0; HORIZON * NU];
    let mut config = std::mem::MaybeUninit::<OcConfig>::uninit();
    let mut h = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the length the call is told; one handle, freed once.
    let (codes, status) = unsafe {
        use point_mass_c as c;
        let codes = [
            c::config_default(config.as_mut_ptr(), HORIZON as u32, DT),
            c::create(config.as_ptr(), &mut h),
            c::set_params_all(h, p.as_ptr(), NP),
            c::set_weight_all(h, w.as_ptr(), w.len()),
            c::set_terminal_weight(h, w_n.as_ptr(), w_n.len()),
            c::set_reference_all(h, y_ref.as_ptr(), NY),
            c::set_terminal_reference(h, y_ref.as_ptr(), NYN),
            c::set_x0(h, x0.as_ptr(), NX),
        ];
        let status = c::solve(h);
        let got = c::get_controls(h, u.as_mut_ptr(), u.len());
        c::free(h);
        (codes.into_iter().chain([got]).collect::<Vec<_>>(), status)
    };
    check(
        codes.iter().all(|&c| c == 0),
        format!("every C call succeeds ({codes:?})"),
    )?;
    let same = rust.controls().iter().flat_map(|uk| uk.iter()).eq(u.iter());
    check(
        status == 0 && rust_status == SqpStatus::Converged && same,
        format!("the C ABI converges (status {status}) to the Rust solver's controls, bit for bit"),
    )?;
    let header = point_mass_c::header();
    check(
        header.contains("int32_t oc_point_mass_c_solve(oc_point_mass_c_solver *solver);")
            && header.contains("#define OC_POINT_MASS_C_NX 4"),
        "the header declares the functions and the dimensions".into(),
    )?;
    let common = oc::capi::common_header();
    check(
        header.contains("#include \"oc_common.h\"")
            && !header.contains("typedef struct oc_config")
            && common.contains("typedef struct oc_config"),
        "the model's header includes oc_common.h, which declares the shared types".into(),
    )
}

/// The full SQP's problem with the speed limit on: the rollout of its controls keeps it.
fn speed_limit() -> Result<(), Failure> {
    use oc::sqp::ConstraintSet;
    let (target, v_max) = ([1.0, -0.5], 0.3);
    let x0 = SVector::<f64, NX>::zeros();
    let mut free = solver_to(target)?;
    free.set_x0(&x0)?;
    free.solve();
    let mut solver = solver_to(target)?;
    solver.set_x0(&x0)?;
    check(
        solver.constraint_name(ConstraintSet::Path, 0) == Some("speed_sq"),
        "the model's row is the path set's first".into(),
    )?;
    solver.set_constraint_bounds(
        ConstraintSet::Path,
        None,
        0,
        f64::NEG_INFINITY,
        v_max * v_max,
    )?;
    let stats = solver.solve();
    check(
        stats.status == SqpStatus::Converged,
        format!("the constrained SQP converges ({})", stats.status.name()),
    )?;
    let mut x = State::from_vector(&x0);
    let mut fastest = 0.0_f64;
    for u in solver.controls() {
        x = Model::rk4(&x, &Control::from_vector(u), &Params::DEFAULTS, DT);
        fastest = fastest.max(x.vx.hypot(x.vy));
    }
    println!(
        "speed limit {v_max} m/s: fastest {fastest:.6} m/s, cost {:.6}",
        solver.cost()
    );
    check(
        fastest <= v_max + 1e-6 && fastest >= v_max - 1e-3,
        format!("the rollout keeps and reaches the limit (fastest {fastest:.6} m/s)"),
    )?;
    check(
        solver.cost() > free.cost(),
        format!(
            "the limit costs ({:.6} > {:.6})",
            solver.cost(),
            free.cost()
        ),
    )
}

/// The RTI loop of [`rti_loop`] with `|u_k − u_{k−1}| ≤ 0.5 N` per 0.1 s interval, hard, from
/// rest: the solver's initial state carries the force applied last (`RateModel::state`).
fn rate_limited_rti_loop() -> Result<(), Failure> {
    use point_mass::{RateModel, RateSolver, NX_RATES, NY_RATES};
    let (target, delta) = ([2.0, -1.0], 0.5);
    let mut solver = RateSolver::new(SolverConfig::new(HORIZON, DT))?;
    let mut w = SVector::<f64, NY_RATES>::zeros();
    w.fixed_rows_mut::<NY>(0).copy_from(&SVector::from(W));
    solver.set_weight_all(&SMatrix::from_diagonal(&w))?;
    solver.set_terminal_weight(&SMatrix::from_diagonal(&SVector::from(W_N)))?;
    let rest = State {
        px: target[0],
        py: target[1],
        vx: 0.0,
        vy: 0.0,
    };
    let mut y_ref = SVector::<f64, NY_RATES>::zeros();
    y_ref.fixed_rows_mut::<NX>(0).copy_from(&rest.to_vector());
    solver.set_reference_all(&y_ref)?;
    solver.set_terminal_reference(&rest.to_vector())?;
    let limit = SVector::<f64, NU>::from_element(delta);
    solver.set_rate_bounds(None, &-limit, &limit)?;
    let mut x = State {
        px: 0.0,
        py: 0.0,
        vx: 0.0,
        vy: 0.0,
    };
    let (mut u_last, mut largest_change, mut failures) = (SVector::<f64, NU>::zeros(), 0.0_f64, 0);
    solver.prepare();
    for _ in 0..150 {
        let x0: SVector<f64, NX_RATES> = RateModel::state(&x.to_vector(), &u_last);
        if !solver.feedback(&x0)?.status.is_usable() {
            failures += 1;
        }
        let u = *solver.first_control();
        largest_change = largest_change.max((u - u_last).amax());
        u_last = u;
        for _ in 0..10 {
            x = Model::rk4(&x, &Control::from_vector(&u), &Params::DEFAULTS, DT / 10.0);
        }
        solver.shift();
        solver.prepare();
    }
    let miss = (x.px - target[0]).hypot(x.py - target[1]);
    println!(
        "rate-limited RTI loop, 15 s: miss {miss:.1e} m, largest force change {largest_change:.6} N per interval"
    );
    check(
        failures == 0,
        format!("every rate-limited RTI step is usable ({failures} failed)"),
    )?;
    check(
        largest_change <= delta + 1e-7 && largest_change > delta - 1e-3,
        format!("the rate limit is reached and kept ({largest_change:.6} N)"),
    )?;
    check(
        miss < 1e-2,
        format!("the rate-limited loop reaches the setpoint (miss {miss:.1e} m)"),
    )
}

fn main() -> Result<(), Failure> {
    full_sqp()?;
    rti_loop()?;
    c_abi()?;
    speed_limit()?;
    rate_limited_rti_loop()?;
    println!("own_model: all checks passed");
    Ok(())
}
