//! The MCU's bus side: memory map, access costs, register-field dispatch
//! and the system registers; it owns the modules ([`Peripherals`]), the
//! interrupt controller ([`crate::intc`]) and the scheduler ([`crate::sched`]).
//!
//! Everything but the CPU lives here so that `cpu.step(&mut bus)` borrows
//! the two disjointly. Each access charges its states into `now` as it
//! happens; a peripheral register access sees `now` at the start of its bus
//! cycle (the low byte of a word access 3 states later).

use std::collections::VecDeque;

use h8300::{AccessKind, Bus};

pub use crate::intc::vector;
use crate::intc::Intc;
use crate::peripheral::{bit, Io, Peripherals};
use crate::sched::Scheduler;
use crate::{regs, External, McuEvent};

/// Size of the on-chip mask ROM.
pub const ROM_SIZE: usize = 0x4000;
/// First address after the on-chip ROM.
pub const ROM_END: u16 = 0x4000;
/// First address of the external SRAM area (0x4000–0x7FFF is external too).
pub const EXT_RAM_START: u16 = 0x8000;
/// First reserved address (on-chip RAM of bigger parts).
pub const RESERVED_START: u16 = 0xFB80;
/// First on-chip RAM address.
pub const RAM_START: u16 = 0xFD80;
/// First address after the on-chip RAM (0xFF80–0xFF87 is external).
pub const RAM_END: u16 = 0xFF80;
/// Size of the on-chip RAM.
pub const RAM_SIZE: usize = 0x200;
/// First on-chip register address.
pub const REG_START: u16 = 0xFF88;

/// States of an on-chip ROM/RAM access (byte or word).
pub const ONCHIP_STATES: u64 = 2;
/// States of a register-field byte access (a word is two of them).
pub const REG_BYTE_STATES: u64 = 3;
/// States of an external byte access before wait states.
pub const EXT_BYTE_STATES: u64 = 3;

/// SYSCR software standby.
pub const SYSCR_SSBY: u8 = 0x80;
/// SYSCR external-reset flag (read-only).
pub const SYSCR_XRST: u8 = 0x08;
/// SYSCR bit 1 reads 1.
const SYSCR_FIXED: u8 = 0x02;
/// SYSCR RAM enable.
pub const SYSCR_RAME: u8 = 0x01;
/// SYSCR after reset.
const SYSCR_RESET: u8 = 0x0B;
/// STCR bits 7–3 read 1.
const STCR_FIXED: u8 = 0xF8;
/// WSCR after reset (pin-wait mode).
const WSCR_RESET: u8 = 0x08;
/// MDCR read value in mode 2.
pub const MDCR_MODE2: u8 = 0xE2;
/// Queued events beyond this are counted, not stored.
pub const MAX_EVENTS: usize = 1 << 16;

/// Everything of the MCU except the CPU.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct McuBus<E: External> {
    pub(crate) now: u64,
    /// The run loop's inner loop leaves when `now >= stop`.
    pub(crate) stop: u64,
    /// CCR.I was set when the current run began (it stays so: the CPU's run
    /// ends at every CCR write), so no maskable request can be taken
    /// before the run ends. Set by the run loop before each run.
    #[serde(skip)]
    pub(crate) masked: bool,
    /// Cached deadlines of the modules.
    pub(crate) sched: Scheduler,
    /// PC of the instruction being executed, for event reports.
    pub(crate) pc: u16,
    /// On-chip ROM and RAM, held inline so an access needs no pointer load.
    #[serde(with = "crate::state_bytes::array")]
    rom: [u8; ROM_SIZE],
    #[serde(with = "crate::state_bytes::array")]
    ram: [u8; RAM_SIZE],
    pub(crate) ext: E,
    /// States of an external byte cycle: 3 plus WSCR's wait states.
    ext_byte: u64,
    /// States of an external word (two byte cycles): `2 * ext_byte`, kept with it.
    ext_word: u64,
    /// The register-field modules.
    pub(crate) dev: Peripherals,
    /// NMI, IRQ0–2 and the pending request.
    pub(crate) intc: Intc,
    wscr: u8,
    stcr: u8,
    pub(crate) syscr: u8,
    /// Bytes of on-chip RAM mapped: [`RAM_SIZE`] while SYSCR.RAME is set,
    /// else 0 (so the hot path's RAM check is one compare).
    ram_len: usize,
    /// A watchdog overflow asked for a chip reset at this state.
    pub(crate) wdt_reset: Option<u64>,
    pub(crate) events: VecDeque<(u64, McuEvent)>,
    pub(crate) stop_on_events: bool,
    /// Queue [`McuEvent::Sleep`] at each SLEEP into sleep mode (on by default).
    pub(crate) sleep_events: bool,
    pub(crate) dropped_events: u64,
    /// Words the CPU's compiled blocks depend on (feature `jit`;
    /// docs/jit.md): not state (a loaded or cloned machine compiles again).
    /// Dirty when a watched word was written or fetch costs changed (WSCR,
    /// SYSCR, reset): the CPU's blocks are dropped before the next one runs.
    #[cfg(feature = "jit")]
    #[serde(skip, default = "h8300::jit::CodeWatch::dirty_from_start")]
    watch: h8300::jit::CodeWatch,
}

