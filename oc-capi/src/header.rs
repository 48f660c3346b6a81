//! The C headers: `oc_common.h` ([`common_header`]), the types, codes and statuses every
//! model shares, and one model's `oc_<name>.h` ([`header`]), written from the model's own
//! metadata (names, dimensions, bounds, slot defaults) and the function list of
//! [`crate::c_api!`], which includes the common one.
//!
//! The header is generated here rather than by cbindgen: the functions are emitted by a
//! declarative macro per model, which cbindgen cannot see without expanding the crate, and the
//! model constants come from trait constants, not from Rust items. The declarations below and
//! the shims of [`crate::c_api!`] are kept in step by the tests of `oc-capi`, which compile C and
//! C++ programs against every header with `-Wall -Wextra -Werror` and run them.

use std::fmt::Write as _;

use oc_runtime::model::LeastSquares;

/// The types and codes every model's header shares: the body of `oc_common.h`.
const COMMON: &str = r#"/* ---- Return codes (every function but *_free and *_horizon) ----------------------------- */

/** The call was carried out. */
#define OC_OK 0
/** A pointer argument was null. */
#define OC_ERROR_NULL (-1)
/** An array argument has the wrong length. */
#define OC_ERROR_LENGTH (-2)
/** An input is NaN or infinite where a finite number is needed (bounds may be +-INFINITY). */
#define OC_ERROR_NON_FINITE (-3)
/** A value out of range: stage index, lower > upper, a weight not positive semidefinite, a
 *  setting or configuration that cannot work, an unknown enum code. */
#define OC_ERROR_INVALID (-4)
/** The solver panicked (a bug in oc): the handle is unusable, only *_free accepts it. */
#define OC_ERROR_PANIC (-5)

/* ---- Solver status: what *_solve and *_feedback return when they ran (>= 0) ------------- */

/** Every scaled KKT residual is finite and below the tolerance. */
#define OC_STATUS_CONVERGED 0
/** The iteration limit was reached below the acceptable tolerance (usable). */
#define OC_STATUS_ACCEPTABLE 1
/** One real-time iteration was taken (the RTI does not test convergence; usable). */
#define OC_STATUS_RTI_STEP 2
/** The iteration limit was reached above the acceptable tolerance. */
#define OC_STATUS_MAX_ITERATIONS 3
/** The wall-clock budget (settings.max_time) ran out. */
#define OC_STATUS_TIME_LIMIT 4
/** The QP back end did not solve a subproblem (oc_stats.qp_status says why). */
#define OC_STATUS_QP_FAILURE 5
/** No step length gave sufficient progress; the step was not taken. */
#define OC_STATUS_LINE_SEARCH_FAILED 6
/** A model evaluation, residual or iterate was not finite. */
#define OC_STATUS_NON_FINITE_ITERATE 7
/** Nothing solved yet (the statistics of a new solver). */
#define OC_STATUS_UNSOLVED 8
/** The QP back end refused the subproblem before solving it (its setup failed). */
#define OC_STATUS_QP_REJECTED 9
/** The RTI's exact Hessian is not convex within the inertia correction's largest shift. */
#define OC_STATUS_HESSIAN_NOT_CONVEX 10
/** A status of a newer solver that this header does not name. */
#define OC_STATUS_OTHER 11
/** The linearised constraints have no feasible point (a QP failure whose cause is known: the
 *  constraint missed most is in the solver's report). */
#define OC_STATUS_INFEASIBLE 12

/** Whether a status code means the solution can be used (converged, acceptable, RTI step). */
static inline int oc_status_is_usable(int32_t status) {
    return status == OC_STATUS_CONVERGED || status == OC_STATUS_ACCEPTABLE ||
           status == OC_STATUS_RTI_STEP;
}

/* ---- QP status (oc_stats.qp_status when the status is OC_STATUS_QP_FAILURE) -------------- */

#define OC_QP_SOLVED 0
#define OC_QP_MAX_ITERATIONS 1
#define OC_QP_PRIMAL_INFEASIBLE 2
#define OC_QP_DUAL_INFEASIBLE 3
#define OC_QP_NUMERICAL_FAILURE 4
/** A QP status of a newer solver that this header does not name. */
#define OC_QP_OTHER 5

/* ---- Enum codes of the settings -------------------------------------------------------- */

