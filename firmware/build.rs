//! Chooses the board by the target and writes the build-time configuration.
//!
//! | target | board (QEMU machine) | memory.x | default scalar | default capacity |
//! |---|---|---|---|---|
//! | `thumbv6m-none-eabi` | `microbit` (Cortex-M0, 16 KiB RAM) | `memory/microbit.x` | `fixed` (I16F16) | 64 |
//! | `thumbv7em-none-eabihf` | `mps2-an386` (Cortex-M4F, 64 KiB RAM) | `memory/mps2-an386.x` | `f32` | 256 |
//!
//! Overrides, read at build time: `FALCON_FW_SCALAR` (`fixed` or `f32`), `FALCON_FW_CAPACITY`
//! (nodes), `FALCON_FW_SEED` (the experiment seed of `host-sim run --seed`), `FALCON_FW_TRIALS`.

use std::{env, fs, path::PathBuf};

fn main() {
    let target = env::var("TARGET").unwrap_or_default();
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let (board, scalar, capacity) = if target.starts_with("thumbv6m") {
        ("microbit", "fixed", 64)
    } else if target.starts_with("thumbv7em") {
        ("mps2-an386", "f32", 256)
    } else {
        panic!(
            "falcon-firmware builds for thumbv6m-none-eabi or thumbv7em-none-eabihf, not {target:?}"
        );
    };
    for var in [
        "FALCON_FW_SCALAR",
        "FALCON_FW_CAPACITY",
        "FALCON_FW_SEED",
        "FALCON_FW_TRIALS",
    ] {
        println!("cargo:rerun-if-env-changed={var}");
    }
    let scalar = env::var("FALCON_FW_SCALAR").unwrap_or_else(|_| scalar.into());
    let scalar_type = match scalar.as_str() {
        "fixed" => "fixed::types::I16F16",
        "f32" => "f32",
        other => panic!("FALCON_FW_SCALAR must be `fixed` or `f32`, not {other:?}"),
    };
    let number = |var: &str, default: u64| -> u64 {
        env::var(var).map_or(default, |v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{var} must be a number, not {v:?}"))
        })
    };
    let capacity = number("FALCON_FW_CAPACITY", capacity);
    let seed = number("FALCON_FW_SEED", 1);
    let trials = number("FALCON_FW_TRIALS", 3000);

    // memory.x for cortex-m-rt's link.x, found through the linker search path.
    let memory = format!("memory/{board}.x");
    println!("cargo:rerun-if-changed={memory}");
    fs::copy(&memory, out.join("memory.x")).expect("memory.x of the board");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=--nmagic");
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
    if env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        println!("cargo:rustc-link-arg-bins=-Tdefmt.x");
    }

    let config = format!(
        "/// The compilation target.\n\
         pub const TARGET: &str = {target:?};\n\
         /// The board (QEMU machine).\n\
         pub const BOARD: &str = {board:?};\n\
         /// The scalar's name, as `host-sim run --scalar` spells it.\n\
         pub const SCALAR_NAME: &str = {scalar:?};\n\
         /// The number type of the network.\n\
         pub type S = {scalar_type};\n\
         /// Maximum committed category nodes.\n\
         pub const CAPACITY: usize = {capacity};\n\
         /// The experiment seed (`host-sim run --seed`); this is run 0.\n\
         pub const SEED: u64 = {seed};\n\
         /// Online trials.\n\
         pub const TRIALS: u32 = {trials};\n"
    );
    fs::write(out.join("config.rs"), config).expect("write config.rs");
    println!("cargo:rerun-if-changed=build.rs");
}
