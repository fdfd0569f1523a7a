//! Builds the FMU's binary (rollmpc-ffi's cdylib, release) so that the extension can carry it:
//! `rollmpc fmu` then writes an FMU from an installed wheel, without a compiler or network.
//! The inner cargo has its own target directory (the outer one is locked by this build) under
//! the workspace's target/, so it is incremental across builds.
//!
//! Why a nested build and not a dependency: a crate cannot depend on another crate's cdylib on
//! stable cargo (artifact dependencies, `-Z bindeps`, are unstable: cargo's unstable-features
//! reference), maturin puts one Rust library into a wheel, and the extension itself cannot serve
//! as the FMU's binary (an abi3 extension leaves libpython's symbols to the loading process, so
//! an FMI importer that is not Python could not load it).

use std::env;
use std::path::PathBuf;
use std::process::Command;

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.join("../..").canonicalize().unwrap();
    for dir in ["crates/rollcore/src", "crates/rollcore/Cargo.toml", "crates/rollmpc-ffi/src", "crates/rollmpc-ffi/Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", root.join(dir).display());
    }
    let target_dir = root.join("target").join("fmu-binary");
    let cargo = env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(&root)
        .args(["build", "--release", "--locked", "-p", "rollmpc-ffi", "--lib"])
        .arg("--target-dir")
        .arg(&target_dir)
        // the outer build's settings for itself, not for this library
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("RUSTFLAGS")
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building the FMU binary (rollmpc-ffi) failed");
    let lib = target_dir.join("release").join("librollmpc.so");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("rollmpc_fmu.so");
    std::fs::copy(&lib, &out).unwrap_or_else(|e| panic!("copy {}: {e}", lib.display()));
}
