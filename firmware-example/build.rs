//! Choose `memory.x` by feature and put it where the linker finds it.
//! (A memory.x in the crate root would silently win, so there is none.)
use std::path::PathBuf;

fn main() {
    let layout = if std::env::var_os("CARGO_FEATURE_SMALL_MCU").is_some() {
        // e.g. a 64 KB / 16 KB Cortex-M4F part.
        "MEMORY\n{\n  FLASH : ORIGIN = 0x08000000, LENGTH = 64K\n  RAM : ORIGIN = 0x20000000, LENGTH = 16K\n}\n"
    } else {
        // QEMU mps2-an386: code memory at 0, SRAM at 0x20000000.
        "MEMORY\n{\n  FLASH : ORIGIN = 0x00000000, LENGTH = 4M\n  RAM : ORIGIN = 0x20000000, LENGTH = 4M\n}\n"
    };
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join("memory.x"), layout).expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    // defmt's linker script exists only when defmt is a dependency.
    if std::env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
