//! The figures of the experiments, laid out like the paper's: Fig. 5 for the lemniscate (3-D
//! path of every controller against the reference, tracking states, errors, inputs) and
//! Figs. 3–4 for training (each identified slot of each estimator against the plant's truth, the
//! paper's "benchmark" lines, and λ over time). Drawn by [`super::plots`].

use oc_bluerov2::bluerov2::Model;
use oc_bluerov2::SimLog;
use oc_runtime::model::Dynamics;

use super::controllers::{Estimator, Kind};
use super::plots::{Content, Figure, Panel, Series, Series3, PALETTE};
use super::training::TrainingRun;
use super::ControllerRun;

const DOF: [&str; 4] = ["surge X", "sway Y", "heave Z", "yaw N"];
const REFERENCE: &str = "#777777";
const TRUTH: &str = "#222222";

/// One colour per controller in every figure (Okabe–Ito): the adaptive MPC vermillion, the
/// oracle black, the PIDs in light tones.
fn kind_color(kind: Kind) -> &'static str {
    match kind {
        Kind::Pid => "#999999",
        Kind::PidTuned => "#E69F00",
        Kind::Mpc => "#0072B2",
        Kind::MpcEaob => "#009E73",
        Kind::Ampc => "#D55E00",
        Kind::Oracle => "#000000",
    }
}

