//! Link Debian's MuJoCo 2.2.2, or fail with the command that installs it,
//! and compile `src/guard.c`, the wrappers that catch MuJoCo's fatal errors
//! in C.
//!
//! The bindings are committed (scripts/gen-mujoco-bindings.sh), so this only
//! has to find the library and its header. `MUJOCO_LIB_DIR` and
//! `MUJOCO_INCLUDE_DIR` override the search. The link directives reach
//! every binary that uses this crate.
use std::path::Path;

fn main() {
    println!("cargo:rerun-if-env-changed=MUJOCO_LIB_DIR");
    println!("cargo:rerun-if-env-changed=MUJOCO_INCLUDE_DIR");
    println!("cargo:rerun-if-changed=src/guard.c");
    let include = std::env::var("MUJOCO_INCLUDE_DIR").unwrap_or_else(|_| "/usr/include".into());
    if !Path::new(&include).join("mujoco/mujoco.h").exists() {
        eprintln!(
            "\nerror: mujoco/mujoco.h (MuJoCo 2.2.2) not found in {include}.\n\
             Install it with:  sudo apt-get install libmujoco-dev\n\
             (or `make deps`), or set MUJOCO_INCLUDE_DIR to the folder holding mujoco/.\n"
        );
        std::process::exit(1);
    }
    // Before the link directives below: the static archive of the
    // wrappers needs libmujoco after it.
    cc::Build::new()
        .file("src/guard.c")
        .include(&include)
        .std("c11")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("ncap_mujoco_guard");
    let dirs: Vec<String> = match std::env::var("MUJOCO_LIB_DIR") {
        Ok(d) => vec![d],
        Err(_) => [
            "/usr/lib/x86_64-linux-gnu",
            "/usr/lib/aarch64-linux-gnu",
            "/usr/lib",
            "/usr/local/lib",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
    };
    let found = dirs
        .iter()
        .find(|d| Path::new(d).join("libmujoco.so").exists());
    match found {
        Some(dir) => {
            println!("cargo:rustc-link-search=native={dir}");
            println!("cargo:rustc-link-lib=dylib=mujoco");
        }
        None => {
            eprintln!(
                "\nerror: libmujoco.so (MuJoCo 2.2.2) not found in {dirs:?}.\n\
                 Install it with:  sudo apt-get install libmujoco-dev\n\
                 (or `make deps`), or set MUJOCO_LIB_DIR to the folder holding libmujoco.so.\n"
            );
            std::process::exit(1);
        }
    }
}
