//! The link half of a session: one [`Speed`] with its parser, the one
//! pacing implementation ([`Pacer`]), the [`Link`] that puts host bytes on
//! the medium and hands the brick's frames to the host, and the [`Runner`]
//! that steps a brick against a transport one slice at a time.
//!
//! A front end (rcx-emu's `Session`) calls [`Runner::step`] in its own loop,
//! between commands and event output; [`run`] is that loop for a bare
//! [`Brick`] (tests, tools). Each step either runs one slice or waits at most
//! [`MAX_SLEEP`] of wall time ([`LINE_SLEEP`] on a transport that wakes on
//! input; [`QUIET_SLEEP`], [`QUIET_SLEEP_WAKING`] or [`QUIET_SLEEP_UNWATCHED`]
//! while no host byte and no brick frame came for [`QUIET_STATES`]), so a
//! caller polls its stop flag at least that often at any speed. Waits go through
//! [`Transport::wait_input`], which a pty ends as soon as a tool writes.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::capture::CaptureWriter;
use crate::decode::describe;
use crate::error::LinkError;
use crate::medium::{Brick, HostChunk, HostLine, Medium, MediumEvent, SciLine, STATES_PER_SECOND};
use crate::packet::{parse, Dir, Framing};
use crate::progress::DownloadProgress;
use crate::transport::Transport;

/// Default slice: 1 ms of emulated time.
pub const DEFAULT_SLICE_STATES: u64 = STATES_PER_SECOND / 1000;
/// If emulation falls this far behind wall time × speed (the host was busy),
/// it catches up unpaced; beyond this it gives up the lost time instead of
/// sprinting. Kept long: a lag left in place delays every echo and reply the
/// waiting tool sees (firmdl3 wants its first echo byte within 100 ms).
const MAX_LAG_STATES: u64 = STATES_PER_SECOND;
/// Longest wait inside one [`Runner::step`] while the link is busy (quiet:
/// [`QUIET_SLEEP`]): callers poll signals and commands at least this often,
/// whatever the speed.
pub const MAX_SLEEP: Duration = Duration::from_millis(2);
/// Longest wait while the link is quiet (see [`QUIET_STATES`]): a paced
/// brick then sleeps until wall time is this far past it and catches up in
/// back-to-back slices, so an idle brick at `--speed 1` wakes its thread
/// about 100 times a second instead of once per slice. It never runs ahead
/// of wall time × speed; it falls behind by at most this (plus a slice).
pub const QUIET_SLEEP: Duration = Duration::from_millis(10);
/// [`QUIET_SLEEP`] for a transport whose waits end when host bytes come
/// ([`Transport::wakes_on_input`]: a pty, or no host side): a host byte is
/// read at once however long the wait, so only a frame the brick sends on
/// its own after a quiet stretch (and a front end's view) can be this late.
/// Each wake-up costs far more than its syscalls (the emulator's tables
/// and the guest's memory are cold again), so fewer of them is most of
/// what an idle brick at `--speed 1` costs.
pub const QUIET_SLEEP_WAKING: Duration = Duration::from_millis(50);
/// [`QUIET_SLEEP_WAKING`] when nobody watches the brick (no terminal, no
/// web face: [`Runner::set_quiet_wait`]): what a longer wait delays is then
/// only a frame the brick sends on its own after a quiet stretch, and the
/// `--events` lines. An idle brickOS at `--speed 1` wakes 4 times a second
/// instead of 20; each wake-up runs the brick at well under its warm speed
/// (docs/performance.md, "Issue 9, fifth pass").
pub const QUIET_SLEEP_UNWATCHED: Duration = Duration::from_millis(250);
/// The longest quiet wait [`Runner::set_quiet_wait`] takes: half the lag
/// limit. A longer one left the brick a whole catch-up slice behind wall
/// time at its end, past the limit, so the pacer gave the time up: at 1 s
/// the brick ran at half speed, at 2 s one 1 ms slice per wait.
pub const MAX_QUIET_WAIT: Duration = Duration::from_millis(500);
/// The link is quiet when no host byte was read and the brick sent no
/// frame for this many states (250 ms): then waits may be [`QUIET_SLEEP`]
/// long. The first host byte after a quiet stretch is read at most that late
/// (at once from a transport that wakes on input, [`Transport::wait_input`]);
/// from then on every slice is paced again.
pub const QUIET_STATES: u64 = STATES_PER_SECOND / 4;
/// Longest slice while the link is quiet: 50 ms of emulated time (the
/// quiet wait's worth at real time when [`Runner::set_quiet_wait`] made it
/// longer). The
/// catch-up after a quiet wait is one slice of up to this instead of one
/// 1 ms slice per millisecond (the brick runs the same states either way:
/// nothing is queued for it, and whatever it sends is due to the host in
/// the same wall-clock instant).
pub const QUIET_SLICE_STATES: u64 = STATES_PER_SECOND / 20;
/// Longest slice while a link with traffic is paced on a transport that
/// wakes on input: one frame of the brick's line (4.58 ms at 2400 8O1), at
/// most 5 ms. A frame the brick starts within a slice ends no earlier than
/// the slice, so it is known before it is due, and the slice after ends
/// where it is due (docs/ir-link.md §4).
pub const LINE_SLICE_MAX_STATES: u64 = 5 * STATES_PER_SECOND / 1000;
/// Longest wait inside one step on such a link: [`LINE_SLICE_MAX_STATES`]
/// of wall time (a host byte ends it at once).
pub const LINE_SLEEP: Duration = Duration::from_millis(5);
/// At `--speed max`, poll the transport at most this often (wall time).
const MAX_SPEED_POLL: Duration = Duration::from_micros(500);
/// How far a brick may run past the state it was asked to run to (the
/// last instruction ends beyond it; EEPMOV of 255 bytes takes 1028 states).
/// In a timed room the brick runs to this much before the horizon and the
/// medium puts on the air what starts before the horizon, so a byte is
/// never passed before it is injected, wherever the slices end.
pub const OVERSHOOT_STATES: u64 = 2048;
/// A brick burst ends when no frame follows within this many frame times (for logs).
const BURST_GAP_FRAMES: u64 = 3;
/// Decoded packets kept for [`Link::take_packets`] before the oldest are dropped.
pub const MAX_PACKETS: usize = 256;

