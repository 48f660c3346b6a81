#!/usr/bin/env python3
"""Solve a set of BlueROV2 open-loop optimal-control problems with IPOPT and/or fatrop (CasADi).

This is the generic-solver side of oc's robustness benchmark: the Rust program writes a problem set
(``oc bench robustness --write-problems FILE``), this script solves the same problems with IPOPT
(and optionally fatrop) through CasADi and reports, per problem, the status, iterations, cost, time,
first control and the dynamics defect, so that oc's SQP can be compared with them problem by
problem (matched on ``id``).

Formulation (identical to ``oc solve``, see docs/problem-format.md and docs/conventions.md):

* Model: ``models/bluerov2.rs``, re-implemented literally in CasADi SX: 12 states
  ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``, 4 controls ``[fx, fy, fz, mz]``, 16 parameter
  slots ``x_udot, x_u, x_uu, x_ext, y_vdot, ..., n_ext`` (defaults: Wu 2018).
* Discretisation: one RK4 step per interval of ``dt`` (zero-order hold on u and the parameters),
  multiple shooting. Decision variables ordered stage-wise ``X_0, U_0, X_1, U_1, ..., X_N`` (the
  order fatrop's structure detection needs).
* Constraints, ordered per stage: ``X_{k+1} - RK4(X_k, U_k, p, dt) = 0`` for k = 0..N-1, with the
  initial condition ``X_0 - x0 = 0`` placed right after the first gap-closing block (a stage-0 path
  constraint for fatrop). Control bounds are variable bounds (``lbx``/``ubx``).
* Cost: ``sum_{k<N} dt * 1/2 (y_k - y_ref,k)' diag(W) (y_k - y_ref,k)``, ``y_k = [X_k; U_k]``, plus
  ``1/2 (X_N - x_ref_N)' diag(W_N) (X_N - x_ref_N)``.
* Initial guess (cold start, as oc's): ``X_k = x0``, ``U_k`` = 0 clipped to the bounds, unless the
  problem has an ``initial_guess`` with ``X`` and ``U`` arrays.

The NLP is built once per (N, dt) and solver; x0, the parameter slots, the references and the
weights are CasADi parameters and the bounds are solver inputs, so a set of thousands of problems
does not rebuild anything.

Solvers: IPOPT with the exact Hessian (CasADi's default), ``tol`` and ``max_iter`` from the
command line and ``bound_relax_factor = 0`` (IPOPT's default 1e-8 lets the controls pass their
bounds slightly, which shifts the cost by ~5e-9 relative on the reference problem; oc holds the
bounds exactly). fatrop through CasADi's ``nlpsol('fatrop')`` with ``structure_detection = 'auto'``
(all constraints tagged as equalities), ``tolerance`` and ``max_iter`` from the command line.
``success`` is strict: IPOPT ``Solve_Succeeded``, fatrop return flag ``Success``; IPOPT's
``Solved_To_Acceptable_Level`` and fatrop's ``StopAtAcceptablePoint`` count as failures (CasADi's
own ``success`` would count them), their status string is kept. The derivatives are evaluated by
CasADi's SX virtual machine; ``--jit`` compiles them with the system C compiler instead (minutes of
build time per solver and (N, dt), about half the solve time at N = 20).

Reference check: ``tests/data/bluerov2_open_loop_N20.json`` holds an independent solution with
``optimal_cost`` 256.8620562499142; at the default ``--tol 1e-8`` IPOPT reproduces it to ~4e-10
relative, fatrop to ~5e-9 (below it: its bounds stay relaxed by 1e-8).

Input: a single problem file of the ``oc solve`` format (an object with a ``problem`` member, or the
problem object alone), or a problem set
``{"generator": ..., "seed": ..., "model": "bluerov2", "problems": [{"id": 0, ...}, ...]}``.

Usage::

    pip install casadi            # optional benchmark dependency (tested with 3.8.2)
    python3 benches/robustness_casadi.py tests/data/bluerov2_open_loop_N20.json
    python3 benches/robustness_casadi.py PROBLEMS.json --solver both --json casadi.json

Prints a table per solver (converged fraction; iterations and solve time over all problems,
converged or not: median / p99 / max; the time measured with ``time.perf_counter`` around the
solver call alone) and the status counts; with both solvers, how many of the problems both solved
reach the same cost (the problems are nonconvex: two solvers can converge to different local
minima). ``--json OUT`` writes ``{"solver_settings", "summary", "results"}``; each result has
``id, solver, status, success, iterations, cost, solve_time_ms, t_wall_total_ms`` (CasADi's
stats), ``u0`` and ``max_defect`` (the largest ``|X_{k+1} - RK4(X_k, U_k)|`` or ``|X_0 - x0|`` of
the returned solution). A progress line goes to stderr every 50 problems.
"""

