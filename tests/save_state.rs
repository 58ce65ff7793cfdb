//! Save states: saving at a random cut point, loading into a fresh machine
//! and running on gives exactly what never stopping gives (registers, the
//! prefetch, all memory, the state count, events, IR bytes, the medium);
//! damaged state files give a clean error, never a panic.
//!
//! Machines: the open ROM answering a committed capture's host bytes through
//! the IR medium (queued host bytes at the cut); the two bench ROMs written
//! for this project (1 ms FRT interrupt, A/D scans, SCI traffic, motor PWM;
//! one sleeps, one never does); Debian's brickOS direct-loaded, with button
//! presses; a firmware stuck faulting (the fault summaries); and brickOS
//! taking a `dll` download replayed from a committed
//! capture through the medium. The brickOS ones skip visibly without the
//! Debian package (a failure under CI=true).
//!
//! Cut points: `RCX_STATE_CASES` (default 32 so the local `cargo test`
//! stays lean; 1000 when `CI` is `true` or `1`).

use std::path::Path;
use std::sync::OnceLock;

use proptest::prelude::*;
use rcx::{Button, Rcx, SensorSpec, TimedEvent};
use rcx_link::medium::{Delivery, HostChunk};
use rcx_link::{Brick, Medium, SaveState, StateError};

const MS: u64 = 16_000;

/// Number of random cut points per property.
fn cases() -> u32 {
    if let Some(n) = std::env::var("RCX_STATE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        return n;
    }
    if rcx_suite::in_ci() {
        1000
    } else {
        32
    }
}

/// A brick, its IR medium and the host bytes still to come: everything a
/// run depends on, so two rigs in the same state run the same way.
#[derive(Clone)]
struct Rig {
    rcx: Rcx,
    medium: Medium,
    /// Host chunks (state, bytes) in state order, from a capture.
    feed: Vec<(u64, HostChunk)>,
    next: usize,
    /// What came out since the cut: the brick's events and the host side's bytes.
    events: Vec<TimedEvent>,
    to_host: Vec<Delivery>,
}

impl Rig {
    fn new(rcx: Rcx, feed: Vec<(u64, HostChunk)>) -> Rig {
        Rig {
            rcx,
            medium: Medium::new(true),
            feed,
            next: 0,
            events: Vec::new(),
            to_host: Vec::new(),
        }
    }

    /// One slice of at most 1 ms, ending at `limit` or at the next host
    /// chunk: the same loop as `Runner::step_by`, without wall time.
    fn step(&mut self, limit: u64) {
        let now = self.rcx.now();
        while self.next < self.feed.len() && self.feed[self.next].0 <= now {
            self.medium.queue_host(&self.feed[self.next].1);
            self.next += 1;
        }
        let mut target = (now + MS).min(limit);
        if let Some((at, _)) = self.feed.get(self.next) {
            target = target.min((*at).max(now + 1));
        }
        self.medium.pump(&mut self.rcx, target);
        Brick::run_until(&mut self.rcx, target);
        let frames = self.rcx.take_ir_tx();
        self.medium.brick_frames(&frames, Some(2400));
        self.events.extend(self.rcx.drain_events());
        self.to_host.extend(self.medium.due(self.rcx.now()));
        self.medium.take_events();
    }

    fn run_to(&mut self, limit: u64) {
        while self.rcx.now() < limit {
            self.step(limit);
        }
    }

    /// Save to bytes and load into a fresh rig (what `--save-state` and
    /// `--load-state` do through a file).
    fn reload(&self) -> Rig {
        let bytes = SaveState::capture(&self.rcx, &self.medium, Vec::new(), None).to_bytes();
        let s = SaveState::from_bytes(Path::new("cut.state"), &bytes).expect("a fresh state loads");
        Rig {
            rcx: s.body.rcx,
            medium: s.body.medium,
            feed: self.feed.clone(),
            next: self.next,
            events: Vec::new(),
            to_host: Vec::new(),
        }
    }
}

