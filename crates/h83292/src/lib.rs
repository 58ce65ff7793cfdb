//! Hitachi H8/3292 microcontroller: the H8/300 CPU plus on-chip ROM and RAM,
//! the register field (FRT, TMR0/1, WDT, SCI, A/D, ports, system control),
//! the interrupt controller, sleep and software standby, and the scheduler
//! that runs the CPU until the next peripheral or board event.
//!
//! The board (motors, LCD, buttons, IR, RAM chip) is reached through the
//! [`External`] trait. See `docs/mcu.md` for the memory map, the scheduler
//! and how to add a peripheral.
pub use h8300;

/// φ, the clock the RCX runs its H8/3292 at (a 16 MHz crystal), in states
/// per second: the one definition of the emulator's clock rate.
pub const STATES_PER_SECOND: u64 = 16_000_000;
/// States per millisecond of φ.
pub const STATES_PER_MS: u64 = STATES_PER_SECOND / 1000;

mod adc;
mod bus;
mod counter;
mod external;
mod flags;
mod frt;
mod intc;
mod peripheral;
mod ports;
pub mod regs;
mod sched;
mod sci;
pub mod state_bytes;
pub mod testboard;
mod tmr;
mod wdt;

pub use bus::{
    vector, McuBus, EXT_RAM_START, MAX_EVENTS, RAM_END, RAM_SIZE, RAM_START, REG_START,
    RESERVED_START, ROM_END, ROM_SIZE,
};
pub use external::{External, Inputs, Parity, SciFrame, SciLine};
pub use tmr::EDGE_BATCH;

use h8300::{ccr, Cpu, Outcome, RunState};

/// Something the guest did or the chip went through, stamped with the state it happened at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum McuEvent {
    /// The word at `pc` is not an instruction (the CPU skipped it).
    IllegalInstruction { pc: u16, word: u16 },
    /// A word access at an odd address (bit 0 was ignored, as the hardware does).
    OddWordAccess { pc: u16, addr: u16 },
    /// A write to the on-chip ROM (dropped).
    RomWrite { pc: u16, addr: u16, value: u8 },
    /// An access to a reserved register or to 0xFB80–0xFD7F (reads 0xFF, writes dropped).
    UnmappedAccess { pc: u16, addr: u16, write: bool },
    /// SLEEP entered sleep mode (SSBY = 0).
    Sleep,
    /// SLEEP entered software standby (SSBY = 1): timers, SCI and A/D were reset.
    Standby,
    /// Software standby ended (NMI or IRQ); the state is after the STS settling time.
    Wake,
    /// A watchdog overflow in reset mode reset the chip.
    WatchdogReset,
}

/// Why [`Mcu::run_until`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum StopReason {
    /// `now` reached the limit.
    Limit,
    /// Events are queued and stop-on-events is set.
    Event,
}

/// Collects what [`External::deliver`] hands over, applied after it returns.
#[derive(Clone, Default)]
struct InputSink {
    frames: Vec<SciFrame>,
    pins: bool,
}

impl Inputs for InputSink {
    fn sci_receive(&mut self, frame: SciFrame) {
        self.frames.push(frame);
    }

    fn pins_changed(&mut self) {
        self.pins = true;
    }
}

/// The H8/3292 with its board `E`.
///
/// `Clone` and serde give the whole machine state (CPU with its prefetch,
/// memory, every module, the board); after deserializing one, call
/// [`Mcu::after_restore`] (docs/save-states.md).
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Mcu<E: External> {
    cpu: Cpu,
    bus: McuBus<E>,
    /// In software standby (clock stopped).
    standby: bool,
    /// Scratch for one `deliver` call, empty between calls: not state.
    #[serde(skip)]
    sink: InputSink,
    /// Compiled blocks (feature `jit`): not state.
    #[cfg(feature = "jit")]
    #[serde(skip)]
    jit: h8300::jit::Jit,
    /// Run interpreted only (the reference, for differential tests).
    #[cfg(feature = "jit")]
    #[serde(skip)]
    jit_off: bool,
}

/// Settling time in states for SYSCR.STS2–0 (11x taken as 131072, *verify*).
fn settle_states(syscr: u8) -> u64 {
    match (syscr >> 4) & 0x07 {
        0 => 8192,
        1 => 16384,
        2 => 32768,
        3 => 65536,
        _ => 131072,
    }
}

impl<E: External> Mcu<E> {
    /// A chip with ROM image `rom` on board `ext`, reset (PC from the vector at 0x0000) at state 0.
    pub fn new(rom: Box<[u8; ROM_SIZE]>, ext: E) -> Self {
        let mut m = Mcu {
            cpu: Cpu::new(),
            bus: McuBus::new(rom, ext),
            standby: false,
            sink: InputSink::default(),
            #[cfg(feature = "jit")]
            jit: h8300::jit::Jit::new(),
            #[cfg(feature = "jit")]
            jit_off: false,
        };
        m.cpu.reset(&mut m.bus);
        m
    }

