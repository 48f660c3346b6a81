//! The solver behind a C handle, and the generic body of every C function: pointers and
//! lengths checked here, values validated by the solver's own setters (which change nothing when
//! they reject), panics caught at the boundary. [`crate::c_api!`] emits one model's thin
//! `extern "C"` shims over these.
//!
//! Nothing here allocates after [`Handle::create`]: error messages are written into a fixed
//! buffer of the handle (or of the thread, for calls without a handle).

use std::cell::RefCell;
use std::ffi::c_char;
use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::{SMatrix, SVector};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::LeastSquares;
use oc_runtime::sqp::{Solver, SolverConfig, SqpError};

use crate::types::{
    status_code, OcConfig, OcIteration, OcSettings, OcStats, OC_ERROR_INVALID, OC_ERROR_LENGTH,
    OC_ERROR_NON_FINITE, OC_ERROR_NULL, OC_ERROR_PANIC, OC_OK,
};

/// Room for one error message, NUL terminated (longer messages are cut).
const MESSAGE: usize = 256;

/// A NUL-terminated message in fixed memory.
struct Message {
    buf: [u8; MESSAGE],
    len: usize,
}

impl Message {
    const fn new() -> Self {
        Message {
            buf: [0; MESSAGE],
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
        self.buf[0] = 0;
    }

    fn set(&mut self, args: std::fmt::Arguments<'_>) {
        self.clear();
        let _ = self.write_fmt(args);
        self.buf[self.len] = 0;
    }

    fn as_ptr(&self) -> *const c_char {
        self.buf.as_ptr().cast()
    }
}

impl std::fmt::Write for Message {
    /// Appends what fits (one byte stays for the NUL), cut at a character boundary.
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let room = MESSAGE - 1 - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

thread_local! {
    /// The message of the last failed call on this thread that had no usable handle (`create`
    /// and the model functions, or a null handle).
    static THREAD_MESSAGE: RefCell<Message> = const { RefCell::new(Message::new()) };
}

fn thread_error(code: i32, args: std::fmt::Arguments<'_>) -> i32 {
    THREAD_MESSAGE.with(|m| m.borrow_mut().set(args));
    code
}

/// The code of a solver error.
/// `OC_CONSTRAINTS_PATH` (0) or `OC_CONSTRAINTS_TERMINAL` (1).
fn constraint_set(set: i32) -> Option<oc_runtime::sqp::ConstraintSet> {
    match set {
        0 => Some(oc_runtime::sqp::ConstraintSet::Path),
        1 => Some(oc_runtime::sqp::ConstraintSet::Terminal),
        _ => None,
    }
}

/// A C stage argument: −1 for every stage, else the stage.
fn stage_of(stage: i64) -> Option<Option<usize>> {
    match stage {
        -1 => Some(None),
        k => usize::try_from(k).ok().map(Some),
    }
}

fn code_of(e: &SqpError) -> i32 {
    match e {
        SqpError::NonFinite { .. } => OC_ERROR_NON_FINITE,
        SqpError::Length { .. } => OC_ERROR_LENGTH,
        _ => OC_ERROR_INVALID,
    }
}

/// Why an array argument was rejected. Its values are the solver's setters' to validate (NaN,
/// infinities, bounds, weights): they reject without changing anything.
enum Bad {
    Null,
    Length { expected: usize, got: usize },
}

impl Bad {
    /// The code and message of the rejection of the array `what`, through `sink`.
    fn report(self, what: &str, sink: impl FnOnce(i32, std::fmt::Arguments<'_>) -> i32) -> i32 {
        match self {
            Bad::Null => sink(OC_ERROR_NULL, format_args!("{what}: null pointer")),
            Bad::Length { expected, got } => sink(
                OC_ERROR_LENGTH,
                format_args!("{what}: expected {expected} values, got {got}"),
            ),
        }
    }
}

/// The `len` values at `ptr`, which must be `expected` of them.
///
/// # Safety
/// `ptr` is null or points to `len` readable `f64`.
unsafe fn input<'a>(ptr: *const f64, len: usize, expected: usize) -> Result<&'a [f64], Bad> {
    if ptr.is_null() {
        return Err(Bad::Null);
    }
    if len != expected {
        return Err(Bad::Length { expected, got: len });
    }
    // SAFETY: non-null, and the caller guarantees `len` readable values.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// A solver of model `M` with its error message: what a C handle points to.
///
/// The safety contract of every function taking a handle `h`: `h` is null or a pointer from
/// [`Handle::create`] not yet freed, used by one thread at a time.
pub struct Handle<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
> where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    solver: Solver<M, NX, NU, NP, NY, NYN>,
    message: Message,
    /// Set when a call panicked: the solver's state is unknown, so every later call is refused.
    poisoned: bool,
}

impl<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Handle<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    // ----- the frame of every call ----------------------------------------------------------