/// The whole machine as bytes with the scheduler's cache forgotten on both
/// sides (it is rebuilt on load): equal bytes = equal machines.
fn machine_bytes(rig: &Rig) -> Vec<u8> {
    let mut rcx = rig.rcx.clone();
    rcx.after_restore();
    let mut s = SaveState::capture(&rcx, &rig.medium, Vec::new(), None);
    s.body.rcx = rcx;
    s.to_bytes()
}

fn assert_same(a: &Rig, b: &Rig, what: &str) {
    let (ca, cb) = (a.rcx.mcu().cpu(), b.rcx.mcu().cpu());
    assert_eq!(a.rcx.now(), b.rcx.now(), "{what}: state count");
    assert_eq!(
        (ca.r, ca.pc, ca.ccr, ca.prefetch_raw(), ca.run_state()),
        (cb.r, cb.pc, cb.ccr, cb.prefetch_raw(), cb.run_state()),
        "{what}: CPU registers and prefetch"
    );
    assert_eq!(ca.last_outcome(), cb.last_outcome(), "{what}: CPU outcome");
    for addr in 0..=0xFFFFu16 {
        let (x, y) = (a.rcx.mcu().peek(addr), b.rcx.mcu().peek(addr));
        assert_eq!(x, y, "{what}: memory at 0x{addr:04x}");
    }
    assert_eq!(a.events, b.events, "{what}: events");
    assert_eq!(a.to_host, b.to_host, "{what}: bytes to the host side");
    assert_eq!(a.next, b.next, "{what}: host feed");
    assert!(
        machine_bytes(a) == machine_bytes(b),
        "{what}: the machines differ in some field"
    );
}

/// Host chunks of a committed capture, by recorded state.
fn feed_of(file: &str) -> Vec<(u64, HostChunk)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/captures")
        .join(file);
    let cap = rcx_link::read_capture(&path).expect("committed capture reads");
    let mut feed: Vec<(u64, HostChunk)> = cap
        .events
        .iter()
        .filter(|e| e.dir == rcx_link::capture::CaptureDir::Host)
        .map(|e| {
            (
                e.state.expect("our captures carry states"),
                HostChunk {
                    source: 0,
                    baud: e.baud,
                    at: None,
                    bytes: e.bytes.clone(),
                },
            )
        })
        .collect();
    feed.sort_by_key(|f| f.0);
    assert!(!feed.is_empty(), "{file} has host bytes");
    feed
}

fn with_inputs(mut rcx: Rcx) -> Rcx {
    rcx.set_sensor(1, SensorSpec::Touch(true));
    rcx.set_sensor(2, SensorSpec::Light(40.0));
    rcx.set_sensor(3, SensorSpec::Rotation(25.0));
    rcx
}

/// The open ROM answering `nqc` and the junk-then-alive session.
fn open_rom_rig() -> &'static Rig {
    static R: OnceLock<Rig> = OnceLock::new();
    R.get_or_init(|| {
        let mut feed = feed_of("nqc-versions.jsonl");
        feed.extend(feed_of("junk-then-nqc-alive.jsonl"));
        feed.sort_by_key(|f| f.0);
        Rig::new(with_inputs(Rcx::new(None).unwrap()), feed)
    })
}

fn bench_rig(rom: &'static [u8]) -> Rig {
    let mut rcx = Rcx::new(Some(rom)).unwrap();
    rcx.set_sensor(2, SensorSpec::Raw(512));
    Rig::new(rcx, Vec::new())
}

/// The open ROM running a firmware stuck on an undefined word (0x5700; bra
/// back to it): a fault every pass, summarised by the board's repeat limiter.
fn fault_loop_rig() -> &'static Rig {
    static R: OnceLock<Rig> = OnceLock::new();
    R.get_or_init(|| {
        let image =
            rcx::image::raw_image("fault loop", &[0x57, 0x00, 0x40, 0xFC], 0x8000).expect("fits");
        let mut rcx = Rcx::new(None).unwrap();
        rcx.load_firmware(&image).unwrap();
        Rig::new(rcx, Vec::new())
    })
}