import argparse
import json
import math
import sys
import time

import casadi as ca
import numpy as np

NX = 12
NU = 4
NP = 16
NY = NX + NU

# Parameter slots of models/bluerov2.rs, in slot order, with their defaults (Wu 2018).
PARAM_DEFAULTS = [
    ("x_udot", -5.5), ("x_u", -4.03), ("x_uu", -18.18), ("x_ext", 0.0),
    ("y_vdot", -12.7), ("y_v", -6.22), ("y_vv", -21.66), ("y_ext", 0.0),
    ("z_wdot", -14.57), ("z_w", -5.18), ("z_ww", -36.99), ("z_ext", 0.0),
    ("n_rdot", -0.12), ("n_r", -0.07), ("n_rr", -1.55), ("n_ext", 0.0),
]
PARAM_NAMES = [name for name, _ in PARAM_DEFAULTS]

# Default control bounds (the model's #[bounds]).
U_LOWER = [-40.0, -40.0, -40.0, -10.0]
U_UPPER = [40.0, 40.0, 40.0, 10.0]

# Constants of models/bluerov2.rs.
M = 11.5
W = 112.8
B = 114.8
IX = 0.16
IY = 0.16
IZ = 0.16
ZG = 0.02
K_PDOT = -0.12
M_QDOT = -0.12
K_P = -0.07
M_Q = -0.07
K_PP = -1.55
M_QQ = -1.55


# --------------------------------------------------------------------------------------------
# Problems
# --------------------------------------------------------------------------------------------

def _vector(value, n, name):
    v = [float(a) for a in value]
    if len(v) != n:
        raise ValueError(f"{name}: expected {n} numbers, got {len(v)}")
    return v


def parse_problem(raw, default_id=0):
    """One problem object (docs/problem-format.md) -> a dict of numpy arrays."""
    n = int(raw["N"])
    dt = float(raw["dt_s"])
    if n < 1 or not dt > 0.0:
        raise ValueError(f"bad horizon N = {n}, dt = {dt}")
    bounds = raw.get("control_bounds") or {}
    lower = np.array(_vector(bounds.get("lower", U_LOWER), NU, "control_bounds.lower"))
    upper = np.array(_vector(bounds.get("upper", U_UPPER), NU, "control_bounds.upper"))
    params = dict(PARAM_DEFAULTS)
    for name, value in (raw.get("params") or {}).items():
        if name not in params:
            raise ValueError(f"unknown parameter slot {name!r} (slots: {', '.join(PARAM_NAMES)})")
        params[name] = float(value)
    y_ref = raw["y_ref"]
    if len(y_ref) > 0 and isinstance(y_ref[0], list):
        if len(y_ref) != n:
            raise ValueError(f"y_ref: expected {n} stage vectors, got {len(y_ref)}")
        y_ref = np.array([_vector(y, NY, "y_ref[k]") for y in y_ref])
    else:
        y_ref = np.tile(_vector(y_ref, NY, "y_ref"), (n, 1))
    problem = {
        "id": int(raw.get("id", default_id)),
        "N": n,
        "dt": dt,
        "x0": np.array(_vector(raw["x0"], NX, "x0")),
        "lower": lower,
        "upper": upper,
        "p": np.array([params[name] for name in PARAM_NAMES]),
        "y_ref": y_ref,
        "x_ref_N": np.array(_vector(raw["x_ref_terminal"], NX, "x_ref_terminal")),
        "W": np.array(_vector(raw["W_diag"], NY, "W_diag")),
        "W_N": np.array(_vector(raw["W_N_diag"], NX, "W_N_diag")),
        "guess": None,
        "rows": _input_rows(raw.get("constraints")),
    }
    guess = raw.get("initial_guess")
    if isinstance(guess, dict) and "X" in guess and "U" in guess:
        xs = np.array([_vector(x, NX, "initial_guess.X[k]") for x in guess["X"]])
        us = np.array([_vector(u, NU, "initial_guess.U[k]") for u in guess["U"]])
        if xs.shape[0] != n + 1 or us.shape[0] != n:
            raise ValueError("initial_guess: expected N+1 states and N controls")
        problem["guess"] = (xs, us)
    return problem