    /// Runs `f` on the handle behind `h`: null → `OC_ERROR_NULL`, poisoned → `OC_ERROR_PANIC`,
    /// a panic → `OC_ERROR_PANIC` and the handle poisoned. The message is cleared first.
    ///
    /// # Safety
    /// `h` is null or a pointer from `create` not yet freed, used by one thread at a time.
    unsafe fn with(h: *mut Self, f: impl FnOnce(&mut Self) -> i32) -> i32 {
        // SAFETY: the caller's contract.
        let Some(handle) = (unsafe { h.as_mut() }) else {
            return thread_error(OC_ERROR_NULL, format_args!("the solver handle is null"));
        };
        if handle.poisoned {
            return OC_ERROR_PANIC;
        }
        handle.message.clear();
        match catch_unwind(AssertUnwindSafe(|| f(handle))) {
            Ok(code) => code,
            Err(_) => {
                // SAFETY: as above; the closure's borrow ended with the unwind.
                let handle = unsafe { &mut *h };
                handle.poisoned = true;
                handle.message.set(format_args!(
                    "the solver panicked (a bug in oc): this handle is unusable, free it"
                ));
                OC_ERROR_PANIC
            }
        }
    }

    /// Records an error in the handle's message and returns its code.
    fn fail(&mut self, code: i32, args: std::fmt::Arguments<'_>) -> i32 {
        self.message.set(args);
        code
    }

    fn bad(&mut self, what: &str, b: Bad) -> i32 {
        b.report(what, |code, args| self.fail(code, args))
    }

    fn error(&mut self, e: &SqpError) -> i32 {
        self.fail(code_of(e), format_args!("{e}"))
    }

    /// The set and stage of a constraint setter's C arguments, or the rejection's code.
    fn addressed(
        &mut self,
        set: i32,
        stage: i64,
    ) -> Result<(oc_runtime::sqp::ConstraintSet, Option<usize>), i32> {
        match (constraint_set(set), stage_of(stage)) {
            (Some(set), Some(stage)) => Ok((set, stage)),
            _ => Err(self.fail(
                OC_ERROR_INVALID,
                format_args!("unknown constraint set {set} or stage {stage}"),
            )),
        }
    }

    fn result(&mut self, r: Result<(), SqpError>) -> i32 {
        r.map_or_else(|e| self.error(&e), |()| OC_OK)
    }

    /// Runs a setter on the `expected` values at `ptr` (`len` of them).
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `ptr` null or `len` readable values.
    unsafe fn set(
        h: *mut Self,
        what: &'static str,
        ptr: *const f64,
        len: usize,
        expected: usize,
        f: impl FnOnce(&mut Solver<M, NX, NU, NP, NY, NYN>, &[f64]) -> Result<(), SqpError>,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| match input(ptr, len, expected) {
                Ok(v) => {
                    let r = f(&mut s.solver, v);
                    s.result(r)
                }
                Err(b) => s.bad(what, b),
            })
        }
    }