impl<E: External> McuBus<E> {
    pub(crate) fn new(rom: Box<[u8; ROM_SIZE]>, ext: E) -> Self {
        let mut b = McuBus {
            now: 0,
            stop: 0,
            masked: false,
            sched: Scheduler::new(),
            pc: 0,
            rom: *rom,
            ram: [0; RAM_SIZE],
            ext,
            ext_byte: EXT_BYTE_STATES,
            ext_word: 2 * EXT_BYTE_STATES,
            dev: Peripherals::new(0),
            intc: Intc::new(),
            wscr: WSCR_RESET,
            stcr: STCR_FIXED,
            syscr: SYSCR_RESET,
            ram_len: RAM_SIZE,
            wdt_reset: None,
            events: VecDeque::new(),
            stop_on_events: false,
            sleep_events: true,
            dropped_events: 0,
            #[cfg(feature = "jit")]
            watch: h8300::jit::CodeWatch::dirty_from_start(),
        };
        b.dev.tmr0.set_report(b.ext.wants_timer_output(0));
        b.dev.tmr1.set_report(b.ext.wants_timer_output(1));
        b.sample_irqs();
        b
    }

    /// The on-chip ROM image.
    pub fn rom(&self) -> &[u8; ROM_SIZE] {
        &self.rom
    }

    /// After a restore: derived fields from their registers (the RAM
    /// window from SYSCR.RAME) and every cached deadline stale.
    pub(crate) fn after_restore(&mut self) {
        self.map_ram();
        self.sched.invalidate();
    }

    /// Current state count.
    pub fn now(&self) -> u64 {
        self.now
    }

    /// The board.
    pub fn ext(&self) -> &E {
        &self.ext
    }

    /// The board, mutably.
    pub fn ext_mut(&mut self) -> &mut E {
        &mut self.ext
    }

    /// Apply what a module signalled during a call.
    #[inline]
    fn signals(&mut self, nmi: bool, chip_reset: Option<u64>, irq_pins: bool) {
        if nmi {
            self.intc.nmi = true;
        }
        if let Some(t) = chip_reset {
            self.wdt_reset = Some(t);
            self.stop = 0;
        }
        if irq_pins {
            self.sample_irqs();
        }
    }

    /// Reset every module that software standby resets, at `now`
    /// (used by reset and by software standby, which keeps ports, SYSCR and the IRQ setup).
    pub(crate) fn reset_timers(&mut self) {
        let mut io = Io::new(self.now, &mut self.ext);
        self.dev.reset_standby(&mut io);
        self.sched.invalidate();
    }

    /// Chip reset at `now`: all registers to reset values (RAM and `now` kept).
    pub(crate) fn reset_chip(&mut self, external: bool) {
        self.reset_timers();
        let now = self.now;
        self.dev.tmr0.set_icks(false, now, &mut self.ext);
        self.dev.tmr1.set_icks(false, now, &mut self.ext);
        let mut io = Io::new(now, &mut self.ext);
        self.dev.reset_kept(&mut io);
        self.wscr = WSCR_RESET;
        self.ext_byte = EXT_BYTE_STATES;
        self.ext_word = 2 * EXT_BYTE_STATES;
        self.stcr = STCR_FIXED;
        self.syscr = if external {
            SYSCR_RESET
        } else {
            SYSCR_RESET & !SYSCR_XRST
        };
        self.map_ram();
        #[cfg(feature = "jit")]
        self.watch.mark_dirty();
        self.intc.reset();
        self.wdt_reset = None;
        self.sample_irqs();
    }

    /// Queue an event at the current state.
    pub(crate) fn event(&mut self, e: McuEvent) {
        if self.events.len() < MAX_EVENTS {
            self.events.push_back((self.now, e));
        } else {
            self.dropped_events += 1;
        }
        if self.stop_on_events {
            self.stop = 0;
        }
    }

    /// Re-read the IRQ pins (P4) and latch falling edges of edge-sensed IRQs.
    pub(crate) fn sample_irqs(&mut self) {
        let pins = self.ext.port_pins(4, self.now);
        self.intc.sample(self.dev.ports.level(4, pins));
        self.sched.dirty = true;
    }

