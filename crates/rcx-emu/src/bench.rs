//! `rcx-emu bench`: whole-system benchmarks in emulated states per second
//! and × real time, each also as CPU time of the emulating thread (the
//! figure that stays comparable on a loaded machine).
//!
//! `RCX_EMU_BENCH=cpu,brickos` runs only the rows whose ids are listed
//! ([`ROWS`]); profilers use it to time one row. `RCX_EMU_BENCH_EXE=PATH`
//! runs another build as the child of the `pty` and `talk` rows (before and
//! after a change, measured by the same bench). `lego` needs `RCX_FIRMWARE`.
//! With the `jit` feature, `RCX_EMU_JIT_STATS=1` prints each row's JIT
//! counts and `RCX_EMU_JIT_HOT=N` compiles a block on its Nth visit instead
//! of the default (for measuring the threshold).

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rcx::{Button, Config, Rcx};
use rcx_link::packet::{encode_lnp, encode_slow, parse, Dir, Framing, Packet};

use crate::Failure;

/// Every row's id, in the order `rcx-emu bench` runs them.
pub const ROWS: [&str; 9] = [
    "idle",
    "busy",
    "cpu",
    "open",
    "brickos",
    "brickos-user",
    "lego",
    "pty",
    "talk",
];

/// The busy bench test ROM (crates/rcx/tests/asm/bench.s): 1 ms FRT
/// interrupt with motor PWM, A/D scans, continuous SCI traffic, and a main
/// loop that never sleeps.
pub const BENCH_ROM: &[u8] = rcx::bench_roms::BUSY;
/// The idle bench test ROM (bench-idle.s): the same interrupt load, main loop
/// sleeping between interrupts as brickOS's idle task does.
pub const BENCH_IDLE_ROM: &[u8] = rcx::bench_roms::IDLE;

/// Debian's brickOS image, benchmarked when installed.
const BRICKOS: &str = "/usr/lib/brickos/brickOS.srec";

/// States per second of the emulated chip (φ = 16 MHz).
const STATES_PER_SECOND: f64 = rcx_link::STATES_PER_SECOND as f64;

/// One benchmark's result.
#[derive(Clone, Copy, Debug)]
pub struct BenchResult {
    /// Emulated states run.
    pub states: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// CPU seconds of the emulating thread.
    pub cpu_seconds: f64,
}

impl BenchResult {
    /// Emulated states per wall second.
    pub fn states_per_second(&self) -> f64 {
        self.states as f64 / self.seconds.max(1e-9)
    }

    /// Emulated time over wall time.
    pub fn times_real_time(&self) -> f64 {
        self.states_per_second() / STATES_PER_SECOND
    }

    /// Emulated time over the thread's CPU time.
    pub fn times_real_time_cpu(&self) -> f64 {
        self.states as f64 / self.cpu_seconds.max(1e-9) / STATES_PER_SECOND
    }
}

/// CPU time of the calling thread.
fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// A wall clock and a thread CPU clock started together.
struct Timer {
    wall: Instant,
    cpu: Duration,
}

impl Timer {
    fn start() -> Self {
        Timer {
            wall: Instant::now(),
            cpu: thread_cpu_time(),
        }
    }

    fn result(&self, states: u64) -> BenchResult {
        BenchResult {
            states,
            seconds: self.wall.elapsed().as_secs_f64(),
            cpu_seconds: (thread_cpu_time().saturating_sub(self.cpu)).as_secs_f64(),
        }
    }
}

/// Run `brick` from now for `states` in 10 ms slices (as the CLI's run loop
/// does), draining events and IR frames; returns the timing and the number
/// of events.
fn time_run(brick: &mut Rcx, states: u64) -> (BenchResult, usize) {
    #[cfg(feature = "jit")]
    if let Some(n) = std::env::var("RCX_EMU_JIT_HOT")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        brick.mcu_mut().jit_mut().set_threshold(n);
    }
    let t0 = brick.now();
    let end = t0 + states;
    let slice = 10 * crate::cli::STATES_PER_MS;
    let timer = Timer::start();
    let mut events = 0;
    while brick.now() < end {
        brick.run_to(end.min(brick.now() + slice));
        events += brick.drain_events().len();
        brick.take_ir_tx();
    }
    let r = timer.result(brick.now() - t0);
    #[cfg(feature = "jit")]
    if std::env::var_os("RCX_EMU_JIT_STATS").is_some() {
        eprintln!("  JIT: {:?}", brick.mcu().jit_stats());
    }
    (r, events)
}