    /// Runs a bounds setter on `lower`, `upper` (`len` values each, ±inf allowed).
    ///
    /// # Safety
    /// As [`Handle::set_x0`], for both pointers.
    unsafe fn set_bounds<const L: usize>(
        h: *mut Self,
        lower: *const f64,
        upper: *const f64,
        len: usize,
        f: impl FnOnce(
            &mut Solver<M, NX, NU, NP, NY, NYN>,
            &SVector<f64, L>,
            &SVector<f64, L>,
        ) -> Result<(), SqpError>,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                let lb = match input(lower, len, L) {
                    Ok(v) => SVector::<f64, L>::from_column_slice(v),
                    Err(b) => return s.bad("lower", b),
                };
                let ub = match input(upper, len, L) {
                    Ok(v) => SVector::<f64, L>::from_column_slice(v),
                    Err(b) => return s.bad("upper", b),
                };
                let r = f(&mut s.solver, &lb, &ub);
                s.result(r)
            })
        }
    }

    /// Copies `src` into the `len` values at `out` (which must be `src.len()`).
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `out` null or `len` writable values.
    unsafe fn get(
        h: *mut Self,
        what: &'static str,
        out: *mut f64,
        len: usize,
        src: impl FnOnce(&Solver<M, NX, NU, NP, NY, NYN>, &mut [f64]),
        expected: impl FnOnce(&Solver<M, NX, NU, NP, NY, NYN>) -> usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                if out.is_null() {
                    return s.bad(what, Bad::Null);
                }
                let n = expected(&s.solver);
                if len != n {
                    return s.bad(
                        what,
                        Bad::Length {
                            expected: n,
                            got: len,
                        },
                    );
                }
                // SAFETY: non-null, `len` writable values (the caller's contract).
                let o = std::slice::from_raw_parts_mut(out, len);
                src(&s.solver, o);
                OC_OK
            })
        }
    }

    // ----- creation -------------------------------------------------------------------------

    /// `P_config_default`: the defaults of [`SolverConfig::new`] for horizon `horizon` and
    /// interval `dt` into `*out`.
    ///
    /// # Safety
    /// `out` is null or writable.
    pub unsafe fn config_default(out: *mut OcConfig, horizon: u32, dt: f64) -> i32 {
        if out.is_null() {
            return thread_error(OC_ERROR_NULL, format_args!("config: null pointer"));
        }
        let c = SolverConfig::new(horizon as usize, dt);
        // SAFETY: non-null and writable (the caller's contract).
        unsafe { out.write(OcConfig::from(&c)) };
        OC_OK
    }

    /// `P_create`: a solver from `*config` into `*out` (null on failure, with the message in
    /// `P_last_error(NULL)`).
    ///
    /// # Safety
    /// `config` null or readable; `out` null or writable.
    pub unsafe fn create(config: *const OcConfig, out: *mut *mut Self) -> i32 {
        if out.is_null() {
            return thread_error(OC_ERROR_NULL, format_args!("out: null pointer"));
        }
        // SAFETY: non-null and writable.
        unsafe { out.write(std::ptr::null_mut()) };
        // SAFETY: the caller's contract.
        let Some(config) = (unsafe { config.as_ref() }) else {
            return thread_error(OC_ERROR_NULL, format_args!("config: null pointer"));
        };
        let made = catch_unwind(|| -> Result<Box<Self>, (i32, SqpError)> {
            let c = config
                .to_config()
                .map_err(|m| (OC_ERROR_INVALID, SqpError::Config(m)))?;
            let solver = Solver::new(c).map_err(|e| (code_of(&e), e))?;
            Ok(Box::new(Handle {
                solver,
                message: Message::new(),
                poisoned: false,
            }))
        });
        match made {
            Ok(Ok(handle)) => {
                // SAFETY: non-null and writable.
                unsafe { out.write(Box::into_raw(handle)) };
                OC_OK
            }
            Ok(Err((code, e))) => thread_error(code, format_args!("{e}")),
            Err(_) => thread_error(
                OC_ERROR_PANIC,
                format_args!("creating the solver panicked (a bug in oc)"),
            ),
        }
    }

    /// `P_free`: frees a handle from `create` (null is ignored).
    ///
    /// # Safety
    /// `h` is null or from `create` and not yet freed; it is not used afterwards.
    pub unsafe fn free(h: *mut Self) {
        if !h.is_null() {
            // SAFETY: from `Box::into_raw` in `create` (the caller's contract).
            let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(h) })));
        }
    }

    /// `P_last_error`: the message of the last failed call on `h` ("" after a call that
    /// succeeded), or with `h` null the last failure on this thread without a handle. Valid
    /// until the next call with the same handle (or on the same thread).
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn last_error(h: *const Self) -> *const c_char {
        // SAFETY: the caller's contract.
        match unsafe { h.as_ref() } {
            Some(handle) => handle.message.as_ptr(),
            // The buffer lives as long as the thread; the pointer stays valid until the next
            // failing call on this thread rewrites it in place.
            None => THREAD_MESSAGE.with(|m| m.borrow().as_ptr()),
        }
    }

    // ----- settings -------------------------------------------------------------------------

    /// `P_get_settings`.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `out` null or writable.
    pub unsafe fn get_settings(h: *mut Self, out: *mut OcSettings) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                if out.is_null() {
                    return s.bad("settings", Bad::Null);
                }
                out.write(OcSettings::from_settings(
                    s.solver.settings(),
                    s.solver.rti_settings(),
                ));
                OC_OK
            })
        }
    }

    /// `P_set_settings`: validated as a whole; nothing changes when rejected.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `settings` null or readable.
    pub unsafe fn set_settings(h: *mut Self, settings: *const OcSettings) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                let Some(new) = settings.as_ref() else {
                    return s.bad("settings", Bad::Null);
                };
                match new.to_settings(s.solver.settings(), s.solver.rti_settings()) {
                    Ok((sqp, rti)) => {
                        // Both validated before either is set: a rejected call changes nothing.
                        let r = sqp
                            .validate()
                            .and_then(|()| rti.validate())
                            .and_then(|()| s.solver.set_settings(sqp))
                            .and_then(|()| s.solver.set_rti_settings(rti));
                        s.result(r)
                    }
                    Err(m) => s.fail(OC_ERROR_INVALID, format_args!("invalid setting: {m}")),
                }
            })
        }
    }

    // ----- problem data ---------------------------------------------------------------------

    /// `P_set_x0`.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `x0` null or `len` readable values.
    pub unsafe fn set_x0(h: *mut Self, x0: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe { Self::set(h, "x0", x0, len, NX, |s, v| s.set_x0_slice(v)) }
    }

    /// `P_set_reference` (`stage < N`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_reference(h: *mut Self, stage: usize, y: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "y_ref", y, len, NY, |s, v| {
                s.set_reference(stage, &SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_reference_all`.
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_reference_all(h: *mut Self, y: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "y_ref", y, len, NY, |s, v| {
                s.set_reference_all(&SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_terminal_reference`.
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_terminal_reference(h: *mut Self, y: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "y_ref_terminal", y, len, NYN, |s, v| {
                s.set_terminal_reference(&SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_weight` (`stage < N`; column-major `NY × NY`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_weight(h: *mut Self, stage: usize, w: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "weight", w, len, NY * NY, |s, v| {
                s.set_weight(stage, &SMatrix::from_column_slice(v))
            })
        }
    }

    /// `P_set_weight_all`.
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_weight_all(h: *mut Self, w: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "weight", w, len, NY * NY, |s, v| {
                s.set_weight_all(&SMatrix::from_column_slice(v))
            })
        }
    }

    /// `P_set_terminal_weight` (column-major `NYN × NYN`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_terminal_weight(h: *mut Self, w: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "terminal weight", w, len, NYN * NYN, |s, v| {
                s.set_terminal_weight(&SMatrix::from_column_slice(v))
            })
        }
    }

    /// `P_set_control_bounds` (`stage < N`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`], for `lower` and `upper`.
    pub unsafe fn set_control_bounds(
        h: *mut Self,
        stage: usize,
        lower: *const f64,
        upper: *const f64,
        len: usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set_bounds::<NU>(h, lower, upper, len, |s, l, u| {
                s.set_control_bounds(stage, l, u)
            })
        }
    }

    /// `P_set_control_bounds_all`.
    ///
    /// # Safety
    /// As [`Handle::set_control_bounds`].
    pub unsafe fn set_control_bounds_all(
        h: *mut Self,
        lower: *const f64,
        upper: *const f64,
        len: usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set_bounds::<NU>(h, lower, upper, len, |s, l, u| {
                s.set_control_bounds_all(l, u)
            })
        }
    }

    /// `P_set_state_bounds` (`1 ≤ stage ≤ N`).
    ///
    /// # Safety
    /// As [`Handle::set_control_bounds`].
    pub unsafe fn set_state_bounds(
        h: *mut Self,
        stage: usize,
        lower: *const f64,
        upper: *const f64,
        len: usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set_bounds::<NX>(h, lower, upper, len, |s, l, u| {
                s.set_state_bounds(stage, l, u)
            })
        }
    }

    /// `P_set_state_bounds_all`.
    ///
    /// # Safety
    /// As [`Handle::set_control_bounds`].
    pub unsafe fn set_state_bounds_all(
        h: *mut Self,
        lower: *const f64,
        upper: *const f64,
        len: usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set_bounds::<NX>(h, lower, upper, len, |s, l, u| s.set_state_bounds_all(l, u))
        }
    }

    /// `P_set_params` (`stage ≤ N`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_params(h: *mut Self, stage: usize, p: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "params", p, len, NP, |s, v| {
                s.set_params(stage, &SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_params_all`.
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_params_all(h: *mut Self, p: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "params", p, len, NP, |s, v| {
                s.set_params_all(&SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_constraints`: `count` rows of `set` (`OC_CONSTRAINTS_PATH` or
    /// `OC_CONSTRAINTS_TERMINAL`), row `i` being `lower[i] ≤ c[i·NX..]'x + d[i·NU..]'u ≤
    /// upper[i]` (`c`, `d` row-major, null for zero; the terminal set takes no `d`), named by
    /// `names[i]` (null for `row_<i>`). Hard; `P_set_constraint_softness` softens a row. A
    /// configuration call: it allocates.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `c` null or `count·NX` readable values, `d` null or `count·NU`,
    /// `lower` and `upper` `count` each; `names` null or `count` pointers to NUL-terminated
    /// strings.
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn set_constraints(
        h: *mut Self,
        set: i32,
        count: usize,
        c: *const f64,
        d: *const f64,
        lower: *const f64,
        upper: *const f64,
        names: *const *const c_char,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                let Some(set) = constraint_set(set) else {
                    return s.fail(
                        OC_ERROR_INVALID,
                        format_args!("unknown constraint set {set}"),
                    );
                };
                let (Some(nc), Some(nd)) = (count.checked_mul(NX), count.checked_mul(NU)) else {
                    return s.fail(
                        OC_ERROR_INVALID,
                        format_args!("{count} constraints: too many"),
                    );
                };
                let optional = |p: *const f64, n: usize| -> Result<Option<&[f64]>, Bad> {
                    if p.is_null() {
                        Ok(None)
                    } else {
                        input(p, n, n).map(Some)
                    }
                };
                let c = match optional(c, nc) {
                    Ok(v) => v,
                    Err(b) => return s.bad("c", b),
                };
                let d = match optional(d, nd) {
                    Ok(v) => v,
                    Err(b) => return s.bad("d", b),
                };
                let lb = match input(lower, count, count) {
                    Ok(v) => v,
                    Err(b) if count > 0 => return s.bad("lower", b),
                    Err(_) => &[],
                };
                let ub = match input(upper, count, count) {
                    Ok(v) => v,
                    Err(b) if count > 0 => return s.bad("upper", b),
                    Err(_) => &[],
                };
                let mut rows = Vec::with_capacity(count);
                for i in 0..count {
                    let name = if names.is_null() {
                        format!("row_{i}")
                    } else {
                        let p = *names.add(i);
                        if p.is_null() {
                            return s.fail(OC_ERROR_NULL, format_args!("names[{i}]: null pointer"));
                        }
                        std::ffi::CStr::from_ptr(p).to_string_lossy().into_owned()
                    };
                    let cv = c.map_or(SVector::zeros(), |c| {
                        SVector::from_column_slice(&c[i * NX..(i + 1) * NX])
                    });
                    let dv = d.map_or(SVector::zeros(), |d| {
                        SVector::from_column_slice(&d[i * NU..(i + 1) * NU])
                    });
                    let row = oc_runtime::qp::QpRow::new(cv, dv, lb[i], ub[i]);
                    rows.push(oc_runtime::sqp::LinearConstraint::new(name, row));
                }
                let r = s.solver.set_constraints(set, &rows);
                s.result(r)
            })
        }
    }

    /// `P_set_constraint_bounds` (`stage` −1: every stage of the set).
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn set_constraint_bounds(
        h: *mut Self,
        set: i32,
        stage: i64,
        index: usize,
        lower: f64,
        upper: f64,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                let (set, stage) = match s.addressed(set, stage) {
                    Ok(a) => a,
                    Err(code) => return code,
                };
                let r = s
                    .solver
                    .set_constraint_bounds(set, stage, index, lower, upper);
                s.result(r)
            })
        }
    }

    /// `P_set_constraint_softness`: which sides of a row are soft (`soft_lower`, `soft_upper`
    /// non-zero) with their L1 and L2 slack weights (`stage` −1: every stage of the set).
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn set_constraint_softness(
        h: *mut Self,
        set: i32,
        stage: i64,
        index: usize,
        soft_lower: i32,
        l1_lower: f64,
        l2_lower: f64,
        soft_upper: i32,
        l1_upper: f64,
        l2_upper: f64,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                let (set, stage) = match s.addressed(set, stage) {
                    Ok(a) => a,
                    Err(code) => return code,
                };
                let pen =
                    |on: i32, l1, l2| (on != 0).then(|| oc_runtime::qp::SlackPenalty::new(l1, l2));
                let r = s.solver.set_constraint_softness(
                    set,
                    stage,
                    index,
                    pen(soft_lower, l1_lower, l2_lower),
                    pen(soft_upper, l1_upper, l2_upper),
                );
                s.result(r)
            })
        }
    }

    /// `P_set_state_guess` (`stage ≤ N`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_state_guess(h: *mut Self, stage: usize, x: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "state guess", x, len, NX, |s, v| {
                s.set_state_guess(stage, &SVector::from_column_slice(v))
            })
        }
    }

    /// `P_set_control_guess` (`stage < N`).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn set_control_guess(h: *mut Self, stage: usize, u: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::set(h, "control guess", u, len, NU, |s, v| {
                s.set_control_guess(stage, &SVector::from_column_slice(v))
            })
        }
    }

    // ----- solving --------------------------------------------------------------------------

    /// `P_solve`: the full SQP; returns its `oc_status` code.
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn solve(h: *mut Self) -> i32 {
        // SAFETY: the caller's contract.
        unsafe { Self::with(h, |s| status_code(s.solver.solve().status)) }
    }

    /// `P_prepare`: the RTI preparation phase.
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn prepare(h: *mut Self) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                s.solver.prepare();
                OC_OK
            })
        }
    }

    /// `P_feedback`: the RTI feedback phase on the measured `x0`; returns its `oc_status` code
    /// (`OC_STATUS_RTI_STEP` when the step was taken).
    ///
    /// # Safety
    /// As [`Handle::set_x0`].
    pub unsafe fn feedback(h: *mut Self, x0: *const f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| match input(x0, len, NX) {
                Ok(v) => match s.solver.feedback(&SVector::from_column_slice(v)) {
                    Ok(stats) => status_code(stats.status),
                    Err(e) => s.error(&e),
                },
                Err(b) => s.bad("x0", b),
            })
        }
    }

    /// `P_shift`: the warm start for the next period.
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn shift(h: *mut Self) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                s.solver.shift();
                OC_OK
            })
        }
    }

    /// `P_cold_start`: forget the solution.
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn cold_start(h: *mut Self) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                s.solver.cold_start();
                OC_OK
            })
        }
    }

    // ----- results --------------------------------------------------------------------------

    /// `P_get_first_control`: `u_0` (`NU` values).
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `u` null or `len` writable values.
    pub unsafe fn get_first_control(h: *mut Self, u: *mut f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::get(
                h,
                "u",
                u,
                len,
                |s, o| o.copy_from_slice(s.first_control().as_slice()),
                |_| NU,
            )
        }
    }

    /// `P_get_controls`: `u_0 … u_{N−1}`, stage after stage (`N · NU` values).
    ///
    /// # Safety
    /// As [`Handle::get_first_control`].
    pub unsafe fn get_controls(h: *mut Self, u: *mut f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::get(
                h,
                "U",
                u,
                len,
                |s, o| {
                    for (chunk, uk) in o.chunks_exact_mut(NU).zip(s.controls()) {
                        chunk.copy_from_slice(uk.as_slice());
                    }
                },
                |s| s.horizon() * NU,
            )
        }
    }

    /// `P_get_states`: `x_0 … x_N`, stage after stage (`(N + 1) · NX` values).
    ///
    /// # Safety
    /// As [`Handle::get_first_control`].
    pub unsafe fn get_states(h: *mut Self, x: *mut f64, len: usize) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::get(
                h,
                "X",
                x,
                len,
                |s, o| {
                    for (chunk, xk) in o.chunks_exact_mut(NX).zip(s.states()) {
                        chunk.copy_from_slice(xk.as_slice());
                    }
                },
                |s| (s.horizon() + 1) * NX,
            )
        }
    }

    /// `P_get_stats`: the statistics of the last `solve` or `feedback`.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `out` null or writable.
    pub unsafe fn get_stats(h: *mut Self, out: *mut OcStats) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                if out.is_null() {
                    return s.bad("stats", Bad::Null);
                }
                out.write(OcStats::from(s.solver.stats()));
                OC_OK
            })
        }
    }

    /// `P_get_iteration_log`: the last full SQP's records (with `log_iterations` set), the
    /// first `capacity` of them into `out`; their number into `count`.
    ///
    /// # Safety
    /// `h` as in [`Handle`]; `out` null (with `capacity` 0) or `capacity` writable records;
    /// `count` writable.
    pub unsafe fn get_iteration_log(
        h: *mut Self,
        out: *mut OcIteration,
        capacity: usize,
        count: *mut usize,
    ) -> i32 {
        // SAFETY: the caller's contract.
        unsafe {
            Self::with(h, |s| {
                if count.is_null() {
                    return s.bad("count", Bad::Null);
                }
                if out.is_null() && capacity > 0 {
                    return s.bad("out", Bad::Null);
                }
                let log = s.solver.iteration_log();
                for (i, r) in log.iter().take(capacity).enumerate() {
                    out.add(i).write(OcIteration::from(r));
                }
                count.write(log.len());
                OC_OK
            })
        }
    }

    /// `P_horizon`: N of the solver (0 for a null handle).
    ///
    /// # Safety
    /// `h` as in [`Handle`].
    pub unsafe fn horizon(h: *const Self) -> u32 {
        // SAFETY: the caller's contract.
        unsafe { h.as_ref() }.map_or(0, |s| u32::try_from(s.solver.horizon()).unwrap_or(u32::MAX))
    }

    // ----- the model ------------------------------------------------------------------------

    /// `P_rk4_step`: the model's RK4 map `x_next = F(x, u, p)` over `dt` in `substeps` steps
    /// (0: the model's default; at most 1000), for simulating the vehicle; no handle needed. A
    /// result that is not finite is `OC_ERROR_NON_FINITE`, `x_next` left as it was.
    ///
    /// # Safety
    /// Each pointer null or pointing to its `*_len` values (`x_next` writable).
    #[allow(clippy::too_many_arguments)]
    pub unsafe fn rk4_step(
        x: *const f64,
        x_len: usize,
        u: *const f64,
        u_len: usize,
        p: *const f64,
        p_len: usize,
        dt: f64,
        substeps: u32,
        x_next: *mut f64,
        x_next_len: usize,
    ) -> i32 {
        let fail = |what: &str, b: Bad| b.report(what, thread_error);
        // SAFETY: the caller's contract, for each input.
        let (xs, us, ps) = unsafe {
            match (
                input(x, x_len, NX),
                input(u, u_len, NU),
                input(p, p_len, NP),
            ) {
                (Ok(a), Ok(b), Ok(c)) => (a, b, c),
                (Err(e), _, _) => return fail("x", e),
                (_, Err(e), _) => return fail("u", e),
                (_, _, Err(e)) => return fail("p", e),
            }
        };
        // No solver to validate them here.
        for (what, v) in [("x", xs), ("u", us), ("p", ps)] {
            if !v.iter().all(|x| x.is_finite()) {
                return thread_error(OC_ERROR_NON_FINITE, format_args!("{what} is not finite"));
            }
        }
        if !(dt.is_finite() && dt > 0.0) {
            return thread_error(
                OC_ERROR_INVALID,
                format_args!("dt must be finite and positive"),
            );
        }
        if x_next.is_null() {
            return fail("x_next", Bad::Null);
        }
        if x_next_len != NX {
            return fail(
                "x_next",
                Bad::Length {
                    expected: NX,
                    got: x_next_len,
                },
            );
        }
        if substeps > 1000 {
            return thread_error(
                OC_ERROR_INVALID,
                format_args!("substeps must be at most 1000 (0: the model's own)"),
            );
        }
        let steps = if substeps == 0 {
            M::SUBSTEPS
        } else {
            substeps as usize
        };
        let r = catch_unwind(|| {
            rk4_step::<M, NX, NU, NP>(
                &SVector::from_column_slice(xs),
                &SVector::from_column_slice(us),
                &SVector::from_column_slice(ps),
                dt,
                steps,
            )
        });
        match r {
            // The model does not evaluate to a number here (a singular mass from the slots, a
            // step too long): an error, and `x_next` untouched.
            Ok(next) if !next.iter().all(|v| v.is_finite()) => thread_error(
                OC_ERROR_NON_FINITE,
                format_args!("the RK4 step is not finite (the model at x, u, p over dt)"),
            ),
            Ok(next) => {
                // SAFETY: non-null, `NX` writable values (the caller's contract).
                let out = unsafe { std::slice::from_raw_parts_mut(x_next, NX) };
                out.copy_from_slice(next.as_slice());
                OC_OK
            }
            Err(_) => thread_error(
                OC_ERROR_PANIC,
                format_args!("rk4_step panicked (a bug in oc)"),
            ),
        }
    }
}
