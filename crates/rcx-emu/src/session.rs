//! The session: one loop that owns the brick, its IR link and the commands
//! of every front end (docs/session.md).
//!
//! Front ends (the events file, the terminal status line, the web face)
//! implement [`Frontend`]: after every slice they get a [`View`] of the
//! brick with the events since the last slice, and they send [`Command`]s
//! through a [`Commands`] handle from any thread. The session returns why it
//! stopped ([`StopReason`]); nothing is global but the signal flags, which
//! only [`Signals`] reads.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::Duration;

use rcx::event::EventQueue;
use rcx::{Button, Event, Rcx, SensorSpec, TimedEvent};
use rcx_link::{DownloadProgress, PacketLine, RunOptions, Runner, Speed, Step, Transport};

use crate::signals::Signals;
use crate::Failure;

/// States per millisecond (φ = 16 MHz).
pub const STATES_PER_MS: u64 = rcx::consts::STATES_PER_MS;
/// Events are settled (handed out in state order) this long (256 ms) after
/// their state: motor switches and tone ends are recognised late.
pub const HOLDBACK: u64 = 256 * STATES_PER_MS;
/// Events held before new ones are dropped (a guest stuck in a fault loop).
pub const MAX_HELD_EVENTS: usize = 1 << 18;
/// While paused, the loop looks at commands and signals this often.
const PAUSED_POLL: Duration = Duration::from_millis(10);
/// A press from a key or `kill -USR1`: 100 ms.
pub const CLICK_HOLD: u64 = 100 * STATES_PER_MS;
/// A held button is down at least this long (50 ms), so a quick click at
/// `--speed max` is still a press the firmware's button scan sees.
pub const MIN_PRESS: u64 = 50 * STATES_PER_MS;

/// What a front end asks of the session.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Press a button and hold it until [`Command::Release`].
    Press(Button),
    /// Let a held button go.
    Release(Button),
    /// Press a button for this many states (a key, a signal).
    Click(Button, u64),
    /// Plug this sensor into input 1–3.
    Sensor(u8, SensorSpec),
    /// Battery voltage in mV.
    Battery(u32),
    /// Pace at this speed from now on.
    Speed(Speed),
    /// Pause (true) or go on (false).
    Pause(bool),
    /// While paused: run this many states, then stay paused.
    Step(u64),
    /// Power-cycle: a fresh brick from the same options.
    Reset,
    /// End the run.
    Quit,
}

/// A handle to send commands to a running session, from any thread.
#[derive(Clone, Debug)]
pub struct Commands(Sender<Command>);

impl Commands {
    /// Queue a command; false when the session is gone.
    pub fn send(&self, c: Command) -> bool {
        self.0.send(c).is_ok()
    }
}

/// Why a session stopped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The `--for` limit was reached.
    Limit,
    /// SIGINT or SIGTERM.
    Signal,
    /// A front end asked (the `q` key, a quit command).
    Quit,
    /// A guest fault with `--fault=exit`; the fault's sentence.
    Fault(String),
    /// The events reader went away (`--events - | head`).
    OutputClosed,
}

/// What a front end sees after a slice.
pub struct View<'a> {
    /// The brick (LCD, motors, sensors, time).
    pub rcx: &'a Rcx,
    /// Events reported since the last view, as the brick reported them:
    /// each slice's batch is in state order, but a later batch may hold a
    /// late-recognised motor change or tone end from before.
    pub fresh: &'a [TimedEvent],
    /// Events in state order that no later report can precede (written to
    /// `--events`); at the end of the run, all that remain.
    pub settled: &'a [TimedEvent],
    /// IR packets decoded since the last view.
    pub packets: &'a [PacketLine],
    /// The current (or last) download.
    pub progress: &'a DownloadProgress,
    /// Pacing in force.
    pub speed: Speed,
    /// Paused (a step may still be running).
    pub paused: bool,
    /// Resets so far (a front end clears what it showed of the old brick).
    pub resets: u32,
}

/// Whether the session goes on after a front end's update.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Go,
    /// Stop for this reason.
    Stop(StopReason),
}

