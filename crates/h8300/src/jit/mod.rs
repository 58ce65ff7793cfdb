//! A JIT for blocks of H8/300 code (feature `jit`; docs/jit.md). The
//! interpreter stays the reference: a block runs compiled only when it
//! gives the same bus accesses at the same state counts, else the
//! instruction goes through the interpreter as usual.
//!
//! A block (`scan.rs`) is a run of up to 32 common instructions
//! from memory whose fetches are plain ([`Bus::fetch_cost`]), ending before
//! anything else or after a conditional branch, an indirect jump or call,
//! or a return. It goes on into calls and jumps whose target is known
//! (BSR, JSR/JMP @aa:16, BRA), and at the return of a call it went into an
//! RTS checks the address it popped: the call's return address goes on
//! there, any other leaves the block with the interpreter's fetch at it. `emit.rs` turns it into
//! one Cranelift function that keeps R0–R7 and the five flags in host
//! registers, adds up fetch and internal states at compile time and charges
//! them right before each data access (inline for plain memory the bus
//! offers, [`FastMemory`], else through a call into the bus, `tramp.rs`), so
//! every access sees the state count the interpreter gives it. A block that
//! branches back to its start loops while the budget covers another pass.
//! A block is entered only when the owner's budget ([`Bus::run_budget`])
//! covers its worst case, so no boundary inside it could have stopped the
//! interpreter; after any access that shortens the budget (or writes
//! watched code) it leaves after that instruction.
//!
//! Coherence: compiling watches every word a block depends on (its code and
//! the words it leaves prefetched); a write to one makes
//! [`Bus::take_code_dirty`] true and every block is dropped before the next
//! one runs, and the block in flight leaves after the writing instruction.
//! The prefetch register after a block holds the compiled (old) word, as
//! the interpreter's fetch before the store did.

mod emit;
mod scan;
mod tramp;
mod watch;

pub use watch::CodeWatch;

use cranelift_jit::{JITBuilder, JITModule};

use crate::{Bus, Cpu, Outcome, RunState};

/// Most instructions in one block.
pub(crate) const MAX_INSNS: usize = 32;
/// No block is entered with less budget than this: the owner is about to
/// stop anyway.
const MIN_BUDGET: u64 = 16;
/// Visits of a start address before its block is compiled (cold code runs
/// interpreted: compiling one block costs 250–800 microseconds, roughly what
/// 10,000 runs of a short block save). 32 K was best of 1 K, 8 K and 32 K
/// for blocks that ended at every call; since blocks go into calls, 8 K is
/// best of 8 K, 16 K and 32 K on the firmware rows (docs/performance.md,
/// "Issue 9, sixth pass").
const HOT: u32 = 8192;
/// `map` value: no block starts here (first instruction not compiled).
const NONE: u32 = u32::MAX;
/// `map` values from here on are block indices.
const BLOCK_BASE: u32 = 0x1_0000;
/// Compiled blocks kept before everything is dropped and compiled again.
const MAX_BLOCKS: usize = 16 * 1024;

/// A compiled block: `(r, ccr, bus, budget, fast)` → `prefetch | count << 32
/// | residual states << 48` (states charged after its last bus call).
type BlockFn = unsafe extern "C" fn(*mut u16, *mut u8, *mut u8, u64, *const FastMemory) -> u64;

/// Plain memory compiled code reads and writes without a bus call
/// ([`Bus::fast_memory`]): up to two [`FastRegion`]s, the bus's clock at
/// `now` (each access adds its states) and the bits of [`CodeWatch`] at
/// `watch` (a write to a marked word, an odd word address or any address
/// outside the regions goes through the bus). The JIT asks for it at the
/// start of each `run_jit` and after every `take_code_dirty` that is true: a
/// bus must make that true whenever a region moves or its costs change.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FastMemory {
    /// The bus's state counter.
    pub now: *mut u64,
    /// [`CodeWatch::bits`] (32 K bits, one per word).
    pub watch: *const u64,
    /// The regions (`len` 0: unused).
    pub regions: [FastRegion; 2],
}

/// One region of [`FastMemory`]: `len` bytes from address `base` at `mem`,
/// the first `write_len` of them writable, each access costing
/// `byte_states` or `word_states`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FastRegion {
    /// The first byte.
    pub mem: *mut u8,
    /// Address of the first byte.
    pub base: u32,
    /// Bytes readable.
    pub len: u32,
    /// Bytes writable (from `base`).
    pub write_len: u32,
    /// States of a byte access there.
    pub byte_states: u32,
    /// States of a word access there.
    pub word_states: u32,
}

