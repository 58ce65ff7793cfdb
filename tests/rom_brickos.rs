//! Debian's brickOS boots on the open ROM (direct `--firmware` load) and its
//! buttons behave as its source says.  Source lines cited are brickOS 0.9.0:
//! kernel/program.c `program_init` shows man_stand, kernel/vis.c shows '-' as
//! the program digit while no program is valid, kernel/program.c
//! `key_handler` shows "NONE" for Run without a program and clears it after
//! the release, kernel/kmain.c `show_off` ("OFF"), `lcd_power_off`,
//! `power_off` on On-Off, and after the wake-up the init loop again.

#[path = "support/rom.rs"]
#[allow(dead_code)]
mod rom;
use rcx::event::{Button, Event};
use rom::*;

const IDLE: &str = "[     ] [-] man-body man-leg1";

/// Distinct LCD texts seen while running `ms` milliseconds (sampled every 5 ms).
fn texts(rcx: &mut rcx::Rcx, ms: u64) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for _ in 0..ms / 5 {
        rcx.run_for(5 * MS);
        let t = rcx.lcd_text();
        if out.last() != Some(&t) {
            out.push(t);
        }
    }
    out
}

/// Debian's brickOS loaded on the booted open ROM and run for 1.5 s, or
/// `None` (after a skip message) when the brickos package is missing.
fn brickos_started() -> Option<rcx::Rcx> {
    let brickos = rcx_suite::brickos_srec()?;
    let image = rcx::image::load_firmware(brickos, None).expect("brickOS.srec parses");
    let mut rcx = booted();
    rcx.drain_events();
    rcx.load_firmware(&image).expect("ROM idle, image loads");
    rcx.run_for(1500 * MS);
    Some(rcx)
}

#[test]
fn brickos_boots_and_handles_run_and_on_off() {
    let Some(mut rcx) = brickos_started() else {
        return;
    };
    assert_eq!(rcx.lcd_text(), IDLE, "brickOS idle display");
    let pc = rcx.mcu().cpu().pc;
    assert!(
        (0x8000..0xCC00).contains(&pc),
        "CPU runs brickOS (pc 0x{pc:04x})"
    );

    // Run with no program: "NONE", cleared after the release
    let t = rcx.now();
    rcx.press(Button::Run, t, 200 * MS);
    let seen = texts(&mut rcx, 800);
    assert!(
        seen.iter().any(|s| s.starts_with("[ N0NE]")),
        "NONE shown: {seen:?}"
    );
    assert_eq!(seen.last().map(String::as_str), Some(IDLE));

    // On-Off: "OFF", display off, standby
    let t = rcx.now();
    rcx.press(Button::OnOff, t, 200 * MS);
    let seen = texts(&mut rcx, 800);
    assert!(
        seen.iter().any(|s| s.starts_with("[ 0FF ]")),
        "OFF shown: {seen:?}"
    );
    assert_eq!(seen.last().map(String::as_str), Some("off"));
    let mut events = rcx.drain_events();
    assert!(
        events.iter().any(|e| e.event == Event::Power { on: false }),
        "entered standby"
    );

    // On-Off again: wakes through the ROM's power_off, brickOS re-inits
    let t = rcx.now();
    rcx.press(Button::OnOff, t, 200 * MS);
    rcx.run_for(1500 * MS);
    assert_eq!(rcx.lcd_text(), IDLE, "idle again after switching on");
    let later = rcx.drain_events();
    assert!(
        later.iter().any(|e| e.event == Event::Power { on: true }),
        "woke up"
    );
    events.extend(later);
    let bad: Vec<_> = events
        .iter()
        .filter(|e| matches!(e.event, Event::RomCall { .. } | Event::Fault(_)))
        .collect();
    assert!(
        bad.is_empty(),
        "no unimplemented ROM calls or faults: {bad:?}"
    );
}

#[test]
fn on_off_with_prgm_returns_brickos_to_the_rom() {
    // kernel/kmain.c: "ON/OFF + PROGRAM -> erase firmware": rom_reset()
    let Some(mut rcx) = brickos_started() else {
        return;
    };
    let t = rcx.now();
    // On-Off held, and Prgm pressed while it is still down
    rcx.press(Button::OnOff, t, 400 * MS);
    rcx.press(Button::Prgm, t + 150 * MS, 150 * MS);
    rcx.run_for(1000 * MS);
    // back in the ROM: switched on again if needed, then the ROM protocol answers
    if rcx.mcu().peek(V_STATE) != STATE_IDLE {
        let t = rcx.now();
        rcx.press(Button::OnOff, t, 100 * MS);
        rcx.run_for(500 * MS);
    }
    assert_eq!(
        rcx.mcu().peek(V_STATE),
        STATE_IDLE,
        "ROM idle after brickOS jumped to 0x03AE"
    );
    assert!(rcx.mcu().cpu().pc < 0x4000, "running the ROM");
    assert_eq!(
        exchange(&mut rcx, &slow_packet(&[0x10]), 300),
        slow_reply(&[0xEF])
    );
}

#[test]
fn brickos_answers_dll_over_lnp() {
    // ir-protocol-and-pc-tools.md §3.1 worked example: dll's delete and the ACK
    let Some(mut rcx) = brickos_started() else {
        return;
    };
    let reply = exchange(&mut rcx, &[0xF1, 0x04, 0x00, 0x80, 0x01, 0x00, 0x75], 800);
    assert_eq!(reply, [0xF1, 0x03, 0x80, 0x00, 0x00, 0x73]);
}
