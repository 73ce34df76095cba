//! Stack high-water mark: cortex-m-rt's `paint-stack` fills the stack with
//! `0xCCCC_CCCC` before `main`; the deepest word no longer painted tells how
//! much stack the program has used so far.

extern "C" {
    static _stack_start: u32;
    static _stack_end: u32;
}

/// Bytes of stack used so far (since reset).
pub fn high_water_mark() -> usize {
    // Only the addresses of the linker symbols are taken (no read): safe.
    let (top, bottom) = {
        (
            core::ptr::addr_of!(_stack_start) as usize,
            core::ptr::addr_of!(_stack_end) as usize,
        )
    };
    let mut addr = bottom;
    while addr < top {
        // SAFETY: [bottom, top) is the stack region of RAM per the linker
        // script; word-aligned (both symbols are asserted 4-aligned), readable.
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        addr += 4;
    }
    top - addr
}
