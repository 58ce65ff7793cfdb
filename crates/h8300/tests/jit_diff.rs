//! Differential test of the JIT (feature `jit`): random straight-line
//! programs of every form the JIT compiles, with random registers, CCR and
//! memory, looped so that their blocks get hot, run by the interpreter
//! (`Cpu::run`) and by `Cpu::run_jit` to the same series of deadlines. After
//! every slice (a random 1–60 states, so the slices end inside and between
//! blocks) registers, CCR, PC, prefetch register, run state, memory, the
//! state count and the log of every data access with the state count it
//! was made at must be equal. Address registers are random, so stores land
//! in the code (self-modifying code, stores into the prefetched word) and
//! jumps leave the loop into random memory (which both run the same way).

#![cfg(feature = "jit")]

use h8300::jit::{compiles, ends_block, Jit};
use h8300::table::{Form, FORMS};
use h8300::testbus::{Access, FlatBus};
use h8300::{AccessKind, Bus, Cpu, Outcome, RunState, SP};
use proptest::prelude::*;

/// Where the program starts.
const CODE: u16 = 0x1000;

/// What a [`LogBus`] offers compiled code as fast memory ([`Bus::fast_memory`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fast {
    /// Nothing: every data access goes through the bus and is logged.
    No,
    /// All of memory: inline accesses are not logged, so only states,
    /// registers and memory are compared.
    All,
    /// Two windows ([`WINDOWS`]) whose read and write ends lie just around
    /// the pointer the program walks from (0x8000): every access outside
    /// them must go through the bus, at the same state as interpreted;
    /// inside them only instructions run interpreted do.
    Windows,
}

/// `Fast::Windows`: base, length and writable length of the two regions,
/// placed so that a pointer walking from 0x8000 crosses their edges after
/// some dozens of passes, when the loop runs compiled: stores with `@-Rn`
/// walk down into the first, whose writable end is 192 bytes below 0x8000
/// (its readable end 128); loads with `@Rn+` walk up into the second, 64
/// bytes above it, and out of it 64 bytes later (its writable length is
/// odd: a word at its end is not writable inline, the byte before it is).
const WINDOWS: [(u16, u16, u16); 2] = [(0x7000, 0x0F80, 0x0F40), (0x8040, 0x0040, 0x003F)];

/// Whether a data access at `addr` (a word when `word`; a write when
/// `write`) falls inside a window of [`WINDOWS`].
fn in_window(addr: u16, word: bool, write: bool) -> bool {
    WINDOWS.iter().any(|&(base, len, write_len)| {
        let off = addr.wrapping_sub(base);
        let last = if word { off | 1 } else { off };
        last < if write { write_len } else { len }
    })
}

/// A log without the byte and word data accesses inside a window of
/// [`WINDOWS`] (a word access at an odd address, reported by `OddAddress`
/// just before, goes through the bus either way): what compiled code must
/// leave to the bus.
fn outside_windows(log: &[(u64, Access)]) -> Vec<(u64, Access)> {
    let mut out = Vec::new();
    let mut odd = false;
    for &(at, a) in log {
        let inside = match a {
            Access::Read8(addr, _) => in_window(addr, false, false),
            Access::Write8(addr, _) => in_window(addr, false, true),
            Access::Read16(addr, _, _) => !odd && in_window(addr, true, false),
            Access::Write16(addr, _, _) => !odd && in_window(addr, true, true),
            _ => false,
        };
        odd = matches!(a, Access::OddAddress(_, kind) if kind != AccessKind::Fetch);
        if !inside {
            out.push((at, a));
        }
    }
    out
}

/// A FlatBus that logs data accesses (not fetches or internal states, which
/// compiled code charges without a bus call per fetch) with the state count
/// each was made at.
#[derive(Clone)]
struct LogBus {
    inner: FlatBus,
    log: Vec<(u64, Access)>,
    fast: Fast,
}