/** Gauss-Newton Hessian dt J'WJ (the RTI default). */
#define OC_HESSIAN_GAUSS_NEWTON 0
/** Exact Hessian of the Lagrangian, convexified where needed. */
#define OC_HESSIAN_EXACT 1
/** Gauss-Newton while it converges fast, exact afterwards (the solve default). */
#define OC_HESSIAN_AUTO 2
/** Structure-exploiting Riccati interior point (allocation free; the default). */
#define OC_QP_RICCATI 0
/** clarabel, the generic conic solver, in a library built with it (oc's own is); else
 *  *_create rejects it. */
#define OC_QP_CLARABEL 1

/** The four KKT residuals, or their tolerances. */
typedef struct oc_kkt {
    double stat; /**< stationarity */
    double eq;   /**< equality constraints (dynamics, initial state) */
    double ineq; /**< inequality constraints (bounds) */
    double comp; /**< complementarity */
} oc_kkt;

/** Options of the SQP and the RTI; *_get_settings / *_set_settings at any time. */
typedef struct oc_settings {
    uint32_t max_iter;           /**< SQP iteration limit of *_solve (>= 1) */
    int32_t hessian;             /**< OC_HESSIAN_* of *_solve */
    int32_t rti_hessian;         /**< OC_HESSIAN_* of the RTI (*_prepare) */
    int32_t line_search;         /**< 0 or 1: line search in *_solve (else full steps) */
    int32_t qp_warm_start;       /**< 0 or 1: warm start each QP from the previous one */
    int32_t qp_active_set_guess; /**< 0 or 1: with the warm start, try its active set first */
    oc_kkt tol;                  /**< tolerances of the scaled KKT residuals (docs/solver.md) */
    oc_kkt acceptable_tol;       /**< below these, an iteration limit is OC_STATUS_ACCEPTABLE */
    double armijo;               /**< Armijo constant, in (0, 1) */
    double min_step;             /**< smallest step length tried, in (0, 1] */
    double max_time;             /**< wall-clock budget of one *_solve (s); INFINITY for none */
    int32_t log_iterations;      /**< 0 or 1: keep the iteration log (*_get_iteration_log) */
} oc_settings;

/** What fixes a solver's memory: given once to *_create. Fill it with *_config_default. */
typedef struct oc_config {
    uint32_t horizon;     /**< horizon N (shooting intervals, >= 1) */
    uint32_t substeps;    /**< RK4 substeps per interval; 0 takes the model's default */
    int32_t qp;           /**< OC_QP_RICCATI or OC_QP_CLARABEL */
    uint32_t qp_max_iter; /**< QP iteration limit (>= 1) */
    double dt;            /**< shooting interval (s) */
    oc_kkt qp_tol;        /**< tolerances of the QP back end */
    oc_settings sqp;      /**< the SQP options */
} oc_config;

/** What the last *_solve or *_feedback reported. */
typedef struct oc_stats {
    int32_t status;              /**< OC_STATUS_* */
    int32_t qp_status;           /**< OC_QP_* when status is OC_STATUS_QP_FAILURE, else 0 */
    uint32_t iterations;         /**< SQP iterations */
    uint32_t qp_iterations;      /**< QP iterations, summed */
    uint32_t qp_active_set_hits; /**< QPs solved on their warm start's active set */
    uint32_t soc_steps;          /**< second-order corrections tried */
    uint32_t gauss_newton_steps; /**< exact-Hessian iterations that took Gauss-Newton */
    uint32_t step_backs;         /**< steps shortened after a failed QP */
    uint32_t restorations;       /**< feasibility restorations by rollout */
    oc_kkt kkt;                  /**< KKT residuals at the returned iterate, unscaled */
    oc_kkt kkt_scaled;           /**< the same, scaled as the termination test sees them */
    double cost;                 /**< objective at the returned iterate */
    double step;                 /**< last accepted step length */
    double regularisation;       /**< largest Hessian regularisation added */
    double time_linearise;       /**< time linearising and building QPs (s) */
    double time_qp;              /**< time in the QP back end (s) */
    double time_total;           /**< total time of the call (s) */
    int32_t soft_set;            /**< the soft constraint violated most: OC_CONSTRAINTS_*, -1 none */
    uint32_t soft_index;         /**< its index in the set */
    uint32_t soft_stage;         /**< its stage */
    double soft_amount;          /**< its violation */
    int32_t infeasible_kind;     /**< with OC_STATUS_INFEASIBLE: OC_INFEASIBLE_*, else -1 */
    uint32_t infeasible_index;   /**< the constraint's index (in its set, or the state's) */
    uint32_t infeasible_stage;   /**< its stage */
    double infeasible_amount;    /**< its least violation */
} oc_stats;