    /// Whether NMI or an IER-enabled IRQ asks to leave software standby.
    pub(crate) fn standby_wake(&self) -> bool {
        self.intc.standby_wake()
    }

    /// The interrupt `vector` is being taken: clear its edge latch (NMI, IRQs).
    pub(crate) fn acknowledge(&mut self, v: u8) {
        if self.intc.acknowledge(v) {
            self.sched.dirty = true;
        }
    }

    /// The CPU's `cont` in the MCU's run loop: note the PC of the
    /// instruction about to run (for fault reports) and go on while `now`
    /// is before the run's `stop`.
    #[inline(always)]
    pub(crate) fn before_instruction(&mut self, pc: u16) -> bool {
        self.pc = pc;
        self.now < self.stop
    }

    /// Bring peripherals that are due up to `now`, recompute the deadline and the pending request.
    pub(crate) fn service(&mut self) {
        let mut io = Io::new(self.now, &mut self.ext);
        self.sched.service(&mut self.dev, &mut io);
        let (nmi, reset, pins) = (io.nmi, io.chip_reset, io.irq_pins);
        self.signals(nmi, reset, pins);
        self.intc.pending = self.intc.choose(self.sched.request());
    }

    /// Hand a received frame to the SCI (at its end, which is ≤ now).
    pub(crate) fn sci_receive(&mut self, frame: crate::SciFrame) {
        self.dev.sci.sync(self.now, &mut self.ext);
        self.dev.sci.receive(frame);
        self.sched.dirty = true;
        self.sched.touch(bit::SCI);
    }

    // ---- memory map -------------------------------------------------------

    #[inline]
    fn ext_read8(&mut self, addr: u16) -> u8 {
        let v = self.ext.bus_read(addr, self.now);
        self.now += self.ext_byte;
        v
    }

    #[inline]
    fn ext_write8(&mut self, addr: u16, value: u8) {
        #[cfg(feature = "jit")]
        self.code_write(addr);
        self.ext.bus_write(addr, value, self.now);
        self.now += self.ext_byte;
    }

    /// Byte read of external RAM (0x8000–0xFB7F): straight from the board's
    /// SRAM when it offers it, else through `bus_read`. Same cost either way.
    #[inline(always)]
    fn ext_ram_read8(&mut self, addr: u16) -> u8 {
        let now = self.now;
        self.now += self.ext_byte;
        match self.ext.sram() {
            Some(m) => m[usize::from(addr & 0x7FFF)],
            None => self.ext.bus_read(addr, now),
        }
    }

    /// Word read of external RAM (even `addr` in 0x8000–0xFB7F): two byte cycles.
    #[inline(always)]
    fn ext_ram_read16(&mut self, addr: u16) -> u16 {
        if let Some(m) = self.ext.sram() {
            let i = usize::from(addr & 0x7FFE);
            let v = u16::from_be_bytes([m[i], m[i | 1]]);
            self.now += self.ext_word;
            return v;
        }
        let hi = self.ext_read8(addr);
        let lo = self.ext_read8(addr | 1);
        u16::from_be_bytes([hi, lo])
    }

    /// Byte write of external RAM (0x8000–0xFB7F): a plain store below the
    /// board's [`External::sram_write_limit`], else through `bus_write`.
    #[inline(always)]
    fn ext_ram_write8(&mut self, addr: u16, value: u8) {
        let limit = self.ext.sram_write_limit();
        if addr < limit {
            #[cfg(feature = "jit")]
            self.code_write(addr);
            if let Some(m) = self.ext.sram() {
                m[usize::from(addr & 0x7FFF)] = value;
                self.now += self.ext_byte;
                return;
            }
        }
        self.ext_write8(addr, value)
    }

    /// Word write of external RAM (even `addr` in 0x8000–0xFB7F): two byte
    /// cycles, high byte first; one store pair when both are below the limit.
    #[inline(always)]
    fn ext_ram_write16(&mut self, addr: u16, hi: u8, lo: u8) {
        let limit = self.ext.sram_write_limit();
        if addr | 1 < limit {
            #[cfg(feature = "jit")]
            self.code_write(addr);
            if let Some(m) = self.ext.sram() {
                let i = usize::from(addr & 0x7FFE);
                m[i] = hi;
                m[i | 1] = lo;
                self.now += self.ext_word;
                return;
            }
        }
        self.ext_ram_write8(addr, hi);
        self.ext_ram_write8(addr | 1, lo);
    }

    #[inline(always)]
    fn ram_on(&self) -> bool {
        self.syscr & SYSCR_RAME != 0
    }

