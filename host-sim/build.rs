//! Link Debian's MuJoCo 2.2.2, or fail with the command that installs it.
//!
//! The bindings are committed (scripts/gen-mujoco-bindings.sh), so this only
//! has to find the library. `MUJOCO_LIB_DIR` overrides the search.
use std::path::Path;

/// Record the git revision the binary is built from, for weights provenance
/// (a run started from any directory still knows which code produced it).
fn git_revision() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for f in [".git/HEAD", ".git/index"] {
        println!("cargo:rerun-if-changed={}", root.join(f).display());
    }
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(&root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    let rev = match git(&["rev-parse", "HEAD"]) {
        Some(rev) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{rev}-dirty")
            } else {
                rev
            }
        }
        None => String::new(),
    };
    println!("cargo:rustc-env=NCAP_GIT_REVISION={rev}");
}

fn main() {
    git_revision();
    println!("cargo:rerun-if-env-changed=MUJOCO_LIB_DIR");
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
