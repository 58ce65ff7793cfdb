//! `--ir pty[:LINK]`: a pseudo-terminal for the unmodified PC tools.
//!
//! The emulator keeps only the master. The slave is put in raw mode at once
//! and closed again, so a tool's exit shows as POLLHUP/EIO on the master;
//! then the master is kept and polled again after [`HUP_BACKOFF`]. While no
//! process holds the slave, brick output is discarded so the next tool does
//! not read stale bytes (ir-protocol doc §4.5, §6.7).
//!
//! Debian 12's glibc `tcsetattr` reads the termios back and fails with EINVAL
//! when none of the mode flags changed; a pty drops PARENB, so a second `dll`
//! (or firmdl3 after one killed at 2400) setting the line the previous tool
//! left ended with `tcsetattr: Invalid argument`. A watcher thread therefore
//! marks a held line with `IGNBRK` once it is stable (no effect on a pty), and
//! the moment the last tool closes the slave puts its termios back to the
//! fresh raw 2400 state and drops unread input (as closing a real serial port
//! does).

use std::ffi::CStr;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::LinkError;
use crate::medium::{Audience, HostChunk};
use crate::transport::Transport;

/// How long to wait before polling a hung-up master again (POLLHUP is level-triggered).
pub const HUP_BACKOFF: Duration = Duration::from_millis(15);
/// Mode of the slave device node: only the emulator's user may open it.
const SLAVE_MODE: libc::mode_t = 0o600;
/// Largest chunk read from the master at once.
const READ_CHUNK: usize = 4096;
/// The watcher's longest block in poll while a tool holds the slave: its
/// termios sampling interval, and what bounds the transport's drop.
const WATCH_POLL_MS: libc::c_int = 20;
/// The mark left in a held line's termios once it is stable: `IGNBRK` (a pty
/// never sees a BREAK, so it changes nothing for the tool).
const LINE_MARK: libc::tcflag_t = libc::IGNBRK;
/// The watcher's check interval while nobody holds the slave, where it
/// cannot wait for an open ([`OpenNotify`]).
const WATCH_IDLE: Duration = Duration::from_millis(1);
/// How long the slave must stay closed before its line is restored. A tool
/// that closes and reopens at once (firmdl3 between its 2400 and 4800 baud
/// phases) sets its new line while a restore that started at the close
/// would be setting the old one: in step with the close, the two collide
/// often (1 in 100 reopenings measured). A new tool process takes longer
/// than this to start, so it still finds the fresh line.
const RESTORE_AFTER: Duration = Duration::from_millis(3);

/// A pty whose master side is the host end of the medium.
#[derive(Debug)]
pub struct PtyTransport {
    master: OwnedFd,
    path: PathBuf,
    link: Option<PathBuf>,
    hung_up_until: Option<Instant>,
    discarded: u64,
    watcher: Option<Watcher>,
    /// Hang-ups of the slave already handled.
    seen_hangups: u64,
    /// The last poll left bytes unread for want of room (back-pressure).
    pressured: bool,
    /// A flooding tool closed the slave since [`Transport::departed`] was asked.
    left: bool,
    /// Bytes a flooding tool left unread when it closed, discarded.
    flushed: u64,
    /// `discarded` when the last warning about it was logged.
    discard_logged: u64,
    /// Opens of the slave, for [`Transport::wait_input`] while nobody holds it.
    opens: OpenNotify,
    /// The last [`Transport::wait_input`] waited on the master until its
    /// timeout: nothing was there to read, so the next poll need not ask
    /// the kernel again (one poll syscall less per paced slice).
    waited_empty: bool,
}

/// The thread that restores the slave's line after each tool.
#[derive(Debug)]
struct Watcher {
    stop: Arc<AtomicBool>,
    /// Written to on drop: wakes the thread from its blocking waits.
    wake: UnixStream,
    resets: Arc<AtomicU64>,
    /// Times the last holder closed the slave (seen within a poll of the
    /// close, even when the next tool opens a millisecond later).
    hangups: Arc<AtomicU64>,
    thread: Option<JoinHandle<()>>,
}