    /// Keep `ram_len` in step with SYSCR.RAME (after every SYSCR write).
    fn map_ram(&mut self) {
        let len = if self.ram_on() { RAM_SIZE } else { 0 };
        #[cfg(feature = "jit")]
        if len != self.ram_len {
            // Code at 0xFD80–0xFF7F is now other memory.
            self.watch.mark_dirty();
        }
        self.ram_len = len;
    }

    /// Byte read of 0xFB80–0xFFFF.
    fn read8_high(&mut self, addr: u16) -> u8 {
        if addr >= REG_START {
            let v = self.reg_read(addr);
            self.now += REG_BYTE_STATES;
            v
        } else if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            self.now += ONCHIP_STATES;
            self.ram[usize::from(addr - RAM_START)]
        } else if addr < RAM_START {
            self.unmapped(addr, false);
            self.now += self.ext_byte;
            0xFF
        } else {
            self.ext_read8(addr)
        }
    }

    fn write8_high(&mut self, addr: u16, value: u8) {
        if addr >= REG_START {
            self.reg_write(addr, value);
            self.now += REG_BYTE_STATES;
        } else if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            #[cfg(feature = "jit")]
            self.code_write(addr);
            self.ram[usize::from(addr - RAM_START)] = value;
            self.now += ONCHIP_STATES;
        } else if addr < RAM_START {
            self.unmapped(addr, true);
            self.now += self.ext_byte;
        } else {
            self.ext_write8(addr, value);
        }
    }

    #[cold]
    fn unmapped(&mut self, addr: u16, write: bool) {
        let pc = self.pc;
        self.event(McuEvent::UnmappedAccess { pc, addr, write });
    }

    #[cold]
    fn rom_write(&mut self, addr: u16, value: u8) {
        let pc = self.pc;
        self.event(McuEvent::RomWrite { pc, addr, value });
    }

    #[cold]
    fn odd_word(&mut self, addr: u16) -> u16 {
        let pc = self.pc;
        self.event(McuEvent::OddWordAccess { pc, addr });
        addr & 0xFFFE
    }

    // ---- register field ---------------------------------------------------

    /// Register-field byte read at `now` (the caller charges the states).
    ///
    /// A read does not end the CPU's run (`stop` is kept): it changes no
    /// flag or enable, and whatever its sync makes happen was due at or
    /// before `now`, so the cached deadline already ends the run at this
    /// instruction's boundary; its sync can only move a module's next event
    /// later, so marking the module stale suffices (refreshed at the next
    /// service pass). A module whose reads may act (the WDT) ends the run.
    fn reg_read(&mut self, addr: u16) -> u8 {
        self.sched.touch(Peripherals::owner(addr));
        let mut io = Io::new(self.now, &mut self.ext);
        if let Some((v, ends_run)) = self.dev.read(addr, &mut io) {
            let (nmi, reset, pins) = (io.nmi, io.chip_reset, io.irq_pins);
            if ends_run {
                self.sched.dirty = true;
                self.stop = 0;
            }
            self.signals(nmi, reset, pins);
            return v;
        }
        match addr {
            regs::WSCR | regs::STCR | regs::SYSCR | regs::MDCR | regs::ISCR | regs::IER => {
                self.peek_reg(addr)
            }
            _ => {
                self.unmapped(addr, false);
                0xFF
            }
        }
    }

    /// Register-field byte write at `now` (the caller charges the states).
    ///
    /// A module's write is settled in place ([`McuBus::settle_write`]); the
    /// system registers and any signal (NMI, reset, IRQ pins) end the run.
    fn reg_write(&mut self, addr: u16, v: u8) {
        let owner = Peripherals::owner(addr);
        self.sched.touch(owner);
        let now = self.now;
        let mut io = Io::new(now, &mut self.ext);
        if self.dev.write(addr, v, &mut io) {
            let (nmi, reset, pins) = (io.nmi, io.chip_reset, io.irq_pins);
            if nmi || reset.is_some() || pins {
                self.sched.dirty = true;
                self.stop = 0;
                self.signals(nmi, reset, pins);
            } else {
                self.settle_write();
            }
            return;
        }
        self.sched.dirty = true;
        self.stop = 0;
        match addr {
            regs::MDCR => log::debug!("write {v:#04x} to read-only {addr:#06x} ignored"),
            regs::WSCR => {
                self.wscr = v;
                // Programmable wait mode (WMS1–0 = 00) inserts WC1–0 waits; the
                // RCX drives no /WAIT, so the pin modes insert none.
                let wait = if v & 0x0C == 0 {
                    u64::from(v & 0x03)
                } else {
                    0
                };
                #[cfg(feature = "jit")]
                if self.ext_byte != EXT_BYTE_STATES + wait {
                    // Blocks in external memory were compiled with the old cost.
                    self.watch.mark_dirty();
                }
                self.ext_byte = EXT_BYTE_STATES + wait;
                self.ext_word = 2 * self.ext_byte;
            }
            regs::STCR => {
                // STCR.ICKS1–0 switch the 8-bit timers' clocks.
                self.sched.touch(bit::TMR0 | bit::TMR1);
                self.stcr = v | STCR_FIXED;
                self.dev.tmr0.set_icks(v & 0x01 != 0, now, &mut self.ext);
                self.dev.tmr1.set_icks(v & 0x02 != 0, now, &mut self.ext);
            }
            regs::SYSCR => {
                self.syscr = (v & !SYSCR_XRST) | (self.syscr & SYSCR_XRST) | SYSCR_FIXED;
                self.map_ram();
            }
            _ if Intc::owns(addr) => self.intc.write(addr, v),
            _ => self.unmapped(addr, true),
        }
    }

    /// After a module's register write, without ending the CPU's run when
    /// nothing requires it: the written (stale) modules' next events and
    /// requests are asked again now, the run's `stop` comes down to the new
    /// deadline and to the board's next input (a write may send a frame the
    /// board hears), and a changed request set ends the run unless CCR.I
    /// masks every request until the run ends anyway ([`McuBus::masked`]);
    /// `dirty` then makes the run loop choose the pending vector again.
    /// The run loop sees every boundary it would see had the write ended
    /// the run (docs/mcu.md, "Register writes").
    fn settle_write(&mut self) {
        let changed = self.sched.refresh_now::<E>(&self.dev);
        if changed {
            self.sched.dirty = true;
            if !self.masked {
                self.stop = 0;
                return;
            }
        }
        let next = self.sched.deadline.min(self.ext.next_input());
        self.stop = self.stop.min(next);
    }

    /// Register value without side effects (as of the modules' last sync).
    pub fn peek_reg(&self, addr: u16) -> u8 {
        if let Some(v) = self.dev.peek::<E>(addr) {
            return v;
        }
        match addr {
            regs::WSCR => self.wscr,
            regs::STCR => self.stcr | STCR_FIXED,
            regs::SYSCR => self.syscr | SYSCR_FIXED,
            regs::MDCR => MDCR_MODE2,
            _ if Intc::owns(addr) => self.intc.peek(addr),
            _ => 0xFF,
        }
    }

    /// Debugger/loader read: no side effects, no time.
    pub fn peek(&self, addr: u16) -> u8 {
        if addr < ROM_END {
            self.rom[usize::from(addr)]
        } else if addr >= REG_START {
            self.peek_reg(addr)
        } else if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            self.ram[usize::from(addr - RAM_START)]
        } else if (RESERVED_START..RAM_START).contains(&addr) {
            0xFF
        } else {
            self.ext.peek(addr)
        }
    }

    /// Loader write: ROM image, on-chip RAM or external memory; registers and
    /// reserved addresses are left alone. No side effects, no time.
    pub fn poke(&mut self, addr: u16, value: u8) {
        #[cfg(feature = "jit")]
        self.code_write(addr);
        if addr < ROM_END {
            self.rom[usize::from(addr)] = value;
        } else if addr >= REG_START || (RESERVED_START..RAM_START).contains(&addr) {
            log::debug!("poke {value:#04x} to {addr:#06x} ignored");
        } else if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            self.ram[usize::from(addr - RAM_START)] = value;
        } else {
            self.ext.poke(addr, value);
        }
    }
}