/* ---- The iteration log (docs/solver.md) --------------------------------------------------- */

/** What acted in an iteration (oc_iteration.policy). */
#define OC_POLICY_STEP 0
#define OC_POLICY_CORRECTED_STEP 1
#define OC_POLICY_GAUSS_NEWTON 2
#define OC_POLICY_STEP_BACK 3
#define OC_POLICY_RESTORATION 4
#define OC_POLICY_STOP 5

/** One iteration of the full SQP (with oc_settings.log_iterations). */
typedef struct oc_iteration {
    uint32_t iteration;      /**< the iteration counter at the iterate (0: the guess) */
    int32_t policy;          /**< OC_POLICY_* */
    int32_t exact_hessian;   /**< whether the exact Hessian was built */
    uint32_t qp_iterations;  /**< QP iterations spent */
    double cost;             /**< objective at the iterate */
    oc_kkt kkt;              /**< KKT residuals at the iterate, unscaled */
    oc_kkt kkt_scaled;       /**< the same, scaled as the termination test sees them */
    double step;             /**< step length taken from the iterate (0 if none) */
    double regularisation;   /**< largest Hessian regularisation of the solve so far */
} oc_iteration;

/* ---- General constraints (docs/constraints.md) ------------------------------------------- */

#define OC_CONSTRAINTS_PATH 0
#define OC_CONSTRAINTS_TERMINAL 1
/** What OC_STATUS_INFEASIBLE names (oc_stats.infeasible_kind). */
#define OC_INFEASIBLE_PATH 0
#define OC_INFEASIBLE_TERMINAL 1
#define OC_INFEASIBLE_STATE_LOWER 2
#define OC_INFEASIBLE_STATE_UPPER 3
"#;

/// `oc_common.h`: the return codes, statuses, enum codes and structs of every model's C ABI,
/// which each model's header ([`header`]) includes. The text is the same for every model (and
/// every crate with the same version of oc), so the headers of several models share one copy.
pub fn common_header() -> String {
    format!(
        "/* oc_common.h: the types, return codes and statuses of the C interface of every oc\n \
         * model; each model's header oc_<name>.h includes it.\n \
         *\n \
         * Generated by oc (oc_capi::common_header); do not edit. The same text for every model\n \
         * and every crate with the same version of oc. Rewrite oc's own with\n \
         * `OC_UPDATE_HEADERS=1 cargo test -p oc-capi --test header`. */\n\
         #ifndef OC_COMMON_H\n#define OC_COMMON_H\n\n\
         #include <stdint.h>\n\n\
         #ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n\
         {COMMON}\n\
         #ifdef __cplusplus\n}}\n#endif\n\n\
         #endif /* OC_COMMON_H */\n"
    )
}

/// The functions of one model; `$P` stands for the prefix `oc_<model>`, `$M` for `OC_<MODEL>`.
const FUNCTIONS: &str = r#"/** The solver of this model (opaque). One thread at a time per handle. */
typedef struct $P_solver $P_solver;

/* ---- Creation ---------------------------------------------------------------------------
 * Only *_create allocates; no other function does. */

/** The default configuration for horizon `horizon` and interval `dt` (s) into `*config`. */
int32_t $P_config_default(oc_config *config, uint32_t horizon, double dt);
/** A solver from `*config` into `*solver` (NULL on failure; $P_last_error(NULL) says why). */
int32_t $P_create(const oc_config *config, $P_solver **solver);
/** Frees a solver from $P_create (NULL is ignored). */
void $P_free($P_solver *solver);
/** The message of the last failed call on `solver` ("" after a success); with NULL, of the last
 *  failed call on this thread without a handle ($P_create, $P_rk4_step, a NULL handle). Valid
 *  until the next call on the same handle (or thread). */
const char *$P_last_error(const $P_solver *solver);
/** The horizon N (0 for NULL). */
uint32_t $P_horizon(const $P_solver *solver);

/* ---- Settings (validated as a whole; a rejected call changes nothing) ------------------ */