fn color(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

fn time_series(r: &ControllerRun, f: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    (0..r.run.log.len())
        .map(|k| (r.run.log.t[k], f(k)))
        .collect()
}

/// The line of run `r` over time, `f(period)`, in its controller's name and colour.
fn controller_line(r: &ControllerRun, f: impl Fn(usize) -> f64) -> Series {
    Series::line(r.kind.name(), kind_color(r.kind), time_series(r, f))
}

/// A quantity of a log at a period (a state, a reference, an estimate).
type LogSignal<'a> = &'a dyn Fn(&SimLog, usize) -> f64;

/// A panel over time with one line per run of `f(log, period)`, and the reference `g` (dashed)
/// if given.
fn time_panel(
    title: &str,
    y_label: &str,
    runs: &[ControllerRun],
    f: impl Fn(&SimLog, usize) -> f64,
    reference: Option<LogSignal>,
) -> Panel {
    let mut series: Vec<Series> = runs
        .iter()
        .map(|r| controller_line(r, |k| f(&r.run.log, k)))
        .collect();
    if let (Some(g), Some(first)) = (reference, runs.first()) {
        series.push(Series::dashed(
            "reference",
            REFERENCE,
            time_series(first, |k| g(&first.run.log, k)),
        ));
    }
    Panel {
        title: title.into(),
        x_label: "t (s)".into(),
        y_label: y_label.into(),
        series,
        ..Panel::default()
    }
}

/// Tracking errors of every run: x, y, z, ψ, ‖p − p_ref‖ and pitch.
fn errors(runs: &[ControllerRun], title: &str) -> Figure {
    let all: Vec<&ControllerRun> = runs.iter().collect();
    errors_of(&all, title)
}

/// Tracking errors of the MPC variants of `runs` (the PIDs' metres of error would hide them),
/// for the fault scenarios.
pub fn fault_errors(runs: &[ControllerRun], title: &str) -> Figure {
    let shown: Vec<&ControllerRun> = runs.iter().filter(|r| !r.kind.is_pid()).collect();
    errors_of(&shown, title)
}

/// Tracking errors of `shown`.
fn errors_of(shown: &[&ControllerRun], title: &str) -> Figure {
    let panel = |name: &str, unit: &str, f: &dyn Fn(&SimLog, usize) -> f64| {
        let series = shown
            .iter()
            .map(|r| controller_line(r, |k| f(&r.run.log, k)))
            .collect();
        Panel {
            title: name.into(),
            x_label: "t (s)".into(),
            y_label: unit.into(),
            series,
            ..Panel::default()
        }
    };
    let err = |i: usize| move |l: &SimLog, k: usize| l.state[k][i] - l.reference[k].position[i];
    Figure::grid(
        title,
        2,
        vec![
            panel("x − x_ref", "m", &err(0)),
            panel("y − y_ref", "m", &err(1)),
            panel("z − z_ref", "m", &err(2)),
            panel("ψ − ψ_ref", "deg", &|l, k| l.yaw_error(k).to_degrees()),
            panel("position error ‖p − p_ref‖", "m", &|l, k| {
                l.position_error(k)
            }),
            panel("pitch θ", "deg", &|l, k| l.state[k][4].to_degrees()),
        ],
    )
}

/// The reference of `run` seen from above (east against north), dashed.
fn top_view_reference(run: &ControllerRun) -> Series {
    let points = run.run.log.reference.iter();
    Series::dashed(
        "reference",
        REFERENCE,
        points.map(|r| (r.position[1], r.position[0])).collect(),
    )
}

/// The lemniscate's figures (Fig. 5): `path_3d.svg`, `path_xy.svg`, `states.svg`,
/// `errors.svg`, `errors_mpc.svg` (without the PIDs), `inputs.svg`, and `estimates.svg` when an
/// adaptive controller ran.
pub fn lemniscate(runs: &[ControllerRun]) -> Vec<(&'static str, Figure)> {
    let mut figs = Vec::new();
    let Some(first) = runs.first() else {
        return figs;
    };
    let reference3: Vec<[f64; 3]> = first.run.log.reference.iter().map(|r| r.position).collect();
    let mut paths = vec![Series3 {
        name: "reference".into(),
        color: REFERENCE.into(),
        dashed: true,
        points: reference3,
    }];
    for r in runs {
        paths.push(Series3 {
            name: r.kind.name().into(),
            color: kind_color(r.kind).into(),
            dashed: false,
            points: r.run.log.state.iter().map(|x| [x[0], x[1], x[2]]).collect(),
        });
    }
    figs.push((
        "path_3d.svg",
        Figure {
            title: "Lemniscate: 3-D path of every controller against the reference".into(),
            content: Content::Path3d(paths),
            panel_size: (820, 620),
        },
    ));

    let mut top = vec![top_view_reference(first)];
    for r in runs {
        top.push(Series::line(
            r.kind.name(),
            kind_color(r.kind),
            r.run.log.state.iter().map(|x| (x[1], x[0])).collect(),
        ));
    }
    let mut xy = Figure::grid(
        "Lemniscate: top view",
        1,
        vec![Panel {
            title: "north x against east y".into(),
            x_label: "east y (m)".into(),
            y_label: "north x (m)".into(),
            series: top,
            equal_aspect: true,
        }],
    );
    xy.panel_size = (760, 480);
    figs.push(("path_xy.svg", xy));

    let pos = |i: usize| move |l: &SimLog, k: usize| l.state[k][i];
    let pos_ref = |i: usize| move |l: &SimLog, k: usize| l.reference[k].position[i];
    let states = Figure::grid(
        "Lemniscate: tracking states",
        2,
        vec![
            time_panel("north x", "m", runs, pos(0), Some(&pos_ref(0))),
            time_panel("east y", "m", runs, pos(1), Some(&pos_ref(1))),
            time_panel("depth z", "m", runs, pos(2), Some(&pos_ref(2))),
            time_panel(
                "yaw ψ",
                "deg",
                runs,
                |l, k| l.state[k][5].to_degrees(),
                Some(&|l: &SimLog, k| l.reference[k].psi.to_degrees()),
            ),
        ],
    );
    figs.push(("states.svg", states));

    figs.push(("errors.svg", errors(runs, "Lemniscate: tracking errors")));
    // The same without the PIDs, whose errors set the scale of the first.
    let only_mpc: Vec<&ControllerRun> = runs.iter().filter(|r| !r.kind.is_pid()).collect();
    if !only_mpc.is_empty() && only_mpc.len() < runs.len() {
        figs.push((
            "errors_mpc.svg",
            errors_of(&only_mpc, "Lemniscate: tracking errors of the MPC variants"),
        ));
    }

    let inputs = Figure::grid(
        "Lemniscate: commanded wrench",
        2,
        DOF.iter()
            .zip(["N", "N", "N", "N m"])
            .enumerate()
            .map(|(j, (dof, unit))| time_panel(dof, unit, runs, |l, k| l.wrench_cmd[k][j], None))
            .collect(),
    );
    figs.push(("inputs.svg", inputs));

    // Slots of the adaptive controllers, with the plant's truth for the hydrodynamics.
    let adaptive: Vec<&ControllerRun> = runs
        .iter()
        .filter(|r| r.estimates.params.len() == r.run.log.len() && !r.run.log.is_empty())
        .collect();
    if !adaptive.is_empty() {
        let truth = super::truth::hydrodynamics();
        let t_end = first.run.log.t.last().copied().unwrap_or(0.0);
        let panels = (0..oc_bluerov2::IDENTIFIED_SLOTS)
            .map(|s| {
                let mut p = Panel {
                    title: Model::PARAM_NAMES[s].into(),
                    x_label: "t (s)".into(),
                    ..Panel::default()
                };
                for r in &adaptive {
                    p.series
                        .push(controller_line(r, |k| r.estimates.params[k][s]));
                }
                if s % 4 != 3 {
                    p.series.push(Series::dashed(
                        "truth",
                        TRUTH,
                        vec![(0.0, truth[s]), (t_end, truth[s])],
                    ));
                }
                p
            })
            .collect();
        let mut est = Figure::grid(
            "Lemniscate: parameter slots written into the MPC",
            4,
            panels,
        );
        est.panel_size = (340, 230);
        figs.push(("estimates.svg", est));
    }
    figs
}

/// The training figures (Figs. 3–4): `estimates.svg` (every slot of every estimator against the
/// truth) and `lambda.svg` (λ per DOF and estimator).
pub fn training(run: &TrainingRun, title: &str) -> Vec<(&'static str, Figure)> {
    let log = &run.identification;
    let series = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        (0..log.t.len()).map(|k| (log.t[k], f(k))).collect()
    };
    let est_panels = (0..oc_bluerov2::IDENTIFIED_SLOTS)
        .map(|s| {
            let mut p = Panel {
                title: Model::PARAM_NAMES[s].into(),
                x_label: "t (s)".into(),
                ..Panel::default()
            };
            for (e, est) in Estimator::ALL.iter().enumerate() {
                p.series.push(Series::line(
                    est.label(),
                    color(e),
                    series(&|k| log.theta[e][k][s]),
                ));
            }
            p.series.push(Series::dashed(
                "truth (plant)",
                TRUTH,
                series(&|k| log.truth[k][s]),
            ));
            p
        })
        .collect();
    let mut est = Figure::grid(
        format!(
            "{title}: identified slots (surge 0–10 s, sway 10–20 s, heave 20–30 s, yaw 30–40 s)"
        ),
        4,
        est_panels,
    );
    est.panel_size = (360, 240);
    let lambda_panels = DOF
        .iter()
        .enumerate()
        .map(|(g, dof)| {
            let mut p = Panel {
                title: (*dof).into(),
                x_label: "t (s)".into(),
                y_label: "λ".into(),
                ..Panel::default()
            };
            for (e, est) in Estimator::ALL.iter().enumerate() {
                p.series.push(Series::line(
                    est.label(),
                    color(e),
                    series(&|k| log.lambda[e][k][g]),
                ));
            }
            p
        })
        .collect();
    let lambda = Figure::grid(
        format!("{title}: forgetting factor λ per DOF"),
        2,
        lambda_panels,
    );
    vec![("estimates.svg", est), ("lambda.svg", lambda)]
}

