//! Real images users bring (issue #4). Gated on environment variables,
//! because CI has no proprietary files:
//!
//! * `RCX_FIRMWARE` = a LEGO firmware `.lgo` (S-records, e.g. firm0309.lgo):
//!   direct-loaded (`--firmware`) on the open ROM, and on `RCX_ROM` too when
//!   that is set, it must start (PC in RAM, its idle display, no ROM call the
//!   open ROM lacks, no guest fault) and answer alive, get versions and get
//!   battery power over IR (seed: `e7/ef`, `e2/ea` + 8 bytes, `c7/cf` + mV).
//! * `RCX_ROM` = a dump of the user's own RCX ROM (16 KiB or S-records): it
//!   must power up in standby, wake on On-Off, answer alive, and accept
//!   Debian's brickOS.srec by direct load (brickOS's idle display).
//!
//! Unset, each test is `ignored` (build.rs turns a set variable into a
//! `cfg`, docs/testing.md); run with `--ignored` anyway, it prints
//! `SKIPPED: …` and passes, also under CI=true.

#[path = "support/rom.rs"]
#[allow(dead_code)]
mod rom;
use rcx::event::{Button, Event};
use rcx::{Config, Rcx};
use rom::*;
use std::path::PathBuf;

/// The file named by `var`, or `None` after saying why the test is skipped
/// (never a failure: CI has no LEGO files; see crates/test-support).
fn user_file(var: &str, what: &str) -> Option<PathBuf> {
    rcx_suite::user_file(var, &format!("/path/to/{what}"))
}

fn user_rom() -> Option<Vec<u8>> {
    let path = user_file("RCX_ROM", "rcx-rom.bin")?;
    let rom =
        rcx::image::load_rom(&path).unwrap_or_else(|e| panic!("RCX_ROM={}: {e}", path.display()));
    Some(rom.to_vec())
}

/// A brick with `rom`, switched on by the façade, with ROM-call diagnostics
/// for the open ROM; waits for the ROM's idle state.
fn switched_on(rom: &[u8], open: bool) -> Rcx {
    let mut rcx = Rcx::new(Some(rom)).expect("16 KiB ROM");
    rcx.set_rom_call_diagnostics(open);
    let (_, ok) = rcx.run_until(
        rcx::Until::State(&mut |r: &Rcx| r.mcu().peek(V_STATE) == STATE_IDLE),
        3_000 * MS,
    );
    assert!(
        ok,
        "ROM not idle after switch-on (0xEE5E = 0x{:02x})",
        rcx.mcu().peek(V_STATE)
    );
    rcx.run_for(300 * MS);
    rcx.take_ir_tx();
    rcx
}

/// Faults and unimplemented ROM calls among `events`, as text.
fn problems(events: &[rcx::event::TimedEvent]) -> Vec<String> {
    events
        .iter()
        .filter(|e| matches!(e.event, Event::Fault(_) | Event::RomCall { .. }))
        .map(|e| format!("{:?}", e.event))
        .collect()
}