int32_t $P_get_settings($P_solver *solver, oc_settings *settings);
int32_t $P_set_settings($P_solver *solver, const oc_settings *settings);

/* ---- Problem data: arrays of `len` doubles, checked against the dimensions below; stage
 * indices 0..N-1 (bounds on states 1..N, parameters and state guesses 0..N). A rejected call
 * changes nothing. Weights are column-major square matrices. --------------------------- */

/** The measured initial state ($M_NX values). */
int32_t $P_set_x0($P_solver *solver, const double *x0, size_t len);
/** The stage reference y_ref ($M_NY values) of stage `stage`, or of every stage. */
int32_t $P_set_reference($P_solver *solver, size_t stage, const double *y_ref, size_t len);
int32_t $P_set_reference_all($P_solver *solver, const double *y_ref, size_t len);
/** The terminal reference ($M_NYN values). */
int32_t $P_set_terminal_reference($P_solver *solver, const double *y_ref, size_t len);
/** The stage weight W ($M_NY * $M_NY values, symmetric positive semidefinite). */
int32_t $P_set_weight($P_solver *solver, size_t stage, const double *w, size_t len);
int32_t $P_set_weight_all($P_solver *solver, const double *w, size_t len);
/** The terminal weight W_N ($M_NYN * $M_NYN values). */
int32_t $P_set_terminal_weight($P_solver *solver, const double *w, size_t len);
/** Control bounds ($M_NU values each, +-INFINITY for none). */
int32_t $P_set_control_bounds($P_solver *solver, size_t stage, const double *lower,
                             const double *upper, size_t len);
int32_t $P_set_control_bounds_all($P_solver *solver, const double *lower, const double *upper,
                                 size_t len);
/** State bounds ($M_NX values each) of stage 1..N, or of every stage 1..N. */
int32_t $P_set_state_bounds($P_solver *solver, size_t stage, const double *lower,
                           const double *upper, size_t len);
int32_t $P_set_state_bounds_all($P_solver *solver, const double *lower, const double *upper,
                               size_t len);
/** General linear constraints (docs/constraints.md) of `set` (OC_CONSTRAINTS_PATH: stages
 *  0..N-1, OC_CONSTRAINTS_TERMINAL: stage N): `count` rows, row i being
 *  lower[i] <= c[i*$M_NX..]'x + d[i*$M_NU..]'u <= upper[i] (c, d row-major, NULL for zero; NULL d
 *  for the terminal set; +-INFINITY for no bound, lower = upper for an equality), named names[i]
 *  (NULL names: row_<i>). Hard until softened. A configuration call: it allocates. */
int32_t $P_set_constraints($P_solver *solver, int32_t set, size_t count, const double *c,
                          const double *d, const double *lower, const double *upper,
                          const char *const *names);
/** The bounds of constraint `index` of `set` at `stage` (-1: every stage of the set). */
int32_t $P_set_constraint_bounds($P_solver *solver, int32_t set, int64_t stage, size_t index,
                                double lower, double upper);
/** Which sides of constraint `index` are soft (non-zero soft_lower / soft_upper) at `stage` (-1:
 *  every stage), with the L1 and L2 weights of their slacks (l1 s + l2 s^2 / 2). */
int32_t $P_set_constraint_softness($P_solver *solver, int32_t set, int64_t stage, size_t index,
                                  int32_t soft_lower, double l1_lower, double l2_lower,
                                  int32_t soft_upper, double l1_upper, double l2_upper);
/** Parameter slots ($M_NP values; $M_PARAM_DEFAULTS, indices $M_P_*) of stage 0..N, or all. */
int32_t $P_set_params($P_solver *solver, size_t stage, const double *p, size_t len);
int32_t $P_set_params_all($P_solver *solver, const double *p, size_t len);
/** Initial guesses of one stage's state (0..N) and control (0..N-1). */
int32_t $P_set_state_guess($P_solver *solver, size_t stage, const double *x, size_t len);
int32_t $P_set_control_guess($P_solver *solver, size_t stage, const double *u, size_t len);

/* ---- Solving ------------------------------------------------------------------------- */

/** The full SQP from the current guess: returns OC_STATUS_* (or a negative error code). */
int32_t $P_solve($P_solver *solver);
/** RTI preparation: linearise at the (shifted) guess, before the measurement arrives. */
int32_t $P_prepare($P_solver *solver);
/** RTI feedback on the measured state ($M_NX values): returns OC_STATUS_RTI_STEP when the step
 *  was taken, another OC_STATUS_* when not (or a negative error code). */
