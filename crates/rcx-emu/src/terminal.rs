//! The interactive terminal while a brick runs on an IR link: the LCD as one
//! status line that is redrawn when it changes, the download progress beside
//! it, and keys that press the brick's buttons.
//!
//! Keys: `o` On-Off, `r` Run, `v` View, `p` Prgm (each a 100 ms press at the
//! brick's current state), `q` quit. Ctrl-C still stops the emulator: the
//! terminal is switched out of line mode and echo, not into full raw mode.
//!
//! Started in the background of an interactive shell (`rcx-emu … &`), it
//! neither reads keys nor touches the terminal's settings nor draws the
//! status line until it is brought to the foreground (`fg`).

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rcx::Button;

use crate::session::{Command, Commands, Flow, Frontend, View, CLICK_HOLD};
use crate::Failure;

/// Set by the logger whenever it wrote a line (which cleared the status
/// line), so the next update redraws it.
pub static LOG_WRITTEN: AtomicBool = AtomicBool::new(false);

/// How often the status line is rebuilt (wall time).
const REDRAW_EVERY: Duration = Duration::from_millis(20);
/// How long the key reader waits for a key before checking the foreground again.
const KEY_POLL_MS: i32 = 100;

/// The button a key presses, if any.
pub fn button_for_key(key: u8) -> Option<Button> {
    match key.to_ascii_lowercase() {
        b'o' => Some(Button::OnOff),
        b'r' => Some(Button::Run),
        b'v' => Some(Button::View),
        b'p' => Some(Button::Prgm),
        _ => None,
    }
}

/// The status line: LCD text, then the download progress when there is one,
/// cut to `width` characters (so it never wraps) when a width is known.
pub fn status_line(lcd: &str, progress: Option<&str>, width: Option<usize>) -> String {
    let line = match progress {
        Some(p) => format!("LCD {lcd}  |  {p}"),
        None => format!("LCD {lcd}  |  keys: o On-Off, r Run, v View, p Prgm, q quit"),
    };
    match width {
        // One column spare: a line that fills the last column wraps on some terminals.
        Some(w) if line.chars().count() >= w => line.chars().take(w.saturating_sub(1)).collect(),
        _ => line,
    }
}

/// True when this process is in the foreground process group of the
/// terminal on `fd`.
fn in_foreground(fd: i32) -> bool {
    // SAFETY: plain queries on a file descriptor and our own process.
    unsafe {
        let pgrp = libc::tcgetpgrp(fd);
        pgrp >= 0 && pgrp == libc::getpgrp()
    }
}

/// Columns of the terminal on `fd`, if it says.
fn columns(fd: i32) -> Option<usize> {
    // SAFETY: TIOCGWINSZ fills a winsize we own.
    unsafe {
        let mut ws: libc::winsize = std::mem::zeroed();
        (libc::ioctl(fd, libc::TIOCGWINSZ, &mut ws) == 0 && ws.ws_col > 0)
            .then_some(usize::from(ws.ws_col))
    }
}

/// Switch stdin to character mode without echo (keeping signals); returns
/// the settings to restore.
fn character_mode(fd: i32) -> Option<libc::termios> {
    // SAFETY: tcgetattr/tcsetattr on stdin with a zeroed termios it fills in.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(fd, &mut t) != 0 {
            return None;
        }
        let saved = t;
        t.c_lflag &= !(libc::ICANON | libc::ECHO);
        t.c_cc[libc::VMIN] = 1;
        t.c_cc[libc::VTIME] = 0;
        if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
            return None;
        }
        Some(saved)
    }
}

fn restore(fd: i32, t: &libc::termios) {
    // SAFETY: restores settings read from the same fd by tcgetattr.
    unsafe {
        libc::tcsetattr(fd, libc::TCSANOW, t);
    }
}

