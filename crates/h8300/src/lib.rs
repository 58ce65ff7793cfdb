//! Hitachi H8/300 CPU core.
//!
//! Executes every H8/300 instruction form with exact CCR results and charges
//! time only through the [`Bus`]: every fetch, vector read, stack access,
//! data access and internal state is one call, so the bus decides what each
//! costs (see `docs/cpu.md`). One instruction table ([`table::FORMS`]) drives
//! decode, execution and the disassembler ([`disasm`]).

#![warn(missing_docs)]

mod bus;
pub mod disasm;
mod exec;
#[cfg(feature = "jit")]
pub mod jit;
pub mod table;
pub mod testbus;

pub use bus::{AccessKind, Bus};

/// CCR bit masks.
pub mod ccr {
    /// Interrupt mask.
    pub const I: u8 = 0x80;
    /// User bit (no hardware function).
    pub const UI: u8 = 0x40;
    /// Half carry.
    pub const H: u8 = 0x20;
    /// User bit (no hardware function).
    pub const U: u8 = 0x10;
    /// Negative.
    pub const N: u8 = 0x08;
    /// Zero.
    pub const Z: u8 = 0x04;
    /// Overflow.
    pub const V: u8 = 0x02;
    /// Carry.
    pub const C: u8 = 0x01;
}

/// What one call to [`Cpu::step`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Outcome {
    /// An instruction ran.
    Executed,
    /// SLEEP ran: the CPU is now asleep until [`Cpu::exception`] wakes it.
    Sleep,
    /// The word at `pc` is not an H8/300 instruction. The CPU skipped it as a
    /// 2-state no-op; the owner reports it.
    Illegal {
        /// Address of the undefined word.
        pc: u16,
        /// The undefined (first) word.
        word: u16,
    },
}

/// Whether the CPU is executing or stopped by SLEEP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RunState {
    /// Executing instructions.
    Running,
    /// Stopped by SLEEP until an interrupt.
    Sleeping,
}

/// Address of the reset vector.
pub const RESET_VECTOR: u16 = 0x0000;
/// Report an odd word address to the bus and return it with bit 0 cleared.
#[inline(always)]
fn word_addr<B: Bus>(bus: &mut B, addr: u16, kind: AccessKind) -> u16 {
    if addr & 1 != 0 {
        bus.odd_address(addr, kind);
    }
    addr & 0xFFFE
}

/// `prefetch` value meaning "no word held": bit 32 set, so its address
/// field never equals a 16-bit PC.
const NO_PREFETCH: u64 = 1 << 32;
/// Stack pointer register number (R7).
pub const SP: usize = 7;

/// Index of byte register `n` (0–7 = RnH, 8–F = RnL) in the host bytes of
/// `Cpu::r` (the rule [`BYTE_INDEX`] tabulates).
const fn byte_index_rule(n: u16) -> u8 {
    let low = (n >> 3) & 1;
    let low_byte_first = cfg!(target_endian = "little") as u16;
    (((n & 7) << 1) | (low ^ low_byte_first)) as u8
}

/// [`byte_index_rule`] for every register field: one load instead of five
/// operations per byte-register access (docs/performance.md, "Issue 9,
/// sixth pass").
static BYTE_INDEX: [u8; 16] = {
    let mut t = [0u8; 16];
    let mut n = 0;
    while n < 16 {
        t[n] = byte_index_rule(n as u16);
        n += 1;
    }
    t
};

/// Index of byte register `n` (its low four bits) in the host bytes of
/// `Cpu::r`: one byte load or store instead of a shift and a merge.
#[inline(always)]
fn byte_index(n: u16) -> usize {
    usize::from(BYTE_INDEX[usize::from(n & 0xF)])
}

/// The CPU: registers, CCR, PC and the prefetched instruction word.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Cpu {
    /// General registers R0–R7 (R7 = SP).
    pub r: [u16; 8],
    /// Address of the next instruction to execute.
    pub pc: u16,
    /// Condition code register.
    pub ccr: u8,
    state: RunState,
    /// The first word of the next instruction, fetched by the previous one (h8300.md §6.1).
    /// `(address << 16) | word`, or [`NO_PREFETCH`]. One field written by one
    /// store, so reading it back never stalls on store forwarding.
    prefetch: u64,
    /// Set by an instruction that wrote CCR: no interrupt at this boundary.
    blocked: bool,
    /// Why the last instruction asked its caller to stop (see `execute`).
    outcome: Outcome,
    /// The static instruction tables: not state, set again on load.
    #[serde(skip, default = "table::tables")]
    tables: &'static table::Tables,
}