/// A front end: consumes views, sends commands through [`Session::commands`].
pub trait Frontend {
    /// After each slice (and now and then while paused).
    fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure>;
    /// Once at the end, after the last update.
    fn finish(&mut self, _view: &View<'_>) -> Result<(), Failure> {
        Ok(())
    }
    /// Whether a person watches this front end (the terminal's LCD line, the
    /// web face) and sends it keys: then a quiet link still wakes the session
    /// 20 times a second; with none, 4 (docs/ir-link.md §4).
    fn watched(&self) -> bool {
        false
    }
}

/// How to run a session.
pub struct SessionConfig {
    /// The link's options: speed, echo, slice length, `--for`, `--record`.
    pub link: RunOptions,
    /// Stop at the first guest fault (`--fault=exit`).
    pub fault_exit: bool,
}

fn button_index(b: Button) -> usize {
    Button::ALL.iter().position(|&x| x == b).unwrap_or(0)
}

/// Builds a fresh brick for [`Command::Reset`].
pub type Rebuild<'a> = Box<dyn FnMut() -> Result<Rcx, Failure> + 'a>;

/// One brick, one IR link, one loop.
pub struct Session<'a> {
    rcx: Rcx,
    transport: Box<dyn Transport>,
    runner: Runner,
    commands: Receiver<Command>,
    sender: Sender<Command>,
    queue: EventQueue,
    fault_exit: bool,
    paused: bool,
    step_left: u64,
    slice: u64,
    resets: u32,
    /// When each button (in `Button::ALL` order) was pressed by `Press`.
    pressed_at: [Option<u64>; 4],
    rebuild: Option<Rebuild<'a>>,
    signals: Option<Signals>,
    /// `--save-state`: (state, file) still to write, earliest first.
    saves: Vec<crate::cli::SaveAt>,
    /// The direct-loaded firmware recorded in the states this run saves.
    firmware: Option<(String, u64)>,
}

