//! Save states with the real tools: a brick that got brickOS from `firmdl3`
//! and spin.lx from `dll` over the pty is saved when the emulator stops
//! (`--save-state FILE@exit`); loaded again (`--load-state`), it still has
//! the program (Run starts it: motor A forward for 500 ms), and `dll` talks
//! to the restored brick over a new pty.

mod tools_common;

use std::path::Path;
use std::time::Duration;
use tools_common::*;

const STATES_PER_MS: u64 = 16_000;

#[test]
fn tools_talk_to_a_restored_brick_that_kept_its_program() {
    let _one = serial();
    let Some(emu_bin) = require(&["dll", "firmdl3"], &[BRICKOS_SREC]) else {
        return;
    };
    let dir = TempDir::new("save-state");
    let Some(lx) = build_lx(&dir, "spin") else {
        return;
    };
    let lx = lx.to_str().unwrap();
    let state = dir.join("after.state");
    let save = format!("{}@exit", state.display());
    let mut emu = Emu::start(&emu_bin, &dir, &["--speed", "max", "--save-state", &save]);
    let tty = format!("--tty={}", emu.tty());
    firmdl3_brickos(&dir, &tty, "firmdl3");
    let run = tool(&dir, "dll", &[&tty, lx], Duration::from_secs(60));
    assert_eq!(run.code, Some(0), "dll: {}", run.text());
    emu.stop_clean();
    let saved = rcx_link::SaveState::load(&state).expect("the state was saved at exit");
    let t = saved.body.state;
    assert!(
        saved.body.images.firmware.is_none(),
        "an IR download records no file"
    );

    // Loaded: Run 300 ms after the state's time starts the program kept in it.
    std::fs::remove_file(dir.join("rcx")).ok();
    let events = dir.join("events.jsonl");
    let press = format!("run@{}states", t + 300 * STATES_PER_MS);
    let mut emu = Emu::start(
        &emu_bin,
        &dir,
        &[
            "--load-state",
            state.to_str().unwrap(),
            "--speed",
            "max",
            "--press",
            &press,
            "--events",
            events.to_str().unwrap(),
        ],
    );
    let tty = format!("--tty={}", emu.tty());
    std::thread::sleep(Duration::from_millis(1500));
    let run = tool(&dir, "dll", &[&tty, lx], Duration::from_secs(60));
    assert_eq!(
        run.code,
        Some(0),
        "dll to the restored brick: {}",
        run.text()
    );
    emu.stop_clean();
    let ev = read_events(&events);
    assert!(
        ev.iter()
            .all(|e| e["state"].as_u64().unwrap_or(0) >= t.saturating_sub(300 * STATES_PER_MS)),
        "the loaded run wrote events from long before the state"
    );
    let a = motor_a(&ev);
    let fwd = a
        .iter()
        .position(|(_, m, d)| m == "fwd" && *d == 100)
        .unwrap_or_else(|| panic!("Run did not start the kept program: {a:?}"));
    let off = a[fwd..]
        .iter()
        .find(|(_, m, _)| m != "fwd")
        .unwrap_or_else(|| panic!("motor A never stopped: {a:?}"));
    let ms = (off.0 - a[fwd].0) / STATES_PER_MS;
    assert!((440..=600).contains(&ms), "ran {ms} ms: {a:?}");
    assert!(Path::new(&state).exists());
}