/// Run `rom` for `states` and time it; also returns the number of events seen.
pub fn bench_rom(
    rom: &[u8],
    states: u64,
    switch_on: bool,
) -> Result<(BenchResult, usize), Failure> {
    let mut brick = Rcx::with_config(Some(rom), Config { switch_on })?;
    Ok(time_run(&mut brick, states))
}

/// Inner-loop passes per outer pass of [`cpu_loop_rom`].
const CPU_LOOP_INNER: u16 = 0xFFFF;

/// A CPU-bound ROM: a seven-instruction loop from on-chip ROM with its data
/// byte in on-chip RAM, `outer` × 65535 passes of 20 states, then a write
/// to the motor latch (0xF000), then SLEEP. The same program as
/// `scripts/cpu-loop.s`, which the brickEmu side-by-side runs:
///
/// ```text
///       mov.w #0xFF7E,r7   inner: mov.b @r1,r0l          subs #1,r4
///       mov.w #0xFE00,r1          add.b r0l,r2l          mov.w r4,r4
///       mov.w #outer,r4           mov.b r2l,@r1          bne outer
/// outer: mov.w #0xFFFF,r5         inc r3l                mov.b #0x55,r0l
///                                 subs #1,r5             mov.b r0l,@0xF000:16
///                                 mov.w r5,r5      done: sleep
///                                 bne inner              bra done
/// ```
pub fn cpu_loop_rom(outer: u16) -> Vec<u8> {
    let words: [u16; 23] = [
        0x7907,
        0xFF7E, // mov.w #0xFF7E,r7
        0x7901,
        0xFE00, // mov.w #0xFE00,r1
        0x7904,
        outer, // mov.w #outer,r4
        0x7905,
        CPU_LOOP_INNER, // outer: mov.w #0xFFFF,r5
        0x6818,         // inner: mov.b @r1,r0l
        0x088A,         // add.b r0l,r2l
        0x689A,         // mov.b r2l,@r1
        0x0A0B,         // inc r3l
        0x1B05,         // subs #1,r5
        0x0D55,         // mov.w r5,r5
        0x46F2,         // bne inner
        0x1B04,         // subs #1,r4
        0x0D44,         // mov.w r4,r4
        0x46E8,         // bne outer
        0xF855,         // mov.b #0x55,r0l
        0x6A88,
        0xF000, // mov.b r0l,@0xF000:16
        0x0180, // sleep
        0x40FC, // done: bra done
    ];
    let mut rom = vec![0u8; rcx::image::ROM_SIZE];
    rom[0..2].copy_from_slice(&0x0100u16.to_be_bytes());
    for (i, w) in words.iter().enumerate() {
        rom[0x100 + 2 * i..0x102 + 2 * i].copy_from_slice(&w.to_be_bytes());
    }
    rom
}

/// Whether row `id` is selected by `RCX_EMU_BENCH` (all when unset).
fn selected(id: &str) -> bool {
    selected_in(std::env::var("RCX_EMU_BENCH").ok().as_deref(), id)
}

/// Whether row `id` is in the comma-separated `list` (every row without one).
fn selected_in(list: Option<&str>, id: &str) -> bool {
    list.is_none_or(|l| l.split(',').any(|s| s.trim() == id))
}