impl<'a> Session<'a> {
    /// A session for `rcx` on `transport` (`NoTransport` for headless runs).
    pub fn new(rcx: Rcx, transport: Box<dyn Transport>, config: SessionConfig) -> Session<'a> {
        let slice = config.link.slice_states.max(1);
        let runner = Runner::new(config.link, rcx.now(), transport.as_ref());
        let (sender, commands) = mpsc::channel();
        Session {
            rcx,
            transport,
            runner,
            commands,
            sender,
            queue: EventQueue::new(MAX_HELD_EVENTS),
            fault_exit: config.fault_exit,
            paused: false,
            step_left: 0,
            slice,
            resets: 0,
            pressed_at: [None; 4],
            rebuild: None,
            signals: None,
            saves: Vec::new(),
            firmware: None,
        }
    }

    /// Save the machine at each of `saves` (`--save-state`); `firmware`
    /// is what the states record of a direct-loaded firmware.
    pub fn with_saves(
        mut self,
        mut saves: Vec<crate::cli::SaveAt>,
        firmware: Option<(String, u64)>,
    ) -> Self {
        saves.sort_by_key(|s| s.at);
        self.saves = saves;
        self.firmware = firmware;
        self
    }

    /// Continue a loaded state: its IR medium and the events its run had
    /// not written yet (`--load-state`).
    pub fn with_loaded(mut self, medium: rcx_link::Medium, held: Vec<TimedEvent>) -> Self {
        self.runner.link_mut().set_medium(medium);
        self.queue.extend(held);
        self
    }

    /// Write every `--save-state` due at the brick's state: the machine,
    /// the medium and the events held back but not yet written.
    fn save_due(&mut self) -> Result<(), Failure> {
        self.save_while(|s, now| s.at <= now)
    }

    /// Write every `--save-state` left (`FILE@exit`, and times the run did not reach).
    fn save_at_exit(&mut self) -> Result<(), Failure> {
        self.save_while(|s, _| s.at == crate::cli::SAVE_AT_EXIT)
    }

    fn save_while(
        &mut self,
        due: impl Fn(&crate::cli::SaveAt, u64) -> bool,
    ) -> Result<(), Failure> {
        let now = self.rcx.now();
        while self.saves.first().is_some_and(|s| due(s, now)) {
            let s = self.saves.remove(0);
            let state = rcx_link::SaveState::capture(
                &self.rcx,
                self.runner.link().medium(),
                self.queue.held(),
                self.firmware.clone(),
            );
            state
                .save(&s.path)
                .map_err(|e| Failure::new(format!("cannot save the state: {e}")))?;
            log::info!(
                "saved the brick at {:.3} s (state {now}) to {}",
                now as f64 / rcx_link::STATES_PER_SECOND as f64,
                s.path.display()
            );
        }
        Ok(())
    }

    /// States until the next `--save-state` (the slice ends there), if one is ahead.
    fn until_save(&self) -> Option<u64> {
        let now = self.rcx.now();
        self.saves
            .first()
            .map(|s| s.at.saturating_sub(now))
            .filter(|&n| n > 0)
    }

    /// Let [`Command::Reset`] build a fresh brick with `rebuild`.
    pub fn with_rebuild(mut self, rebuild: Rebuild<'a>) -> Self {
        self.rebuild = Some(rebuild);
        self
    }

    /// Poll these signal handlers between slices.
    pub fn with_signals(mut self, signals: Signals) -> Self {
        self.signals = Some(signals);
        self
    }

    /// Start paused.
    #[cfg(test)]
    pub fn paused(mut self, paused: bool) -> Self {
        self.paused = paused;
        self
    }

    /// A handle for front ends to send commands.
    pub fn commands(&self) -> Commands {
        Commands(self.sender.clone())
    }

    /// The brick.
    pub fn rcx(&self) -> &Rcx {
        &self.rcx
    }

    /// Run until the limit, a signal, a front end, or a fault with
    /// `--fault=exit`; every front end gets every view.
    pub fn run(&mut self, fronts: &mut [&mut dyn Frontend]) -> Result<StopReason, Failure> {
        let mut fault: Option<TimedEvent> = None;
        if !fronts.iter().any(|f| f.watched()) {
            self.runner
                .set_quiet_wait(rcx_link::session::QUIET_SLEEP_UNWATCHED);
        }
        self.save_due()?;
        let reason = 'run: loop {
            if let Some(s) = &self.signals {
                if s.stop_requested() {
                    break StopReason::Signal;
                }
                if s.take_press() {
                    log::info!("SIGUSR1: pressing on-off");
                    self.apply(Command::Click(Button::OnOff, CLICK_HOLD))?;
                }
            }
            let mut commanded = false;
            while let Ok(c) = self.commands.try_recv() {
                commanded = true;
                if c == Command::Quit {
                    break 'run StopReason::Quit;
                }
                if c == Command::Reset {
                    self.reset(fronts)?;
                    continue;
                }
                self.apply(c)?;
            }
            if self.paused && self.step_left == 0 {
                if commanded {
                    if let Flow::Stop(r) = self.update(fronts, Vec::new(), Vec::new())? {
                        break r;
                    }
                }
                match self.commands.recv_timeout(PAUSED_POLL) {
                    Ok(Command::Quit) => break StopReason::Quit,
                    Ok(Command::Reset) => self.reset(fronts)?,
                    Ok(c) => {
                        self.apply(c)?;
                        if let Flow::Stop(r) = self.update(fronts, Vec::new(), Vec::new())? {
                            break r;
                        }
                    }
                    Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {
                        // Front ends flush what they merged (the web face's last LCD).
                        if let Flow::Stop(r) = self.update(fronts, Vec::new(), Vec::new())? {
                            break r;
                        }
                    }
                }
                continue;
            }
            let to_save = self.until_save();
            let brick = &mut self.rcx;
            let step = if self.step_left > 0 {
                let n = self
                    .step_left
                    .min(self.slice)
                    .min(to_save.unwrap_or(u64::MAX));
                self.step_left -= n;
                self.runner
                    .step_by(brick, self.transport.as_mut(), n, false)
            } else {
                // A slice ends at a save's state exactly.
                self.runner
                    .step_within(brick, self.transport.as_mut(), to_save.unwrap_or(u64::MAX))
            }
            .map_err(|e| Failure::new(format!("the IR link failed: {e}")))?;
            match step {
                Step::Done => break StopReason::Limit,
                Step::Waited if !commanded => continue,
                Step::Waited | Step::Ran => {}
            }
            let mut fresh = self.rcx.drain_events();
            if self.fault_exit && fault.is_none() {
                if let Some(i) = fresh
                    .iter()
                    .position(|e| matches!(e.event, Event::Fault(_)))
                {
                    // The run ends at the first fault: nothing after it goes out.
                    fresh.truncate(i + 1);
                    fault = fresh.last().cloned();
                }
            }
            self.queue.extend(fresh.iter().cloned());
            let settled = match &fault {
                Some(f) => {
                    // Nothing after the fault goes out.
                    self.queue.discard_after(f.state);
                    self.queue.release(f.state)
                }
                None => self.queue.release(self.rcx.now().saturating_sub(HOLDBACK)),
            };
            if let Flow::Stop(r) = self.update(fronts, fresh, settled)? {
                break r;
            }
            self.save_due()?;
            if let Some(f) = &fault {
                break StopReason::Fault(format!("stopping on a guest fault (--fault=exit): {f}"));
            }
        };
        // Before `finish`: the state keeps the held events and pending deliveries.
        self.save_at_exit()?;
        self.finish(fronts, &reason, fault.as_ref())?;
        Ok(reason)
    }

    /// The last view: what is due on the link, every held event up to the
    /// limit (or the fault), then each front end's `finish`.
    fn finish(
        &mut self,
        fronts: &mut [&mut dyn Frontend],
        reason: &StopReason,
        fault: Option<&TimedEvent>,
    ) -> Result<(), Failure> {
        let summary = self
            .runner
            .finish(&mut self.rcx, self.transport.as_mut())
            .map_err(|e| Failure::new(format!("the IR link failed: {e}")));
        let mut fresh = self.rcx.drain_events();
        // Nothing after `--for` (an instruction may end a little past it,
        // and a motor window closes at the last state) or after the fault.
        let last = match (fault, self.runner.until()) {
            (Some(f), _) => Some(f.state),
            (None, until) => until,
        };
        if let Some(last) = last {
            fresh.retain(|e| e.state <= last);
        }
        self.queue.extend(fresh.iter().cloned());
        if let Some(last) = last {
            self.queue.discard_after(last);
        }
        let settled = self.queue.release(u64::MAX);
        if *reason != StopReason::OutputClosed {
            self.update(fronts, fresh, settled)?;
        }
        let packets = self.runner.link_mut().take_packets();
        let view = View {
            rcx: &self.rcx,
            fresh: &[],
            settled: &[],
            packets: &packets,
            progress: self.runner.link().progress(),
            speed: self.runner.pacer().speed(),
            paused: self.paused,
            resets: self.resets,
        };
        for f in fronts.iter_mut() {
            f.finish(&view)?;
        }
        let summary = summary?;
        log::debug!("IR link summary: {summary:?}");
        if self.queue.dropped() > 0 {
            log::warn!(
                "{} events were dropped because the session's queue was full",
                self.queue.dropped()
            );
        }
        Ok(())
    }

    fn update(
        &mut self,
        fronts: &mut [&mut dyn Frontend],
        fresh: Vec<TimedEvent>,
        settled: Vec<TimedEvent>,
    ) -> Result<Flow, Failure> {
        let packets = self.runner.link_mut().take_packets();
        let view = View {
            rcx: &self.rcx,
            fresh: &fresh,
            settled: &settled,
            packets: &packets,
            progress: self.runner.link().progress(),
            speed: self.runner.pacer().speed(),
            paused: self.paused,
            resets: self.resets,
        };
        let mut flow = Flow::Go;
        for f in fronts.iter_mut() {
            // Every front end sees the view, even after one asked to stop.
            if let Flow::Stop(r) = f.update(&view)? {
                if flow == Flow::Go {
                    flow = Flow::Stop(r);
                }
            }
        }
        Ok(flow)
    }

    /// Apply one command (not `Quit` or `Reset`, which the loop handles).
    fn apply(&mut self, c: Command) -> Result<(), Failure> {
        let now = self.rcx.now();
        match c {
            Command::Press(b) => {
                self.pressed_at[button_index(b)] = Some(now);
                self.rcx.board_mut().schedule_button(now, b, true);
            }
            Command::Release(b) => {
                let at = match self.pressed_at[button_index(b)].take() {
                    Some(down) => now.max(down + MIN_PRESS),
                    None => now,
                };
                self.rcx.board_mut().schedule_button(at, b, false);
            }
            Command::Click(b, hold) => self.rcx.press(b, now, hold.max(1)),
            Command::Sensor(input @ 1..=3, spec) => {
                log::info!("input {input}: {spec}");
                self.rcx.set_sensor(input, spec);
            }
            Command::Sensor(input, _) => log::warn!("ignored a sensor command for input {input}"),
            Command::Battery(mv) => {
                log::info!("battery: {mv} mV");
                self.rcx.set_battery(mv);
            }
            Command::Speed(s) => self.runner.pacer_mut().set_speed(s, now),
            Command::Pause(p) => {
                if self.paused && !p {
                    self.runner.pacer_mut().rebase(now);
                }
                self.paused = p;
                self.step_left = 0;
            }
            Command::Step(states) if self.paused => self.step_left = states,
            Command::Step(_) => {}
            Command::Reset | Command::Quit => {}
        }
        Ok(())
    }

    /// Hand out what the old brick left, then power-cycle.
    fn reset(&mut self, fronts: &mut [&mut dyn Frontend]) -> Result<(), Failure> {
        if self.rebuild.is_none() {
            log::warn!("this run cannot be reset");
            return Ok(());
        }
        let fresh = self.rcx.drain_events();
        self.queue.extend(fresh.iter().cloned());
        let settled = self.queue.release(u64::MAX);
        self.update(fronts, fresh, settled)?;
        if let Some(rebuild) = self.rebuild.as_mut() {
            self.rcx = rebuild()?;
        }
        self.resets += 1;
        self.step_left = 0;
        self.pressed_at = [None; 4];
        self.runner.restart(self.rcx.now());
        log::info!("reset: a fresh brick from the same options");
        self.update(fronts, Vec::new(), Vec::new())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rcx_link::transport::NoTransport;

    struct Recorder {
        settled: Vec<TimedEvent>,
        views: usize,
        stop_after: Option<usize>,
    }

    impl Frontend for Recorder {
        fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure> {
            self.views += 1;
            self.settled.extend_from_slice(view.settled);
            Ok(match self.stop_after {
                Some(n) if self.views >= n => Flow::Stop(StopReason::Quit),
                _ => Flow::Go,
            })
        }
    }

    fn session(until: u64) -> Session<'static> {
        let rcx = Rcx::new(None).expect("open ROM");
        let link = RunOptions {
            speed: Speed::Max,
            until: Some(until),
            slice_states: 10 * STATES_PER_MS,
            ..RunOptions::default()
        };
        Session::new(
            rcx,
            Box::new(NoTransport),
            SessionConfig {
                link,
                fault_exit: false,
            },
        )
    }

    #[test]
    fn runs_to_the_limit_with_settled_events_in_order_and_none_after() {
        let until = 300 * STATES_PER_MS;
        let mut s = session(until);
        let mut r = Recorder {
            settled: Vec::new(),
            views: 0,
            stop_after: None,
        };
        assert_eq!(s.run(&mut [&mut r]).expect("run"), StopReason::Limit);
        assert!(s.rcx().now() >= until);
        assert!(
            !r.settled.is_empty(),
            "the open ROM's power-on makes events"
        );
        assert!(r.settled.windows(2).all(|w| w[0].state <= w[1].state));
        assert!(r.settled.iter().all(|e| e.state <= until));
        // The power-on press is among them.
        assert!(r.settled.iter().any(|e| matches!(
            e.event,
            Event::Button {
                button: Button::OnOff,
                pressed: true
            }
        )));
    }

    #[test]
    fn commands_press_pause_step_and_quit() {
        let mut s = session(u64::MAX).paused(true);
        let start = s.rcx().now();
        let c = s.commands();
        assert!(c.send(Command::Step(20 * STATES_PER_MS)));
        assert!(c.send(Command::Quit));
        let mut r = Recorder {
            settled: Vec::new(),
            views: 0,
            stop_after: None,
        };
        assert_eq!(s.run(&mut [&mut r]).expect("run"), StopReason::Quit);
        // Quit is taken before the step runs: paused, nothing ran.
        assert_eq!(s.rcx().now(), start);

        let mut s = session(u64::MAX).paused(true);
        let start = s.rcx().now();
        let c = s.commands();
        c.send(Command::Step(20 * STATES_PER_MS));
        c.send(Command::Press(Button::Run));
        let mut r = Recorder {
            settled: Vec::new(),
            views: 0,
            stop_after: Some(2),
        };
        assert_eq!(s.run(&mut [&mut r]).expect("run"), StopReason::Quit);
        let now = s.rcx().now();
        assert!(
            (start + 20 * STATES_PER_MS..start + 21 * STATES_PER_MS).contains(&now),
            "one 20 ms step: {now}"
        );
        assert!(s.rcx().board().pressed(Button::Run), "held until released");
    }
}
