//! The IR medium in emulated time: frames with a start state and a length from
//! their bit time and format, host bytes queued behind each other, tower echo,
//! collisions and baud mismatches (ir-protocol doc §6.1–§6.6).

use std::collections::VecDeque;

use h83292::{Parity, SciFrame};

use crate::packet::Dir;

pub use h83292::STATES_PER_SECOND;
/// How far a host baud may differ from the SCI's and still count as matching
/// (a real UART samples mid-bit and tolerates about this much).
pub const BAUD_TOLERANCE: f64 = 0.04;

/// The emulated brick as the link sees it.
pub trait Brick {
    /// Emulated states since reset (16 MHz).
    fn now(&self) -> u64;
    /// Advance emulation to `state`.
    fn run_until(&mut self, state: u64);
    /// A frame reaching the brick's IR receiver, starting at `frame.start` (≥ now).
    fn inject(&mut self, frame: SciFrame);
    /// Frames the brick's SCI put on the air since the last call.
    fn take_transmitted(&mut self) -> Vec<SciFrame>;
    /// The brick SCI's current bit time and format (baud = 16e6 / bit_states).
    fn line(&self) -> SciLine;
}

/// Bit time and format of a serial line, in emulated states: the SCI's own
/// [`h83292::SciLine`], with the host-side views in [`HostLine`].
pub use h83292::SciLine;

/// What the link needs of a line beyond the SCI's view: its speed in baud
/// and how a host UART's nominal rate maps onto it.
pub trait HostLine: Sized {
    /// The nearest line a host UART at `baud` uses (8 data bits; odd parity at
    /// 2400, none otherwise, as the tools set it).
    fn for_host_baud(baud: u32) -> Self;
    /// The line speed in baud (φ = 16 MHz).
    fn baud(&self) -> f64;
    /// The baud rounded to the standard rate it serves (2400, 4800, …) when
    /// within tolerance of one, else to the nearest integer.
    fn nominal_baud(&self) -> u32;
    /// Whether a host UART at `baud` can talk to this line (±4 %).
    fn matches_baud(&self, baud: u32) -> bool;
    /// Parse a format name such as `8O1` with a bit time.
    fn parse_format(format: &str, bit_states: u32) -> Option<Self>;
}

impl HostLine for SciLine {
    fn for_host_baud(baud: u32) -> SciLine {
        let baud = baud.max(1);
        let bit = (STATES_PER_SECOND + u64::from(baud) / 2) / u64::from(baud);
        let near_2400 = within(f64::from(baud), 2400.0);
        SciLine {
            bit_states: u32::try_from(bit).unwrap_or(u32::MAX),
            data_bits: 8,
            parity: if near_2400 { Parity::Odd } else { Parity::None },
            stop_bits: 1,
        }
    }

    fn baud(&self) -> f64 {
        STATES_PER_SECOND as f64 / f64::from(self.bit_states.max(1))
    }

    fn nominal_baud(&self) -> u32 {
        let baud = self.baud();
        STANDARD_BAUDS
            .iter()
            .copied()
            .find(|&std| within(baud, f64::from(std)))
            .unwrap_or(baud.round() as u32)
    }

    fn matches_baud(&self, baud: u32) -> bool {
        within(f64::from(baud), self.baud())
    }

    fn parse_format(format: &str, bit_states: u32) -> Option<SciLine> {
        let b = format.as_bytes();
        if b.len() != 3 {
            return None;
        }
        let data_bits = match b[0] {
            b'7' => 7,
            b'8' => 8,
            _ => return None,
        };
        let parity = match b[1] {
            b'N' => Parity::None,
            b'E' => Parity::Even,
            b'O' => Parity::Odd,
            _ => return None,
        };
        let stop_bits = match b[2] {
            b'1' => 1,
            b'2' => 2,
            _ => return None,
        };
        Some(SciLine {
            bit_states,
            data_bits,
            parity,
            stop_bits,
        })
    }
}

const STANDARD_BAUDS: [u32; 8] = [300, 1200, 2400, 4800, 9600, 19200, 38400, 115200];

fn within(a: f64, b: f64) -> bool {
    b > 0.0 && ((a - b) / b).abs() <= BAUD_TOLERANCE
}

