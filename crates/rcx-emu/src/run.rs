//! Running a brick: options → `Rcx`, the IR link and the front ends, all
//! stepped by one [`Session`]; the events file and `--print-lcd`.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::time::Instant;

use rcx::{Config, Event, Rcx, TimedEvent};
use rcx_link::{CaptureWriter, RunOptions, Speed, TransportSpec};

use crate::cli::{FaultPolicy, RunArgs};
use crate::link::{self, IrSpec};
use crate::session::{Flow, Frontend, Session, SessionConfig, StopReason, View, STATES_PER_MS};
use crate::signals::Signals;
use crate::terminal::Terminal;
use crate::Failure;

/// Emulated time per slice without a host transport: 10 ms.
const HEADLESS_SLICE: u64 = 10 * STATES_PER_MS;
/// States per second.
const STATES_PER_SECOND: f64 = rcx_link::STATES_PER_SECOND as f64;
/// `--lcd-png` pixels per SVG unit.
const PNG_SCALE: f32 = 1.0;
/// Fault messages logged before they are only counted.
const FAULT_LOG_LIMIT: u64 = 20;

/// What `--load-state` brings besides the machine: the IR medium, the
/// events the saving run had not written yet, and the firmware it recorded.
pub struct Loaded {
    /// The medium (queued host bytes, frames on the air, pending deliveries).
    pub medium: rcx_link::Medium,
    /// Events held back by the saving run's events file, oldest first.
    pub held: Vec<TimedEvent>,
    /// The direct-loaded firmware the state records (kept in states saved from this run).
    pub firmware: Option<(String, u64)>,
}

/// Largest firmware file hashed for a state's firmware record.
const MAX_FIRMWARE_BYTES: u64 = 1 << 20;

/// Build the brick the options describe (ROM, firmware, sensors, presses).
pub fn build(args: &RunArgs) -> Result<Rcx, Failure> {
    build_full(args).map(|(rcx, _)| rcx)
}

/// The name and hash a state records for `--firmware FILE`.
pub fn firmware_tag(args: &RunArgs) -> Result<Option<(String, u64)>, Failure> {
    let Some(path) = &args.firmware else {
        return Ok(None);
    };
    let bytes = rcx::image::read_limited(path, MAX_FIRMWARE_BYTES, "firmware")?;
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    Ok(Some((name, rcx_link::state::image_hash(&bytes))))
}

/// [`build`], and with `--load-state` what the state brings besides the machine.
pub fn build_full(args: &RunArgs) -> Result<(Rcx, Option<Loaded>), Failure> {
    #[cfg_attr(not(feature = "jit"), allow(unused_mut))]
    let (mut brick, loaded) = build_machine(args)?;
    #[cfg(feature = "jit")]
    brick.mcu_mut().set_jit(!args.no_jit);
    Ok((brick, loaded))
}

/// How this build runs the CPU, for the log: with the JIT or interpreted.
pub fn cpu_engine(args: &RunArgs) -> &'static str {
    if !cfg!(feature = "jit") {
        "interpreter (built without the jit feature)"
    } else if args.no_jit {
        "interpreter only (--no-jit)"
    } else {
        "interpreter and JIT for hot code (--no-jit: interpreter only)"
    }
}

/// The machine of [`build_full`], before the CPU engine is chosen.
fn build_machine(args: &RunArgs) -> Result<(Rcx, Option<Loaded>), Failure> {
    if let Some(path) = &args.load_state {
        return load_state(args, path);
    }
    let rom = match &args.rom {
        Some(path) => Some(rcx::image::load_rom(path)?),
        None => None,
    };
    let mut brick = Rcx::with_config(
        rom.as_deref().map(|r| &r[..]),
        Config {
            switch_on: !args.off,
        },
    )?;
    brick.set_battery(args.battery);
    brick.set_latch_trace(args.events_latch);
    for s in &args.sensor {
        brick.set_sensor(s.input, s.spec);
    }
    for p in &args.press {
        brick.press(p.button, p.at, p.hold);
    }
    if let Some(path) = &args.firmware {
        let image = rcx::image::load_firmware(path, args.firmware_base)?;
        brick
            .load_firmware(&image)
            .map_err(|e| Failure::new(format!("cannot start {}: {e}", path.display())))?;
    }
    Ok((brick, None))
}

