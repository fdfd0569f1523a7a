//! examples/c/example.c, compiled with the system C compiler against the header and the
//! library cargo just built (the flags from the rollmpc.pc the build wrote beside it), runs and
//! prints what the Rust core computes.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Command;

use rollcore::{MpcInput, MpcTuning, RolloverMpc, VehicleParams};

include!("../release_lib.rs");

fn run_example() -> HashMap<String, String> {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let root = crate_dir.join("../..");
    // `cargo test` builds this crate as an rlib only: build the C library itself, in a target
    // directory of its own (the test's is in use), by the command the Python extension's build
    // script builds the FMU's binary with: whichever runs first builds it, the other finds it fresh
    let (mut build, lib_dir) = release_lib_command(&root);
    let built = build.status().expect("cargo runs");
    assert!(built.success(), "building librollmpc failed");
    assert!(lib_dir.join("librollmpc.so").exists(), "no librollmpc.so in {}", lib_dir.display());
    // the build wrote rollmpc.pc beside the libraries: the flags come from pkg-config, as a
    // user's build takes them (docs/integration.md)
    assert!(lib_dir.join("rollmpc.pc").exists(), "no rollmpc.pc in {}", lib_dir.display());
    let flags = Command::new("pkg-config")
        .args(["--cflags", "--libs", "rollmpc"])
        .env("PKG_CONFIG_PATH", &lib_dir)
        .output()
        .expect("pkg-config runs");
    assert!(flags.status.success(), "pkg-config: {}", String::from_utf8_lossy(&flags.stderr));
    let flags = String::from_utf8(flags.stdout).unwrap();
    let flags: Vec<&str> = flags.split_whitespace().collect();
    assert!(flags.contains(&"-lrollmpc"), "{flags:?}");
    let exe = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("rollmpc_c_example");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .args(["-std=c99", "-D_POSIX_C_SOURCE=199309L", "-Wall", "-Wextra", "-Werror", "-O2"])
        .arg(root.join("examples/c/example.c"))
        .args(&flags)
        .arg(format!("-Wl,-rpath,{}", lib_dir.display()))
        .arg("-o")
        .arg(&exe)
        .status()
        .expect("the C compiler runs");
    assert!(status.success(), "{cc} failed on examples/c/example.c");
    let out = Command::new(&exe).output().unwrap();
    assert!(out.status.success(), "example failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once(' ').map(|(k, v)| (k.to_string(), v.to_string())))
        .collect()
}

#[test]
fn c_example_runs_and_agrees_with_the_core() {
    let kv = run_example();
    assert_eq!(kv["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(kv["bad_parameter_code"], "2");
    assert!(kv["bad_parameter_message"].contains("h_cg = -0.5"), "{}", kv["bad_parameter_message"]);
    assert_eq!(kv["bad_parameter_handle_is_null"], "1");
    assert_eq!(kv["status"], "solved");
    // 9 m/s² at 22 m/s, 0.09 rad steer: the predicted RI passes RI_max = 0.8, so the MPC
    // acts (an adjustment of some N·m at least)
    let adj: f64 = (0..4).map(|w| kv[&format!("torque_adjustment_{w}")].parse::<f64>().unwrap().abs()).sum();
    assert!(adj > 10.0, "no adjustment: {adj}");
    assert!(kv["roll_estimate"].parse::<f64>().unwrap() > 0.03);
    // the fixed state, bit for bit as the core gives it
    let mut mpc = RolloverMpc::new(VehicleParams::paper_equinox(), MpcTuning::paper_simulation()).unwrap();
    let out = mpc
        .step(&MpcInput { u: 22.0, v: -0.4, yaw_rate: 0.35, roll: 0.07, roll_rate: 0.05, steer: 0.06, driver_torque: [100.0; 4], brake_torque: [0.0; 4], lateral_accel: None, longitudinal_accel: None })
        .unwrap();
    for w in 0..4 {
        assert_eq!(kv[&format!("fixed_torque_{w}")].parse::<f64>().unwrap(), out.torque[w], "wheel {w}");
    }
    assert_eq!(kv["fixed_slack"].parse::<f64>().unwrap(), out.slack);
    assert_eq!(kv["nan_code"], "0");
    assert_eq!(kv["nan_status"], "degraded");
    assert_eq!(kv["nan_torque_finite"], "1");
    assert_eq!(kv["nan_strict_code"], "3");
    assert!(kv["nan_strict_message"].contains("yaw_rate"), "{}", kv["nan_strict_message"]);
    assert_eq!(kv["null_code"], "1");
    assert!(kv["step_us_p50"].parse::<f64>().unwrap() > 0.0);
}