impl Bus for LogBus {
    fn read8(&mut self, addr: u16) -> u8 {
        let s = self.inner.states;
        let v = self.inner.read8(addr);
        self.log.push((s, Access::Read8(addr, v)));
        v
    }
    fn write8(&mut self, addr: u16, value: u8) {
        self.log
            .push((self.inner.states, Access::Write8(addr, value)));
        self.inner.write8(addr, value);
    }
    fn read16(&mut self, addr: u16, kind: AccessKind) -> u16 {
        let s = self.inner.states;
        let v = self.inner.read16(addr, kind);
        if kind != AccessKind::Fetch {
            self.log.push((s, Access::Read16(addr, v, kind)));
        }
        v
    }
    fn write16(&mut self, addr: u16, value: u16, kind: AccessKind) {
        self.log
            .push((self.inner.states, Access::Write16(addr, value, kind)));
        self.inner.write16(addr, value, kind);
    }
    fn internal(&mut self, states: u32) {
        self.inner.internal(states);
    }
    fn odd_address(&mut self, addr: u16, kind: AccessKind) {
        self.log
            .push((self.inner.states, Access::OddAddress(addr, kind)));
    }
    fn run_budget(&self) -> u64 {
        self.inner.run_budget()
    }
    fn fetch_cost(&mut self, addr: u16) -> Option<u8> {
        self.inner.fetch_cost(addr)
    }
    fn code_peek(&mut self, addr: u16) -> u16 {
        self.inner.code_peek(addr)
    }
    fn watch_code(&mut self, addr: u16) {
        self.inner.watch_code(addr)
    }
    fn code_dirty(&self) -> bool {
        self.inner.code_dirty()
    }
    fn take_code_dirty(&mut self) -> bool {
        self.inner.take_code_dirty()
    }
    fn fast_memory(&mut self) -> Option<h8300::jit::FastMemory> {
        let mut all = match self.fast {
            Fast::No => return None,
            Fast::All => return self.inner.fast_memory(),
            Fast::Windows => self.inner.fast_memory()?,
        };
        let whole = all.regions[0];
        for (region, &(base, len, write_len)) in all.regions.iter_mut().zip(&WINDOWS) {
            *region = h8300::jit::FastRegion {
                // SAFETY: `base` is inside the 64 KiB that `whole.mem` points at.
                mem: unsafe { whole.mem.add(usize::from(base)) },
                base: u32::from(base),
                len: u32::from(len),
                write_len: u32::from(write_len),
                ..whole
            };
        }
        Some(all)
    }
}

/// The forms the JIT compiles: in the body of a block, and at its end.
fn body_forms() -> Vec<&'static Form> {
    FORMS
        .iter()
        .filter(|f| compiles(f.op) && !ends_block(f.op))
        .collect()
}

/// One instance of `f` with its free bits from `r`.
fn instance(f: &Form, r: u64) -> Vec<u16> {
    let w1 = f.bits | (r as u16 & !f.mask);
    if f.len == 4 {
        vec![w1, f.bits2 | ((r >> 16) as u16 & !f.mask2)]
    } else {
        vec![w1]
    }
}

/// Shapes of [`closing`]: the first eight close the loop with each form
/// that ends a block; the next four call a subroutine after the body (which
/// compiled blocks go into and return from) and then branch back; the last
/// branches forward on a random condition (BRA: blocks go on at its target).
const KINDS: u8 = 13;

/// How the loop closes, so the block runs again and gets compiled: each
/// form that ends a block, aimed back at `CODE`, or a call after `at` words
/// of body: a subroutine that returns (BSR, JSR @aa:16, nested calls) or
/// one that rewrites its return address to `CODE` first (the RTS then
/// pops another address than the call pushed), or a forward branch.
fn closing(kind: u8, r: u64, at: usize) -> Vec<u16> {
    let rn = (r & 7) as u16;
    let bra_back = |at_words: usize| {
        // bra from CODE + 2 * at_words back to CODE.
        let disp = -(2 * at_words as i32 + 2);
        0x4000 | (disp as u16 & 0xFF)
    };
    let code = |words: usize| CODE + 2 * words as u16;
    match kind % KINDS {
        // bsr sub; bra CODE; sub: add.b r0l,r3l; rts
        8 => vec![0x5502, bra_back(at + 1), 0x088B, 0x5470],
        // jsr @sub; bra CODE; sub: add.b r0l,r3l; rts
        9 => vec![0x5E00, code(at + 3), bra_back(at + 2), 0x088B, 0x5470],
        // bsr sub; bra CODE; sub: bsr sub2; rts; sub2: rts
        10 => vec![0x5502, bra_back(at + 1), 0x5502, 0x5470, 0x5470],
        // bsr sub; bra CODE; sub: mov.w #CODE,r0; mov.w r0,@r7; rts
        11 => vec![0x5502, bra_back(at + 1), 0x7900, CODE, 0x69F0, 0x5470],
        // bcc (random condition) over the next one; inc r4l; bra CODE
        12 => vec![
            0x4002 | (((r >> 8) as u16 & 0xF) << 8),
            0x0A0C,
            bra_back(at + 2),
        ],
        _ => closing_jump(kind, r, rn, bra_back),
    }
}