/// How fast emulated time runs against wall time: the one type for every
/// front end and the link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// Unpaced: as fast as the host CPU allows.
    Max,
    /// Emulated time = factor × wall time (`1.0` = real time).
    Times(f64),
}

impl std::str::FromStr for Speed {
    type Err = String;

    /// `max`, or a positive finite number (`1`, `0.5`, `10`).
    fn from_str(s: &str) -> Result<Speed, String> {
        if s == "max" {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 => Ok(Speed::Times(f)),
            _ => Err(format!(
                "`{s}` is not a speed (use a positive number or `max`)"
            )),
        }
    }
}

impl std::fmt::Display for Speed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Speed::Max => write!(f, "max"),
            Speed::Times(x) => write!(f, "{x}"),
        }
    }
}

/// Emulated time locked to wall time × speed: the one pacing implementation.
///
/// Pure arithmetic on a base (wall instant, state): any positive speed,
/// however small or large, gives a finite wait no longer than [`MAX_SLEEP`].
#[derive(Clone, Debug)]
pub struct Pacer {
    speed: Speed,
    base_wall: Instant,
    base_state: u64,
}

impl Pacer {
    /// Pacing from `state` now.
    pub fn new(speed: Speed, state: u64) -> Pacer {
        Pacer {
            speed,
            base_wall: Instant::now(),
            base_state: state,
        }
    }

    /// The speed in force.
    pub fn speed(&self) -> Speed {
        self.speed
    }

    /// Change speed from `state` on (the past is not re-paced).
    pub fn set_speed(&mut self, speed: Speed, state: u64) {
        self.speed = speed;
        self.rebase(state);
    }

    /// Start pacing afresh from `state` now (after a pause or a reset).
    pub fn rebase(&mut self, state: u64) {
        self.base_wall = Instant::now();
        self.base_state = state;
    }

