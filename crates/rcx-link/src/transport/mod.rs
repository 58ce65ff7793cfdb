//! Transports: where the host side of the medium lives (ir-protocol doc §6.7,
//! cli.md `--ir`). Every transport is polled without blocking.

mod pty;
mod serial;
mod stdio;
mod tcp;

use std::collections::VecDeque;
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::{Duration, Instant};

pub use pty::{speed_to_baud, tty_baud, PtyTransport};
pub use serial::SerialTransport;
pub use stdio::StdioTransport;
pub use tcp::{
    TcpJoin, TcpRoom, HALF_CLOSE_LINGER, HELLO_MAGIC, HELLO_TIMEOUT, MAX_CLIENTS, MAX_MESSAGE,
    ROOM_PROTOCOL, ROOM_QUANTUM,
};

use crate::error::LinkError;
use crate::medium::{Audience, Delivery, HostChunk, Medium, SciLine, HOST_QUEUE_CAP};

/// One turn of the host side for a loop that pumps the medium (the bounded
/// path): forget the queued bytes of participants that left, read at most
/// the medium's room from `transport`, and queue what was read. Returns the
/// chunks read (to log, decode or record). The loop then calls
/// [`Medium::pump`] with the end of its next slice before running the brick.
pub fn feed_host(
    medium: &mut Medium,
    transport: &mut dyn Transport,
) -> Result<Vec<HostChunk>, LinkError> {
    feed_host_from(medium, transport, None)
}

/// [`feed_host`], the chunks that carry no state of their own
/// ([`HostChunk::at`]) going on the air not before `not_before` (the
/// state wall time allows when they were read: a brick a little behind
/// wall time does not hear them earlier than they came).
pub fn feed_host_from(
    medium: &mut Medium,
    transport: &mut dyn Transport,
    not_before: Option<u64>,
) -> Result<Vec<HostChunk>, LinkError> {
    let mut chunks = transport.poll_up_to(medium.host_room())?;
    for c in chunks.iter_mut().filter(|c| c.at.is_none()) {
        c.at = not_before;
    }
    // Departures first: the transport already discarded a flooding
    // writer's unread rest, so what this poll read is another writer's.
    for source in transport.departed() {
        medium.drop_source(source);
    }
    for c in &chunks {
        medium.queue_host(c);
    }
    Ok(chunks)
}

/// The host side of the medium.
///
/// Reads are bounded and never block: a loop polls a transport every slice
/// (a few ms of wall time at most) and can check a stop flag in between.
pub trait Transport {
    /// Chunks the host side wrote since the last call, at most `max` bytes in
    /// all, each with its sender and the line speed sampled just before it
    /// was read. Never blocks. With `max == 0` nothing is read (back-pressure:
    /// the bytes stay in the pipe, socket or pty, whose writer then blocks).
    fn poll_up_to(&mut self, max: usize) -> Result<Vec<HostChunk>, LinkError>;
    /// [`Transport::poll_up_to`] one queue's worth ([`HOST_QUEUE_CAP`]).
    fn poll(&mut self) -> Result<Vec<HostChunk>, LinkError> {
        self.poll_up_to(HOST_QUEUE_CAP)
    }
    /// Participants that left while flooding (bytes held back for want of
    /// room) since the last call: the loop drops their queued bytes
    /// ([`Medium::drop_source`]). A pty reports 0 when the last tool closed
    /// it so; a TCP room each such client it dropped. A writer that sent a
    /// request and left is not reported: its bytes still go out.
    fn departed(&mut self) -> Vec<u32> {
        Vec::new()
    }
    /// Wait `timeout` of wall time for the pacing; a transport that can
    /// tell may return as soon as host bytes are there to read (the caller
    /// then polls at once, and the brick has not moved meanwhile, so the
    /// bytes get the state they would get after the full wait). Default: sleep.
    fn wait_input(&mut self, timeout: Duration) {
        std::thread::sleep(timeout);
    }
    /// Whether [`Transport::wait_input`] returns as soon as the host side
    /// has bytes for the brick (a pty with inotify; nobody at all): a quiet
    /// link may then wait [`crate::session::QUIET_SLEEP_WAKING`] instead of
    /// [`crate::session::QUIET_SLEEP`] without delaying a host byte.
    fn wakes_on_input(&self) -> bool {
        false
    }
    /// Hand bytes heard on the medium to the host side.
    fn send(&mut self, bytes: &[u8], audience: Audience) -> Result<(), LinkError>;
    /// Hand due deliveries to the host side, each with the state its frame
    /// ended at (a timed room stamps its messages with it). Default: one
    /// [`Transport::send`] per run of equal audience.
    fn deliver(&mut self, due: &[Delivery]) -> Result<(), LinkError> {
        send_grouped(self, due)
    }
    /// Shared emulated time (a timed TCP room, docs/ir-link.md §3.2):
    /// tell the peers this brick has run to `now` (every delivery up to
    /// `now` was handed over), read what they sent, and say how far the
    /// brick may run. `None` (every other transport): no limit.
    fn horizon(&mut self, _now: u64) -> Option<u64> {
        None
    }
    /// Wait at most `timeout` of wall time for a peer's message (called when
    /// the brick has reached its [`Transport::horizon`]). Default: sleep.
    fn wait_for_peers(&mut self, timeout: Duration) {
        std::thread::sleep(timeout);
    }
    /// The host's line speed now (`None`: no baud to read, run lenient).
    fn host_baud(&mut self) -> Option<u32>;
    /// The brick's SCI changed speed or format (serial ports follow it).
    fn follow_line(&mut self, _line: SciLine) -> Result<(), LinkError> {
        Ok(())
    }
    /// Whether the emulator must echo host bytes (false for a real tower and a joined room).
    fn wants_echo(&self) -> bool {
        true
    }
    /// Where to connect (pty path, listening address, device).
    fn describe(&self) -> String;
}

