//! The paced session loop, capture write → read round trip, and replay.

mod common;

use std::ffi::CString;
use std::time::{Duration, Instant};

use common::FakeBrick;
use rcx_link::capture::{read_capture, CaptureDir, CaptureWriter};
use rcx_link::medium::{HostChunk, Medium, SciLine};
use rcx_link::packet::encode_slow;
use rcx_link::transport::{NoTransport, PtyTransport, Transport};
use rcx_link::{
    decode, replay, run, Brick, ReplayError, RunOptions, Runner, Speed, Step, STATES_PER_SECOND,
};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("rcx-link-session-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir.join(name)
}

/// A fake brick and a runner at `--speed 1` with no host side.
fn real_time_runner() -> (FakeBrick, Runner) {
    let opts = RunOptions {
        speed: Speed::Times(1.0),
        ..RunOptions::default()
    };
    (FakeBrick::new(), Runner::new(opts, 0, &NoTransport))
}

/// A quiet link (no host byte, no brick frame for QUIET_STATES) waits in
/// ~50 ms steps (no host side: QUIET_SLEEP_WAKING) and catches up in one
/// slice: far fewer wake-ups than one per 1 ms slice, and the brick is still
/// never ahead of wall time.
#[test]
fn a_quiet_link_wakes_up_less_often() {
    let (mut brick, mut runner) = real_time_runner();
    let t0 = Instant::now();
    let quiet_from = rcx_link::session::QUIET_STATES;
    let end = quiet_from + STATES_PER_SECOND / 2;
    let mut waits = 0;
    while brick.now() < end {
        let step = runner.step(&mut brick, &mut NoTransport).expect("step");
        if step == Step::Waited && brick.now() >= quiet_from {
            waits += 1;
        }
        let allowed = (t0.elapsed().as_secs_f64() * STATES_PER_SECOND as f64) as u64;
        assert!(
            brick.now() <= allowed + STATES_PER_SECOND / 1000,
            "ahead of wall time"
        );
    }
    // 500 ms paced slice by slice waits about 500 times; quiet, about 50.
    assert!(waits < 150, "{waits} waits in 500 ms of a quiet link");
}

/// A quiet link catches up in single slices of at most QUIET_SLICE_STATES
/// (one per wake-up, not ten 1 ms slices), and `step_within` never runs past
/// its limit (a save point).
#[test]
fn a_quiet_link_catches_up_in_one_slice_within_the_limit() {
    use rcx_link::session::{DEFAULT_SLICE_STATES, QUIET_SLICE_STATES, QUIET_STATES};
    let (mut brick, mut runner) = real_time_runner();
    while brick.now() < QUIET_STATES {
        runner.step(&mut brick, &mut NoTransport).expect("step");
    }
    let (mut ran, mut longest) = (0, 0);
    while ran < 10 {
        let before = brick.now();
        if runner.step(&mut brick, &mut NoTransport).expect("step") == Step::Ran {
            ran += 1;
            longest = longest.max(brick.now() - before);
            assert!(brick.now() - before <= QUIET_SLICE_STATES);
        }
    }
    assert!(
        longest > DEFAULT_SLICE_STATES,
        "quiet slices longer than 1 ms: {longest}"
    );
    let limit = DEFAULT_SLICE_STATES / 2 + 1;
    for _ in 0..20 {
        let before = brick.now();
        runner
            .step_within(&mut brick, &mut NoTransport, limit)
            .expect("step");
        assert!(brick.now() - before <= limit, "past the save point");
    }
}

/// With a longer quiet wait (`set_quiet_wait`: rcx-emu's when no front end
/// shows the brick), a quiet link catches up in slices of that wait's
/// worth: longer than the default quiet slice, never longer than the wait,
/// never ahead of wall time.
#[test]
fn a_longer_quiet_wait_catches_up_in_longer_slices() {
    use rcx_link::session::{QUIET_SLEEP_UNWATCHED, QUIET_SLICE_STATES, QUIET_STATES};
    let (mut brick, mut runner) = real_time_runner();
    runner.set_quiet_wait(QUIET_SLEEP_UNWATCHED);
    let wait_states = (QUIET_SLEEP_UNWATCHED.as_secs_f64() * STATES_PER_SECOND as f64) as u64;
    let t0 = Instant::now();
    while brick.now() < QUIET_STATES {
        runner.step(&mut brick, &mut NoTransport).expect("step");
    }
    let (mut ran, mut longest) = (0, 0);
    while ran < 4 {
        let before = brick.now();
        if runner.step(&mut brick, &mut NoTransport).expect("step") == Step::Ran {
            ran += 1;
            longest = longest.max(brick.now() - before);
            assert!(brick.now() - before <= wait_states);
        }
        let allowed = (t0.elapsed().as_secs_f64() * STATES_PER_SECOND as f64) as u64;
        // The runner's clock started a moment before `t0`.
        assert!(
            brick.now() <= allowed + STATES_PER_SECOND / 1000,
            "ahead of wall time"
        );
    }
    assert!(
        longest > QUIET_SLICE_STATES,
        "catch-up slices longer than the default: {longest}"
    );
}