/// Load the LEGO firmware on `rom` and check it runs and talks.
fn lego_firmware_runs(rom: &[u8], open: bool, which: &str, fw: &std::path::Path) {
    let image = rcx::image::load_firmware(fw, None)
        .unwrap_or_else(|e| panic!("RCX_FIRMWARE={}: {e}", fw.display()));
    let mut rcx = switched_on(rom, open);
    rcx.set_battery(9000);
    rcx.drain_events();
    rcx.load_firmware(&image).expect("ROM idle");
    rcx.run_for(3_000 * MS);
    let mut in_ram = 0;
    for _ in 0..50 {
        rcx.run_for(2 * MS);
        if rcx.mcu().cpu().pc >= 0x8000 {
            in_ram += 1;
        }
    }
    let bad = problems(&rcx.drain_events());
    assert!(bad.is_empty(), "{which}: LEGO firmware hit {bad:?}");
    assert!(in_ram > 0, "{which}: PC never in the firmware (0x8000-)");
    // LEGO's firmware starts in program slot 1 with the standing figure
    // (users' reports, e.g. bricks.stackexchange #2019 "It stays in program 1")
    let lcd = rcx.lcd_text();
    assert!(
        lcd.contains("man-body") && lcd.contains("[1]"),
        "{which}: firmware idle display (standing man, program 1): {lcd}"
    );
    let alive = exchange(&mut rcx, &slow_packet(&[0x10]), 500);
    assert_eq!(
        parse_slow_reply(&alive),
        Some(vec![0xEF]),
        "{which}: alive: {alive:02x?}"
    );
    let ver = exchange(&mut rcx, &slow_packet(&[0x15, 1, 3, 5, 7, 11]), 500);
    let ver = parse_slow_reply(&ver).unwrap_or_else(|| panic!("{which}: versions: {ver:02x?}"));
    assert_eq!(
        (ver.len(), ver[0]),
        (9, 0xEA),
        "{which}: versions {ver:02x?}"
    );
    assert_ne!(&ver[5..9], &[0, 0, 0, 0], "{which}: a firmware version");
    let bat = exchange(&mut rcx, &slow_packet(&[0x30]), 500);
    let bat = parse_slow_reply(&bat).unwrap_or_else(|| panic!("{which}: battery: {bat:02x?}"));
    assert_eq!(
        (bat.len(), bat[0]),
        (3, 0xCF),
        "{which}: battery {bat:02x?}"
    );
    let mv = u16::from_le_bytes([bat[1], bat[2]]);
    assert!(mv.abs_diff(9000) < 400, "{which}: battery {mv} mV for 9000");
    let bad = problems(&rcx.drain_events());
    assert!(bad.is_empty(), "{which}: LEGO firmware hit {bad:?}");
}

/// push the arguments last-first, r6 = code, call, drop them
fn call(addr: u16, code: u16, args: &[u16]) -> String {
    let mut s = String::new();
    for a in args.iter().rev() {
        s += &format!("        mov.w #0x{a:04x}, r0\n        push r0\n");
    }
    s += &format!("        mov.w #0x{code:04x}, r6\n        jsr @0x{addr:04x}\n");
    for _ in args {
        s += "        adds #2, r7\n";
    }
    s
}

/// A stand-in for LEGO's firmware, written here: it starts the way librcx
/// documents LEGO's does (init_timer(0xCC06, 0xCC00), sensors, buttons,
/// power, init_serial with headers and complements), shows the standing
/// figure and program 1, and answers alive, get versions (firmware "3.9")
/// and get battery power (get_power_status 0x4001, mV = raw·43988/1560)
/// through the ROM's packet API. It checks the gated test's harness, and
/// that the API is enough for such a firmware.
fn stand_in_firmware() -> String {
    let mut s = String::from("        .text\n        .global _start\n_start:\n");
    s += "        mov.w #0xcc00, r6\n        push r6\n        mov.w #0xcc06, r6\n        jsr @0x3b9a\n        adds #2, r7\n";
    s += "        jsr @0x1498\n        jsr @0x1aba\n        jsr @0x2964\n        bclr #7, @0xc4:8\n        andc #0x7f, ccr\n";
    s += &call(0x30D0, 0xC100, &[0xC102, 1, 1]);
    s += "        jsr @0x27ac\n";
    s += &call(0x1B62, 0x3006, &[]);
    s += &call(0x1FF2, 0x3017, &[1, 0]);
    s += "        jsr @0x27c8\n";
    s += "main:\n";
    s += &call(0x3426, 0xC104, &[0]);
    s += "        mov.b @0xc104, r0l\n        bne 1f\n        jmp @main\n1:      sub.b r0l, r0l\n        mov.b r0l, @0xc108\n";
    s += &call(0x33B0, 0xC110, &[16, 0xC108]);
    s += "        mov.b @0xc110, r0l\n        mov.b r0l, r0h\n        not r0h\n        mov.b r0h, @0xc130\n        and.b #0xf7, r0l\n";
    // alive
    s += "        cmp.b #0x10, r0l\n        bne 2f\n        mov.w #1, r1\n        jmp @reply\n";
    // versions: ROM 3.1 as the open ROM says, firmware 3.9
    s += "2:      cmp.b #0x15, r0l\n        bne 3f\n        sub.b r0l, r0l\n        mov.b r0l, @0xc131\n        mov.b r0l, @0xc133\n        mov.b r0l, @0xc135\n        mov.b r0l, @0xc137\n        mov.b #3, r0l\n        mov.b r0l, @0xc132\n        mov.b r0l, @0xc136\n        mov.b #1, r0l\n        mov.b r0l, @0xc134\n        mov.b #9, r0l\n        mov.b r0l, @0xc138\n        mov.w #9, r1\n        jmp @reply\n";
    // battery
    s += "3:      cmp.b #0x30, r0l\n        beq 4f\n        jmp @main\n4:\n";
    s += &call(0x29F2, 0x4001, &[0xC140]);
    s += "        mov.w @0xc140, r6\n";
    s += "        sub.w r5, r5\n        sub.w r3, r3\n        mov.w #43988, r4\n        jsr @@0x54\n        sub.w r3, r3\n        mov.w #1560, r4\n        jsr @@0x56\n";
    s += "        mov.b r6l, @0xc131\n        mov.b r6h, @0xc132\n        mov.w #3, r1\n";
    s += "reply:\n        push r1\n        mov.w #0xc130, r0\n        push r0\n        sub.w r0, r0\n        push r0\n        mov.w #0x1775, r6\n        jsr @0x343e\n        adds #2, r7\n        adds #2, r7\n        adds #2, r7\n        jmp @main\n";
    s
}

