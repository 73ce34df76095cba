//! Choose `memory.x` for the board and put it where the linker finds it.
//! (A memory.x in the crate root would silently win, so there is none.)
//!
//! The board is a `board-*` feature, or by default the compilation
//! target's first board in `scripts/boards.tsv`, which also gives each
//! board's memory (one table for every tool):
//!
//! | target | default board | others |
//! |---|---|---|
//! | thumbv6m-none-eabi | `board-m0` (micro:bit, nRF51) | |
//! | thumbv7m-none-eabi | `board-m3` (mps2-an385) | |
//! | thumbv7em-none-eabihf | `board-m4f` (mps2-an386) | `board-m7` (mps2-an500) |
//! | thumbv8m.main-none-eabihf | `board-m33` (mps2-an505) | `board-m55` (mps3-an547) |
use std::path::PathBuf;

/// A board of `scripts/boards.tsv`: its name, its target, and its memory.
struct Board {
    name: String,
    target: String,
    /// FLASH origin and length, RAM origin and length, as MEMORY writes them.
    memory: [String; 4],
}

/// The table every tool reads (`scripts/boards.tsv`, one row per board);
/// the memory is its last four columns.
fn boards(table: &str) -> Vec<Board> {
    table
        .lines()
        .enumerate()
        .filter(|(_, row)| !row.starts_with('#') && !row.trim().is_empty())
        .map(|(i, row)| {
            let f: Vec<&str> = row.split('\t').collect();
            let [name, target, _, _, _, _, _, _, flash, flash_len, ram, ram_len] = f[..] else {
                panic!(
                    "scripts/boards.tsv line {}: {} tab-separated fields, not 12",
                    i + 1,
                    f.len()
                );
            };
            Board {
                name: name.to_owned(),
                target: target.to_owned(),
                memory: [flash, flash_len, ram, ram_len].map(str::to_owned),
            }
        })
        .collect()
}

fn main() {
    let table_path = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"))
        .join("../scripts/boards.tsv");
    let table = std::fs::read_to_string(&table_path)
        .unwrap_or_else(|e| panic!("{}: {e}", table_path.display()));
    println!("cargo:rerun-if-changed={}", table_path.display());
    let all = boards(&table);
    let target = std::env::var("TARGET").unwrap_or_default();
    let chosen: Vec<&Board> = all
        .iter()
        .filter(|b| {
            let feature = format!("CARGO_FEATURE_BOARD_{}", b.name.to_uppercase());
            std::env::var_os(feature).is_some()
        })
        .collect();
    // Without a feature: the target's first board in the table.
    let board = match chosen.as_slice() {
        [] => all.iter().find(|b| b.target == target),
        [one] => Some(*one),
        _ => panic!("more than one board-* feature: choose one"),
    };
    let Some(board) = board else {
        let targets: Vec<&str> = all.iter().map(|b| b.target.as_str()).collect();
        panic!("no board for target {target}: build for one of {targets:?}");
    };
    if board.target != target {
        panic!(
            "board-{} needs target {}, not {target}",
            board.name, board.target
        );
    }
    let small = ["0x08000000", "64K", "0x20000000", "16K"].map(str::to_owned);
    let [flash, flash_len, ram, ram_len] = if std::env::var_os("CARGO_FEATURE_SMALL_MCU").is_some()
    {
        // e.g. a 64 KB / 16 KB Cortex-M4F part.
        small
    } else {
        board.memory.clone()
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
