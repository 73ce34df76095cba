//! A panic-free defmt global logger: frames go to the host file
//! `ncap-defmt.bin` over semihosting (decode with
//! `defmt-print -e target/thumbv7em-none-eabihf/release/ncap-firmware < ncap-defmt.bin`).
//!
//! defmt-semihosting's logger panics on re-entrant use, which would put a
//! panicking branch into the firmware; this one has none, so the defmt build
//! links with `panic-never` too. Re-entrance could only come from a fault
//! handler (frames are written with interrupts disabled); it parks the core,
//! which is what `panic-halt` would do.

use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use cortex_m_semihosting::{nr, syscall};

#[defmt::global_logger]
struct Logger;

static TAKEN: AtomicBool = AtomicBool::new(false);
static INTERRUPTS_WERE_ON: AtomicBool = AtomicBool::new(false);
/// Host file descriptor + 1 (0: not opened yet, usize::MAX: unavailable).
static FD: AtomicUsize = AtomicUsize::new(0);

struct EncoderCell(core::cell::UnsafeCell<defmt::Encoder>);
// SAFETY: the encoder is only touched between acquire and release, with
// interrupts disabled on this single-core MCU, so never concurrently.
unsafe impl Sync for EncoderCell {}
static ENCODER: EncoderCell = EncoderCell(core::cell::UnsafeCell::new(defmt::Encoder::new()));

fn host_write(bytes: &[u8]) {
    let mut fd = FD.load(Ordering::Relaxed);
    if fd == 0 {
        let name = b"ncap-defmt.bin\0";
        // SAFETY: SYS_OPEN reads the NUL-terminated name during the call.
        let r = unsafe {
            syscall!(
                OPEN,
                name.as_ptr(),
                nr::open::W_TRUNC_BINARY,
                name.len() - 1
            )
        } as isize;
        fd = if r < 0 { usize::MAX } else { r as usize + 1 };
        FD.store(fd, Ordering::Relaxed);
    }
    if fd != usize::MAX {
        // SAFETY: SYS_WRITE reads `bytes` during the call; errors are dropped
        // (defmt requires writes never to fail).
        let _ = unsafe { syscall!(WRITE, fd - 1, bytes.as_ptr(), bytes.len()) };
    }
}

// SAFETY: acquire/release bracket every frame with interrupts disabled, so
// frames never interleave; the encoder is only used inside that bracket.
unsafe impl defmt::Logger for Logger {
    fn acquire() {
        let was_on = cortex_m::register::primask::read().is_active();
        cortex_m::interrupt::disable();
        if TAKEN.swap(true, Ordering::Acquire) {
            // Re-entered from a fault handler: nothing sane left to do.
            loop {
                cortex_m::asm::wfi();
            }
        }
        INTERRUPTS_WERE_ON.store(was_on, Ordering::Relaxed);
        // SAFETY: we hold the logger (TAKEN) with interrupts off.
        unsafe { (*ENCODER.0.get()).start_frame(host_write) };
    }

    unsafe fn flush() {}

    unsafe fn release() {
        // SAFETY: called once per acquire, while we hold the logger.
        unsafe { (*ENCODER.0.get()).end_frame(host_write) };
        TAKEN.store(false, Ordering::Release);
        if INTERRUPTS_WERE_ON.load(Ordering::Relaxed) {
            // SAFETY: restores the interrupt state acquire() found.
            unsafe { cortex_m::interrupt::enable() };
        }
    }

    unsafe fn write(bytes: &[u8]) {
        // SAFETY: only called between acquire and release.
        unsafe { (*ENCODER.0.get()).write(bytes, host_write) };
    }
}
