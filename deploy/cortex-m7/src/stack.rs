//! Stack high-water mark by painting: fill the unused stack with a pattern, run the code
//! under test, then find the deepest word that no longer holds the pattern.
//!
//! The stack grows down from `_stack_start` (top of RAM) towards `__sheap` (end of the
//! static data); both symbols come from cortex-m-rt's `link.x`. This is the only `unsafe`
//! in the firmware: raw volatile accesses to memory that no Rust object owns.

use core::ptr;

/// Pattern painted into the unused stack; unlikely as a return address or a float.
const PAINT: u32 = 0xC0DE_5AFE;

/// Bytes just below the current stack pointer left unpainted: the painting function's own
/// callees may still use them.
const MARGIN_BYTES: usize = 256;

extern "C" {
    /// End of `.bss`/`.uninit`: the lowest address the stack may reach.
    static __sheap: u32;
    /// Initial stack pointer (top of RAM).
    static _stack_start: u32;
}

fn stack_floor() -> usize {
    // SAFETY: only the address of the linker symbol is taken; it is never read.
    ptr::addr_of!(__sheap) as usize
}

/// Initial stack pointer, i.e. the top of the stack.
pub fn stack_top() -> usize {
    // SAFETY: as above, the symbol's address is its value.
    ptr::addr_of!(_stack_start) as usize
}

/// Bytes between the end of the static data and the top of RAM (the stack's room).
pub fn stack_room_bytes() -> usize {
    stack_top() - stack_floor()
}

/// Paints every word from the stack floor up to `MARGIN_BYTES` below the current stack
/// pointer. Call with no interrupts enabled (this firmware enables none).
#[inline(never)]
pub fn paint() {
    let sp = cortex_m::register::msp::read() as usize;
    let high = (sp - MARGIN_BYTES) & !3;
    let mut p = stack_floor();
    while p < high {
        // SAFETY: `[floor, sp - MARGIN)` is RAM below every live stack frame and above every
        // static, so no Rust object lives there; the write is word-aligned.
        unsafe { ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Deepest stack use since [`paint`], in bytes below the top of the stack.
#[inline(never)]
pub fn high_water_bytes() -> usize {
    let mut p = stack_floor();
    let top = stack_top();
    // SAFETY: reads of word-aligned RAM between the statics and the stack top.
    while p < top && unsafe { ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}
