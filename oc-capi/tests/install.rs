//! The install step (`oc-capi/install.sh`): the library, the headers, a pkg-config file and a
//! CMake package in a prefix, and programs built against them as a C, CMake or ROS 2 user
//! builds them — with pkg-config, and with `find_package(oc)` in `examples/cmake/`. Those two
//! parts need `pkg-config` and `cmake` on the machine (`.ci/run` installs cmake); where one is
//! missing its part says so and is skipped.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{examples_dir, library_dir, run, scratch};

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("install.sh")
}

fn have(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Runs `install.sh` with `args`; its exit code and standard error.
fn install(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new("sh")
        .arg(script())
        .args(args)
        .output()
        .expect("sh can be run");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The repository's library installed into a fresh prefix.
fn installed(name: &str) -> PathBuf {
    let prefix = scratch(name).join("prefix");
    let lib = library_dir();
    let (code, err) = install(&[
        "--prefix",
        prefix.to_str().unwrap(),
        "--lib-dir",
        lib.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    prefix
}

#[test]
fn the_install_lays_out_the_library_headers_and_package_files() {
    let prefix = installed("install-layout");
    for f in [
        "lib/liboc_capi.a",
        "lib/liboc_capi.so",
        "include/oc/oc_common.h",
        "include/oc/oc_bluerov2.h",
        "lib/pkgconfig/oc.pc",
        "lib/cmake/oc/ocConfig.cmake",
        "lib/cmake/oc/ocConfigVersion.cmake",
    ] {
        assert!(prefix.join(f).is_file(), "{f} not installed");
    }
    let pc = std::fs::read_to_string(prefix.join("lib/pkgconfig/oc.pc")).unwrap();
    assert!(pc.contains(&format!("prefix={}", prefix.display())), "{pc}");
    assert!(pc.contains("Libs: -L${libdir} -loc_capi"), "{pc}");
    // Bad invocations are errors that say what is wrong, and install nothing.
    let empty = scratch("install-bad").join("prefix");
    for (args, says) in [
        (vec![], "--prefix"),
        (
            vec!["--prefix", empty.to_str().unwrap(), "--bogus"],
            "--bogus",
        ),
        (
            vec![
                "--prefix",
                empty.to_str().unwrap(),
                "--lib-dir",
                "/nonexistent",
            ],
            "cargo build",
        ),
        (
            vec!["--prefix", empty.to_str().unwrap(), "--name", "a b"],
            "--name",
        ),
    ] {
        let (code, err) = install(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    assert!(
        !empty.exists(),
        "a rejected install wrote {}",
        empty.display()
    );
}

#[test]
fn a_c_program_builds_with_pkg_config_against_the_installed_library() {
    if !have("pkg-config") {
        eprintln!("pkg-config is not installed: this part is skipped");
        return;
    }
    let prefix = installed("install-pkg-config");
    let flags = Command::new("pkg-config")
        .args(["--cflags", "--libs", "--static", "oc"])
        .env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig"))
        .output()
        .expect("pkg-config runs");
    assert!(flags.status.success());
    let flags = String::from_utf8(flags.stdout).unwrap();
    let exe = scratch("install-pkg-config-exe").join("rti");
    let out = Command::new("cc")
        .args(["-O1", "-std=c99"])
        .arg(examples_dir().join("c/rti_figure_eight.c"))
        .arg("-o")
        .arg(&exe)
        .args(flags.split_whitespace())
        .arg(format!("-Wl,-rpath,{}", prefix.join("lib").display()))
        .output()
        .expect("cc runs");
    assert!(
        out.status.success(),
        "cc {flags}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = run(&exe, &["20", "20"]);
    assert!(text.contains("# N = 20, 20 steps"), "{text}");
}

#[test]
fn a_cmake_project_finds_the_installed_package() {
    if !have("cmake") {
        eprintln!("cmake is not installed: this part is skipped");
        return;
    }
    let prefix = installed("install-cmake");
    let build = scratch("install-cmake-build");
    let cmake = |args: &[&str]| {
        let out = Command::new("cmake")
            .args(args)
            .output()
            .expect("cmake runs");
        (
            out.status.success(),
            format!(
                "{}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            ),
        )
    };
    let source = examples_dir().join("cmake");
    let (ok, log) = cmake(&[
        "-S",
        source.to_str().unwrap(),
        "-B",
        build.to_str().unwrap(),
        &format!("-DCMAKE_PREFIX_PATH={}", prefix.display()),
    ]);
    assert!(ok, "{log}");
    let (ok, log) = cmake(&["--build", build.to_str().unwrap()]);
    assert!(ok, "{log}");
    let c = run(&build.join("rti_figure_eight"), &["20", "20"]);
    assert!(c.contains("# N = 20, 20 steps"), "{c}");
    let cpp = run(&build.join("mpc_node"), &["20"]);
    assert!(cpp.contains("# 20 steps"), "{cpp}");
    // A version above the installed one is refused.
    let newer = scratch("install-cmake-newer");
    std::fs::write(
        newer.join("CMakeLists.txt"),
        "cmake_minimum_required(VERSION 3.16)\nproject(p C)\nfind_package(oc 99 REQUIRED)\n",
    )
    .unwrap();
    let (ok, log) = cmake(&[
        "-S",
        newer.to_str().unwrap(),
        "-B",
        newer.join("build").to_str().unwrap(),
        &format!("-DCMAKE_PREFIX_PATH={}", prefix.display()),
    ]);
    assert!(!ok && log.contains("oc"), "{log}");
}