int32_t $P_feedback($P_solver *solver, const double *x0, size_t len);
/** The warm start for the next period: every stage moves one forward. */
int32_t $P_shift($P_solver *solver);
/** Forgets the solution (states at x0, controls nearest zero, multipliers zero). */
int32_t $P_cold_start($P_solver *solver);

/* ---- Results ------------------------------------------------------------------------- */

/** The first control u_0 ($M_NU values). */
int32_t $P_get_first_control($P_solver *solver, double *u, size_t len);
/** All controls u_0..u_{N-1}, stage after stage (N * $M_NU values). */
int32_t $P_get_controls($P_solver *solver, double *u, size_t len);
/** All states x_0..x_N, stage after stage ((N + 1) * $M_NX values). */
int32_t $P_get_states($P_solver *solver, double *x, size_t len);
/** The statistics of the last *_solve or *_feedback. */
int32_t $P_get_stats($P_solver *solver, oc_stats *stats);
/** The last *_solve's iteration log (with oc_settings.log_iterations): the first `capacity`
 *  records into `out`, their number into `count`. */
int32_t $P_get_iteration_log($P_solver *solver, oc_iteration *out, size_t capacity,
                            size_t *count);

/* ---- The model ----------------------------------------------------------------------- */

/** The model's RK4 map x_next = F(x, u, p) over `dt` in `substeps` steps (0: the model's
 *  default $M_SUBSTEPS; at most 1000), e.g. to simulate the vehicle. No handle needed. A result
 *  that is not finite is OC_ERROR_NON_FINITE, x_next left as it was. */
int32_t $P_rk4_step(const double *x, size_t x_len, const double *u, size_t u_len,
                   const double *p, size_t p_len, double dt, uint32_t substeps, double *x_next,
                   size_t x_next_len);
"#;

/// A C identifier in capitals from a model name.
fn upper(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// A C `double` literal (`INFINITY` for infinities).
fn double(v: f64) -> String {
    if v == f64::INFINITY {
        "INFINITY".into()
    } else if v == f64::NEG_INFINITY {
        "-INFINITY".into()
    } else {
        format!("{v:?}")
    }
}

/// A C string literal (the names are Rust identifiers; docs may hold anything).
fn string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut b = [0u8; 4];
                for byte in c.encode_utf8(&mut b).bytes() {
                    let _ = write!(out, "\\{byte:03o}");
                }
            }
        }
    }
    out.push('"');
    out
}

/// `static const <ty> name[n] = {…};` (C has no empty arrays: `{0}` of length 1 for none).
fn array(out: &mut String, ty: &str, name: &str, doc: &str, items: &[String]) {
    let values = if items.is_empty() {
        "0".to_string()
    } else {
        items.join(", ")
    };
    let n = items.len().max(1);
    let _ = writeln!(
        out,
        "/** {doc} */\nstatic const {ty} {name}[{n}] = {{{values}}};"
    );
}

/// An index enum `{mp}_{letter}_<NAME>` and the name array `{mp}_{array}_NAMES` of a list.
fn names(out: &mut String, mp: &str, what: &str, letter: &str, array_name: &str, list: &[&str]) {
    let _ = writeln!(out, "/** Indices of the {what}. */\nenum {{");
    for (i, n) in list.iter().enumerate() {
        let _ = writeln!(out, "    {mp}_{letter}_{} = {i},", upper(n));
    }
    let _ = writeln!(out, "}};");
    let quoted: Vec<String> = list.iter().map(|n| string(n)).collect();
    array(
        out,
        "char *const",
        &format!("{mp}_{array_name}_NAMES"),
        &format!("Names of the {what}, in vector order."),
        &quoted,
    );
    out.push('\n');
}