    /// States per wall second, `None` at `max` or when too small to matter.
    fn rate(&self) -> Option<f64> {
        match self.speed {
            Speed::Max => None,
            Speed::Times(f) => Some((f * STATES_PER_SECOND as f64).max(f64::MIN_POSITIVE)),
        }
    }

    /// The state wall time × speed allows now (`None` at `max`).
    fn allowed(&self) -> Option<u64> {
        let rate = self.rate()?;
        // `as u64` saturates: no overflow however long the run or fast the speed.
        Some(
            self.base_state
                .saturating_add((self.base_wall.elapsed().as_secs_f64() * rate) as u64),
        )
    }

    /// How long to wait before the brick, now at `now`, may run to `target`:
    /// `None` when it may run now; otherwise a wait of at most [`MAX_SLEEP`].
    pub fn wait_before(&mut self, now: u64, target: u64) -> Option<Duration> {
        self.wait_capped(now, target, MAX_SLEEP)
    }

    /// [`Pacer::wait_before`] with a longest wait of `cap`.
    fn wait_capped(&mut self, now: u64, target: u64, cap: Duration) -> Option<Duration> {
        let rate = self.rate()?;
        let allowed = self.allowed()?;
        if allowed >= target {
            if allowed - target > MAX_LAG_STATES {
                // Too slow to keep up: rebase instead of sprinting forever.
                self.rebase(now);
            }
            return None;
        }
        let seconds = (target - allowed) as f64 / rate;
        Some(Duration::try_from_secs_f64(seconds).unwrap_or(cap).min(cap))
    }

    /// While the brick, now at `now`, may not run to `target`: how long to
    /// wait so that it may then run `batch` of wall time × speed past `now`
    /// (in one catch-up slice of at most the quiet slice), but not past
    /// `last` (the run's end, a save point, one catch-up slice); at most
    /// `batch`; `None` when it may run now.
    fn wait_batched(
        &mut self,
        now: u64,
        target: u64,
        last: u64,
        batch: Duration,
    ) -> Option<Duration> {
        self.wait_before(now, target)?;
        let ahead = self.rate().map_or(0, |r| (batch.as_secs_f64() * r) as u64);
        let end = now.saturating_add(ahead).min(last).max(target);
        Some(self.wait_capped(now, end, batch).unwrap_or(Duration::ZERO))
    }
}

/// Callback for download progress updates.
pub type ProgressFn = Box<dyn FnMut(&DownloadProgress) + Send>;

/// Options of [`Runner`] and [`run`].
pub struct RunOptions {
    /// Pacing against wall time.
    pub speed: Speed,
    /// Echo host bytes back to their sender (serial-tower behaviour); `--no-echo` clears it.
    pub echo: bool,
    /// Length of one emulation slice in states.
    pub slice_states: u64,
    /// Stop when the brick reaches this state (`--for`).
    pub until: Option<u64>,
    /// [`run`] stops when this flag becomes true (a front end polls its own).
    pub stop: Option<Arc<AtomicBool>>,
    /// Write every byte on the medium here (`--record`).
    pub record: Option<CaptureWriter>,
    /// Called whenever the download progress changes.
    pub on_progress: Option<ProgressFn>,
}

impl Default for RunOptions {
    fn default() -> RunOptions {
        RunOptions {
            speed: Speed::Times(1.0),
            echo: true,
            slice_states: DEFAULT_SLICE_STATES,
            until: None,
            stop: None,
            record: None,
            on_progress: None,
        }
    }
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("speed", &self.speed)
            .field("echo", &self.echo)
            .field("slice_states", &self.slice_states)
            .field("until", &self.until)
            .finish_non_exhaustive()
    }
}

/// What one [`Runner::step`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// The brick ran one slice.
    Ran,
    /// Emulated time is ahead of wall time × speed, or the brick reached
    /// what its room's peers allow ([`Transport::horizon`]): it waited
    /// (≤ [`MAX_SLEEP`] or [`LINE_SLEEP`]; while the link is quiet ≤
    /// [`QUIET_SLEEP`] or the quiet wait, [`Runner::set_quiet_wait`]).
    Waited,
    /// The brick reached `until`; nothing ran.
    Done,
}

