#!/usr/bin/env python3
"""Writes the independent reference solution of ``surface_vessel_large_residual.json``.

The surface vessel of ``models/surface_vessel.rs`` is re-implemented here in CasADi SX from the
same equations (Fossen 2011; CyberShip II coefficients of Skjetne, Smogeli and Fossen 2004), the
problem is transcribed as ``oc solve`` reads it (docs/problem-format.md: one RK4 step per
interval, zero-order hold, multiple shooting, cost ``sum dt/2 |y - y_ref|_W^2 + 1/2 |x_N -
x_ref|_{W_N}^2`` with ``y = [x; u]``) and solved by IPOPT (exact Hessian, ``tol`` 1e-12,
``bound_relax_factor`` 0 so the bounds hold exactly). The solution (cost, U, X) is written into
the problem file's ``reference`` member; ``oc-runtime/tests/runtime/sqp_robust.rs`` compares oc's
SQP with it. Not run by the tests (CasADi is not a dependency): ``pip install casadi``, then
``python3 tests/data/surface_vessel_reference.py``.
"""

import json
import pathlib

import casadi as ca

FILE = pathlib.Path(__file__).with_name("surface_vessel_large_residual.json")

# Constants of models/surface_vessel.rs.
M, IZ, XG = 23.8, 1.76, 0.046
Y_RDOT, N_VDOT = 0.0, 0.0
X_UUU = -5.86643
Y_R, Y_RV, Y_VR, Y_RR = 0.1079, -0.805, -0.845, -3.45
N_V, N_VV, N_RV, N_VR = 0.0313, 3.95645, 0.13, 0.08
SLOTS = ["x_udot", "x_u", "x_uu", "x_ext", "y_vdot", "y_v", "y_vv", "y_ext",
         "n_rdot", "n_r", "n_rr", "n_ext"]
DEFAULTS = [-2.0, -0.72253, -1.32742, 0.0, -10.0, -0.88965, -36.47287, 0.0, -1.0, -1.9, -0.75, 0.0]
LOWER, UPPER = [-2.0, -2.0, -1.5], [2.0, 2.0, 1.5]


def dynamics(x, u, p):
    """eta_dot = R(psi) nu; M nu_dot + C(nu) nu + D(nu) nu = tau + tau_ext."""
    P = dict(zip(SLOTS, p))
    _, _, psi, uu, vv, rr = (x[i] for i in range(6))
    m11 = M - P["x_udot"]
    m22 = M - P["y_vdot"]
    m23 = M * XG - Y_RDOT
    m32 = M * XG - N_VDOT
    m33 = IZ - P["n_rdot"]
    mass = ca.vertcat(ca.horzcat(m11, 0, 0), ca.horzcat(0, m22, m23), ca.horzcat(0, m32, m33))
    c13 = -M * (XG * rr + vv) + P["y_vdot"] * vv + 0.5 * (N_VDOT + Y_RDOT) * rr
    c23 = (M - P["x_udot"]) * uu
    coriolis = ca.vertcat(ca.horzcat(0, 0, c13), ca.horzcat(0, 0, c23), ca.horzcat(-c13, -c23, 0))
    au, av, ar = ca.fabs(uu), ca.fabs(vv), ca.fabs(rr)
    d11 = -P["x_u"] - P["x_uu"] * au - X_UUU * uu**2
    d22 = -P["y_v"] - P["y_vv"] * av - Y_RV * ar
    d23 = -Y_R - Y_VR * av - Y_RR * ar
    d32 = -N_V - N_VV * av - N_RV * ar
    d33 = -P["n_r"] - N_VR * av - P["n_rr"] * ar
    damping = ca.vertcat(ca.horzcat(d11, 0, 0), ca.horzcat(0, d22, d23), ca.horzcat(0, d32, d33))
    nu = ca.vertcat(uu, vv, rr)
    tau = u + ca.vertcat(P["x_ext"], P["y_ext"], P["n_ext"])
    nu_dot = ca.solve(mass, tau - coriolis @ nu - damping @ nu)
    eta_dot = ca.vertcat(ca.cos(psi) * uu - ca.sin(psi) * vv, ca.sin(psi) * uu + ca.cos(psi) * vv, rr)
    return ca.vertcat(eta_dot, nu_dot)


def rk4(x, u, p, dt):
    k1 = dynamics(x, u, p)
    k2 = dynamics(x + dt / 2 * k1, u, p)
    k3 = dynamics(x + dt / 2 * k2, u, p)
    k4 = dynamics(x + dt * k3, u, p)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def main():
    data = json.loads(FILE.read_text())
    pb = data["problem"]
    n, dt = pb["N"], pb["dt_s"]
    params = [pb.get("params", {}).get(s, d) for s, d in zip(SLOTS, DEFAULTS)]
    w, wn = ca.diag(pb["W_diag"]), ca.diag(pb["W_N_diag"])
    y_ref, x_ref = ca.DM(pb["y_ref"]), ca.DM(pb["x_ref_terminal"])

    xs = [ca.SX.sym(f"x{k}", 6) for k in range(n + 1)]
    us = [ca.SX.sym(f"u{k}", 3) for k in range(n)]
    cost, gaps = 0, [xs[0] - ca.DM(pb["x0"])]
    for k in range(n):
        e = ca.vertcat(xs[k], us[k]) - y_ref
        cost += dt * 0.5 * e.T @ w @ e
        gaps.append(xs[k + 1] - rk4(xs[k], us[k], params, dt))
    e = xs[n] - x_ref
    cost += 0.5 * e.T @ wn @ e
    z = ca.vertcat(*[v for k in range(n) for v in (xs[k], us[k])], xs[n])
    lbz = ([-ca.inf] * 6 + LOWER) * n + [-ca.inf] * 6
    ubz = ([ca.inf] * 6 + UPPER) * n + [ca.inf] * 6
    # Cold start as oc's: x_k = x0, u_k = 0 (inside the bounds).
    z0 = (pb["x0"] + [0.0] * 3) * n + pb["x0"]
    solver = ca.nlpsol("ipopt", "ipopt", {"x": z, "f": cost, "g": ca.vertcat(*gaps)},
                       {"ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0,
                        "ipopt.print_level": 0, "print_time": False})
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=0, ubg=0)
    status = solver.stats()["return_status"]
    assert status == "Solve_Succeeded", status
    zs = sol["x"].full().ravel().tolist()
    X = [zs[9 * k:9 * k + 6] for k in range(n)] + [zs[9 * n:]]
    U = [zs[9 * k + 6:9 * k + 9] for k in range(n)]
    data["reference"] = {
        "solver": f"IPOPT (CasADi {ca.__version__}), exact Hessian, tol 1e-12, "
                  "bound_relax_factor 0; written by tests/data/surface_vessel_reference.py",
        "status": status,
        "iterations": solver.stats()["iter_count"],
        "optimal_cost": float(sol["f"]),
        "U": U,
        "X": X,
    }
    FILE.write_text(json.dumps(data, indent=1) + "\n")
    print(f"{status} in {solver.stats()['iter_count']} iterations, cost {float(sol['f']):.15g}")


if __name__ == "__main__":
    main()