#[test]
fn harness_on_a_stand_in_firmware() {
    let Some(code) = assemble(&stand_in_firmware()) else {
        return;
    };
    let path = std::env::temp_dir().join(format!("rom-user-stand-in-{}.bin", std::process::id()));
    std::fs::write(&path, &code).expect("write stand-in");
    lego_firmware_runs(&open_rom(), true, "stand-in", &path);
    let _ = std::fs::remove_file(&path);
}

#[test]
#[cfg_attr(not(rcx_firmware), ignore = "needs RCX_FIRMWARE=LEGO firmware (.lgo)")]
fn lego_firmware_on_the_open_rom() {
    let Some(fw) = user_file("RCX_FIRMWARE", "firm0309.lgo") else {
        return;
    };
    lego_firmware_runs(&open_rom(), true, "open ROM", &fw);
}

#[test]
#[cfg_attr(
    not(all(rcx_rom, rcx_firmware)),
    ignore = "needs RCX_ROM=ROM dump and RCX_FIRMWARE=LEGO firmware (.lgo)"
)]
fn lego_firmware_on_the_user_rom() {
    let Some(fw) = user_file("RCX_FIRMWARE", "firm0309.lgo") else {
        return;
    };
    let Some(rom) = user_rom() else { return };
    lego_firmware_runs(&rom, false, "RCX_ROM", &fw);
}

#[test]
#[cfg_attr(not(rcx_rom), ignore = "needs RCX_ROM=a dump of your RCX's ROM")]
fn user_rom_powers_up_answers_and_runs_brickos() {
    let Some(rom) = user_rom() else { return };
    let mut rcx = Rcx::with_config(Some(&rom), Config { switch_on: false }).expect("16 KiB ROM");
    rcx.set_rom_call_diagnostics(false);
    rcx.run_for(500 * MS);
    assert!(
        rcx.drain_events()
            .iter()
            .any(|e| e.event == Event::Power { on: false }),
        "a true power-up waits in standby"
    );
    let t = rcx.now();
    rcx.press(Button::OnOff, t, 100 * MS);
    let (_, ok) = rcx.run_until(
        rcx::Until::State(&mut |r: &Rcx| r.mcu().peek(V_STATE) == STATE_IDLE),
        3_000 * MS,
    );
    assert!(ok, "On-Off wakes the ROM into its idle state");
    rcx.run_for(300 * MS);
    let alive = exchange(&mut rcx, &slow_packet(&[0x10]), 500);
    assert_eq!(
        parse_slow_reply(&alive),
        Some(vec![0xEF]),
        "alive: {alive:02x?}"
    );
    let Some(brickos) = rcx_suite::brickos_srec() else {
        return;
    };
    let image = rcx::image::load_firmware(brickos, None).expect("brickOS.srec");
    rcx.drain_events();
    rcx.load_firmware(&image).expect("ROM idle");
    rcx.run_for(3_000 * MS);
    let lcd = rcx.lcd_text();
    assert!(
        lcd.contains("[-]") && lcd.contains("man-body"),
        "brickOS idle display: {lcd}"
    );
    assert!(
        !rcx.drain_events()
            .iter()
            .any(|e| matches!(e.event, Event::Fault(_))),
        "no guest faults"
    );
}