    /// After a restore: forget the scheduler's cached deadlines and
    /// interrupt requests (rebuilt from the modules at the next service),
    /// so a state never depends on a cache being saved exactly.
    pub fn after_restore(&mut self) {
        self.bus.after_restore();
    }

    /// The on-chip ROM image the chip runs (for a save state's ROM check).
    pub fn rom(&self) -> &[u8; ROM_SIZE] {
        self.bus.rom()
    }

    /// External reset (the /RES pin): registers to reset values, CPU through the
    /// reset vector. RAM, the board and the state counter keep running.
    pub fn reset(&mut self) {
        self.chip_reset(true);
    }

    fn chip_reset(&mut self, external: bool) {
        self.standby = false;
        self.bus.reset_chip(external);
        self.bus.pc = self.cpu.pc;
        self.cpu.reset(&mut self.bus);
        self.bus.sched.invalidate();
    }

    /// States since power-on.
    pub fn now(&self) -> u64 {
        self.bus.now
    }

    /// The CPU.
    pub fn cpu(&self) -> &Cpu {
        &self.cpu
    }

    /// The CPU, mutably (tests, debuggers).
    pub fn cpu_mut(&mut self) -> &mut Cpu {
        &mut self.cpu
    }

    /// The board.
    pub fn ext(&self) -> &E {
        &self.bus.ext
    }

    /// The board, mutably.
    pub fn ext_mut(&mut self) -> &mut E {
        &mut self.bus.ext
    }

    /// The bus (timed accesses as the CPU makes them, through [`h8300::Bus`]).
    pub fn bus_mut(&mut self) -> &mut McuBus<E> {
        self.bus.sched.invalidate();
        &mut self.bus
    }

    /// CPU and bus together, e.g. for `cpu.jump(bus, pc)`.
    pub fn split(&mut self) -> (&mut Cpu, &mut McuBus<E>) {
        self.bus.sched.invalidate();
        (&mut self.cpu, &mut self.bus)
    }

    /// Read memory without side effects or time (registers as of their last update).
    pub fn peek(&self, addr: u16) -> u8 {
        self.bus.peek(addr)
    }

    /// Write memory without side effects or time (loaders); registers are not poked.
    pub fn poke(&mut self, addr: u16, value: u8) {
        self.bus.poke(addr, value)
    }