/// The first eight shapes of [`closing`].
fn closing_jump(kind: u8, r: u64, rn: u16, bra_back: impl Fn(usize) -> u16) -> Vec<u16> {
    match kind % 8 {
        // bcc (random condition) back, then bra back when not taken.
        0 => vec![0x4000 | (((r >> 8) as u16 & 0xF) << 8)],
        1 => vec![0x5500],       // bsr (displacement set by the caller)
        2 => vec![0x5A00, CODE], // jmp @aa:16
        3 => vec![0x5E00, CODE], // jsr @aa:16
        4 => vec![0x7900 | rn, CODE, 0x5900 | (rn << 4)], // mov.w #CODE,rn; jmp @rn
        5 => vec![0x7900 | rn, CODE, 0x5D00 | (rn << 4)], // jsr @rn
        6 => vec![0x7900, CODE, 0x6DF0, 0x5470], // mov.w #CODE,r0; push r0; rts
        _ => vec![bra_back(0)],
    }
}

/// Assemble body + closing at `CODE`: branch displacements fixed up, a
/// final `bra CODE` after a conditional branch.
fn program(body: &[Vec<u16>], kind: u8, r: u64) -> Vec<u16> {
    let mut words: Vec<u16> = body.iter().flatten().copied().collect();
    let at = words.len();
    let mut close = closing(kind, r, at);
    if kind % KINDS >= 8 {
        words.extend(close);
        return words;
    }
    if kind % 8 <= 1 {
        // Bcc / BSR at `at`: displacement back to CODE.
        let disp = -(2 * at as i32 + 2);
        close[0] |= disp as u16 & 0xFF;
    }
    if kind % 8 == 7 {
        close[0] = 0x4000 | ((-(2 * at as i32 + 2)) as u16 & 0xFF);
    }
    words.extend(close);
    if kind.is_multiple_of(8) {
        let at = words.len();
        words.push(0x4000 | ((-(2 * at as i32 + 2)) as u16 & 0xFF));
    }
    words
}

/// xorshift64*, for the memory fill.
fn fill(mem: &mut [u8], mut x: u64) {
    x |= 1;
    for b in mem.iter_mut() {
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        *b = (x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 56) as u8;
    }
}

fn state(cpu: &Cpu) -> ([u16; 8], u16, u8, u64, RunState, bool) {
    (
        cpu.r,
        cpu.pc,
        cpu.ccr,
        cpu.prefetch_raw(),
        cpu.run_state(),
        cpu.interrupts_blocked(),
    )
}

/// Run both to the same deadlines, slices of 1 to `slice` states apart; the
/// JIT's stats at the end and the length of the block at `CODE`.
#[allow(clippy::too_many_arguments)]
fn differential(
    words: &[u16],
    regs: [u16; 8],
    ccr: u8,
    seed: u64,
    external: bool,
    fast: Fast,
    steps: &[u8],
    slice: u64,
) -> Result<(h8300::jit::JitStats, Option<u32>), TestCaseError> {
    let mut flat = if external {
        FlatBus::external()
    } else {
        FlatBus::new()
    };
    flat.logging = false;
    fill(&mut flat.mem[..], seed);
    flat.load_words(CODE, words);
    let mut a = Cpu::new();
    a.r = regs;
    a.ccr = ccr;
    let mut abus = LogBus {
        inner: flat,
        log: Vec::new(),
        fast: Fast::No,
    };
    a.jump(&mut abus, CODE);
    let (mut b, mut bbus) = (a.clone(), abus.clone());
    bbus.fast = fast;
    let mut jit = Jit::new();
    // Compile on the second visit, so short runs run compiled.
    jit.set_threshold(2);
    let mut deadline = abus.inner.states;
    for (i, &s) in steps.iter().enumerate() {
        deadline += 1 + (u64::from(s) * 0x9E37 + i as u64) % slice;
        // Both sleeping: wake both at the program (a slice of nothing otherwise).
        if a.run_state() == RunState::Sleeping {
            a.jump(&mut abus, CODE);
            b.jump(&mut bbus, CODE);
        }
        while abus.inner.states < deadline {
            let (_, out) = a.run(&mut abus, |bus, _| bus.inner.states < deadline);
            if out == Outcome::Sleep {
                break;
            }
        }
        bbus.inner.deadline = deadline;
        while bbus.inner.states < deadline {
            let (_, out) = b.run_jit(&mut bbus, &mut jit, |bus, _| bus.inner.states < deadline);
            if out == Outcome::Sleep {
                break;
            }
        }
        prop_assert_eq!(state(&a), state(&b), "slice {}: registers", i);
        prop_assert_eq!(abus.inner.states, bbus.inner.states, "slice {}: states", i);
        match fast {
            Fast::No => prop_assert_eq!(&abus.log, &bbus.log, "slice {}: data accesses", i),
            Fast::Windows => {
                prop_assert_eq!(
                    outside_windows(&abus.log),
                    outside_windows(&bbus.log),
                    "slice {}: data accesses outside the windows",
                    i
                );
                // Inside them, what went through the bus (instructions run
                // interpreted) is some of what the interpreter did, in order.
                let mut rest = abus.log.iter();
                prop_assert!(
                    bbus.log.iter().all(|x| rest.any(|y| y == x)),
                    "slice {}: a data access the interpreter did not make",
                    i
                );
            }
            Fast::All => {}
        }
        prop_assert!(
            abus.inner.mem[..] == bbus.inner.mem[..],
            "slice {}: memory",
            i
        );
        abus.log.clear();
        bbus.log.clear();
    }
    Ok((jit.stats(), jit.block_at(CODE)))
}

