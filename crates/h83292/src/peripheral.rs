//! The register-field peripherals as one declared table.
//!
//! Each on-chip module implements [`Peripheral`] in its own file and is
//! listed once in the [`peripherals!`] table at the bottom of this file:
//! field, type, constructor, register addresses, first vector and whether
//! software standby resets it. The macro generates the struct that owns the
//! modules and every dispatch over them (register read/write/peek, the
//! scheduler's catch-up and next-event cache, the interrupt sources, reset),
//! as plain `match`es and straight-line code: static dispatch, nothing
//! boxed, the same code the hand-written bus had.
//!
//! Save/restore (docs/save-states.md): each module struct and
//! [`Peripherals`] derive `serde`; after a load the bus marks every module
//! stale ([`crate::Mcu::after_restore`]: the scheduler rebuilds its cached
//! deadlines), so a module keeps no state that its fields do not hold.

use crate::adc::Adc;
use crate::bus::REG_START;
use crate::frt::Frt;
use crate::ports::Ports;
use crate::regs;
use crate::sci::Sci;
use crate::tmr::Tmr;
use crate::wdt::Wdt;
use crate::External;

/// Addresses in the register field (0xFF88–0xFFFF).
const REG_COUNT: usize = 0x1_0000 - REG_START as usize;

/// What a module sees of the chip during one call: the state, the board,
/// and the signals it may raise for the MCU.
pub(crate) struct Io<'a, E> {
    /// The state of the access or of the catch-up.
    pub now: u64,
    /// The board (pins, timer outputs, serial frames, analog inputs).
    pub ext: &'a mut E,
    /// Set by a module that requests an NMI (the WDT in NMI mode).
    pub nmi: bool,
    /// Set by a module that resets the chip at this state (the WDT in reset mode).
    pub chip_reset: Option<u64>,
    /// Set by a module that changed the IRQ pins' levels (a port 4 write).
    pub irq_pins: bool,
}

impl<'a, E> Io<'a, E> {
    /// No signal raised yet.
    pub fn new(now: u64, ext: &'a mut E) -> Self {
        Io {
            now,
            ext,
            nmi: false,
            chip_reset: None,
            irq_pins: false,
        }
    }
}

/// One on-chip module of the register field.
///
/// A module keeps the state it was last brought up to and catches up in
/// closed form when a register is touched ([`Peripheral::read`] and
/// [`Peripheral::write`] sync first) or when its [`Peripheral::next_event`]
/// is due ([`Peripheral::sync`]). It never runs per instruction.
pub(crate) trait Peripheral<E: External> {
    /// A read can raise a signal (the WDT's catch-up may request NMI or a
    /// reset), so the CPU's run ends after the instruction, as after a write.
    const READ_ENDS_RUN: bool = false;
    /// Register byte read at `io.now` (with its side effects: flag-read
    /// latches, TEMP registers).
    fn read(&mut self, addr: u16, io: &mut Io<E>) -> u8;
    /// Register byte write at `io.now`.
    fn write(&mut self, addr: u16, v: u8, io: &mut Io<E>);
    /// A word write the module takes as one access (the WDT's password
    /// words). False (the default): the bus makes two byte writes.
    fn write_word(&mut self, addr: u16, value: u16, io: &mut Io<E>) -> bool {
        let _ = (addr, value, io);
        false
    }
    /// Register value without side effects, as of the last catch-up.
    fn peek(&self, addr: u16) -> u8;
    /// Catch up to `io.now`.
    fn sync(&mut self, io: &mut Io<E>);
    /// State of the next event that needs the scheduler (an enabled flag,
    /// a frame or conversion end, a batch of output edges), `u64::MAX` if none.
    fn next_event(&self) -> u64;
    /// Interrupt requests: bit i asks for vector `first vector + i` of the
    /// module's table entry (its sources in vector order).
    fn requests(&self) -> u8;
    /// Back to reset values at `io.now`.
    fn reset(&mut self, io: &mut Io<E>);
}