/// `--load-state FILE`: the saved machine, checked against `--rom` and
/// `--firmware` when given; `--battery` (other than the default), `--sensor`,
/// `--press` and `--events-latch` apply on top from the state's time on.
fn load_state(args: &RunArgs, path: &std::path::Path) -> Result<(Rcx, Option<Loaded>), Failure> {
    let state = rcx_link::SaveState::load(path)?;
    if let Some(rom_path) = &args.rom {
        let rom = rcx::image::load_rom(rom_path)?;
        state.check_rom(path, Some(&rom[..]))?;
    }
    if let Some(fw) = &args.firmware {
        let bytes = rcx::image::read_limited(fw, MAX_FIRMWARE_BYTES, "firmware")?;
        state.check_firmware(path, &fw.display().to_string(), &bytes)?;
    }
    let body = state.body;
    let mut brick = body.rcx;
    if args.battery != rcx::board::DEFAULT_BATTERY_MV {
        brick.set_battery(args.battery);
    }
    if args.events_latch {
        brick.set_latch_trace(true);
    }
    for s in &args.sensor {
        brick.set_sensor(s.input, s.spec);
    }
    for p in &args.press {
        brick.press(p.button, p.at, p.hold);
    }
    log::info!(
        "loaded {} (made by rcx-emu {}): the brick at {:.3} s (state {})",
        path.display(),
        state.emulator,
        body.state as f64 / STATES_PER_SECOND,
        body.state
    );
    Ok((
        brick,
        Some(Loaded {
            medium: body.medium,
            held: body.held,
            firmware: body.images.firmware,
        }),
    ))
}

/// Say which ROM and firmware run.
fn log_images(args: &RunArgs) {
    log::info!("CPU: {}", cpu_engine(args));
    if args.load_state.is_some() {
        return;
    }
    match &args.rom {
        Some(path) => log::info!("ROM: {}", path.display()),
        None => log::info!(
            "ROM: the embedded open ROM (roms/open-rom.bin; --rom FILE runs a dump of your own brick's)"
        ),
    }
    if let Some(path) = &args.firmware {
        log::info!(
            "firmware: {} (placed as a finished download leaves it)",
            path.display()
        );
    }
}

/// Longest wall time events wait in the `--events` file's buffer.
pub const EVENTS_FLUSH_EVERY: std::time::Duration = std::time::Duration::from_millis(250);

/// The `--events` writer and the log of what deserves a line: a front end.
/// JSON Lines, buffered, flushed within [`EVENTS_FLUSH_EVERY`] of wall time
/// after a line is written (checked after each slice) and at the end.
pub struct EventsFile {
    writer: Option<Box<dyn Write>>,
    /// Wall time of the last flush: a reader tailing the file sees events
    /// within [`EVENTS_FLUSH_EVERY`] even at `--speed max`.
    flushed: std::time::Instant,
    /// Lines written since that flush.
    dirty: bool,
    faults: u64,
    print_lcd: bool,
    /// `--print-lcd` goes to stderr when stdout carries IR bytes.
    pub lcd_to_stderr: bool,
}

impl EventsFile {
    /// Open `--events` (a file, or `-` for stdout).
    pub fn open(args: &RunArgs) -> Result<EventsFile, Failure> {
        let writer: Option<Box<dyn Write>> = match args.events.as_deref() {
            None => None,
            Some("-") => Some(Box::new(io::stdout())),
            Some(path) => {
                let f = File::create(path).map_err(|e| {
                    Failure::new(format!("cannot create the events file {path}: {e}"))
                })?;
                Some(Box::new(BufWriter::new(f)))
            }
        };
        Ok(EventsFile {
            writer,
            flushed: std::time::Instant::now(),
            dirty: false,
            faults: 0,
            print_lcd: args.print_lcd,
            lcd_to_stderr: false,
        })
    }

    /// Log what deserves a line, as the brick reports it.
    pub fn log(&mut self, fresh: &[TimedEvent]) {
        for e in fresh {
            log_event(e, &mut self.faults);
        }
    }