/// Send due deliveries through [`Transport::send`], one write per run of equal audience.
pub fn send_grouped<T: Transport + ?Sized>(
    transport: &mut T,
    due: &[Delivery],
) -> Result<(), LinkError> {
    let mut i = 0;
    while i < due.len() {
        let audience: Audience = due[i].audience;
        let mut bytes = Vec::new();
        while i < due.len() && due[i].audience == audience {
            bytes.push(due[i].byte);
            i += 1;
        }
        transport.send(&bytes, audience)?;
    }
    Ok(())
}

/// The `--ir` argument, parsed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TransportSpec {
    /// Nothing on the host side.
    None,
    /// A pseudo-terminal; `link` is a symlink to publish.
    Pty {
        /// Symlink path to create (e.g. `/tmp/rcx`).
        link: Option<PathBuf>,
    },
    /// An IR room others join over TCP.
    TcpListen {
        /// `ADDR:PORT` to bind (ADDR defaults to 127.0.0.1).
        addr: String,
        /// `,wait=N`: the room's brick does not start before N timed
        /// members have joined (a deterministic start; 0 = start at once).
        wait: usize,
    },
    /// Join another rcx-emu's room.
    Tcp {
        /// `ADDR:PORT` to connect to.
        addr: String,
    },
    /// Raw bytes on stdin/stdout.
    Stdio,
    /// A serial port that behaves like a serial tower toward a PC.
    Serial {
        /// Device path.
        dev: String,
    },
    /// A real serial IR tower (no emulator echo).
    Tower {
        /// Device path.
        dev: String,
    },
}

impl FromStr for TransportSpec {
    type Err = LinkError;

