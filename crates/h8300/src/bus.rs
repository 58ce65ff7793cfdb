//! The CPU's view of memory. The bus, not the CPU, decides what an access costs.

/// What a word access is for (the I/J/K/M columns of the manual's timing tables).
/// Byte data accesses (L) use [`Bus::read8`]/[`Bus::write8`]; internal
/// operations (N) use [`Bus::internal`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AccessKind {
    /// Instruction fetch (I).
    Fetch,
    /// Branch-address read from the vector area: `@@aa:8` and exception vectors (J).
    BranchAddr,
    /// Stack push or pop (K).
    Stack,
    /// Word data (M).
    Word,
}

/// A memory bus as the CPU sees it. Each call is one bus cycle; the
/// implementation charges the states that cycle costs in the region it hits
/// and keeps the clock. Word addresses are always even: the CPU clears bit 0
/// before calling.
pub trait Bus {
    /// Byte data read (L).
    fn read8(&mut self, addr: u16) -> u8;
    /// Byte data write (L).
    fn write8(&mut self, addr: u16, value: u8);
    /// Word read of the given kind; `addr` is even.
    fn read16(&mut self, addr: u16, kind: AccessKind) -> u16;
    /// Word write of the given kind; `addr` is even.
    fn write16(&mut self, addr: u16, value: u16, kind: AccessKind);
    /// `states` states of internal operation (N), no bus cycle.
    fn internal(&mut self, states: u32);

    /// The guest made a word access of `kind` at the odd address `addr`
    /// (MOV.W data, a push or pop with odd SP, an `@@aa:8` entry at an odd
    /// aa), or jumped to an odd address (`kind` = `Fetch`). Called just
    /// before the access, which then goes to `addr & 0xFFFE` as on the
    /// hardware (h8300.md §2). Costs nothing; the default ignores it, an MCU
    /// may report it.
    #[inline(always)]
    fn odd_address(&mut self, addr: u16, kind: AccessKind) {
        let _ = (addr, kind);
    }

    // ---- the JIT's questions (feature `jit`; docs/jit.md). A bus that
    // answers `run_budget` with more than 0 lets `Cpu::run_jit` run compiled
    // blocks, which make no bus call per fetch. It must then answer
    // `fetch_cost` and `code_peek`, remember the words `watch_code` names,
    // and report a write to any of them (or a change of what a fetch costs)
    // through `code_dirty`/`take_code_dirty`. The defaults compile nothing:
    // every instruction goes through the bus.

    /// States the owner lets the run go on for from now (its deadline minus
    /// the current state), 0 when it must stop. A data access may lower it.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn run_budget(&self) -> u64 {
        0
    }

    /// The states an instruction fetch at even `addr` costs, when that
    /// fetch is plain memory (no side effect, a cost that changes only with
    /// a change `take_code_dirty` reports); `None` otherwise.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn fetch_cost(&mut self, addr: u16) -> Option<u8> {
        let _ = addr;
        None
    }

    /// The word at even `addr`, without time or side effects (asked only
    /// where `fetch_cost` answers `Some`).
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn code_peek(&mut self, addr: u16) -> u16 {
        let _ = addr;
        0
    }

    /// Report a later write to the word at even `addr` through `take_code_dirty`.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn watch_code(&mut self, addr: u16) {
        let _ = addr;
    }

    /// Whether a watched word was written (or fetch costs changed) since
    /// the last `take_code_dirty`, without forgetting it.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn code_dirty(&self) -> bool {
        false
    }

    /// [`Bus::code_dirty`], and when true forget it and every watch.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn take_code_dirty(&mut self) -> bool {
        false
    }

    /// Plain memory compiled code may access without a call (see
    /// [`crate::jit::FastMemory`] for how long it stays valid); `None`
    /// (the default): none.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn fast_memory(&mut self) -> Option<crate::jit::FastMemory> {
        None
    }

    /// Compiled code of the instruction at `pc` is about to make a bus
    /// access (for an owner that reports the PC of faults: `cont` of
    /// `Cpu::run_jit` is not asked inside a block).
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn instruction_start(&mut self, pc: u16) {
        let _ = pc;
    }
}
