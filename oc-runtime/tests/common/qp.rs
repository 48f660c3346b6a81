//! Shared by the `qp_*` tests: seeded random QPs, a dense KKT reference solve, and a KKT residual
//! check written independently of the solvers (boxes and general constraints, from the sign
//! convention of the `qp` module docs).

use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use oc_runtime::qp::{OcpQp, QpSolution};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random matrix with entries uniform in `[-s, s]`.
pub fn rand_mat<const R: usize, const C: usize>(
    rng: &mut ChaCha8Rng,
    s: f64,
) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|_, _| rng.random_range(-s..s))
}

/// Options of [`random_qp`].
#[derive(Clone, Copy)]
pub struct Gen {
    /// Put box bounds on the inputs (`[-1, 1]`, a few left infinite).
    pub input_bounds: bool,
    /// Put bounds on every third state component around a feasible reference trajectory.
    pub state_bounds: bool,
    /// Scale of the linear cost terms (large values drive the solution onto the bounds).
    pub grad_scale: f64,
}

/// A seeded random QP: stable-ish `A`, positive definite stage Hessians with cross terms,
/// a feasible reference trajectory strictly inside the bounds.
pub fn random_qp<const NX: usize, const NU: usize>(n: usize, seed: u64, g: Gen) -> OcpQp<NX, NU> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut qp = OcpQp::<NX, NU>::new(n);
    qp.x0 = rand_mat::<NX, 1>(&mut rng, 1.0);
    let mut x_ref = qp.x0;
    for k in 0..n {
        let st = &mut qp.stages[k];
        st.a = SMatrix::identity() + rand_mat::<NX, NX>(&mut rng, 0.3 / (NX as f64).sqrt());
        st.b = rand_mat(&mut rng, 0.5);
        st.c = rand_mat(&mut rng, 0.05);
        let l: DMatrix<f64> =
            DMatrix::from_fn(NX + NU, NX + NU, |_, _| rng.random_range(-1.0..1.0));
        let h = &l * l.transpose() * (1.0 / (NX + NU) as f64)
            + DMatrix::identity(NX + NU, NX + NU) * 0.1;
        st.q = SMatrix::from_fn(|i, j| h[(i, j)]);
        st.s = SMatrix::from_fn(|i, j| h[(NX + i, j)]);
        st.r = SMatrix::from_fn(|i, j| h[(NX + i, NX + j)]);
        st.qv = rand_mat::<NX, 1>(&mut rng, g.grad_scale);
        st.rv = rand_mat::<NU, 1>(&mut rng, g.grad_scale);
        let u_ref: SVector<f64, NU> = rand_mat(&mut rng, 0.5);
        if g.input_bounds {
            for i in 0..NU {
                if rng.random_range(0.0..1.0) < 0.9 {
                    st.u_ub[i] = 1.0;
                }
                if rng.random_range(0.0..1.0) < 0.9 {
                    st.u_lb[i] = -1.0;
                }
            }
        }
        if g.state_bounds && k > 0 {
            for i in (0..NX).step_by(3) {
                st.x_lb[i] = x_ref[i] - 0.3;
                st.x_ub[i] = x_ref[i] + 0.3;
            }
        }
        x_ref = st.a * x_ref + st.b * u_ref + st.c;
    }
    let l: DMatrix<f64> = DMatrix::from_fn(NX, NX, |_, _| rng.random_range(-1.0..1.0));
    let h = &l * l.transpose() * (1.0 / NX as f64) + DMatrix::identity(NX, NX) * 0.1;
    qp.terminal.q = SMatrix::from_fn(|i, j| h[(i, j)]);
    qp.terminal.qv = rand_mat::<NX, 1>(&mut rng, g.grad_scale);
    if g.state_bounds {
        for i in (0..NX).step_by(3) {
            qp.terminal.x_lb[i] = x_ref[i] - 0.3;
            qp.terminal.x_ub[i] = x_ref[i] + 0.3;
        }
    }
    qp
}