    fn from_str(spec: &str) -> Result<Self, LinkError> {
        let bad = |why: &str| LinkError::BadSpec {
            spec: spec.to_string(),
            why: why.to_string(),
        };
        let (kind, rest) = match spec.split_once(':') {
            Some((k, r)) => (k, Some(r)),
            None => (spec, None),
        };
        let need = |what: &str| -> Result<String, LinkError> {
            match rest {
                Some(r) if !r.is_empty() => Ok(r.to_string()),
                _ => Err(bad(&format!("{kind} needs {what}"))),
            }
        };
        match kind {
            "none" if rest.is_none() => Ok(TransportSpec::None),
            "stdio" if rest.is_none() => Ok(TransportSpec::Stdio),
            "pty" => match rest {
                None => Ok(TransportSpec::Pty { link: None }),
                Some("") => Err(bad("pty: needs a symlink path after the colon")),
                Some(link) => {
                    if link.to_ascii_lowercase().contains("usb") {
                        return Err(bad("the link path must not contain \"usb\": firmdl3 and dll would switch to USB-tower mode"));
                    }
                    Ok(TransportSpec::Pty {
                        link: Some(PathBuf::from(link)),
                    })
                }
            },
            "tcp-listen" => {
                let r = need("[ADDR:]PORT")?;
                let (r, wait) = match r.split_once(',') {
                    Some((r, opt)) => {
                        let n = opt
                            .strip_prefix("wait=")
                            .and_then(|n| n.parse::<usize>().ok())
                            .filter(|&n| n <= MAX_CLIENTS)
                            .ok_or_else(|| {
                                bad(&format!(
                                    "the only option is wait=N (N ≤ {MAX_CLIENTS} timed members)"
                                ))
                            })?;
                        (r.to_string(), n)
                    }
                    None => (r, 0),
                };
                let (addr, port) = match r.rsplit_once(':') {
                    Some((a, p)) => (if a.is_empty() { "127.0.0.1" } else { a }, p),
                    None => ("127.0.0.1", r.as_str()),
                };
                port.parse::<u16>()
                    .map_err(|_| bad("the port must be a number 0–65535"))?;
                Ok(TransportSpec::TcpListen {
                    addr: format!("{addr}:{port}"),
                    wait,
                })
            }
            "tcp" => {
                let r = need("ADDR:PORT")?;
                let (_, port) = r
                    .rsplit_once(':')
                    .ok_or_else(|| bad("tcp: needs ADDR:PORT"))?;
                port.parse::<u16>()
                    .map_err(|_| bad("the port must be a number 0–65535"))?;
                Ok(TransportSpec::Tcp { addr: r })
            }
            "serial" => Ok(TransportSpec::Serial {
                dev: need("a device path")?,
            }),
            "tower" => Ok(TransportSpec::Tower {
                dev: need("a device path")?,
            }),
            _ => Err(bad(&format!("unknown kind `{kind}`"))),
        }
    }
}

impl fmt::Display for TransportSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransportSpec::None => write!(f, "none"),
            TransportSpec::Pty { link: None } => write!(f, "pty"),
            TransportSpec::Pty { link: Some(l) } => write!(f, "pty:{}", l.display()),
            TransportSpec::TcpListen { addr, wait: 0 } => write!(f, "tcp-listen:{addr}"),
            TransportSpec::TcpListen { addr, wait } => write!(f, "tcp-listen:{addr},wait={wait}"),
            TransportSpec::Tcp { addr } => write!(f, "tcp:{addr}"),
            TransportSpec::Stdio => write!(f, "stdio"),
            TransportSpec::Serial { dev } => write!(f, "serial:{dev}"),
            TransportSpec::Tower { dev } => write!(f, "tower:{dev}"),
        }
    }
}

impl TransportSpec {
    /// Open the transport this spec names.
    pub fn open(&self) -> Result<Box<dyn Transport + Send>, LinkError> {
        Ok(match self {
            TransportSpec::None => Box::new(NoTransport),
            TransportSpec::Pty { link } => Box::new(PtyTransport::open(link.as_deref())?),
            TransportSpec::TcpListen { addr, wait } => {
                Box::new(TcpRoom::bind(addr)?.waiting_for(*wait))
            }
            TransportSpec::Tcp { addr } => Box::new(TcpJoin::connect(addr)?),
            TransportSpec::Stdio => Box::new(StdioTransport::new()),
            TransportSpec::Serial { dev } => Box::new(SerialTransport::open(dev, false)?),
            TransportSpec::Tower { dev } => Box::new(SerialTransport::open(dev, true)?),
        })
    }
}

/// `--ir none`: nobody on the host side.
#[derive(Debug, Default)]
pub struct NoTransport;

impl Transport for NoTransport {
    fn poll_up_to(&mut self, _max: usize) -> Result<Vec<HostChunk>, LinkError> {
        Ok(Vec::new())
    }
    fn send(&mut self, _bytes: &[u8], _audience: Audience) -> Result<(), LinkError> {
        Ok(())
    }
    fn host_baud(&mut self) -> Option<u32> {
        None
    }
    /// No host side: no byte can come.
    fn wakes_on_input(&self) -> bool {
        true
    }
    /// Sleep, ended early by a signal (SIGINT/SIGTERM stop the run at once
    /// however long a quiet wait is; `std::thread::sleep` would resume).
    fn wait_input(&mut self, timeout: Duration) {
        let ts = libc::timespec {
            tv_sec: timeout.as_secs().try_into().unwrap_or(libc::time_t::MAX),
            tv_nsec: timeout.subsec_nanos().into(),
        };
        // SAFETY: a valid timespec; the remainder pointer may be null.
        unsafe {
            libc::nanosleep(&ts, std::ptr::null_mut());
        }
    }
    fn describe(&self) -> String {
        "none".to_string()
    }
}