impl Default for Cpu {
    fn default() -> Self {
        Self::new()
    }
}

impl Cpu {
    /// A CPU as after power-on, before [`Cpu::reset`] has fetched the vector.
    pub fn new() -> Self {
        Cpu {
            r: [0; 8],
            pc: 0,
            ccr: ccr::I,
            state: RunState::Running,
            prefetch: NO_PREFETCH,
            blocked: false,
            outcome: Outcome::Executed,
            tables: table::tables(),
        }
    }

    /// Whether the last instruction ended a run early, and why (saved
    /// with the state: it is what [`Cpu::run`] returns for a stopped run).
    pub fn last_outcome(&self) -> Outcome {
        self.outcome
    }

    /// The raw prefetch register: `(address << 16) | word`, or bit 32 set
    /// when no word is held (for state comparisons in tests).
    pub fn prefetch_raw(&self) -> u64 {
        self.prefetch
    }

    /// Run or sleep.
    pub fn run_state(&self) -> RunState {
        self.state
    }

    /// Reset exception: CCR ← 0x80 (I set; the other bits are undefined on
    /// silicon, h8300.md §1 *verify*: we use 0), R0–R7 ← 0, PC ← word at
    /// 0x0000 (a branch-address read), then the first fetch at PC.
    pub fn reset<B: Bus>(&mut self, bus: &mut B) {
        self.r = [0; 8];
        self.ccr = ccr::I;
        self.state = RunState::Running;
        self.blocked = false;
        let pc = bus.read16(RESET_VECTOR, AccessKind::BranchAddr);
        self.fetch_target(bus, pc);
        self.sync_pc();
    }

    /// Execute one instruction. A sleeping CPU does nothing and returns
    /// [`Outcome::Sleep`] without bus cycles.
    #[inline]
    pub fn step<B: Bus>(&mut self, bus: &mut B) -> Outcome {
        if self.state == RunState::Sleeping {
            return Outcome::Sleep;
        }
        if self.prefetch >> 16 != u64::from(self.pc) {
            // Someone set `pc` directly (a loader or test): fetch the word
            // the previous instruction would have prefetched.
            self.fetch_next(bus, self.pc);
            self.sync_pc();
        }
        self.blocked = false;
        let stopped = self.execute(bus, self.tables);
        self.sync_pc();
        if stopped {
            self.outcome
        } else {
            Outcome::Executed
        }
    }

    /// Execute instructions while `cont(bus, pc)` (asked before each one, with
    /// the address of the instruction about to run) is true.
    /// Stops early, after the instruction, on SLEEP, an undefined word, or a
    /// CCR write (LDC/ANDC/ORC/XORC, and RTE, which restores CCR: an
    /// interrupt-acceptance boundary the owner may need to see). Returns the number of instructions executed and the outcome of
    /// the last (`Executed` when `cont` stopped the run, or none ran).
    /// The same as calling [`Cpu::step`] in a loop, but faster.
    pub fn run<B: Bus>(
        &mut self,
        bus: &mut B,
        mut cont: impl FnMut(&mut B, u16) -> bool,
    ) -> (u64, Outcome) {
        let mut n = 0;
        if self.state == RunState::Sleeping {
            return (0, Outcome::Sleep);
        }
        if !cont(bus, self.pc) {
            return (0, Outcome::Executed);
        }
        // Every instruction leaves a valid prefetch at PC and `cont` cannot
        // reach the CPU, so only the first instruction needs this check.
        if self.prefetch >> 16 != u64::from(self.pc) {
            self.fetch_next(bus, self.pc);
            self.sync_pc();
        }
        self.blocked = false;
        // Loaded once, not per instruction (the loop stores into `self`).
        let tables = self.tables;
        let out = loop {
            n += 1;
            if self.execute(bus, tables) {
                break self.outcome;
            }
            if !cont(bus, (self.prefetch >> 16) as u16) {
                break Outcome::Executed;
            }
        };
        self.sync_pc();
        (n, out)
    }