/// Who on the host side gets a byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Audience {
    /// Every host-side participant.
    All,
    /// Only this participant (the echo of its own byte).
    Only(u32),
    /// Everyone but this participant (a byte relayed from it to the others).
    AllBut(u32),
}

/// Why a byte goes to the host side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum DeliveryKind {
    /// The tower echo of a host byte, back to its sender.
    Echo,
    /// A host byte from one participant, heard by the others (TCP room).
    Relay,
    /// A frame the brick transmitted.
    Brick,
}

/// A byte due on the host side at state `at` (the end of its frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Delivery {
    /// State at which the byte's frame ends.
    pub at: u64,
    /// The byte as received (collisions AND it with the other frame).
    pub byte: u8,
    /// Who gets it.
    pub audience: Audience,
    /// Echo, relay or brick byte.
    pub kind: DeliveryKind,
}

/// One frame that went over the medium, for the recorder and the logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MediumEvent {
    /// Host → brick, or brick → host (echoes are `Brick` with `echo` set, as in the shared captures).
    pub dir: Dir,
    /// True for the tower echo of a host byte.
    pub echo: bool,
    /// The frame as it was on the air (garbled after a collision or a baud mismatch).
    pub frame: SciFrame,
    /// Host-side participant that sent it (host frames) or got it (echo).
    pub source: Option<u32>,
    /// The host's speed when it was sent (`None` = lenient transport).
    pub host_baud: Option<u32>,
    /// False when a brick frame was not handed to the host (baud mismatch).
    pub delivered: bool,
}

/// A chunk of bytes one host-side participant wrote, with its line speed.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct HostChunk {
    /// Not before this state on this brick's clock: the first byte starts
    /// its frame no earlier (a byte from a timed room member, stamped on
    /// the sender's clock plus the room's quantum; docs/ir-link.md §3.2).
    /// `None`: as soon as the host transmitter is free (stamped on arrival).
    pub at: Option<u64>,
    /// Participant (0 for single-host transports).
    pub source: u32,
    /// termios baud when the chunk was read; `None` on transports without one (lenient).
    pub baud: Option<u32>,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// Host bytes the medium holds back from the air at most, all participants
/// together: the buffer of a serial line. A loop that pumps the medium reads
/// a transport only while [`Medium::host_room`] is non-zero, so a writer
/// that floods blocks (or its pty fills) as on a real serial line, and
/// memory stays bounded (docs/ir-link.md, "What it promises").
pub const HOST_QUEUE_CAP: usize = 4096;

/// A host byte waiting for the host transmitter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
struct Queued {
    source: u32,
    baud: Option<u32>,
    byte: u8,
    /// Earliest start state ([`HostChunk::at`]; 0 = none).
    not_before: u64,
}

/// The shared half-duplex IR medium between the host side and one brick.
///
/// Two ways to feed host bytes:
/// * bounded (for a loop that pumps): [`Medium::host_room`] says how much a
///   transport may be read, [`Medium::queue_host`] holds the bytes, and
///   [`Medium::pump`] puts them on the air just before the brick runs past
///   their start; [`Medium::drop_source`] forgets a participant that left.
/// * at once ([`Medium::host_bytes`]): the whole chunk goes on the air now,
///   back to back, with at most [`HOST_QUEUE_CAP`] frames ahead of the brick.
///
/// Every operation costs time linear in the bytes it handles (queues are
/// `VecDeque`s searched by binary search, never scanned whole per byte).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Medium {
    echo: bool,
    host_free_at: u64,
    /// Brick frames that may still overlap a host frame.
    brick_air: VecDeque<SciFrame>,
    /// Host frames that may still overlap a brick frame (sorted by start).
    host_air: VecDeque<SciFrame>,
    /// Host bytes not yet on the air (bounded path).
    queue: VecDeque<Queued>,
    /// Bytes due on the host side, sorted by time (equal times in insertion order).
    pending: VecDeque<Delivery>,
    events: Vec<MediumEvent>,
    collisions: u64,
    mismatches: u64,
    dropped: u64,
    /// `dropped` when the last over-cap warning was logged.
    dropped_logged: u64,
}