def _input_rows(constraints):
    """The path constraints of a problem as (D, lower, upper): hard rows on the inputs only
    (what ``oc bench robustness --constraints`` writes); anything else is refused."""
    constraints = constraints or {}
    if constraints.get("terminal"):
        raise ValueError("terminal constraints are not supported here")
    rows = constraints.get("path", [])
    for r in rows:
        if any(r.get("x", [])) or "soft" in r or "soft_lower" in r or "soft_upper" in r:
            raise ValueError(f"constraint {r.get('name')!r}: only hard rows on the inputs")
    d = np.array([_vector(r.get("u", [0.0] * NU), NU, "constraints.path[i].u") for r in rows])
    lower = np.array([-np.inf if r.get("lower") is None else r["lower"] for r in rows])
    upper = np.array([np.inf if r.get("upper") is None else r["upper"] for r in rows])
    return d.reshape(len(rows), NU), lower, upper


def load_problems(path):
    """A problem-set file or a single problem file -> (metadata, list of problems)."""
    with open(path) as f:
        data = json.load(f)
    if "problems" in data:
        model = data.get("model", "bluerov2")
        if model != "bluerov2":
            raise ValueError(f"{path}: model {model!r}, this script implements bluerov2 only")
        meta = {k: data[k] for k in ("generator", "seed", "model") if k in data}
        problems = [parse_problem(raw, i) for i, raw in enumerate(data["problems"])]
    else:
        meta = {"model": "bluerov2"}
        problems = [parse_problem(data.get("problem", data), 0)]
    return meta, problems


# --------------------------------------------------------------------------------------------
# Model
# --------------------------------------------------------------------------------------------

