//! The calls compiled code makes into the bus: one per bus access, each
//! charging the fetch and internal states added up since the last access
//! first, and answering whether the block must leave after the instruction.
//!
//! `meta` packs the states to charge before the access (bits 15–0) and the
//! worst-case states the block may still need (bits 31–16): when the budget
//! left is smaller (the access ended the owner's run or moved its deadline)
//! or watched code was written, the result has [`STOP`] set.

use crate::{AccessKind, Bus};

/// Result bit: leave the block after this instruction.
pub(super) const STOP: u32 = 1 << 16;

/// Identifies the bus type compiled code was made for.
pub(super) fn key<B: Bus>() -> usize {
    read8::<B> as *const () as usize
}

/// `bus` as the bus it is.
///
/// # Safety
/// `bus` is the `&mut B` that `Jit::try_block` passed to the block.
#[inline(always)]
unsafe fn bus<'a, B: Bus>(bus: *mut u8) -> &'a mut B {
    // SAFETY: see the function's contract; the reference lives for one call.
    unsafe { &mut *bus.cast::<B>() }
}

#[inline(always)]
fn before<B: Bus>(bus: &mut B, pc: u32, meta: u32) {
    let pre = meta & 0xFFFF;
    if pre != 0 {
        bus.internal(pre);
    }
    bus.instruction_start(pc as u16);
}

#[inline(always)]
fn after<B: Bus>(bus: &B, meta: u32) -> u32 {
    if bus.run_budget() < u64::from(meta >> 16) || bus.code_dirty() {
        STOP
    } else {
        0
    }
}

/// Word address for a word access of `kind`: an odd one is reported first.
#[inline(always)]
fn even<B: Bus>(bus: &mut B, addr: u32, kind: AccessKind) -> u16 {
    let a = addr as u16;
    if a & 1 != 0 {
        bus.odd_address(a, kind);
    }
    a & 0xFFFE
}

pub(super) extern "C" fn read8<B: Bus>(b: *mut u8, addr: u32, pc: u32, meta: u32) -> u32 {
    // SAFETY: called only by compiled code with the bus it was given.
    let b = unsafe { bus::<B>(b) };
    before(b, pc, meta);
    let v = b.read8(addr as u16);
    u32::from(v) | after(b, meta)
}

pub(super) extern "C" fn write8<B: Bus>(b: *mut u8, addr: u32, v: u32, pc: u32, meta: u32) -> u32 {
    // SAFETY: as for `read8`.
    let b = unsafe { bus::<B>(b) };
    before(b, pc, meta);
    b.write8(addr as u16, v as u8);
    after(b, meta)
}

/// The kind of a word access: a push or pop when `stack` ≠ 0, else word data.
fn word_kind(stack: u32) -> AccessKind {
    if stack != 0 {
        AccessKind::Stack
    } else {
        AccessKind::Word
    }
}

/// Word data read (`kind` Word) or pop (`kind` Stack), by `stack` ≠ 0.
pub(super) extern "C" fn read16<B: Bus>(
    b: *mut u8,
    addr: u32,
    pc: u32,
    meta: u32,
    stack: u32,
) -> u32 {
    // SAFETY: as for `read8`.
    let b = unsafe { bus::<B>(b) };
    before(b, pc, meta);
    let kind = word_kind(stack);
    let a = even(b, addr, kind);
    let v = b.read16(a, kind);
    u32::from(v) | after(b, meta)
}

/// Word data write or push, as [`read16`].
pub(super) extern "C" fn write16<B: Bus>(
    b: *mut u8,
    addr: u32,
    v: u32,
    pc: u32,
    meta: u32,
    stack: u32,
) -> u32 {
    // SAFETY: as for `read8`.
    let b = unsafe { bus::<B>(b) };
    before(b, pc, meta);
    let kind = word_kind(stack);
    let a = even(b, addr, kind);
    b.write16(a, v as u16, kind);
    after(b, meta)
}

/// The fetch at a jump target known only at run time (JMP/JSR @Rn, RTS):
/// an odd target is reported, then the word at the even address is read as
/// a fetch. Returns `(address << 16) | word`, the new prefetch register.
pub(super) extern "C" fn fetch<B: Bus>(b: *mut u8, addr: u32, pc: u32, meta: u32) -> u32 {
    // SAFETY: as for `read8`.
    let b = unsafe { bus::<B>(b) };
    before(b, pc, meta);
    let a = even(b, addr, AccessKind::Fetch);
    let w = b.read16(a, AccessKind::Fetch);
    (u32::from(a) << 16) | u32::from(w)
}
