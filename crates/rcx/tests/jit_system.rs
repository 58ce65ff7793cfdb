//! The JIT on the whole system (feature `jit`): the bench ROMs (busy, idle,
//! the CPU-bound loop) and brickOS run for some emulated seconds on two
//! bricks, one interpreted only (the reference) and one with the JIT; at
//! every millisecond registers, CCR, PC, prefetch register, state count and
//! the events so far must be equal, and every 50 ms all of RAM (on-chip and
//! the board's 32 KiB). brickOS is skipped visibly when it is not
//! installed (a failure under CI=true); LEGO firmware runs with `--ignored`
//! and `RCX_FIRMWARE`.

#![cfg(feature = "jit")]

use rcx::{Config, Rcx};

const MS: u64 = 16_000;

/// The bench's `cpu` row program (crates/rcx-emu/src/bench.rs
/// `cpu_loop_rom`): a seven-instruction loop from on-chip ROM with its
/// data byte in on-chip RAM, `outer` × 65535 passes, then a motor latch
/// write and SLEEP.
fn cpu_loop_rom(outer: u16) -> Vec<u8> {
    let words: [u16; 23] = [
        0x7907, 0xFF7E, 0x7901, 0xFE00, 0x7904, outer, 0x7905, 0xFFFF, 0x6818, 0x088A, 0x689A,
        0x0A0B, 0x1B05, 0x0D55, 0x46F2, 0x1B04, 0x0D44, 0x46E8, 0xF855, 0x6A88, 0xF000, 0x0180,
        0x40FC,
    ];
    let mut rom = vec![0u8; rcx::image::ROM_SIZE];
    rom[0..2].copy_from_slice(&0x0100u16.to_be_bytes());
    for (i, w) in words.iter().enumerate() {
        rom[0x100 + 2 * i..0x102 + 2 * i].copy_from_slice(&w.to_be_bytes());
    }
    rom
}

/// Everything compared at a boundary.
fn cpu_state(b: &Rcx) -> ([u16; 8], u16, u8, u64, u64) {
    let c = b.mcu().cpu();
    (c.r, c.pc, c.ccr, c.prefetch_raw(), b.now())
}

fn memory(b: &Rcx) -> Vec<u8> {
    (0x8000..=0xFFFFu16).map(|a| b.mcu().peek(a)).collect()
}

/// Run `reference` (interpreted) and `jit` side by side for `ms`
/// milliseconds; the JIT's instructions run compiled.
fn side_by_side(mut reference: Rcx, mut jit: Rcx, ms: u64, what: &str) -> u64 {
    reference.mcu_mut().set_jit(false);
    jit.mcu_mut().jit_mut().set_threshold(16);
    let (mut ea, mut eb) = (Vec::new(), Vec::new());
    for t in 1..=ms {
        let limit = reference.now().max(jit.now()) + MS;
        reference.run_to(limit);
        jit.run_to(limit);
        ea.extend(reference.drain_events());
        eb.extend(jit.drain_events());
        assert_eq!(
            cpu_state(&reference),
            cpu_state(&jit),
            "{what} at {t} ms: CPU"
        );
        assert_eq!(ea, eb, "{what} at {t} ms: events");
        if t % 50 == 0 || t == ms {
            assert!(
                memory(&reference) == memory(&jit),
                "{what} at {t} ms: memory"
            );
        }
    }
    let s = jit.mcu().jit_stats();
    assert!(s.insns_run > 0, "{what}: nothing ran compiled: {s:?}");
    eprintln!("{what}: {} events, {s:?}", ea.len());
    s.insns_run
}

fn rom_pair(rom: &[u8]) -> (Rcx, Rcx) {
    let c = Config { switch_on: true };
    (
        Rcx::with_config(Some(rom), c).expect("bench ROM"),
        Rcx::with_config(Some(rom), c).expect("bench ROM"),
    )
}

#[test]
fn the_bench_roms_run_the_same_with_the_jit() {
    let (a, b) = rom_pair(&rcx::bench_roms::BUSY[..]);
    side_by_side(a, b, 1500, "busy");
    let (a, b) = rom_pair(&rcx::bench_roms::IDLE[..]);
    side_by_side(a, b, 1500, "idle");
    let (a, b) = rom_pair(&cpu_loop_rom(20));
    let n = side_by_side(a, b, 1500, "cpu");
    assert!(n > 1_000_000, "cpu loop: {n} instructions compiled");
}

/// The feature keeps a brick `Send` and `Sync`, as it is without it
/// (features are additive: code that shares a brick between threads keeps
/// compiling when the JIT is turned on).
#[test]
fn a_brick_is_still_send_and_sync_with_the_jit() {
    let brick = std::sync::Arc::new(Rcx::new(None).expect("the open ROM"));
    let shared = std::sync::Arc::clone(&brick);
    let now = std::thread::spawn(move || shared.now())
        .join()
        .expect("the reading thread");
    assert_eq!(now, brick.now());
    let brick = std::sync::Arc::into_inner(brick).expect("the only owner");
    let moved = std::thread::spawn(move || brick.lcd_text())
        .join()
        .expect("the owning thread");
    assert_eq!(moved, Rcx::new(None).expect("the open ROM").lcd_text());
}

#[test]
fn brickos_runs_the_same_with_the_jit() {
    let Some(path) = test_support::brickos_srec() else {
        return;
    };
    let image = rcx::image::load_firmware(path, None).expect("brickOS");
    let boot = || {
        let mut b = Rcx::new(None).expect("open ROM");
        b.load_firmware(&image).expect("load brickOS");
        b
    };
    side_by_side(boot(), boot(), 3000, "brickOS");
}

/// LEGO firmware (`RCX_FIRMWARE`, a user's .lgo: never in CI) booted on the
/// open ROM and idle for 3 s: its main loop never sleeps and calls small
/// helpers everywhere, the code the JIT's blocks follow calls into.
/// Ignored (so a summary counts it) unless run with `--ignored`; then it
/// says SKIPPED without the variable.
#[test]
#[ignore = "needs RCX_FIRMWARE=a LEGO firmware .lgo: RCX_FIRMWARE=… cargo test --release -p rcx --features jit --test jit_system -- --ignored"]
fn lego_firmware_runs_the_same_with_the_jit() {
    let Some(path) =
        test_support::user_file("RCX_FIRMWARE", "a LEGO firmware .lgo (firm0309.lgo …)")
    else {
        return;
    };
    let image = rcx::image::load_firmware(&path, None)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let boot = || {
        let mut b = Rcx::new(None).expect("open ROM");
        b.run_for(500 * MS);
        b.drain_events();
        b.load_firmware(&image).expect("ROM idle");
        b
    };
    side_by_side(boot(), boot(), 3000, "LEGO firmware");
}
