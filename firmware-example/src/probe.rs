//! Markers for counting executed instructions under QEMU.
//!
//! QEMU models no cycles (DWT CYCCNT reads 0), so the cost of a controller
//! step is measured as executed instructions: `scripts/mcu-icount.sh` loads a
//! TCG plugin that counts instructions between a call of [`ncap_probe_start`]
//! and the next call of [`ncap_probe_end`] (looked up by symbol name).

// The markers are inline assembly (a side effect the optimiser must keep)
// and differ in length, so the linker cannot fold them into one address.

/// Start of a measured window. Never inlined, so it has an address.
#[no_mangle]
#[inline(never)]
pub extern "C" fn ncap_probe_start() {
    cortex_m::asm::nop();
}

/// End of a measured window.
#[no_mangle]
#[inline(never)]
pub extern "C" fn ncap_probe_end() {
    cortex_m::asm::nop();
    cortex_m::asm::nop();
}

/// Run `f` inside a measured window.
#[inline(always)]
pub fn measure<T>(f: impl FnOnce() -> T) -> T {
    ncap_probe_start();
    let r = f();
    ncap_probe_end();
    r
}
