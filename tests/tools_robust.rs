//! Bad input over the pty: garbage, truncated packets, wrong complements and
//! checksums, and a tool killed mid-download. The emulator reports the
//! damage (its `--record` capture decodes with `!!` defects) and keeps
//! running, and the next tool works after the recovery a real brick needs:
//! the same tool retrying, or (after a killed fast-mode download, which
//! leaves the ROM at 4800 baud) an On-Off press off and on, given to the
//! running emulator with SIGUSR1 as a user would press the button.

mod tools_common;

use std::io::Write;
use std::time::Duration;
use tools_common::*;

/// Write `bytes` to the pty as a tool would (raw 2400 baud: the emulator's
/// fresh line), then close it.
fn write_raw(emu: &Emu, bytes: &[u8]) {
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(&emu.link)
        .expect("open the pty");
    f.write_all(bytes).expect("write to the pty");
    // Let the bytes go out on the air (4.6 ms each at 2400) before closing.
    std::thread::sleep(Duration::from_millis(300));
}

#[test]
fn garbage_and_broken_packets_are_reported_and_nqc_still_works() {
    let _one = serial();
    let Some(emu_bin) = require(&["nqc"], &[]) else {
        return;
    };
    let dir = TempDir::new("garbage");
    let rec = dir.join("garbage.jsonl");
    let mut emu = Emu::start(
        &emu_bin,
        &dir,
        &["--speed", "max", "--record", rec.to_str().unwrap()],
    );
    std::thread::sleep(Duration::from_millis(300));
    let garbage: Vec<u8> = (0u32..512).map(|i| (i * 97 + 13) as u8).collect();
    write_raw(&emu, &garbage);
    // Alive with a wrong complement, one with a wrong checksum, one cut short.
    write_raw(&emu, &[0x55, 0xff, 0x00, 0x10, 0xee, 0x10, 0xef]);
    write_raw(&emu, &[0x55, 0xff, 0x00, 0x10, 0xef, 0x11, 0xee]);
    write_raw(&emu, &[0x55, 0xff, 0x00, 0x10]);
    assert!(emu.running(), "rcx-emu survived: {}", emu.stderr_now());
    let port = format!("-S{}", emu.tty());
    let alive = tool(&dir, "nqc", &[&port, "-raw", "10"], Duration::from_secs(30));
    assert_eq!(alive.code, Some(0), "nqc after the junk: {}", alive.text());
    emu.stop_clean();
    let decoded = emu_run(
        &emu_bin,
        &dir,
        &["decode", rec.to_str().unwrap()],
        Duration::from_secs(30),
    );
    assert_eq!(decoded.code, Some(0), "{}", decoded.text());
    for defect in ["!! bad complement", "!! bad checksum", "!! truncated"] {
        assert!(
            decoded.stdout.contains(defect),
            "{defect} reported:\n{}",
            decoded.stdout
        );
    }
    assert!(
        decoded.stdout.contains("← 0xef alive reply") || decoded.stdout.contains("← 0xe7"),
        "nqc's alive answered:\n{}",
        decoded.stdout
    );
}

#[test]
fn firmdl3_killed_mid_download_then_retried() {
    let _one = serial();
    let Some(emu_bin) = require(&["firmdl3"], &[BRICKOS_SREC]) else {
        return;
    };
    let dir = TempDir::new("killed-retry");
    let mut emu = Emu::start(&emu_bin, &dir, &["--speed", "max", "--print-lcd"]);
    let tty = format!("--tty={}", emu.tty());
    let mut first = ToolChild::spawn(&dir, "firmdl3", &[&tty, BRICKOS_SREC]);
    assert!(
        first.wait_for_stderr("brickOS.srec\" to RCX", Duration::from_secs(60))
            && first.wait_for_stderr("10%", Duration::from_secs(60)),
        "firmdl3 reached the fast-mode image: {}",
        first.stderr_now()
    );
    let killed = first.kill();
    assert_eq!(killed.code, None, "killed: {}", killed.text());
    assert!(emu.running(), "rcx-emu survived the kill");
    // firmdl3 again: the brick still talks fast mode, firmdl3 finds it there.
    firmdl3_brickos(&dir, &tty, "retry");
    std::thread::sleep(Duration::from_millis(1500));
    let exit = emu.stop();
    assert_eq!(
        exit.stdout.trim_end(),
        direct_brickos_lcd(&emu_bin, &dir),
        "brickOS runs after the retry"
    );
}

#[test]
fn killed_fast_download_needs_on_off_before_a_slow_tool() {
    let _one = serial();
    let Some(emu_bin) = require(&["firmdl3", "nqc"], &[BRICKOS_SREC]) else {
        return;
    };
    let dir = TempDir::new("killed-onoff");
    let mut emu = Emu::start(&emu_bin, &dir, &["--speed", "10"]);
    let tty = format!("--tty={}", emu.tty());
    let mut first = ToolChild::spawn(&dir, "firmdl3", &[&tty, BRICKOS_SREC]);
    assert!(
        first.wait_for_stderr("brickOS.srec\" to RCX", Duration::from_secs(12)),
        "firmdl3 switched the brick to fast mode: {}",
        first.stderr_now()
    );
    first.kill();
    // The ROM stays at 4800 baud: firmdl3 --slow says so, as with a real brick.
    let slow = tool(
        &dir,
        "firmdl3",
        &["--slow", &tty, BRICKOS_SREC],
        Duration::from_secs(30),
    );
    assert_ne!(slow.code, Some(0), "{}", slow.text());
    assert!(slow.text().contains("fast mode"), "{}", slow.text());
    // The user switches the brick off and on again (100 ms presses, 0.5 s of
    // wall time = 5 s emulated apart at --speed 10).
    emu.press_on_off();
    std::thread::sleep(Duration::from_millis(500));
    emu.press_on_off();
    std::thread::sleep(Duration::from_millis(500));
    let port = format!("-S{}", emu.tty());
    let alive = tool(&dir, "nqc", &[&port, "-raw", "10"], Duration::from_secs(30));
    assert_eq!(alive.code, Some(0), "nqc after On-Off: {}", alive.text());
    assert!(emu.running());
    emu.stop();
}