/// Declares the modules: one entry each: field, type and constructor (from
/// `now`), register addresses, first vector and number of interrupt sources
/// (consecutive vectors, all below 64), and whether software standby resets
/// it. Entry order is the order of catch-up and reset calls (board calls at
/// one state keep that order); interrupt priority is by vector, whatever the order.
macro_rules! peripherals {
    ($(
        $(#[$doc:meta])*
        $field:ident: $ty:ty = $init:expr;
            regs $regs:pat, vectors $base:expr, sources $n:expr, standby reset $standby:expr;
    )*) => {
        /// Index of each module in the scheduler's tables and stale mask.
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy)]
        enum Slot { $($field),* }

        /// The module owning each register-field address from
        /// [`REG_START`]: one load instead of a chain of range compares,
        /// built from the `regs` patterns at compile time.
        const OWNER: [Option<Slot>; REG_COUNT] = {
            let mut t = [None; REG_COUNT];
            let mut i = 0;
            while i < REG_COUNT {
                let addr = REG_START + i as u16;
                $( if matches!(addr, $regs) { t[i] = Some(Slot::$field); } )*
                i += 1;
            }
            t
        };

        /// The module owning register `addr`, if any.
        #[inline(always)]
        fn slot_of(addr: u16) -> Option<Slot> {
            let i = usize::from(addr.wrapping_sub(REG_START));
            if i < REG_COUNT { OWNER[i] } else { None }
        }

        /// Number of modules.
        pub(crate) const COUNT: usize = [$(Slot::$field),*].len();
        /// Stale mask with every module set.
        pub(crate) const ALL: u32 = ((1u64 << COUNT) - 1) as u32;
        const _: () = assert!(COUNT <= 32, "the stale mask holds 32 modules");
        $(
            #[allow(clippy::int_plus_one)]
            const _: () = assert!($base + $n <= 64, "request bits: vectors must be below 64");
        )*

        /// The register-field modules (one field per table entry).
        #[derive(Clone, serde::Serialize, serde::Deserialize)]
        pub(crate) struct Peripherals {
            $( $(#[$doc])* pub(crate) $field: $ty, )*
        }

        impl Peripherals {
            /// Every module as after reset at `now`.
            pub(crate) fn new(now: u64) -> Self {
                Peripherals { $( $field: ($init)(now), )* }
            }

            /// The stale bit of the module owning register `addr` (0: none).
            #[inline]
            pub(crate) fn owner(addr: u16) -> u32 {
                slot_of(addr).map_or(0, |s| 1 << s as u32)
            }

            /// Register read; `None` when no module owns `addr`. The flag
            /// says whether the read ends the CPU's run.
            #[inline]
            pub(crate) fn read<E: External>(&mut self, addr: u16, io: &mut Io<E>) -> Option<(u8, bool)> {
                match slot_of(addr)? {
                    $( Slot::$field => Some((
                        Peripheral::<E>::read(&mut self.$field, addr, io),
                        <$ty as Peripheral<E>>::READ_ENDS_RUN,
                    )), )*
                }
            }

            /// Register write; false when no module owns `addr`.
            #[inline]
            pub(crate) fn write<E: External>(&mut self, addr: u16, v: u8, io: &mut Io<E>) -> bool {
                match slot_of(addr) {
                    $( Some(Slot::$field) => { Peripheral::<E>::write(&mut self.$field, addr, v, io); true } )*
                    None => false,
                }
            }

            /// Word write taken whole by its module (see [`Peripheral::write_word`]).
            #[inline]
            pub(crate) fn write_word<E: External>(&mut self, addr: u16, v: u16, io: &mut Io<E>) -> bool {
                match slot_of(addr) {
                    $( Some(Slot::$field) => Peripheral::<E>::write_word(&mut self.$field, addr, v, io), )*
                    None => false,
                }
            }

            /// Register peek; `None` when no module owns `addr`.
            pub(crate) fn peek<E: External>(&self, addr: u16) -> Option<u8> {
                match slot_of(addr)? {
                    $( Slot::$field => Some(Peripheral::<E>::peek(&self.$field, addr)), )*
                }
            }

            /// Ask the modules in `stale` for their next event and their
            /// interrupt requests, kept as bit `vector` of `requests` (both
            /// change only with a module's state, and every change marks the
            /// module stale).
            #[inline]
            pub(crate) fn refresh<E: External>(&self, stale: u32, next: &mut [u64; COUNT], requests: &mut u64) {
                $(
                    if stale & (1 << Slot::$field as u32) != 0 {
                        next[Slot::$field as usize] = Peripheral::<E>::next_event(&self.$field);
                        let r = u64::from(Peripheral::<E>::requests(&self.$field));
                        let mask = ((1u64 << $n) - 1) << $base;
                        *requests = (*requests & !mask) | ((r << $base) & mask);
                    }
                )*
            }

            /// Catch up every module whose cached next event is due at
            /// `io.now`; returns their stale bits.
            pub(crate) fn sync_due<E: External>(&mut self, next: &[u64; COUNT], io: &mut Io<E>) -> u32 {
                let mut synced = 0;
                $(
                    if next[Slot::$field as usize] <= io.now {
                        Peripheral::<E>::sync(&mut self.$field, io);
                        synced |= 1 << Slot::$field as u32;
                    }
                )*
                synced
            }

            /// Reset the modules that software standby resets (in entry order).
            pub(crate) fn reset_standby<E: External>(&mut self, io: &mut Io<E>) {
                $( if $standby { Peripheral::<E>::reset(&mut self.$field, io); } )*
            }

            /// Reset the modules that software standby keeps (chip reset only).
            pub(crate) fn reset_kept<E: External>(&mut self, io: &mut Io<E>) {
                $( if !$standby { Peripheral::<E>::reset(&mut self.$field, io); } )*
            }
        }
    };
}

use crate::bus::vector;

peripherals! {
    /// Free-running timer (OCIA, OCIB, FOVI).
    frt: Frt = Frt::new;
        regs regs::FRT_TIER..=regs::FRT_ICRDL, vectors vector::OCIA, sources 3, standby reset true;
    /// 8-bit timer 0 (CMI0A, CMI0B, OVI0).
    tmr0: Tmr = |now| Tmr::new(0, now);
        regs regs::TMR0_TCR..=regs::TMR0_TCNT, vectors vector::CMI0A, sources 3, standby reset true;
    /// 8-bit timer 1 (CMI1A, CMI1B, OVI1).
    tmr1: Tmr = |now| Tmr::new(1, now);
        regs regs::TMR1_TCR..=regs::TMR1_TCNT, vectors vector::CMI0A + 3, sources 3, standby reset true;
    /// Watchdog timer (WOVF).
    wdt: Wdt = Wdt::new;
        regs regs::WDT_TCSR | regs::WDT_TCNT, vectors vector::WOVF, sources 1, standby reset true;
    /// Serial interface (ERI, RXI, TXI, TEI).
    sci: Sci = |_| Sci::new();
        regs regs::SCI_SMR..=regs::SCI_RDR, vectors vector::ERI, sources 4, standby reset true;
    /// A/D converter (ADI).
    adc: Adc = |_| Adc::new();
        regs regs::AD_ADDRAH..=regs::AD_ADCR, vectors vector::ADI, sources 1, standby reset true;
    /// I/O ports 1–7 (no interrupt of their own: port 4 drives IRQ0–2).
    ports: Ports = |_| Ports::default();
        regs regs::P1_PCR..=regs::P3_PCR | regs::P1_DDR..=regs::P6_DR | regs::P7_PIN,
        vectors 0, sources 0, standby reset false;
}

/// Stale bit of each module, for the bus's few module-specific lines.
pub(crate) mod bit {
    use super::Slot;
    /// 8-bit timer 0.
    pub const TMR0: u32 = 1 << Slot::tmr0 as u32;
    /// 8-bit timer 1.
    pub const TMR1: u32 = 1 << Slot::tmr1 as u32;
    /// Serial interface.
    pub const SCI: u32 = 1 << Slot::sci as u32;
}