    /// [`Cpu::run`] without counting the instructions, for an owner that
    /// does not need the count (the MCU's run loop): the outcome only.
    /// The same loop; the count costs the MCU's loop about 2 % of its host
    /// instructions (docs/performance.md).
    pub fn run_outcome<B: Bus>(
        &mut self,
        bus: &mut B,
        mut cont: impl FnMut(&mut B, u16) -> bool,
    ) -> Outcome {
        if self.state == RunState::Sleeping {
            return Outcome::Sleep;
        }
        if !cont(bus, self.pc) {
            return Outcome::Executed;
        }
        if self.prefetch >> 16 != u64::from(self.pc) {
            self.fetch_next(bus, self.pc);
            self.sync_pc();
        }
        self.blocked = false;
        let tables = self.tables;
        let out = loop {
            if self.execute(bus, tables) {
                break self.outcome;
            }
            if !cont(bus, (self.prefetch >> 16) as u16) {
                break Outcome::Executed;
            }
        };
        self.sync_pc();
        out
    }

    /// True when an interrupt may not be accepted at this boundary (right after
    /// an instruction that wrote CCR: LDC, ANDC, ORC, XORC; h8300.md §7.2).
    pub fn interrupts_blocked(&self) -> bool {
        self.blocked
    }

    /// Interrupt exception entry through `vector` (h8300.md §7.2): discarded
    /// fetch at the return address, 2 internal states, push PC, push CCR as
    /// `(ccr << 8) | ccr`, I ← 1, vector read at `2 × vector`, 2 internal
    /// states, fetch at the handler. 14 states on-chip. Wakes a sleeping CPU.
    pub fn exception<B: Bus>(&mut self, bus: &mut B, vector: u8) {
        self.state = RunState::Running;
        self.blocked = false;
        let ret = self.pc;
        bus.read16(ret & 0xFFFE, AccessKind::Fetch);
        bus.internal(2);
        self.push(bus, ret);
        let c = u16::from(self.ccr);
        self.push(bus, (c << 8) | c);
        self.ccr |= ccr::I;
        let target = bus.read16(u16::from(vector) << 1, AccessKind::BranchAddr);
        bus.internal(2);
        self.fetch_target(bus, target);
        self.sync_pc();
    }

    /// Jump to `pc` from outside (loaders, tests), refilling the prefetch
    /// with one fetch. Also wakes a sleeping CPU.
    pub fn jump<B: Bus>(&mut self, bus: &mut B, pc: u16) {
        self.state = RunState::Running;
        self.blocked = false;
        self.fetch_next(bus, pc);
        self.sync_pc();
    }

    /// The prefetched first word of the next instruction, if one is held.
    pub fn prefetched(&self) -> Option<u16> {
        (self.prefetch & NO_PREFETCH == 0).then_some(self.prefetch as u16)
    }

    /// Drop the prefetched word, so the next [`Cpu::step`] fetches at PC
    /// again (for owners that rewrote memory at PC).
    pub fn flush_prefetch(&mut self) {
        self.prefetch = NO_PREFETCH;
    }

    /// Byte register `n` (0–7 = R0H–R7H, 8–F = R0L–R7L).
    #[inline(always)]
    pub fn r8(&self, n: u16) -> u8 {
        let i = byte_index(n);
        // SAFETY: `r` is 16 initialised bytes and `i` < 16.
        unsafe { *(self.r.as_ptr() as *const u8).add(i) }
    }

    /// Write byte register `n` (0–7 = R0H–R7H, 8–F = R0L–R7L).
    #[inline(always)]
    pub fn set_r8(&mut self, n: u16, v: u8) {
        let i = byte_index(n);
        // SAFETY: as in `r8`; any byte value is a valid half of a u16.
        unsafe { *(self.r.as_mut_ptr() as *mut u8).add(i) = v }
    }

    /// The last fetch of an instruction: read the first word at `addr` (bit 0
    /// cleared, h8300.md §2) and make it the next instruction. `pc` follows
    /// at the end of `step`/`run` ([`Cpu::sync_pc`]), not per instruction.
    #[inline(always)]
    fn fetch_next<B: Bus>(&mut self, bus: &mut B, addr: u16) {
        let addr = addr & 0xFFFE;
        let word = bus.read16(addr, AccessKind::Fetch);
        self.prefetch = (u64::from(addr) << 16) | u64::from(word);
    }

