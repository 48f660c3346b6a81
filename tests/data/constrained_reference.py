#!/usr/bin/env python3
"""Writes the independent reference solutions of the constrained surface-vessel problems.

``surface_vessel_docking.json`` and ``surface_vessel_unreachable_pose.json`` are ``oc solve``
problems with general linear constraints (docs/problem-format.md, ``constraints``). This script
transcribes them as ``surface_vessel_reference.py`` does the unconstrained one (the vessel
re-implemented in CasADi from its equations; one RK4 step per interval, multiple shooting, the
cost ``sum dt/2 |y - y_ref|_W^2 + 1/2 |x_N - x_ref|_{W_N}^2``), adds the constraints as
docs/constraints.md defines them, and solves by IPOPT (exact Hessian, ``tol`` 1e-12,
``bound_relax_factor`` 0):

- a path row ``lower <= c'x_k + d'u_k <= upper`` at stages 0..N-1, except a row without input
  coefficients at stage 0 (``x_0`` is fixed); a terminal row on ``x_N``;
- a hard row as a constraint of the NLP; a soft row with explicit slacks ``s >= 0`` per finite
  side, ``c'x + d'u >= lower - s_lo`` and ``<= upper + s_up``, each costing ``l1 s + l2 s^2 / 2``
  (not multiplied by dt).

The solution (cost with the penalties, U, X, the slacks) goes into each file's ``reference``;
for the unreachable pose, IPOPT's verdict on the hard version too. Not run by the tests:
``pip install casadi``, then ``python3 tests/data/constrained_reference.py``.
"""

import json
import pathlib

import casadi as ca

from surface_vessel_reference import DEFAULTS, LOWER, SLOTS, UPPER, rk4

HERE = pathlib.Path(__file__).parent
FILES = ["surface_vessel_docking.json", "surface_vessel_unreachable_pose.json"]
OPTIONS = {"ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0, "ipopt.print_level": 0,
           "ipopt.max_iter": 3000, "print_time": False}


def bound(v):
    return -ca.inf if v is None else v


def solve(pb, hard=False):
    """IPOPT on the problem; with ``hard`` every soft row made hard."""
    n, dt = pb["N"], pb["dt_s"]
    params = [pb.get("params", {}).get(s, d) for s, d in zip(SLOTS, DEFAULTS)]
    w, wn = ca.diag(pb["W_diag"]), ca.diag(pb["W_N_diag"])
    y_ref, x_ref = ca.DM(pb["y_ref"]), ca.DM(pb["x_ref_terminal"])
    xs = [ca.SX.sym(f"x{k}", 6) for k in range(n + 1)]
    us = [ca.SX.sym(f"u{k}", 3) for k in range(n)]
    cost, g, lbg, ubg = 0, [xs[0] - ca.DM(pb["x0"])], [0.0] * 6, [0.0] * 6
    for k in range(n):
        e = ca.vertcat(xs[k], us[k]) - y_ref
        cost += dt * 0.5 * e.T @ w @ e
        g.append(xs[k + 1] - rk4(xs[k], us[k], params, dt))
        lbg += [0.0] * 6
        ubg += [0.0] * 6
    e = xs[n] - x_ref
    cost += 0.5 * e.T @ wn @ e
    slacks, slack_of = [], []
    rows = pb.get("constraints", {})
    imposed = []
    for k in range(n):
        for r in rows.get("path", []):
            if k == 0 and not any(r.get("u", [0.0] * 3)):
                continue
            imposed.append((k, r, xs[k], us[k]))
    for r in rows.get("terminal", []):
        imposed.append((n, r, xs[n], None))
    for k, r, x, u in imposed:
        val = ca.dot(ca.DM(r.get("x", [0.0] * 6)), x)
        if u is not None:
            val += ca.dot(ca.DM(r.get("u", [0.0] * 3)), u)
        lo, up = r.get("lower"), r.get("upper")
        soft = None if hard else r.get("soft")
        for side, b in (("lower", lo), ("upper", up)):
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
    lbz = ([-ca.inf] * 6 + LOWER) * n + [-ca.inf] * 6 + [0.0] * len(slacks)
    ubz = ([ca.inf] * 6 + UPPER) * n + [ca.inf] * 6 + [ca.inf] * len(slacks)
    z0 = (pb["x0"] + [0.0] * 3) * n + pb["x0"] + [0.0] * len(slacks)
    solver = ca.nlpsol("ipopt", "ipopt", {"x": z, "f": cost, "g": ca.vertcat(*g)}, OPTIONS)
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    zs = sol["x"].full().ravel().tolist()
    X = [zs[9 * k:9 * k + 6] for k in range(n)] + [zs[9 * n:9 * n + 6]]
    U = [zs[9 * k + 6:9 * k + 9] for k in range(n)]
    s = zs[9 * n + 6:]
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
        if any("soft" in r for rows in pb.get("constraints", {}).values() for r in rows):
            hard_status, *_ = solve(pb, hard=True)
            ref["hard_status"] = hard_status
        data["reference"] = ref
        path.write_text(json.dumps(data, indent=1) + "\n")
        print(f"{name}: {status} in {iters} iterations, cost {cost:.15g}"
              + (f", hard: {ref['hard_status']}" if "hard_status" in ref else ""))


if __name__ == "__main__":
    main()
