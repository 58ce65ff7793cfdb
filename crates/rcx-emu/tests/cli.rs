//! End-to-end tests of the `rcx-emu` binary on the hand-written test ROMs in
//! crates/rcx/tests/asm/ (their committed images; `asm_images_match_source`
//! checks those against the source when the assembler is installed).

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rcx-emu"))
}

fn asm_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../rcx/tests/asm")
}

fn demo_rom() -> String {
    asm_dir().join("board-demo.bin").display().to_string()
}

fn run(args: &[&str]) -> Output {
    exe().args(args).output().expect("run rcx-emu")
}

fn events(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("bad JSON line {l}: {e}")))
        .collect()
}

fn of_kind<'a>(ev: &'a [Value], kind: &str) -> Vec<&'a Value> {
    ev.iter().filter(|e| e["kind"] == kind).collect()
}

/// A fresh directory for one test's files: `$TMPDIR/rcx-emu-NAME-PID`.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rcx-emu-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn demo_rom_motor_events() {
    let out = run(&["--rom", &demo_rom(), "--for", "400ms", "--events", "-"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev = events(&out);
    let motors = of_kind(&ev, "motor");
    // Motor A forward at full duty first (steady 40 ms), B reverse PWM near 25 %.
    assert_eq!(
        (
            motors[0]["port"].as_str(),
            motors[0]["mode"].as_str(),
            motors[0]["duty"].as_u64()
        ),
        (Some("A"), Some("fwd"), Some(100))
    );
    let b: Vec<u64> = motors
        .iter()
        .filter(|m| m["port"] == "B" && m["mode"] == "rev")
        .map(|m| m["duty"].as_u64().unwrap())
        .collect();
    assert!(b.iter().any(|d| (22..=28).contains(d)), "B duties {b:?}");
    // Everything floats at the end.
    for port in ["A", "B"] {
        let last = motors.iter().rev().find(|m| m["port"] == port).unwrap();
        assert_eq!(last["mode"], "float", "{port}");
    }
    // States are monotonic.
    let states: Vec<u64> = ev.iter().map(|e| e["state"].as_u64().unwrap()).collect();
    assert!(states.windows(2).all(|w| w[0] <= w[1]), "{states:?}");
}

#[test]
fn events_latch_adds_the_raw_latch_trace() {
    let rom = asm_dir().join("short-drives.bin");
    let rom = rom.to_str().unwrap();
    let plain = run(&["--rom", rom, "--for", "100ms", "--events", "-"]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    assert!(of_kind(&events(&plain), "latch").is_empty());
    let out = run(&[
        "--rom",
        rom,
        "--for",
        "100ms",
        "--events",
        "-",
        "--events-latch",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev = events(&out);
    let latch: Vec<&str> = of_kind(&ev, "latch")
        .iter()
        .filter_map(|e| e["hex"].as_str())
        .collect();
    assert_eq!(latch, ["80", "40", "00"]);
    let modes: Vec<&str> = of_kind(&ev, "motor")
        .iter()
        .filter_map(|e| e["mode"].as_str())
        .collect();
    assert_eq!(
        modes,
        ["fwd", "rev", "float"],
        "short drives are not dropped"
    );
}

#[test]
fn demo_rom_lcd_sound_and_sci_events() {
    let out = run(&[
        "--rom",
        &demo_rom(),
        "--for",
        "400ms",
        "--events",
        "-",
        "--off",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev = events(&out);
    let lcd = of_kind(&ev, "lcd");
    assert_eq!(lcd.len(), 1, "{lcd:?}");
    assert_eq!(lcd[0]["text"], "[ 1234] [7] man-body man-leg1 s1-active");
    assert_eq!(lcd[0]["ram"], "261ba00b0a2a020a82");
    let sound = of_kind(&ev, "sound");
    assert_eq!(sound.len(), 2, "{sound:?}");
    assert_eq!(
        (sound[0]["on"].as_bool(), sound[0]["freq"].as_f64()),
        (Some(true), Some(1000.0))
    );
    assert_eq!(sound[1]["on"], false);
    let ms = (sound[1]["state"].as_u64().unwrap() - sound[0]["state"].as_u64().unwrap()) / 16_000;
    assert!((95..=110).contains(&ms), "tone lasted {ms} ms");
    let tx: Vec<u64> = of_kind(&ev, "ir-tx")
        .iter()
        .map(|e| e["byte"].as_u64().unwrap())
        .collect();
    let rx: Vec<u64> = of_kind(&ev, "ir-rx")
        .iter()
        .map(|e| e["byte"].as_u64().unwrap())
        .collect();
    // Five fixed bytes, then input 1 (open: 1023 >> 2) and the battery (9000 mV: 319 >> 2).
    assert_eq!(tx, vec![0x55, 0xFF, 0x00, 0x10, 0xEF, 0xFF, 319 >> 2]);
    assert_eq!(rx, tx, "the brick hears its own transmission");
    for e in of_kind(&ev, "ir-tx") {
        assert_eq!(
            (e["format"].as_str(), e["baud"].as_u64()),
            (Some("8O1"), Some(2403))
        );
    }
    // Each echo arrives one 11-bit frame after its start.
    for e in of_kind(&ev, "ir-rx") {
        assert_eq!(
            e["state"].as_u64().unwrap() - e["start"].as_u64().unwrap(),
            11 * 6656
        );
        assert_eq!(e["own"], true);
    }
    let faults = of_kind(&ev, "fault");
    assert_eq!(faults.len(), 1);
    assert_eq!(
        (faults[0]["fault"].as_str(), faults[0]["addr"].as_str()),
        (Some("open-bus"), Some("0x4000"))
    );
    assert!(
        of_kind(&ev, "button").is_empty(),
        "--off: no power-on press"
    );
}

fn sensor_bytes(extra: &[&str]) -> (Vec<u64>, Vec<Value>) {
    let rom = demo_rom();
    let mut args = vec!["--rom", &rom, "--for", "400ms", "--off", "--events", "-"];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev = events(&out);
    let tx: Vec<u64> = of_kind(&ev, "ir-tx")
        .iter()
        .map(|e| e["byte"].as_u64().unwrap())
        .collect();
    (tx[5..].to_vec(), ev)
}

#[test]
fn sensors_and_battery_reach_the_ad_converter() {
    // The demo ROM powers input 1 (P6.2), converts AN2 and AN3 and sends raw >> 2.
    let (bytes, ev) = sensor_bytes(&["--sensor", "1=light:50", "--battery", "8000"]);
    assert_eq!(
        bytes,
        vec![(1023 - 50 * 156 / 25) >> 2, (8000 * 1560 / 43_988) >> 2]
    );
    let power = of_kind(&ev, "sensor-power");
    assert_eq!(
        (power[0]["input"].as_u64(), power[0]["on"].as_bool()),
        (Some(1), Some(true))
    );
    let (bytes, _) = sensor_bytes(&["--sensor", "1=touch:1"]);
    assert_eq!(bytes[0], 0x40 >> 2);
    let (bytes, _) = sensor_bytes(&["--sensor", "1=raw:512", "--sensor", "2=raw:0"]);
    assert_eq!(bytes[0], 512 >> 2, "input 2 is another channel");
}

#[test]
fn power_on_press_unless_off() {
    let out = run(&["--rom", &demo_rom(), "--for", "300ms", "--events", "-"]);
    let buttons: Vec<(String, bool)> = of_kind(&events(&out), "button")
        .iter()
        .map(|b| {
            (
                b["button"].as_str().unwrap().to_string(),
                b["pressed"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        buttons,
        vec![("on-off".to_string(), true), ("on-off".to_string(), false)]
    );
}

#[test]
fn presses_are_scheduled_at_their_time() {
    let out = run(&[
        "--rom",
        &demo_rom(),
        "--for",
        "200ms",
        "--off",
        "--events",
        "-",
        "--press",
        "view@20ms+30ms",
        "--press",
        "prgm@50ms",
    ]);
    let b: Vec<(u64, String, bool)> = of_kind(&events(&out), "button")
        .iter()
        .map(|e| {
            (
                e["state"].as_u64().unwrap(),
                e["button"].as_str().unwrap().to_string(),
                e["pressed"].as_bool().unwrap(),
            )
        })
        .collect();
    let ms = 16_000;
    assert_eq!(
        b,
        vec![
            (20 * ms, "view".into(), true),
            (50 * ms, "view".into(), false),
            (50 * ms, "prgm".into(), true),
            (150 * ms, "prgm".into(), false)
        ]
    );
}

#[test]
fn print_lcd_prints_the_documented_layout() {
    let out = run(&["--rom", &demo_rom(), "--for", "300ms", "--print-lcd"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim_end(),
        "[ 1234] [7] man-body man-leg1 s1-active"
    );
}

#[test]
fn events_to_a_file_and_state_durations() {
    let dir = temp_dir("cli");
    let file = dir.join("events.jsonl");
    let out = run(&[
        "--rom",
        &demo_rom(),
        "--for",
        "5000000states",
        "--off",
        "--events",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&file).unwrap();
    let last: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert!(last["state"].as_u64().unwrap() <= 5_000_100);
    assert!(text.lines().count() > 10);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn fault_exit_stops_with_nonzero_status() {
    let out = run(&["--rom", &demo_rom(), "--for", "1s", "--off", "--fault=exit"]);
    assert_eq!(out.status.code(), Some(3));
    let err = stderr(&out);
    assert!(
        err.contains("guest fault") && err.contains("0x4000"),
        "{err}"
    );
}

#[test]
fn bad_options_and_files_give_one_sentence() {
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "--rom".into(),
                "/nonexistent/rom.bin".into(),
                "--for".into(),
                "1ms".into(),
            ],
            "cannot read /nonexistent/rom.bin",
        ),
        (
            vec![
                "--rom".into(),
                env!("CARGO_MANIFEST_DIR").to_string() + "/Cargo.toml",
                "--for".into(),
                "1ms".into(),
            ],
            "is text but not S-record",
        ),
        (
            vec![
                "--rom".into(),
                demo_rom(),
                "--for".into(),
                "1ms".into(),
                "--firmware".into(),
                demo_rom(),
                "--firmware-base".into(),
                "0xc000".into(),
            ],
            "outside RAM",
        ),
        (
            vec!["decode".into(), "/nonexistent/capture.jsonl".into()],
            "/nonexistent/capture.jsonl",
        ),
        (
            vec!["--ir".into(), "stdio".into(), "--events".into(), "-".into()],
            "cannot both use stdout",
        ),
        (
            vec![
                "--rom".into(),
                demo_rom(),
                "--for".into(),
                "1ms".into(),
                "--ir".into(),
                "carrier-pigeon".into(),
            ],
            "not an IR spec",
        ),
    ];
    for (args, want) in cases {
        let out = exe().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = stderr(&out);
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one sentence: {err}");
    }
    for args in [
        &["--for", "3d"][..],
        &["--press", "stop@1s"],
        &["--sensor", "4=touch:1"],
        &["--speed", "0"],
    ] {
        let out = run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = stderr(&out);
        assert!(
            err.starts_with("rcx-emu: ") && err.trim_end().lines().count() == 1,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn firmware_needs_an_idle_rom() {
    // A firmware image is valid, but the demo ROM never reaches the ROM idle state.
    let dir = temp_dir("fw");
    let fw = dir.join("fw.bin");
    std::fs::write(&fw, [0x54, 0x70]).unwrap();
    let out = run(&[
        "--rom",
        &demo_rom(),
        "--off",
        "--for",
        "1ms",
        "--firmware",
        fw.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("did not become idle"),
        "{}",
        stderr(&out)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn disasm_lists_the_demo_rom_like_objdump() {
    let out = run(&["disasm", &demo_rom(), "--start", "0x50", "--len", "8"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(
        lines[0].contains("50:") && lines[0].contains("79 07 ff 80") && lines[0].contains("mov.w"),
        "{text}"
    );
    assert!(
        lines[2].contains("mov.b") && lines[2].contains("0xf000"),
        "{text}"
    );
}

#[test]
fn bench_reports_speed() {
    let out = run(&["bench", "--for", "200ms"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("states/s") && text.contains("x real time"),
        "{text}"
    );
}

#[test]
fn asm_images_match_source() {
    if !test_support::have_tools(
        &["h8300-hms-as", "h8300-hms-ld", "h8300-hms-objcopy"],
        "binutils-h8300-hms",
    ) {
        return;
    }
    let out = Command::new("bash")
        .arg(asm_dir().join("build.sh"))
        .arg("--check")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn ir_stdio_open_rom_answers_alive_with_echo() {
    use std::io::Write;
    use std::process::Stdio;
    // Embedded open ROM, switched on; the host side arrives after it booted.
    let mut child = exe()
        .args(["--ir", "stdio", "--for", "1500ms", "--speed", "1"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let alive = [0x55, 0xFF, 0x00, 0x10, 0xEF, 0x10, 0xEF];
    child.stdin.take().unwrap().write_all(&alive).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    // Serial-tower echo of the request, then the ROM's reply (opcode complemented).
    let mut want = alive.to_vec();
    want.extend_from_slice(&[0x55, 0xFF, 0x00, 0xEF, 0x10, 0xEF, 0x10]);
    assert_eq!(out.stdout, want);
}

#[test]
fn record_writes_a_capture_that_decode_reads() {
    let dir = temp_dir("rec");
    let cap = dir.join("demo.jsonl");
    let out = run(&[
        "--rom",
        &demo_rom(),
        "--off",
        "--for",
        "400ms",
        "--record",
        cap.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&cap).unwrap();
    assert!(text.lines().count() >= 2, "{text}");
    let out = run(&["decode", cap.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!out.stdout.is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn rom_call_diagnostics_through_the_cli() {
    let rom =
        std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../roms/open-rom.bin"))
            .unwrap();
    let trap = (0x1000..0x4000usize)
        .step_by(2)
        .find(|&a| rom[a] == 0x57 && rom[a + 1] == 0x57)
        .unwrap() as u16;
    let [hi, lo] = trap.to_be_bytes();
    // jsr @trap; mov.b #0x80,r0l; mov.b r0l,@0xf000; bra .
    let code = [
        0x5E, 0x00, hi, lo, 0xF8, 0x80, 0x6A, 0x88, 0xF0, 0x00, 0x40, 0xFE,
    ];
    let dir = temp_dir("romcall");
    let fw = dir.join("fw.bin");
    std::fs::write(&fw, code).unwrap();
    let out = run(&[
        "--firmware",
        fw.to_str().unwrap(),
        "--firmware-base",
        "0x8000",
        "--for",
        "1s",
        "--events",
        "-",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev = events(&out);
    let calls = of_kind(&ev, "rom-call");
    assert_eq!(calls.len(), 1, "{calls:?}");
    assert_eq!(calls[0]["addr"], format!("0x{trap:04x}"));
    assert_eq!(calls[0]["caller"], "0x8000");
    let msg = format!(
        "firmware called ROM 0x{trap:04x}, which the open ROM does not implement (from 0x8000)"
    );
    assert!(stderr(&out).contains(&msg), "{}", stderr(&out));
    // The firmware kept running after the call.
    assert!(of_kind(&ev, "motor")
        .iter()
        .any(|m| m["port"] == "A" && m["mode"] == "fwd"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn brickos_firmware_starts_on_the_open_rom() {
    let srec = test_support::BRICKOS_SREC;
    if test_support::brickos_srec().is_none() {
        return;
    }
    let idle = run(&["--for", "1s", "--print-lcd"]);
    let out = run(&[
        "--firmware",
        srec,
        "--for",
        "2s",
        "--print-lcd",
        "--events",
        "-",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let lcd = text.lines().last().unwrap();
    assert_ne!(
        lcd,
        String::from_utf8_lossy(&idle.stdout).trim_end(),
        "brickOS changed the display"
    );
    assert!(lcd.contains("man-body"), "{lcd}");
    assert!(of_kind(&events(&out), "fault").is_empty(), "{text}");
}

#[test]
fn a_recorded_session_replays_and_a_tampered_one_does_not() {
    use std::io::Write;
    use std::process::Stdio;
    let dir = temp_dir("replay");
    let cap = dir.join("alive.jsonl");
    let mut child = exe()
        .args([
            "--ir",
            "stdio",
            "--for",
            "1500ms",
            "--speed",
            "1",
            "--record",
            cap.to_str().unwrap(),
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    child
        .stdin
        .take()
        .unwrap()
        .write_all(&[0x55, 0xFF, 0x00, 0x10, 0xEF, 0x10, 0xEF])
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let out = run(&["replay", cap.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("7 brick bytes matched"));
    // The reply opcode 0xef changed to 0xee: the brick's side no longer matches.
    let text = std::fs::read_to_string(&cap).unwrap();
    let tampered = text.replace(
        "\"bytes\":\"55ff00ef10ef10\"",
        "\"bytes\":\"55ff00ee11ee11\"",
    );
    assert_ne!(tampered, text, "the capture holds the alive reply");
    let bad = dir.join("tampered.jsonl");
    std::fs::write(&bad, tampered).unwrap();
    let out = run(&["replay", bad.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(stderr(&out).contains("differs"), "{}", stderr(&out));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sigterm_ends_an_open_ended_run_cleanly() {
    use std::process::Stdio;
    let child = exe()
        .args(["--ir", "none", "--speed", "1", "--print-lcd"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(800));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("man-body"),
        "the LCD is printed at the clean stop"
    );
}

#[test]
fn sigusr1_presses_on_off_in_a_running_emulator() {
    use std::process::Stdio;
    // `--off`: the brick stays in standby until On-Off is pressed.
    let child = exe()
        .args(["--ir", "none", "--off", "--speed", "1", "--print-lcd"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(Command::new("kill")
        .args(["-USR1", &pid])
        .status()
        .unwrap()
        .success());
    std::thread::sleep(std::time::Duration::from_millis(700));
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("SIGUSR1: pressing on-off"),
        "{}",
        stderr(&out)
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("man-body"),
        "the open ROM switched on: {}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let rom = demo_rom();
    for args in [
        vec!["disasm", rom.as_str()],
        vec!["bench", "--for", "50ms"],
        // A long run: it must end when its events reader goes away.
        vec!["--rom", rom.as_str(), "--for", "600s", "--events", "-"],
    ] {
        let mut child = exe()
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        assert!(!first.is_empty(), "{args:?} printed a line");
        // The reader is gone now, like `| head -1`.
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", stderr(&out));
        assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    }
}

/// The log names the CPU engine; `--no-jit` is accepted by every build
/// (a build without the JIT interprets anyway) and changes nothing the run
/// writes: the same events, byte for byte.
#[test]
fn the_log_says_which_cpu_engine_runs_and_no_jit_changes_no_output() {
    let fw = test_support::BRICKOS_SREC;
    let args: Vec<&str> = if std::path::Path::new(fw).exists() {
        vec!["--firmware", fw, "--for", "1500ms", "--events", "-"]
    } else {
        vec!["--for", "1500ms", "--events", "-"]
    };
    let plain = run(&args);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let mut no_jit_args = args.clone();
    no_jit_args.push("--no-jit");
    let no_jit = run(&no_jit_args);
    assert!(no_jit.status.success(), "{}", stderr(&no_jit));
    assert!(!plain.stdout.is_empty());
    assert_eq!(plain.stdout, no_jit.stdout, "--no-jit changed the events");
    let engine = |out: &std::process::Output| {
        stderr(out)
            .lines()
            .find(|l| l.contains("CPU: "))
            .map(str::to_owned)
            .unwrap_or_default()
    };
    assert!(engine(&plain).contains("interpreter"), "{}", stderr(&plain));
    assert!(
        engine(&no_jit).contains("interpreter"),
        "{}",
        stderr(&no_jit)
    );
    if cfg!(feature = "jit") {
        assert!(engine(&plain).contains("JIT"), "{}", stderr(&plain));
        assert!(engine(&no_jit).contains("--no-jit"), "{}", stderr(&no_jit));
    } else {
        assert!(
            engine(&plain).contains("without the jit feature"),
            "{}",
            stderr(&plain)
        );
    }
}

#[test]
fn the_log_says_which_rom_runs() {
    let out = run(&["--for", "10ms"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the embedded open ROM"),
        "{}",
        stderr(&out)
    );
    let rom = demo_rom();
    let out = run(&["--rom", &rom, "--for", "10ms"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("ROM: {rom}")),
        "{}",
        stderr(&out)
    );
}

#[test]
fn decode_names_the_opcodes_of_a_committed_capture() {
    let capture = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/captures/junk-then-nqc-alive.jsonl");
    let out = run(&["decode", capture.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("0x10 alive"), "{text}");
    assert!(
        text.lines().filter(|l| l.contains('→')).count() > 5,
        "{text}"
    );
}

/// At `--speed max` a long run's events reach the `--events` file while it
/// runs (flushed at least every 250 ms of wall time), not only at its end: a
/// reader tailing the file sees the boot's power and LCD events.
#[test]
fn events_reach_the_file_while_the_run_goes_on() {
    let dir = temp_dir("events-tail");
    let path = dir.join("events.jsonl");
    let mut child = exe()
        .args(["--speed", "max", "--for", "1h", "--events"])
        .arg(&path)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn rcx-emu");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    let mut text = String::new();
    while std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(100));
        text = std::fs::read_to_string(&path).unwrap_or_default();
        if text.contains(r#""kind":"lcd""#) {
            break;
        }
    }
    let still_running = matches!(child.try_wait(), Ok(None));
    let _ = child.kill();
    let _ = child.wait();
    assert!(still_running, "the hour of emulated time was still running");
    assert!(
        text.contains(r#""kind":"power""#) && text.contains(r#""kind":"lcd""#),
        "boot events in the file during the run: {text:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
