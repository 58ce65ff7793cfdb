//! Finding a block: which instructions, their words, the costs of the
//! fetches they make and their worst-case states.

use crate::table::{BitNum, BitOp, Op, Tables};
use crate::Bus;

use super::MAX_INSNS;

/// Worst-case states of a byte data access (an external byte with three
/// wait states; a register-field byte is 3).
pub(super) const BYTE_MAX: u32 = 6;
/// Worst-case states of a word access (data, stack, or a fetch at a target
/// known only at run time).
pub(super) const WORD_MAX: u32 = 12;
/// Internal states of MOV @Rn+ / @-Rn.
pub(super) const N_POSTINC: u32 = 2;
/// Internal states of MULXU and DIVXU.
pub(super) const N_MULDIV: u32 = 12;
/// Internal states of JMP/JSR @aa:16 and RTS.
pub(super) const N_BRANCH: u32 = 2;

/// One instruction of a block.
#[derive(Clone, Copy, Debug)]
pub(super) struct Insn {
    pub pc: u16,
    pub op: Op,
    pub w1: u16,
    /// Second word (4-byte forms), else 0.
    pub w2: u16,
    /// The bit operation of a 7C–7F form on memory.
    pub bit: Option<(BitOp, BitNum)>,
    /// States of the fetches at pc + 2 and pc + 4 (0 when not made).
    pub c2: u32,
    pub c4: u32,
    /// A branch target known at compile time (even), the cost of the fetch
    /// there and the word it reads.
    pub target: u16,
    pub ct: u32,
    pub tw: u16,
    /// Worst-case states.
    pub worst: u32,
    /// A jump, call or BRA whose target the block goes on at (`target`),
    /// or an RTS that goes on at `target` when it pops that address (the
    /// return of a call the block went into), else leaves.
    pub follow: bool,
}

/// A block found by [`scan`].
#[derive(Debug)]
pub(super) struct Block {
    pub insns: Vec<Insn>,
    /// Address after the last instruction and its word (the prefetch when
    /// the block does not end with a jump).
    pub end: u16,
    pub end_w1: u16,
    /// Words the block depends on.
    pub watched: Vec<u16>,
    /// Worst-case states of the whole block.
    pub max: u32,
}

/// How an op takes part in a block: `None` when it does not.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Runs and falls through.
    Plain,
    /// Ends the block (a branch, call or return).
    Last,
}

fn role(op: Op) -> Option<Role> {
    use Op::*;
    Some(match op {
        Nop | Stc | AddB | AddImm | AddW | AddxReg | AddxImm | Inc | Dec | Adds1 | Adds2
        | Subs1 | Subs2 | MovB | MovImm8 | MovW | MovImm16 | Shll | Shal | Shlr | Shar | Rotxl
        | Rotl | Rotxr | Rotr | OrReg | OrImm | XorReg | XorImm | AndReg | AndImm | Not | Neg
        | SubB | SubW | SubxReg | SubxImm | CmpB | CmpW | CmpImm | LoadAbs8 | StoreAbs8 | Mulxu
        | Divxu | LoadBInd | LoadBPostInc | LoadBDisp16 | LoadBAbs16 | LoadWInd | LoadWPostInc
        | LoadWDisp16 | LoadWAbs16 | StoreBInd | StoreBPreDec | StoreBDisp16 | StoreBAbs16
        | StoreWInd | StoreWPreDec | StoreWDisp16 | StoreWAbs16 | BsetImm | BsetReg | BnotImm
        | BnotReg | BclrImm | BclrReg | BtstImm | BtstReg | Bst | Bist | Bor | Bior | Bxor
        | Bixor | Band | Biand | Bld | Bild | Prefix => Role::Plain,
        Bcc | Bsr | Rts | JmpInd | JsrInd | JmpAbs | JsrAbs => Role::Last,
        _ => return None,
    })
}

pub(super) fn compiles(op: Op) -> bool {
    role(op).is_some()
}

/// Whether the instruction after `op` starts a block of its own: `op` ends
/// blocks (a branch, call or return) or is never compiled. After any other
/// interpreted instruction the next one is inside the would-be block that
/// just did not run, and looking it up would only grow a block per
/// address.
#[inline(always)]
pub(super) fn starts_after(op: Op) -> bool {
    role(op) != Some(Role::Plain)
}

pub(super) fn ends_block(op: Op) -> bool {
    role(op) == Some(Role::Last)
}

/// Length in bytes of an op a block may hold.
pub(super) fn length(op: Op) -> u16 {
    use Op::*;
    match op {
        MovImm16 | LoadBDisp16 | LoadBAbs16 | LoadWDisp16 | LoadWAbs16 | StoreBDisp16
        | StoreBAbs16 | StoreWDisp16 | StoreWAbs16 | Prefix | JmpAbs | JsrAbs => 4,
        _ => 2,
    }
}

/// Worst-case states of the data accesses and internal states of `op`
/// (the fetches are added by the caller).
fn worst_rest(op: Op, bit: Option<(BitOp, BitNum)>) -> u32 {
    use Op::*;
    match op {
        LoadAbs8 | StoreAbs8 | LoadBInd | LoadBDisp16 | LoadBAbs16 | StoreBInd | StoreBDisp16
        | StoreBAbs16 => BYTE_MAX,
        LoadBPostInc | StoreBPreDec => BYTE_MAX + N_POSTINC,
        LoadWInd | LoadWDisp16 | LoadWAbs16 | StoreWInd | StoreWDisp16 | StoreWAbs16 => WORD_MAX,
        LoadWPostInc | StoreWPreDec => WORD_MAX + N_POSTINC,
        Mulxu | Divxu => N_MULDIV,
        Prefix => match bit {
            Some((b, _)) if writes(b) => 2 * BYTE_MAX,
            _ => BYTE_MAX,
        },
        Bsr | JsrAbs => WORD_MAX + N_BRANCH,
        JmpAbs => N_BRANCH,
        JmpInd => WORD_MAX,
        JsrInd => 2 * WORD_MAX,
        Rts => 2 * WORD_MAX + N_BRANCH,
        _ => 0,
    }
}