/// Solves a QP without bounds, whose general constraints (if any) are all hard equalities
/// (`lb = ub`), by one dense LU solve of its KKT system `[H G'; G 0][z; pi; ν] = [-g; h]` with
/// `z = [x_1..x_N, u_0..u_{N-1}]`, `G z − h = A_k x_k + B_k u_k + c_k − x_{k+1}` and the rows
/// `c'x_k + d'u_k = lb`; a row's multiplier `ν = λ_ub − λ_lb` is returned split by sign.
pub fn dense_kkt_solve<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> QpSolution<NX, NU> {
    let n = qp.horizon();
    let nzx = n * NX;
    let nz = nzx + n * NU;
    let ne = n * NX;
    let nrow: usize = qp.rows.iter().map(Vec::len).sum();
    let xi = |k: usize| (k - 1) * NX; // k >= 1
    let ui = |k: usize| nzx + k * NU;
    let mut kkt = DMatrix::<f64>::zeros(nz + ne + nrow, nz + ne + nrow);
    let mut rhs = DVector::<f64>::zeros(nz + ne + nrow);
    for k in 0..n {
        let st = &qp.stages[k];
        for i in 0..NU {
            for j in 0..NU {
                kkt[(ui(k) + i, ui(k) + j)] += st.r[(i, j)];
            }
        }
        let gu = st.rv
            + if k == 0 {
                st.s * qp.x0
            } else {
                SVector::zeros()
            };
        for i in 0..NU {
            rhs[ui(k) + i] -= gu[i];
        }
        if k > 0 {
            for i in 0..NX {
                for j in 0..NX {
                    kkt[(xi(k) + i, xi(k) + j)] += st.q[(i, j)];
                }
                for j in 0..NU {
                    kkt[(xi(k) + i, ui(k) + j)] += st.s[(j, i)];
                    kkt[(ui(k) + j, xi(k) + i)] += st.s[(j, i)];
                }
                rhs[xi(k) + i] -= st.qv[i];
            }
        }
        // Constraint rows nz + k*NX.. : A x_k + B u_k - x_{k+1} = -c_k (- A x0 at k = 0).
        let row = nz + k * NX;
        let h = -st.c
            - if k == 0 {
                st.a * qp.x0
            } else {
                SVector::zeros()
            };
        for i in 0..NX {
            rhs[row + i] = h[i];
            for j in 0..NU {
                kkt[(row + i, ui(k) + j)] = st.b[(i, j)];
                kkt[(ui(k) + j, row + i)] = st.b[(i, j)];
            }
            if k > 0 {
                for j in 0..NX {
                    kkt[(row + i, xi(k) + j)] = st.a[(i, j)];
                    kkt[(xi(k) + j, row + i)] = st.a[(i, j)];
                }
            }
            kkt[(row + i, xi(k + 1) + i)] = -1.0;
            kkt[(xi(k + 1) + i, row + i)] = -1.0;
        }
    }
    for i in 0..NX {
        for j in 0..NX {
            kkt[(xi(n) + i, xi(n) + j)] += qp.terminal.q[(i, j)];
        }
        rhs[xi(n) + i] -= qp.terminal.qv[i];
    }
    let mut r = nz + ne;
    for (k, rows) in qp.rows.iter().enumerate() {
        for row in rows {
            assert_eq!(row.lb, row.ub, "the dense solve takes equality rows only");
            rhs[r] = row.lb;
            if k == 0 {
                rhs[r] -= row.c.dot(&qp.x0);
            } else {
                for j in 0..NX {
                    kkt[(r, xi(k) + j)] = row.c[j];
                    kkt[(xi(k) + j, r)] = row.c[j];
                }
            }
            if k < n {
                for j in 0..NU {
                    kkt[(r, ui(k) + j)] = row.d[j];
                    kkt[(ui(k) + j, r)] = row.d[j];
                }
            }
            r += 1;
        }
    }
    let z = kkt.lu().solve(&rhs).expect("dense KKT matrix is singular");
    let mut sol = QpSolution::<NX, NU>::for_qp(qp);
    for (r, s) in (nz + ne..).zip(sol.rows.iter_mut().flatten()) {
        s.lam_ub = z[r].max(0.0);
        s.lam_lb = (-z[r]).max(0.0);
    }
    sol.x[0] = qp.x0;
    for k in 1..=n {
        sol.x[k] = SVector::from_fn(|i, _| z[xi(k) + i]);
    }
    for k in 0..n {
        sol.u[k] = SVector::from_fn(|i, _| z[ui(k) + i]);
        sol.pi[k] = SVector::from_fn(|i, _| z[nz + k * NX + i]);
    }
    sol
}

