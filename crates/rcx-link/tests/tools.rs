//! The unmodified Debian tools against the link, with a scripted brick that
//! answers alive: nqc's ping, firmdl3's echo-dependent tower wake-up, and
//! nqc through a socat bridge into a TCP room.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use common::FakeBrick;
use rcx_link::transport::{PtyTransport, TcpRoom, Transport};
use rcx_link::{run, RunOptions, RunSummary, Speed};
use test_support::{skip, which};

/// The tools run one at a time: a pty cannot tell which baud a chunk was
/// written at, only the baud when it is read, so a test that counts
/// baud mismatches needs the reader to keep up with the tool.
static ONE_TOOL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_tool() -> std::sync::MutexGuard<'static, ()> {
    ONE_TOOL.lock().unwrap_or_else(|e| e.into_inner())
}

fn tmpdir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "rcx-link-tools-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir
}

/// Run the session in a thread until `stop` is set.
fn serve(
    mut transport: Box<dyn Transport + Send>,
    echo: bool,
    stop: Arc<AtomicBool>,
) -> JoinHandle<RunSummary> {
    std::thread::spawn(move || {
        let mut brick = FakeBrick::new();
        let opts = RunOptions {
            speed: Speed::Times(1.0),
            echo,
            stop: Some(stop),
            ..RunOptions::default()
        };
        run(&mut brick, transport.as_mut(), opts).expect("session")
    })
}

/// Run a tool with a deadline; kill it if it overruns.
fn tool(cmd: &mut Command, deadline: Duration) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn tool");
    let t0 = Instant::now();
    loop {
        if let Some(_status) = child.try_wait().expect("wait") {
            return child.wait_with_output().expect("output");
        }
        if t0.elapsed() > deadline {
            let _ = child.kill();
            return child.wait_with_output().expect("output");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn pty_with_link(dir: &Path) -> (Box<dyn Transport + Send>, PathBuf) {
    let link = dir.join("rcx");
    let pty = PtyTransport::open(Some(&link)).expect("pty");
    (Box::new(pty), link)
}

#[test]
fn nqc_ping_over_the_pty() {
    let _one = one_tool();
    let Some(nqc) = which("nqc") else {
        return skip("nqc not installed");
    };
    let dir = tmpdir();
    let (pty, link) = pty_with_link(&dir);
    let stop = Arc::new(AtomicBool::new(false));
    let server = serve(pty, true, stop.clone());
    let out = tool(
        Command::new(&nqc)
            .arg(format!("-S{}", link.display()))
            .args(["-raw", "10"]),
        Duration::from_secs(20),
    );
    // A second invocation after the hang-up: the same link keeps working.
    let again = tool(
        Command::new(&nqc)
            .arg(format!("-S{}", link.display()))
            .args(["-raw", "10"]),
        Duration::from_secs(20),
    );
    stop.store(true, Ordering::Relaxed);
    let summary = server.join().expect("server");
    assert_eq!(
        out.status.code(),
        Some(0),
        "nqc: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        again.status.code(),
        Some(0),
        "second nqc: {}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(summary.host_bytes, 28, "2 × (ping + raw 0x18)");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn firmdl3_wake_up_needs_the_echo() {
    let _one = one_tool();
    let Some(firmdl3) = which("firmdl3") else {
        return skip("firmdl3 not installed");
    };
    let Some(image) = test_support::brickos_srec() else {
        return;
    };
    // Echo on: the wake-up passes, the 4800 alive gets no answer (the brick is at
    // 2400: framing errors), the 2400 alive is answered, delete firmware is not.
    let dir = tmpdir();
    let (pty, link) = pty_with_link(&dir);
    let stop = Arc::new(AtomicBool::new(false));
    let server = serve(pty, true, stop.clone());
    let out = tool(
        Command::new(&firmdl3)
            .arg(format!("--tty={}", link.display()))
            .arg(image),
        Duration::from_secs(60),
    );
    stop.store(true, Ordering::Relaxed);
    let summary = server.join().expect("server");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("delete firmware failed"),
        "past the wake-up and the alive check: {err}"
    );
    assert!(
        summary.mismatches >= 3,
        "4800-baud alive probes are framing errors at 2400: {summary:?}"
    );

    // Echo off (USB-tower behaviour): firmdl3 reports the tower as dead.
    let (pty, link) = pty_with_link(&dir);
    let stop = Arc::new(AtomicBool::new(false));
    let server = serve(pty, false, stop.clone());
    let out = tool(
        Command::new(&firmdl3)
            .arg(format!("--tty={}", link.display()))
            .arg(image),
        Duration::from_secs(60),
    );
    stop.store(true, Ordering::Relaxed);
    server.join().expect("server");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("tower not responding"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn nqc_through_socat_into_a_tcp_room() {
    let _one = one_tool();
    let (Some(nqc), Some(socat)) = (which("nqc"), which("socat")) else {
        return skip("nqc or socat not installed");
    };
    let dir = tmpdir();
    let room = TcpRoom::bind("127.0.0.1:0").expect("bind");
    let port = room.local_addr().port();
    let stop = Arc::new(AtomicBool::new(false));
    let server = serve(Box::new(room), true, stop.clone());
    let link = dir.join("bridge");
    let mut bridge = Command::new(&socat)
        .arg(format!("PTY,link={},raw,echo=0", link.display()))
        .arg(format!("TCP:127.0.0.1:{port}"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("socat");
    let t0 = Instant::now();
    while !link.exists() && t0.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = tool(
        Command::new(&nqc)
            .arg(format!("-S{}", link.display()))
            .args(["-raw", "10"]),
        Duration::from_secs(20),
    );
    let _ = bridge.kill();
    let _ = bridge.wait();
    stop.store(true, Ordering::Relaxed);
    server.join().expect("server");
    assert_eq!(
        out.status.code(),
        Some(0),
        "nqc via socat: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}