    /// Write settled events; `false` when the reader went away.
    pub fn write(&mut self, settled: &[TimedEvent]) -> Result<bool, Failure> {
        match self.write_lines(settled) {
            Ok(()) => Ok(true),
            // `--events - | head`: the reader is gone; end the run
            // quietly, as a killed-by-SIGPIPE tool would.
            Err(err) if err.kind() == io::ErrorKind::BrokenPipe => {
                log::debug!("events reader closed the pipe: stopping");
                self.writer = None;
                Ok(false)
            }
            Err(err) => Err(Failure::new(format!("cannot write events: {err}"))),
        }
    }

    /// The lines of `settled`, and a flush when lines have waited
    /// [`EVENTS_FLUSH_EVERY`].
    fn write_lines(&mut self, settled: &[TimedEvent]) -> io::Result<()> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        for e in settled {
            writeln!(w, "{}", e.to_json_line())?;
        }
        self.dirty |= !settled.is_empty();
        if self.dirty && self.flushed.elapsed() >= EVENTS_FLUSH_EVERY {
            self.flushed = std::time::Instant::now();
            self.dirty = false;
            w.flush()?;
        }
        Ok(())
    }

    /// Flush the file, warn about dropped events, print the LCD if asked.
    pub fn close(&mut self, rcx: &Rcx) -> Result<(), Failure> {
        if let Some(w) = self.writer.as_mut() {
            match w.flush() {
                Err(err) if err.kind() != io::ErrorKind::BrokenPipe => {
                    return Err(Failure::new(format!("cannot write events: {err}")))
                }
                _ => {}
            }
        }
        if rcx.dropped_events() > 0 {
            log::warn!(
                "{} events were dropped because the queue was full",
                rcx.dropped_events()
            );
        }
        if self.print_lcd && self.lcd_to_stderr {
            eprintln!("{}", rcx.lcd_text());
        } else if self.print_lcd {
            crate::stdout_text(&format!("{}\n", rcx.lcd_text()))?;
        }
        Ok(())
    }
}

impl Frontend for EventsFile {
    fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure> {
        self.log(view.fresh);
        Ok(if self.write(view.settled)? {
            Flow::Go
        } else {
            Flow::Stop(StopReason::OutputClosed)
        })
    }

    fn finish(&mut self, view: &View<'_>) -> Result<(), Failure> {
        self.close(view.rcx)
    }
}

/// Without a terminal, download progress goes to the log now and then.
#[derive(Default)]
struct ProgressLog {
    last_blocks: u32,
    was_finished: bool,
    started: bool,
}

impl Frontend for ProgressLog {
    fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure> {
        let p = view.progress;
        if p.kind.is_none() {
            return Ok(Flow::Go);
        }
        if p.blocks < self.last_blocks {
            // A new download.
            self.last_blocks = 0;
        }
        let done = p.finished && !self.was_finished;
        if done || (p.blocks >= self.last_blocks + 10) || (!self.started && p.blocks > 0) {
            log::info!("download: {}", p.status_line());
            self.last_blocks = p.blocks;
            self.started = true;
        }
        self.was_finished = p.finished;
        Ok(Flow::Go)
    }
}

