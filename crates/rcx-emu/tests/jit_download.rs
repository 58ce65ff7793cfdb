//! The JIT (feature `jit`) on code a download wrote: brickOS on the open
//! ROM gets a program by a recorded `dll` session (the kernel's LNP handler
//! writes it into external RAM while the kernel's own code runs compiled)
//! and runs it (its code gets compiled in turn). One brick runs interpreted
//! only (the reference), one with the JIT; both must agree on registers,
//! CCR, PC, prefetch, state count and all of RAM after the download, and on
//! the CPU, the events and the IR frames every emulated millisecond while
//! the program runs. Skipped visibly without brickOS (a failure under
//! CI=true). `cargo test --release -p rcx-emu --features jit --test
//! jit_download`.

#![cfg(feature = "jit")]

use rcx::{Button, Rcx};

const MS: u64 = 16_000;

/// A recorded `dll` session (tests/data/captures/README.md): `busy.c`.
const BUSY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../tests/data/captures/dll-busy-no-start-on-brickos.jsonl"
);

fn cpu_state(b: &Rcx) -> ([u16; 8], u16, u8, u64, u64) {
    let c = b.mcu().cpu();
    (c.r, c.pc, c.ccr, c.prefetch_raw(), b.now())
}

fn memory(b: &Rcx) -> Vec<u8> {
    (0x8000..=0xFFFFu16).map(|a| b.mcu().peek(a)).collect()
}

fn same(a: &Rcx, b: &Rcx, what: &str) {
    assert_eq!(cpu_state(a), cpu_state(b), "{what}: CPU");
    assert!(memory(a) == memory(b), "{what}: memory");
}

/// Replay the dll session in `path` into both bricks.
fn download(a: &mut Rcx, b: &mut Rcx, path: &str, what: &str) {
    let capture = rcx_link::read_capture(std::path::Path::new(path)).expect(path);
    let opts = rcx_link::ReplayOptions {
        exact_timing: false,
        ..rcx_link::ReplayOptions::default()
    };
    for brick in [&mut *a, &mut *b] {
        rcx_link::replay_with(brick, &capture, opts).unwrap_or_else(|e| panic!("{what}: {e}"));
    }
    same(a, b, what);
    assert_eq!(a.drain_events(), b.drain_events(), "{what}: events");
}

/// Press Run on both and run them side by side for `ms` milliseconds.
fn run(a: &mut Rcx, b: &mut Rcx, ms: u64, what: &str) {
    let now = a.now();
    a.press(Button::Run, now, 100 * MS);
    b.press(Button::Run, now, 100 * MS);
    for t in 1..=ms {
        let limit = a.now().max(b.now()) + MS;
        a.run_to(limit);
        b.run_to(limit);
        assert_eq!(cpu_state(a), cpu_state(b), "{what} at {t} ms: CPU");
        assert_eq!(
            a.drain_events(),
            b.drain_events(),
            "{what} at {t} ms: events"
        );
        assert_eq!(a.take_ir_tx(), b.take_ir_tx(), "{what} at {t} ms: IR");
    }
    same(a, b, what);
}

#[test]
fn a_downloaded_program_runs_the_same_with_the_jit() {
    let Some(path) = test_support::brickos_srec() else {
        return;
    };
    let image = rcx::image::load_firmware(path, None).expect("brickOS");
    let boot = || {
        let mut b = Rcx::new(None).expect("open ROM");
        b.load_firmware(&image).expect("load brickOS");
        b.drain_events();
        b
    };
    let (mut a, mut b) = (boot(), boot());
    a.mcu_mut().set_jit(false);
    b.mcu_mut().jit_mut().set_threshold(16);
    download(&mut a, &mut b, BUSY, "busy download");
    let loaded = b.mcu().jit_stats();
    assert!(
        loaded.insns_run > 0,
        "the kernel ran nothing compiled: {loaded:?}"
    );
    run(&mut a, &mut b, 1000, "busy running");
    assert!(
        a.lcd_text() == b.lcd_text() && a.lcd_text().contains("bu5y"),
        "LCD: {} / {}",
        a.lcd_text(),
        b.lcd_text()
    );
    let ran = b.mcu().jit_stats();
    assert!(
        ran.compiled > loaded.compiled && ran.insns_run > loaded.insns_run,
        "the program's code was not compiled: {loaded:?} → {ran:?}"
    );
    eprintln!("JIT: {ran:?}");
}
