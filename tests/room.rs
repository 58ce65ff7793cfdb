//! Two real `rcx-emu` processes at `--speed max` in one timed TCP room
//! (docs/ir-link.md §3.2), with no LEGO files and no Debian tools but
//! binutils-h8300-hms: brick B hosts the room and runs the embedded open
//! ROM alone (it answers alive itself); brick A joins it and runs
//! `tests/data/asm/room-pinger.s`, which drives the SCI at 2400 8O1, sends
//! an alive request every ~110 ms and flips motor A on each well-formed
//! reply. Without shared emulated time the two bricks run at unrelated
//! rates and tear each other's packets; with it they talk at any speed,
//! and the same pair gives the same events twice.

mod tools_common;

#[path = "support/rom.rs"]
#[allow(dead_code)]
mod rom;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tools_common::{emu_binary, read_events, skip, TempDir};

const PINGER: &str = include_str!("data/asm/room-pinger.s");
const ALIVE: [u8; 7] = [0x55, 0xff, 0x00, 0x10, 0xef, 0x10, 0xef];
/// Emulated run of each brick.
const RUN: &str = "8s";

/// The emulator and the assembled pinger, or `None` after SKIPPED.
fn setup(dir: &TempDir) -> Option<(PathBuf, PathBuf)> {
    let emu = match emu_binary() {
        Ok(e) => e,
        Err(why) => {
            skip(&why);
            return None;
        }
    };
    let code = rom::assemble(&pinger_source(16000))?;
    let fw = dir.join("pinger.bin");
    std::fs::write(&fw, code).unwrap();
    Some((emu, fw))
}

/// The pinger with `listen` turns of its receive loop (~4.25 µs each)
/// between requests.
fn pinger_source(listen: u32) -> String {
    let line = "LISTEN, 16000";
    assert!(PINGER.contains(line));
    PINGER.replace(line, &format!("LISTEN, {listen}"))
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

fn spawn(emu: &Path, dir: &TempDir, name: &str, args: &[&str]) -> Child {
    Command::new(emu)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(dir.join(&format!("{name}.stderr"))).unwrap())
        .spawn()
        .expect("spawn rcx-emu")
}

/// A brick started with `first` and then on IR line `ir` at `speed` for
/// `run`, writing its events to `events`.
#[allow(clippy::too_many_arguments)]
fn spawn_brick(
    emu: &Path,
    dir: &TempDir,
    name: &str,
    first: &[&str],
    ir: &str,
    speed: &str,
    run: &str,
    events: &Path,
) -> Child {
    let mut args = first.to_vec();
    let events = events.to_str().unwrap();
    args.extend_from_slice(&[
        "--ir", ir, "--speed", speed, "--for", run, "--events", events,
    ]);
    spawn(emu, dir, name, &args)
}

fn stderr(dir: &TempDir, name: &str) -> String {
    std::fs::read_to_string(dir.join(&format!("{name}.stderr"))).unwrap_or_default()
}