/// Faster than real time, a quiet link waits only until the brick may run
/// one whole catch-up slice, so its slices are whole ones (a slice to wall
/// time comes between when the host lags). (Waiting the
/// whole quiet wait at ×10 left the brick more than the 1 s lag limit
/// behind, which rebased the pacing: one 1 ms slice per wait, 4 ms emulated
/// a second; at ×50 already with the 50 ms wait.) A quiet wait asked longer
/// than [`rcx_link::session::MAX_QUIET_WAIT`] gets that one.
#[test]
fn a_quiet_link_faster_than_real_time_runs_whole_catch_up_slices() {
    use rcx_link::session::{
        MAX_QUIET_WAIT, QUIET_SLEEP_UNWATCHED, QUIET_SLEEP_WAKING, QUIET_STATES,
    };
    // The third asks for more than the lag limit allows: it gets the longest.
    for (speed, asked, wait) in [
        (10.0, QUIET_SLEEP_UNWATCHED, QUIET_SLEEP_UNWATCHED),
        (50.0, QUIET_SLEEP_WAKING, QUIET_SLEEP_WAKING),
        (10.0, Duration::from_secs(5), MAX_QUIET_WAIT),
    ] {
        let mut brick = FakeBrick::new();
        let opts = RunOptions {
            speed: Speed::Times(speed),
            ..RunOptions::default()
        };
        let mut runner = Runner::new(opts, 0, &NoTransport);
        runner.set_quiet_wait(asked);
        let slice = ((wait.as_secs_f64() * STATES_PER_SECOND as f64) as u64)
            .max(rcx_link::session::QUIET_SLICE_STATES);
        while brick.now() < QUIET_STATES {
            runner.step(&mut brick, &mut NoTransport).expect("step");
        }
        let (mut ran, mut whole) = (0, 0);
        while ran < 8 {
            let before = brick.now();
            if runner.step(&mut brick, &mut NoTransport).expect("step") == Step::Ran {
                ran += 1;
                assert!(brick.now() - before <= slice);
                whole += usize::from(brick.now() - before == slice);
            }
        }
        assert!(whole >= 4, "×{speed}: {whole} of 8 quiet slices whole");
    }
}

/// A host side that wakes on input (as a pty does), hands one request over
/// at its first poll and keeps what it is given.
struct WakingHost {
    request: Vec<u8>,
    delivered: Vec<rcx_link::medium::Delivery>,
}

impl Transport for WakingHost {
    fn poll_up_to(&mut self, max: usize) -> Result<Vec<HostChunk>, rcx_link::LinkError> {
        if self.request.is_empty() || max == 0 {
            return Ok(Vec::new());
        }
        Ok(vec![HostChunk {
            at: None,
            source: 0,
            baud: None,
            bytes: std::mem::take(&mut self.request),
        }])
    }
    fn wakes_on_input(&self) -> bool {
        true
    }
    fn send(
        &mut self,
        _bytes: &[u8],
        _audience: rcx_link::Audience,
    ) -> Result<(), rcx_link::LinkError> {
        Ok(())
    }
    fn deliver(&mut self, due: &[rcx_link::medium::Delivery]) -> Result<(), rcx_link::LinkError> {
        self.delivered.extend_from_slice(due);
        Ok(())
    }
    fn host_baud(&mut self) -> Option<u32> {
        None
    }
    fn describe(&self) -> String {
        "waking".into()
    }
}

/// While a tool talks on a transport that wakes on input, slices are a
/// frame of the line long and end where the next byte is due: every echo
/// and reply byte is handed over in the step whose slice ends at its frame's
/// end (not up to a slice later), in far fewer slices than one a millisecond.
#[test]
fn a_talking_link_runs_frame_slices_that_end_where_bytes_are_due() {
    let (mut brick, mut runner) = real_time_runner();
    let mut host = WakingHost {
        request: encode_slow(0x10, &[]),
        delivered: Vec::new(),
    };
    let (mut ran, mut seen) = (0, 0);
    // 7 echo and 7 reply bytes.
    while host.delivered.len() < 14 {
        assert!(brick.now() < STATES_PER_SECOND, "no reply within 1 s");
        if runner.step(&mut brick, &mut host).expect("step") == Step::Ran {
            ran += 1;
        }
        for d in &host.delivered[seen..] {
            assert_eq!(d.at, brick.now(), "byte {:#04x} handed over late", d.byte);
        }
        seen = host.delivered.len();
    }
    let exchange_ms = brick.now() / (STATES_PER_SECOND / 1000);
    assert!(
        ran < exchange_ms / 2,
        "{ran} slices for an exchange of {exchange_ms} ms"
    );
}