impl<E: External> McuBus<E> {
    /// Word read outside the two hot regions (external RAM, on-chip ROM).
    #[inline(never)]
    fn read16_slow(&mut self, addr: u16) -> u16 {
        let addr = if addr & 1 != 0 {
            self.odd_word(addr)
        } else {
            addr
        };
        if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            self.now += ONCHIP_STATES;
            let i = usize::from(addr - RAM_START);
            return u16::from_be_bytes([self.ram[i], self.ram[i + 1]]);
        }
        if addr < ROM_END {
            self.now += ONCHIP_STATES;
            let i = usize::from(addr);
            return u16::from_be_bytes([self.rom[i], self.rom[i + 1]]);
        }
        if addr < RESERVED_START {
            let hi = self.ext_read8(addr);
            let lo = self.ext_read8(addr | 1);
            return u16::from_be_bytes([hi, lo]);
        }
        let hi = self.read8_high(addr);
        let lo = self.read8_high(addr | 1);
        u16::from_be_bytes([hi, lo])
    }

    /// A word write a module takes whole (the WDT's password words).
    fn reg_write_word(&mut self, addr: u16, value: u16) -> bool {
        let mut io = Io::new(self.now, &mut self.ext);
        if !self.dev.write_word(addr, value, &mut io) {
            return false;
        }
        let (nmi, reset, pins) = (io.nmi, io.chip_reset, io.irq_pins);
        self.sched.dirty = true;
        self.sched.touch(Peripherals::owner(addr));
        self.stop = 0;
        self.signals(nmi, reset, pins);
        true
    }

    /// Word write outside external RAM.
    #[inline(never)]
    fn write16_slow(&mut self, addr: u16, value: u16) {
        let addr = if addr & 1 != 0 {
            self.odd_word(addr)
        } else {
            addr
        };
        let [hi, lo] = value.to_be_bytes();
        if (RAM_START..RAM_END).contains(&addr) && self.ram_on() {
            #[cfg(feature = "jit")]
            self.code_write(addr);
            self.now += ONCHIP_STATES;
            let i = usize::from(addr - RAM_START);
            self.ram[i] = hi;
            self.ram[i + 1] = lo;
        } else if addr < ROM_END {
            self.now += ONCHIP_STATES;
            self.rom_write(addr, hi);
            self.rom_write(addr | 1, lo);
        } else if addr < RESERVED_START {
            self.ext_write8(addr, hi);
            self.ext_write8(addr | 1, lo);
        } else if addr >= REG_START && self.reg_write_word(addr, value) {
            self.now += 2 * REG_BYTE_STATES;
        } else {
            self.write8_high(addr, hi);
            self.write8_high(addr | 1, lo);
        }
    }

    /// Byte read outside external RAM and on-chip ROM.
    #[inline(never)]
    fn read8_slow(&mut self, addr: u16) -> u8 {
        if addr >= RESERVED_START {
            self.read8_high(addr)
        } else {
            self.ext_read8(addr)
        }
    }

    /// Byte write outside external RAM.
    #[inline(never)]
    fn write8_slow(&mut self, addr: u16, value: u8) {
        if addr >= RESERVED_START {
            self.write8_high(addr, value)
        } else if addr < ROM_END {
            self.now += ONCHIP_STATES;
            self.rom_write(addr, value)
        } else {
            self.ext_write8(addr, value)
        }
    }
}