    /// Take the queued events, oldest first.
    pub fn drain_events(&mut self) -> impl Iterator<Item = (u64, McuEvent)> + '_ {
        self.bus.events.drain(..)
    }

    /// Events lost because the queue held [`MAX_EVENTS`].
    pub fn dropped_events(&self) -> u64 {
        self.bus.dropped_events
    }

    /// Make [`Mcu::run_until`] return [`StopReason::Event`] as soon as an event is queued.
    pub fn set_stop_on_events(&mut self, on: bool) {
        self.bus.stop_on_events = on;
    }

    /// Queue [`McuEvent::Sleep`] when SLEEP enters sleep mode (default on).
    /// An owner that ignores it turns it off, so that with stop-on-events
    /// [`Mcu::run_until`] does not return at every SLEEP of an idle firmware
    /// (emulation is the same either way; standby still queues `Standby`).
    pub fn set_sleep_events(&mut self, on: bool) {
        self.bus.sleep_events = on;
    }

    /// Request an NMI (the NMI pin; unused on the RCX, which has no NMI source but the WDT).
    pub fn raise_nmi(&mut self) {
        self.bus.intc.nmi = true;
        self.bus.sched.dirty = true;
    }

    /// Current level of timer output TMO`timer` (0 or 1).
    pub fn timer_level(&self, timer: u8) -> bool {
        if timer & 1 == 0 {
            self.bus.dev.tmr0.output_at(self.bus.now)
        } else {
            self.bus.dev.tmr1.output_at(self.bus.now)
        }
    }

    /// In software standby.
    pub fn in_standby(&self) -> bool {
        self.standby
    }

    /// What the CPU's JIT did so far (feature `jit`).
    #[cfg(feature = "jit")]
    pub fn jit_stats(&self) -> h8300::jit::JitStats {
        self.jit.stats()
    }

    /// The CPU's JIT (feature `jit`), e.g. to set its threshold.
    #[cfg(feature = "jit")]
    pub fn jit_mut(&mut self) -> &mut h8300::jit::Jit {
        &mut self.jit
    }

    /// Run with the JIT (the default with feature `jit`) or interpreted
    /// only, the reference the differential tests compare it with.
    #[cfg(feature = "jit")]
    pub fn set_jit(&mut self, on: bool) {
        self.jit_off = !on;
    }

    /// Run one instruction, interrupt entry or sleeping stretch (at least one state).
    pub fn step(&mut self) -> StopReason {
        let t = self.bus.now + 1;
        self.run_until(t)
    }

    /// Run until `now >= limit` (an instruction may end past it) or, with
    /// stop-on-events, until an event is queued.
    pub fn run_until(&mut self, limit: u64) -> StopReason {
        loop {
            // Everything due at `now` happens before anything else looks at the chip.
            if self.bus.now >= self.bus.ext.next_input() {
                self.deliver();
            }
            if self.bus.sched.dirty || self.bus.now >= self.bus.sched.deadline {
                self.bus.service();
            }
            if self.bus.wdt_reset.take().is_some() {
                self.bus.event(McuEvent::WatchdogReset);
                self.chip_reset(false);
                continue;
            }
            if self.bus.stop_on_events && !self.bus.events.is_empty() {
                return StopReason::Event;
            }
            if self.bus.now >= limit {
                return StopReason::Limit;
            }
            if self.standby {
                if self.bus.standby_wake() {
                    self.bus.now += settle_states(self.bus.syscr);
                    self.bus.reset_timers();
                    self.standby = false;
                    self.bus.event(McuEvent::Wake);
                    self.bus.service();
                    if self.bus.intc.pending != Some(vector::NMI) && self.cpu.ccr & ccr::I != 0 {
                        // Woken by an IRQ it may not take: resume after SLEEP (*verify*).
                        self.bus.pc = self.cpu.pc;
                        let pc = self.cpu.pc;
                        self.cpu.jump(&mut self.bus, pc);
                    }
                } else {
                    let t = self.bus.ext.next_input().min(limit);
                    self.bus.now = t.max(self.bus.now + 1);
                }
                continue;
            }
            if let Some(v) = self.bus.intc.pending {
                let masked = v != vector::NMI && self.cpu.ccr & ccr::I != 0;
                if !masked && !self.cpu.interrupts_blocked() {
                    self.bus.acknowledge(v);
                    self.bus.pc = self.cpu.pc;
                    self.cpu.exception(&mut self.bus, v);
                    continue;
                }
            }
            let target = self
                .bus
                .sched
                .deadline
                .min(self.bus.ext.next_input())
                .min(limit);
            if self.cpu.run_state() == RunState::Sleeping {
                self.bus.now = target.max(self.bus.now + 1);
                continue;
            }
            // A request is pending but masked by CCR.I: `Cpu::run` stops after
            // every CCR write (LDC/ANDC/ORC/XORC/RTE), the only way I clears,
            // so the CPU may run to the target. Right after such a write
            // (`interrupts_blocked`) exactly one instruction runs.
            self.bus.masked = self.cpu.ccr & ccr::I != 0;
            self.bus.stop = if self.bus.intc.pending.is_some() && self.cpu.interrupts_blocked() {
                0
            } else {
                target
            };
            self.run_cpu();
        }
    }

    /// The hot loop: instructions until `now >= stop` (at least one), or
    /// until the CPU stops early (SLEEP, an undefined word, a CCR write).
    /// A register access sets `stop = 0`, so the loop around this sees
    /// every boundary that `step` in a loop would.
    fn run_cpu(&mut self) {
        let out = if self.bus.now >= self.bus.stop {
            self.bus.pc = self.cpu.pc;
            self.cpu.step(&mut self.bus)
        } else {
            #[cfg(feature = "jit")]
            let out = if self.jit_off {
                self.cpu
                    .run_outcome(&mut self.bus, McuBus::before_instruction)
            } else {
                self.cpu
                    .run_jit(&mut self.bus, &mut self.jit, McuBus::before_instruction)
                    .1
            };
            #[cfg(not(feature = "jit"))]
            let out = self
                .cpu
                .run_outcome(&mut self.bus, McuBus::before_instruction);
            out
        };
        match out {
            Outcome::Executed => {}
            Outcome::Illegal { pc, word } => {
                self.bus.event(McuEvent::IllegalInstruction { pc, word })
            }
            Outcome::Sleep => self.enter_sleep(),
        }
    }

    fn enter_sleep(&mut self) {
        if self.bus.syscr & bus::SYSCR_SSBY != 0 {
            self.standby = true;
            self.bus.reset_timers();
            self.bus.event(McuEvent::Standby);
        } else {
            // Sleep mode changes no module, request or deadline: the cached
            // ones stay exact (standby's `reset_timers` marks everything).
            if self.bus.sleep_events {
                self.bus.event(McuEvent::Sleep);
            }
        }
    }

    fn deliver(&mut self) {
        let mut sink = std::mem::take(&mut self.sink);
        let now = self.bus.now;
        self.bus.ext.deliver(now, &mut sink);
        for f in sink.frames.drain(..) {
            self.bus.sci_receive(f);
        }
        if std::mem::take(&mut sink.pins) {
            self.bus.sample_irqs();
        }
        self.sink = sink;
        // Received frames mark the SCI stale; pins touch no module.
        self.bus.sched.dirty = true;
    }
}
