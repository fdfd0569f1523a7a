//! include/rollmpc.h is what cbindgen makes of src/ now. `ROLLMPC_BLESS=1 cargo test -p
//! rollmpc-ffi --test header` rewrites it after a deliberate change of the C API.

use std::path::PathBuf;

#[test]
fn header_is_current() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut made = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not read the crate")
        .write(&mut made);
    let made = String::from_utf8(made).unwrap();
    let path = dir.join("include/rollmpc.h");
    if std::env::var_os("ROLLMPC_BLESS").is_some() {
        std::fs::write(&path, &made).unwrap();
    }
    let kept = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        kept == made,
        "include/rollmpc.h is not current: run ROLLMPC_BLESS=1 cargo test -p rollmpc-ffi --test header"
    );
    for name in ["rollmpc_mpc_new", "rollmpc_mpc_step", "rollmpc_estimator_update", "rollmpc_last_error", "RollmpcMpcTuning"] {
        assert!(made.contains(name), "{name} missing from the header");
    }
    assert!(!made.contains("fmi2DoStep"), "the FMI functions belong to fmi2Functions.h, not this header");
}