def dynamics(x, u, p):
    """models/bluerov2.rs `dynamics`, literally (Fossen's sign conventions are in the formula)."""
    phi, theta, psi = x[3], x[4], x[5]
    uu, vv, ww = x[6], x[7], x[8]
    pp, qq, rr = x[9], x[10], x[11]
    fx, fy, fz, mz = u[0], u[1], u[2], u[3]
    (x_udot, x_u, x_uu, x_ext, y_vdot, y_v, y_vv, y_ext,
     z_wdot, z_w, z_ww, z_ext, n_rdot, n_r, n_rr, n_ext) = [p[i] for i in range(NP)]
    sphi, cphi = ca.sin(phi), ca.cos(phi)
    sth, cth = ca.sin(theta), ca.cos(theta)
    spsi, cpsi = ca.sin(psi), ca.cos(psi)
    tth = sth / cth
    m = M
    wb = W - B

    # Linear velocity in NED: R_zyx(phi, theta, psi) nu_1.
    x_dot = (cpsi * cth * uu + (cpsi * sth * sphi - spsi * cphi) * vv
             + (cpsi * sth * cphi + spsi * sphi) * ww)
    y_dot = (spsi * cth * uu + (spsi * sth * sphi + cpsi * cphi) * vv
             + (spsi * sth * cphi - cpsi * sphi) * ww)
    z_dot = -sth * uu + cth * sphi * vv + cth * cphi * ww
    # Euler-angle rates: T(phi, theta) nu_2.
    phi_dot = pp + sphi * tth * qq + cphi * tth * rr
    theta_dot = cphi * qq - sphi * rr
    psi_dot = (sphi * qq + cphi * rr) / cth

    # Force balances (eqs. 2-7 with the applied wrench on the right-hand side).
    u_dot = ((fx + rr * vv * m - qq * ww * m + (x_u + x_uu * ca.fabs(uu)) * uu
              - sth * wb + x_ext) / (-x_udot + m))
    v_dot = ((fy - rr * uu * m + pp * ww * m + (y_v + y_vv * ca.fabs(vv)) * vv
              + cth * sphi * wb + y_ext) / (-y_vdot + m))
    w_dot = ((fz + qq * uu * m - pp * vv * m + (z_w + z_ww * ca.fabs(ww)) * ww
              + cth * cphi * wb + z_ext) / (-z_wdot + m))
    p_dot = ((-(qq * rr) * (IZ - IY) + (ca.fabs(pp) * K_PP + K_P) * pp
              - cth * sphi * (ZG * W)) / (IX - K_PDOT))
    q_dot = ((-(pp * rr) * (IX - IZ) + (ca.fabs(qq) * M_QQ + M_Q) * qq
              - sth * (ZG * W)) / (IY - M_QDOT))
    r_dot = ((mz - (pp * qq) * (IY - IX) + (n_r + n_rr * ca.fabs(rr)) * rr + n_ext)
             / (-n_rdot + IZ))
    return ca.vertcat(x_dot, y_dot, z_dot, phi_dot, theta_dot, psi_dot,
                      u_dot, v_dot, w_dot, p_dot, q_dot, r_dot)


