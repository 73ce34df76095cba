//! The `ncap` binary: parse, run, report errors with a non-zero exit code.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    restore_sigpipe();
    let cli = host_sim::cli::Cli::parse();
    match host_sim::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each cause once: the library's
/// errors already quote their source (`path: No such file …`), so a cause
/// whose text is already in the message is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !out.contains(&c) {
            out.push_str(": ");
            out.push_str(&c);
        }
    }
    out
}

/// End quietly when the reader of our output goes away (`ncap trace --out
/// /dev/stdout | head`), as Unix tools do, instead of panicking in
/// `println!`: Rust programs start with SIGPIPE ignored.
fn restore_sigpipe() {
    #[cfg(target_os = "linux")]
    // SAFETY: called first thing in main, before any thread exists;
    // `signal` only replaces the disposition of SIGPIPE with the default.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