impl FastRegion {
    /// No region.
    pub const NONE: FastRegion = FastRegion {
        mem: std::ptr::null_mut(),
        base: 0,
        len: 0,
        write_len: 0,
        byte_states: 0,
        word_states: 0,
    };
}

impl FastMemory {
    /// No fast memory: every access goes through the bus.
    pub const NONE: FastMemory = FastMemory {
        now: std::ptr::null_mut(),
        watch: std::ptr::null(),
        regions: [FastRegion::NONE; 2],
    };
}

/// One compiled block.
#[derive(Clone, Copy)]
struct Compiled {
    f: BlockFn,
    /// Its first word (must be the prefetched one).
    w1: u16,
    /// Worst-case states of the whole block.
    max: u32,
    /// Instructions in it.
    len: u32,
}

/// Counts for reports and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JitStats {
    /// Blocks compiled.
    pub compiled: u64,
    /// Start addresses found not compilable.
    pub refused: u64,
    /// Times every block was dropped (a watched word written, fetch costs changed).
    pub flushes: u64,
    /// Blocks run.
    pub blocks_run: u64,
    /// Instructions run inside blocks.
    pub insns_run: u64,
    /// Host time spent compiling, in microseconds.
    pub compile_us: u64,
}

/// The compiled code of one CPU: not state (a clone, a loaded state or a
/// new bus type starts empty and compiles again).
pub struct Jit {
    module: Option<JITModule>,
    /// Per even address: a visit count below [`HOT`], [`NONE`], or
    /// [`BLOCK_BASE`] + block index.
    map: Vec<u32>,
    blocks: Vec<Compiled>,
    /// The bus type the code was compiled for (its read trampoline).
    key: usize,
    stats: JitStats,
    /// Visits before compiling ([`HOT`] unless set).
    hot: u32,
    ctx: Option<cranelift_codegen::Context>,
    fctx: cranelift_frontend::FunctionBuilderContext,
    /// Set when the host cannot run Cranelift code: interpret only.
    broken: bool,
    /// [`scan::starts_after`] of every op (one load per interpreted instruction).
    starts: [bool; 256],
    /// The bus's fast memory, asked at the start of each run and after
    /// every change of the memory map (which makes `take_code_dirty` true).
    fast: FastMemory,
}

// SAFETY: the JIT's code and data are owned by `module` alone; nothing is
// shared with another thread, and the code pointers are only called by the
// owner of `&mut Jit`. `fast` points into the bus only during `run_jit`,
// which asks for it again at its start.
unsafe impl Send for Jit {}
// SAFETY: through `&Jit` only plain data is read (`stats`, `block_at`, the
// `Debug` and `Clone` impls: counts, the map and the block table); the
// module (with its `RefCell`s), the compile contexts, `fast`'s pointers and
// the code are reached only through `&mut Jit`. So the feature keeps a
// machine `Sync` as it is without it (features must be additive).
unsafe impl Sync for Jit {}

impl Default for Jit {
    fn default() -> Self {
        Self::new()
    }
}

impl Clone for Jit {
    /// A clone compiles again (code is not state).
    fn clone(&self) -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for Jit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Jit")
            .field("blocks", &self.blocks.len())
            .field("stats", &self.stats)
            .finish()
    }
}

impl Drop for Jit {
    fn drop(&mut self) {
        self.free();
    }
}

impl Jit {
    /// No code yet.
    pub fn new() -> Self {
        Jit {
            module: None,
            map: Vec::new(),
            blocks: Vec::new(),
            key: 0,
            stats: JitStats::default(),
            hot: HOT,
            ctx: None,
            fctx: cranelift_frontend::FunctionBuilderContext::new(),
            broken: false,
            fast: FastMemory::NONE,
            starts: starts_table(),
        }
    }

    /// Compile a block on its `n`th visit (1 to 0xFFFF; tests compile early).
    pub fn set_threshold(&mut self, n: u32) {
        self.hot = n.clamp(1, BLOCK_BASE - 1);
    }

    /// What the JIT did so far.
    pub fn stats(&self) -> JitStats {
        self.stats
    }

    /// The number of instructions of the compiled block at `pc`, if there is one.
    pub fn block_at(&self, pc: u16) -> Option<u32> {
        let v = *self.map.get(usize::from(pc >> 1))?;
        (v >= BLOCK_BASE && v != NONE).then(|| self.blocks[(v - BLOCK_BASE) as usize].len)
    }

