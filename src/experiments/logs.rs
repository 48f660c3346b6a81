//! What a run leaves behind: CSV time series, `summary.json`, SVG figures, and the table printed
//! at the end.
//!
//! Lemniscate folder: `<controller>.csv` per controller (time, true state, reference, commanded
//! and allocated wrench, thrust commands and thrusts, allocation scale, disturbance, solve time,
//! failure flag, and for `ampc` / `mpc_eaob` the slots written into the solver and λ per DOF),
//! `summary.json`, and the figures of [`super::figures::lemniscate`]. Training folder (one per
//! case): `tracking.csv`, `identification.csv` (every estimator's slots and λ, the truth, the
//! observer's disturbance), `summary.json`, and the figures of [`super::figures::training`].

use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::Path;

use oc_bluerov2::bluerov2::Model;
use oc_runtime::model::Dynamics;

use super::controllers::EstimateLog;
use super::controllers::Estimator;
use super::training::{IdentificationLog, TrainingRun};
use super::{lemniscate, training, ControllerRun};

const STATE: [&str; 12] = [
    "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
];
const DOF: [&str; 4] = ["surge", "sway", "heave", "yaw"];

fn csv_header(extra: &[String]) -> String {
    let mut h: Vec<String> = vec!["t".into()];
    h.extend(STATE.iter().map(|s| s.to_string()));
    h.extend(["x_ref", "y_ref", "z_ref", "psi_ref"].map(String::from));
    h.extend(["X_cmd", "Y_cmd", "Z_cmd", "N_cmd"].map(String::from));
    h.extend(["X", "Y", "Z", "K", "M", "N"].map(String::from));
    h.extend((0..6).map(|i| format!("T{i}_cmd")));
    h.extend((0..6).map(|i| format!("T{i}")));
    h.extend(
        [
            "alloc_scale",
            "dist_x",
            "dist_y",
            "dist_z",
            "solve_ms",
            "solver_failed",
            "sensor_fault",
        ]
        .map(String::from),
    );
    h.extend(extra.iter().cloned());
    h.join(",")
}

fn push_row(out: &mut String, values: impl IntoIterator<Item = f64>) {
    let mut first = true;
    for v in values {
        if !first {
            out.push(',');
        }
        first = false;
        if v.is_finite() {
            let _ = write!(out, "{v}");
        }
    }
    out.push('\n');
}

/// The names of the slots the identification estimates (the CSVs' and tables' columns; the
/// obstacle slots after them describe the scene).
const IDENTIFIED: &[&str] = Model::PARAM_NAMES.split_at(oc_bluerov2::IDENTIFIED_SLOTS).0;

/// The closed-loop CSV of `r`, with the adaptive controller's slots and λ when it has them.
pub fn loop_csv(r: &ControllerRun) -> String {
    let log = &r.run.log;
    let est: &EstimateLog = &r.estimates;
    let with_est = est.params.len() == log.len() && !est.params.is_empty();
    let mut extra = Vec::new();
    if with_est {
        extra.extend(IDENTIFIED.iter().map(|s| s.to_string()));
        extra.extend(DOF.iter().map(|d| format!("lambda_{d}")));
    }
    let mut out = csv_header(&extra);
    out.push('\n');
    for k in 0..log.len() {
        let rf = &log.reference[k];
        let mut row: Vec<f64> = vec![log.t[k]];
        row.extend(log.state[k]);
        row.extend(rf.position);
        row.push(rf.psi);
        row.extend(log.wrench_cmd[k]);
        row.extend(log.wrench_alloc[k]);
        row.extend(log.thrust_cmd[k]);
        row.extend(log.thrust[k]);
        row.push(log.alloc_scale[k]);
        row.extend(log.disturbance_ned[k]);
        row.push(log.solve_ms[k]);
        row.push(if log.solver_failed[k] { 1.0 } else { 0.0 });
        row.push(f64::from(log.sensor_fault[k]));
        if with_est {
            row.extend(&est.params[k][..oc_bluerov2::IDENTIFIED_SLOTS]);
            row.extend(est.lambda[k]);
        }
        push_row(&mut out, row);
    }
    out
}

