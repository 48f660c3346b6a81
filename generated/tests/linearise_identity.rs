//! The Gauss–Newton shortcut for the default outputs (`IDENTITY_OUTPUT`: `y = [x; u]`,
//! `y_N = x`, the products are blocks of `W`) against the general path, which differentiates the
//! output by dual numbers: the same QP and cost from the same iterate, with dense weights.

use generated::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::model::{Dynamics, LeastSquares, Scalar};
use oc_runtime::qp::OcpQp;
use oc_runtime::sqp::linearise::build_qp;
use oc_runtime::sqp::SolverConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The BlueROV2 with the trait's default `IDENTITY_OUTPUT = false`: the general path.
#[derive(Clone, Copy, Debug, Default)]
struct GeneralOutput;

impl Dynamics<NX, NU, NP> for GeneralOutput {
    const NAME: &'static str = "bluerov2_general_output";
    const STATE_NAMES: [&'static str; NX] = Model::STATE_NAMES;
    const CONTROL_NAMES: [&'static str; NU] = Model::CONTROL_NAMES;
    const PARAM_NAMES: [&'static str; NP] = Model::PARAM_NAMES;
    const PARAM_DOCS: [&'static str; NP] = Model::PARAM_DOCS;
    const PARAM_DEFAULTS: [f64; NP] = Model::PARAM_DEFAULTS;
    const CONTROL_LOWER: [f64; NU] = Model::CONTROL_LOWER;
    const CONTROL_UPPER: [f64; NU] = Model::CONTROL_UPPER;
    const SUBSTEPS: usize = Model::SUBSTEPS;

    fn rhs<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NX] {
        Model::rhs(x, u, p)
    }
}

impl LeastSquares<NX, NU, NP, NY, NYN> for GeneralOutput {
    const OUTPUT_NAMES: [&'static str; NY] = Model::OUTPUT_NAMES;
    const TERMINAL_OUTPUT_NAMES: [&'static str; NYN] = Model::TERMINAL_OUTPUT_NAMES;

    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NY] {
        Model::output(x, u, p)
    }

    fn terminal_output<S: Scalar>(x: &[S; NX], p: &[S; NP]) -> [S; NYN] {
        Model::terminal_output(x, p)
    }
}

fn dense_psd<const N: usize>(rng: &mut ChaCha8Rng) -> SMatrix<f64, N, N> {
    let a = SMatrix::<f64, N, N>::from_fn(|_, _| rng.random_range(-1.0..1.0));
    a.transpose() * a + SMatrix::identity() * 0.1
}

#[test]
fn the_identity_output_shortcut_builds_the_same_qp_as_the_dual_number_path() {
    assert!(Model::IDENTITY_OUTPUT && Model::IDENTITY_TERMINAL_OUTPUT);
    assert!(!GeneralOutput::IDENTITY_OUTPUT);
    let n = 8;
    let dt = 0.05;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut s = Solver::new(SolverConfig::new(n, dt)).unwrap();
    for k in 0..n {
        s.set_weight(k, &dense_psd::<NY>(&mut rng)).unwrap();
        let y = SVector::<f64, NY>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        s.set_reference(k, &y).unwrap();
    }
    s.set_terminal_weight(&dense_psd::<NYN>(&mut rng)).unwrap();
    s.set_terminal_reference(&SVector::from_fn(|_, _| rng.random_range(-1.0..1.0)))
        .unwrap();
    let xs: Vec<SVector<f64, NX>> = (0..=n)
        .map(|_| SVector::from_fn(|_, _| rng.random_range(-0.5..0.5)))
        .collect();
    let us: Vec<SVector<f64, NU>> = (0..n)
        .map(|_| SVector::from_fn(|_, _| rng.random_range(-10.0..10.0)))
        .collect();
    let mut fast = OcpQp::<NX, NU>::new(n);
    let mut general = OcpQp::<NX, NU>::new(n);
    let c1 = build_qp::<Model, NX, NU, NP, NY, NYN>(s.ocp(), &xs, &us, dt, 1, &mut fast);
    let c2 = build_qp::<GeneralOutput, NX, NU, NP, NY, NYN>(s.ocp(), &xs, &us, dt, 1, &mut general);
    assert!((c1 - c2).abs() <= 1e-12 * c2.abs(), "cost {c1} vs {c2}");
    let close = |a: &[f64], b: &[f64], what: &str, k: usize| {
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
                "{what} of stage {k}: {x} vs {y}"
            );
        }
    };
    for k in 0..n {
        let (a, b) = (&fast.stages[k], &general.stages[k]);
        close(a.q.as_slice(), b.q.as_slice(), "Q", k);
        close(a.s.as_slice(), b.s.as_slice(), "S", k);
        close(a.r.as_slice(), b.r.as_slice(), "R", k);
        close(a.qv.as_slice(), b.qv.as_slice(), "q", k);
        close(a.rv.as_slice(), b.rv.as_slice(), "r", k);
        close(a.a.as_slice(), b.a.as_slice(), "A", k);
    }
    close(
        fast.terminal.q.as_slice(),
        general.terminal.q.as_slice(),
        "Q_N",
        n,
    );
    close(
        fast.terminal.qv.as_slice(),
        general.terminal.qv.as_slice(),
        "q_N",
        n,
    );
}
