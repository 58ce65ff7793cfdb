//! Helpers for the tests that drive the unmodified Debian tools (`nqc`,
//! `firmdl3`, `dll`) against the release `rcx-emu` binary over its pty.
//!
//! `cargo test --workspace --release` builds that binary first (rcx-emu has
//! integration tests); running only these tests (`--test tools_nqc`) uses
//! whatever `target/release/rcx-emu` is there: `cargo build --release -p
//! rcx-emu` first.
//!
//! Every child gets a deadline and is killed on drop; each test takes
//! [`serial`] so that only one emulator at `--speed max` burns a core at a
//! time (firmdl3 gives up on a reply more than ~50 ms late).

#![allow(dead_code)]

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub use rcx_suite::{skip, which, BRICKOS_SREC};

/// The ROM's answer to get versions without firmware: ROM 3.1, firmware 0.0.
pub const ROM_VERSIONS: &str = "00 03 00 01 00 00 00 00";

static SERIAL: Mutex<()> = Mutex::new(());

/// One tool test at a time within a test binary.
pub fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The optimised `rcx-emu` next to this test executable
/// (`target/release/deps/tools_x-…` → `target/release/rcx-emu`), or the one
/// `RCX_EMU` names, or why not.
pub fn emu_binary() -> Result<PathBuf, String> {
    if let Some(bin) = std::env::var_os("RCX_EMU") {
        // An explicit binary (e.g. one built from a clean checkout for blessing).
        return Ok(PathBuf::from(bin));
    }
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let deps = exe.parent().ok_or("test executable has no directory")?;
    let profile = deps
        .parent()
        .ok_or("test executable not in target/PROFILE/deps")?;
    if profile.file_name().and_then(|n| n.to_str()) != Some("release") {
        return Err(format!(
            "tool tests need the optimised emulator: run `cargo test --release` (this is {})",
            profile.display()
        ));
    }
    let bin = profile.join("rcx-emu");
    if bin.is_file() {
        Ok(bin)
    } else {
        Err(format!(
            "{} is missing: `cargo test --workspace --release` builds it",
            bin.display()
        ))
    }
}

