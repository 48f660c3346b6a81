//! The paper's experiments through the `oc` program, as a user runs them: the outcomes they
//! must reach, the files a run leaves, and errors for bad options.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn oc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_oc"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("oc-sim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_json(args: &[&str]) -> Value {
    let out = oc().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "oc {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn rmse(summary: &Value, name: &str) -> f64 {
    summary["controllers"][name]["rmse_position_m"]
        .as_f64()
        .unwrap_or_else(|| panic!("no rmse_position_m for {name}: {summary}"))
}

/// `oc` without arguments is the lemniscate with every controller: it writes its folder under
/// the working directory, and the outcomes are the paper's: adaptive MPC close to the oracle and
/// ahead of MPC + EAOB, standard MPC and both PIDs; no MPC solve fails, and no MPC variant pitches
/// the vehicle beyond 6°. The solvers were built with Table II (read back from the summary).
#[test]
fn oc_without_arguments_runs_the_lemniscate_and_adaptive_mpc_wins() {
    let dir = scratch("default");
    let out = oc().current_dir(&dir).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    let all = ["pid", "pid_tuned", "mpc", "ampc", "mpc_eaob", "oracle"];
    for name in all {
        assert!(table.contains(name), "table lacks {name}:\n{table}");
    }
    let run = dir.join("runs/lemniscate");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scenario"], "lemniscate");
    assert_eq!(s["disturbance_n"], 10.0);
    let (pid, tuned, mpc, ampc, eaob, oracle) = (
        rmse(&s, "pid"),
        rmse(&s, "pid_tuned"),
        rmse(&s, "mpc"),
        rmse(&s, "ampc"),
        rmse(&s, "mpc_eaob"),
        rmse(&s, "oracle"),
    );
    println!(
        "lemniscate position RMSE: pid {pid:.4}, pid_tuned {tuned:.4}, mpc {mpc:.4}, ampc {ampc:.4}, mpc_eaob {eaob:.4}, oracle {oracle:.4} m"
    );
    assert!(
        (ampc - oracle).abs() <= 0.2 * oracle,
        "ampc {ampc} vs oracle {oracle}"
    );
    assert!(ampc < eaob, "ampc {ampc} vs mpc_eaob {eaob}");
    assert!(eaob < mpc, "mpc_eaob {eaob} vs mpc {mpc}");
    assert!(mpc < tuned, "mpc {mpc} vs pid_tuned {tuned}");
    assert!(tuned < pid, "pid_tuned {tuned} vs pid {pid}");
    assert!(tuned < 0.3, "the tuned PID tracks the figure: {tuned}");
    for name in ["mpc", "ampc", "mpc_eaob", "oracle"] {
        let c = &s["controllers"][name];
        // Every solve usable (one RTI QP of mpc_eaob used to swing an input from bound to bound
        // until the iteration limit; the interior point's proximal term `NEWTON_PROX` ended it).
        let failures = c["solver_failures"].as_u64().unwrap();
        assert_eq!(failures, 0, "{name}: {failures} solver failures: {c}");
        assert!(c["solve_ms_median"].as_f64().unwrap() > 0.0);
        assert!(c["solve_ms_p99"].as_f64().unwrap() >= c["solve_ms_median"].as_f64().unwrap());
        let pitch = c["max_abs_pitch_deg"].as_f64().unwrap();
        assert!(pitch <= 6.0, "{name} pitches to {pitch} deg");
        // Table II: N = 60 at 0.05 s, Q, Q_N = Q, and R = diag(1, 1, 1, 0.5) on the paper's
        // inputs, i.e. R k² on the wrench (k: N per unit of the paper's input).
        let m = &c["mpc"];
        assert_eq!(m["horizon"], 60, "{name}");
        assert_eq!(m["dt"], 0.05, "{name}");
        let q: Vec<f64> = serde_json::from_value(m["cost"]["q"].clone()).unwrap();
        assert_eq!(
            q,
            [300., 300., 150., 10., 10., 150., 10., 10., 10., 10., 10., 10.]
        );
        assert_eq!(m["cost"]["q_terminal"], m["cost"]["q"]);
        let r: Vec<f64> = serde_json::from_value(m["cost"]["r"].clone()).unwrap();
        let k = [106.528, 106.528, 75.338, 25.766];
        for (i, want) in [1.0, 1.0, 1.0, 0.5].iter().enumerate() {
            assert!(
                (r[i] * k[i] * k[i] - want).abs() < 1e-3,
                "{name}: R = {r:?}"
            );
        }
    }
    // The adaptive MPC runs the paper's RLS-VFF, trained first (Section IV).
    assert_eq!(s["controllers"]["ampc"]["mpc"]["estimator"], "rls_vff");
    assert_eq!(s["controllers"]["ampc"]["mpc"]["ampc_start"], "trained");
    // The files of the run: one CSV per controller with one row per 0.05 s, plots.
    for name in all {
        let csv = std::fs::read_to_string(run.join(format!("{name}.csv"))).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(&header[..4], &["t", "x", "y", "z"]);
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 1200, "{name}");
        assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
        if name == "ampc" {
            assert!(header.contains(&"x_uu") && header.contains(&"lambda_surge"));
        }
    }
    for svg in [
        "path_3d",
        "path_xy",
        "states",
        "errors",
        "errors_mpc",
        "inputs",
        "estimates",
    ] {
        let text = std::fs::read_to_string(run.join(format!("{svg}.svg"))).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
        // Drawn by plotters: lines, and the text as text (no fonts needed).
        assert!(
            text.contains("<polyline") && text.contains("<text"),
            "{svg}"
        );
        assert!(!text.contains("figure error"), "{svg}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn lemniscate_json_has_the_documented_shape() {
    let s = run_json(&[
        "sim",
        "lemniscate",
        "--controllers",
        "mpc,pid",
        "--duration",
        "3",
        "--no-files",
        "--json",
    ]);
    assert_eq!(s["scenario"], "lemniscate");
    assert_eq!(s["duration_s"], 3.0);
    for name in ["mpc", "pid"] {
        let c = &s["controllers"][name];
        for key in [
            "rmse_position_m",
            "rmse_yaw_rad",
            "max_position_error_m",
            "solve_ms_median",
            "solve_ms_p99",
            "solver_failures",
        ] {
            assert!(c.get(key).is_some(), "{name} lacks {key}: {c}");
        }
    }
    assert!(s["controllers"]["pid"]["solve_ms_median"].is_null());
    assert!(s["controllers"].get("ampc").is_none());
}

/// `oc sim training` runs the paper's two cases (0 N, Fig. 3; 5 N, Fig. 4). With 5 N, RLS-VFF
/// with the paper's settings ends each DOF's window within 20 % of the truth on the added-mass
/// and damping slots that DOF excites. At the end of the run the noise-robust RLS-VFF holds the
/// estimates better than RLS-FF (λ = 0.98); the paper's RLS-VFF does not (docs/experiments.md).
#[test]
fn training_runs_both_cases_and_rls_vff_identifies_each_window() {
    let all = run_json(&["sim", "training", "--no-files", "--json"]);
    let cases = all["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    assert_eq!(cases[0]["disturbance_n"], 0.0);
    assert_eq!(cases[1]["disturbance_n"], 5.0);
    let get = |s: &Value, e: &str, k: &str| s["estimators"][e][k].as_f64().unwrap();
    for s in cases {
        for e in ["rls_ff", "rls_vff", "rls_vff_robust"] {
            println!(
                "{} N, {e}: window error {:.3}, end-of-run error {:.3}, spread {:.4}",
                s["disturbance_n"],
                get(s, e, "mean_window_relative_error"),
                get(s, e, "mean_relative_error"),
                get(s, e, "mean_relative_spread"),
            );
        }
        assert!(
            get(s, "rls_vff_robust", "mean_relative_error")
                < get(s, "rls_ff", "mean_relative_error")
        );
    }
    let five = &cases[1];
    let params = five["estimators"]["rls_vff"]["params"].as_object().unwrap();
    for dof in ["x", "y", "z", "n"] {
        for (slot, v) in params
            .iter()
            .filter(|(k, _)| k.starts_with(dof) && !k.ends_with("_ext"))
        {
            let err = v["window_relative_error"].as_f64().unwrap();
            println!("5 N, rls_vff, {slot}: {err:.3} at the end of its window");
            assert!(err <= 0.2, "{slot}: {v}");
        }
    }
}

#[test]
fn bad_options_are_rejected_with_a_message() {
    for args in [
        vec!["sim", "lemniscate", "--horizon", "0", "--no-files"],
        vec!["sim", "lemniscate", "--duration", "-1", "--no-files"],
        vec!["sim", "training", "--disturbance", "nan", "--no-files"],
        vec!["sim", "lemniscate", "--controllers", "lqr", "--no-files"],
        vec!["sim", "lemniscate", "--outliers", "-1", "--no-files"],
        vec![
            "sim",
            "lemniscate",
            "--payload",
            "1",
            "--payload-mass",
            "nan",
            "--no-files",
        ],
        vec![
            "sim",
            "lemniscate",
            "--dropout",
            "1",
            "--dropout-duration",
            "inf",
        ],
        vec![
            "sim",
            "lemniscate",
            "--thruster-failure",
            "1",
            "--failed-thruster",
            "6",
        ],
        vec!["sim", "faults", "--scenarios", "meteorite", "--no-files"],
    ] {
        let out = oc().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.trim().is_empty(), "{args:?}: no message");
    }
}

/// A duration the machine cannot hold is refused up front with a clear message, instead of an
/// abort on a failed allocation of logs sized from it.
#[test]
fn a_duration_that_cannot_fit_is_a_clear_error_up_front() {
    for experiment in [vec!["lemniscate", "--controllers", "mpc"], vec!["training"]] {
        let mut args = vec!["sim"];
        args.extend(experiment);
        args.extend(["--duration", "1e9", "--no-files"]);
        let start = std::time::Instant::now();
        let out = oc().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--duration") && err.contains("available") && err.contains("TB"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("memory allocation"), "{err}");
        assert!(start.elapsed().as_secs_f64() < 5.0, "not up front");
    }
}

/// A run that outgrows what its logs reserve (an hour at 20 Hz for one run) still completes.
#[test]
fn a_run_longer_than_the_reserved_log_completes() {
    let s = run_json(&[
        "sim",
        "lemniscate",
        "--controllers",
        "pid_tuned",
        "--duration",
        "3700",
        "--no-files",
        "--json",
    ]);
    assert_eq!(s["duration_s"], 3700.0);
    assert!(rmse(&s, "pid_tuned").is_finite());
}

/// A payload heavier than the vehicle (the plant's inertia force is solved, not lagged: the lag
/// diverged from 12 kg on) is simulated under the PID to the end, and slows it.
#[test]
fn a_payload_heavier_than_the_vehicle_is_simulated() {
    let run = |mass: &str| {
        let s = run_json(&[
            "sim",
            "lemniscate",
            "--controllers",
            "pid_tuned",
            "--duration",
            "20",
            "--payload",
            "5",
            "--payload-mass",
            mass,
            "--no-files",
            "--json",
        ]);
        rmse(&s, "pid_tuned")
    };
    let (light, heavy) = (run("0"), run("40"));
    assert!(heavy.is_finite() && heavy > light, "{heavy} vs {light}");
}

/// Headers print huge and tiny numbers in exponent form, not with hundreds of digits.
#[test]
fn headers_print_large_numbers_in_exponent_form() {
    let out = oc()
        .args([
            "sim",
            "lemniscate",
            "--controllers",
            "pid",
            "--disturbance",
            "1e300",
            "--duration",
            "0.1",
            "--no-files",
        ])
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("1e300 N along NED"), "{text}");
    assert!(!text.contains("000000000000"), "{text}");
}