/// Steps a brick against a transport: pacing, polling, the medium, recording.
pub struct Runner {
    link: Link,
    pacer: Pacer,
    slice: u64,
    until: Option<u64>,
    record: Option<CaptureWriter>,
    on_progress: Option<ProgressFn>,
    last_poll: Option<Instant>,
    first_state: u64,
    wall_start: Instant,
    /// State of the last link activity (a host byte read, a brick frame sent).
    last_active: u64,
    /// The quiet wait on a transport that wakes on input
    /// ([`QUIET_SLEEP_WAKING`] unless [`Runner::set_quiet_wait`] changed it).
    quiet_wait: Duration,
    /// The longest catch-up slice after a quiet wait: the wait's worth of
    /// states at real time, at least [`QUIET_SLICE_STATES`].
    quiet_slice: u64,
    /// The last wait ended before its timeout (a host byte, an open, a signal).
    woken: bool,
}

impl Runner {
    /// A runner for a brick now at `first_state` on `transport`.
    pub fn new(opts: RunOptions, first_state: u64, transport: &dyn Transport) -> Runner {
        let wall_start = Instant::now();
        let mut record = opts.record;
        if let Some(rec) = record.as_mut() {
            rec.set_start(wall_start);
        }
        Runner {
            link: Link::new(opts.echo && transport.wants_echo()),
            pacer: Pacer::new(opts.speed, first_state),
            slice: opts.slice_states.max(1),
            until: opts.until,
            record,
            on_progress: opts.on_progress,
            last_poll: None,
            first_state,
            wall_start,
            last_active: first_state,
            quiet_wait: QUIET_SLEEP_WAKING,
            quiet_slice: QUIET_SLICE_STATES,
            woken: false,
        }
    }

    /// Wait this long while the link is quiet on a transport that wakes on
    /// input ([`QUIET_SLEEP_WAKING`] by default, [`QUIET_SLEEP_UNWATCHED`]
    /// when no front end shows the brick), catching up in slices of up to
    /// that much emulated time at real time. Taken between 1 ms and
    /// [`MAX_QUIET_WAIT`].
    pub fn set_quiet_wait(&mut self, wait: Duration) {
        self.quiet_wait = wait.clamp(Duration::from_millis(1), MAX_QUIET_WAIT);
        let states = (self.quiet_wait.as_secs_f64() * STATES_PER_SECOND as f64) as u64;
        self.quiet_slice = states.max(QUIET_SLICE_STATES);
    }

    /// The link (medium, progress, decoded packets).
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// The link, mutably (to take its decoded packets).
    pub fn link_mut(&mut self) -> &mut Link {
        &mut self.link
    }

    /// The pacing.
    pub fn pacer(&self) -> &Pacer {
        &self.pacer
    }

    /// The pacing, mutably (speed changes, rebase after a pause).
    pub fn pacer_mut(&mut self) -> &mut Pacer {
        &mut self.pacer
    }

    /// The `until` limit.
    pub fn until(&self) -> Option<u64> {
        self.until
    }

    /// Start over with a fresh brick at `state` (a reset): a quiet medium,
    /// pacing from now. Progress and counters are kept.
    pub fn restart(&mut self, state: u64) {
        let echo = self.link.medium.echo();
        let progress = self.link.progress.clone();
        let summary = self.link.summary.clone();
        self.link = Link::new(echo);
        self.link.progress = progress;
        self.link.summary = summary;
        self.pacer.rebase(state);
        self.first_state = state;
        self.last_active = state;
    }

    /// No host byte read and no brick frame sent for [`QUIET_STATES`], and
    /// none waiting on the medium.
    fn quiet(&self, now: u64) -> bool {
        now.saturating_sub(self.last_active) >= QUIET_STATES && self.link.medium.queued_host() == 0
    }

    /// One slice, or one bounded wait: never blocks longer than [`MAX_SLEEP`]
    /// ([`LINE_SLEEP`] on a transport that wakes on input; [`QUIET_SLEEP`]
    /// or the quiet wait, [`Runner::set_quiet_wait`], while the link is quiet).
    pub fn step(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
    ) -> Result<Step, LinkError> {
        self.step_within(brick, transport, u64::MAX)
    }

