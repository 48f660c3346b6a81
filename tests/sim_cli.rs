//! The paper's experiments through the `oc` program, as a user runs them: the outcomes the issue
//! asks for, the files a run leaves, and errors for bad options.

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
/// the working directory, and the outcomes are the paper's: adaptive MPC beats standard MPC and
/// PID, the oracle beats everyone, no MPC solve fails.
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
    for name in ["pid", "mpc", "ampc", "mpc_eaob", "oracle"] {
        assert!(table.contains(name), "table lacks {name}:\n{table}");
    }
    let run = dir.join("runs/lemniscate");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scenario"], "lemniscate");
    assert_eq!(s["disturbance_n"], 10.0);
    let (pid, mpc, ampc, eaob, oracle) = (
        rmse(&s, "pid"),
        rmse(&s, "mpc"),
        rmse(&s, "ampc"),
        rmse(&s, "mpc_eaob"),
        rmse(&s, "oracle"),
    );
    println!(
        "lemniscate position RMSE: pid {pid:.4}, mpc {mpc:.4}, ampc {ampc:.4}, mpc_eaob {eaob:.4}, oracle {oracle:.4} m"
    );
    assert!(ampc < mpc, "ampc {ampc} vs mpc {mpc}");
    assert!(ampc < pid, "ampc {ampc} vs pid {pid}");
    for other in [pid, mpc, ampc, eaob] {
        assert!(oracle < other, "oracle {oracle} vs {other}");
    }
    for name in ["mpc", "ampc", "mpc_eaob", "oracle"] {
        let c = &s["controllers"][name];
        assert_eq!(c["solver_failures"], 0, "{name}: {c}");
        assert!(c["solve_ms_median"].as_f64().unwrap() > 0.0);
        assert!(c["solve_ms_p99"].as_f64().unwrap() >= c["solve_ms_median"].as_f64().unwrap());
    }
    // The files of the run: one CSV per controller with one row per 0.05 s, plots.
    for name in ["pid", "mpc", "ampc", "mpc_eaob", "oracle"] {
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
    for svg in ["path_3d", "path_xy", "errors", "inputs", "estimates"] {
        let text = std::fs::read_to_string(run.join(format!("{svg}.svg"))).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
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

/// The paper's Fig. 5 claim on the 5 N training run. With sensor noise RLS-VFF is closer to the
/// truth and varies less at the end of each DOF's window; without noise a constant λ = 0.98
/// is as good within the window, but it forgets a DOF once its window is over, and only
/// RLS-VFF still holds the estimates at the end of the run.
#[test]
fn training_rls_vff_beats_rls_ff() {
    let noisy = run_json(&[
        "sim",
        "training",
        "--disturbance",
        "5",
        "--noise",
        "--no-files",
        "--json",
    ]);
    let clean = run_json(&[
        "sim",
        "training",
        "--disturbance",
        "5",
        "--no-files",
        "--json",
    ]);
    let get = |s: &Value, e: &str, k: &str| s["estimators"][e][k].as_f64().unwrap();
    for (what, s) in [("noisy", &noisy), ("noise-free", &clean)] {
        println!(
            "{what}: window error ff {:.3} vff {:.3}; spread ff {:.4} vff {:.4}; end-of-run error ff {:.3} vff {:.3}",
            get(s, "rls_ff", "mean_window_relative_error"),
            get(s, "rls_vff", "mean_window_relative_error"),
            get(s, "rls_ff", "mean_relative_spread"),
            get(s, "rls_vff", "mean_relative_spread"),
            get(s, "rls_ff", "mean_relative_error"),
            get(s, "rls_vff", "mean_relative_error"),
        );
    }
    assert!(
        get(&noisy, "rls_vff", "mean_window_relative_error")
            < get(&noisy, "rls_ff", "mean_window_relative_error")
    );
    assert!(
        get(&noisy, "rls_vff", "mean_relative_spread")
            < 0.5 * get(&noisy, "rls_ff", "mean_relative_spread")
    );
    for s in [&noisy, &clean] {
        assert!(
            get(s, "rls_vff", "mean_relative_error")
                < 0.5 * get(s, "rls_ff", "mean_relative_error")
        );
    }
    // Noise-free, every slot RLS-VFF identifies ends within 20 % (or 0.5 N) of the truth.
    for (slot, v) in clean["estimators"]["rls_vff"]["params"]
        .as_object()
        .unwrap()
    {
        let truth = v["truth"].as_f64().unwrap();
        let est = v["final_estimate"].as_f64().unwrap();
        assert!(
            (est - truth).abs() <= (0.2 * truth.abs()).max(0.5),
            "{slot}: {est} vs {truth}"
        );
    }
}

#[test]
fn bad_options_are_rejected_with_a_message() {
    for args in [
        vec!["sim", "lemniscate", "--horizon", "0", "--no-files"],
        vec!["sim", "lemniscate", "--duration", "-1", "--no-files"],
        vec!["sim", "training", "--disturbance", "nan", "--no-files"],
        vec!["sim", "lemniscate", "--controllers", "lqr", "--no-files"],
    ] {
        let out = oc().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.trim().is_empty(), "{args:?}: no message");
    }
}