    fn free(&mut self) {
        if let Some(m) = self.module.take() {
            // SAFETY: no pointer into the module's code outlives this: the
            // blocks that hold them are cleared with it, and no block is
            // running (this is only called between blocks).
            unsafe { m.free_memory() };
        }
        self.blocks.clear();
        self.map.clear();
        self.ctx = None;
    }

    /// Ask the bus for its fast memory; blocks compiled for another region
    /// or other costs are dropped (they decided accesses to known
    /// addresses for the old one).
    #[inline]
    fn refresh_fast<B: Bus>(&mut self, bus: &mut B) {
        let f = bus.fast_memory().unwrap_or(FastMemory::NONE);
        let key = |f: &FastMemory| {
            f.regions
                .map(|r| (r.base, r.len, r.write_len, r.byte_states, r.word_states))
        };
        if key(&f) != key(&self.fast) {
            self.flush();
        }
        self.fast = f;
    }

    /// Drop every block.
    pub fn flush(&mut self) {
        if !self.blocks.is_empty() || !self.map.is_empty() {
            self.stats.flushes += 1;
        }
        self.free();
    }

    fn module(&mut self) -> Option<&mut JITModule> {
        if self.module.is_none() && !self.broken {
            match new_module() {
                Some(m) => self.module = Some(m),
                None => self.broken = true,
            }
        }
        self.module.as_mut()
    }

    /// Run the block at the prefetched instruction if there is one and the
    /// budget allows: the instructions it ran, else `None` (nothing done).
    #[inline]
    fn try_block<B: Bus>(&mut self, cpu: &mut Cpu, bus: &mut B) -> Option<u64> {
        let pc = (cpu.prefetch >> 16) as u16;
        if pc & 1 != 0 {
            return None;
        }
        if self.map.is_empty() {
            self.map = vec![0; 0x8000];
        }
        // Visits of cold code are counted before anything else is asked:
        // no block runs there, so the checks below can wait for one that may.
        let slot = usize::from(pc >> 1);
        let v = self.map[slot];
        if v == NONE {
            return None;
        }
        if v < BLOCK_BASE && v + 1 < self.hot {
            self.map[slot] = v + 1;
            return None;
        }
        if bus.take_code_dirty() {
            // Every block is dropped (the map with them): count again.
            self.flush();
            // The memory map may have changed (SYSCR.RAME).
            self.refresh_fast(bus);
            return None;
        }
        let budget = bus.run_budget();
        if budget < MIN_BUDGET {
            return None;
        }
        let key = tramp::key::<B>();
        if key != self.key {
            self.flush();
            self.key = key;
            return None;
        }
        let b = if v >= BLOCK_BASE {
            self.blocks[(v - BLOCK_BASE) as usize]
        } else {
            self.compile(bus, cpu, pc)?
        };
        if u64::from(b.max) > budget || b.w1 != cpu.prefetch as u16 {
            return None;
        }
        // SAFETY: `f` was compiled by `emit` for bus type `B` (checked by
        // `key`) and reads and writes only the eight registers, the CCR byte,
        // the bus behind the pointer (through the trampolines) and the
        // memory and clock `fast` names, which the bus handed out at the
        // start of this `run_jit` (the bus is borrowed for all of it, so
        // they did not move) or after the last change of its memory map.
        let out = unsafe {
            (b.f)(
                cpu.r.as_mut_ptr(),
                &mut cpu.ccr,
                (bus as *mut B).cast::<u8>(),
                budget,
                &self.fast,
            )
        };
        let residual = (out >> 48) as u32;
        if residual != 0 {
            bus.internal(residual);
        }
        cpu.prefetch = out & 0xFFFF_FFFF;
        let n = (out >> 32) & 0xFFFF;
        self.stats.blocks_run += 1;
        self.stats.insns_run += n;
        Some(n)
    }