    /// [`Runner::step`], running at most `limit` states (a save point ahead):
    /// one slice, or while the link is quiet one catch-up slice of up to
    /// [`QUIET_SLICE_STATES`] (longer with a longer quiet wait).
    pub fn step_within(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
        limit: u64,
    ) -> Result<Step, LinkError> {
        self.step_inner(brick, transport, self.slice.min(limit), true, limit)
    }

    /// One slice of at most `slice` states; `paced` = false runs it now
    /// whatever the speed (a single step while paused).
    pub fn step_by(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
        slice: u64,
        paced: bool,
    ) -> Result<Step, LinkError> {
        self.step_inner(brick, transport, slice, paced, slice)
    }

    /// One slice of `slice` states, which while the link is quiet may grow
    /// to what wall time allows, up to the quiet slice and `limit`; with
    /// traffic on a transport that wakes on input, one frame of the line
    /// ([`LINE_SLICE_MAX_STATES`]), ending where the next byte is due.
    fn step_inner(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
        slice: u64,
        paced: bool,
        limit: u64,
    ) -> Result<Step, LinkError> {
        let now = brick.now();
        if self.until.is_some_and(|u| now >= u) {
            return Ok(Step::Done);
        }
        let mut target = now.saturating_add(slice.max(1));
        if let Some(u) = self.until {
            target = target.min(u);
        }
        // A timed room: run no further than the peers allow (docs/ir-link.md §3.2).
        let horizon = transport
            .horizon(now)
            .map(|h| h.saturating_sub(OVERSHOOT_STATES));
        if let Some(h) = horizon {
            if h <= now {
                self.poll(brick, transport)?;
                transport.wait_for_peers(MAX_SLEEP);
                return Ok(Step::Waited);
            }
            target = target.min(h);
        }
        // A timed room is never quiet: its peers wait on every slice.
        let quiet = paced && horizon.is_none() && self.quiet(now);
        let waking = transport.wakes_on_input();
        let woken = std::mem::take(&mut self.woken);
        // Traffic, paced, on a transport whose waits a host byte ends: one
        // frame of the brick's line per slice, ending where the next byte
        // is due to the host, instead of 1 ms slices. A frame the brick
        // starts in a slice ends at or after the slice's end, so it is handed
        // over at its end as before (or earlier: not up to a slice late).
        let framed = paced
            && !quiet
            && waking
            && horizon.is_none()
            && matches!(self.pacer.speed(), Speed::Times(_));
        let mut to_wall = false;
        if framed {
            let frame = brick.line().frame_states().clamp(1, LINE_SLICE_MAX_STATES);
            target = now.saturating_add(frame.max(slice).min(limit));
            if let Some(u) = self.until {
                target = target.min(u);
            }
            if let Some(due) = self.link.medium.next_due().filter(|&d| d > now) {
                target = target.min(due);
            }
            // A wait a host byte ended: run to wall time first, then read
            // it (next step), so it is stamped with the state it came at.
            if let Some(allowed) = self.pacer.allowed().filter(|&a| woken && a > now) {
                if allowed < target {
                    target = allowed;
                    to_wall = true;
                }
            }
        }
        let wait = if !paced || to_wall {
            if !paced {
                self.pacer.rebase(target);
            }
            None
        } else if framed {
            self.pacer.wait_capped(now, target, LINE_SLEEP)
        } else if quiet {
            let batch = if waking { self.quiet_wait } else { QUIET_SLEEP };
            // No further than one catch-up slice: a brick left further
            // behind would be more than the lag limit behind at high speeds
            // and rebased, one 1 ms slice per wait.
            let last = self
                .until
                .unwrap_or(u64::MAX)
                .min(now.saturating_add(limit.min(self.quiet_slice)));
            self.pacer.wait_batched(now, target, last, batch)
        } else {
            self.pacer.wait_before(now, target)
        };
        if let Some(mut wait) = wait {
            self.poll(brick, transport)?;
            if quiet && !self.quiet(now) {
                // Host bytes came: pace slice by slice again from here.
                wait = self
                    .pacer
                    .wait_before(now, target)
                    .unwrap_or(Duration::ZERO);
            }
            let asleep = Instant::now();
            transport.wait_input(wait);
            self.woken = asleep.elapsed() < wait;
            return Ok(Step::Waited);
        }
        // A quiet brick a little behind wall time (a wait that a host byte
        // ended early, or its catch-up) first runs to wall time, then reads:
        // the byte is stamped with the state of the moment it came, not with
        // a state up to a quiet wait old (which would answer the tool faster
        // than a real link). Bytes are read in the next step, before the
        // brick runs again; a brick further behind (it cannot keep up)
        // reads first, as every other step does.
        let catch_up = quiet
            && waking
            && self
                .pacer
                .allowed()
                .is_some_and(|a| a.saturating_sub(now) <= self.quiet_slice);
        let poll_due = match (self.pacer.speed(), self.last_poll) {
            _ if catch_up || to_wall => false,
            // Timed bytes must reach the medium before the brick runs past them.
            _ if horizon.is_some() => true,
            (Speed::Times(_), _) | (_, None) => true,
            (Speed::Max, Some(t)) => t.elapsed() >= MAX_SPEED_POLL,
        };
        if poll_due {
            self.poll(brick, transport)?;
            self.last_poll = Some(Instant::now());
        }
        if quiet && self.quiet(now) {
            // Still nothing from the host: catch up in one slice, as far as
            // wall time allows (never ahead of it).
            let mut end = now.saturating_add(slice.max(self.quiet_slice).min(limit));
            if let Some(u) = self.until {
                end = end.min(u);
            }
            if let Some(allowed) = self.pacer.allowed() {
                target = target.max(allowed.min(end));
            }
        }
        // In a timed room, bytes due before the brick can have overshot
        // the target are known (the peers allow `target + OVERSHOOT_STATES`):
        // put them on the air now, so where a slice ends changes nothing.
        let pump_to = match horizon {
            Some(_) => target.saturating_add(OVERSHOOT_STATES),
            None => target,
        };
        let frames = self.link.medium.pump(brick, pump_to);
        if framed {
            // The echo of a host byte just put on the air is due when it ends.
            if let Some(due) = self.link.medium.next_due().filter(|&d| d > now) {
                target = target.min(due);
            }
        }
        self.link.summary.host_bytes += frames.len() as u64;
        let brick_bytes = self.link.summary.brick_bytes;
        brick.run_until(target);
        self.link.after_slice(brick, transport)?;
        if !frames.is_empty() || self.link.summary.brick_bytes != brick_bytes {
            self.last_active = brick.now();
        }
        self.record_events()?;
        Ok(Step::Ran)
    }