/// KKT residuals of a candidate solution, by the documented sign convention.
#[derive(Debug, Clone, Copy)]
pub struct Kkt {
    pub stat: f64,
    pub dyn_: f64,
    pub bound_violation: f64,
    pub comp: f64,
    pub neg_lam: f64,
    pub x0: f64,
}

impl Kkt {
    pub fn max(&self) -> f64 {
        [
            self.stat,
            self.dyn_,
            self.bound_violation,
            self.comp,
            self.neg_lam,
            self.x0,
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }
}

fn upd(acc: &mut f64, v: f64) {
    *acc = acc.max(v.abs());
}

pub fn kkt_residuals<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    s: &QpSolution<NX, NU>,
) -> Kkt {
    let n = qp.horizon();
    let mut r = Kkt {
        stat: 0.0,
        dyn_: 0.0,
        bound_violation: 0.0,
        comp: 0.0,
        neg_lam: 0.0,
        x0: 0.0,
    };
    for i in 0..NX {
        upd(&mut r.x0, s.x[0][i] - qp.x0[i]);
    }
    let bound = |r: &mut Kkt, z: f64, lb: f64, ub: f64, llb: f64, lub: f64| {
        if lb.is_finite() {
            upd(&mut r.bound_violation, (lb - z).max(0.0));
            upd(&mut r.comp, llb * (z - lb));
        } else {
            upd(&mut r.comp, llb);
        }
        if ub.is_finite() {
            upd(&mut r.bound_violation, (z - ub).max(0.0));
            upd(&mut r.comp, lub * (ub - z));
        } else {
            upd(&mut r.comp, lub);
        }
        upd(&mut r.neg_lam, llb.min(0.0));
        upd(&mut r.neg_lam, lub.min(0.0));
    };
    // The general constraints' forces `Σ (λ_ub − λ_lb)[c; d]` per stage.
    let forces = |k: usize| {
        let (mut fx, mut fu) = (SVector::<f64, NX>::zeros(), SVector::<f64, NU>::zeros());
        for (row, l) in qp.rows[k].iter().zip(&s.rows[k]) {
            fx += row.c * (l.lam_ub - l.lam_lb);
            fu += row.d * (l.lam_ub - l.lam_lb);
        }
        (fx, fu)
    };
    for k in 0..n {
        let st = &qp.stages[k];
        let (x, u, pi) = (&s.x[k], &s.u[k], &s.pi[k]);
        let (fx, fu) = forces(k);
        let su = st.r * u + st.s * x + st.rv + st.b.transpose() * pi + s.lam_u_ub[k]
            - s.lam_u_lb[k]
            + fu;
        su.iter().for_each(|v| upd(&mut r.stat, *v));
        if k > 0 {
            let sx = st.q * x + st.s.transpose() * u + st.qv + st.a.transpose() * pi - s.pi[k - 1]
                + s.lam_x_ub[k]
                - s.lam_x_lb[k]
                + fx;
            sx.iter().for_each(|v| upd(&mut r.stat, *v));
            for i in 0..NX {
                bound(
                    &mut r,
                    x[i],
                    st.x_lb[i],
                    st.x_ub[i],
                    s.lam_x_lb[k][i],
                    s.lam_x_ub[k][i],
                );
            }
        }
        for i in 0..NU {
            bound(
                &mut r,
                u[i],
                st.u_lb[i],
                st.u_ub[i],
                s.lam_u_lb[k][i],
                s.lam_u_ub[k][i],
            );
        }
        let d = st.a * x + st.b * u + st.c - s.x[k + 1];
        d.iter().for_each(|v| upd(&mut r.dyn_, *v));
    }
    let t = &qp.terminal;
    let xn = &s.x[n];
    let mut sx = t.q * xn + t.qv + s.lam_x_ub[n] - s.lam_x_lb[n] + forces(n).0;
    if n > 0 {
        sx -= s.pi[n - 1];
    }
    sx.iter().for_each(|v| upd(&mut r.stat, *v));
    for i in 0..NX {
        bound(
            &mut r,
            xn[i],
            t.x_lb[i],
            t.x_ub[i],
            s.lam_x_lb[n][i],
            s.lam_x_ub[n][i],
        );
    }
    // The general constraints: violation beyond the slack, complementarity with the slack,
    // signs, no slack on a hard side, and a soft side's `λ ≤ l1 + l2 σ` with equality where
    // `σ > 0`.
    for k in 0..=n {
        let u = if k < n { s.u[k] } else { SVector::zeros() };
        for (row, l) in qp.rows[k].iter().zip(&s.rows[k]) {
            let g = row.c.dot(&s.x[k]) + row.d.dot(&u);
            let sides = [
                (row.lb, row.soft_lb, l.lam_lb, l.slack_lb, g - row.lb),
                (row.ub, row.soft_ub, l.lam_ub, l.slack_ub, row.ub - g),
            ];
            for (bound, soft, lam, sigma, gap) in sides {
                if !bound.is_finite() {
                    upd(&mut r.comp, lam);
                    continue;
                }
                upd(&mut r.neg_lam, lam.min(0.0));
                upd(&mut r.neg_lam, sigma.min(0.0));
                upd(&mut r.bound_violation, (-(gap + sigma)).max(0.0));
                upd(&mut r.comp, lam * (gap + sigma));
                match soft {
                    Some(p) => {
                        let room = p.l1 + p.l2 * sigma - lam;
                        upd(&mut r.neg_lam, room.min(0.0));
                        upd(&mut r.comp, room * sigma);
                    }
                    None => upd(&mut r.bound_violation, sigma),
                }
            }
        }
    }
    r
}

