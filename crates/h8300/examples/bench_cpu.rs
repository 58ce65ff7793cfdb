//! CPU throughput benchmark: a tight loop of common instructions (mov, add,
//! cmp, bne, mov @rn+, bit ops, jsr/rts) run from a FlatBus with logging off.
//!
//! `cargo run -p h8300 --release --example bench_cpu [instructions]`; with
//! `--features jit` it also times `Cpu::run_jit` (third loop, "jit").

use std::time::Instant;

use h8300::testbus::FlatBus;
use h8300::{Cpu, Outcome};

/// Start of the loop.
const ORG: u16 = 0x1000;

/// The benchmark program (h8300-hms-as syntax in the comments).
const PROGRAM: &[(u16, &[u16])] = &[
    (0x1000, &[0x7901, 0x2000]), // loop:  mov.w #0x2000,r1
    (0x1004, &[0xFA10]),         //        mov.b #0x10,r2l
    (0x1006, &[0x6C18]),         // inner: mov.b @r1+,r0l
    (0x1008, &[0x088B]),         //        add.b r0l,r3l
    (0x100A, &[0xA800]),         //        cmp.b #0x0,r0l
    (0x100C, &[0x701C]),         //        bset #1,r4l
    (0x100E, &[0x731C]),         //        btst #1,r4l
    (0x1010, &[0x5E00, 0x1020]), //        jsr @sub:16
    (0x1014, &[0x1A0A]),         //        dec r2l
    (0x1016, &[0x46EE]),         //        bne inner
    (0x1018, &[0x40E6]),         //        bra loop
    (0x1020, &[0x0905]),         // sub:   add.w r0,r5
    (0x1022, &[0x5470]),         //        rts
];

fn main() {
    let count: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200_000_000);
    // Optional second argument: "step", "run" or (feature `jit`) "jit" to
    // time only that loop (for profiling).
    let only = std::env::args().nth(2).unwrap_or_default();
    let mut bus = FlatBus::new();
    bus.logging = false;
    for (addr, words) in PROGRAM {
        bus.load_words(*addr, words);
    }
    let mut cpu = Cpu::new();
    cpu.r[7] = 0xFF00;
    if only.is_empty() || only == "step" {
        bench_step(&mut cpu, &mut bus, count);
    }
    if only.is_empty() || only == "run" {
        bench_run(&mut cpu, &mut bus, count);
    }
    #[cfg(feature = "jit")]
    if only.is_empty() || only == "jit" {
        bench_jit(&mut cpu, &mut bus, count);
    }
}

/// [`bench_run`] through the JIT: the same slices, the bus told the deadline.
#[cfg(feature = "jit")]
fn bench_jit(cpu: &mut Cpu, bus: &mut FlatBus, count: u64) {
    let mut jit = h8300::jit::Jit::new();
    sliced(cpu, bus, count, "Cpu::run_jit", |cpu, bus, deadline| {
        bus.deadline = deadline;
        cpu.run_jit(bus, &mut jit, |b, _| b.states < deadline)
    });
    println!("  {:?}", jit.stats());
}

fn bench_step(cpu: &mut Cpu, bus: &mut FlatBus, count: u64) {
    cpu.jump(bus, ORG);
    bus.states = 0;
    let start = Instant::now();
    let cpu0 = cpu_seconds();
    let mut illegal = 0u64;
    for _ in 0..count {
        if cpu.step(bus) != Outcome::Executed {
            illegal += 1;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    assert_eq!(
        illegal, 0,
        "the benchmark loop must only execute defined instructions"
    );
    report("Cpu::step in a loop", count, bus.states, secs, cpu);
}

fn bench_run(cpu: &mut Cpu, bus: &mut FlatBus, count: u64) {
    sliced(cpu, bus, count, "Cpu::run", |cpu, bus, deadline| {
        cpu.run(bus, |b, _| b.states < deadline)
    });
}

/// Run `count` instructions from [`ORG`] in slices bounded by a state
/// deadline, as an MCU run loop does (deadline = the next peripheral
/// event): `run(cpu, bus, deadline)` runs one slice. Reports as `what`.
fn sliced(
    cpu: &mut Cpu,
    bus: &mut FlatBus,
    count: u64,
    what: &str,
    mut run: impl FnMut(&mut Cpu, &mut FlatBus, u64) -> (u64, Outcome),
) {
    const SLICE: u64 = 100_000;
    cpu.jump(bus, ORG);
    bus.states = 0;
    let start = Instant::now();
    let cpu0 = cpu_seconds();
    let mut done = 0u64;
    while done < count {
        let deadline = bus.states + SLICE;
        let (n, out) = run(cpu, bus, deadline);
        assert_eq!(out, Outcome::Executed);
        done += n;
    }
    let secs = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    report(what, done, bus.states, secs, cpu);
}

fn report(what: &str, count: u64, states: u64, secs: f64, cpu: f64) {
    println!("{what}: {count} instructions, {states} states in {secs:.3} s ({cpu:.3} s CPU)");
    println!(
        "  instructions/s: {:.1} M (per CPU second: {:.1} M)",
        count as f64 / secs / 1e6,
        count as f64 / cpu / 1e6
    );
    println!(
        "  states/s:       {:.1} M ({:.1}x a 16 MHz H8/300)",
        states as f64 / secs / 1e6,
        states as f64 / secs / 16e6
    );
}

/// CPU time of this thread in seconds (stays meaningful on a loaded machine).
fn cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