def build_model(dt, substeps=1):
    """The RK4 map F(x, u, p) of one interval dt (`substeps` RK4 steps of dt / substeps,
    zero-order hold, as oc's `SolverConfig::substeps`), a CasADi Function."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    p = ca.SX.sym("p", NP)
    h = dt / substeps
    x_next = x
    for _ in range(substeps):
        k1 = dynamics(x_next, u, p)
        k2 = dynamics(x_next + 0.5 * h * k1, u, p)
        k3 = dynamics(x_next + 0.5 * h * k2, u, p)
        k4 = dynamics(x_next + h * k3, u, p)
        x_next = x_next + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("rk4", [x, u, p], [x_next], ["x", "u", "p"], ["x_next"])


# --------------------------------------------------------------------------------------------
# Solver
# --------------------------------------------------------------------------------------------

class OcpSolver:
    """The multiple-shooting NLP of one (N, dt), built once, and its nlpsol for one back end.

    Variables ``w = [X_0, U_0, X_1, U_1, ..., X_{N-1}, U_{N-1}, X_N]``; parameters
    ``[x0 (12), p (16), y_ref (N x 16, stage-major), x_ref_N (12), W (16), W_N (12)]``.
    """

    def __init__(self, solver, n, dt, tol, max_iter, jit=False, extra=None, substeps=1, nrows=0):
        self.solver_name = solver
        self.n = n
        self.dt = dt
        self.nrows = nrows
        self.rk4 = build_model(dt, substeps)
        f_map = self.rk4.map(n)  # all intervals at once, for the defect check

        xs = [ca.SX.sym(f"X_{k}", NX) for k in range(n + 1)]
        us = [ca.SX.sym(f"U_{k}", NU) for k in range(n)]
        x0 = ca.SX.sym("x0", NX)
        p = ca.SX.sym("p", NP)
        y_ref = ca.SX.sym("y_ref", NY, n)  # column k = stage k
        x_ref_n = ca.SX.sym("x_ref_N", NX)
        w_stage = ca.SX.sym("W", NY)
        w_term = ca.SX.sym("W_N", NX)
        # General constraints on the inputs (docs/constraints.md): rows D u_k at every stage.
        d_rows = ca.SX.sym("D", nrows, NU)

        w = []
        for k in range(n):
            w += [xs[k], us[k]]
        w.append(xs[n])

        cost = 0
        g = []
        equality = []
        for k in range(n):
            e = ca.vertcat(xs[k], us[k]) - y_ref[:, k]
            cost += dt * 0.5 * ca.dot(w_stage * e, e)
            # Gap-closing constraint in the form fatrop requires: x_{k+1} - F(x_k, u_k).
            g.append(xs[k + 1] - self.rk4(xs[k], us[k], p))
            equality += [True] * NX
            if k == 0:
                g.append(xs[0] - x0)  # initial condition: a path constraint of stage 0
                equality += [True] * NX
            if nrows:
                g.append(d_rows @ us[k])
                equality += [False] * nrows
        e = xs[n] - x_ref_n
        cost += 0.5 * ca.dot(w_term * e, e)

        params = ca.vertcat(x0, p, ca.vec(y_ref), x_ref_n, w_stage, w_term, ca.vec(d_rows))
        nlp = {"x": ca.vertcat(*w), "p": params, "f": cost, "g": ca.vertcat(*g)}
        self.nw = nlp["x"].numel()
        self.ng = nlp["g"].numel()

        # record_time: CasADi's t_wall_total in the stats (print_time only controls printing).
        common = {"print_time": False, "record_time": True}
        if jit:
            common.update({"jit": True, "compiler": "shell",
                           "jit_options": {"flags": ["-O1"], "verbose": False}})
        if solver == "ipopt":
            # bound_relax_factor 0: IPOPT's default (1e-8) lets the iterate pass the control
            # bounds by 1e-8 * max(1, |bound|), which lowers the cost by ~5e-9 relative on the
            # reference problem (many controls at their bounds); oc holds the bounds exactly.
            self.options = dict(common, ipopt={
                "tol": tol, "max_iter": max_iter, "print_level": 0, "sb": "yes",
                "bound_relax_factor": 0.0})
        elif solver == "fatrop":
            # Structure detection reads the OCP blocks from the Jacobian's sparsity; every
            # constraint is an equality (fatrop exposes no bound_relax_factor; its default 1e-8
            # stays).
            self.options = dict(common, structure_detection="auto",
                                fatrop={"tolerance": tol, "max_iter": max_iter, "print_level": 0})
        else:
            raise ValueError(f"unknown solver {solver!r}")
        # --option SOLVER.KEY=VALUE: the back end's own options, over the ones above.
        if extra:
            self.options[solver] = dict(self.options.get(solver, {}), **extra)
        nlpsol_options = dict(self.options)
        if solver == "fatrop":
            nlpsol_options["equality"] = equality
        self.solver = ca.nlpsol("solver", solver, nlp, nlpsol_options)

        # Indices of the stage-wise layout, for unpacking and bounds.
        stride = NX + NU
        self.ix = np.array([[k * stride + i for i in range(NX)] for k in range(n + 1)])
        self.iu = np.array([[k * stride + NX + i for i in range(NU)] for k in range(n)])

        # Numeric defect of a trajectory: max |X_{k+1} - F(X_k, U_k)| and |X_0 - x0|.
        xm = ca.MX.sym("X", NX, n + 1)
        um = ca.MX.sym("U", NU, n)
        pm = ca.MX.sym("p", NP)
        x0m = ca.MX.sym("x0", NX)
        gaps = ca.vertcat(ca.vec(xm[:, 1:] - f_map(xm[:, :n], um, ca.repmat(pm, 1, n))),
                          xm[:, 0] - x0m)
        self.defect = ca.Function("defect", [xm, um, pm, x0m], [ca.norm_inf(gaps)])

    def solve(self, prob):
        """Solve one problem; returns the per-problem record."""
        d_rows, row_lb, row_ub = prob["rows"]
        params = np.concatenate([prob["x0"], prob["p"], prob["y_ref"].reshape(-1),
                                 prob["x_ref_N"], prob["W"], prob["W_N"],
                                 d_rows.reshape(-1, order="F")])
        # g per stage: the gap (NX), at stage 0 the initial condition (NX), then the rows.
        lbg, ubg = [], []
        for k in range(self.n):
            lbg += [0.0] * (NX * (2 if k == 0 else 1)) + list(row_lb)
            ubg += [0.0] * (NX * (2 if k == 0 else 1)) + list(row_ub)
        lbx = np.full(self.nw, -np.inf)
        ubx = np.full(self.nw, np.inf)
        lbx[self.iu] = prob["lower"]
        ubx[self.iu] = prob["upper"]
        w0 = np.zeros(self.nw)
        if prob["guess"] is None:
            w0[self.ix] = prob["x0"]
            w0[self.iu] = np.clip(0.0, prob["lower"], prob["upper"])
        else:
            w0[self.ix] = prob["guess"][0]
            w0[self.iu] = prob["guess"][1]

        t0 = time.perf_counter()
        sol = self.solver(x0=w0, p=params, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        solve_ms = 1e3 * (time.perf_counter() - t0)
        stats = self.solver.stats()

        w = np.array(sol["x"]).reshape(-1)
        xs = w[self.ix]
        us = w[self.iu]
        defect = float(self.defect(xs.T, us.T, prob["p"], prob["x0"]))
        status, success = solver_status(self.solver_name, stats)
        t_wall = stats.get("t_wall_total")
        return {
            "id": prob["id"],
            "solver": self.solver_name,
            "status": status,
            "success": success,
            "iterations": int(stats.get("iter_count", -1)),
            "cost": float(sol["f"]),
            "solve_time_ms": solve_ms,
            "t_wall_total_ms": None if t_wall is None else 1e3 * float(t_wall),
            "u0": us[0].tolist(),
            "max_defect": defect,
        }


# fatrop's IpSolverReturnFlag (fatrop/ip_algorithm/ip_algorithm.hpp); CasADi reports it as an int.
FATROP_FLAGS = ["Success", "MaxIterExceeded", "StopAtAcceptablePoint", "LocalInfeasibility",
                "LineSearchFailed", "ErrorInStepComputation", "Unknown"]


def solver_status(solver, stats):
    """(status string, success) from the nlpsol stats; success means converged to `tol`.

    CasADi's own `success` also counts IPOPT's Solved_To_Acceptable_Level (and fatrop's
    StopAtAcceptablePoint); here those count as failures, with their status kept.
    """
    if solver == "ipopt":
        status = str(stats.get("return_status", "unknown"))
        return status, status == "Solve_Succeeded"
    flag = stats.get("fatrop", {}).get("return_flag", stats.get("return_status"))
    if isinstance(flag, int) and 0 <= flag < len(FATROP_FLAGS):
        return FATROP_FLAGS[flag], flag == 0
    return str(flag), False


def build_solver(cache, solver, n, dt, tol, max_iter, jit=False, extra=None, substeps=1,
                 nrows=0):
    """The OcpSolver of (solver, N, dt, substeps, rows), built on first use."""
    key = (solver, n, dt, substeps, nrows)
    if key not in cache:
        t0 = time.perf_counter()
        cache[key] = OcpSolver(solver, n, dt, tol, max_iter, jit, extra, substeps, nrows)
        print(f"[{solver}] built the NLP for N = {n}, dt = {dt} in "
              f"{time.perf_counter() - t0:.2f} s", file=sys.stderr)
    return cache[key]


def solve_one(cache, solver, prob, tol, max_iter, jit=False, extra=None, substeps=1):
    """Solve one problem with one back end; an exception becomes a failed record."""
    ocp = build_solver(cache, solver, prob["N"], prob["dt"], tol, max_iter, jit, extra,
                       substeps, len(prob["rows"][1]))
    try:
        return ocp.solve(prob)
    except RuntimeError as err:  # e.g. a back end that raises instead of returning a status
        return {"id": prob["id"], "solver": solver, "status": f"exception: {err}",
                "success": False, "iterations": -1, "cost": None, "solve_time_ms": None,
                "t_wall_total_ms": None, "u0": None, "max_defect": None}


# --------------------------------------------------------------------------------------------
# Summary and main
# --------------------------------------------------------------------------------------------

def _stats(values):
    v = np.array([a for a in values if a is not None and math.isfinite(a)], dtype=float)
    if v.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max())}


def summarise(results):
    """Per solver: problems, converged fraction, iterations and times (median / p99 / max)."""
    summary = {}
    for solver in dict.fromkeys(r["solver"] for r in results):
        rs = [r for r in results if r["solver"] == solver]
        statuses = {}
        for r in rs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        summary[solver] = {
            "problems": len(rs),
            "converged": sum(r["success"] for r in rs),
            "converged_fraction": sum(r["success"] for r in rs) / len(rs),
            "statuses": statuses,
            "iterations": _stats([r["iterations"] for r in rs if r["iterations"] >= 0]),
            "solve_time_ms": _stats([r["solve_time_ms"] for r in rs]),
            "t_wall_total_ms": _stats([r["t_wall_total_ms"] for r in rs]),
            "max_defect": _stats([r["max_defect"] for r in rs if r["success"]]),
        }
    if "ipopt" in summary and "fatrop" in summary:
        summary["ipopt_vs_fatrop"] = compare_costs(results)
    return summary


def compare_costs(results, rel_tol=1e-6):
    """Problems both solvers solved: how many reach the same cost (to rel_tol), how many differ."""
    ipopt = {r["id"]: r for r in results if r["solver"] == "ipopt" and r["success"]}
    fatrop = {r["id"]: r for r in results if r["solver"] == "fatrop" and r["success"]}
    both = sorted(set(ipopt) & set(fatrop))
    diffs = [abs(ipopt[i]["cost"] - fatrop[i]["cost"]) / max(1.0, abs(ipopt[i]["cost"]))
             for i in both]
    return {
        "both_converged": len(both),
        "same_cost": sum(d <= rel_tol for d in diffs),
        "rel_tol": rel_tol,
        "ipopt_lower": [i for i, d in zip(both, diffs)
                        if d > rel_tol and ipopt[i]["cost"] < fatrop[i]["cost"]],
        "fatrop_lower": [i for i, d in zip(both, diffs)
                         if d > rel_tol and fatrop[i]["cost"] < ipopt[i]["cost"]],
        "max_rel_diff": max(diffs, default=None),
    }


def print_table(summary):
    def fmt(x, spec):
        return "-" if x is None else format(x, spec)

    header = (f"{'solver':<8} {'problems':>8} {'converged':>10} "
              f"{'iter med':>8} {'p99':>6} {'max':>5} "
              f"{'ms med':>8} {'p99':>8} {'max':>8}")
    print(header)
    print("-" * len(header))
    solvers = {k: v for k, v in summary.items() if k != "ipopt_vs_fatrop"}
    for solver, s in solvers.items():
        it, tm = s["iterations"], s["solve_time_ms"]
        print(f"{solver:<8} {s['problems']:>8} {s['converged_fraction']:>10.4f} "
              f"{fmt(it['median'], '.1f'):>8} {fmt(it['p99'], '.1f'):>6} "
              f"{fmt(it['max'], '.0f'):>5} "
              f"{fmt(tm['median'], '.2f'):>8} {fmt(tm['p99'], '.2f'):>8} "
              f"{fmt(tm['max'], '.2f'):>8}")
    for solver, s in solvers.items():
        statuses = ", ".join(f"{k}: {v}" for k, v in sorted(s["statuses"].items()))
        print(f"{solver} statuses: {statuses}")
    c = summary.get("ipopt_vs_fatrop")
    if c:
        print(f"both converged: {c['both_converged']}, same cost (rel {c['rel_tol']:g}): "
              f"{c['same_cost']}, IPOPT lower: {c['ipopt_lower']}, fatrop lower: "
              f"{c['fatrop_lower']}, max rel. difference {fmt(c['max_rel_diff'], '.2e')}")


def _finite(obj):
    """NaN/inf -> null, so the JSON stays standard (serde_json rejects NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def main(argv=None):
    parser = argparse.ArgumentParser(
        description="Solve BlueROV2 open-loop OCPs (oc problem format or problem set) with "
                    "IPOPT and/or fatrop through CasADi; print a summary per solver.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("problems", metavar="PROBLEMS.json",
                        help="a problem-set file {'problems': [...]} (oc bench robustness "
                             "--write-problems) or a single problem file (docs/problem-format.md)")
    parser.add_argument("--solver", choices=["ipopt", "fatrop", "both"], default="ipopt",
                        help="back end(s); 'both' solves every problem with IPOPT, then fatrop")
    parser.add_argument("--tol", type=float, default=1e-8,
                        help="convergence tolerance (IPOPT 'tol', fatrop 'tolerance')")
    parser.add_argument("--max-iter", type=int, default=100,
                        help="iteration limit (IPOPT and fatrop 'max_iter')")
    parser.add_argument("--json", metavar="OUT.json",
                        help="write solver settings, the summary and every per-problem record")
    parser.add_argument("--limit", type=int, metavar="K",
                        help="solve only the first K problems of the set")
    parser.add_argument("--jit", action="store_true",
                        help="compile the NLP functions (cost, constraints and their derivatives) "
                             "to C with the system compiler (cc -O1) instead of CasADi's SX "
                             "virtual machine; slower to build, faster to solve")
    parser.add_argument("--substeps", type=int, default=1, metavar="K",
                        help="RK4 steps per interval (as `oc bench robustness --substeps`; "
                             "default 1)")
    parser.add_argument("--option", action="append", default=[], metavar="SOLVER.KEY=VALUE",
                        help="a back end's own option, e.g. ipopt.mu_init=1e-3 or "
                             "ipopt.mu_strategy=adaptive (repeatable; numbers are read as "
                             "numbers)")
    args = parser.parse_args(argv)
    if args.substeps < 1:
        parser.error("--substeps must be at least 1")
    extra = {"ipopt": {}, "fatrop": {}}
    for opt in args.option:
        key, sep, value = opt.partition("=")
        solver, dot, name = key.partition(".")
        if not sep or not dot or solver not in extra or not name:
            parser.error(f"--option {opt!r}: expected SOLVER.KEY=VALUE with SOLVER ipopt or "
                         "fatrop")
        try:
            parsed = int(value)
        except ValueError:
            try:
                parsed = float(value)
            except ValueError:
                parsed = value
        extra[solver][name] = parsed

    meta, problems = load_problems(args.problems)
    if args.limit is not None:
        problems = problems[:args.limit]
    solvers = ["ipopt", "fatrop"] if args.solver == "both" else [args.solver]

    cache = {}
    results = []
    for solver in solvers:
        t0 = time.perf_counter()
        for i, prob in enumerate(problems, 1):
            results.append(solve_one(cache, solver, prob, args.tol, args.max_iter, args.jit,
                                     extra[solver], args.substeps))
            if i % 50 == 0 or i == len(problems):
                done = [r for r in results if r["solver"] == solver]
                ok = sum(r["success"] for r in done)
                print(f"[{solver}] {i}/{len(problems)} problems, {ok} converged, "
                      f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)

    summary = summarise(results)
    print(f"{args.problems}: {len(problems)} problems "
          f"(generator {meta.get('generator', '-')}, seed {meta.get('seed', '-')}), "
          f"tol {args.tol:g}, max_iter {args.max_iter}, casadi {ca.__version__}")
    print_table(summary)
    if len(problems) == 1:
        for r in results:
            print(f"{r['solver']}: status {r['status']}, {r['iterations']} iterations, "
                  f"cost {r['cost']!r}, max defect {r['max_defect']!r}")

    if args.json:
        settings = {
            "casadi_version": ca.__version__,
            "problems_file": args.problems,
            "problem_set": meta,
            "tol": args.tol,
            "max_iter": args.max_iter,
            "jit": args.jit,
            "formulation": f"multiple shooting, RK4 {args.substeps} step(s) per interval, "
                           "exact Hessian, cold start x_k = x0, u_k = clip(0, lower, upper)",
            "substeps": args.substeps,
            "solvers": {key[0]: ocp.options for key, ocp in cache.items()},
        }
        with open(args.json, "w") as f:
            json.dump(_finite({"solver_settings": settings, "summary": summary,
                               "results": results}), f, indent=1)
        print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