fn arb_body() -> impl Strategy<Value = Vec<Vec<u16>>> {
    let forms = body_forms();
    let n = forms.len();
    prop::collection::vec((0..n, any::<u64>()), 1..24).prop_map(move |v| {
        v.into_iter()
            .map(|(i, r)| instance(forms[i], r))
            .collect::<Vec<_>>()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn jit_matches_the_interpreter_on_random_blocks(
        body in arb_body(),
        kind in any::<u8>(),
        r in any::<u64>(),
        regs in any::<[u16; 8]>(),
        ccr in any::<u8>(),
        seed in any::<u64>(),
        external in any::<bool>(),
        fast in prop::sample::select(vec![Fast::No, Fast::All, Fast::Windows]),
        steps in prop::collection::vec(any::<u8>(), 150..250),
    ) {
        let words = program(&body, kind, r);
        let mut regs = regs;
        let len = 2 * words.len() as u64;
        match r % 3 {
            // A third keep SP and one pointer away from the code, so the
            // loop runs long enough to be compiled.
            0 => {
                regs[SP] = 0xFE00;
                regs[(r >> 2) as usize & 3] = 0x8000;
            }
            // A third point every register but SP into the code: stores
            // rewrite the block being run, the word prefetched, the next block.
            1 => {
                regs[SP] = 0xFE00;
                for (i, x) in regs.iter_mut().take(SP).enumerate() {
                    *x = CODE + ((r >> (8 + 6 * i)) % len) as u16;
                }
            }
            _ => {}
        }
        differential(&words, regs, ccr, seed, external, fast, &steps, 60)?;
    }
}

/// The same on fixed seeds, with the JIT's counts checked: the random
/// programs really were compiled and run compiled, every body form among them.
#[test]
fn the_random_programs_run_compiled() {
    let forms = body_forms();
    let mut total = h8300::jit::JitStats::default();
    let mut x = 0x1234_5678_9ABC_DEF1u64;
    let mut next = || {
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    };
    for (case, f) in forms.iter().enumerate() {
        // Each form between two instructions that leave SP alone, in a loop;
        // a random instance may still leave the loop (its fields are free),
        // so a few are tried, and one must run compiled in the block at CODE.
        let mut seen = Vec::new();
        let held = (0..6).any(|_| {
            let body = vec![vec![0x0C9A], instance(f, next()), vec![0x08BC]];
            let words = program(&body, case as u8, next());
            let mut regs = [0u16; 8];
            for r in regs.iter_mut() {
                *r = 0x8000 | (next() as u16 & 0x3FFE);
            }
            let steps: Vec<u8> = (0..200).map(|_| next() as u8).collect();
            let (s, len) = differential(
                &words,
                regs,
                next() as u8,
                next(),
                case % 2 == 1,
                [Fast::No, Fast::All, Fast::Windows][case / 2 % 3],
                &steps,
                60,
            )
            .unwrap_or_else(|e| panic!("form {} ({:?}) in {words:04x?}: {e}", f.mnemonic, f.op));
            total.compiled += s.compiled;
            total.insns_run += s.insns_run;
            seen.push((words, len));
            // mov.b, the form, add.b and the branch: one block.
            len.is_some_and(|n| n >= 3)
        });
        assert!(
            held,
            "form {} ({:?}) never in a compiled block: {seen:04x?}",
            f.mnemonic, f.op
        );
    }
    let ends = FORMS.iter().filter(|f| ends_block(f.op)).count();
    eprintln!(
        "{} body forms and {ends} block-ending forms compiled; {total:?}",
        forms.len()
    );
    assert!(forms.len() > 80, "{} forms", forms.len());
    assert!(total.insns_run > 10_000, "{total:?}");
}

/// Blocks go into calls and return from them: a loop whose body calls a
/// subroutine (BSR) and one called with JSR @aa:16 is one compiled block
/// from the loop's start through both returns to its branch back, and runs
/// as the interpreter does, on a flat bus and with fast memory.
#[test]
fn blocks_follow_calls_and_returns() {
    // CODE:   mov.b @r1+,r0l; add.b r0l,r3l; bsr s1; jsr @s2; dec r2l; bne CODE
    //         bra CODE
    // s1:     add.w r0,r5; rts
    // s2:     inc r4l; bsr s1; rts          (a call inside a call)
    let s1 = CODE + 20;
    let s2 = CODE + 24;
    let words = [
        0x6C18,
        0x088B,
        0x5500 | ((s1 - (CODE + 6)) & 0xFF),
        0x5E00,
        s2,
        0x1A0A,
        0x4600 | ((CODE.wrapping_sub(CODE + 14)) & 0xFF),
        0x4000 | ((CODE.wrapping_sub(CODE + 16)) & 0xFF),
        0x0000,
        0x0000,
        0x0905,
        0x5470,
        0x0A0C,
        0x5500 | ((s1.wrapping_sub(s2 + 4)) & 0xFF),
        0x5470,
    ];
    let mut regs = [0u16; 8];
    regs[1] = 0x8000;
    regs[2] = 0x0010;
    regs[SP] = 0xFE00;
    for (what, stats, len) in on_four_buses(&words, regs, 37) {
        // mov.b, add.b, bsr, add.w, rts, jsr, inc, bsr, add.w, rts, rts, dec, bne.
        assert_eq!(len, Some(13), "{what}: {stats:?}");
        assert!(stats.insns_run > 1000, "{what}: {stats:?}");
    }
}

/// [`differential`] of `words` on-chip, external with all of memory fast,
/// on-chip with all of memory fast and external with the fast windows, in
/// slices of up to 1000 states (so long blocks fit): each run's name, the
/// JIT's stats and the length of the block at `CODE`.
fn on_four_buses(
    words: &[u16],
    regs: [u16; 8],
    mix: usize,
) -> Vec<(String, h8300::jit::JitStats, Option<u32>)> {
    [
        (false, Fast::No),
        (true, Fast::All),
        (false, Fast::All),
        (true, Fast::Windows),
    ]
    .into_iter()
    .map(|(external, fast)| {
        let what = format!("external {external}, fast {fast:?}");
        let steps: Vec<u8> = (0..240).map(|i| (i * mix % 251) as u8).collect();
        let (stats, len) = differential(words, regs, 0, mix as u64, external, fast, &steps, 1000)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        (what, stats, len)
    })
    .collect()
}

/// A subroutine that rewrites its return address: the compiled block went
/// into the call, so its RTS checks what it popped and leaves to that
/// address (here the loop's start) with the interpreter's fetch and states.
#[test]
fn a_return_to_another_address_leaves_the_block() {
    // CODE: add.b r0l,r3l; bsr s; inc r4l; bra CODE
    // s:    mov.w #CODE,r0; mov.w r0,@r7; rts
    let words = [0x088B, 0x5504, 0x0A0C, 0x40F8, 0x7900, CODE, 0x69F0, 0x5470];
    let mut regs = [0u16; 8];
    regs[SP] = 0xFE00;
    for (what, stats, len) in on_four_buses(&words, regs, 53) {
        // Compiled through the return (add.b, bsr, mov.w, mov.w, rts, inc,
        // bra), but every pass leaves at the RTS: at most five instructions
        // per block run, never the INC.
        assert_eq!(len, Some(7), "{what}: {stats:?}");
        assert!(stats.insns_run > 1000, "{what}: {stats:?}");
        assert!(stats.insns_run <= 5 * stats.blocks_run, "{what}: {stats:?}");
    }
}