/// The header `oc_<name>.h` of model `M`'s C ABI as [`crate::c_api!`] emits it with `name`
/// (`oc_<name>_…` symbols, `OC_<NAME>_…` constants): the model's constants, enums, names and
/// functions; it includes `oc_common.h` ([`common_header`]) for the rest.
pub fn header<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    name: &str,
) -> String
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let prefix = format!("oc_{name}");
    let mp = upper(&prefix);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "/* {prefix}.h: the C interface of the oc solver of the model `{}`.\n \
         *\n \
         * Generated by oc (oc_capi::header) from the model; do not edit: generate it again\n \
         * after a change of the model (oc's own models: `OC_UPDATE_HEADERS=1 cargo test -p\n \
         * oc-capi --test header`). The shared types and codes are in oc_common.h, beside it.\n \
         * The functions are in the library of the crate that applies c_api! to the model:\n \
         * liboc_capi.a / liboc_capi.so for oc's own models (oc's docs/embedding.md). */\n\
         #ifndef {mp}_H\n#define {mp}_H\n\n\
         #include <math.h>\n#include <stddef.h>\n#include <stdint.h>\n\n\
         #include \"oc_common.h\"\n\n\
         #ifdef __cplusplus\nextern \"C\" {{\n#endif\n",
        M::NAME
    );
    let _ = writeln!(out, "/* ---- The model `{}` ---- */\n", M::NAME);
    for (n, v, doc) in [
        ("NX", NX, "states"),
        ("NU", NU, "controls"),
        ("NP", NP, "parameter slots"),
        ("NY", NY, "stage outputs of the least-squares cost"),
        ("NYN", NYN, "terminal outputs"),
        (
            "SUBSTEPS",
            M::SUBSTEPS,
            "default RK4 substeps per shooting interval",
        ),
    ] {
        let _ = writeln!(out, "/** Number of {doc}. */\n#define {mp}_{n} {v}");
    }
    out.push('\n');
    names(&mut out, &mp, "states", "X", "STATE", &M::STATE_NAMES);
    names(&mut out, &mp, "controls", "U", "CONTROL", &M::CONTROL_NAMES);
    names(
        &mut out,
        &mp,
        "parameter slots",
        "P",
        "PARAM",
        &M::PARAM_NAMES,
    );
    names(
        &mut out,
        &mp,
        "stage outputs",
        "Y",
        "OUTPUT",
        &M::OUTPUT_NAMES,
    );
    names(
        &mut out,
        &mp,
        "terminal outputs",
        "YN",
        "TERMINAL_OUTPUT",
        &M::TERMINAL_OUTPUT_NAMES,
    );
    // The model's own rows (`#[path_constraints]`, `#[terminal_constraints]`): the first
    // indices of their sets for `_set_constraint_bounds` and `_set_constraint_softness`.
    for (what, letter, array_name, rows) in [
        (
            "model's own path constraints (the first rows of OC_CONSTRAINTS_PATH)",
            "H",
            "PATH_CONSTRAINT",
            M::PATH_CONSTRAINTS,
        ),
        (
            "model's own terminal constraints (the first rows of OC_CONSTRAINTS_TERMINAL)",
            "HN",
            "TERMINAL_CONSTRAINT",
            M::TERMINAL_CONSTRAINTS,
        ),
    ] {
        let _ = writeln!(
            out,
            "/** Number of the {what}. */\n#define {mp}_N{letter} {}",
            rows.len()
        );
        if !rows.is_empty() {
            let list: Vec<&str> = rows.iter().map(|r| r.name).collect();
            names(&mut out, &mp, what, letter, array_name, &list);
        }
    }
    out.push('\n');
    let doubles = |v: &[f64]| v.iter().map(|&x| double(x)).collect::<Vec<_>>();
    array(
        &mut out,
        "double",
        &format!("{mp}_CONTROL_LOWER"),
        "Default lower bound of each control (the OCP's box; -INFINITY for none).",
        &doubles(&M::CONTROL_LOWER),
    );
    array(
        &mut out,
        "double",
        &format!("{mp}_CONTROL_UPPER"),
        "Default upper bound of each control.",
        &doubles(&M::CONTROL_UPPER),
    );
    array(
        &mut out,
        "double",
        &format!("{mp}_PARAM_DEFAULTS"),
        "Default value of each parameter slot.",
        &doubles(&M::PARAM_DEFAULTS),
    );
    let docs: Vec<String> = M::PARAM_DOCS.iter().map(|d| string(d)).collect();
    array(
        &mut out,
        "char *const",
        &format!("{mp}_PARAM_DOCS"),
        "What each parameter slot is (units, meaning).",
        &docs,
    );
    out.push('\n');
    out.push_str(&FUNCTIONS.replace("$M", &mp).replace("$P", &prefix));
    let _ = writeln!(
        out,
        "\n#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {mp}_H */"
    );
    out
}
