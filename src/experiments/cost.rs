//! The MPC costs of the project, each defined once: the paper's Table II, which every MPC of the
//! experiments uses ([`TABLE_II`], [`table_ii_cost`]), and the fixed problem of `oc bench`
//! ([`BENCH_PROBLEM`]), whose figures are compared with other tools and over time and therefore
//! do not follow the experiments.
//!
//! A cost is diagonal: stage weight `W = diag(Q, R)` on `y = [x; u]`, terminal weight
//! `W_N = Q_N` on `x` (conventions.md, "Cost scaling": the stage cost is `dt · ½ ‖y − y_ref‖²_W`,
//! the terminal cost `½ ‖x_N − x_ref‖²_{W_N}`, as acados integrates the paper's eq. 30).
//!
//! # The units of Table II's `R`
//!
//! Table II weights the paper's *control inputs* `u = [u₁, u₂, u₃, u₄]`, which Table I keeps
//! apart from the wrench `τ = [X, Y, Z, N]` (`τ = K(A u)`, eq. 1). The paper does not give the
//! scale of `u`; the authors' published acados model of the vehicle (repository
//! `HKPolyU-UAV/bluerov2`, `bluerov2_dobmpc/scripts/bluerov2.py`) does: each thruster's thrust is
//! a ±1 combination of the `u_i` divided by the rotor constant `0.026546960744430276`, and the
//! propulsion matrix (±0.707 for the four vectored thrusters, 1 for the two vertical ones, yaw arms
//! 0.167 / 0.175 m) turns the thrusts into the wrench. Per DOF that is `τ_i = k_i u_i` with
//! [`PAPER_INPUT_SCALE`] `k = (106.5 N, 106.5 N, 75.3 N, 25.8 N m)` per unit of `u`. Our
//! controller model's inputs are the wrench itself, so the same cost on it is
//! `R_τ = R / k²` ([`MpcCost::on_paper_inputs`]): `R_τ = diag(8.8e-5, 8.8e-5, 1.8e-4, 7.5e-4)`.
//! Reading Table II's `R` as weights on newtons instead ([`InputUnits::Newton`], `--r-units
//! newton`) makes every MPC lazy: a metre of position error costs as much as 17 N of thrust, and
//! even the oracle trails the figure by 0.9 m (docs/experiments.md).

use nalgebra::{SMatrix, SVector};
use oc_bluerov2::bluerov2::{Solver, NU, NX, NY, NYN};
use oc_runtime::sqp::SqpError;
use serde::Serialize;

/// A diagonal MPC cost on the controller model's states and inputs (the wrench in N, N m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MpcCost {
    /// State weights `Q` (order of the states `x, y, z, φ, θ, ψ, u, v, w, p, q, r`).
    pub q: [f64; NX],
    /// Input weights `R` on `X, Y, Z, N` (1/N², 1/(N m)²).
    pub r: [f64; NU],
    /// Terminal state weights `Q_N`.
    pub q_terminal: [f64; NX],
}

impl MpcCost {
    /// The stage weight's diagonal `[Q; R]`.
    pub fn stage_diagonal(&self) -> [f64; NY] {
        core::array::from_fn(|i| if i < NX { self.q[i] } else { self.r[i - NX] })
    }

    /// The same cost for inputs `u = τ / scale`: `R_τ = R / scale²`.
    pub fn on_paper_inputs(&self, scale: &[f64; NU]) -> Self {
        Self {
            r: core::array::from_fn(|i| self.r[i] / (scale[i] * scale[i])),
            ..*self
        }
    }

    /// Sets the cost on every stage of `s` and its terminal weight.
    pub fn apply(&self, s: &mut Solver) -> Result<(), SqpError> {
        let w = SVector::<f64, NY>::from_column_slice(&self.stage_diagonal());
        s.set_weight_all(&SMatrix::from_diagonal(&w))?;
        s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
            &SVector::from_column_slice(&self.q_terminal),
        ))
    }
}

/// Table II of the paper as printed, `Q = diag(300, 300, 150, 10, 10, 150, 10, 10, 10, 10, 10,
/// 10)`, `R = diag(1, 1, 1, 0.5)`, `Q_N = Q`, with `R` on the paper's inputs `u` (see the module
/// docs; [`table_ii_cost`] is what the solver gets).
pub const TABLE_II: MpcCost = MpcCost {
    q: [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ],
    r: [1.0, 1.0, 1.0, 0.5],
    q_terminal: [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ],
};