/// `rcx-emu [OPTIONS]`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let ir = match &args.ir {
        Some(s) => link::parse_ir(s).map_err(Failure::new)?,
        None if args.duration.is_some() => IrSpec::None,
        None => IrSpec::Host(TransportSpec::Pty { link: None }),
    };
    let stdio = matches!(ir, IrSpec::Host(TransportSpec::Stdio));
    if stdio && args.events.as_deref() == Some("-") {
        return Err(Failure::new(
            "`--events -` and `--ir stdio` cannot both use stdout; give --events a file",
        ));
    }
    let mut events = EventsFile::open(args)?;
    events.lcd_to_stderr = stdio;
    let (rcx, loaded) = build_full(args)?;
    if let (Some(_), Some(until)) = (&loaded, args.duration) {
        if until <= rcx.now() {
            return Err(Failure::new(format!(
                "the state is at {:.3} s of emulated time and --for ends the run at {:.3} s: give a later --for (it is the emulated clock's end, not a length)",
                rcx.now() as f64 / STATES_PER_SECOND,
                until as f64 / STATES_PER_SECOND
            )));
        }
    }
    log_images(args);
    let firmware = match &loaded {
        Some(l) => l.firmware.clone(),
        None => firmware_tag(args)?,
    };
    let transport: Box<dyn rcx_link::Transport> = match &ir {
        IrSpec::None => Box::new(rcx_link::transport::NoTransport),
        IrSpec::Host(t) => {
            let opened = t
                .open()
                .map_err(|e| Failure::new(format!("cannot open the IR link: {e}")))?;
            link::announce(t, &opened.describe());
            opened
        }
    };
    let record = match &args.record {
        Some(path) => {
            let header =
                serde_json::json!({ "tool": "rcx-emu", "note": "recorded by rcx-emu --record" });
            Some(
                CaptureWriter::create(path, header).map_err(|e| {
                    Failure::new(format!("cannot record to {}: {e}", path.display()))
                })?,
            )
        }
        None => None,
    };
    let speed = match args.speed {
        Some(s) => s,
        None if ir == IrSpec::None => Speed::Max,
        None => Speed::Times(1.0),
    };
    let slice = match ir {
        IrSpec::None => HEADLESS_SLICE,
        IrSpec::Host(_) => rcx_link::session::DEFAULT_SLICE_STATES,
    };
    let config = SessionConfig {
        link: RunOptions {
            speed,
            echo: !args.no_echo,
            slice_states: slice,
            until: args.duration,
            stop: None,
            record,
            on_progress: None,
        },
        fault_exit: args.fault == FaultPolicy::Exit,
    };
    let started = Instant::now();
    let t0 = rcx.now();
    let signals = Signals::install();
    let mut session = Session::new(rcx, transport, config)
        .with_signals(signals)
        .with_rebuild(Box::new(|| build(args)))
        .with_saves(args.save_state.clone(), firmware);
    if let Some(l) = loaded {
        session = session.with_loaded(l.medium, l.held);
    }
    let mut terminal = match ir {
        IrSpec::Host(_) => Terminal::open(!stdio, session.commands()),
        IrSpec::None => None,
    };
    let mut progress = ProgressLog::default();
    let mut web = crate::web::open(args, session.commands())?;
    let mut fronts: Vec<&mut dyn Frontend> = vec![&mut events];
    match terminal.as_mut() {
        Some(t) => fronts.push(t),
        None if ir != IrSpec::None => fronts.push(&mut progress),
        None => {}
    }
    if let Some(w) = web.as_mut() {
        fronts.push(w);
    }
    let reason = session.run(&mut fronts)?;
    drop(fronts);
    drop(terminal);
    if let Some(path) = &args.lcd_png {
        let lcd = session.rcx().board().lcd();
        crate::face::write_png(path, &lcd.ram(), lcd.enabled(), PNG_SCALE)?;
    }
    let now = session.rcx().now();
    log::debug!(
        "stopped ({reason:?}): ran {} states ({:.3} s emulated) in {:.3} s",
        now - t0,
        (now - t0) as f64 / STATES_PER_SECOND,
        started.elapsed().as_secs_f64()
    );
    match reason {
        StopReason::Fault(message) => Err(Failure::guest(message)),
        StopReason::Limit | StopReason::Signal | StopReason::Quit | StopReason::OutputClosed => {
            Ok(())
        }
    }
}

/// Log what deserves a line: ROM calls and the first guest faults at warn,
/// the rest at debug.
fn log_event(e: &TimedEvent, faults: &mut u64) {
    match &e.event {
        Event::RomCall { .. } => log::warn!("{e}"),
        Event::Fault(_) | Event::Repeated { .. } => {
            *faults += 1;
            if *faults <= FAULT_LOG_LIMIT {
                log::warn!("{e}");
            } else if *faults == FAULT_LOG_LIMIT + 1 {
                log::warn!(
                    "more guest faults follow; see --events (a place that keeps faulting is summarised at each power of two of its count and every 100 ms)"
                );
            }
        }
        _ => {
            if log::log_enabled!(log::Level::Debug) {
                log::debug!("{}", e.to_json_line());
            }
        }
    }
}