impl<E: External> McuBus<E> {
    /// Index into the on-chip RAM of `addr`, when it is there and enabled (SYSCR.RAME).
    #[inline(always)]
    fn ram_index(&self, addr: u16) -> Option<usize> {
        let i = usize::from(addr.wrapping_sub(RAM_START));
        // `ram_len` is 0 or RAM_SIZE; the mask only spares a bounds check.
        (i < self.ram_len).then_some(i & (RAM_SIZE - 1))
    }
}

/// External SRAM where firmware runs (0x8000–0xFB7F): the common case, checked first.
#[inline(always)]
fn in_ext_ram(addr: u16) -> bool {
    addr.wrapping_sub(EXT_RAM_START) < RESERVED_START - EXT_RAM_START
}

impl<E: External> Bus for McuBus<E> {
    #[inline(always)]
    fn read8(&mut self, addr: u16) -> u8 {
        if in_ext_ram(addr) {
            return self.ext_ram_read8(addr);
        }
        if let Some(i) = self.ram_index(addr) {
            self.now += ONCHIP_STATES;
            return self.ram[i];
        }
        if addr < ROM_END {
            self.now += ONCHIP_STATES;
            return self.rom[usize::from(addr)];
        }
        self.read8_slow(addr)
    }

    #[inline(always)]
    fn write8(&mut self, addr: u16, value: u8) {
        if in_ext_ram(addr) {
            return self.ext_ram_write8(addr, value);
        }
        if let Some(i) = self.ram_index(addr) {
            #[cfg(feature = "jit")]
            self.code_write(addr);
            self.now += ONCHIP_STATES;
            self.ram[i] = value;
            return;
        }
        self.write8_slow(addr, value)
    }

    #[inline(always)]
    fn read16(&mut self, addr: u16, _kind: AccessKind) -> u16 {
        if addr & 1 == 0 {
            if in_ext_ram(addr) {
                return self.ext_ram_read16(addr);
            }
            if addr < ROM_END {
                self.now += ONCHIP_STATES;
                let i = usize::from(addr);
                return u16::from_be_bytes([self.rom[i], self.rom[i + 1]]);
            }
            if let Some(i) = self.ram_index(addr) {
                self.now += ONCHIP_STATES;
                let i = i & (RAM_SIZE - 2);
                return u16::from_be_bytes([self.ram[i], self.ram[i | 1]]);
            }
        }
        self.read16_slow(addr)
    }

