//! Writes `rollmpc.pc` (pkg-config) beside the libraries cargo builds, so that a C build finds
//! the header and the library: `PKG_CONFIG_PATH=target/release pkg-config --cflags --libs
//! rollmpc` (docs/integration.md). The libraries land in the profile's folder,
//! three levels above OUT_DIR (target/<profile>/build/<pkg>-<hash>/out).
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let (Some(out), Some(manifest)) = (std::env::var_os("OUT_DIR"), std::env::var_os("CARGO_MANIFEST_DIR")) else {
        return;
    };
    let out = PathBuf::from(out);
    let Some(libdir) = out.ancestors().nth(3) else { return };
    let include = PathBuf::from(manifest).join("include");
    let version = std::env::var("CARGO_PKG_VERSION").unwrap_or_default();
    let pc = format!(
        "# written by crates/rollmpc-ffi/build.rs for the libraries of this folder\n\
         libdir={}\n\
         includedir={}\n\n\
         Name: rollmpc\n\
         Description: C API of rollmpc: roll-angle estimator and roll-over MPC (Jalali et al. 2018)\n\
         Version: {version}\n\
         Cflags: -I${{includedir}}\n\
         Libs: -L${{libdir}} -lrollmpc\n\
         Libs.private: -lpthread -ldl -lm\n",
        libdir.display(),
        include.display()
    );
    // a read-only or odd target folder must not fail the build: the .pc is a convenience
    let _ = std::fs::write(libdir.join("rollmpc.pc"), pc);
}