fn write(dir: &Path, name: &str, contents: &str) -> io::Result<()> {
    crate::files::write_atomic(&dir.join(name), contents.as_bytes())
}

fn json<T: serde::Serialize>(v: &T) -> io::Result<String> {
    serde_json::to_string_pretty(v).map_err(io::Error::other)
}

/// Writes the lemniscate folder.
pub fn write_lemniscate(
    dir: &Path,
    summary: &lemniscate::Summary,
    runs: &[ControllerRun],
) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    for r in runs {
        write(dir, &format!("{}.csv", r.kind.name()), &loop_csv(r))?;
    }
    write(dir, "summary.json", &json(summary)?)?;
    for (name, fig) in super::figures::lemniscate(runs) {
        write(dir, name, &fig.render())?;
    }
    if let Some(o) = &summary.setup.obstacles {
        write(
            dir,
            "obstacles.svg",
            &super::figures::obstacles(runs, o).render(),
        )?;
    }
    Ok(())
}

/// Writes one scenario of `oc sim faults`: `<controller>.csv` per run and `errors.svg`.
pub fn write_fault_runs(dir: &Path, scenario: &str, runs: &[ControllerRun]) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    for r in runs {
        write(dir, &format!("{}.csv", r.kind.name()), &loop_csv(r))?;
    }
    let fig = super::figures::fault_errors(runs, &format!("tracking errors, faults: {scenario}"));
    write(dir, "errors.svg", &fig.render())
}

/// Writes the summary of `oc sim faults`: `faults.csv` and `summary.json`.
pub fn write_faults(dir: &Path, summary: &super::faults::Summary) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    write(dir, "faults.csv", &super::faults::csv(summary))?;
    write(dir, "summary.json", &json(summary)?)
}

/// The lemniscate table.
pub fn lemniscate_table(s: &lemniscate::Summary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nlemniscate, {}, N = {}, {}, {:.0} s",
        s.setup.describe(),
        s.horizon,
        s.solve_mode,
        s.duration_s
    );
    let _ = writeln!(
        out,
        "{:<9} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>8} {:>9} {:>9}",
        "ctrl",
        "rmse_pos_m",
        "rmse_yaw",
        "max_err_m",
        "solve_med",
        "solve_p99",
        "solve_max",
        "failures",
        "fallback",
        "max_pitch"
    );
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    for (name, c) in &s.controllers {
        let m = &c.metrics;
        let _ = writeln!(
            out,
            "{:<9} {:>10.4} {:>10.4} {:>10.4} {:>9} {:>9} {:>9} {:>8} {:>9} {:>8.1}°",
            name,
            m.rmse_position_m,
            m.rmse_yaw_rad,
            m.max_position_error_m,
            ms(m.solve_ms_median),
            ms(m.solve_ms_p99),
            ms(m.solve_ms_max),
            m.solver_failures,
            c.fallbacks.map_or("-".into(), |b| format!(
                "{}+{}",
                b.shifted_plan, b.safe_input
            )),
            c.max_abs_pitch_deg
        );
        if let Some(o) = &c.obstacles {
            let _ = writeln!(
                out,
                "    obstacles: min clearance {:.3} m at t = {:.1} s, margin short by {:.3} m \
                 (planned slack at most {:.3} m)",
                o.min_clearance_m,
                o.min_clearance_t_s,
                o.max_margin_violation_m,
                o.max_planned_slack_m
            );
        }
        for d in &c.degradations {
            let _ = writeln!(
                out,
                "    degraded at t = {:.2} s: lost the {} ({})",
                d.t, d.lost, d.error
            );
        }
    }
    out.push_str(
        "(yaw in rad, solve times in ms per control period; fallback = periods of the shifted \
         plan + of the safe input)\n",
    );
    out
}