    #[inline(always)]
    fn write16(&mut self, addr: u16, value: u16, _kind: AccessKind) {
        if addr & 1 == 0 {
            let [hi, lo] = value.to_be_bytes();
            if in_ext_ram(addr) {
                self.ext_ram_write16(addr, hi, lo);
                return;
            }
            if let Some(i) = self.ram_index(addr) {
                #[cfg(feature = "jit")]
                self.code_write(addr);
                self.now += ONCHIP_STATES;
                let i = i & (RAM_SIZE - 2);
                self.ram[i] = hi;
                self.ram[i | 1] = lo;
                return;
            }
        }
        self.write16_slow(addr, value)
    }

    #[inline(always)]
    fn internal(&mut self, states: u32) {
        self.now += u64::from(states);
    }

    /// The CPU made a word access (data, stack, `@@aa:8` entry) at an odd
    /// address or jumped to one: report `OddWordAccess`; the access itself
    /// then goes to the even address, as on the hardware.
    #[inline(always)]
    fn odd_address(&mut self, addr: u16, _kind: AccessKind) {
        self.odd_word(addr);
    }

    #[cfg(feature = "jit")]
    #[inline(always)]
    fn run_budget(&self) -> u64 {
        self.stop.saturating_sub(self.now)
    }

    /// On-chip ROM and RAM (2 states) and the board's SRAM when it offers
    /// it (an external word); 0x4000–0x7FFF, the register field, the
    /// reserved area and 0xFF80–0xFF87 are fetched through the bus.
    #[cfg(feature = "jit")]
    fn fetch_cost(&mut self, addr: u16) -> Option<u8> {
        if addr < ROM_END || self.ram_index(addr).is_some() {
            Some(ONCHIP_STATES as u8)
        } else if in_ext_ram(addr) && self.ext.sram().is_some() {
            u8::try_from(self.ext_word).ok()
        } else {
            None
        }
    }

    #[cfg(feature = "jit")]
    fn code_peek(&mut self, addr: u16) -> u16 {
        u16::from_be_bytes([self.peek(addr), self.peek(addr | 1)])
    }

    #[cfg(feature = "jit")]
    fn watch_code(&mut self, addr: u16) {
        self.watch.set(addr);
    }

    /// The on-chip RAM (while SYSCR.RAME maps it) and the board's SRAM
    /// when it offers it (writable below its write limit), as the
    /// accesses above treat them.
    #[cfg(feature = "jit")]
    fn fast_memory(&mut self) -> Option<h8300::jit::FastMemory> {
        use h8300::jit::FastRegion;
        let ram = FastRegion {
            mem: self.ram.as_mut_ptr(),
            base: u32::from(RAM_START),
            len: self.ram_len as u32,
            write_len: self.ram_len as u32,
            byte_states: ONCHIP_STATES as u32,
            word_states: ONCHIP_STATES as u32,
        };
        let limit = self.ext.sram_write_limit();
        let (byte, word) = (self.ext_byte as u32, self.ext_word as u32);
        let sram = match self.ext.sram() {
            Some(m) => FastRegion {
                mem: m.as_mut_ptr(),
                base: u32::from(EXT_RAM_START),
                len: u32::from(RESERVED_START - EXT_RAM_START),
                write_len: u32::from(limit.clamp(EXT_RAM_START, RESERVED_START) - EXT_RAM_START),
                byte_states: byte,
                word_states: word,
            },
            None => FastRegion::NONE,
        };
        Some(h8300::jit::FastMemory {
            now: &mut self.now,
            watch: self.watch.bits(),
            regions: [ram, sram],
        })
    }

    #[cfg(feature = "jit")]
    #[inline(always)]
    fn code_dirty(&self) -> bool {
        self.watch.is_dirty()
    }

    #[cfg(feature = "jit")]
    #[inline(always)]
    fn take_code_dirty(&mut self) -> bool {
        self.watch.take_dirty()
    }

    #[cfg(feature = "jit")]
    #[inline(always)]
    fn instruction_start(&mut self, pc: u16) {
        self.pc = pc;
    }
}

