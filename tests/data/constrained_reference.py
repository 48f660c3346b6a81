#!/usr/bin/env python3
"""Writes the independent reference solutions of the constrained example problems.

``surface_vessel_docking.json``, ``surface_vessel_unreachable_pose.json``,
``bluerov2_thruster_limits.json`` and ``bluerov2_obstacle.json`` are ``oc solve`` problems with
general constraints
(docs/problem-format.md, ``constraints``). This script transcribes them as
``surface_vessel_reference.py`` and ``benches/robustness_casadi.py`` do the unconstrained ones
(each model re-implemented in CasADi from its equations; one RK4 step per interval, multiple
shooting, the cost ``sum dt/2 |y - y_ref|_W^2 + 1/2 |x_N - x_ref|_{W_N}^2``), adds the
constraints as docs/constraints.md defines them, and solves by IPOPT (exact Hessian, ``tol``
1e-12, ``bound_relax_factor`` 0):

- a path row ``lower <= c'x_k + d'u_k <= upper`` at stages 0..N-1, except a row without input
  coefficients at stage 0 (``x_0`` is fixed); a terminal row on ``x_N``;
- a row named as one of the model's own (``MODEL_ROWS``, transcribed from the model file) with
  its function in place of ``c'x + d'u``; a state row (its function without the controls) is not
  imposed at stage 0;
- a hard row as a constraint of the NLP; a soft row with explicit slacks ``s >= 0`` per finite
  side, ``c'x + d'u >= lower - s_lo`` and ``<= upper + s_up``, each costing ``l1 s + l2 s^2 / 2``
  (not multiplied by dt);
- ``input_rates``: with ``u_{-1}`` the ``previous`` input, the rows ``<control>_rate``
  ``lower <= u_k - u_{k-1} <= upper`` at every stage 0..N-1 (hard or soft as a row), and the
  cost ``dt/2 (u_k - u_{k-1})' diag(weight) (u_k - u_{k-1})``.

The solution (cost with the penalties, U, X, the slacks) goes into each file's ``reference``;
for the unreachable pose, IPOPT's verdict on the hard version too. Not run by the tests:
``pip install casadi``, then ``python3 tests/data/constrained_reference.py``.
"""

import json
import pathlib
import sys

import casadi as ca

import surface_vessel_reference as vessel

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE.parent.parent / "benches"))
import robustness_casadi as rov  # noqa: E402  (the BlueROV2 of the robustness benchmark)

FILES = ["surface_vessel_docking.json", "surface_vessel_unreachable_pose.json",
         "bluerov2_thruster_limits.json", "bluerov2_obstacle.json", "bluerov2_input_rates.json"]


def rov_clearance(i):
    """The BlueROV2's own row ``clearance_i`` (models/bluerov2.rs): the horizontal distance from
    cylinder ``i``'s surface, its axis and radius the slots ``obstacle_i_x``, ``_y``, ``_r``."""
    def h(x, u, slots):
        dx = x[0] - slots[f"obstacle_{i}_x"]
        dy = x[1] - slots[f"obstacle_{i}_y"]
        return ca.sqrt(dx * dx + dy * dy + 1e-9) - slots[f"obstacle_{i}_r"]
    return h


# The models' own (nonlinear) rows by name: a function of (x, u, slots by name), and whether it
# takes the controls (a state row is not imposed at stage 0).
MODEL_ROWS = {
    "bluerov2": {"clearance_1": (rov_clearance(1), False), "clearance_2": (rov_clearance(2), False)},
}
# The obstacle slots' defaults (no cylinder), beside the hydrodynamic ones.
ROV_SCENE_DEFAULTS = {f"obstacle_{i}_{c}": 0.0 for i in (1, 2) for c in "xyr"}


def rov_rk4(x, u, p, dt):
    k1 = rov.dynamics(x, u, p)
    k2 = rov.dynamics(x + dt / 2 * k1, u, p)
    k3 = rov.dynamics(x + dt / 2 * k2, u, p)
    k4 = rov.dynamics(x + dt * k3, u, p)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# Per model: sizes, slot names and defaults, control box, one RK4 step.
MODELS = {
    "surface_vessel": (6, 3, vessel.SLOTS, vessel.DEFAULTS, vessel.LOWER, vessel.UPPER,
                       vessel.rk4),
    "bluerov2": (rov.NX, rov.NU, rov.PARAM_NAMES, [d for _, d in rov.PARAM_DEFAULTS],
                 rov.U_LOWER, rov.U_UPPER, rov_rk4),
}
OPTIONS = {"ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0, "ipopt.print_level": 0,
           "ipopt.max_iter": 3000, "print_time": False}


def bound(v):
    return -ca.inf if v is None else v