fn brickos() -> Option<rcx::image::Image> {
    let path = rcx_suite::brickos_srec()?;
    Some(rcx::image::load_firmware(path, None).expect("brickOS loads"))
}

/// brickOS direct-loaded, with presses of Prgm, Run and View on the way.
fn brickos_rig() -> Option<&'static Rig> {
    static R: OnceLock<Option<Rig>> = OnceLock::new();
    R.get_or_init(|| {
        let image = brickos()?;
        let mut rcx = with_inputs(Rcx::new(None).unwrap());
        rcx.load_firmware(&image).unwrap();
        let t = rcx.now();
        rcx.press(Button::Prgm, t + 800 * MS, 100 * MS);
        rcx.press(Button::Run, t + 1500 * MS, 100 * MS);
        rcx.press(Button::View, t + 2200 * MS, 150 * MS);
        Some(Rig::new(rcx, Vec::new()))
    })
    .as_ref()
}

/// brickOS as `rcx-emu --firmware` starts it, taking the `dll` download of
/// the committed capture (the program's blocks go through the medium).
fn dll_rig() -> Option<&'static Rig> {
    static R: OnceLock<Option<Rig>> = OnceLock::new();
    R.get_or_init(|| {
        let image = brickos()?;
        let mut rcx = Rcx::new(None).unwrap();
        rcx.load_firmware(&image).unwrap();
        Some(Rig::new(rcx, feed_of("dll-spin-on-brickos.jsonl")))
    })
    .as_ref()
}

/// Run `base` to `cut`, then on for `window` twice: straight on, and from
/// a save state of it; both must agree in everything.
fn check_cut(base: &Rig, cut: u64, window: u64, what: &str) {
    let mut a = base.clone();
    a.run_to(cut);
    a.events.clear();
    a.to_host.clear();
    let mut b = a.reload();
    let end = a.rcx.now() + window;
    a.run_to(end);
    b.run_to(end);
    assert_same(&a, &b, &format!("{what}, cut at state {cut}"));
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// Open ROM and the self-made bench ROMs: always, also without Debian tools.
    #[test]
    fn restore_equals_never_stopping_open_rom_and_bench(
        which in 0..4u8,
        cut_us in 0..2_500_000u64,
        window_us in 1..60_000u64,
    ) {
        let (rig, what) = match which {
            0 => {
                let r = open_rom_rig();
                // Cuts around the capture's host traffic (queued bytes in the medium).
                let first = r.feed[0].0;
                let mut r = r.clone();
                let cut = first.saturating_sub(200 * MS) + cut_us * 16 / 5;
                r.run_to(0);
                check_cut(&r, cut, window_us * 16, "open ROM with IR traffic");
                return Ok(());
            }
            1 => (bench_rig(rcx::bench_roms::IDLE), "bench ROM (sleeps)"),
            3 => (fault_loop_rig().clone(), "a firmware stuck faulting (fault summaries)"),
            _ => (bench_rig(rcx::bench_roms::BUSY), "bench ROM (busy)"),
        };
        check_cut(&rig, cut_us * 16 / 10, window_us * 16, what);
    }

    /// brickOS direct-loaded (presses, sensors) and a `dll` download replayed
    /// through the medium.
    #[test]
    fn restore_equals_never_stopping_brickos(
        dll in any::<bool>(),
        cut_us in 0..3_000_000u64,
        window_us in 1..60_000u64,
    ) {
        let rig = if dll { dll_rig() } else { brickos_rig() };
        let Some(rig) = rig else { return Ok(()) };
        let start = rig.rcx.now();
        if dll {
            // Cuts spread over the download (its host bytes start near the
            // first chunk and take about 1.5 s of emulated time).
            let first = rig.feed[0].0;
            let last = rig.feed[rig.feed.len() - 1].0;
            let cut = first.saturating_sub(100 * MS) + (last - first + 300 * MS) * cut_us / 3_000_000;
            check_cut(rig, cut.max(start), window_us * 16, "brickOS taking a dll download");
        } else {
            check_cut(rig, start + cut_us * 16, window_us * 16, "brickOS");
        }
    }

    /// Valid state files with bytes flipped, cut short or extended, and
    /// random bytes: loading never panics, and a file that loads runs.
    #[test]
    fn damaged_state_files_never_panic(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
        fix_checksum in any::<bool>(),
        noise in prop::collection::vec(any::<u8>(), 0..64),
    ) {
        let mut bytes = small_state().to_vec();
        for (i, x) in &flips {
            let i = i.index(bytes.len());
            bytes[i] ^= x | 1;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        if fix_checksum {
            refresh_checksum(&mut bytes);
        }
        let p = Path::new("fuzzed.state");
        if let Ok(mut s) = SaveState::from_bytes(p, &bytes) {
            // A file that passed every check must be a machine that runs.
            let t = s.body.rcx.now();
            s.body.rcx.run_to(t.saturating_add(2 * MS));
        }
        let _ = SaveState::from_bytes(p, &noise);
        let mut with_magic = b"RCXSTATE".to_vec();
        with_magic.extend_from_slice(&noise);
        let _ = SaveState::from_bytes(p, &with_magic);
    }
}

/// A small valid state: the open ROM 50 ms after power-on.
fn small_state() -> &'static [u8] {
    static S: OnceLock<Vec<u8>> = OnceLock::new();
    S.get_or_init(|| {
        let mut rcx = Rcx::new(None).unwrap();
        rcx.run_for(50 * MS);
        SaveState::capture(&rcx, &Medium::new(true), Vec::new(), None).to_bytes()
    })
}