/// `obstacles.svg`: the top view of every path around the cylinders (solid: the cylinder,
/// dashed: the margin the MPCs keep) and each run's clearance from the nearest surface over
/// time, against the margin.
pub fn obstacles(runs: &[ControllerRun], o: &oc_bluerov2::constraints::Obstacles) -> Figure {
    let circle = |c: &oc_bluerov2::constraints::Cylinder, r: f64| -> Vec<(f64, f64)> {
        (0..=72)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / 72.0;
                (c.y + r * a.sin(), c.x + r * a.cos())
            })
            .collect()
    };
    let mut top: Vec<Series> = runs.first().map(top_view_reference).into_iter().collect();
    for (i, c) in o.cylinders.iter().enumerate() {
        let (name, margin) = if i == 0 {
            ("obstacle", "margin")
        } else {
            ("", "")
        };
        top.push(Series::line(name, TRUTH, circle(c, c.radius)));
        top.push(Series::dashed(
            margin,
            TRUTH,
            circle(c, c.radius + o.margin),
        ));
    }
    for r in runs {
        top.push(Series::line(
            r.kind.name(),
            kind_color(r.kind),
            r.run.log.state.iter().map(|x| (x[1], x[0])).collect(),
        ));
    }
    let mut clearance: Vec<Series> = runs
        .iter()
        .map(|r| {
            controller_line(r, |k| {
                o.clearance(r.run.log.state[k][0], r.run.log.state[k][1])
            })
        })
        .collect();
    if let Some(first) = runs.first() {
        clearance.push(Series::dashed(
            "margin",
            TRUTH,
            time_series(first, |_| o.margin),
        ));
        clearance.push(Series::line("surface", TRUTH, time_series(first, |_| 0.0)));
    }
    let mut fig = Figure::grid(
        "Lemniscate with obstacles: paths and clearance",
        1,
        vec![
            Panel {
                title: "north x against east y".into(),
                x_label: "east y (m)".into(),
                y_label: "north x (m)".into(),
                series: top,
                equal_aspect: true,
            },
            Panel {
                title: "clearance from the nearest cylinder's surface".into(),
                x_label: "t (s)".into(),
                y_label: "m".into(),
                series: clearance,
                ..Panel::default()
            },
        ],
    );
    fig.panel_size = (760, 420);
    fig
}