def solve(pb, hard=False):
    """IPOPT on the problem; with ``hard`` every soft row made hard."""
    n, dt = pb["N"], pb["dt_s"]
    nx, nu, slots, defaults, lower, upper, rk4 = MODELS[pb["model"]]
    if "control_bounds" in pb:
        lower = [-ca.inf if b is None else b for b in pb["control_bounds"]["lower"]]
        upper = [ca.inf if b is None else b for b in pb["control_bounds"]["upper"]]
    params = [pb.get("params", {}).get(s, d) for s, d in zip(slots, defaults)]
    scene = dict(ROV_SCENE_DEFAULTS, **pb.get("params", {}))
    own = MODEL_ROWS.get(pb["model"], {})
    w, wn = ca.diag(pb["W_diag"]), ca.diag(pb["W_N_diag"])
    y_ref, x_ref = ca.DM(pb["y_ref"]), ca.DM(pb["x_ref_terminal"])
    xs = [ca.SX.sym(f"x{k}", nx) for k in range(n + 1)]
    us = [ca.SX.sym(f"u{k}", nu) for k in range(n)]
    cost, g, lbg, ubg = 0, [xs[0] - ca.DM(pb["x0"])], [0.0] * nx, [0.0] * nx
    for k in range(n):
        e = ca.vertcat(xs[k], us[k]) - y_ref
        cost += dt * 0.5 * e.T @ w @ e
        g.append(xs[k + 1] - rk4(xs[k], us[k], params, dt))
        lbg += [0.0] * nx
        ubg += [0.0] * nx
    e = xs[n] - x_ref
    cost += 0.5 * e.T @ wn @ e
    slacks, slack_of = [], []
    rows = pb.get("constraints", {})
    imposed = []
    for k in range(n):
        for r in rows.get("path", []):
            uses_u = own[r["name"]][1] if r["name"] in own else any(r.get("u", [0.0] * nu))
            if k == 0 and not uses_u:
                continue
            imposed.append((k, r, xs[k], us[k]))
    for r in rows.get("terminal", []):
        imposed.append((n, r, xs[n], None))
    rates = pb.get("input_rates")
    if rates:
        prev = ca.DM(rates.get("previous", [0.0] * nu))
        wr = rates.get("weight", [0.0] * nu)
        lo_r, up_r = rates.get("lower", [None] * nu), rates.get("upper", [None] * nu)
        for k in range(n):
            du = us[k] - (prev if k == 0 else us[k - 1])
            cost += dt * 0.5 * sum(wr[i] * du[i] ** 2 for i in range(nu))
            for i in range(nu):
                row = {"name": f"rate_{i}", "lower": lo_r[i], "upper": up_r[i]}
                if "soft" in rates:
                    row["soft"] = rates["soft"]
                imposed.append((k, row, du[i], None))
    for k, r, x, u in imposed:
        if r["name"].startswith("rate_"):
            val = x  # the rate u_k - u_{k-1} itself
        elif r["name"] in own:
            val = own[r["name"]][0](x, u, scene)
        else:
            val = ca.dot(ca.DM(r.get("x", [0.0] * nx)), x)
            if u is not None:
                val += ca.dot(ca.DM(r.get("u", [0.0] * nu)), u)
        lo, up = r.get("lower"), r.get("upper")
        for side, b in (("lower", lo), ("upper", up)):
            soft = None if hard else r.get(f"soft_{side}", r.get("soft"))
            if b is None:
                continue
            if soft is None:
                g.append(val)
                lbg.append(b if side == "lower" else -ca.inf)
                ubg.append(b if side == "upper" else ca.inf)
                continue
            s = ca.SX.sym(f"s_{k}_{r['name']}_{side}")
            slacks.append(s)
            slack_of.append((k, r["name"], side))
            cost += soft["l1"] * s + 0.5 * soft["l2"] * s**2
            g.append(val + s if side == "lower" else val - s)
            lbg.append(b if side == "lower" else -ca.inf)
            ubg.append(b if side == "upper" else ca.inf)
    z = ca.vertcat(*[v for k in range(n) for v in (xs[k], us[k])], xs[n], *slacks)
    lbz = ([-ca.inf] * nx + lower) * n + [-ca.inf] * nx + [0.0] * len(slacks)
    ubz = ([ca.inf] * nx + upper) * n + [ca.inf] * nx + [ca.inf] * len(slacks)
    u0 = [min(max(0.0, lo), up) for lo, up in zip(lower, upper)]
    z0 = (pb["x0"] + u0) * n + pb["x0"] + [0.0] * len(slacks)
    solver = ca.nlpsol("ipopt", "ipopt", {"x": z, "f": cost, "g": ca.vertcat(*g)}, OPTIONS)
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    zs = sol["x"].full().ravel().tolist()
    w = nx + nu
    X = [zs[w * k:w * k + nx] for k in range(n)] + [zs[w * n:w * n + nx]]
    U = [zs[w * k + nx:w * (k + 1)] for k in range(n)]
    s = zs[w * n + nx:]
    return stats["return_status"], stats["iter_count"], float(sol["f"]), U, X, list(zip(slack_of, s))


def main():
    for name in FILES:
        path = HERE / name
        data = json.loads(path.read_text())
        pb = data["problem"]
        status, iters, cost, U, X, slacks = solve(pb)
        assert status == "Solve_Succeeded", (name, status)
        ref = {
            "solver": f"IPOPT (CasADi {ca.__version__}), exact Hessian, tol 1e-12, "
                      "bound_relax_factor 0, soft rows by explicit slacks; written by "
                      "tests/data/constrained_reference.py",
            "status": status,
            "iterations": iters,
            "optimal_cost": cost,
            "U": U,
            "X": X,
            "slacks": [{"stage": k, "name": n, "side": side, "value": v}
                       for (k, n, side), v in slacks],
        }
        if any("soft" in r for rows in pb.get("constraints", {}).values() for r in rows) \
                or "soft" in pb.get("input_rates", {}):
            hard_status, *_ = solve(pb, hard=True)
            ref["hard_status"] = hard_status
        data["reference"] = ref
        path.write_text(json.dumps(data, indent=1) + "\n")
        print(f"{name}: {status} in {iters} iterations, cost {cost:.15g}"
              + (f", hard: {ref['hard_status']}" if "hard_status" in ref else ""))


if __name__ == "__main__":
    main()
