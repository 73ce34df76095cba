//! Record the git revision this crate is built from (`NCAP_GIT_REVISION`),
//! which every weights file's provenance names.
use std::path::Path;

/// Record the git revision the binary is built from, for weights provenance
/// (a run started from any directory still knows which code produced it).
fn git_revision() {
    // The manifest directory cargo gives this run, not the one this script
    // was compiled in: a build script binary is reused by every checkout
    // sharing a target directory, and a compiled-in path would ask git
    // about a checkout that may be gone (the revision then went missing).
    let manifest = std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default();
    let root = Path::new(&manifest).join("../../..");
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
}