    fn poll(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
    ) -> Result<(), LinkError> {
        // Bounded: at most the room left in the medium's host queue is read
        // (a full queue leaves the bytes in the writer: back-pressure); the
        // queued bytes go on the air from `step_by`, slice by slice.
        // Read at once when they came (a pty ends its waits on a byte), the
        // bytes go on the air at the state wall time allows now, not at
        // the brick's state if it is a little behind (up to a slice, a
        // quiet catch-up): a reply never beats the line.
        let now = brick.now();
        let not_before = self
            .pacer
            .allowed()
            .filter(|&a| transport.wakes_on_input() && a > now && a - now <= self.quiet_slice);
        let chunks =
            crate::transport::feed_host_from(&mut self.link.medium, transport, not_before)?;
        if chunks.is_empty() {
            return Ok(());
        }
        self.last_active = brick.now();
        if self.link.host_chunks(brick.now(), &chunks) {
            if let Some(cb) = self.on_progress.as_mut() {
                cb(&self.link.progress);
            }
        }
        self.record_events()
    }

    fn record_events(&mut self) -> Result<(), LinkError> {
        let events = self.link.take_events();
        if let Some(rec) = self.record.as_mut() {
            for e in &events {
                rec.record(e)?;
            }
        }
        Ok(())
    }

