//! The scheduler: the earliest next event over all modules, cached.
//!
//! A module's `next_event` only changes when its state does (a register
//! access, a catch-up, a reset): those mark it stale, and only stale modules
//! are asked again; the others' cached times stay exact. The run loop runs
//! the CPU until [`Scheduler::deadline`] and then calls the bus's `service`,
//! which brings the due modules up to `now` through [`Scheduler::service`].

use crate::peripheral::{Io, Peripherals, ALL, COUNT};
use crate::External;

/// Cached next events and the earliest of them.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct Scheduler {
    /// Earliest module event (cached).
    pub deadline: u64,
    /// Something changed that may move `deadline` or the interrupt lines.
    pub dirty: bool,
    /// Modules (stale bits, one per table entry) whose cached next event must be recomputed.
    pub stale: u32,
    /// Cached `next_event()` of each module, in table order.
    next: [u64; COUNT],
    /// The modules' interrupt requests: bit v asks for vector v (cached like `next`).
    requests: u64,
}

impl Scheduler {
    /// Nothing known yet: every module stale.
    pub fn new() -> Self {
        Scheduler {
            deadline: 0,
            dirty: true,
            stale: ALL,
            next: [0; COUNT],
            requests: 0,
        }
    }

    /// Forget every cached time (after a reset, or when an owner touched the chip directly).
    pub fn invalidate(&mut self) {
        self.dirty = true;
        self.stale = ALL;
    }

    /// Module(s) `bits` changed: recompute their next event at the next service.
    #[inline(always)]
    pub fn touch(&mut self, bits: u32) {
        self.stale |= bits;
    }

    /// Ask the stale modules for their next event and requests.
    fn refresh<E: External>(&mut self, dev: &Peripherals) {
        let stale = std::mem::take(&mut self.stale);
        if stale != 0 {
            dev.refresh::<E>(stale, &mut self.next, &mut self.requests);
        }
    }

    /// Ask the stale modules again now (after a register write) and set the
    /// deadline from the result; returns whether their requests changed.
    /// Modules due at or before the new deadline are still caught up by the
    /// next [`Scheduler::service`].
    pub fn refresh_now<E: External>(&mut self, dev: &Peripherals) -> bool {
        let before = self.requests;
        self.refresh::<E>(dev);
        self.deadline = self.earliest();
        self.requests != before
    }

    #[inline(always)]
    fn earliest(&self) -> u64 {
        self.next.iter().fold(u64::MAX, |a, &b| a.min(b))
    }

    /// The lowest vector any module requests (the highest-priority one).
    #[inline(always)]
    pub fn request(&self) -> Option<u8> {
        (self.requests != 0).then(|| self.requests.trailing_zeros() as u8)
    }

    /// Bring the modules due at `io.now` up to it and recompute the deadline
    /// and the modules' requests ([`Scheduler::request`]).
    pub fn service<E: External>(&mut self, dev: &mut Peripherals, io: &mut Io<E>) {
        self.refresh::<E>(dev);
        if self.earliest() <= io.now {
            self.stale |= dev.sync_due(&self.next, io);
            self.refresh::<E>(dev);
        }
        // Nothing was due (the common case after a register write), or the due ones are done.
        self.deadline = self.earliest();
        self.dirty = false;
    }
}