/// The identification CSV: time, both estimators' slots, λ per DOF, the truth and `ŵ`.
pub fn identification_csv(log: &IdentificationLog) -> String {
    let mut h: Vec<String> = vec!["t".into()];
    for e in Estimator::ALL.map(Estimator::name) {
        h.extend(IDENTIFIED.iter().map(|s| format!("{e}.{s}")));
        h.extend(DOF.iter().map(|d| format!("{e}.lambda_{d}")));
    }
    h.extend(IDENTIFIED.iter().map(|s| format!("truth.{s}")));
    h.extend(DOF.iter().map(|d| format!("w_hat_{d}")));
    let mut out = h.join(",");
    out.push('\n');
    for k in 0..log.t.len() {
        let mut row = vec![log.t[k]];
        for e in 0..Estimator::ALL.len() {
            row.extend(&log.theta[e][k][..oc_bluerov2::IDENTIFIED_SLOTS]);
            row.extend(log.lambda[e][k]);
        }
        row.extend(&log.truth[k][..oc_bluerov2::IDENTIFIED_SLOTS]);
        row.extend(log.disturbance[k]);
        push_row(&mut out, row);
    }
    out
}

/// Writes the training folder.
pub fn write_training(
    dir: &Path,
    summary: &training::Summary,
    run: &TrainingRun,
) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    write(dir, "tracking.csv", &loop_csv(&run.run))?;
    write(
        dir,
        "identification.csv",
        &identification_csv(&run.identification),
    )?;
    write(dir, "summary.json", &json(summary)?)?;
    let d = summary.setup.disturbance_n;
    let title = if d == 0.0 {
        "Training without disturbance (Fig. 3)".to_string()
    } else if d == 5.0 {
        "Training with 5 N along NED x, y, z (Fig. 4)".to_string()
    } else {
        format!("Training with {} N along NED x, y, z", super::short(d))
    };
    for (name, fig) in super::figures::training(run, &title) {
        write(dir, name, &fig.render())?;
    }
    Ok(())
}

/// The training table: per slot, the truth and each estimator's estimate at the end of the
/// slot's window, and at the end of the run; then the mean errors and spreads.
pub fn training_table(s: &training::Summary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\ntraining, {}, {:.0} s: estimates at the end of each DOF's window | at the end of the run",
        s.setup.describe(),
        s.duration_s,
    );
    let ests: Vec<(&str, &training::EstimatorSummary)> = Estimator::ALL
        .iter()
        .filter_map(|e| s.estimators.get(e.name()).map(|v| (e.name(), v)))
        .collect();
    let mut head = format!("{:<8} {:>8}", "slot", "truth");
    for (n, _) in &ests {
        head += &format!(" {n:>14}");
    }
    head += " |";
    for (n, _) in &ests {
        head += &format!(" {n:>14}");
    }
    let _ = writeln!(out, "{head}");
    for name in IDENTIFIED {
        let Some(first) = ests.first().and_then(|(_, v)| v.params.get(name)) else {
            continue;
        };
        let mut line = format!("{:<8} {:>8.3}", name, first.window_truth);
        for (_, v) in &ests {
            let p = &v.params[name];
            line += &format!(" {:>14.3}", p.window_estimate);
        }
        line += " |";
        for (_, v) in &ests {
            let p = &v.params[name];
            line += &format!(" {:>14.3}", p.final_estimate);
        }
        let _ = writeln!(out, "{line}");
    }
    for (n, v) in &ests {
        let _ = writeln!(
            out,
            "{n:<15} mean relative error: end of the windows {:.3}, end of the run {:.3}; mean relative spread {:.4}; λ at the end of the windows {:.2?}",
            v.mean_window_relative_error, v.mean_relative_error, v.mean_relative_spread, v.final_lambda
        );
    }
    let _ = writeln!(
        out,
        "tracking position RMSE {:.4} m",
        s.tracking_rmse_position_m
    );
    out
}
