//! The `ncap` binary: parse, run, report errors with a non-zero exit code.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Process-wide settings, before any thread exists.
    host_sim::train::process::configure();
    restore_sigpipe();
    remove_temporaries_on_interrupt();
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

/// SIGINT, SIGTERM and SIGHUP still end `ncap` by that signal (a training
/// run then resumes from its last checkpoint, as after a kill), and are
/// still ignored where the parent ignored them, but first
/// the temporaries of outputs not yet complete are removed, so an
/// interrupted `render` or plot leaves nothing beside its target.
///
/// The signals are blocked in every thread (threads inherit the mask of
/// this, the first) and taken by one thread with `sigwait`, which can then
/// do ordinary work: a signal handler could not take a lock. Child
/// processes (QEMU, MPI launchers) start with an empty mask: the standard
/// library resets it before `exec`.
fn remove_temporaries_on_interrupt() {
    #[cfg(target_os = "linux")]
    {
        const SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];
        /// The set holding `signals`.
        fn set_of(signals: &[libc::c_int]) -> libc::sigset_t {
            // SAFETY: sigset_t is plain data; sigemptyset initialises it
            // before sigaddset adds valid signal numbers to it.
            unsafe {
                let mut set: libc::sigset_t = std::mem::zeroed();
                libc::sigemptyset(&mut set);
                for &s in signals {
                    libc::sigaddset(&mut set, s);
                }
                set
            }
        }
        // A signal the parent set to be ignored (`nohup`'s SIGHUP, SIGINT
        // in a shell's background job) stays ignored: taking it would make
        // it end the process.
        let taken: Vec<libc::c_int> = SIGNALS
            .into_iter()
            .filter(|&s| {
                // SAFETY: queries the disposition only (a null new action);
                // `old` is a valid out pointer to plain data.
                unsafe {
                    let mut old: libc::sigaction = std::mem::zeroed();
                    libc::sigaction(s, std::ptr::null(), &mut old) == 0
                        && old.sa_sigaction != libc::SIG_IGN
                }
            })
            .collect();
        if taken.is_empty() {
            return;
        }
        let set = set_of(&taken);
        // SAFETY: called before any thread exists; only changes this
        // thread's mask, with a valid, initialised set.
        if unsafe { libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) } != 0 {
            return;
        }
        let waiter = std::thread::Builder::new()
            .name("interrupts".into())
            .spawn(move || loop {
                let mut signal = 0;
                // SAFETY: `set` is initialised and `signal` a valid out
                // pointer.
                if unsafe { libc::sigwait(&set, &mut signal) } != 0 {
                    continue;
                }
                host_sim::atomic::remove_live_temporaries();
                let one = set_of(&[signal]);
                // SAFETY: restores the signal's default action, unblocks it
                // in this thread only and raises it here: the process ends
                // by it, as it would have without this thread.
                unsafe {
                    libc::signal(signal, libc::SIG_DFL);
                    libc::pthread_sigmask(libc::SIG_UNBLOCK, &one, std::ptr::null_mut());
                    libc::raise(signal);
                }
            });
        if waiter.is_err() {
            // Without the waiter the signals must act as before.
            // SAFETY: as above, this thread's mask with a valid set.
            unsafe {
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
            }
        }
    }
}