impl Medium {
    /// A quiet medium; `echo` = serial-tower echo of host bytes to their sender.
    pub fn new(echo: bool) -> Medium {
        Medium {
            echo,
            host_free_at: 0,
            brick_air: VecDeque::new(),
            host_air: VecDeque::new(),
            queue: VecDeque::new(),
            pending: VecDeque::new(),
            events: Vec::new(),
            collisions: 0,
            mismatches: 0,
            dropped: 0,
            dropped_logged: 0,
        }
    }

    /// Whether host bytes are echoed to their sender.
    pub fn echo(&self) -> bool {
        self.echo
    }

    /// Turn the tower echo on or off (a restored medium takes the echo of
    /// the transport it now serves).
    pub fn set_echo(&mut self, echo: bool) {
        self.echo = echo;
    }

    /// State at which the host's transmitter is free (end of its last frame).
    pub fn host_free_at(&self) -> u64 {
        self.host_free_at
    }

    /// Frames still kept for collision checks (bounded: old ones are dropped).
    pub fn on_air(&self) -> usize {
        self.brick_air.len() + self.host_air.len()
    }

    /// Collisions seen so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Host bytes delivered as framing errors because the bauds differed.
    pub fn mismatches(&self) -> u64 {
        self.mismatches
    }

    /// Host bytes waiting for the transmitter (bounded path).
    pub fn queued_host(&self) -> usize {
        self.queue.len()
    }

    /// How many more host bytes the queue takes: read at most this many from
    /// the transport (0: leave the bytes in the pipe, socket or pty).
    pub fn host_room(&self) -> usize {
        HOST_QUEUE_CAP.saturating_sub(self.queue.len())
    }

    /// Host bytes dropped: over the cap, or queued by a participant that left.
    pub fn dropped_host(&self) -> u64 {
        self.dropped
    }

    /// Bounded path: queue a chunk behind the bytes already waiting. Bytes
    /// beyond [`Medium::host_room`] are dropped, counted and logged (a loop
    /// that reads at most the room never gets here). Returns the bytes queued.
    ///
    /// A chunk with a "not before" state ([`HostChunk::at`]) goes in front
    /// of queued bytes that may not start before a later state, so bytes
    /// of several timed senders go on the air in stamp order whatever order
    /// their sockets were read in (equal stamps keep arrival order).
    pub fn queue_host(&mut self, chunk: &HostChunk) -> usize {
        let take = chunk.bytes.len().min(self.host_room());
        let not_before = chunk.at.unwrap_or(0);
        let mut pos = self.queue.len();
        if chunk.at.is_some() {
            // From the back: stamps come nearly in order, so this is an append.
            while pos > 0 && self.queue[pos - 1].not_before > not_before {
                pos -= 1;
            }
        }
        for (i, &byte) in chunk.bytes[..take].iter().enumerate() {
            self.queue.insert(
                pos + i,
                Queued {
                    source: chunk.source,
                    baud: chunk.baud,
                    byte,
                    not_before,
                },
            );
        }
        self.drop_over_cap(chunk.bytes.len() - take, chunk.source);
        take
    }

    /// Bounded path: forget the queued bytes of `source` (a client that left:
    /// its bytes not yet on the line do not reach the next clients). Returns
    /// how many were dropped; they are counted and logged.
    pub fn drop_source(&mut self, source: u32) -> usize {
        let before = self.queue.len();
        self.queue.retain(|q| q.source != source);
        let n = before - self.queue.len();
        if n > 0 {
            self.dropped += n as u64;
            log::info!(
                "IR: participant {source} left; {n} of its bytes not yet on the line dropped"
            );
        }
        n
    }

    /// Bounded path: put queued bytes on the air, back to back (a byte with
    /// a "not before" state no earlier than that), while the
    /// host transmitter would start them before `until` (the end of the slice
    /// the brick runs next), and hand each frame to the brick. Call it before
    /// every `run_until(until)`. Returns the frames.
    pub fn pump(&mut self, brick: &mut dyn Brick, until: u64) -> Vec<SciFrame> {
        let now = brick.now();
        self.forget_before(now);
        let brick_line = brick.line();
        let mut frames = Vec::new();
        while let Some(&q) = self.queue.front() {
            if self.host_free_at.max(now).max(q.not_before) >= until {
                break;
            }
            self.queue.pop_front();
            frames.push(self.transmit(brick, brick_line, q));
        }
        frames
    }