#[cfg(feature = "jit")]
impl<E: External> McuBus<E> {
    /// A write to `addr` is about to be made: compiled code of a watched
    /// word is stale (the block in flight leaves after the instruction).
    #[inline(always)]
    fn code_write(&mut self, addr: u16) {
        self.watch.note_write(addr);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testboard::TestBoard;
    use crate::{Parity, SciFrame};

    fn bus() -> McuBus<TestBoard> {
        McuBus::new(Box::new([0; ROM_SIZE]), TestBoard::new())
    }

    /// Every source maps to its vector, and lower vectors win (h83292-rcx-board.md §2.1–2.2).
    #[test]
    fn every_source_and_priority() {
        let mut b = bus();
        // Make every source pending at once.
        b.write8(regs::ISCR, 0x00); // all IRQs level-sensed
        b.ext.pins[4] = 0x00;
        b.sample_irqs();
        b.write8(regs::IER, 0x07);
        b.write8(regs::FRT_TIER, 0x0E);
        b.write8(regs::TMR0_TCR, 0xE1); // all enables, φ/8
        b.write8(regs::TMR1_TCR, 0xE1);
        b.write8(regs::SCI_SCR, 0xD4); // TIE RIE RE TEIE
        b.write8(regs::AD_ADCSR, 0x60);
        b.write16(regs::WDT_TCSR, 0xA520, AccessKind::Word); // interval, TME, φ/2
        b.now = 0x80_000; // FRT/TMR matched and overflowed, A/D done, WDT overflowed
        let frame = SciFrame {
            data: 1,
            data_bits: 8,
            parity: Parity::None,
            stop_bits: 1,
            bit_states: 8192,
            start: 0,
            garbled: false,
        };
        b.sci_receive(frame); // RDRF
        b.sci_receive(frame); // ORER
        b.intc.nmi = true;
        b.service();
        let mut order = Vec::new();
        while let Some(v) = b.intc.pending {
            order.push(v);
            // Silence exactly that source.
            match v {
                vector::NMI => b.intc.nmi = false,
                4..=6 => {
                    let ier = b.read8(regs::IER) & !(1 << (v - 4));
                    b.write8(regs::IER, ier);
                }
                16..=18 => {
                    let t = b.read8(regs::FRT_TIER) & !(0x08 >> (v - 16));
                    b.write8(regs::FRT_TIER, t);
                }
                19..=24 => {
                    let reg = if v < 22 {
                        regs::TMR0_TCR
                    } else {
                        regs::TMR1_TCR
                    };
                    let bit = [0x40, 0x80, 0x20][usize::from((v - 19) % 3)];
                    let t = b.read8(reg) & !bit;
                    b.write8(reg, t);
                }
                27 => {
                    let s = b.read8(regs::SCI_SSR);
                    b.write8(regs::SCI_SSR, s & !0x38);
                }
                28 => {
                    let s = b.read8(regs::SCI_SSR);
                    b.write8(regs::SCI_SSR, s & !0x40);
                }
                29 => b.write8(regs::SCI_SCR, 0x54),
                30 => b.write8(regs::SCI_SCR, 0x50),
                vector::ADI => b.write8(regs::AD_ADCSR, 0x00),
                vector::WOVF => {
                    let _ = b.read8(regs::WDT_TCSR); // OVF read as 1 …
                    b.write16(regs::WDT_TCSR, 0xA500, AccessKind::Word); // … then written 0
                }
                _ => unreachable!(),
            }
            b.service();
            assert!(order.len() < 40, "{order:?}");
        }
        assert_eq!(
            order,
            vec![3, 4, 5, 6, 16, 17, 18, 19, 20, 21, 22, 23, 24, 27, 28, 29, 30, 35, 36]
        );
    }

    #[test]
    fn edge_latch_needs_a_falling_edge_and_clears_on_acknowledge() {
        let mut b = bus();
        b.write8(regs::ISCR, 0x01);
        b.write8(regs::IER, 0x01);
        b.service();
        assert_eq!(b.intc.pending, None, "high pin, no edge");
        b.ext.pins[4] = 0xFB; // P4.2 falls
        b.sample_irqs();
        b.ext.pins[4] = 0xFF;
        b.sample_irqs();
        b.service();
        assert_eq!(
            b.intc.pending,
            Some(vector::IRQ0),
            "latched though the pin is high again"
        );
        b.acknowledge(vector::IRQ0);
        b.service();
        assert_eq!(b.intc.pending, None);
        // Switching to level sensing drops a latched edge.
        b.ext.pins[4] = 0xFB;
        b.sample_irqs();
        b.ext.pins[4] = 0xFF;
        b.sample_irqs();
        b.write8(regs::ISCR, 0x00);
        b.service();
        assert_eq!(b.intc.pending, None);
        // An output latch drives the IRQ pin too.
        b.write8(regs::ISCR, 0x01);
        b.write8(regs::P4_DDR, 0x04);
        b.write8(regs::P4_DR, 0x04);
        b.write8(regs::P4_DR, 0x00);
        b.service();
        assert_eq!(b.intc.pending, Some(vector::IRQ0));
    }
}