#[test]
fn emulated_time_never_runs_ahead_of_wall_time() {
    let mut brick = FakeBrick::new();
    let t0 = Instant::now();
    let opts = RunOptions {
        speed: Speed::Times(1.0),
        until: Some(STATES_PER_SECOND / 5),
        ..RunOptions::default()
    };
    let s = run(&mut brick, &mut NoTransport, opts).expect("run");
    let wall = t0.elapsed();
    assert_eq!(s.states, STATES_PER_SECOND / 5);
    assert!(
        wall >= Duration::from_millis(195),
        "200 ms emulated took only {wall:?} of wall time"
    );
    // Upper bounds are loose: the machine may be busy.
    assert!(wall < Duration::from_secs(3), "{wall:?}");

    let mut brick = FakeBrick::new();
    let t0 = Instant::now();
    let opts = RunOptions {
        speed: Speed::Times(4.0),
        until: Some(STATES_PER_SECOND * 4 / 10),
        ..RunOptions::default()
    };
    run(&mut brick, &mut NoTransport, opts).expect("run");
    let wall = t0.elapsed();
    assert!(
        wall >= Duration::from_millis(95) && wall < Duration::from_secs(3),
        "400 ms at ×4: {wall:?}"
    );

    let mut brick = FakeBrick::new();
    let t0 = Instant::now();
    let opts = RunOptions {
        speed: Speed::Max,
        until: Some(STATES_PER_SECOND * 10),
        ..RunOptions::default()
    };
    run(&mut brick, &mut NoTransport, opts).expect("run");
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "max is unpaced: {:?}",
        t0.elapsed()
    );
    assert_eq!(brick.now(), STATES_PER_SECOND * 10);
}

#[test]
fn speed_parses() {
    assert_eq!("max".parse::<Speed>(), Ok(Speed::Max));
    assert_eq!("2.5".parse::<Speed>(), Ok(Speed::Times(2.5)));
    assert!(
        "0".parse::<Speed>().is_err()
            && "-1".parse::<Speed>().is_err()
            && "fast".parse::<Speed>().is_err()
    );
}

/// Open the slave like a tool at 2400, write a ping, collect what comes back.
fn tool_ping(path: std::path::PathBuf) -> (Vec<u8>, Duration) {
    let c = CString::new(path.as_os_str().as_encoded_bytes()).expect("path");
    // SAFETY: libc calls on our own fd and buffers.
    unsafe {
        let fd = libc::open(c.as_ptr(), libc::O_RDWR | libc::O_NOCTTY);
        assert!(fd >= 0);
        let mut t: libc::termios = std::mem::zeroed();
        t.c_cflag = libc::CREAD | libc::CLOCAL | libc::CS8 | libc::PARENB | libc::PARODD;
        libc::cfsetospeed(&mut t, libc::B2400);
        libc::cfsetispeed(&mut t, libc::B2400);
        libc::tcsetattr(fd, libc::TCSANOW, &t);
        std::thread::sleep(Duration::from_millis(30));
        let ping = encode_slow(0x10, &[]);
        let t0 = Instant::now();
        libc::write(fd, ping.as_ptr().cast(), ping.len());
        let mut got = Vec::new();
        while got.len() < 14 && t0.elapsed() < Duration::from_secs(3) {
            let mut pfd = libc::pollfd {
                fd,
                events: libc::POLLIN,
                revents: 0,
            };
            if libc::poll(&mut pfd, 1, 10) > 0 {
                let mut buf = [0u8; 64];
                let n = libc::read(fd, buf.as_mut_ptr().cast(), buf.len());
                if n > 0 {
                    got.extend_from_slice(&buf[..n as usize]);
                }
            }
        }
        let took = t0.elapsed();
        libc::close(fd);
        (got, took)
    }
}