    /// Put a host chunk on the air at once at `max(now, end of the previous
    /// host frame)`, byte after byte, and hand each frame to the brick.
    /// Bytes that would start more than [`HOST_QUEUE_CAP`] frames ahead of the
    /// brick are dropped and counted. Returns the frames.
    pub fn host_bytes(&mut self, brick: &mut dyn Brick, chunk: &HostChunk) -> Vec<SciFrame> {
        let now = brick.now();
        self.forget_before(now);
        let brick_line = brick.line();
        let frame_states = brick_line.frame_states().max(1);
        let ahead = (self.host_free_at.saturating_sub(now) / frame_states) as usize;
        let take = chunk.bytes.len().min(HOST_QUEUE_CAP.saturating_sub(ahead));
        let frames = chunk.bytes[..take]
            .iter()
            .map(|&byte| {
                let q = Queued {
                    source: chunk.source,
                    baud: chunk.baud,
                    byte,
                    not_before: chunk.at.unwrap_or(0),
                };
                self.transmit(brick, brick_line, q)
            })
            .collect();
        self.drop_over_cap(chunk.bytes.len() - take, chunk.source);
        frames
    }

    /// Count bytes dropped over the cap; log the first time and then each
    /// time the total has doubled (a flood must not flood the log too).
    fn drop_over_cap(&mut self, n: usize, source: u32) {
        if n == 0 {
            return;
        }
        self.dropped += n as u64;
        if self.dropped >= self.dropped_logged.saturating_mul(2).max(1) {
            self.dropped_logged = self.dropped;
            log::warn!(
                "IR: host bytes from participant {source} dropped: more than {HOST_QUEUE_CAP} bytes waiting for the line ({} dropped so far)",
                self.dropped
            );
        }
    }

    /// One host byte onto the air at the transmitter's next free state.
    fn transmit(&mut self, brick: &mut dyn Brick, brick_line: SciLine, q: Queued) -> SciFrame {
        let matched = !matches!(q.baud, Some(b) if !brick_line.matches_baud(b));
        let line = match q.baud {
            Some(b) if !matched => SciLine::for_host_baud(b),
            _ => brick_line,
        };
        let start = self.host_free_at.max(brick.now()).max(q.not_before);
        let mut frame = line.frame(q.byte, start);
        if !matched {
            frame.garbled = true;
            self.mismatches += 1;
        }
        self.host_free_at = frame.end();
        // Collision with brick frames already on the air.
        let mut collided = false;
        let probe = frame;
        for b in self.brick_air.iter().filter(|b| overlaps(b, &probe)) {
            frame.data &= b.data;
            collided = true;
        }
        if collided {
            frame.garbled = true;
            self.collisions += 1;
            self.garble_pending_brick(&frame);
        }
        brick.inject(frame);
        self.host_air.push_back(frame);
        if self.echo {
            self.push(Delivery {
                at: frame.end(),
                byte: frame.data,
                audience: Audience::Only(q.source),
                kind: DeliveryKind::Echo,
            });
            self.events.push(MediumEvent {
                dir: Dir::Brick,
                echo: true,
                frame,
                source: Some(q.source),
                host_baud: q.baud,
                delivered: true,
            });
        }
        self.push(Delivery {
            at: frame.end(),
            byte: frame.data,
            audience: Audience::AllBut(q.source),
            kind: DeliveryKind::Relay,
        });
        self.events.push(MediumEvent {
            dir: Dir::Host,
            echo: false,
            frame,
            source: Some(q.source),
            host_baud: q.baud,
            delivered: true,
        });
        frame
    }

