//! The Cortex-M boards the firmware runs on under QEMU: one table,
//! `scripts/boards.tsv`, read here and by the scripts that build and measure
//! the firmware (`scripts/firmware.sh`, `scripts/mcu-cost.sh`), so a board
//! is added in one place.

use std::path::PathBuf;
use std::sync::OnceLock;

const TABLE: &str = include_str!("../../../../scripts/boards.tsv");

/// One board: how to build for it and how QEMU runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Board {
    /// Short name (`m0`, `m3`, `m4f`, `m7`, `m33`, `m55`).
    pub name: String,
    /// The Rust target triple.
    pub target: String,
    /// `-C target-cpu`, when the target's default is not the core.
    pub target_cpu: Option<String>,
    /// QEMU's `-machine`.
    pub machine: String,
    /// QEMU's `-cpu`.
    pub qemu_cpu: String,
    /// The floating-point unit (`none` for soft float).
    pub fpu: String,
    /// Core clock of the modelled board in MHz (QEMU models no time).
    pub clock_mhz: f64,
    /// The modelled part or FPGA image.
    pub part: String,
    /// The memory the firmware links for (build.rs writes it as memory.x):
    /// FLASH origin and length, RAM origin and length, as MEMORY spells them.
    pub memory: [String; 4],
}

/// A board that is not in the table, or a malformed table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardError {
    /// No such board.
    #[error("unknown board '{name}' (scripts/boards.tsv has: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names there are.
        known: String,
    },
    /// A row of `scripts/boards.tsv` does not parse.
    #[error("scripts/boards.tsv line {line}: {why}")]
    Table {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        why: String,
    },
}

fn parse(table: &str) -> Result<Vec<Board>, BoardError> {
    let mut boards = Vec::new();
    for (i, row) in table.lines().enumerate() {
        if row.starts_with('#') || row.trim().is_empty() {
            continue;
        }
        let bad = |why: String| BoardError::Table { line: i + 1, why };
        let f: Vec<&str> = row.split('\t').collect();
        let [name, target, cpu, machine, qemu_cpu, fpu, clock, part, flash, flash_len, ram, ram_len] =
            f[..]
        else {
            return Err(bad(format!("{} tab-separated fields, not 12", f.len())));
        };
        let clock_mhz: f64 = clock
            .parse()
            .ok()
            .filter(|c: &f64| c.is_finite() && *c > 0.0)
            .ok_or_else(|| bad(format!("clock '{clock}' is not a positive number")))?;
        if boards.iter().any(|b: &Board| b.name == name) {
            return Err(bad(format!("board '{name}' twice")));
        }
        boards.push(Board {
            name: name.into(),
            target: target.into(),
            target_cpu: (cpu != "-").then(|| cpu.to_owned()),
            machine: machine.into(),
            qemu_cpu: qemu_cpu.into(),
            fpu: fpu.into(),
            clock_mhz,
            part: part.into(),
            memory: [flash, flash_len, ram, ram_len].map(str::to_owned),
        });
    }
    Ok(boards)
}

impl Board {
    /// Every board of `scripts/boards.tsv`, in its order.
    pub fn all() -> Result<&'static [Board], BoardError> {
        static BOARDS: OnceLock<Result<Vec<Board>, BoardError>> = OnceLock::new();
        match BOARDS.get_or_init(|| parse(TABLE)) {
            Ok(b) => Ok(b),
            Err(e) => Err(e.clone()),
        }
    }

    /// The board called `name`.
    pub fn named(name: &str) -> Result<&'static Board, BoardError> {
        let all = Self::all()?;
        all.iter()
            .find(|b| b.name == name)
            .ok_or_else(|| BoardError::Unknown {
                name: name.into(),
                known: all
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// The Cortex-M4F (QEMU mps2-an386), the firmware's default board.
    pub fn m4f() -> Result<&'static Board, BoardError> {
        Self::named("m4f")
    }

    /// Where `scripts/firmware.sh NAME build --release` puts the ELFs,
    /// relative to the repository root.
    pub fn release_dir(&self) -> PathBuf {
        let base = PathBuf::from("firmware-example/target");
        let base = if self.name == "m4f" {
            base
        } else {
            base.join("boards").join(&self.name)
        };
        base.join(&self.target).join("release")
    }

    /// QEMU's arguments before the ELF: machine, CPU, semihosting on stdio.
    pub fn qemu_args(&self) -> Vec<String> {
        let fixed = [
            "-nographic",
            "-monitor",
            "none",
            "-serial",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
            "-kernel",
        ];
        ["-machine", &self.machine, "-cpu", &self.qemu_cpu]
            .into_iter()
            .chain(fixed)
            .map(str::to_owned)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_table_parses_with_every_cortex_m_class() {
        let names: Vec<&str> = Board::all()
            .unwrap()
            .iter()
            .map(|b| b.name.as_str())
            .collect();
        assert_eq!(names, ["m0", "m3", "m4f", "m7", "m33", "m55"]);
        let m7 = Board::named("m7").unwrap();
        assert_eq!(m7.target, "thumbv7em-none-eabihf");
        assert_eq!(m7.target_cpu.as_deref(), Some("cortex-m7"));
        assert_eq!(m7.machine, "mps2-an500");
        // AN505 boots secure: code and data at the secure aliases.
        let m33 = Board::named("m33").unwrap();
        assert_eq!(m33.memory, ["0x10000000", "4M", "0x38000000", "2M"]);
        assert_eq!(
            Board::m4f().unwrap().release_dir(),
            PathBuf::from("firmware-example/target/thumbv7em-none-eabihf/release")
        );
        assert_eq!(
            Board::named("m0").unwrap().release_dir(),
            PathBuf::from("firmware-example/target/boards/m0/thumbv6m-none-eabi/release")
        );
    }

    #[test]
    fn unknown_boards_and_bad_rows_are_errors() {
        let e = Board::named("m85").unwrap_err();
        assert!(e.to_string().contains("m0, m3, m4f"), "{e}");
        assert!(matches!(
            parse("m0\tthumbv6m-none-eabi\n"),
            Err(BoardError::Table { line: 1, .. })
        ));
        let memory = "\t0x0\t256K\t0x20000000\t16K";
        let row = format!("m0\tt\t-\tmicrobit\tcortex-m0\tnone\tfast\tpart{memory}\n");
        assert!(matches!(
            parse(&row),
            Err(BoardError::Table { line: 1, .. })
        ));
        let row = format!("m0\tt\t-\tmicrobit\tcortex-m0\tnone\t16\tpart{memory}\n");
        // Without its memory columns a row is refused.
        let short = "m0\tt\t-\tmicrobit\tcortex-m0\tnone\t16\tpart\n";
        assert!(matches!(
            parse(short),
            Err(BoardError::Table { line: 1, .. })
        ));
        assert!(matches!(
            parse(&format!("# c\n{row}{row}")),
            Err(BoardError::Table { line: 3, .. })
        ));
        assert_eq!(parse(&row).unwrap()[0].target_cpu, None);
        assert_eq!(parse(&row).unwrap()[0].memory[3], "16K");
    }
}