#[test]
fn pty_session_echo_reply_record_and_replay() {
    let mut pty = PtyTransport::open(None).expect("pty");
    let path = pty.path().to_path_buf();
    let rec = tmp("ping.jsonl");
    let writer = CaptureWriter::create(&rec, serde_json::json!({ "note": "pty ping test" }))
        .expect("capture");
    let tool = std::thread::spawn(move || tool_ping(path));
    let mut brick = FakeBrick::new();
    let opts = RunOptions {
        speed: Speed::Times(1.0),
        until: Some(STATES_PER_SECOND * 3 / 4),
        record: Some(writer),
        ..RunOptions::default()
    };
    let summary = run(&mut brick, &mut pty, opts).expect("run");
    let (got, took) = tool.join().expect("tool");
    let ping = encode_slow(0x10, &[]);
    let reply = encode_slow(0xef, &[]);
    assert_eq!(
        got,
        ping.iter()
            .chain(reply.iter())
            .copied()
            .collect::<Vec<u8>>(),
        "echo, then the reply"
    );
    // 14 frames of 4.576 ms plus 1 ms latency at real time: at least ~60 ms.
    assert!(
        took >= Duration::from_millis(60),
        "the IR link is serialised at frame time: {took:?}"
    );
    assert_eq!((summary.host_bytes, summary.brick_bytes), (7, 7));

    // The capture holds every byte with its state, and decodes.
    let cap = read_capture(&rec).expect("read capture");
    assert!(cap.has_states());
    let host: Vec<_> = cap
        .events
        .iter()
        .filter(|e| e.dir == CaptureDir::Host)
        .collect();
    assert_eq!(host.len(), 1, "back-to-back host frames make one line");
    assert_eq!(host[0].bytes, ping);
    assert_eq!(host[0].baud, Some(2400));
    assert_eq!(host[0].bit_states, Some(6656));
    assert_eq!(host[0].format.as_deref(), Some("8O1"));
    let first = host[0].state.expect("state");
    let brick_ev: Vec<_> = cap
        .events
        .iter()
        .filter(|e| e.dir == CaptureDir::Brick && !e.echo)
        .collect();
    assert_eq!(brick_ev[0].bytes, reply);
    assert_eq!(
        brick_ev[0].state,
        Some(first + 7 * 73_216 + common::LATENCY)
    );
    let text = decode(&cap);
    assert!(
        text.contains("→ 0x10 alive")
            && text.contains("← 0xef alive reply")
            && text.contains("↩ echo 7 bytes"),
        "{text}"
    );

    // Replaying our own capture into a fresh brick reproduces it state for state.
    let mut fresh = FakeBrick::new();
    let report = replay(&mut fresh, &cap).expect("replay");
    assert_eq!((report.host_bytes, report.brick_bytes), (7, 7));

    // A brick that answers differently fails at the first differing byte.
    let mut mute = FakeBrick::new();
    mute.answer = false;
    match replay(&mut mute, &cap) {
        Err(ReplayError::Mismatch {
            index: 0,
            expected: Some(0x55),
            got: None,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    std::fs::remove_file(&rec).ok();
}

#[test]
fn capture_round_trip_keeps_every_frame() {
    let rec = tmp("round.jsonl");
    let mut writer = CaptureWriter::create(&rec, serde_json::json!({})).expect("create");
    let mut brick = FakeBrick::new();
    let mut m = Medium::new(true);
    m.host_bytes(
        &mut brick,
        &HostChunk {
            at: None,
            source: 0,
            baud: Some(2400),
            bytes: vec![1, 2, 3],
        },
    );
    brick.run_until(10 * 73_216);
    m.host_bytes(
        &mut brick,
        &HostChunk {
            at: None,
            source: 0,
            baud: None,
            bytes: vec![4],
        },
    );
    let line = SciLine::FAST;
    let gap = 1000;
    let f1 = line.frame(0xaa, 20 * 73_216);
    let f2 = line.frame(0xbb, f1.end());
    let f3 = line.frame(0xcc, f2.end() + gap);
    m.brick_frames(&[f1, f2, f3], None);
    let events = m.take_events();
    for e in &events {
        writer.record(e).expect("record");
    }
    writer.flush().expect("flush");
    drop(writer);
    let cap = read_capture(&rec).expect("read");
    assert_eq!(
        cap.header
            .as_ref()
            .and_then(|h| h.get("format"))
            .and_then(|f| f.as_str()),
        Some(rcx_link::capture::FORMAT)
    );
    // Every frame comes back with its byte, start state and line.
    let mut back: Vec<(CaptureDir, bool, u8, u64, u32, bool)> = cap
        .events
        .iter()
        .flat_map(|e| {
            e.frames()
                .expect("frames")
                .into_iter()
                .map(move |f| (e.dir, e.echo, f.data, f.start, f.bit_states, f.garbled))
        })
        .collect();
    let mut orig: Vec<(CaptureDir, bool, u8, u64, u32, bool)> = events
        .iter()
        .map(|e| {
            (
                e.dir.into(),
                e.echo,
                e.frame.data,
                e.frame.start,
                e.frame.bit_states,
                e.frame.garbled,
            )
        })
        .collect();
    back.sort_by_key(|x| (x.3, x.0 == CaptureDir::Host, x.1));
    orig.sort_by_key(|x| (x.3, x.0 == CaptureDir::Host, x.1));
    assert_eq!(back, orig);
    // Contiguous frames share a line; the gap splits the brick's run.
    let brick_lines: Vec<&Vec<u8>> = cap
        .events
        .iter()
        .filter(|e| e.dir == CaptureDir::Brick && !e.echo)
        .map(|e| &e.bytes)
        .collect();
    assert_eq!(brick_lines, vec![&vec![0xaa, 0xbb], &vec![0xcc]]);
    let lenient = cap
        .events
        .iter()
        .find(|e| e.dir == CaptureDir::Host && e.bytes == vec![4])
        .expect("lenient host line");
    assert!(lenient.lenient);
    std::fs::remove_file(&rec).ok();
}

#[test]
fn replay_shared_captures_against_a_scripted_brick() {
    let cap = read_capture(&common::capture("nqc-ping.jsonl")).expect("read");
    assert!(!cap.has_states());
    let mut brick = FakeBrick::new();
    let r = replay(&mut brick, &cap).expect("the fake answers alive like the capture's fake");
    assert_eq!((r.host_bytes, r.brick_bytes), (14, 14));
    let mut brick = FakeBrick::new();
    assert_eq!(
        rcx_link::replay_file(&mut brick, &common::capture("nqc-ping.jsonl")).ok(),
        Some(r)
    );
    let missing = rcx_link::replay_file(
        &mut FakeBrick::new(),
        std::path::Path::new("/nonexistent.jsonl"),
    );
    assert!(matches!(missing, Err(ReplayError::Capture(_))));

    let cap = read_capture(&common::capture("nqc-battery-fw.jsonl")).expect("read");
    let mut brick = FakeBrick::new();
    replay(&mut brick, &cap).expect("9000 mV as captured");
    let mut brick = FakeBrick::new();
    brick.battery_mv = 8000;
    match replay(&mut brick, &cap) {
        // 7 bytes of alive reply, then 55 ff 00 cf 30 and the millivolts (0x1f40 LE → 40).
        Err(ReplayError::Mismatch {
            index: 12,
            expected: Some(0x28),
            got: Some(0x40),
            state,
        }) => assert!(state > 0),
        other => panic!("{other:?}"),
    }

    // Echo but no brick: a brick that stays silent passes, one that answers fails.
    let cap = read_capture(&common::capture("nqc-ping-echo-only.jsonl")).expect("read");
    let mut mute = FakeBrick::new();
    mute.answer = false;
    replay(&mut mute, &cap).expect("silence as captured");
    let mut chatty = FakeBrick::new();
    match replay(&mut chatty, &cap) {
        Err(ReplayError::Mismatch {
            index: 0,
            expected: None,
            got: Some(0x55),
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn replay_is_deterministic() {
    let cap = read_capture(&common::capture("nqc-ping-paced.jsonl")).expect("read");
    let run_once = || {
        let mut b = FakeBrick::new();
        let r = replay(&mut b, &cap).expect("replay");
        (
            r,
            b.injected
                .iter()
                .map(|f| (f.start, f.data))
                .collect::<Vec<_>>(),
        )
    };
    assert_eq!(run_once(), run_once());
}

#[test]
fn replay_rejects_a_capture_that_starts_in_the_past() {
    let rec = tmp("late.jsonl");
    let mut writer = CaptureWriter::create(&rec, serde_json::json!({})).expect("create");
    let mut brick = FakeBrick::new();
    let mut m = Medium::new(false);
    m.host_bytes(
        &mut brick,
        &HostChunk {
            at: None,
            source: 0,
            baud: None,
            bytes: vec![0x10],
        },
    );
    for e in m.take_events() {
        writer.record(&e).expect("record");
    }
    drop(writer);
    let cap = read_capture(&rec).expect("read");
    let mut late = FakeBrick::new();
    late.run_until(1_000_000);
    assert!(matches!(
        replay(&mut late, &cap),
        Err(ReplayError::TooLate {
            first: 0,
            now: 1_000_000
        })
    ));
    std::fs::remove_file(&rec).ok();
}

#[test]
fn transports_describe_themselves() {
    let pty = PtyTransport::open(None).expect("pty");
    assert!(pty.describe().starts_with("/dev/pts/"));
    assert_eq!(NoTransport.describe(), "none");
}