/// Whether a bit operation writes its byte back.
pub(super) fn writes(op: BitOp) -> bool {
    matches!(
        op,
        BitOp::Bset | BitOp::Bclr | BitOp::Bnot | BitOp::Bst | BitOp::Bist
    )
}

/// The block starting at even `pc`, `None` when its first instruction
/// cannot be compiled.
pub(super) fn scan<B: Bus>(bus: &mut B, tables: &Tables, pc: u16) -> Option<Block> {
    let mut insns = Vec::new();
    let mut watched = Vec::new();
    let mut a = pc;
    let cost = |bus: &mut B, x: u16| bus.fetch_cost(x).map(u32::from);
    cost(bus, a)?;
    let mut last = false;
    // Return addresses of the calls followed into, innermost last.
    let mut calls: Vec<u16> = Vec::new();
    while insns.len() < MAX_INSNS && !last {
        let w1 = bus.code_peek(a);
        let op = tables.l1[usize::from(w1)];
        let Some(r) = role(op) else { break };
        let len = length(op);
        let Some(c2) = cost(bus, a.wrapping_add(2)) else {
            break;
        };
        let mut i = Insn {
            pc: a,
            op,
            w1,
            w2: 0,
            bit: None,
            c2,
            c4: 0,
            target: 0,
            ct: 0,
            tw: 0,
            worst: 0,
            follow: false,
        };
        if len == 4 {
            let Some(c4) = cost(bus, a.wrapping_add(4)) else {
                break;
            };
            i.c4 = c4;
            i.w2 = bus.code_peek(a.wrapping_add(2));
        }
        if op == Op::Prefix {
            if i.w2 & 0x000F != 0 {
                break;
            }
            let o = tables.l2[usize::from((w1 >> 8) - 0x7C) * 512 + usize::from(i.w2 >> 7)];
            let Some(k) = o.bit_kind() else { break };
            i.bit = Some(k);
        }
        // A target known now: Bcc's (left as is, so an odd one is not
        // compiled), BSR's (fetched at the even address), JMP/JSR @aa:16's.
        let target = match op {
            Op::Bcc => {
                let t = a.wrapping_add(2).wrapping_add(w1 as u8 as i8 as u16);
                if t & 1 != 0 {
                    break;
                }
                Some(t)
            }
            Op::Bsr => Some(a.wrapping_add(2).wrapping_add(w1 as u8 as i8 as u16) & 0xFFFE),
            Op::JmpAbs | Op::JsrAbs => {
                if i.w2 & 1 != 0 {
                    break;
                }
                Some(i.w2)
            }
            _ => None,
        };
        if let Some(t) = target {
            let Some(ct) = cost(bus, t) else { break };
            i.target = t;
            i.ct = ct;
            i.tw = bus.code_peek(t);
            watched.push(t);
        }
        i.worst = i.c2 + i.c4 + i.ct + worst_rest(op, i.bit);
        // Where the block goes on: a call, jump or BRA to a target known
        // now is followed (a BRA to the block's start is its loop, left to
        // the emitter); an RTS returns to the innermost call followed, if any.
        let fall = a.wrapping_add(len);
        let mut next = fall;
        match op {
            Op::Bsr | Op::JsrAbs | Op::JmpAbs if insns.len() + 1 < MAX_INSNS => {
                i.follow = true;
                if op != Op::JmpAbs {
                    calls.push(fall);
                }
                next = i.target;
            }
            // BRA goes on at its target. (Going on past a conditional
            // branch, leaving when taken, made blocks longer and slower to
            // compile than they saved on the firmware rows:
            // docs/performance.md.)
            Op::Bcc if w1 >> 8 == 0x40 && i.target != pc && insns.len() + 1 < MAX_INSNS => {
                i.follow = true;
                next = i.target;
            }
            Op::Rts => {
                if let Some(ret) = calls.pop() {
                    let Some(ct) = cost(bus, ret) else { break };
                    i.follow = true;
                    i.target = ret;
                    i.ct = ct;
                    i.tw = bus.code_peek(ret);
                    watched.push(ret);
                    next = ret;
                }
            }
            _ => {}
        }
        watched.push(a);
        if len == 4 {
            watched.push(a.wrapping_add(2));
        }
        insns.push(i);
        a = next;
        last = r == Role::Last && !i.follow;
    }
    if insns.is_empty() {
        return None;
    }
    let end_w1 = bus.code_peek(a);
    // The word after the block is its prefetch unless it ends with a jump
    // elsewhere (a Bcc's fall-through is that word too).
    let jumps = insns
        .last()
        .is_some_and(|i| ends_block(i.op) && i.op != Op::Bcc && !i.follow);
    if !jumps {
        watched.push(a);
    }
    let max = insns.iter().map(|i| i.worst).sum();
    Some(Block {
        insns,
        end: a,
        end_w1,
        watched,
        max,
    })
}
