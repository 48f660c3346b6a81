//! Which constraint cannot be met, when the QP at the iterate has no feasible point.
//!
//! The **elastic** QP is the infeasible one with every hard side of a general constraint and
//! every state bound made soft at the unit L1 price, its cost scaled down by
//! [`ELASTIC_COST_SCALE`] (it keeps the QP strictly convex and breaks ties) and the input
//! bounds left hard (a box on the inputs alone is always feasible). Its solution minimises the
//! sum of the violations the dynamics force, and the constraint with the largest violation
//! there, with its stage, is the one reported: where the linearised problem is infeasible, and
//! by how much at least. With a single contradiction (a pose out of reach, a depth the
//! vehicle cannot hold) it names it; with several it names the worst.

use nalgebra::SVector;

use super::constraints::ConstraintSet;
use crate::qp::{AnyQpSolver, OcpQp, QpRow, QpSolution, QpSolver, QpStatus, SlackPenalty};

/// The factor on the cost in the elastic QP.
pub const ELASTIC_COST_SCALE: f64 = 1e-6;

/// A constraint of the OCP, as a report names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ConstraintRef {
    /// General constraint `index` of `set` (its name: `Solver::constraint_name`).
    Row {
        /// The set.
        set: ConstraintSet,
        /// The index in the set.
        index: usize,
    },
    /// The lower bound of state component `index`.
    StateLower {
        /// The state component.
        index: usize,
    },
    /// The upper bound of state component `index`.
    StateUpper {
        /// The state component.
        index: usize,
    },
}

/// The constraint the linearised problem cannot meet.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Infeasibility {
    /// Which constraint.
    pub constraint: ConstraintRef,
    /// At which stage.
    pub stage: usize,
    /// Its violation at the elastic QP's solution (in the constraint's units): the least by
    /// which the linearised problem misses it when every other constraint gives way too.
    pub amount: f64,
}

/// Where a row of the elastic QP came from.
#[derive(Debug, Clone, Copy)]
enum Origin {
    /// General constraint `index`, and which of its sides (lower, upper) were hard.
    Row(usize, [bool; 2]),
    /// A state bound made a soft row.
    State(usize),
}

/// The elastic QP's memory (taken when a first diagnosis needs it).
pub(crate) struct Elastic<const NX: usize, const NU: usize> {
    qp: OcpQp<NX, NU>,
    sol: QpSolution<NX, NU>,
    origin: Vec<Vec<Origin>>,
}

impl<const NX: usize, const NU: usize> Elastic<NX, NU> {
    /// Memory for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            qp: OcpQp::new(n),
            sol: QpSolution::new(n),
            origin: vec![Vec::new(); n + 1],
        }
    }

    /// Whether `qp` has a constraint that can make it infeasible (a state bound or a general
    /// constraint).
    pub fn applies(qp: &OcpQp<NX, NU>) -> bool {
        let state = |lb: &SVector<f64, NX>, ub: &SVector<f64, NX>| {
            lb.iter().chain(ub.iter()).any(|b| b.is_finite())
        };
        qp.has_rows()
            || qp.stages[1..].iter().any(|s| state(&s.x_lb, &s.x_ub))
            || state(&qp.terminal.x_lb, &qp.terminal.x_ub)
    }

    /// The constraint `qp` (infeasible) misses most when every constraint may give way, solved
    /// by `backend`; `None` if the elastic QP fails or violates nothing (then the back end's
    /// verdict of infeasibility was not confirmed).
    pub fn diagnose(
        &mut self,
        qp: &OcpQp<NX, NU>,
        backend: &mut AnyQpSolver<NX, NU>,
    ) -> Option<Infeasibility> {
        let n = qp.horizon();
        let unit = SlackPenalty::new(1.0, 0.0);
        let e = &mut self.qp;
        e.x0 = qp.x0;
        e.stages.clone_from_slice(&qp.stages);
        e.terminal = qp.terminal.clone();
        for st in &mut e.stages {
            st.q *= ELASTIC_COST_SCALE;
            st.s *= ELASTIC_COST_SCALE;
            st.r *= ELASTIC_COST_SCALE;
            st.qv *= ELASTIC_COST_SCALE;
            st.rv *= ELASTIC_COST_SCALE;
        }
        e.terminal.q *= ELASTIC_COST_SCALE;
        e.terminal.qv *= ELASTIC_COST_SCALE;
        for k in 0..=n {
            let (rows, origin) = (&mut e.rows[k], &mut self.origin[k]);
            rows.clear();
            origin.clear();
            for (i, row) in qp.rows[k].iter().enumerate() {
                let hard = [row.soft_lb.is_none(), row.soft_ub.is_none()];
                let scaled = |p: Option<SlackPenalty>| {
                    Some(p.map_or(unit, |p| {
                        SlackPenalty::new(p.l1 * ELASTIC_COST_SCALE, p.l2 * ELASTIC_COST_SCALE)
                    }))
                };
                let mut r = *row;
                r.soft_lb = scaled(row.soft_lb);
                r.soft_ub = scaled(row.soft_ub);
                rows.push(r);
                origin.push(Origin::Row(i, hard));
            }
            if k == 0 {
                continue;
            }
            let (lb, ub) = if k < n {
                let st = &mut e.stages[k];
                (&mut st.x_lb, &mut st.x_ub)
            } else {
                (&mut e.terminal.x_lb, &mut e.terminal.x_ub)
            };
            for i in 0..NX {
                if lb[i].is_finite() || ub[i].is_finite() {
                    let c = SVector::<f64, NX>::from_fn(|j, _| f64::from(u8::from(i == j)));
                    rows.push(QpRow::new(c, SVector::zeros(), lb[i], ub[i]).soft(unit));
                    origin.push(Origin::State(i));
                    lb[i] = f64::NEG_INFINITY;
                    ub[i] = f64::INFINITY;
                }
            }
        }
        backend.set_warm_start(false, false);
        let info = backend.solve(&self.qp, &mut self.sol).ok()?;
        // A diagnosis, not a solution: an iterate at the iteration limit names the constraint
        // as well (the tolerances are the SQP's, tight for a cost scaled down).
        if !matches!(info.status, QpStatus::Solved | QpStatus::MaxIterations)
            || !self.sol.is_finite()
        {
            return None;
        }
        let mut worst: Option<Infeasibility> = None;
        for (k, (sols, origins)) in self.sol.rows.iter().zip(&self.origin).enumerate() {
            for (s, o) in sols.iter().zip(origins) {
                for (side, (amount, lower)) in [(s.slack_lb, true), (s.slack_ub, false)]
                    .into_iter()
                    .enumerate()
                {
                    let constraint = match *o {
                        Origin::Row(_, hard) if !hard[side] => continue,
                        Origin::Row(index, _) => ConstraintRef::Row {
                            set: if k == n {
                                ConstraintSet::Terminal
                            } else {
                                ConstraintSet::Path
                            },
                            index,
                        },
                        Origin::State(index) if lower => ConstraintRef::StateLower { index },
                        Origin::State(index) => ConstraintRef::StateUpper { index },
                    };
                    if amount > worst.map_or(0.0, |w| w.amount) {
                        worst = Some(Infeasibility {
                            constraint,
                            stage: k,
                            amount,
                        });
                    }
                }
            }
        }
        // Below the QP's tolerances a violation is rounding: the back end's verdict stands
        // unconfirmed.
        worst.filter(|w| w.amount > 1e-6)
    }
}