    /// Hand over what is due at the final state, flush the recording, and
    /// say what the run did.
    pub fn finish(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
    ) -> Result<RunSummary, LinkError> {
        self.link.after_slice(brick, transport)?;
        self.record_events()?;
        if let Some(rec) = self.record.as_mut() {
            rec.flush()?;
        }
        Ok(self.summary(brick.now()))
    }

    /// What the run did so far, the brick being at `now`.
    pub fn summary(&self, now: u64) -> RunSummary {
        let mut summary = self.link.summary.clone();
        summary.states = now.saturating_sub(self.first_state);
        summary.wall = self.wall_start.elapsed();
        summary.collisions = self.link.medium.collisions();
        summary.mismatches = self.link.medium.mismatches();
        summary.progress = self.link.progress.clone();
        summary
    }
}

/// Run `brick` against `transport` until `opts.until`, the stop flag, or an
/// error: [`Runner::step`] in a loop. Emulated time never runs ahead of wall
/// time × speed; `Speed::Max` never waits. Host bytes are stamped with the
/// brick's state when read.
pub fn run(
    brick: &mut dyn Brick,
    transport: &mut dyn Transport,
    mut opts: RunOptions,
) -> Result<RunSummary, LinkError> {
    let stop = opts.stop.take();
    let mut runner = Runner::new(opts, brick.now(), transport);
    while !stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
        if runner.step(brick, transport)? == Step::Done {
            break;
        }
    }
    runner.finish(brick, transport)
}

/// One decoded packet on the medium, for a front end's traffic list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PacketLine {
    /// State at which it went on the air (its first byte).
    pub state: u64,
    /// Host → brick or brick → host.
    pub dir: Dir,
    /// The packet as `describe` puts it (opcode name and arguments).
    pub text: String,
}

/// What a session did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Emulated states run.
    pub states: u64,
    /// Wall time taken.
    pub wall: Duration,
    /// Host bytes put on the medium.
    pub host_bytes: u64,
    /// Brick frames put on the medium.
    pub brick_bytes: u64,
    /// Bytes handed to the host side (echo, relays, brick bytes).
    pub delivered_bytes: u64,
    /// Collisions on the medium.
    pub collisions: u64,
    /// Host bytes the SCI saw as framing errors (baud mismatch).
    pub mismatches: u64,
    /// The last download seen.
    pub progress: DownloadProgress,
}

/// The link between one brick and one transport, stepped by [`run`] or by a front end.
pub struct Link {
    medium: Medium,
    line: Option<SciLine>,
    progress: DownloadProgress,
    brick_burst: Vec<u8>,
    brick_burst_end: u64,
    brick_burst_line: Option<SciLine>,
    brick_burst_start: u64,
    summary: RunSummary,
    packets: VecDeque<PacketLine>,
    packets_dropped: u64,
}

impl Link {
    /// A link; `echo` = serial-tower echo of host bytes.
    pub fn new(echo: bool) -> Link {
        Link {
            medium: Medium::new(echo),
            line: None,
            progress: DownloadProgress::new(),
            brick_burst: Vec::new(),
            brick_burst_end: 0,
            brick_burst_line: None,
            brick_burst_start: 0,
            summary: RunSummary::default(),
            packets: VecDeque::new(),
            packets_dropped: 0,
        }
    }

    /// The IR medium (what a save state keeps of the link).
    pub fn medium(&self) -> &Medium {
        &self.medium
    }

    /// Put a restored medium in place; it keeps this link's echo setting.
    pub fn set_medium(&mut self, mut medium: Medium) {
        medium.set_echo(self.medium.echo());
        self.medium = medium;
    }

    /// The download progress so far.
    pub fn progress(&self) -> &DownloadProgress {
        &self.progress
    }