/// `rcx-emu bench`.
pub fn run(states: u64) -> Result<(), Failure> {
    let cpu_rom = cpu_loop_rom(cpu_loop_outer(states));
    let rows: [(&str, &str, &[u8]); 3] = [
        (
            "idle",
            "bench-idle ROM (1 ms FRT, A/D scan, SCI; main loop sleeps)",
            BENCH_IDLE_ROM,
        ),
        (
            "busy",
            "bench ROM, never sleeps (1 ms FRT, A/D scan, SCI; main loop busy)",
            BENCH_ROM,
        ),
        (
            "cpu",
            "CPU-bound loop ROM (7 instructions from on-chip ROM, data in on-chip RAM)",
            &cpu_rom,
        ),
    ];
    if let Ok(list) = std::env::var("RCX_EMU_BENCH") {
        for id in list.split(',').map(str::trim) {
            if !ROWS.contains(&id) {
                crate::stdout_text(&format!(
                    "RCX_EMU_BENCH: no row `{id}` (rows: {})\n",
                    ROWS.join(", ")
                ))?;
            }
        }
    }
    for (id, name, rom) in rows {
        if selected(id) {
            let (r, events) = bench_rom(rom, states, true)?;
            print_row(name, &r, events, "")?;
        }
    }
    if selected("open") {
        match rcx::OPEN_ROM {
            Some(open) => {
                let (r, events) = bench_rom(&open[..], states, true)?;
                print_row("open ROM, switched on, idle", &r, events, "")?;
            }
            None => crate::stdout_text("open ROM idle: skipped (this build embeds no open ROM)\n")?,
        }
    }
    let brickos = std::path::Path::new(BRICKOS).exists();
    if selected("brickos") {
        if brickos {
            let (r, events) = bench_brickos(states)?;
            print_row("brickOS 0.9.0 on the open ROM, idle", &r, events, "")?;
        } else {
            crate::stdout_text(&format!(
                "brickOS idle: skipped ({BRICKOS} is not installed: apt install brickos)\n"
            ))?;
        }
    }
    if selected("brickos-user") {
        let name = "brickOS 0.9.0 running a CPU-bound user program (tests/data/brickos/busy.c, downloaded by replaying a recorded dll session)";
        if brickos {
            match bench_brickos_user(states) {
                Ok((r, events)) => print_row(name, &r, events, "")?,
                Err(why) => crate::stdout_text(&format!("{name}: failed ({why})\n"))?,
            }
        } else {
            crate::stdout_text(&format!(
                "brickOS user program: skipped ({BRICKOS} is not installed: apt install brickos)\n"
            ))?;
        }
    }
    if selected("lego") {
        bench_lego(states)?;
    }
    if selected("pty") {
        if brickos {
            bench_real_time()?;
        } else {
            crate::stdout_text("brickOS at --speed 1: skipped (brickOS is not installed)\n")?;
        }
    }
    if selected("talk") {
        bench_talk(brickos)?;
    }
    Ok(())
}

/// Outer passes of the CPU-bound loop that fit in `states` (at least 1).
fn cpu_loop_outer(states: u64) -> u16 {
    let per_outer = u64::from(CPU_LOOP_INNER) * 20;
    (states / per_outer).clamp(1, u64::from(u16::MAX)) as u16
}

/// One row: states, wall seconds, M states/s, × real time, CPU seconds and
/// × real time per CPU second, the events seen and `extra` (", …" or "").
fn print_row(name: &str, r: &BenchResult, events: usize, extra: &str) -> Result<(), Failure> {
    crate::stdout_text(&format!(
        "{name}: {} states in {:.3} s = {:.1} M states/s = {:.1}x real time; CPU {:.3} s = {:.1}x real time ({events} events{extra})\n",
        r.states,
        r.seconds,
        r.states_per_second() / 1e6,
        r.times_real_time(),
        r.cpu_seconds,
        r.times_real_time_cpu(),
    ))
}

/// brickOS loaded directly on the embedded open ROM, run for `states` after it started.
fn bench_brickos(states: u64) -> Result<(BenchResult, usize), Failure> {
    let image = rcx::image::load_firmware(std::path::Path::new(BRICKOS), None)?;
    let mut brick = Rcx::new(None)?;
    brick.load_firmware(&image)?;
    brick.drain_events();
    Ok(time_run(&mut brick, states))
}

/// Wall seconds of each real-time run.
const REAL_TIME_SECONDS: u64 = 10;

/// The cost of a brick at real time: this program run as a child with
/// brickOS at `--speed 1` for [`REAL_TIME_SECONDS`], with no link and with
/// an idle pty, measured as the child's CPU time over the wall time (start-up
/// included: a 1 ms run of the same command costs about 3 ms of CPU).
fn bench_real_time() -> Result<(), Failure> {
    let exe = child_exe()?;
    for (label, ir) in [("no link", "none"), ("idle pty", "pty")] {
        let before = children_cpu();
        let wall = Instant::now();
        let status = std::process::Command::new(&exe)
            .args(["--firmware", BRICKOS, "--speed", "1", "--ir", ir])
            .arg("--for")
            .arg(format!("{REAL_TIME_SECONDS}s"))
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .map_err(|e| Failure::new(format!("bench: cannot run {}: {e}", exe.display())))?;
        let wall = wall.elapsed().as_secs_f64();
        let cpu = (children_cpu().saturating_sub(before)).as_secs_f64();
        if !status.success() {
            crate::stdout_text(&format!(
                "brickOS at --speed 1, {label}: the run failed ({status})\n"
            ))?;
            continue;
        }
        crate::stdout_text(&format!(
            "brickOS at --speed 1, {label}: {cpu:.3} s CPU in {wall:.2} s = {:.2} % of a core\n",
            100.0 * cpu / wall.max(1e-9)
        ))?;
    }
    Ok(())
}

