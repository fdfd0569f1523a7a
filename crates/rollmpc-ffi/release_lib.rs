// The release build of this crate's C library in a target directory of its own, one command for
// the two places that need the library while another cargo holds the workspace's target/: the
// Python extension's build script (the FMU's binary, crates/rollmpc-py/build.rs) and the C
// example's test (tests/c_example.rs). One command and one environment, so that whichever runs
// first builds the library and the other finds it fresh. Included with `include!`.

/// `cargo build --release -p rollmpc-ffi --lib` into `<root>/target/fmu-binary`, without the
/// outer build's settings for itself (outer_cargo_env.txt: its target directory, target and
/// flags); returns the command and the folder the library lands in.
fn release_lib_command(root: &std::path::Path) -> (std::process::Command, std::path::PathBuf) {
    let target_dir = root.join("target").join("fmu-binary");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "--release", "--locked", "-p", "rollmpc-ffi", "--lib"])
        .arg("--target-dir")
        .arg(&target_dir);
    for name in include_str!("outer_cargo_env.txt").lines().filter(|l| !l.is_empty() && !l.starts_with('#')) {
        cmd.env_remove(name.trim());
    }
    (cmd, target_dir.join("release"))
}