/// A failed training run (the 1e6 N disturbance makes its observer diverge) degrades the
/// adaptive MPC, which starts untrained as with `--ampc-start cold`; the experiment goes on and
/// keeps the other controllers' runs, in the lemniscate and in the fault scenarios alike. The
/// degradation names the training run's failure, the controller and the time.
#[test]
fn a_failed_training_run_degrades_the_adaptive_mpc_and_the_runs_go_on() {
    for experiment in ["lemniscate", "faults"] {
        let mut args = vec![
            "sim",
            experiment,
            "--controllers",
            "pid,ampc",
            "--disturbance",
            "1e6",
            "--duration",
            "2",
            "--no-files",
            "--json",
        ];
        if experiment == "faults" {
            args.extend(["--scenarios", "none", "--fault-time", "1"]);
        }
        let s = run_json(&args);
        let controllers = if experiment == "faults" {
            &s["scenarios"][0]["controllers"]
        } else {
            &s["controllers"]
        };
        assert!(
            controllers.get("pid").is_some(),
            "{experiment}: the PID's run is kept: {controllers}"
        );
        let first = &controllers["ampc"]["degradations"][0];
        assert_eq!(first["lost"], "training", "{experiment}: {controllers}");
        assert_eq!(first["t"], 0.0);
        let error = first["error"].as_str().unwrap();
        assert!(
            error.contains("training run: controller training failed at t = 0.850 s"),
            "{error}"
        );
    }
}