/// Read keys while in the foreground and turn them into commands.
fn read_keys(commands: Commands) {
    let fd = libc::STDIN_FILENO;
    loop {
        if !in_foreground(fd) {
            std::thread::sleep(Duration::from_millis(KEY_POLL_MS as u64));
            continue;
        }
        let mut pfd = libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: poll on one pollfd we own.
        let ready = unsafe { libc::poll(&mut pfd, 1, KEY_POLL_MS) };
        if ready <= 0 || !in_foreground(fd) {
            continue;
        }
        let mut byte = [0u8];
        // SAFETY: read one byte into our buffer.
        let n = unsafe { libc::read(fd, byte.as_mut_ptr().cast(), 1) };
        if n != 1 {
            return;
        }
        let command = match byte[0] {
            b'q' | b'Q' => Command::Quit,
            key => match button_for_key(key) {
                Some(button) => {
                    log::info!("key {:?}: pressing {}", key as char, button.name());
                    Command::Click(button, CLICK_HOLD)
                }
                None => continue,
            },
        };
        if !commands.send(command) {
            return;
        }
    }
}

/// The interactive front end. Only built when stderr is a terminal.
pub struct Terminal {
    keys: bool,
    saved: Option<libc::termios>,
    shown: String,
    last_draw: Option<Instant>,
}

impl Terminal {
    /// A terminal front end, or `None` when not attached to one. `keys` is
    /// false when stdin carries the IR bytes (`--ir stdio`).
    pub fn open(keys: bool, commands: Commands) -> Option<Terminal> {
        if !std::io::stderr().is_terminal() {
            return None;
        }
        let keys = keys && std::io::stdin().is_terminal();
        if keys {
            std::thread::spawn(move || read_keys(commands));
        }
        Some(Terminal {
            keys,
            saved: None,
            shown: String::new(),
            last_draw: None,
        })
    }

    fn foreground(&self) -> bool {
        in_foreground(libc::STDERR_FILENO)
    }
}

impl Frontend for Terminal {
    fn watched(&self) -> bool {
        true
    }

    fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure> {
        let logged = LOG_WRITTEN.load(Ordering::Relaxed);
        if !logged && self.last_draw.is_some_and(|t| t.elapsed() < REDRAW_EVERY) {
            return Ok(Flow::Go);
        }
        self.last_draw = Some(Instant::now());
        if !self.foreground() {
            return Ok(Flow::Go);
        }
        if self.keys && self.saved.is_none() {
            self.saved = character_mode(libc::STDIN_FILENO);
        }
        let progress = view.progress.kind.map(|_| view.progress.status_line());
        let line = status_line(
            &view.rcx.lcd_text(),
            progress.as_deref(),
            columns(libc::STDERR_FILENO),
        );
        if line != self.shown || LOG_WRITTEN.swap(false, Ordering::Relaxed) {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[K{line}");
            let _ = err.flush();
            self.shown = line;
        }
        Ok(Flow::Go)
    }
}

impl Drop for Terminal {
    fn drop(&mut self) {
        if let Some(t) = self.saved.take() {
            restore(libc::STDIN_FILENO, &t);
        }
        if !self.shown.is_empty() {
            eprintln!();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_map_to_buttons() {
        assert_eq!(button_for_key(b'o'), Some(Button::OnOff));
        assert_eq!(button_for_key(b'R'), Some(Button::Run));
        assert_eq!(button_for_key(b'v'), Some(Button::View));
        assert_eq!(button_for_key(b'p'), Some(Button::Prgm));
        assert_eq!(button_for_key(b'x'), None);
    }

    #[test]
    fn status_line_shows_progress_and_fits_the_width() {
        assert!(status_line("[ 0000 ]", None, None).contains("o On-Off"));
        let l = status_line("[ 0000 ]", Some("firmware: 400 bytes in 2 blocks"), None);
        assert_eq!(l, "LCD [ 0000 ]  |  firmware: 400 bytes in 2 blocks");
        let long =
            "brickOS program: 330 bytes of 330 in 2 blocks, 2310 B/s emulated, 9000 B/s wall, done";
        let l = status_line("[ 0000 ] [0] man-body", Some(long), Some(80));
        assert_eq!(l.chars().count(), 79);
        assert!(l.starts_with("LCD [ 0000 ]"));
        assert_eq!(
            status_line("x", None, Some(200)).chars().count(),
            55,
            "short lines stay whole"
        );
    }
}