    /// Decode host chunks just queued on the medium (at state `now`) for the
    /// packet list, the log and the download progress; true if the progress
    /// moved.
    pub fn host_chunks(&mut self, now: u64, chunks: &[HostChunk]) -> bool {
        let mut progressed = false;
        // A timed room hands one chunk per byte: decode runs of one sender together.
        let mut runs: Vec<(Option<u32>, Vec<u8>)> = Vec::new();
        let mut last: Option<(u32, Option<u32>)> = None;
        for chunk in chunks {
            match runs.last_mut() {
                Some((_, bytes)) if last == Some((chunk.source, chunk.baud)) => {
                    bytes.extend_from_slice(&chunk.bytes)
                }
                _ => runs.push((chunk.baud, chunk.bytes.clone())),
            }
            last = Some((chunk.source, chunk.baud));
        }
        for (baud, bytes) in &runs {
            for packet in parse(bytes, Dir::Host, Framing::for_baud(*baud)) {
                let text = describe(&packet);
                log::debug!("IR → {text}");
                self.keep_packet(now, Dir::Host, text);
                let before = self.progress.clone();
                self.progress.feed(&packet, Dir::Host, now);
                progressed |= before != self.progress;
            }
        }
        progressed
    }

    /// After the brick ran: take its frames, follow its line, deliver what is due.
    pub fn after_slice(
        &mut self,
        brick: &mut dyn Brick,
        transport: &mut dyn Transport,
    ) -> Result<(), LinkError> {
        let line = brick.line();
        if self.line != Some(line) {
            log::debug!("brick SCI now {:.1} Bd {}", line.baud(), line.format());
            transport.follow_line(line)?;
            self.line = Some(line);
        }
        let frames = brick.take_transmitted();
        if !frames.is_empty() {
            let host_baud = transport.host_baud();
            self.summary.brick_bytes += frames.len() as u64;
            self.medium.brick_frames(&frames, host_baud);
            for f in &frames {
                self.log_brick_frame(f);
            }
        }
        self.flush_brick_log(brick.now());
        let due = self.medium.due(brick.now());
        self.summary.delivered_bytes += due.len() as u64;
        transport.deliver(&due)
    }

    /// Decoded packets since the last call (at most [`MAX_PACKETS`]; older
    /// ones are counted in [`Link::packets_dropped`]).
    pub fn take_packets(&mut self) -> Vec<PacketLine> {
        self.packets.drain(..).collect()
    }

    /// Packets that were not taken in time and were dropped.
    pub fn packets_dropped(&self) -> u64 {
        self.packets_dropped
    }

    fn keep_packet(&mut self, state: u64, dir: Dir, text: String) {
        if self.packets.len() >= MAX_PACKETS {
            self.packets.pop_front();
            self.packets_dropped += 1;
        }
        self.packets.push_back(PacketLine { state, dir, text });
    }

    /// Frames that went over the medium since the last call (for the recorder).
    pub fn take_events(&mut self) -> Vec<MediumEvent> {
        self.medium.take_events()
    }

    fn log_brick_frame(&mut self, f: &h83292::SciFrame) {
        let line = SciLine::of_frame(f);
        if self.brick_burst_line != Some(line)
            || f.start > self.brick_burst_end + BURST_GAP_FRAMES * line.frame_states()
        {
            self.flush_brick_log(u64::MAX);
        }
        if self.brick_burst.is_empty() {
            self.brick_burst_start = f.start;
        }
        self.brick_burst.push(f.data);
        self.brick_burst_end = f.end();
        self.brick_burst_line = Some(line);
    }

    fn flush_brick_log(&mut self, now: u64) {
        let Some(line) = self.brick_burst_line else {
            return;
        };
        if self.brick_burst.is_empty()
            || now < self.brick_burst_end + BURST_GAP_FRAMES * line.frame_states()
        {
            return;
        }
        let framing = Framing::for_baud(Some(line.nominal_baud()));
        // During a download every block gets a reply: those lines go to
        // debug, the progress display says how far it got.
        let downloading = self.progress.kind.is_some() && !self.progress.finished;
        let start = self.brick_burst_start;
        for packet in parse(&self.brick_burst, Dir::Brick, framing) {
            let text = describe(&packet);
            if downloading {
                log::debug!("IR ← {text}");
            } else {
                log::info!("IR ← {text}");
            }
            self.keep_packet(start, Dir::Brick, text);
        }
        self.brick_burst.clear();
    }
}