    /// Take the brick's new frames onto the medium: each goes to the host side
    /// at its end, ANDed with any host frame it overlaps, unless the host's
    /// speed (`host_baud`, `None` = lenient) does not match the frame. The
    /// recorded event keeps the brick's own byte, marked garbled.
    pub fn brick_frames(&mut self, frames: &[SciFrame], host_baud: Option<u32>) {
        // Frames arrive in time order and later host frames start at or after
        // the brick's now: nothing that ended before the first new frame matters.
        if let Some(first) = frames.first() {
            self.forget_before(first.start);
        }
        for &frame in frames {
            // The event keeps what the brick sent (replay compares it); the host
            // gets the byte as the collision left it.
            let mut frame = frame;
            let mut heard = frame.data;
            // Host frames are back to back in start order: search, do not scan.
            let first = self.host_air.partition_point(|h| h.end() <= frame.start);
            for h in self.host_air.range(first..) {
                if h.start >= frame.end() {
                    break;
                }
                heard &= h.data;
                frame.garbled = true;
            }
            if frame.garbled {
                self.collisions += 1;
            }
            let line = SciLine::of_frame(&frame);
            let delivered = !matches!(host_baud, Some(b) if !line.matches_baud(b));
            if delivered {
                self.push(Delivery {
                    at: frame.end(),
                    byte: heard,
                    audience: Audience::All,
                    kind: DeliveryKind::Brick,
                });
            }
            self.brick_air.push_back(frame);
            self.events.push(MediumEvent {
                dir: Dir::Brick,
                echo: false,
                frame,
                source: None,
                host_baud,
                delivered,
            });
        }
    }

    /// The state at which the next byte is due to the host side (the end of
    /// its frame), if one is pending.
    pub fn next_due(&self) -> Option<u64> {
        self.pending.front().map(|d| d.at)
    }

    /// Bytes whose frames have ended by `now`, in time order.
    pub fn due(&mut self, now: u64) -> Vec<Delivery> {
        let n = self.pending.partition_point(|d| d.at <= now);
        self.pending.drain(..n).collect()
    }

    /// Frames that went over the medium since the last call.
    pub fn take_events(&mut self) -> Vec<MediumEvent> {
        std::mem::take(&mut self.events)
    }

    fn push(&mut self, d: Delivery) {
        // Keep `pending` sorted by time; equal times keep insertion order.
        // Deliveries come nearly in time order, so this is an append.
        let pos = self.pending.partition_point(|p| p.at <= d.at);
        self.pending.insert(pos, d);
    }

    /// A host frame collided with a brick frame whose byte is still queued for the host.
    fn garble_pending_brick(&mut self, host: &SciFrame) {
        let longest = self
            .brick_air
            .iter()
            .map(SciFrame::states)
            .max()
            .unwrap_or(0);
        let first = self.pending.partition_point(|d| d.at <= host.start);
        let horizon = host.end().saturating_add(longest);
        for i in first..self.pending.len() {
            let d = self.pending[i];
            if d.at > horizon {
                break;
            }
            if d.kind != DeliveryKind::Brick {
                continue;
            }
            if let Some(b) = self
                .brick_air
                .iter()
                .find(|b| b.end() == d.at && overlaps(b, host))
            {
                self.pending[i].byte = b.data & host.data;
            }
        }
    }

    /// Drop frames that ended before `now`: nothing new can overlap them.
    fn forget_before(&mut self, now: u64) {
        while self.brick_air.front().is_some_and(|f| f.end() <= now) {
            self.brick_air.pop_front();
        }
        while self.host_air.front().is_some_and(|f| f.end() <= now) {
            self.host_air.pop_front();
        }
    }
}

fn overlaps(a: &SciFrame, b: &SciFrame) -> bool {
    a.start < b.end() && b.start < a.end()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sci_rates_match_the_manual_formula() {
        let normal = SciLine::from_registers(0x30, 207);
        assert_eq!(normal, SciLine::NORMAL);
        assert_eq!(normal.frame_states(), 11 * 6656);
        assert_eq!(normal.frame_states(), 73_216);
        assert_eq!(normal.nominal_baud(), 2400);
        let fast = SciLine::from_registers(0x10, 103);
        assert_eq!(fast, SciLine::FAST);
        assert_eq!(fast.frame_states(), 10 * 3328);
        assert_eq!(fast.nominal_baud(), 4800);
        assert!(normal.matches_baud(2400) && !normal.matches_baud(4800));
        assert!(fast.matches_baud(4800) && !fast.matches_baud(2400));
        assert!(!normal.matches_baud(2300), "2300 is 4.3 % below 2403.8");
        assert_eq!(SciLine::from_registers(0x01, 0).bit_states, 128);
        assert_eq!(normal.format(), "8O1");
        assert_eq!(SciLine::parse_format("8N1", 3328), Some(fast));
    }
}