    /// `pc` ← the address of the prefetched word (after any fetch).
    #[inline(always)]
    fn sync_pc(&mut self) {
        self.pc = (self.prefetch >> 16) as u16;
    }

    /// Fetch at a jump, call, return or exception target: like
    /// [`Cpu::fetch_next`], but an odd target is reported to the bus first.
    #[inline(always)]
    fn fetch_target<B: Bus>(&mut self, bus: &mut B, addr: u16) {
        if addr & 1 != 0 {
            bus.odd_address(addr, AccessKind::Fetch);
        }
        self.fetch_next(bus, addr);
    }

    /// A fetch whose word is used inside the instruction (second word) or thrown away.
    #[inline(always)]
    fn fetch<B: Bus>(&mut self, bus: &mut B, addr: u16) -> u16 {
        bus.read16(addr & 0xFFFE, AccessKind::Fetch)
    }

    /// Push a word: SP −= 2, then the word at SP & 0xFFFE (h8300.md §8 item 14).
    #[inline(always)]
    fn push<B: Bus>(&mut self, bus: &mut B, v: u16) {
        let sp = self.r[SP].wrapping_sub(2);
        self.r[SP] = sp;
        let sp = word_addr(bus, sp, AccessKind::Stack);
        bus.write16(sp, v, AccessKind::Stack);
    }

    /// Pop a word from SP & 0xFFFE, then SP += 2.
    #[inline(always)]
    fn pop<B: Bus>(&mut self, bus: &mut B) -> u16 {
        let sp = self.r[SP];
        self.r[SP] = sp.wrapping_add(2);
        let sp = word_addr(bus, sp, AccessKind::Stack);
        bus.read16(sp, AccessKind::Stack)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testbus::FlatBus;

    /// RTE restores CCR (it may clear I), so `run` hands control back right
    /// after it, without blocking interrupts as LDC does; `pc` is the return address.
    #[test]
    fn run_stops_after_rte_without_blocking() {
        let mut bus = FlatBus::new();
        bus.logging = false;
        // 0x1000: nop; rte      stack at 0xFEFC: CCR word 0x0000, return 0x2000
        bus.load_words(0x1000, &[0x0000, 0x5670]);
        bus.load_words(0xFEFC, &[0x0000, 0x2000]);
        bus.load_words(0x2000, &[0x0000, 0x0000]);
        let mut cpu = Cpu::new();
        cpu.r[SP] = 0xFEFC;
        cpu.jump(&mut bus, 0x1000);
        assert_eq!(cpu.run(&mut bus, |_, _| true), (2, Outcome::Executed));
        assert_eq!((cpu.pc, cpu.ccr, cpu.r[SP]), (0x2000, 0x00, 0xFF00));
        assert!(!cpu.interrupts_blocked());
        // The next run carries on from the return address.
        let mut seen = Vec::new();
        let (n, _) = cpu.run(&mut bus, |_, pc| {
            seen.push(pc);
            seen.len() < 3
        });
        assert_eq!((n, seen), (2, vec![0x2000, 0x2002, 0x2004]));
    }

    /// `run_outcome` is `run` without the count: same stops, states, registers.
    #[test]
    fn run_outcome_matches_run() {
        let setup = || {
            let mut bus = FlatBus::new();
            bus.logging = false;
            // 0x1000: nop; nop; sleep
            bus.load_words(0x1000, &[0x0000, 0x0000, 0x0180]);
            let mut cpu = Cpu::new();
            cpu.jump(&mut bus, 0x1000);
            (cpu, bus)
        };
        let (mut a, mut abus) = setup();
        let (mut b, mut bbus) = setup();
        for limit in [3, 100] {
            let (_, oa) = a.run(&mut abus, |bus, _| bus.states < limit);
            let ob = b.run_outcome(&mut bbus, |bus, _| bus.states < limit);
            assert_eq!((oa, a.pc, abus.states), (ob, b.pc, bbus.states));
        }
        assert_eq!(b.run_outcome(&mut bbus, |_, _| true), Outcome::Sleep);
    }
}