/// Number of bounds with a multiplier above `thr`.
pub fn active_count<const NX: usize, const NU: usize>(
    s: &QpSolution<NX, NU>,
    thr: f64,
) -> (usize, usize) {
    let cnt = |v: &[SVector<f64, NX>]| {
        v.iter()
            .flat_map(|a| a.iter())
            .filter(|&&l| l > thr)
            .count()
    };
    let cntu = |v: &[SVector<f64, NU>]| {
        v.iter()
            .flat_map(|a| a.iter())
            .filter(|&&l| l > thr)
            .count()
    };
    (
        cnt(&s.lam_x_lb) + cnt(&s.lam_x_ub),
        cntu(&s.lam_u_lb) + cntu(&s.lam_u_ub),
    )
}

/// Largest absolute difference of the primal parts of two solutions.
pub fn primal_diff<const NX: usize, const NU: usize>(
    a: &QpSolution<NX, NU>,
    b: &QpSolution<NX, NU>,
) -> f64 {
    let dx =
        a.x.iter()
            .zip(&b.x)
            .map(|(p, q)| (p - q).amax())
            .fold(0.0, f64::max);
    let du =
        a.u.iter()
            .zip(&b.u)
            .map(|(p, q)| (p - q).amax())
            .fold(0.0, f64::max);
    dx.max(du)
}

/// Largest absolute difference of the dynamics multipliers.
pub fn pi_diff<const NX: usize, const NU: usize>(
    a: &QpSolution<NX, NU>,
    b: &QpSolution<NX, NU>,
) -> f64 {
    a.pi.iter()
        .zip(&b.pi)
        .map(|(p, q)| (p - q).amax())
        .fold(0.0, f64::max)
}