/// How long an expected echo of our own bytes is waited for before it is forgotten.
const OWN_ECHO_WINDOW: Duration = Duration::from_millis(500);

/// Drops the copy of our own bytes that comes back from a real tower or a
/// room server, so the brick does not hear itself twice (the board already
/// loops its transmission back).
#[derive(Debug, Default)]
pub(crate) struct OwnEcho {
    expected: VecDeque<(u8, Instant)>,
}

impl OwnEcho {
    /// We sent these bytes.
    pub(crate) fn sent(&mut self, bytes: &[u8]) {
        let now = Instant::now();
        self.expected.extend(bytes.iter().map(|&b| (b, now)));
    }

    /// Remove the bytes that are our own echo from `bytes`.
    pub(crate) fn filter(&mut self, bytes: &[u8]) -> Vec<u8> {
        let now = Instant::now();
        while self
            .expected
            .front()
            .is_some_and(|(_, t)| now.duration_since(*t) > OWN_ECHO_WINDOW)
        {
            self.expected.pop_front();
        }
        let mut out = Vec::with_capacity(bytes.len());
        for &b in bytes {
            if self.expected.front().is_some_and(|(e, _)| *e == b) {
                self.expected.pop_front();
            } else {
                out.push(b);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_strings_parse_as_cli_md_lists() {
        let p = |s: &str| s.parse::<TransportSpec>();
        assert_eq!(p("none").ok(), Some(TransportSpec::None));
        assert_eq!(p("pty").ok(), Some(TransportSpec::Pty { link: None }));
        assert_eq!(
            p("pty:/tmp/rcx").ok(),
            Some(TransportSpec::Pty {
                link: Some("/tmp/rcx".into())
            })
        );
        assert_eq!(
            p("tcp-listen:5000").ok(),
            Some(TransportSpec::TcpListen {
                addr: "127.0.0.1:5000".into(),
                wait: 0
            })
        );
        assert_eq!(
            p("tcp-listen::5000").ok(),
            Some(TransportSpec::TcpListen {
                addr: "127.0.0.1:5000".into(),
                wait: 0
            })
        );
        assert_eq!(
            p("tcp-listen:0.0.0.0:5000").ok(),
            Some(TransportSpec::TcpListen {
                addr: "0.0.0.0:5000".into(),
                wait: 0
            })
        );
        assert_eq!(
            p("tcp:10.0.0.2:5000").ok(),
            Some(TransportSpec::Tcp {
                addr: "10.0.0.2:5000".into()
            })
        );
        assert_eq!(
            p("tcp-listen:5000,wait=2").ok(),
            Some(TransportSpec::TcpListen {
                addr: "127.0.0.1:5000".into(),
                wait: 2
            })
        );
        assert_eq!(
            p("tcp-listen:5000,wait=2")
                .map(|s| s.to_string())
                .ok()
                .as_deref(),
            Some("tcp-listen:127.0.0.1:5000,wait=2")
        );
        assert_eq!(p("stdio").ok(), Some(TransportSpec::Stdio));
        assert_eq!(
            p("serial:/dev/ttyS0").ok(),
            Some(TransportSpec::Serial {
                dev: "/dev/ttyS0".into()
            })
        );
        assert_eq!(
            p("tower:/dev/ttyS1").ok(),
            Some(TransportSpec::Tower {
                dev: "/dev/ttyS1".into()
            })
        );
        for bad in [
            "",
            "pty:",
            "pty:/tmp/usbrcx",
            "tcp-listen:",
            "tcp-listen:x",
            "tcp-listen:5000,wait=x",
            "tcp-listen:5000,late=1",
            "tcp:host",
            "serial:",
            "bogus",
            "none:x",
        ] {
            assert!(p(bad).is_err(), "{bad:?} should be rejected");
        }
        assert_eq!(
            p("tcp-listen:0.0.0.0:5000")
                .map(|s| s.to_string())
                .ok()
                .as_deref(),
            Some("tcp-listen:0.0.0.0:5000")
        );
    }

    #[test]
    fn own_echo_is_dropped_once() {
        let mut e = OwnEcho::default();
        e.sent(&[0x55, 0xff]);
        assert_eq!(e.filter(&[0x55, 0xff, 0x55]), vec![0x55]);
    }
}