/// A millisecond of emulated time.
const MS: u64 = crate::cli::STATES_PER_MS;

/// The recorded `dll --tty=<PTY> busy.lx` session (no start) that downloads
/// `tests/data/brickos/busy.c` into brickOS (tests/data/captures/README.md).
const BUSY_CAPTURE: &str =
    include_str!("../../../tests/data/captures/dll-busy-no-start-on-brickos.jsonl");

/// A temporary folder for one row, removed with it.
struct BenchDir(PathBuf);

impl BenchDir {
    fn create(what: &str) -> Result<BenchDir, String> {
        let dir = std::env::temp_dir().join(format!("rcx-emu-bench-{}-{what}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        Ok(BenchDir(dir))
    }
}

impl Drop for BenchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// brickOS on the open ROM with `busy.c`'s program downloaded (the recorded
/// dll session replayed byte for byte: host bytes at their recorded states,
/// brick replies compared by value) and started with Run, timed for `states`
/// once its "busy" is on the LCD.
fn bench_brickos_user(states: u64) -> Result<(BenchResult, usize), String> {
    let image = rcx::image::load_firmware(Path::new(BRICKOS), None).map_err(|e| e.to_string())?;
    let mut brick = Rcx::new(None).map_err(|e| e.to_string())?;
    brick.load_firmware(&image).map_err(|e| e.to_string())?;
    let dir = BenchDir::create("busy")?;
    let path = dir.0.join("busy.jsonl");
    std::fs::write(&path, BUSY_CAPTURE)
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    let capture = rcx_link::read_capture(&path).map_err(|e| e.to_string())?;
    let opts = rcx_link::ReplayOptions {
        exact_timing: false,
        ..rcx_link::ReplayOptions::default()
    };
    rcx_link::replay_with(&mut brick, &capture, opts).map_err(|e| format!("the download: {e}"))?;
    let now = brick.now();
    brick.press(Button::Run, now, 100 * MS);
    brick.run_to(now + 500 * MS);
    brick.drain_events();
    brick.take_ir_tx();
    let lcd = brick.lcd_text();
    if !lcd.contains("bu5y") {
        return Err(format!("the program did not start (LCD: {lcd})"));
    }
    Ok(time_run(&mut brick, states))
}

/// Task 0 of the `lego` row, hand-assembled from the RCX opcode reference
/// (shared/seed/rcx-opcodes.txt; written for rcx-emu, not LEGO's): a loop
/// of four arithmetic commands and a jump that never waits.
///
/// ```text
///  0: 14 00 02 0000   set var 0 = 0          (source 2: constant)
///  5: 24 00 02 0100   loop: var 0 += 1
/// 10: 14 01 00 0000   var 1 = var 0          (source 0: variable)
/// 15: 84 01 02 ff00   var 1 &= 255
/// 20: 54 01 02 0300   var 1 *= 3
/// 25: 27 95           jump near to 5         (offset at 26, bit 7 set: 26 - 0x95 + 128)
/// ```
pub const LEGO_BUSY_TASK: [u8; 27] = [
    0x14, 0x00, 0x02, 0x00, 0x00, // set var 0 = 0
    0x24, 0x00, 0x02, 0x01, 0x00, // var 0 += 1
    0x14, 0x01, 0x00, 0x00, 0x00, // var 1 = var 0
    0x84, 0x01, 0x02, 0xff, 0x00, // var 1 &= 255
    0x54, 0x01, 0x02, 0x03, 0x00, // var 1 *= 3
    0x27, 0x95, // jump near to 5
];
/// Commands one pass of [`LEGO_BUSY_TASK`]'s loop runs.
const LEGO_LOOP_COMMANDS: u64 = 5;
/// Offset of the loop's first command in [`LEGO_BUSY_TASK`].
#[cfg(test)]
const LEGO_LOOP_START: usize = 5;

/// RCX opcodes (requests) of the `lego` row's download.
const OP_ALIVE: u8 = 0x10;
const OP_GET_VALUE: u8 = 0x12;
const OP_START_TASK_DOWNLOAD: u8 = 0x25;
const OP_DELETE_ALL_TASKS: u8 = 0x40;
const OP_TRANSFER_DATA: u8 = 0x45;
const OP_STOP_ALL_TASKS: u8 = 0x50;
const OP_START_TASK: u8 = 0x71;
/// A repeated request flips this bit (the brick drops exact repeats).
const TOGGLE_BIT: u8 = 0x08;
/// `get value` source 0: a variable.
const SOURCE_VARIABLE: u8 = 0;
/// How long (emulated) a reply may take.
const LEGO_REPLY_WAIT: u64 = 500 * MS;
/// Emulated time the firmware runs after its direct load before the download.
const LEGO_SETTLE: u64 = 1000 * MS;

/// Where a "branch always near" (0x27) whose offset byte is at `at` goes
/// (rcx-opcodes.txt: forward by `offset`, or with bit 7 set back by
/// `offset - 128`).
#[cfg(test)]
fn near_branch_target(at: usize, offset: u8) -> usize {
    if offset & 0x80 == 0 {
        at + usize::from(offset)
    } else {
        (at + 128).saturating_sub(usize::from(offset))
    }
}

/// The `transfer data` parameters for one last block (index 0) holding `data`.
fn transfer_block(data: &[u8]) -> Vec<u8> {
    let len = u16::try_from(data.len()).unwrap_or(u16::MAX).to_le_bytes();
    let mut params = vec![0, 0, len[0], len[1]];
    params.extend_from_slice(data);
    params.push(data.iter().fold(0u8, |a, &b| a.wrapping_add(b)));
    params
}

/// The PC's side of the LEGO protocol, in-process: slow-mode packets put on
/// the brick's IR receiver at its SCI's line, replies read from its frames.
#[derive(Default)]
struct LegoHost {
    last: Option<u8>,
}

impl LegoHost {
    /// Send `op` (toggled when it repeats) and run the brick until its
    /// reply; the reply's data.
    fn request(&mut self, brick: &mut Rcx, op: u8, params: &[u8]) -> Result<Vec<u8>, String> {
        let op = if self.last == Some(op) {
            op ^ TOGGLE_BIT
        } else {
            op
        };
        self.last = Some(op);
        let line = brick.sci_line();
        let mut at = brick.now();
        brick.take_ir_tx();
        for b in encode_slow(op, params) {
            let frame = line.frame(b, at);
            at = frame.end();
            brick.ir_inject(frame);
        }
        let deadline = at + LEGO_REPLY_WAIT;
        let mut heard = Vec::new();
        while brick.now() < deadline {
            brick.run_to(brick.now() + MS);
            brick.drain_events();
            heard.extend(brick.take_ir_tx().iter().map(|f| f.data));
            for p in parse(&heard, Dir::Brick, Framing::Slow) {
                match p {
                    Packet::Lego(p) if p.is_valid() && p.opcode == !op => return Ok(p.params),
                    _ => {}
                }
            }
        }
        Err(format!(
            "no reply to opcode 0x{op:02x} within {} ms",
            LEGO_REPLY_WAIT / MS
        ))
    }

    /// The value of variable `index`.
    fn variable(&mut self, brick: &mut Rcx, index: u8) -> Result<u16, String> {
        match self.request(brick, OP_GET_VALUE, &[SOURCE_VARIABLE, index])?[..] {
            [lo, hi] => Ok(u16::from_le_bytes([lo, hi])),
            ref other => Err(format!("get value replied {other:02x?}")),
        }
    }
}

/// The `lego` row: `RCX_FIRMWARE` loaded directly, [`LEGO_BUSY_TASK`]
/// downloaded as task 0 the way nqc does (stop, delete tasks, start task
/// download, one data block) and started, then timed for `states`.
fn bench_lego(states: u64) -> Result<(), Failure> {
    let Some(path) = std::env::var_os("RCX_FIRMWARE").map(PathBuf::from) else {
        return crate::stdout_text(
            "LEGO firmware interpreting bytecode: skipped (set RCX_FIRMWARE to a LEGO firmware .lgo)\n",
        );
    };
    let file = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let name = format!(
        "LEGO firmware {file} interpreting a bytecode busy loop (task 0: 4 arithmetic commands and a jump)"
    );
    match lego_busy(&path, states) {
        Ok((r, events, passes)) => {
            let per_second =
                (passes * LEGO_LOOP_COMMANDS) as f64 * STATES_PER_SECOND / r.states.max(1) as f64;
            print_row(
                &name,
                &r,
                events,
                &format!(", {passes} loop passes = {per_second:.0} commands per emulated second"),
            )
        }
        Err(why) => crate::stdout_text(&format!("{name}: failed ({why})\n")),
    }
}

/// Load, download, start and time; also the loop passes counted by
/// variable 0 (modulo 65536).
fn lego_busy(path: &Path, states: u64) -> Result<(BenchResult, usize, u64), String> {
    let image = rcx::image::load_firmware(path, None).map_err(|e| e.to_string())?;
    let mut brick = Rcx::new(None).map_err(|e| e.to_string())?;
    brick.load_firmware(&image).map_err(|e| e.to_string())?;
    brick.run_for(LEGO_SETTLE);
    brick.drain_events();
    let mut host = LegoHost::default();
    host.request(&mut brick, OP_ALIVE, &[])?;
    host.request(&mut brick, OP_STOP_ALL_TASKS, &[])?;
    host.request(&mut brick, OP_DELETE_ALL_TASKS, &[])?;
    let len = u16::try_from(LEGO_BUSY_TASK.len())
        .unwrap_or(u16::MAX)
        .to_le_bytes();
    let r = host.request(
        &mut brick,
        OP_START_TASK_DOWNLOAD,
        &[0, 0, 0, len[0], len[1]],
    )?;
    if r != [0] {
        return Err(format!("start task download replied {r:02x?}"));
    }
    let r = host.request(
        &mut brick,
        OP_TRANSFER_DATA,
        &transfer_block(&LEGO_BUSY_TASK),
    )?;
    if r != [0] {
        return Err(format!("transfer data replied {r:02x?}"));
    }
    host.request(&mut brick, OP_START_TASK, &[0])?;
    brick.run_for(100 * MS);
    let before = host.variable(&mut brick, 0)?;
    brick.drain_events();
    let (r, events) = time_run(&mut brick, states);
    let after = host.variable(&mut brick, 0)?;
    let passes = u64::from(after.wrapping_sub(before));
    if passes == 0 {
        return Err("the task did not run: variable 0 did not change".into());
    }
    Ok((r, events, passes))
}

/// A request every this long in the `talk` rows.
const TALK_PERIOD: Duration = Duration::from_millis(100);
/// brickOS's program loader commands (dll's protocol): delete, acknowledge.
const LNP_CMD_DELETE: u8 = 0x01;
const LNP_CMD_ACK: u8 = 0x00;
/// dll's LNP addresses: the brick's loader port, the PC's.
const LNP_BRICK: u8 = 0x00;
const LNP_HOST: u8 = 0x80;

/// One `talk` row: what runs, what the tool sends in turn, what it counts as replies.
struct Talk {
    label: &'static str,
    args: &'static [&'static str],
    requests: Vec<Vec<u8>>,
    replies: Vec<Vec<u8>>,
}

/// "While a tool talks": this program as a child at `--speed 1` on a pty
/// for [`REAL_TIME_SECONDS`], this process on the pty as the tool (a
/// request every [`TALK_PERIOD`], replies read and counted); the child's
/// CPU time over the wall time, start-up included, as in the `pty` rows.
fn bench_talk(brickos: bool) -> Result<(), Failure> {
    let mut talks = Vec::new();
    if brickos {
        talks.push(Talk {
            label: "brickOS at --speed 1, a tool on the pty sends dll's LNP `delete nr=0` every 100 ms and reads brickOS's ack (brickOS answers LNP, not RCX opcodes)",
            args: &["--firmware", BRICKOS],
            requests: vec![encode_lnp(LNP_BRICK, LNP_HOST, &[LNP_CMD_DELETE, 0])],
            replies: vec![encode_lnp(LNP_HOST, LNP_BRICK, &[LNP_CMD_ACK])],
        });
    } else {
        crate::stdout_text(
            "brickOS at --speed 1 while a tool talks: skipped (brickOS is not installed)\n",
        )?;
    }
    if rcx::OPEN_ROM.is_some() {
        talks.push(Talk {
            label: "open ROM (no firmware) at --speed 1, a tool on the pty sends alive (0x10/0x18) every 100 ms and reads the reply",
            args: &[],
            requests: vec![encode_slow(OP_ALIVE, &[]), encode_slow(OP_ALIVE ^ TOGGLE_BIT, &[])],
            replies: vec![encode_slow(!OP_ALIVE, &[]), encode_slow(!(OP_ALIVE ^ TOGGLE_BIT), &[])],
        });
    }
    let exe = child_exe()?;
    for talk in &talks {
        match run_talk(&exe, talk) {
            Ok((cpu, wall, sent, replies)) => crate::stdout_text(&format!(
                "{}: {cpu:.3} s CPU in {wall:.2} s = {:.2} % of a core ({sent} requests, {replies} replies)\n",
                talk.label,
                100.0 * cpu / wall.max(1e-9)
            ))?,
            Err(why) => crate::stdout_text(&format!("{}: failed ({why})\n", talk.label))?,
        }
    }
    Ok(())
}

/// Run one talk: (child CPU s, wall s, requests sent, replies heard).
fn run_talk(exe: &Path, talk: &Talk) -> Result<(f64, f64, usize, usize), String> {
    let dir = BenchDir::create("talk")?;
    let link = dir.0.join("rcx");
    let before = children_cpu();
    let wall = Instant::now();
    let mut child = Command::new(exe)
        .args(talk.args)
        .args(["--speed", "1", "--ir"])
        .arg(format!("pty:{}", link.display()))
        .arg("--for")
        .arg(format!("{REAL_TIME_SECONDS}s"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    let talked = talk_on(&mut child, &link, talk);
    if talked.is_err() {
        let _ = child.kill();
    }
    let status = child
        .wait()
        .map_err(|e| format!("cannot wait for the emulator: {e}"))?;
    let wall = wall.elapsed().as_secs_f64();
    let cpu = (children_cpu().saturating_sub(before)).as_secs_f64();
    let (sent, heard) = talked?;
    if !status.success() {
        return Err(format!("the emulator failed ({status})"));
    }
    let replies = talk
        .replies
        .iter()
        .map(|r| count_occurrences(&heard, r))
        .sum();
    Ok((cpu, wall, sent, replies))
}

/// Be the tool on `link` until `child` exits: open it as firmdl3 does (raw,
/// 2400 baud 8O1), send the requests in turn every [`TALK_PERIOD`] and
/// keep every byte heard; (requests sent, bytes heard).
fn talk_on(child: &mut Child, link: &Path, talk: &Talk) -> Result<(usize, Vec<u8>), String> {
    let deadline = Instant::now() + Duration::from_secs(10);
    while !link.exists() {
        if Instant::now() > deadline || child.try_wait().ok().flatten().is_some() {
            return Err(format!("the emulator did not open {}", link.display()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut tty = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
        .open(link)
        .map_err(|e| format!("cannot open {}: {e}", link.display()))?;
    set_tool_line(tty.as_raw_fd()).map_err(|e| format!("cannot set the line: {e}"))?;
    let (mut sent, mut heard) = (0, Vec::new());
    let mut next = Instant::now();
    while child.try_wait().ok().flatten().is_none() {
        let now = Instant::now();
        if now >= next {
            let request = &talk.requests[sent % talk.requests.len()];
            // A full or closed pty (the emulator is ending) loses the request.
            if tty.write_all(request).is_ok() {
                sent += 1;
            }
            next += TALK_PERIOD;
            continue;
        }
        let mut pfd = libc::pollfd {
            fd: tty.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ms = next
            .saturating_duration_since(now)
            .as_millis()
            .clamp(1, 1000) as libc::c_int;
        // SAFETY: one valid pollfd.
        let n = unsafe { libc::poll(&mut pfd, 1, ms) };
        if n > 0 && pfd.revents & libc::POLLIN != 0 {
            let mut buf = [0u8; 512];
            if let Ok(k) = tty.read(&mut buf) {
                heard.extend_from_slice(&buf[..k]);
            }
        } else if n > 0 {
            // Hung up (the emulator is ending): wait out the tick.
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
        }
    }
    Ok((sent, heard))
}

/// Raw 8O1 at 2400 baud with the receiver on, as firmdl3 and nqc set it.
fn set_tool_line(fd: std::os::fd::RawFd) -> std::io::Result<()> {
    // SAFETY: an all-zero termios is a valid value; tcsetattr reads it.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        t.c_cflag = libc::CREAD | libc::CLOCAL | libc::CS8 | libc::PARENB | libc::PARODD;
        libc::cfsetispeed(&mut t, libc::B2400);
        libc::cfsetospeed(&mut t, libc::B2400);
        if libc::tcsetattr(fd, libc::TCSANOW, &t) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Non-overlapping occurrences of `needle` in `hay` (0 for an empty needle).
fn count_occurrences(hay: &[u8], needle: &[u8]) -> usize {
    if needle.is_empty() {
        return 0;
    }
    let (mut n, mut i) = (0, 0);
    while i + needle.len() <= hay.len() {
        if hay[i..].starts_with(needle) {
            n += 1;
            i += needle.len();
        } else {
            i += 1;
        }
    }
    n
}

/// The emulator the `pty` and `talk` rows run as their child: this program,
/// or `RCX_EMU_BENCH_EXE` (another build, to compare two side by side).
fn child_exe() -> Result<PathBuf, Failure> {
    match std::env::var_os("RCX_EMU_BENCH_EXE") {
        Some(exe) => Ok(PathBuf::from(exe)),
        None => std::env::current_exe()
            .map_err(|e| Failure::new(format!("bench: cannot find this program: {e}"))),
    }
}

/// User + system CPU time of the waited-for children so far.
fn children_cpu() -> Duration {
    // SAFETY: an all-zero rusage is a valid value for getrusage to overwrite.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `ru` is a valid, writable rusage.
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru) } != 0 {
        return Duration::ZERO;
    }
    let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The generated CPU-bound ROM runs `outer` × (65535 inner passes of 20
    /// states + 12 states of outer loop) after a fixed set-up, then writes the
    /// motor latch, which the board reports.
    #[test]
    fn cpu_loop_rom_runs_its_loop_then_drives_the_motors() {
        let write_state = |outer: u16| {
            let rom = cpu_loop_rom(outer);
            let mut brick = Rcx::with_config(Some(&rom), Config { switch_on: false }).unwrap();
            brick.run_for(u64::from(outer) * 65535 * 20 + 1_000_000);
            let motors: Vec<_> = brick
                .drain_events()
                .into_iter()
                .filter(|e| e.event.kind() == "motor")
                .collect();
            assert_eq!(motors.len(), 3, "A, B and C: {motors:?}");
            motors[0].state
        };
        let one = write_state(1);
        let three = write_state(3);
        assert_eq!(three - one, 2 * (65535 * 20 + 12));
        assert!((65535 * 20..65535 * 20 + 200).contains(&one), "{one}");
    }

    /// The hand-assembled task's last command jumps back to its loop, and
    /// the commands before it have the lengths the opcode table gives.
    #[test]
    fn lego_busy_task_loops_back_to_its_second_command() {
        let n = LEGO_BUSY_TASK.len();
        assert_eq!(LEGO_BUSY_TASK[n - 2], 0x27, "branch always near");
        assert_eq!(
            near_branch_target(n - 1, LEGO_BUSY_TASK[n - 1]),
            LEGO_LOOP_START
        );
        assert_eq!(near_branch_target(10, 0x05), 15, "forward");
        // Five-byte commands (opcode, index, source, short) up to the jump.
        for at in (0..n - 2).step_by(5) {
            assert!(
                [0x14, 0x24, 0x84, 0x54].contains(&LEGO_BUSY_TASK[at]),
                "command at {at}"
            );
        }
        assert_eq!(
            (n - 2 - LEGO_LOOP_START) / 5 + 1,
            LEGO_LOOP_COMMANDS as usize
        );
    }

    #[test]
    fn transfer_block_is_index_0_length_data_and_sum() {
        assert_eq!(
            transfer_block(&[0x10, 0xf5, 0x01]),
            vec![0, 0, 3, 0, 0x10, 0xf5, 0x01, 0x06]
        );
        assert_eq!(transfer_block(&[]), vec![0, 0, 0, 0, 0]);
    }

    #[test]
    fn replies_are_counted_once_each() {
        let reply = [0x55, 0xff, 0x00, 0xef, 0x10, 0xef, 0x10];
        let echo = [0x55, 0xff, 0x00, 0x10, 0xef, 0x10, 0xef];
        let heard: Vec<u8> = [&echo[..], &reply, &echo, &reply[..4]].concat();
        assert_eq!(count_occurrences(&heard, &reply), 1);
        assert_eq!(count_occurrences(&[1, 1, 1, 1], &[1, 1]), 2);
        assert_eq!(count_occurrences(&[1, 2], &[]), 0);
        assert_eq!(count_occurrences(&[], &[1]), 0);
    }

    #[test]
    fn rows_are_selected_by_a_comma_list() {
        assert!(ROWS.iter().all(|id| selected_in(None, id)));
        assert!(selected_in(Some("pty, talk"), "talk"));
        assert!(!selected_in(Some("pty,talk"), "lego"));
        assert!(!selected_in(Some(""), "idle"));
    }

    /// The embedded dll session is a capture with host bytes to replay.
    #[test]
    fn the_busy_capture_parses() {
        let dir = BenchDir::create("unit").expect("tmp dir");
        let path = dir.0.join("busy.jsonl");
        std::fs::write(&path, BUSY_CAPTURE).expect("write");
        let capture = rcx_link::read_capture(&path).expect("capture");
        assert!(capture.has_states());
    }

    #[test]
    fn cpu_loop_outer_fits_the_duration() {
        assert_eq!(cpu_loop_outer(0), 1);
        assert_eq!(cpu_loop_outer(10 * 16_000_000), 122);
        assert_eq!(cpu_loop_outer(u64::MAX), u16::MAX);
    }
}
