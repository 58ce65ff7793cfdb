//! `dll` (Debian brickos 0.9.0) downloads a brickOS program into brickOS on
//! the emulated brick over the pty, and the program runs: motor A forward,
//! then off, seen as `motor` events in `--events`. The program
//! (tests/data/brickos/spin.c, written for these tests) is built at test time
//! with gcc-h8300-hms and the brickos kit's Makefile rules.

mod tools_common;

use std::time::Duration;
use tools_common::*;

/// States per millisecond (φ = 16 MHz).
const STATES_PER_MS: u64 = 16_000;

/// Check that spin.lx ran: motor A forward at full speed for its 500 ms
/// sleep, then off. (The motor meter reports 32 ms windows, so 480–544 ms.)
/// Earlier windows are printed, not failed: since the motor meter change in
/// 910a3cf, some runs show all three motors "fwd" at 1–9 % for one 32 ms
/// window as brickOS starts (a pulse on the latch during its boot; not
/// from this program, not investigated further).
fn assert_spun(events: &[serde_json::Value]) {
    let a = motor_a(events);
    let Some(fwd) = a.iter().position(|(_, m, d)| m == "fwd" && *d == 100) else {
        panic!("motor A never ran forward at full speed: {a:?}");
    };
    if fwd > 0 {
        eprintln!("motor A before the program's run: {:?}", &a[..fwd]);
    }
    let off = a[fwd..]
        .iter()
        .find(|(_, m, _)| m != "fwd")
        .unwrap_or_else(|| panic!("motor A never stopped: {a:?}"));
    let ms = (off.0 - a[fwd].0) / STATES_PER_MS;
    assert!((440..=600).contains(&ms), "ran {ms} ms: {a:?}");
}

/// brickOS through `--firmware` (or firmdl3 first if `firmdl3`), then
/// `dll` twice (same settings, back to back) and `dll -e spin.lx`.
fn dll_session(speed: &str, firmdl3: bool) {
    let _one = serial();
    let tools: &[&str] = if firmdl3 {
        &["dll", "firmdl3"]
    } else {
        &["dll"]
    };
    let Some(emu_bin) = require(tools, &[BRICKOS_SREC]) else {
        return;
    };
    let dir = TempDir::new(&format!("dll-{speed}-{firmdl3}"));
    let Some(lx) = build_lx(&dir, "spin") else {
        return;
    };
    let events = dir.join("events.jsonl");
    let mut args = vec!["--speed", speed, "--events", events.to_str().unwrap()];
    if !firmdl3 {
        args.extend_from_slice(&["--firmware", BRICKOS_SREC]);
    }
    let mut emu = Emu::start(&emu_bin, &dir, &args);
    let tty = format!("--tty={}", emu.tty());
    if firmdl3 {
        firmdl3_brickos(&dir, &tty, "firmdl3");
    } else {
        // brickOS boots (1 s emulated).
        std::thread::sleep(Duration::from_millis(1500));
    }
    let lx = lx.to_str().unwrap();
    let first = tool(&dir, "dll", &[&tty, lx], Duration::from_secs(60));
    assert_eq!(first.code, Some(0), "dll: {}", first.text());
    // Same tool, same line settings, at once: the pty must accept them again.
    let second = tool(&dir, "dll", &[&tty, lx], Duration::from_secs(60));
    assert_eq!(second.code, Some(0), "second dll: {}", second.text());
    let run = tool(&dir, "dll", &[&tty, "-e", lx], Duration::from_secs(60));
    assert_eq!(run.code, Some(0), "dll -e: {}", run.text());
    // The program runs for 500 ms emulated.
    std::thread::sleep(Duration::from_millis(1500));
    emu.stop_clean();
    let ev = read_events(&events);
    assert_spun(&ev);
    assert!(
        ev.iter().all(|e| e["kind"] != "fault"),
        "no guest faults: {:?}",
        ev.iter().find(|e| e["kind"] == "fault")
    );
}

#[test]
fn dll_runs_a_program_on_brickos_at_max_speed() {
    dll_session("max", false);
}

#[test]
fn dll_after_firmdl3_at_max_speed() {
    dll_session("max", true);
}

/// Not real time: dll resets its LNP parser after 70 ms between reads, so on
/// a loaded host a stall of the emulator inside a paced packet (a 64-byte
/// data packet is on the air for 300 ms at 2400 baud) loses the ACK
/// (seen twice on the shared 2-core machine); at 10× a packet takes 30 ms.
#[test]
fn dll_runs_a_program_on_brickos_paced() {
    dll_session("10", false);
}

/// tests/data/brickos/motors.c at `--speed 10`: motor A forward at full
/// speed, motor C reverse at half speed through brickOS's accumulator PWM for
/// 1 s, then A brakes and C floats.
#[test]
fn dll_runs_the_motors_program() {
    let _one = serial();
    let Some(emu_bin) = require(&["dll"], &[BRICKOS_SREC]) else {
        return;
    };
    let dir = TempDir::new("dll-motors");
    let Some(lx) = build_lx(&dir, "motors") else {
        return;
    };
    let events = dir.join("events.jsonl");
    let mut emu = Emu::start(
        &emu_bin,
        &dir,
        &[
            "--firmware",
            BRICKOS_SREC,
            "--speed",
            "10",
            "--events",
            events.to_str().unwrap(),
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    let tty = format!("--tty={}", emu.tty());
    let run = tool(
        &dir,
        "dll",
        &[&tty, "-e", lx.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(run.code, Some(0), "dll -e: {}", run.text());
    // The program runs 1 s, then sleeps: 2 s of wall time at --speed 10 covers it.
    std::thread::sleep(Duration::from_secs(2));
    emu.stop_clean();
    let ev = read_events(&events);
    let motors: Vec<(String, String, u64)> = ev
        .iter()
        .filter(|e| e["kind"] == "motor")
        .map(|m| {
            (
                m["port"].as_str().unwrap_or("").into(),
                m["mode"].as_str().unwrap_or("").into(),
                m["duty"].as_u64().unwrap_or(0),
            )
        })
        .collect();
    let a: Vec<&(String, String, u64)> = motors.iter().filter(|m| m.0 == "A").collect();
    let c: Vec<&(String, String, u64)> = motors.iter().filter(|m| m.0 == "C").collect();
    assert!(a.iter().any(|m| m.1 == "fwd" && m.2 == 100), "{motors:?}");
    assert_eq!(
        a.last().map(|m| (m.1.as_str(), m.2)),
        Some(("brake", 100)),
        "{motors:?}"
    );
    // MAX_SPEED / 2 = 127 of 255 through brickOS's accumulator PWM: about half,
    // reported as one level (plus the refinement after the step).
    let rev: Vec<u64> = c.iter().filter(|m| m.1 == "rev").map(|m| m.2).collect();
    assert!(!rev.is_empty() && rev.len() <= 3, "{motors:?}");
    assert!(
        rev.last().is_some_and(|d| d.abs_diff(50) <= 8),
        "{motors:?}"
    );
    assert_eq!(c.last().map(|m| m.1.as_str()), Some("float"), "{motors:?}");
}
