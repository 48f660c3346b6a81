//! `oc solve` as a user runs it: exit statuses (0 converged, 3 not converged, 2 bad input),
//! validated options, and no `null` in the output; and `oc model`'s list of declared angle states.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bluerov2_open_loop_N20.json")
}

fn solve(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_oc"))
        .arg("solve")
        .args(args)
        .output()
        .unwrap()
}

/// The JSON of a solve that exited 0 (converged).
fn converged(out: &Output) -> Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn scratch_problem(name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let text = std::fs::read_to_string(reference()).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    edit(&mut v["problem"]);
    let path =
        std::env::temp_dir().join(format!("oc-solve-cli-{}-{name}.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

#[test]
fn a_converged_solve_exits_0_with_the_reference_cost() {
    let v = converged(&solve(&[reference().to_str().unwrap()]));
    assert_eq!(v["status"], "converged");
    assert_eq!(v["converged"], true);
    // The independent solution in the file (IPOPT through CasADi).
    let cost = v["cost"].as_f64().unwrap();
    assert!(
        (cost - 256.8620562499142).abs() < 1e-6 * 256.9,
        "cost {cost}"
    );
}

#[test]
fn a_guess_at_which_the_first_qp_fails_is_restored_and_converges() {
    // tests/data/README.md: another problem's solution shifted, as a warm start gives it.
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bluerov2_warm_guess_qp_failure.json");
    let v = converged(&solve(&[file.to_str().unwrap()]));
    assert_eq!(v["restorations"], 1);
    let cost = v["cost"].as_f64().unwrap();
    // IPOPT's cost, in the file.
    let data: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let ipopt = data["reference"]["cost"].as_f64().unwrap();
    assert!(
        (cost - ipopt).abs() < 1e-8 * ipopt,
        "cost {cost}, IPOPT {ipopt}"
    );
}

#[test]
fn an_unconverged_solve_exits_3_and_says_why() {
    let out = solve(&[reference().to_str().unwrap(), "--max-iter", "1"]);
    assert_eq!(out.status.code(), Some(3));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], false);
    assert_ne!(v["status"], "converged");
}

#[test]
fn invalid_options_exit_2() {
    let file = reference();
    let f = file.to_str().unwrap();
    for bad in [
        vec!["--tol", "0"],
        vec!["--tol", "inf"],
        vec!["--tol", "NaN"],
        vec!["--tol", "-1"],
        vec!["--max-iter", "0"],
        vec!["--max-time", "0"],
        vec!["--hessian", "newton"],
    ] {
        let mut args = vec![f];
        args.extend(bad.iter().copied());
        let out = solve(&args);
        assert_eq!(out.status.code(), Some(2), "{bad:?} was accepted");
    }
}

#[test]
fn bad_problems_exit_2_with_the_model_named() {
    let short = scratch_problem("short-x0", |p| p["x0"] = serde_json::json!([0.0, 0.0]));
    let out = solve(&[short.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("x0") && err.contains("bluerov2"), "{err}");
    let slot = scratch_problem("unknown-slot", |p| {
        p["params"] = serde_json::json!({"nope": 1.0})
    });
    assert_eq!(solve(&[slot.to_str().unwrap()]).status.code(), Some(2));
}

/// The stderr of a solve that must exit 2.
fn rejected(path: &std::path::Path) -> String {
    let out = solve(&[path.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn misspelt_members_are_rejected_with_the_member_meant() {
    for (wrong, meant) in [
        ("controls_bounds", "control_bounds"),
        ("parms", "params"),
        ("dt", "dt_s"),
        ("W_diagonal", "W_diag"),
    ] {
        let f = scratch_problem(wrong, |p| {
            let v = p.as_object_mut().unwrap();
            let value = v.get(meant).cloned().unwrap_or(serde_json::json!(0.05));
            v.insert(wrong.to_string(), value);
        });
        let err = rejected(&f);
        assert!(
            err.contains(&format!("`{wrong}`")) && err.contains(&format!("did you mean `{meant}`")),
            "{wrong}: {err}"
        );
    }
    // Lowercase x/u in the starting point: an error, not a silent cold start.
    let f = scratch_problem("lower-guess", |p| {
        p["initial_guess"] = serde_json::json!({"x": [], "u": []})
    });
    assert!(rejected(&f).contains("initial_guess"));
    // Notes stay allowed: the reference file's own (`state_order`, `params_note`, …), `notes`.
    let f = scratch_problem("notes", |p| p["notes"] = serde_json::json!("a note"));
    converged(&solve(&[f.to_str().unwrap()]));
}

#[test]
fn field_errors_name_the_field_in_both_formats() {
    let text = std::fs::read_to_string(reference()).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let mut bare = v["problem"].clone();
    bare.as_object_mut().unwrap().remove("N");
    let path = std::env::temp_dir().join(format!("oc-solve-cli-{}-bare.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&bare).unwrap()).unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("`N`") && !err.contains("no `problem` object"),
        "{err}"
    );
    let wrapped = scratch_problem("no-n", |p| {
        p.as_object_mut().unwrap().remove("N");
    });
    assert!(rejected(&wrapped).contains("`N`"));
}

#[test]
fn a_guess_of_the_wrong_length_says_which_and_how_many() {
    let f = scratch_problem("short-guess", |p| {
        p["initial_guess"] = serde_json::json!({
            "X": vec![vec![0.0; 12]; 20],
            "U": vec![vec![0.0; 4]; 20],
        })
    });
    let err = rejected(&f);
    assert!(
        err.contains("initial_guess.X") && err.contains("has 20") && err.contains("expected 21"),
        "{err}"
    );
}

#[test]
fn state_bounds_are_honoured_and_stage_0_is_the_fixed_initial_state() {
    // A ceiling on the depth (NED z ≤ 0.3 m from stage 1 on) below the target's 0.5 m: the
    // bound is active at the end, and it must hold at every stage but the first.
    let f = scratch_problem("state-bounds", |p| {
        let lower = vec![serde_json::Value::Null; 12];
        let mut upper = vec![serde_json::Value::Null; 12];
        upper[2] = serde_json::json!(0.3);
        p["state_bounds"] = serde_json::json!({"lower": lower, "upper": upper});
    });
    let v = converged(&solve(&[f.to_str().unwrap()]));
    // The same with 1e20 for "no bound", as acados and IPOPT users write it.
    let g = scratch_problem("state-bounds-1e20", |p| {
        let mut upper = vec![serde_json::json!(1e20); 12];
        upper[2] = serde_json::json!(0.3);
        p["state_bounds"] = serde_json::json!({"lower": vec![-1e20; 12], "upper": upper});
    });
    assert_eq!(converged(&solve(&[g.to_str().unwrap()]))["X"], v["X"]);
    let z: Vec<f64> = v["X"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x[2].as_f64().unwrap())
        .collect();
    assert!(z.iter().all(|&z| z <= 0.3 + 1e-6), "{z:?}");
    assert!(z.iter().any(|&z| z > 0.29), "the bound is active: {z:?}");
}

/// `x_udot = m` makes the surge inertia `m − X_u̇` zero: the model evaluates to NaN/inf. That is
/// never `converged`, and the output has no `null`.
#[test]
fn a_model_that_evaluates_to_nan_is_not_converged_and_writes_no_null() {
    let nan = scratch_problem("nan-slot", |p| {
        p["params"] = serde_json::json!({"x_udot": 11.5})
    });
    let out = solve(&[nan.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["status"], "non_finite_iterate", "{text}");
    assert!(!text.contains("null"), "null in the output: {text}");
}

/// Every model of `models/` has an example problem in `tests/data/` (a JSON file whose `problem`
/// names it), and `oc solve` solves each with that model (the output names it); an unknown
/// model is bad input.
#[test]
fn every_model_solves_its_example_problem() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut examples: Vec<(PathBuf, String)> = std::fs::read_dir(&data)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .filter_map(|p| {
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).ok()?;
            let model = v["problem"]["model"].as_str()?.to_string();
            Some((p, model))
        })
        .collect();
    examples.sort();
    for name in generated::MODEL_NAMES {
        assert!(
            examples.iter().any(|(_, m)| m == name),
            "model {name} has no example problem in tests/data/"
        );
    }
    for (file, model) in &examples {
        let out = solve(&[file.to_str().unwrap(), "--max-iter", "200"]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            file.display(),
            String::from_utf8_lossy(&out.stdout)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(&v["model"], model.as_str());
    }
    let unknown = scratch_problem("unknown-model", |p| {
        p["model"] = serde_json::json!("submarine")
    });
    let out = solve(&[unknown.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("submarine") && err.contains("cart_pole"),
        "{err}"
    );
}

#[test]
fn oc_model_lists_the_angle_states_each_model_declares() {
    let expected = [
        ("bluerov2", vec!["phi", "theta", "psi"]),
        ("bluerov2_plant", vec!["phi", "theta", "psi"]),
        ("cart_pole", vec!["theta"]),
        ("surface_vessel", vec!["psi"]),
    ];
    for (name, angles) in expected {
        let out = Command::new(env!("CARGO_BIN_EXE_oc"))
            .args(["model", name, "--json"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{name}: {out:?}");
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let got: Vec<&str> = v["angle_states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap())
            .collect();
        assert_eq!(got, angles, "{name}");
    }
}

/// The program calls itself `oc` although its package is `oc-cli` (the name `oc` is the facade
/// crate's, docs/architecture.md).
#[test]
fn the_program_is_called_oc() {
    let out = Command::new(env!("CARGO_BIN_EXE_oc"))
        .arg("--version")
        .output()
        .unwrap();
    assert!(out.status.success());
    let version = String::from_utf8_lossy(&out.stdout);
    assert!(version.starts_with("oc "), "{version}");
}

#[test]
fn an_empty_robustness_set_is_an_option_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_oc"))
        .args(["bench", "robustness", "--count", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--count") && err.contains("at least 1"),
        "{err}"
    );
}

#[test]
fn unreachable_tolerances_are_rejected_by_the_option_the_user_set() {
    let r = reference();
    let out = solve(&[r.to_str().unwrap(), "--tol", "1e-15"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("at least 1e-13") && !err.contains("acceptable"),
        "{err}"
    );
    // A huge tolerance is the user's choice: the guess passes at once, no overflowing
    // acceptable level is blamed.
    let v = converged(&solve(&[r.to_str().unwrap(), "--tol", "1e307"]));
    assert_eq!(v["iterations"], 0);
}

#[test]
fn a_full_standard_output_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_oc"))
        .args(["solve", reference().to_str().unwrap()])
        .stdout(full.try_clone().unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_oc"))
        .args(["model", "bluerov2"])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_horizon_the_machine_cannot_hold_is_an_error_not_an_abort() {
    for n in [1_000_000u64, 1_000_000_000, u64::MAX] {
        let f = scratch_problem(&format!("n{n}"), |p| p["N"] = serde_json::json!(n));
        let err = rejected(&f);
        assert!(err.contains("at most 100000"), "N = {n}: {err}");
    }
}

#[test]
fn a_benchmark_of_no_steps_or_of_a_horizon_too_long_is_an_error() {
    for args in [
        &["bench", "--steps", "0"][..],
        &["bench", "--horizons", "4294967296", "--steps", "1"][..],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_oc"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `oc model --json` writes a non-finite linearisation as `oc solve` writes non-finite numbers
/// (`"nan"`), not as `null` (which it keeps for "no bound").
#[test]
fn oc_model_writes_nan_as_oc_solve_does() {
    let out = Command::new(env!("CARGO_BIN_EXE_oc"))
        .args(["model", "bluerov2", "--json", "--x"])
        .arg("0,0,0,0,0,0,1e200,0,0,0,0,0")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let lin = &v["linearisation"];
    assert_eq!(lin["x_next"][0], "nan", "{lin}");
    assert_eq!(lin["a"][6][6], "nan", "{lin}");
    assert!(!serde_json::to_string(lin).unwrap().contains("null"));
}

#[test]
fn a_problem_names_its_model_as_oc_model_does() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/cart_pole_swing_up.json");
    let text = std::fs::read_to_string(file).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["problem"]["model"] = serde_json::json!("cart-pole");
    let path = std::env::temp_dir().join(format!("oc-solve-cli-{}-dash.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let out = solve(&[path.to_str().unwrap(), "--max-iter", "200"]);
    assert_ne!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["model"], "cart_pole");
}

#[test]
fn an_unwritable_json_path_fails_before_the_campaign() {
    let dir = std::env::temp_dir().join(format!("oc-solve-cli-{}-json", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, b"").unwrap();
    for bad in [file.join("out.json"), dir.clone()] {
        let out = Command::new(env!("CARGO_BIN_EXE_oc"))
            .args(["bench", "robustness", "--count", "20000", "--json"])
            .arg(&bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", bad.display());
        assert!(err.contains(bad.to_str().unwrap()), "{err}");
    }
}

/// The constraints of the problem format reach the solver: the unreachable soft pose is solved
/// to IPOPT's cost with its worst violation named; its hard version is `infeasible` and names a
/// pose row; a terminal row with input coefficients, a misspelt member of a row and
/// a row of the wrong length are bad input.
#[test]
fn constraints_are_read_reported_and_checked() {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let file = data.join("surface_vessel_unreachable_pose.json");
    let v = converged(&solve(&[file.to_str().unwrap(), "--tol", "1e-10"]));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let ipopt = json["reference"]["optimal_cost"].as_f64().unwrap();
    let cost = v["cost"].as_f64().unwrap();
    assert!((cost - ipopt).abs() < 1e-8 * ipopt, "{cost} vs {ipopt}");
    assert_eq!(v["soft_violation"]["constraint"], "dock_y");
    assert_eq!(v["soft_violation"]["stage"], 60);

    let edited = |name: &str, edit: &dyn Fn(&mut Value)| {
        let mut j = json.clone();
        edit(&mut j["problem"]);
        let path =
            std::env::temp_dir().join(format!("oc-solve-cli-{}-{name}.json", std::process::id()));
        std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
        path
    };
    let hard = edited("hard", &|p| {
        for r in p["constraints"]["terminal"].as_array_mut().unwrap() {
            r.as_object_mut().unwrap().remove("soft");
        }
    });
    let out = solve(&[hard.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "infeasible", "{v}");
    assert_eq!(v["infeasible"]["stage"], 60, "{v}");
    assert!(
        v["infeasible"]["constraint"]
            .as_str()
            .unwrap()
            .starts_with("dock_"),
        "{v}"
    );

    type Edit<'a> = &'a dyn Fn(&mut Value);
    let cases: [(&str, Edit, &str); 3] = [
        (
            "terminal-input",
            &|p| p["constraints"]["terminal"][0]["u"] = serde_json::json!([1.0, 0.0, 0.0]),
            "input coefficients",
        ),
        (
            "misspelt",
            &|p| p["constraints"]["path"][0]["lowr"] = serde_json::json!(0.0),
            "lowr",
        ),
        (
            "length",
            &|p| p["constraints"]["path"][0]["u"] = serde_json::json!([1.0]),
            "constraints.path",
        ),
    ];
    for (name, edit, expected) in cases {
        let out = solve(&[edited(name, edit).to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
    }
}

/// A row named as one of the model's own (the BlueROV2's `clearance_1`) sets that row: the
/// cylinder problem reaches IPOPT's cost; its slots come from `params` by name; the row given
/// coefficients is bad input that says why.
#[test]
fn the_models_own_rows_are_set_by_name() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bluerov2_obstacle.json");
    let v = converged(&solve(&[file.to_str().unwrap(), "--tol", "1e-10"]));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let ipopt = json["reference"]["optimal_cost"].as_f64().unwrap();
    let cost = v["cost"].as_f64().unwrap();
    assert!((cost - ipopt).abs() < 1e-8 * ipopt, "{cost} vs {ipopt}");
    assert!(v["soft_violation"].is_null(), "{v}");
    // Without the row named, the row is off: the path runs through the cylinder.
    let clearance = |v: &Value| {
        v["X"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| (x[0].as_f64().unwrap() - 1.5).hypot(x[1].as_f64().unwrap() - 0.1) - 0.5)
            .fold(f64::INFINITY, f64::min)
    };
    assert!(clearance(&v) > -1e-8, "{v}");
    let mut j = json.clone();
    j["problem"]["constraints"]["path"] = serde_json::json!([]);
    let path = std::env::temp_dir().join(format!("oc-solve-cli-{}-free.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
    let free = converged(&solve(&[path.to_str().unwrap()]));
    assert!(clearance(&free) < -0.3, "{free}");
    j["problem"]["constraints"]["path"] = serde_json::json!([
        {"name": "clearance_1", "lower": 0.0, "x": vec![0.0; 12]}
    ]);
    std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
    let out = solve(&[path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`clearance_1` is the model's own constraint"),
        "{err}"
    );
}

/// `--verbose` prints one line per iterate to standard error, and the JSON on standard output
/// is the one without it.
#[test]
fn verbose_prints_the_iterations_to_standard_error() {
    let quiet = converged(&solve(&[reference().to_str().unwrap()]));
    let out = solve(&[reference().to_str().unwrap(), "--verbose"]);
    let loud = converged(&out);
    assert_eq!(
        (&quiet["cost"], &quiet["iterations"], &quiet["U"]),
        (&loud["cost"], &loud["iterations"], &loud["U"])
    );
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err.lines().collect();
    assert!(
        lines[0].starts_with("iter") && lines[0].ends_with("policy"),
        "{err}"
    );
    let iterations = loud["iterations"].as_u64().unwrap() as usize;
    assert_eq!(lines.len(), iterations + 2, "{err}");
    assert!(lines.last().unwrap().ends_with("stop"), "{err}");
}

/// An input larger than `--max-input-mb` (or endless) is refused up front, exit 2.
#[test]
fn an_endless_or_oversized_input_is_refused() {
    let out = solve(&["/dev/zero"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("larger than 64 MB") && err.contains("--max-input-mb"),
        "{err}"
    );
    // The limit is the user's: the reference problem (under 10 kB) fits 1 MB; 0 is not a limit.
    converged(&solve(&[
        reference().to_str().unwrap(),
        "--max-input-mb",
        "1",
    ]));
    let out = solve(&[reference().to_str().unwrap(), "--max-input-mb", "0"]);
    assert_eq!(out.status.code(), Some(2));
}

/// `input_rates` (the model's `RateModel`): the rate-limited BlueROV2 reaches IPOPT's cost
/// and controls, every rate from the input applied last keeps its limit, the states reported
/// are the model's own; a limit of the wrong length is bad input that names it.
#[test]
fn input_rates_reach_ipopt() {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bluerov2_input_rates.json");
    let v = converged(&solve(&[file.to_str().unwrap(), "--tol", "1e-10"]));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_rate_limited_ipopt_solution(&v, &json);

    let mut j = json.clone();
    j["problem"]["input_rates"]["lower"] = serde_json::json!([-1.0, -1.0]);
    let path = std::env::temp_dir().join(format!("oc-solve-cli-{}-rates.json", std::process::id()));
    std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
    let out = solve(&[path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("input_rates.lower"), "{err}");
}

/// The same rate limits hard: an exact penalty (L1 100 above every multiplier) leaves the
/// solution where it is, so the hard problem has IPOPT's solution of the soft one. The full SQP
/// must reach it with the exact Hessian: its convexity test pins the held rate rows, which couple
/// `x_k` (the last input) and `u_k`.
#[test]
fn hard_input_rates_reach_the_soft_problems_solution() {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bluerov2_input_rates.json");
    let mut json: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    json["problem"]["input_rates"]
        .as_object_mut()
        .unwrap()
        .remove("soft")
        .expect("the reference's limits are soft");
    let path = std::env::temp_dir().join(format!(
        "oc-solve-cli-{}-hard-rates.json",
        std::process::id()
    ));
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let v = converged(&solve(&[path.to_str().unwrap(), "--tol", "1e-10"]));
    assert!(
        v["iterations"].as_u64().unwrap() <= 12,
        "{}",
        v["iterations"]
    );
    assert_rate_limited_ipopt_solution(&v, &json);
}

/// `v` (an `oc solve` output) has the cost and controls of `json`'s IPOPT reference, and keeps
/// its rate limits with at least one active.
fn assert_rate_limited_ipopt_solution(v: &Value, json: &Value) {
    let reference = &json["reference"];
    let ipopt = reference["optimal_cost"].as_f64().unwrap();
    let cost = v["cost"].as_f64().unwrap();
    assert!((cost - ipopt).abs() < 1e-8 * ipopt, "{cost} vs {ipopt}");
    let rows = |v: &Value| -> Vec<Vec<f64>> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let (u, u_ref) = (rows(&v["U"]), rows(&reference["U"]));
    for (a, b) in u.iter().flatten().zip(u_ref.iter().flatten()) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    assert!(rows(&v["X"]).iter().all(|x| x.len() == 12));
    let rates = &json["problem"]["input_rates"];
    let upper: Vec<f64> = rates["upper"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let mut before: Vec<f64> = rates["previous"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let mut active = 0;
    for uk in &u {
        for i in 0..4 {
            let rate = (uk[i] - before[i]).abs();
            assert!(rate <= upper[i] + 1e-8, "rate {rate} above {}", upper[i]);
            active += usize::from(rate > upper[i] - 1e-6);
        }
        before.clone_from(uk);
    }
    assert!(
        active > 0,
        "no limit active: the test would not see one broken"
    );
}

/// Random abuse of the problem reader: seeded mutations of the reference problems (the file
/// truncated at a random byte; a number replaced by NaN, ±inf as text, 1e308, 1e-308, −0, a
/// huge integer, a string, null, a list or an object; a list shortened, emptied or lengthened;
/// a member removed or an unknown one added; N absurd) each end as a solve (0 or 3) or a clear
/// error (2, with a message): never a panic (101), a signal or a hang.
#[test]
fn random_abuse_of_the_problem_reader_never_panics_aborts_or_hangs() {
    use rand::{Rng, SeedableRng};
    use std::time::{Duration, Instant};
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let bases: Vec<Value> = [
        "bluerov2_open_loop_N20.json",
        "bluerov2_thruster_limits.json",
        "bluerov2_input_rates.json",
        "surface_vessel_docking.json",
    ]
    .iter()
    .map(|f| serde_json::from_str(&std::fs::read_to_string(data.join(f)).unwrap()).unwrap())
    .collect();
    /// JSON pointers of every value under `v`.
    fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
        match v {
            Value::Array(a) => a
                .iter()
                .enumerate()
                .for_each(|(i, x)| pointers(x, format!("{at}/{i}"), out)),
            Value::Object(o) => o.iter().for_each(|(k, x)| {
                pointers(
                    x,
                    format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                    out,
                )
            }),
            _ => {}
        }
        out.push(at);
    }
    let odd = [
        serde_json::json!("nan"),
        serde_json::json!("inf"),
        serde_json::json!("-inf"),
        serde_json::json!(1e308),
        serde_json::json!(-1e308),
        serde_json::json!(1e-308),
        serde_json::json!(-0.0),
        serde_json::json!(18446744073709551615u64),
        serde_json::json!(-9223372036854775808i64),
        serde_json::json!("x"),
        Value::Null,
        serde_json::json!(true),
        serde_json::json!([]),
        serde_json::json!({}),
        serde_json::json!([1.0, "a", null]),
    ];
    let absurd_n = [0u64, 1, 2, 4_294_967_296, 1_000_000_000, u64::MAX];
    // More cases or another seed: OC_ABUSE_CASES=3000 OC_ABUSE_SEED=5 cargo test … random_abuse.
    let var = |name: &str, default: u64| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(var("OC_ABUSE_SEED", 31));
    let dir = std::env::temp_dir().join(format!("oc-solve-cli-{}-abuse", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut exits, cases) = ([0usize; 4], var("OC_ABUSE_CASES", 300));
    for case in 0..cases {
        let mut v = bases[rng.random_range(0..bases.len())].clone();
        let text = match rng.random_range(0..6) {
            0 => {
                let t = serde_json::to_string(&v).unwrap();
                let cut = rng.random_range(0..t.len());
                t[..t.floor_char_boundary(cut)].to_string()
            }
            kind => {
                let mut ps = Vec::new();
                pointers(&v, String::new(), &mut ps);
                let p = ps[rng.random_range(0..ps.len())].clone();
                match kind {
                    1 | 2 => {
                        if let Some(x) = v.pointer_mut(&p) {
                            *x = odd[rng.random_range(0..odd.len())].clone();
                        }
                    }
                    3 => {
                        if let Some(Value::Array(a)) = v.pointer_mut(&p) {
                            match rng.random_range(0..3) {
                                0 => a.truncate(a.len() / 2),
                                1 => a.clear(),
                                _ => {
                                    let extra = a.clone();
                                    a.extend(extra);
                                }
                            }
                        }
                    }
                    4 => {
                        if let Some(Value::Object(o)) = v.get_mut("problem") {
                            let keys: Vec<String> = o.keys().cloned().collect();
                            if rng.random_bool(0.5) && !keys.is_empty() {
                                o.remove(&keys[rng.random_range(0..keys.len())]);
                            } else {
                                o.insert("parms".into(), serde_json::json!([1.0]));
                            }
                        }
                    }
                    _ => {
                        v["problem"]["N"] = serde_json::json!(absurd_n[rng.random_range(0..6)]);
                    }
                }
                serde_json::to_string(&v).unwrap()
            }
        };
        let path = dir.join(format!("case-{case}.json"));
        std::fs::write(&path, &text).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_oc"))
            .args(["solve", path.to_str().unwrap(), "--max-iter", "5"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(60) {
                child.kill().unwrap();
                panic!("case {case} hangs: {}", path.display());
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        let code = status.code();
        assert!(
            matches!(code, Some(0 | 2 | 3)),
            "case {case} ({}) ended with {status}: {err}",
            path.display()
        );
        if code == Some(2) {
            assert!(err.starts_with("error:"), "case {case}: {err}");
        }
        exits[code.unwrap_or(1) as usize] += 1;
    }
    println!(
        "exit codes over {cases} cases: 0: {}, 2: {}, 3: {}",
        exits[0], exits[2], exits[3]
    );
    assert!(exits[2] > 0 && exits[0] + exits[3] > 0, "{exits:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