/// What a test needs; `None` after printing SKIPPED (a failure under CI).
pub fn require(tools: &[&str], files: &[&str]) -> Option<PathBuf> {
    let emu = match emu_binary() {
        Ok(p) => p,
        Err(why) => {
            skip(&why);
            return None;
        }
    };
    for t in tools {
        if which(t).is_none() {
            skip(&format!(
                "{t} is not installed (Debian packages nqc, brickos, socat)"
            ));
            return None;
        }
    }
    for f in files {
        if !Path::new(f).exists() {
            skip(&format!("{f} is missing (Debian package brickos)"));
            return None;
        }
    }
    Some(emu)
}

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// A fresh directory named after the test.
    pub fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("rcx-tools-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    /// A path inside it.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("RCX_KEEP_TMP").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A running emulator with its IR pty at [`Emu::link`]; killed on drop.
pub struct Emu {
    child: Option<Child>,
    /// The pty symlink the tools open.
    pub link: PathBuf,
    out: PathBuf,
    err: PathBuf,
}

/// How an emulator run ended.
pub struct EmuExit {
    pub status: Option<ExitStatus>,
    pub stdout: String,
    pub stderr: String,
}

impl Emu {
    /// Start `rcx-emu --ir pty:DIR/rcx ARGS…` and wait for the link.
    pub fn start(emu: &Path, dir: &TempDir, args: &[&str]) -> Emu {
        let link = dir.join("rcx");
        let ir = format!("pty:{}", link.display());
        Emu::start_ir(emu, dir, &ir, args, &link)
    }

    /// Start `rcx-emu --ir IR ARGS…` and wait until `ready` exists.
    pub fn start_ir(emu: &Path, dir: &TempDir, ir: &str, args: &[&str], ready: &Path) -> Emu {
        let out = dir.join("emu.stdout");
        let err = dir.join("emu.stderr");
        let child = Command::new(emu)
            .args(["--ir", ir])
            .args(args)
            .stdin(Stdio::null())
            .stdout(File::create(&out).expect("emu stdout file"))
            .stderr(File::create(&err).expect("emu stderr file"))
            .spawn()
            .expect("spawn rcx-emu");
        let mut emu = Emu {
            child: Some(child),
            link: ready.to_path_buf(),
            out,
            err,
        };
        let deadline = Instant::now() + Duration::from_secs(10);
        while !emu.link.exists() {
            if Instant::now() > deadline || !emu.running() {
                let exit = emu.stop();
                panic!("rcx-emu did not get ready: {}", exit.stderr);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        emu
    }

    /// `-S…` / `--tty=…` value for the tools.
    pub fn tty(&self) -> String {
        self.link.display().to_string()
    }

    /// Whether the emulator is still running.
    pub fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    }

    /// Press On-Off for 100 ms at the brick's current state (SIGUSR1).
    pub fn press_on_off(&self) {
        if let Some(child) = &self.child {
            let ok = Command::new("kill")
                .args(["-USR1", &child.id().to_string()])
                .status()
                .is_ok_and(|s| s.success());
            assert!(ok, "kill -USR1 rcx-emu");
        }
    }

    /// What the emulator has logged so far.
    pub fn stderr_now(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// SIGTERM (a clean stop: events flushed, LCD printed), SIGKILL after 10 s.
    pub fn stop(&mut self) -> EmuExit {
        let mut status = None;
        if let Some(mut child) = self.child.take() {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            status = wait_deadline(&mut child, Duration::from_secs(10));
        }
        EmuExit {
            status,
            stdout: std::fs::read_to_string(&self.out).unwrap_or_default(),
            stderr: std::fs::read_to_string(&self.err).unwrap_or_default(),
        }
    }

    /// [`Emu::stop`], asserting that rcx-emu exited with success.
    pub fn stop_clean(&mut self) -> EmuExit {
        let exit = self.stop();
        assert!(
            exit.status.is_some_and(|s| s.success()),
            "rcx-emu: {}",
            exit.stderr
        );
        exit
    }
}

impl Drop for Emu {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Wait for `child` up to `limit`; kill it after that (then `None`).
fn wait_deadline(child: &mut Child, limit: Duration) -> Option<ExitStatus> {
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(s)) => return Some(s),
            Ok(None) if t0.elapsed() < limit => std::thread::sleep(Duration::from_millis(5)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    }
}

/// A finished tool run.
#[derive(Debug)]
pub struct ToolRun {
    /// Exit code; `None` if killed (deadline or signal).
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub wall: Duration,
}

impl ToolRun {
    /// stdout and stderr together, for messages.
    pub fn text(&self) -> String {
        format!("{}{}", self.stdout, self.stderr)
    }
}

/// A tool started in the background (so a test can kill it mid-way).
pub struct ToolChild {
    child: Option<Child>,
    out: PathBuf,
    err: PathBuf,
    started: Instant,
}

impl ToolChild {
    /// Start `program ARGS…` with its output going to files in `dir`.
    pub fn spawn(dir: &TempDir, program: &str, args: &[&str]) -> ToolChild {
        let stem = format!(
            "{program}-{}",
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos())
        );
        let out = dir.join(&format!("{stem}.stdout"));
        let err = dir.join(&format!("{stem}.stderr"));
        let child = Command::new(program)
            .args(args)
            .current_dir(&dir.0)
            .stdin(Stdio::null())
            .stdout(File::create(&out).expect("tool stdout file"))
            .stderr(File::create(&err).expect("tool stderr file"))
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {program}: {e}"));
        ToolChild {
            child: Some(child),
            out,
            err,
            started: Instant::now(),
        }
    }

    /// What the tool has written to stderr so far.
    pub fn stderr_now(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Wait until stderr contains `needle` (true) or `limit` passes / the tool exits (false).
    pub fn wait_for_stderr(&mut self, needle: &str, limit: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < limit {
            if self.stderr_now().contains(needle) {
                return true;
            }
            if let Some(c) = self.child.as_mut() {
                if !matches!(c.try_wait(), Ok(None)) {
                    return self.stderr_now().contains(needle);
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        false
    }

    /// SIGKILL now, as a user's Ctrl-C would cut it off mid-transfer.
    pub fn kill(&mut self) -> ToolRun {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
        }
        self.finish(Duration::from_secs(5))
    }

    /// Wait up to `limit` for the exit (killed after it).
    pub fn finish(&mut self, limit: Duration) -> ToolRun {
        let code = match self.child.take() {
            Some(mut c) => wait_deadline(&mut c, limit).and_then(|s| s.code()),
            None => None,
        };
        ToolRun {
            code,
            stdout: std::fs::read_to_string(&self.out).unwrap_or_default(),
            stderr: std::fs::read_to_string(&self.err).unwrap_or_default(),
            wall: self.started.elapsed(),
        }
    }
}

impl Drop for ToolChild {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Run a tool to completion within `limit`.
pub fn tool(dir: &TempDir, program: &str, args: &[&str], limit: Duration) -> ToolRun {
    ToolChild::spawn(dir, program, args).finish(limit)
}

/// Motor A changes as (state, mode, duty).
pub fn motor_a(events: &[serde_json::Value]) -> Vec<(u64, String, u64)> {
    events
        .iter()
        .filter(|e| e["kind"] == "motor" && e["port"] == "A")
        .map(|e| {
            (
                e["state"].as_u64().unwrap_or(0),
                e["mode"].as_str().unwrap_or("").to_string(),
                e["duty"].as_u64().unwrap_or(0),
            )
        })
        .collect()
}

/// Download brickOS with `firmdl3` (fast mode) over the pty `tty`
/// (`--tty=…`) and assert that it succeeded; `what` names the step in the
/// failure message.
pub fn firmdl3_brickos(dir: &TempDir, tty: &str, what: &str) {
    let run = tool(
        dir,
        "firmdl3",
        &[tty, BRICKOS_SREC],
        Duration::from_secs(150),
    );
    assert_eq!(run.code, Some(0), "{what}: {}", run.text());
}

/// Build `tests/data/brickos/NAME.c` into `NAME.lx` in `dir` with the
/// installed brickOS kit (gcc-h8300-hms); `None` after a skip.
pub fn build_lx(dir: &TempDir, name: &str) -> Option<PathBuf> {
    if which("h8300-hms-gcc").is_none() || !Path::new("/usr/lib/brickos/Makefile.user").exists() {
        skip("gcc-h8300-hms or the brickos kit is not installed: cannot build a .lx");
        return None;
    }
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/brickos");
    for f in [format!("{name}.c"), "Makefile".to_string()] {
        std::fs::copy(src.join(&f), dir.join(&f)).expect("copy brickOS program source");
    }
    let run = tool(
        dir,
        "make",
        &["NODEPS=1", &format!("{name}.lx")],
        Duration::from_secs(60),
    );
    assert_eq!(run.code, Some(0), "building {name}.lx: {}", run.text());
    Some(dir.join(&format!("{name}.lx")))
}

/// JSON Lines of an `--events` file, parsed.
pub fn read_events(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Run `rcx-emu ARGS…` (a tool subcommand or a `--for` run) within `limit`.
pub fn emu_run(emu: &Path, dir: &TempDir, args: &[&str], limit: Duration) -> ToolRun {
    tool(dir, emu.to_str().expect("UTF-8 emulator path"), args, limit)
}

/// The LCD text brickOS shows when loaded directly (no IR download): the
/// reference the downloaded brickOS must match.
pub fn direct_brickos_lcd(emu: &Path, dir: &TempDir) -> String {
    let out = emu_run(
        emu,
        dir,
        &["--firmware", BRICKOS_SREC, "--for", "2s", "--print-lcd"],
        Duration::from_secs(60),
    );
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    out.stdout.trim_end().to_string()
}

/// `rcx-emu replay FILE ARGS…` twice: both must pass and print the same.
pub fn replay_twice(emu: &Path, dir: &TempDir, capture: &Path, args: &[&str]) -> String {
    let mut all = vec!["replay", capture.to_str().expect("UTF-8 capture path")];
    all.extend_from_slice(args);
    let mut outputs = Vec::new();
    for _ in 0..2 {
        let out = emu_run(emu, dir, &all, Duration::from_secs(120));
        assert_eq!(
            out.code,
            Some(0),
            "replay of {} failed: {}",
            capture.display(),
            out.text()
        );
        outputs.push(out.stdout);
    }
    assert_eq!(outputs[0], outputs[1], "replay is deterministic");
    outputs.remove(0)
}