fn os_err(what: &str) -> LinkError {
    LinkError::io(what, std::io::Error::last_os_error())
}

impl PtyTransport {
    /// Create the pty, put the slave in raw mode, make it 0600 and publish `link`.
    pub fn open(link: Option<&Path>) -> Result<PtyTransport, LinkError> {
        let mut master: RawFd = -1;
        let mut slave: RawFd = -1;
        // SAFETY: openpty writes two fds into the provided integers; the name,
        // termios and winsize pointers may be null.
        let rc = unsafe {
            libc::openpty(
                &mut master,
                &mut slave,
                std::ptr::null_mut(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        if rc != 0 {
            return Err(os_err("openpty"));
        }
        // SAFETY: both fds were just returned by openpty and are owned by nobody else.
        let (master, slave) =
            unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
        let path = tty_name(&slave)?;
        set_raw(slave.as_raw_fd())?;
        let pristine = get_termios(slave.as_raw_fd())?;
        // SAFETY: plain syscalls on fds we own.
        unsafe {
            if libc::fchmod(slave.as_raw_fd(), SLAVE_MODE) != 0 {
                return Err(os_err("fchmod pty slave"));
            }
            let flags = libc::fcntl(master.as_raw_fd(), libc::F_GETFL);
            if flags < 0
                || libc::fcntl(master.as_raw_fd(), libc::F_SETFL, flags | libc::O_NONBLOCK) != 0
            {
                return Err(os_err("fcntl O_NONBLOCK on pty master"));
            }
        }
        drop(slave);
        let watcher = Watcher::start(
            master
                .try_clone()
                .map_err(|e| LinkError::io("dup pty master", e))?,
            path.clone(),
            pristine,
        )?;
        let link = match link {
            Some(l) => {
                publish_link(l, &path)?;
                Some(l.to_path_buf())
            }
            None => None,
        };
        let opens = OpenNotify::new(&path);
        log::info!(
            "IR pty at {}{}",
            path.display(),
            link.as_ref()
                .map(|l| format!(" (link {})", l.display()))
                .unwrap_or_default()
        );
        Ok(PtyTransport {
            master,
            path,
            link,
            hung_up_until: None,
            discarded: 0,
            watcher: Some(watcher),
            seen_hangups: 0,
            pressured: false,
            left: false,
            flushed: 0,
            discard_logged: 0,
            opens,
            waited_empty: false,
        })
    }

    /// The slave device path (`/dev/pts/N`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Brick bytes discarded because no tool held the slave open.
    pub fn discarded(&self) -> u64 {
        self.discarded
    }

    /// Host bytes a flooding tool left unread in the pty when it closed, discarded.
    pub fn flushed(&self) -> u64 {
        self.flushed
    }

    /// Read and drop what is left in the master (the tool that wrote it is gone).
    fn discard_input(&mut self) {
        let mut buf = [0u8; READ_CHUNK];
        let mut n_total = 0u64;
        loop {
            // SAFETY: reading into a buffer we own, of the given length.
            let n =
                unsafe { libc::read(self.master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
            if n <= 0 {
                break;
            }
            n_total += n as u64;
        }
        if n_total > 0 {
            self.flushed += n_total;
            log::info!(
                "pty {}: the writer closed while flooding; {n_total} unread bytes dropped",
                self.path.display()
            );
        }
    }

    /// Poll the master: (readable, hung up).
    fn poll_master(&self) -> (bool, bool) {
        let mut pfd = libc::pollfd {
            fd: self.master.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, zero timeout.
        let n = unsafe { libc::poll(&mut pfd, 1, 0) };
        if n <= 0 {
            return (false, false);
        }
        (
            pfd.revents & libc::POLLIN != 0,
            pfd.revents & (libc::POLLHUP | libc::POLLERR) != 0,
        )
    }

    /// Whether some process holds the slave open right now.
    pub fn slave_open(&self) -> bool {
        !self.poll_master().1
    }

    /// How often the slave's line was put back to the fresh state after a tool.
    pub fn termios_resets(&self) -> u64 {
        self.watcher
            .as_ref()
            .map_or(0, |w| w.resets.load(Ordering::Relaxed))
    }
}

impl Watcher {
    fn start(
        master: OwnedFd,
        path: PathBuf,
        pristine: libc::termios,
    ) -> Result<Watcher, LinkError> {
        let stop = Arc::new(AtomicBool::new(false));
        let resets = Arc::new(AtomicU64::new(0));
        let hangups = Arc::new(AtomicU64::new(0));
        let (s, r, h) = (stop.clone(), resets.clone(), hangups.clone());
        let (wake, woken) =
            UnixStream::pair().map_err(|e| LinkError::io("the pty watcher's wake-up pair", e))?;
        let thread = std::thread::Builder::new()
            .name("rcx-pty-watch".into())
            .spawn(move || {
                let stops = Stops {
                    flag: &s,
                    fd: woken.as_raw_fd(),
                };
                watch(&master, &path, &pristine, &stops, &r, &h)
            })
            .map_err(|e| LinkError::io("start the pty watcher", e))?;
        Ok(Watcher {
            stop,
            wake,
            resets,
            hangups,
            thread: Some(thread),
        })
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // The thread may block in poll without a timeout: wake it (a failed
        // send means it is gone already; MSG_NOSIGNAL: no SIGPIPE then).
        // SAFETY: sending one byte from a buffer we own on a socket we own.
        unsafe {
            libc::send(
                self.wake.as_raw_fd(),
                [1u8].as_ptr().cast(),
                1,
                libc::MSG_NOSIGNAL,
            );
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// How the watcher is told to stop: the flag, and the read end of a socket
/// pair that becomes readable when the flag is set.
struct Stops<'a> {
    flag: &'a AtomicBool,
    fd: RawFd,
}

impl Stops<'_> {
    fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

/// Whether nobody holds the slave right now.
fn hung_up(master: RawFd) -> bool {
    hung_up_within(master, None, 0)
}

/// Whether nobody holds the slave, waiting up to `timeout_ms` for that
/// (a stop request ends the wait early).
fn hung_up_within(master: RawFd, stops: Option<&Stops<'_>>, timeout_ms: libc::c_int) -> bool {
    let mut pfd = [
        libc::pollfd {
            fd: master,
            events: 0,
            revents: 0,
        },
        libc::pollfd {
            fd: stops.map_or(-1, |s| s.fd),
            events: libc::POLLIN,
            revents: 0,
        },
    ];
    // SAFETY: two valid pollfds (a negative fd is ignored); events 0 still
    // reports POLLHUP.
    let n = unsafe { libc::poll(pfd.as_mut_ptr(), 2, timeout_ms) };
    n > 0 && pfd[0].revents & (libc::POLLHUP | libc::POLLERR) != 0
}

/// The watcher loop: while a tool holds the slave, mark its line once the
/// termios has stayed the same for one sample interval (so the next tool's
/// identical `tcsetattr` still changes something, however late this thread
/// wakes); when the last tool closes it, restore the line, and keep it
/// restored (waking on each open of the slave, [`OpenNotify`]) until a tool holds it again.
fn watch(
    master: &OwnedFd,
    path: &Path,
    pristine: &libc::termios,
    stops: &Stops<'_>,
    resets: &AtomicU64,
    hangups: &AtomicU64,
) {
    let fd = master.as_raw_fd();
    let opens = OpenNotify::new(path);
    let mut last: Option<libc::termios> = None;
    let mut held = false;
    while !stops.requested() {
        if !hung_up_within(fd, Some(stops), WATCH_POLL_MS) {
            if stops.requested() {
                break;
            }
            held = true;
            let Ok(now) = get_termios(fd) else {
                continue;
            };
            if now.c_iflag & LINE_MARK == 0 && last.is_some_and(|l| same_termios(&l, &now)) {
                mark_line(fd, &now);
            }
            last = Some(now);
            continue;
        }
        last = None;
        if std::mem::take(&mut held) {
            hangups.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(RESTORE_AFTER);
        }
        // Also catches a tool that came and went between two checks.
        while !stops.requested() && hung_up(fd) {
            if restore_line(fd, path, pristine) {
                resets.fetch_add(1, Ordering::Relaxed);
            }
            opens.wait(stops);
        }
        // A tool holds the slave now (the restore's own open is closed again
        // by the time the loop checks): its close is the next hang-up, even
        // if it closes before the next check.
        held = true;
    }
}

/// Wakes the idle watcher when a process opens the slave: Linux inotify
/// `IN_OPEN` on the slave's node (an open through the published link counts
/// too), so an idle pty costs the watcher no wake-up until a tool opens it
/// (or the transport is dropped). Without inotify it falls back to
/// checking every [`WATCH_IDLE`].
#[derive(Debug)]
struct OpenNotify {
    fd: Option<OwnedFd>,
}

impl OpenNotify {
    #[cfg(target_os = "linux")]
    fn new(path: &Path) -> OpenNotify {
        let Ok(c) = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()) else {
            return OpenNotify { fd: None };
        };
        // SAFETY: inotify_init1 returns a new fd we then own; inotify_add_watch
        // reads a NUL-terminated path.
        let fd = unsafe {
            let raw = libc::inotify_init1(libc::IN_NONBLOCK | libc::IN_CLOEXEC);
            if raw < 0 {
                return OpenNotify { fd: None };
            }
            let fd = OwnedFd::from_raw_fd(raw);
            if libc::inotify_add_watch(raw, c.as_ptr(), libc::IN_OPEN) < 0 {
                log::debug!(
                    "pty {}: no inotify watch ({}); checking every {WATCH_IDLE:?}",
                    path.display(),
                    std::io::Error::last_os_error()
                );
                return OpenNotify { fd: None };
            }
            fd
        };
        OpenNotify { fd: Some(fd) }
    }

    #[cfg(not(target_os = "linux"))]
    fn new(_path: &Path) -> OpenNotify {
        OpenNotify { fd: None }
    }

    /// Whether opens are seen (inotify works here).
    fn available(&self) -> bool {
        self.fd.is_some()
    }

    /// Wait until the slave may have been opened (an open since the last
    /// wait returns at once) or a stop is requested; the events are consumed.
    fn wait(&self, stops: &Stops<'_>) {
        if self.fd.is_none() {
            std::thread::sleep(WATCH_IDLE);
            return;
        }
        self.wait_for(stops.fd, None);
    }

    /// Wait at most `timeout` (`None`: no limit) for an open of the slave or
    /// for `other` (a negative fd: none) to become readable; whether an open
    /// was seen (its events are consumed). Without inotify: false at once.
    fn wait_for(&self, other: RawFd, timeout: Option<Duration>) -> bool {
        let Some(fd) = &self.fd else {
            return false;
        };
        let mut pfd = [
            libc::pollfd {
                fd: fd.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            },
            libc::pollfd {
                fd: other,
                events: libc::POLLIN,
                revents: 0,
            },
        ];
        let ts = timeout.map(|t| libc::timespec {
            tv_sec: t.as_secs().try_into().unwrap_or(libc::time_t::MAX),
            tv_nsec: t.subsec_nanos().into(),
        });
        let ts_ptr = ts
            .as_ref()
            .map_or(std::ptr::null(), |t| t as *const libc::timespec);
        // SAFETY: two valid pollfds (a negative fd is ignored), a valid or
        // null timespec, no signal mask; reads into a buffer we own, of its length.
        unsafe {
            if libc::ppoll(pfd.as_mut_ptr(), 2, ts_ptr, std::ptr::null()) > 0
                && pfd[0].revents & libc::POLLIN != 0
            {
                let mut buf = [0u8; 256];
                while libc::read(fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) > 0 {}
                return true;
            }
        }
        false
    }
}

/// Add [`LINE_MARK`] to a held line whose termios is still `seen` (read again
/// just before the write: a tool changing its line meanwhile wins).
fn mark_line(master: RawFd, seen: &libc::termios) {
    if !get_termios(master).is_ok_and(|t| same_termios(&t, seen)) {
        return;
    }
    let mut marked = *seen;
    marked.c_iflag |= LINE_MARK;
    // SAFETY: tcsetattr on the master fd (it sets the slave's termios).
    if unsafe { libc::tcsetattr(master, libc::TCSANOW, &marked) } != 0 {
        log::debug!(
            "pty: cannot mark the line: {}",
            std::io::Error::last_os_error()
        );
    }
}

/// If the last tool left the slave's termios changed, put back the fresh raw
/// 2400 state and drop the input it did not read, through a brief open of the
/// slave (a master cannot flush the slave's read buffer).
///
/// A tool that opens and sets its line meanwhile wins. The leftover line is
/// read only while nobody holds the slave (checked before and after the
/// read: a tool that reopens at once, as firmdl3 does between its 2400 and
/// 4800 baud phases, must not have its new line taken for the old one and
/// reset), and read again after the open, so only a change landing between
/// that last read and the write can be lost (a window of one syscall).
fn restore_line(master: RawFd, path: &Path, pristine: &libc::termios) -> bool {
    if !hung_up(master) {
        return false;
    }
    let Ok(before) = get_termios(master) else {
        return false;
    };
    if same_termios(&before, pristine) || !hung_up(master) {
        return false;
    }
    let Ok(c) = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()) else {
        return false;
    };
    // SAFETY: open/tcsetattr/tcflush/close on a NUL-terminated path and an fd we own.
    unsafe {
        let fd = libc::open(
            c.as_ptr(),
            libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC,
        );
        if fd < 0 {
            log::debug!(
                "pty {}: cannot open to restore the line: {}",
                path.display(),
                std::io::Error::last_os_error()
            );
            return false;
        }
        let untouched = get_termios(fd).is_ok_and(|now| same_termios(&now, &before));
        let restored = untouched && libc::tcsetattr(fd, libc::TCSANOW, pristine) == 0;
        if restored {
            libc::tcflush(fd, libc::TCIFLUSH);
        }
        libc::close(fd);
        if restored {
            log::debug!("pty {}: line restored after a tool", path.display());
        }
        restored
    }
}

impl Transport for PtyTransport {
    fn poll_up_to(&mut self, max: usize) -> Result<Vec<HostChunk>, LinkError> {
        if std::mem::take(&mut self.waited_empty) {
            return Ok(Vec::new());
        }
        let now = Instant::now();
        if self.hung_up_until.is_some_and(|t| now < t) {
            return Ok(Vec::new());
        }
        self.hung_up_until = None;
        let mut chunks = Vec::new();
        let mut room = max;
        let hangups = self
            .watcher
            .as_ref()
            .map_or(0, |w| w.hangups.load(Ordering::Relaxed));
        if hangups != self.seen_hangups {
            // The last tool closed the slave. If it was flooding (bytes left
            // unread for want of room), what it left is dropped, here and in
            // the queue; a tool that wrote a request and left keeps it.
            self.seen_hangups = hangups;
            if self.pressured {
                self.discard_input();
                self.left = true;
            }
            self.pressured = false;
        }
        loop {
            let (readable, hup) = self.poll_master();
            if readable && room == 0 {
                self.pressured = true;
                break;
            }
            if !readable {
                self.pressured = false;
                if hup {
                    self.hung_up_until = Some(now + HUP_BACKOFF);
                }
                break;
            }
            // Sample the tool's speed before each chunk (ir-protocol doc §6.4).
            let baud = self.host_baud();
            let mut buf = [0u8; READ_CHUNK];
            let want = room.min(buf.len());
            // SAFETY: reading into a buffer we own, at most its length.
            let n = unsafe { libc::read(self.master.as_raw_fd(), buf.as_mut_ptr().cast(), want) };
            if n > 0 {
                let n = usize::try_from(n).unwrap_or(0);
                room -= n.min(room);
                chunks.push(HostChunk {
                    at: None,
                    source: 0,
                    baud,
                    bytes: buf[..n].to_vec(),
                });
                continue;
            }
            let err = std::io::Error::last_os_error();
            match err.raw_os_error() {
                Some(libc::EAGAIN) | Some(libc::EINTR) => break,
                // EIO: the last slave holder closed; keep the master and back off.
                Some(libc::EIO) => {
                    self.hung_up_until = Some(now + HUP_BACKOFF);
                    break;
                }
                _ if n == 0 => break,
                _ => return Err(LinkError::io(format!("read {}", self.path.display()), err)),
            }
        }
        Ok(chunks)
    }

    /// While a tool holds the slave and its bytes are read as they come
    /// (no back-pressure), wait in `ppoll` on the master: a request ends the
    /// wait at once. While nobody holds it (the master reports a hang-up,
    /// level-triggered), wait for an open of the slave (inotify `IN_OPEN`),
    /// which ends the hang-up back-off. Bytes held back: sleep.
    fn wait_input(&mut self, timeout: Duration) {
        let start = Instant::now();
        if self.pressured {
            std::thread::sleep(timeout);
            return;
        }
        let hung_up = self.hung_up_until.is_some_and(|t| start < t);
        if !hung_up {
            let mut pfd = libc::pollfd {
                fd: self.master.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            let ts = libc::timespec {
                tv_sec: timeout.as_secs().try_into().unwrap_or(libc::time_t::MAX),
                tv_nsec: timeout.subsec_nanos().into(),
            };
            // SAFETY: one valid pollfd and timespec; no signal mask given.
            let n = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
            // Timed out: nothing came (a byte arriving from now on is read
            // at the poll after the next slice, as one arriving during a slice).
            self.waited_empty = n == 0;
            if n <= 0 || pfd.revents & libc::POLLIN != 0 {
                // Timed out, interrupted, or bytes to read.
                return;
            }
            // Hung up with nothing left to read: wait for the next tool.
        }
        let rest = timeout.saturating_sub(start.elapsed());
        if !self.opens.available() {
            std::thread::sleep(rest);
        } else if self.opens.wait_for(-1, Some(rest)) {
            // A tool opened the slave: read it at the next poll.
            self.hung_up_until = None;
        }
    }

    fn wakes_on_input(&self) -> bool {
        self.opens.available()
    }

    fn send(&mut self, bytes: &[u8], audience: Audience) -> Result<(), LinkError> {
        if !matches!(audience, Audience::All | Audience::Only(0)) || bytes.is_empty() {
            return Ok(());
        }
        if !self.slave_open() {
            // Nobody listening: writing would leave stale input for the next tool.
            self.discarded += bytes.len() as u64;
            return Ok(());
        }
        let mut rest = bytes;
        while !rest.is_empty() {
            // SAFETY: writing from a slice we own.
            let n =
                unsafe { libc::write(self.master.as_raw_fd(), rest.as_ptr().cast(), rest.len()) };
            if n > 0 {
                rest = &rest[usize::try_from(n).unwrap_or(rest.len()).min(rest.len())..];
                continue;
            }
            let err = std::io::Error::last_os_error();
            match err.raw_os_error() {
                Some(libc::EINTR) => continue,
                Some(libc::EAGAIN) | Some(libc::EIO) => {
                    // A tool that writes but never reads: log the first loss
                    // and then each doubling, not every slice.
                    self.discarded += rest.len() as u64;
                    if self.discarded >= self.discard_logged.saturating_mul(2).max(1) {
                        self.discard_logged = self.discarded;
                        log::warn!(
                            "pty {}: the tool does not read; {} bytes for it dropped so far ({err})",
                            self.path.display(),
                            self.discarded
                        );
                    }
                    break;
                }
                _ => return Err(LinkError::io(format!("write {}", self.path.display()), err)),
            }
        }
        Ok(())
    }

    fn departed(&mut self) -> Vec<u32> {
        if std::mem::take(&mut self.left) {
            vec![0]
        } else {
            Vec::new()
        }
    }

    fn host_baud(&mut self) -> Option<u32> {
        // The master reports the slave's termios.
        Some(tty_baud(self.master.as_raw_fd()))
    }

    fn describe(&self) -> String {
        match &self.link {
            Some(l) => format!("{} (link {})", self.path.display(), l.display()),
            None => self.path.display().to_string(),
        }
    }
}

/// Output baud of a tty: the kernel's `c_ospeed` (TCGETS2: also covers custom
/// rates set with BOTHER), else the termios speed code; 0 when unreadable.
pub fn tty_baud(fd: RawFd) -> u32 {
    let mut t2 = std::mem::MaybeUninit::<libc::termios2>::uninit();
    // SAFETY: TCGETS2 fills a termios2 on success; we read it only then.
    unsafe {
        if libc::ioctl(fd, libc::TCGETS2, t2.as_mut_ptr()) == 0 {
            let t2 = t2.assume_init();
            if t2.c_ospeed > 0 {
                return t2.c_ospeed;
            }
        }
    }
    let mut t = std::mem::MaybeUninit::<libc::termios>::uninit();
    // SAFETY: tcgetattr fills the termios on success; we read it only then.
    let t = unsafe {
        if libc::tcgetattr(fd, t.as_mut_ptr()) != 0 {
            return 0;
        }
        t.assume_init()
    };
    // SAFETY: cfgetospeed reads a valid termios.
    speed_to_baud(unsafe { libc::cfgetospeed(&t) })
}

impl Drop for PtyTransport {
    fn drop(&mut self) {
        self.watcher.take();
        if let Some(link) = &self.link {
            if std::fs::read_link(link).is_ok_and(|t| t == self.path) {
                let _ = std::fs::remove_file(link);
            }
        }
    }
}

fn tty_name(fd: &OwnedFd) -> Result<PathBuf, LinkError> {
    let mut buf = [0 as libc::c_char; 128];
    // SAFETY: ttyname_r writes a NUL-terminated name of at most buf.len() bytes.
    let rc = unsafe { libc::ttyname_r(fd.as_raw_fd(), buf.as_mut_ptr(), buf.len()) };
    if rc != 0 {
        return Err(LinkError::io(
            "ttyname of pty slave",
            std::io::Error::from_raw_os_error(rc),
        ));
    }
    // SAFETY: on success buf holds a NUL-terminated string.
    let name = unsafe { CStr::from_ptr(buf.as_ptr()) };
    Ok(PathBuf::from(name.to_string_lossy().into_owned()))
}

fn get_termios(fd: RawFd) -> Result<libc::termios, LinkError> {
    let mut t = std::mem::MaybeUninit::<libc::termios>::uninit();
    // SAFETY: tcgetattr initialises t on success; we read it only then.
    unsafe {
        if libc::tcgetattr(fd, t.as_mut_ptr()) != 0 {
            return Err(os_err("tcgetattr pty"));
        }
        Ok(t.assume_init())
    }
}

/// Equal modes, control characters and speeds.
fn same_termios(a: &libc::termios, b: &libc::termios) -> bool {
    // SAFETY: cfget*speed read valid termios structs.
    let speeds = unsafe {
        libc::cfgetispeed(a) == libc::cfgetispeed(b) && libc::cfgetospeed(a) == libc::cfgetospeed(b)
    };
    a.c_iflag == b.c_iflag
        && a.c_oflag == b.c_oflag
        && a.c_cflag == b.c_cflag
        && a.c_lflag == b.c_lflag
        && a.c_cc == b.c_cc
        && speeds
}

/// Raw mode (cfmakeraw) at 2400 baud, so the line discipline neither echoes nor translates.
fn set_raw(fd: RawFd) -> Result<(), LinkError> {
    let mut t = std::mem::MaybeUninit::<libc::termios>::uninit();
    // SAFETY: tcgetattr initialises t on success; cfmakeraw / cfset*speed modify it in place.
    unsafe {
        if libc::tcgetattr(fd, t.as_mut_ptr()) != 0 {
            return Err(os_err("tcgetattr pty slave"));
        }
        let mut t = t.assume_init();
        libc::cfmakeraw(&mut t);
        libc::cfsetispeed(&mut t, libc::B2400);
        libc::cfsetospeed(&mut t, libc::B2400);
        if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
            return Err(os_err("tcsetattr raw pty slave"));
        }
    }
    Ok(())
}

/// Whether `target` is what this program links to: a `/dev/pts/N` slave.
fn is_pty_slave_path(target: &Path) -> bool {
    target.strip_prefix("/dev/pts").is_ok_and(|n| {
        n.to_str()
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// Create `link` → `target`. An existing symlink is replaced only when it
/// points at a pty slave (one an earlier rcx-emu left); anything else at
/// `link` is refused, so `pty:LINK` never deletes a user's file or link.
fn publish_link(link: &Path, target: &Path) -> Result<(), LinkError> {
    let refuse = |why: String| {
        LinkError::io(
            format!("create link {}", link.display()),
            std::io::Error::new(std::io::ErrorKind::AlreadyExists, why),
        )
    };
    match std::fs::symlink_metadata(link) {
        Ok(m) if m.file_type().is_symlink() => {
            let old = std::fs::read_link(link)
                .map_err(|e| LinkError::io(format!("read old link {}", link.display()), e))?;
            if !is_pty_slave_path(&old) {
                return Err(refuse(format!(
                    "it is a symlink to {}, not one rcx-emu made (those point to /dev/pts/N); remove it or pick another path",
                    old.display()
                )));
            }
            std::fs::remove_file(link)
                .map_err(|e| LinkError::io(format!("replace old link {}", link.display()), e))?;
        }
        Ok(_) => {
            return Err(LinkError::io(
                format!("create link {}", link.display()),
                std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "exists and is not a symlink",
                ),
            ))
        }
        Err(_) => {}
    }
    std::os::unix::fs::symlink(target, link).map_err(|e| {
        LinkError::io(
            format!("symlink {} -> {}", link.display(), target.display()),
            e,
        )
    })
}

/// termios speed constant → baud; `0` for B0 or an unknown code (matches nothing).
pub fn speed_to_baud(speed: libc::speed_t) -> u32 {
    const TABLE: [(libc::speed_t, u32); 16] = [
        (libc::B50, 50),
        (libc::B75, 75),
        (libc::B110, 110),
        (libc::B150, 150),
        (libc::B300, 300),
        (libc::B600, 600),
        (libc::B1200, 1200),
        (libc::B1800, 1800),
        (libc::B2400, 2400),
        (libc::B4800, 4800),
        (libc::B9600, 9600),
        (libc::B19200, 19200),
        (libc::B38400, 38400),
        (libc::B57600, 57600),
        (libc::B115200, 115_200),
        (libc::B230400, 230_400),
    ];
    TABLE
        .iter()
        .find(|(s, _)| *s == speed)
        .map_or(0, |(_, b)| *b)
}
