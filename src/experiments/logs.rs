//! What a run leaves behind: CSV time series, `summary.json`, SVG figures, and the table printed
//! at the end.
//!
//! Lemniscate folder: `<controller>.csv` per controller (time, true state, reference, commanded
//! and allocated wrench, thrust commands and thrusts, allocation scale, disturbance, solve time,
//! failure flag, and for `ampc` / `mpc_eaob` the slots written into the solver and λ per DOF),
//! `summary.json`, `path_3d.svg`, `path_xy.svg`, `errors.svg`, `inputs.svg`, `estimates.svg`.
//! Training folder: `tracking.csv`, `identification.csv` (both estimators' slots, λ, the truth,
//! the observer's disturbance), `summary.json`, `estimates.svg`, `lambda.svg`, `path_3d.svg`.

use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::Path;

use generated::bluerov2::{Model, NP};
use oc_runtime::model::Dynamics;
use oc_runtime::sim::SimLog;

use super::controllers::EstimateLog;
use super::controllers::Estimator;
use super::svg::{oblique, Figure, Panel, Series, PALETTE};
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

/// The closed-loop CSV of `r`, with the adaptive controller's slots and λ when it has them.
pub fn loop_csv(r: &ControllerRun) -> String {
    let log = &r.run.log;
    let est: &EstimateLog = &r.estimates;
    let with_est = est.params.len() == log.len() && !est.params.is_empty();
    let mut extra = Vec::new();
    if with_est {
        extra.extend(Model::PARAM_NAMES.iter().map(|s| s.to_string()));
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
        if with_est {
            row.extend(est.params[k]);
            row.extend(est.lambda[k]);
        }
        push_row(&mut out, row);
    }
    out
}

fn write(dir: &Path, name: &str, contents: &str) -> io::Result<()> {
    fs::write(dir.join(name), contents)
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
    for (name, fig) in lemniscate_figures(runs) {
        write(dir, name, &fig.render())?;
    }
    Ok(())
}

fn color(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

fn time_series(r: &ControllerRun, f: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    (0..r.run.log.len())
        .map(|k| (r.run.log.t[k], f(k)))
        .collect()
}

/// A panel over time with one line per run of `f(log, period)`.
fn time_panel(
    title: &str,
    y_label: &str,
    runs: &[ControllerRun],
    f: impl Fn(&SimLog, usize) -> f64,
) -> Panel {
    let series = runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            Series::line(
                r.kind.name(),
                color(i),
                time_series(r, |k| f(&r.run.log, k)),
            )
        })
        .collect();
    Panel {
        title: title.into(),
        x_label: "t (s)".into(),
        y_label: y_label.into(),
        series,
        ..Panel::default()
    }
}

/// The lemniscate's figures: paths (3-D and top view), errors, inputs, estimates.
pub fn lemniscate_figures(runs: &[ControllerRun]) -> Vec<(&'static str, Figure)> {
    let mut figs = Vec::new();
    let Some(first) = runs.first() else {
        return figs;
    };
    // The reference and every run's path through one projection of NED positions.
    let path = |title: &str,
                panel: &str,
                labels: (&str, &str),
                size,
                f: &dyn Fn(&[f64; 3]) -> (f64, f64)| {
        let mut fig = Figure::new(title, 1);
        fig.panel_size = size;
        let reference = first.run.log.reference.iter().map(|r| f(&r.position));
        let mut series = vec![Series::dashed("reference", "#777777", reference.collect())];
        for (i, r) in runs.iter().enumerate() {
            let pts = r.run.log.state.iter().map(|x| f(&[x[0], x[1], x[2]]));
            series.push(Series::line(r.kind.name(), color(i), pts.collect()));
        }
        fig.panels.push(Panel {
            title: panel.into(),
            x_label: labels.0.into(),
            y_label: labels.1.into(),
            equal_aspect: true,
            series,
            ..Panel::default()
        });
        fig
    };
    figs.push((
        "path_3d.svg",
        path(
            "Lemniscate: path (oblique 3-D view, NED)",
            "east → right, down ↓, north into the page",
            ("projected east (m)", "projected up (m)"),
            (720.0, 520.0),
            &oblique,
        ),
    ));
    figs.push((
        "path_xy.svg",
        path(
            "Lemniscate: top view",
            "north x against east y",
            ("east y (m)", "north x (m)"),
            (720.0, 460.0),
            &|p| (p[1], p[0]),
        ),
    ));

    // Errors.
    let mut err = Figure::new("Lemniscate: tracking errors", 2);
    err.panels = vec![
        time_panel("position error ‖p − p_ref‖", "m", runs, |l, k| {
            l.position_error(k)
        }),
        time_panel("yaw error ψ − ψ_ref", "deg", runs, |l, k| {
            l.yaw_error(k).to_degrees()
        }),
        time_panel("depth error z − z_ref", "m", runs, |l, k| {
            l.state[k][2] - l.reference[k].position[2]
        }),
        time_panel(
            "pitch θ (the frame pitches under surge thrust)",
            "deg",
            runs,
            |l, k| l.state[k][4].to_degrees(),
        ),
    ];
    figs.push(("errors.svg", err));

    // Inputs.
    let mut inputs = Figure::new("Lemniscate: commanded wrench", 2);
    for (j, (dof, unit)) in DOF.iter().zip(["N", "N", "N", "N m"]).enumerate() {
        inputs
            .panels
            .push(time_panel(dof, unit, runs, |l, k| l.wrench_cmd[k][j]));
    }
    figs.push(("inputs.svg", inputs));

    // Estimates of the adaptive controllers, with the oracle's truth for the hydrodynamics.
    let adaptive: Vec<(usize, &ControllerRun)> = runs
        .iter()
        .enumerate()
        .filter(|(_, r)| r.estimates.params.len() == r.run.log.len() && !r.run.log.is_empty())
        .collect();
    if !adaptive.is_empty() {
        let truth = super::truth::hydrodynamics();
        let mut est = Figure::new("Lemniscate: parameter slots written into the MPC", 4);
        est.panel_size = (340.0, 230.0);
        for s in 0..NP {
            let mut p = Panel {
                title: Model::PARAM_NAMES[s].into(),
                x_label: "t (s)".into(),
                ..Panel::default()
            };
            for &(i, r) in &adaptive {
                p.series.push(Series::line(
                    r.kind.name(),
                    color(i),
                    time_series(r, |k| r.estimates.params[k][s]),
                ));
            }
            if s % 4 != 3 {
                let t_end = first.run.log.t.last().copied().unwrap_or(0.0);
                p.series.push(Series::dashed(
                    "truth",
                    "#777777",
                    vec![(0.0, truth[s]), (t_end, truth[s])],
                ));
            }
            est.panels.push(p);
        }
        figs.push(("estimates.svg", est));
    }
    figs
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
        "{:<9} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>8} {:>9}",
        "ctrl",
        "rmse_pos_m",
        "rmse_yaw",
        "max_err_m",
        "solve_med",
        "solve_p99",
        "solve_max",
        "failures",
        "max_pitch"
    );
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    for (name, c) in &s.controllers {
        let m = &c.metrics;
        let _ = writeln!(
            out,
            "{:<9} {:>10.4} {:>10.4} {:>10.4} {:>9} {:>9} {:>9} {:>8} {:>8.1}°",
            name,
            m.rmse_position_m,
            m.rmse_yaw_rad,
            m.max_position_error_m,
            ms(m.solve_ms_median),
            ms(m.solve_ms_p99),
            ms(m.solve_ms_max),
            m.solver_failures,
            c.max_abs_pitch_deg
        );
    }
    out.push_str("(yaw in rad, solve times in ms per control period)\n");
    out
}