/// Wait for `child` to exit 0 within `limit`, else kill it and fail.
fn finish(mut child: Child, dir: &TempDir, name: &str, limit: Duration) {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            assert!(s.success(), "{name}: {s}: {}", stderr(dir, name));
            return;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{name} still running after {limit:?}: {}",
                stderr(dir, name)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Brick B's room (`,wait=1`: it starts when A has joined), listening.
fn start_room(
    emu: &Path,
    dir: &TempDir,
    port: u16,
    events: &Path,
    run: &str,
    speed: &str,
) -> Child {
    let ir = format!("tcp-listen:127.0.0.1:{port},wait=1");
    let room = spawn_brick(emu, dir, "b", &[], &ir, speed, run, events);
    let t0 = Instant::now();
    while !stderr(dir, "b").contains("IR room listening") {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the room never listened: {}",
            stderr(dir, "b")
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    room
}

fn start_pinger(
    emu: &Path,
    dir: &TempDir,
    fw: &Path,
    port: u16,
    events: &Path,
    run: &str,
    speed: &str,
) -> Child {
    let ir = format!("tcp:127.0.0.1:{port}");
    let firmware = [
        "--firmware",
        fw.to_str().unwrap(),
        "--firmware-base",
        "0x8000",
    ];
    spawn_brick(emu, dir, "a", &firmware, &ir, speed, run, events)
}

/// Run the pair once at `speed`; the two events files' text.
fn pair(emu: &Path, dir: &TempDir, fw: &Path, tag: &str, speed: &str) -> (String, String) {
    let (a_ev, b_ev) = (
        dir.join(&format!("a{tag}.jsonl")),
        dir.join(&format!("b{tag}.jsonl")),
    );
    let port = free_port();
    let room = start_room(emu, dir, port, &b_ev, RUN, speed);
    let a = start_pinger(emu, dir, fw, port, &a_ev, RUN, speed);
    finish(a, dir, "a", Duration::from_secs(60));
    finish(room, dir, "b", Duration::from_secs(60));
    assert!(
        stderr(dir, "a").contains("timed"),
        "A joined timed: {}",
        stderr(dir, "a")
    );
    (
        std::fs::read_to_string(&a_ev).unwrap(),
        std::fs::read_to_string(&b_ev).unwrap(),
    )
}

/// A's replies (motor A changes) and B's intact alive requests.
fn count(a_ev: &Path, b_ev: &Path) -> (usize, usize, usize) {
    let replies = read_events(a_ev)
        .iter()
        .filter(|e| e["kind"] == "motor" && e["port"] == "A" && e["mode"] != "float")
        .count();
    let heard: Vec<serde_json::Value> = read_events(b_ev)
        .into_iter()
        .filter(|e| e["kind"] == "ir-rx" && e["own"] == false)
        .collect();
    let garbled = heard.iter().filter(|e| e["garbled"] == true).count();
    let bytes: Vec<u8> = heard
        .iter()
        .filter(|e| e["garbled"] == false)
        .map(|e| e["byte"].as_u64().unwrap_or(0) as u8)
        .collect();
    let requests = bytes.windows(ALIVE.len()).filter(|w| *w == ALIVE).count();
    (replies, requests, garbled)
}

#[test]
fn two_bricks_at_speed_max_in_a_timed_room_talk() {
    let dir = TempDir::new("room-talk");
    let Some((emu, fw)) = setup(&dir) else {
        return;
    };
    pair(&emu, &dir, &fw, "", "max");
    let (replies, requests, garbled) = count(&dir.join("a.jsonl"), &dir.join("b.jsonl"));
    // 8 s emulated, a request every ~110 ms once A runs (B answers every
    // other one: the ROM takes a repeated opcode as a retry).
    assert!(
        replies >= 10,
        "A got {replies} replies; B heard {requests} requests, {garbled} garbled"
    );
    assert!(
        requests >= replies,
        "B heard {requests} intact requests for {replies} replies"
    );
    assert_eq!(garbled, 0, "no torn frames on B's air");
}

#[test]
fn the_same_pair_gives_the_same_events_at_any_speed() {
    let dir = TempDir::new("room-twice");
    let Some((emu, fw)) = setup(&dir) else {
        return;
    };
    // At full speed and paced at 16× real time (0.5 s of wall time).
    let first = pair(&emu, &dir, &fw, "1", "max");
    let second = pair(&emu, &dir, &fw, "2", "16");
    assert!(first.0.lines().count() > 10 && first.1.lines().count() > 10);
    assert!(first.0 == second.0, "brick A's events differ between runs");
    assert!(first.1 == second.1, "brick B's events differ between runs");
}

#[test]
fn a_raw_client_in_a_timed_room_still_gets_its_reply() {
    let dir = TempDir::new("room-raw");
    let Some((emu, _)) = setup(&dir) else {
        return;
    };
    // A request every ~290 ms: the air stays free often enough for ours.
    let Some(code) = rom::assemble(&pinger_source(60000)) else {
        return;
    };
    let fw = dir.join("pinger-slow.bin");
    std::fs::write(&fw, code).unwrap();
    let port = free_port();
    // Long runs: the test ends them once the reply came.
    let mut room = start_room(&emu, &dir, port, &dir.join("b.jsonl"), "600s", "max");
    let mut a = start_pinger(&emu, &dir, &fw, port, &dir.join("a.jsonl"), "600s", "max");
    // A raw client (no hello) asks with the toggled alive 0x18, which A never
    // sends, so the reply 0xe7 is its own; it hears A's traffic too. The
    // bricks run ~10× real time: B is booted within 0.5 s.
    let mut raw = TcpStream::connect(("127.0.0.1", port)).expect("raw client");
    raw.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let ask = rom::slow_packet(&[0x18]);
    let want = rom::slow_reply(&[0xe7]);
    let mut heard = Vec::new();
    let t0 = Instant::now();
    let mut asked = 0;
    let mut buf = [0u8; 512];
    // Retry like a PC tool: A's requests may collide with ours.
    while !heard.windows(want.len()).any(|w| w == want.as_slice()) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no reply to the raw client after {asked} requests: heard {heard:02x?}"
        );
        if t0.elapsed() > Duration::from_millis(300 * (asked + 1)) {
            raw.write_all(&ask).unwrap();
            asked += 1;
        }
        if let Ok(n) = raw.read(&mut buf) {
            heard.extend_from_slice(&buf[..n]);
        }
    }
    drop(raw);
    for child in [&mut a, &mut room] {
        assert!(child.try_wait().unwrap().is_none(), "both bricks still run");
        let _ = child.kill();
        let _ = child.wait();
    }
    assert!(
        stderr(&dir, "a").contains("timed"),
        "A joined timed: {}",
        stderr(&dir, "a")
    );
}

#[test]
fn a_room_waiting_for_its_member_ends_at_once_on_sigterm() {
    let dir = TempDir::new("room-term");
    let emu = match emu_binary() {
        Ok(e) => e,
        Err(why) => return skip(&why),
    };
    let port = free_port();
    let mut room = start_room(&emu, &dir, port, &dir.join("b.jsonl"), "600s", "max");
    // Nobody joins: the brick waits for its member (`,wait=1`).
    std::thread::sleep(Duration::from_millis(300));
    assert!(room.try_wait().unwrap().is_none(), "the room waits");
    let t0 = Instant::now();
    let ok = Command::new("kill")
        .args(["-TERM", &room.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok);
    let status = loop {
        if let Some(s) = room.try_wait().unwrap() {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "still running");
        std::thread::sleep(Duration::from_millis(2));
    };
    let took = t0.elapsed();
    assert!(status.success(), "{status}: {}", stderr(&dir, "b"));
    assert!(took < Duration::from_millis(100), "SIGTERM took {took:?}");
}
