//! Link Debian's MuJoCo 2.2.2, or fail with the command that installs it.
//!
//! The bindings are committed (scripts/gen-mujoco-bindings.sh), so this only
//! has to find the library. `MUJOCO_LIB_DIR` overrides the search.
use std::path::Path;

/// Record the git revision the binary is built from, for weights provenance
/// (a run started from any directory still knows which code produced it).
fn git_revision() {
    // The manifest directory cargo gives this run, not the one this script
    // was compiled in: a build script binary is reused by every checkout
    // sharing a target directory, and a compiled-in path would ask git
    // about a checkout that may be gone (the revision then went missing).
    let manifest = std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default();
    let root = Path::new(&manifest).join("..");
    // A commit changes the branch's ref, not HEAD (which names the branch).
    let branch = std::fs::read_to_string(root.join(".git/HEAD"))
        .ok()
        .and_then(|h| {
            h.strip_prefix("ref: ")
                .map(|r| format!(".git/{}", r.trim()))
        });
    for f in [".git/HEAD", ".git/index", ".git/packed-refs"]
        .into_iter()
        .map(String::from)
        .chain(branch)
        // A missing file would make cargo rerun this script on every build.
        .filter(|f| root.join(f).exists())
    {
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