/// Table II's prediction horizon (stages).
pub const TABLE_II_HORIZON: usize = 60;

/// Table II's sample time = shooting interval (s).
pub const TABLE_II_DT: f64 = 0.05;

/// Rotor constant of the authors' model: a thruster's thrust is its input combination divided
/// by it.
pub const PAPER_ROTOR_CONSTANT: f64 = 0.026546960744430276;

/// Wrench per unit of the paper's inputs `u₁ … u₄` (N, N, N, N m), from the authors' model:
/// surge and sway `4 · 0.707 / c`, heave `2 / c`, yaw `2 (0.167 + 0.175) / c`, `c` =
/// [`PAPER_ROTOR_CONSTANT`].
pub const PAPER_INPUT_SCALE: [f64; NU] = [
    4.0 * 0.707 / PAPER_ROTOR_CONSTANT,
    4.0 * 0.707 / PAPER_ROTOR_CONSTANT,
    2.0 / PAPER_ROTOR_CONSTANT,
    2.0 * (0.167 + 0.175) / PAPER_ROTOR_CONSTANT,
];

/// What Table II's `R` weighs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputUnits {
    /// The paper's inputs `u` ([`PAPER_INPUT_SCALE`]): what the paper ran (default).
    Paper,
    /// Newtons (N m) of the wrench: Table II's numbers on our inputs as they are.
    Newton,
}

/// Table II's cost on the controller model's inputs, `R` read in `units`.
pub fn table_ii_cost(units: InputUnits) -> MpcCost {
    match units {
        InputUnits::Paper => TABLE_II.on_paper_inputs(&PAPER_INPUT_SCALE),
        InputUnits::Newton => TABLE_II,
    }
}

/// The fixed problem of `oc bench`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchProblem {
    /// The cost.
    pub cost: MpcCost,
    /// The horizons measured by default (stages).
    pub horizons: [usize; 2],
    /// Shooting interval (s).
    pub dt: f64,
}

/// `oc bench`'s problem: Table II's `Q` and `Q_N` with `R = diag(0.01, 0.01, 0.01, 0.005)` on
/// the wrench (the controller of the project's first versions, kept so that the bench figures
/// stay comparable with other tools and with earlier measurements), `N = 20` and `60`,
/// `dt = 0.05 s`. Not the experiments' cost.
pub const BENCH_PROBLEM: BenchProblem = BenchProblem {
    cost: MpcCost {
        q: TABLE_II.q,
        r: [0.01, 0.01, 0.01, 0.005],
        q_terminal: TABLE_II.q_terminal,
    },
    horizons: [20, 60],
    dt: 0.05,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_input_scale_is_the_authors_propulsion_matrix() {
        // Thrusts t = A u / c (the authors' rows), wrench = K t: each unit input alone.
        let c = PAPER_ROTOR_CONSTANT;
        let a = [
            [-1.0, 1.0, 0.0, 1.0],
            [-1.0, -1.0, 0.0, -1.0],
            [1.0, 1.0, 0.0, -1.0],
            [1.0, -1.0, 0.0, 1.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
        ];
        let k = [
            [0.707, 0.707, -0.707, -0.707, 0.0, 0.0],
            [0.707, -0.707, 0.707, -0.707, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0, 1.0],
            [0.167, -0.167, -0.175, 0.175, 0.0, 0.0],
        ];
        for (i, scale) in PAPER_INPUT_SCALE.iter().enumerate() {
            let t: Vec<f64> = a.iter().map(|row| row[i] / c).collect();
            let wrench: Vec<f64> = k
                .iter()
                .map(|row| row.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>())
                .collect();
            assert!(
                (wrench[i].abs() - scale).abs() < 1e-9 * scale,
                "{i}: {wrench:?}"
            );
        }
        let r = table_ii_cost(InputUnits::Paper).r;
        assert!(
            (r[0] - 8.81e-5).abs() < 1e-7 && (r[3] - 7.53e-4).abs() < 1e-6,
            "{r:?}"
        );
    }
}