/// Recompute the body's CRC of a (possibly damaged) file, so the fuzzer
/// reaches the decoder and the machine behind it.
fn refresh_checksum(bytes: &mut [u8]) {
    let Some(&n) = bytes.get(12) else { return };
    let body_at = 13 + n as usize + 8;
    if bytes.len() < body_at {
        return;
    }
    let crc = crc32(&bytes[body_at..]);
    bytes[body_at - 4..body_at].copy_from_slice(&crc.to_le_bytes());
}

/// CRC-32 (IEEE), bitwise: the test's own, to keep crc32fast out of the suite.
fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn crc_matches_the_format() {
    let bytes = small_state();
    let mut copy = bytes.to_vec();
    refresh_checksum(&mut copy);
    assert_eq!(copy, bytes, "the test's CRC is the file's CRC-32");
}

/// Each way a file can be wrong gives its own one-sentence error naming the file.
#[test]
fn errors_name_the_file_and_the_problem() {
    let dir = std::env::temp_dir().join(format!("rcx-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.state");
    std::fs::write(&good, small_state()).unwrap();
    let s = SaveState::load(&good).unwrap();
    assert!((50 * MS..50 * MS + 100).contains(&s.body.rcx.now()));
    let missing = dir.join("missing.state");
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (
            b"not a state at all".to_vec(),
            "is not an rcx-emu state file",
        ),
        (
            small_state()[..small_state().len() / 2].to_vec(),
            "is truncated",
        ),
        (
            {
                let mut v = small_state().to_vec();
                v[8] = 7;
                v
            },
            "has format version 7",
        ),
        (
            {
                let mut v = small_state().to_vec();
                let n = v.len();
                v[n - 1] ^= 0x40;
                v
            },
            "is corrupted",
        ),
    ];
    for (bytes, want) in cases {
        let f = dir.join("bad.state");
        std::fs::write(&f, &bytes).unwrap();
        let e = SaveState::load(&f).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains("bad.state"), "{e}");
        assert!(!e.contains('\n'), "one sentence: {e}");
    }
    let e = SaveState::load(&missing).unwrap_err();
    assert!(matches!(e, StateError::Io { .. }), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