/// The identification CSV: time, both estimators' slots, λ per DOF, the truth and `ŵ`.
pub fn identification_csv(log: &IdentificationLog) -> String {
    let mut h: Vec<String> = vec!["t".into()];
    for e in Estimator::ALL.map(Estimator::name) {
        h.extend(Model::PARAM_NAMES.iter().map(|s| format!("{e}.{s}")));
        h.extend(DOF.iter().map(|d| format!("{e}.lambda_{d}")));
    }
    h.extend(Model::PARAM_NAMES.iter().map(|s| format!("truth.{s}")));
    h.extend(DOF.iter().map(|d| format!("w_hat_{d}")));
    let mut out = h.join(",");
    out.push('\n');
    for k in 0..log.t.len() {
        let mut row = vec![log.t[k]];
        for e in 0..Estimator::ALL.len() {
            row.extend(log.theta[e][k]);
            row.extend(log.lambda[e][k]);
        }
        row.extend(log.truth[k]);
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
    for (name, fig) in training_figures(run) {
        write(dir, name, &fig.render())?;
    }
    Ok(())
}

/// The training figures: estimates against the truth, λ, the path.
pub fn training_figures(run: &TrainingRun) -> Vec<(&'static str, Figure)> {
    let log = &run.identification;
    let series = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..log.t.len()).map(|k| (log.t[k], f(k))).collect()
    };
    let names = Estimator::ALL.map(Estimator::label);
    let mut est = Figure::new(
        "Training: estimates (surge 0–10 s, sway 10–20 s, heave 20–30 s, yaw 30–40 s)",
        4,
    );
    est.panel_size = (340.0, 230.0);
    for s in 0..NP {
        let mut p = Panel {
            title: Model::PARAM_NAMES[s].into(),
            x_label: "t (s)".into(),
            ..Panel::default()
        };
        for (e, name) in names.iter().enumerate() {
            p.series.push(Series::line(
                *name,
                color(e),
                series(&|k| log.theta[e][k][s]),
            ));
        }
        p.series.push(Series::dashed(
            "truth",
            "#444444",
            series(&|k| log.truth[k][s]),
        ));
        est.panels.push(p);
    }
    let mut lambda = Figure::new("Training: forgetting factor λ per DOF", 2);
    for (g, dof) in DOF.iter().enumerate() {
        let mut p = Panel {
            title: (*dof).into(),
            x_label: "t (s)".into(),
            y_label: "λ".into(),
            ..Panel::default()
        };
        for (e, name) in names.iter().enumerate() {
            p.series.push(Series::line(
                *name,
                color(e),
                series(&|k| log.lambda[e][k][g]),
            ));
        }
        lambda.panels.push(p);
    }
    let mut path = Figure::new("Training: path (oblique 3-D view, NED)", 1);
    path.panel_size = (620.0, 460.0);
    let l = &run.run.run.log;
    path.panels.push(Panel {
        title: "east → right, down ↓, north into the page".into(),
        x_label: "projected east (m)".into(),
        y_label: "projected up (m)".into(),
        equal_aspect: true,
        series: vec![
            Series::dashed(
                "reference",
                "#777777",
                l.reference.iter().map(|r| oblique(&r.position)).collect(),
            ),
            Series::line(
                "mpc",
                color(0),
                l.state
                    .iter()
                    .map(|x| oblique(&[x[0], x[1], x[2]]))
                    .collect(),
            ),
        ],
        ..Panel::default()
    });
    vec![
        ("estimates.svg", est),
        ("lambda.svg", lambda),
        ("path_3d.svg", path),
    ]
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
    for name in Model::PARAM_NAMES {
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