    /// Compile the block at `pc` (called on its `HOT`th visit).
    #[cold]
    fn compile<B: Bus>(&mut self, bus: &mut B, cpu: &Cpu, pc: u16) -> Option<Compiled> {
        let slot = usize::from(pc >> 1);
        if bus.fetch_cost(pc).is_none() || bus.code_peek(pc) != cpu.prefetch as u16 {
            // Not plain memory, or a store changed the word after its
            // prefetch: ask again later.
            self.map[slot] = if bus.fetch_cost(pc).is_none() {
                NONE
            } else {
                0
            };
            return None;
        }
        if self.blocks.len() >= MAX_BLOCKS {
            self.flush();
            self.map = vec![0; 0x8000];
        }
        let Some(block) = scan::scan(bus, cpu.tables, pc) else {
            self.stats.refused += 1;
            self.map[slot] = NONE;
            return None;
        };
        let max = block.max;
        let w1 = block.insns[0].w1;
        let t0 = std::time::Instant::now();
        let mut ctx = self.ctx.take();
        let mut fctx = std::mem::take(&mut self.fctx);
        let fast = self.fast;
        let f = self.module().and_then(|module| {
            let ctx = ctx.get_or_insert_with(|| cranelift_module::Module::make_context(module));
            emit::compile::<B>(module, ctx, &mut fctx, &block, &fast)
        });
        self.ctx = ctx;
        self.fctx = fctx;
        self.stats.compile_us += t0.elapsed().as_micros() as u64;
        let Some(f) = f else {
            self.stats.refused += 1;
            self.map[slot] = NONE;
            return None;
        };
        for &w in &block.watched {
            bus.watch_code(w);
        }
        let c = Compiled {
            f,
            w1,
            max,
            len: block.insns.len() as u32,
        };
        self.map[slot] = BLOCK_BASE + self.blocks.len() as u32;
        self.blocks.push(c);
        self.stats.compiled += 1;
        Some(c)
    }
}

/// Whether blocks compile `op` (the forms the differential tests draw from).
pub fn compiles(op: crate::table::Op) -> bool {
    scan::compiles(op)
}

/// Whether `op` ends a block (a branch, call or return).
pub fn ends_block(op: crate::table::Op) -> bool {
    scan::ends_block(op)
}

/// [`scan::starts_after`] for every op the dispatch table holds.
fn starts_table() -> [bool; 256] {
    let mut t = [true; 256];
    for &op in crate::table::tables().l1.iter() {
        t[op as usize] = scan::starts_after(op);
    }
    t
}

/// A JIT module for the host, `None` when Cranelift does not support it.
fn new_module() -> Option<JITModule> {
    use cranelift_codegen::settings::{self, Configurable};
    let mut flags = settings::builder();
    flags.set("opt_level", "none").ok()?;
    flags.set("use_colocated_libcalls", "false").ok()?;
    flags.set("is_pic", "false").ok()?;
    flags.set("enable_verifier", "false").ok()?;
    let isa = cranelift_native::builder()
        .ok()?
        .finish(settings::Flags::new(flags))
        .ok()?;
    Some(JITModule::new(JITBuilder::with_isa(
        isa,
        cranelift_module::default_libcall_names(),
    )))
}

impl Cpu {
    /// [`Cpu::run`] with compiled blocks where they fit: the same
    /// registers, memory, bus accesses and state counts after each run, the
    /// same stops. `cont` is asked between blocks and interpreted
    /// instructions, not inside a block: the bus's [`Bus::run_budget`] must
    /// be what `cont` allows (a bus that answers 0 runs everything interpreted).
    pub fn run_jit<B: Bus>(
        &mut self,
        bus: &mut B,
        jit: &mut Jit,
        mut cont: impl FnMut(&mut B, u16) -> bool,
    ) -> (u64, Outcome) {
        if self.state == RunState::Sleeping {
            return (0, Outcome::Sleep);
        }
        if !cont(bus, self.pc) {
            return (0, Outcome::Executed);
        }
        if self.prefetch >> 16 != u64::from(self.pc) {
            self.fetch_next(bus, self.pc);
            self.sync_pc();
        }
        self.blocked = false;
        jit.refresh_fast(bus);
        let tables = self.tables;
        let mut n = 0;
        // Blocks are looked up where one may start: at the start of the
        // run, after a block, and after an interpreted instruction that
        // ends blocks or is never compiled ([`scan::starts_after`]).
        let mut look = true;
        let out = loop {
            match look.then(|| jit.try_block(self, bus)).flatten() {
                Some(k) => n += k,
                None => {
                    n += 1;
                    look = jit.starts[tables.l1[usize::from(self.prefetch as u16)] as usize];
                    if self.execute(bus, tables) {
                        break self.outcome;
                    }
                }
            }
            if !cont(bus, (self.prefetch >> 16) as u16) {
                break Outcome::Executed;
            }
        };
        self.sync_pc();
        (n, out)
    }
}
