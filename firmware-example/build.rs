//! Choose `memory.x` for the board and put it where the linker finds it.
//! (A memory.x in the crate root would silently win, so there is none.)
//!
//! The board is a `board-*` feature, or by default the QEMU machine of the
//! compilation target (`scripts/boards.tsv` lists them all):
//!
//! | target | default board | others |
//! |---|---|---|
//! | thumbv6m-none-eabi | `board-m0` (micro:bit, nRF51) | |
//! | thumbv7m-none-eabi | `board-m3` (mps2-an385) | |
//! | thumbv7em-none-eabihf | `board-m4f` (mps2-an386) | `board-m7` (mps2-an500) |
//! | thumbv8m.main-none-eabihf | `board-m33` (mps2-an505) | `board-m55` (mps3-an547) |
use std::path::PathBuf;

/// A board: its name, the targets it accepts, and its memory.
struct Board {
    name: &'static str,
    targets: &'static [&'static str],
    /// FLASH origin and length, RAM origin and length.
    memory: (&'static str, &'static str, &'static str, &'static str),
}

const BOARDS: &[Board] = &[
    // nRF51822: 256 KB flash at 0, 16 KB RAM.
    Board {
        name: "m0",
        targets: &["thumbv6m-none-eabi"],
        memory: ("0x00000000", "256K", "0x20000000", "16K"),
    },
    // MPS2 AN385/AN386/AN500: 4 MB SSRAM1 at 0 for code, 4 MB SSRAM2/3 at
    // 0x20000000.
    Board {
        name: "m3",
        targets: &["thumbv7m-none-eabi"],
        memory: ("0x00000000", "4M", "0x20000000", "4M"),
    },
    Board {
        name: "m4f",
        targets: &["thumbv7em-none-eabihf"],
        memory: ("0x00000000", "4M", "0x20000000", "4M"),
    },
    Board {
        name: "m7",
        targets: &["thumbv7em-none-eabihf"],
        memory: ("0x00000000", "4M", "0x20000000", "4M"),
    },
    // AN505 (SSE-200): the core boots secure; SSRAM1's secure alias at
    // 0x10000000 holds code (the initial secure VTOR), SSRAM2's secure
    // alias at 0x38000000 the data.
    Board {
        name: "m33",
        targets: &["thumbv8m.main-none-eabihf"],
        memory: ("0x10000000", "4M", "0x38000000", "2M"),
    },
    // AN547 (SSE-300): ITCM's secure alias at 0x10000000 for code, DTCM's
    // secure alias at 0x30000000 for data.
    Board {
        name: "m55",
        targets: &["thumbv8m.main-none-eabihf"],
        memory: ("0x10000000", "512K", "0x30000000", "512K"),
    },
];

fn main() {
    let target = std::env::var("TARGET").unwrap_or_default();
    let chosen: Vec<&Board> = BOARDS
        .iter()
        .filter(|b| {
            let feature = format!("CARGO_FEATURE_BOARD_{}", b.name.to_uppercase());
            std::env::var_os(feature).is_some()
        })
        .collect();
    let board = match chosen.as_slice() {
        [] => BOARDS.iter().find(|b| b.targets.contains(&target.as_str())),
        [one] => Some(*one),
        _ => panic!("more than one board-* feature: choose one"),
    };
    let Some(board) = board else {
        panic!("no board for target {target}: build for one of {BOARDS_TARGETS}");
    };
    if !board.targets.contains(&target.as_str()) {
        panic!(
            "board-{} needs target {}, not {target}",
            board.name, board.targets[0]
        );
    }
    let (flash, flash_len, ram, ram_len) = if std::env::var_os("CARGO_FEATURE_SMALL_MCU").is_some()
    {
        // e.g. a 64 KB / 16 KB Cortex-M4F part.
        ("0x08000000", "64K", "0x20000000", "16K")
    } else {
        board.memory
    };
    let layout = format!(
        "MEMORY\n{{\n  FLASH : ORIGIN = {flash}, LENGTH = {flash_len}\n  RAM : ORIGIN = {ram}, LENGTH = {ram_len}\n}}\n"
    );
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::write(out.join("memory.x"), layout).expect("write memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    // The firmware names its board in its banner.
    println!("cargo:rustc-env=NCAP_BOARD={}", board.name);
    // defmt's linker script exists only when defmt is a dependency.
    if std::env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
    println!("cargo:rerun-if-changed=build.rs");
}

const BOARDS_TARGETS: &str =
    "thumbv6m-none-eabi, thumbv7m-none-eabi, thumbv7em-none-eabihf, thumbv8m.main-none-eabihf";