/// The estimators' gates leave an ordinary run alone: no measurement rejected by the observer,
/// at most a handful of RLS samples, and the counts are in the summary.
#[test]
fn ordinary_runs_reject_no_measurement() {
    for extra in [&[][..], &["--noise"][..]] {
        let mut args = vec![
            "sim",
            "lemniscate",
            "--controllers",
            "ampc,mpc_eaob",
            "--no-files",
            "--json",
        ];
        args.extend_from_slice(extra);
        let s = run_json(&args);
        for name in ["ampc", "mpc_eaob"] {
            let c = &s["controllers"][name];
            assert_eq!(
                c["observer"]["rejected"], 0,
                "{extra:?} {name}: {}",
                c["observer"]
            );
            assert_eq!(c["observer"]["accepted"], 1200, "{extra:?} {name}");
            let rls_rejected: u64 = (0..4)
                .map(|g| c["rls"][g]["rejected"].as_u64().unwrap())
                .sum();
            assert!(rls_rejected <= 5, "{extra:?} {name}: {}", c["rls"]);
        }
    }
}

/// The fault flags of `oc sim lemniscate` combine, and the summary records the faults, the
/// fallbacks and the observer's rejections; `oc sim faults` writes its table, CSV, JSON and
/// per-scenario files, and every run completes.
#[test]
fn faults_run_to_the_end_and_are_in_the_summaries() {
    let s = run_json(&[
        "sim",
        "lemniscate",
        "--controllers",
        "mpc,ampc",
        "--ampc-start",
        "cold",
        "--duration",
        "4",
        "--outliers",
        "1",
        "--dropout",
        "2",
        "--thruster-failure",
        "2.5",
        "--allocator-knows",
        "--payload",
        "3",
        "--solver-outage",
        "3.5",
        "--outage-duration",
        "0.2",
        "--no-files",
        "--json",
    ]);
    for key in [
        "outliers",
        "dropout",
        "thruster",
        "payload",
        "solver_outage",
    ] {
        assert!(s["faults"][key].is_object(), "{key}: {}", s["faults"]);
    }
    assert_eq!(s["faults"]["thruster"]["known"], true);
    assert!(
        s["controllers"]["ampc"]["observer"]["rejected"]
            .as_u64()
            .unwrap()
            > 0
    );
    for name in ["mpc", "ampc"] {
        let f = &s["controllers"][name]["fallbacks"];
        assert!(f["shifted_plan"].as_u64().unwrap() >= 4, "{name}: {f}");
        assert!(rmse(&s, name).is_finite());
    }

    let dir = scratch("faults");
    let out = oc()
        .args([
            "sim",
            "faults",
            "--scenarios",
            "none,dropout,solver_outage",
            "--controllers",
            "mpc,pid_tuned",
            "--duration",
            "6",
            "--fault-time",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("solver_outage") && table.contains("goals:"),
        "{table}"
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["goals"]["all_completed"], true);
    let outage = &summary["scenarios"][2]["controllers"]["mpc"]["fallbacks"];
    assert_eq!(outage["shifted_plan"], 59, "{outage}");
    assert_eq!(outage["safe_input"], 21, "{outage}");
    let csv = std::fs::read_to_string(dir.join("faults.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 2, "{csv}");
    for f in [
        "none/mpc.csv",
        "dropout/errors.svg",
        "solver_outage/pid_tuned.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);

    // `--help` explains every fault option.
    let help = oc().args(["sim", "lemniscate", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for flag in [
        "--outliers",
        "--outlier-duration",
        "--outlier-size",
        "--dropout",
        "--dropout-duration",
        "--thruster-failure",
        "--failed-thruster",
        "--allocator-knows",
        "--disturbance-step",
        "--step-force",
        "--payload",
        "--payload-mass",
        "--payload-drag",
        "--solver-outage",
        "--outage-duration",
    ] {
        assert!(help.contains(flag), "{flag} missing from --help");
    }
}

/// A folder that cannot be written is an error before any simulation, not after every run.
#[test]
fn an_unwritable_out_folder_fails_before_the_work() {
    let dir = scratch("unwritable");
    let file = dir.join("a-file");
    std::fs::write(&file, b"").unwrap();
    let bad = file.join("out");
    for experiment in ["lemniscate", "faults", "training"] {
        let out = oc()
            .args(["sim", experiment, "--out", bad.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{experiment}: {err}");
        assert!(
            err.contains("--out") && err.contains("cannot write"),
            "{err}"
        );
        assert!(
            !err.contains("simulated"),
            "{experiment} ran before failing: {err}"
        );
    }
}

/// The standard error of `oc ARGS`, which must exit 2 (bad options, before any simulation).
fn option_error(args: &[&str]) -> String {
    let out = oc().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    err
}

#[test]
fn a_controller_named_twice_is_an_option_error() {
    for experiment in ["lemniscate", "faults"] {
        let args = [
            "sim",
            experiment,
            "--controllers",
            "mpc,pid,mpc",
            "--no-files",
        ];
        let err = option_error(&args);
        assert!(err.contains("`mpc` is named twice"), "{err}");
    }
}

#[test]
fn a_run_shorter_than_one_control_period_is_an_option_error() {
    let err = option_error(&["sim", "lemniscate", "--duration", "1e-9", "--no-files"]);
    assert!(err.contains("at least one control period"), "{err}");
}

#[test]
fn a_fault_after_the_end_of_the_run_is_an_option_error() {
    let err = option_error(&["sim", "faults", "--fault-time", "70", "--no-files"]);
    assert!(err.contains("no fault would happen"), "{err}");
}

/// A reused `--out` that holds an earlier run's files says which ones this run did not write.
#[test]
fn a_reused_out_folder_names_the_files_this_run_did_not_write() {
    let dir = scratch("reused-out");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("stale_from_before.csv"), b"t,x\n").unwrap();
    let out = oc()
        .args([
            "sim",
            "lemniscate",
            "--controllers",
            "pid",
            "--duration",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("did not write") && err.contains("stale_from_before.csv"),
        "{err}"
    );
    assert!(!err.contains("summary.json"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--constraints` gives the MPCs the per-thruster rows and the soft depth band: on the
/// figure-eight with the ±40 N box they do not bind, so the tracking is the box-only run's.
#[test]
fn the_vehicles_limits_as_constraints_leave_the_figure_eight_as_it_was() {
    let base = [
        "sim",
        "lemniscate",
        "--controllers",
        "mpc",
        "--duration",
        "3",
        "--no-files",
        "--json",
    ];
    let boxed = run_json(&base);
    let mut with = base.to_vec();
    with.push("--constraints");
    let limited = run_json(&with);
    let (a, b) = (rmse(&boxed, "mpc"), rmse(&limited, "mpc"));
    assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    assert_eq!(limited["controllers"]["mpc"]["solver_failures"], 0);
}

/// `--obstacles soft`: the MPCs go round both cylinders (the vehicle never touches a surface,
/// the RTI never fails), the summary reports the closeness, and `obstacles.svg` is written;
/// without the option the summary has no obstacles.
#[test]
fn the_lemniscate_with_obstacles_keeps_clear_and_reports_it() {
    let dir = scratch("obstacles");
    let out = dir.join("run");
    let s = run_json(&[
        "sim",
        "lemniscate",
        "--obstacles",
        "soft",
        "--controllers",
        "mpc,mpc_eaob",
        "--duration",
        "8",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(s["obstacles"]["hard"], false, "{}", s["obstacles"]);
    assert_eq!(s["obstacles"]["cylinders"].as_array().unwrap().len(), 2);
    for name in ["mpc", "mpc_eaob"] {
        let c = &s["controllers"][name];
        let o = &c["obstacles"];
        assert!(o["min_clearance_m"].as_f64().unwrap() > 0.0, "{name}: {o}");
        assert!(
            o["max_margin_violation_m"].as_f64().unwrap() < 0.15,
            "{name}: {o}"
        );
        assert_eq!(c["solver_failures"], 0, "{name}");
    }
    let svg = std::fs::read_to_string(out.join("obstacles.svg")).unwrap();
    assert!(svg.contains("clearance from the nearest cylinder"));
    let open = run_json(&[
        "sim",
        "lemniscate",
        "--controllers",
        "mpc",
        "--duration",
        "1",
        "--json",
        "--no-files",
    ]);
    assert!(open["obstacles"].is_null() && open["controllers"]["mpc"]["obstacles"].is_null());
}
