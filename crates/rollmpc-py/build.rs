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

include!("../rollmpc-ffi/release_lib.rs");

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.join("../..").canonicalize().unwrap();
    for dir in ["crates/rollcore/src", "crates/rollcore/Cargo.toml", "crates/rollmpc-ffi/src", "crates/rollmpc-ffi/Cargo.toml", "crates/rollmpc-ffi/release_lib.rs", "crates/rollmpc-ffi/outer_cargo_env.txt", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", root.join(dir).display());
    }
    let (mut build, lib_dir) = release_lib_command(&root);
    let status = build.status().expect("cargo runs");
    assert!(status.success(), "building the FMU binary (rollmpc-ffi) failed");
    let lib = lib_dir.join("librollmpc.so");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("rollmpc_fmu.so");
    std::fs::copy(&lib, &out).unwrap_or_else(|e| panic!("copy {}: {e}", lib.display()));
}
