//! [`CodeWatch`]: the words a bus must report writes to (docs/jit.md).

/// One bit per even address: the words the JIT compiled code from
/// or prefetches, and whether one was written since the JIT last asked
/// ([`CodeWatch::take_dirty`], what a bus answers to `take_code_dirty`).
/// Empty until the first watch, so a bus that never runs blocks pays one
/// length check per write.
#[derive(Clone, Debug, Default)]
pub struct CodeWatch {
    bits: Vec<u64>,
    dirty: bool,
}

impl CodeWatch {
    /// A watch that is dirty from the start (a new bus: nothing compiled
    /// for it may be trusted).
    pub fn dirty_from_start() -> Self {
        CodeWatch {
            bits: Vec::new(),
            dirty: true,
        }
    }

    /// A write to `addr` is about to be made: dirty when it hits a watched word.
    #[inline(always)]
    pub fn note_write(&mut self, addr: u16) {
        if self.hit(addr) {
            self.dirty = true;
        }
    }

    /// Something changed that every block depends on (fetch costs, the
    /// memory map, a reset).
    pub fn mark_dirty(&mut self) {
        self.dirty = true;
    }

    /// Whether a watched word was written (or [`CodeWatch::mark_dirty`]
    /// called) since the last [`CodeWatch::take_dirty`].
    #[inline(always)]
    pub fn is_dirty(&self) -> bool {
        self.dirty
    }

    /// [`CodeWatch::is_dirty`], and if so forget it and every watch.
    #[inline(always)]
    pub fn take_dirty(&mut self) -> bool {
        if self.dirty {
            self.dirty = false;
            self.clear();
            return true;
        }
        false
    }

    /// Watch the word at `addr` (bit 0 ignored).
    pub fn set(&mut self, addr: u16) {
        if self.bits.is_empty() {
            self.bits = vec![0; 0x8000 / 64];
        }
        let i = usize::from(addr >> 1);
        self.bits[i >> 6] |= 1 << (i & 63);
    }

    /// Whether a write to `addr` (a byte, or the word at `addr & !1`) hits a watched word.
    #[inline(always)]
    pub fn hit(&self, addr: u16) -> bool {
        let i = usize::from(addr >> 1);
        self.bits
            .get(i >> 6)
            .is_some_and(|w| (w >> (i & 63)) & 1 != 0)
    }

    /// The bits, one per word (allocated here if not yet), for compiled
    /// code that tests them itself ([`crate::jit::FastMemory`]).
    pub fn bits(&mut self) -> *const u64 {
        if self.bits.is_empty() {
            self.bits = vec![0; 0x8000 / 64];
        }
        self.bits.as_ptr()
    }

    /// Forget every watch.
    pub fn clear(&mut self) {
        self.bits.fill(0);
    }
}

#[cfg(test)]
mod tests {
    use super::CodeWatch;

    #[test]
    fn a_watched_word_is_hit_by_either_byte_only() {
        let mut w = CodeWatch::default();
        assert!(!w.hit(0x1000), "nothing watched");
        w.set(0x1001);
        assert!(w.hit(0x1000) && w.hit(0x1001));
        assert!(!w.hit(0x0FFF) && !w.hit(0x1002));
        w.set(0xFFFE);
        assert!(w.hit(0xFFFF));
        w.clear();
        assert!(!w.hit(0x1000) && !w.hit(0xFFFF));
    }

    #[test]
    fn a_write_to_a_watched_word_makes_it_dirty_once() {
        let mut w = CodeWatch::default();
        w.set(0x2000);
        w.note_write(0x2002);
        assert!(!w.is_dirty(), "the next word is not watched");
        w.note_write(0x2001);
        assert!(w.is_dirty());
        assert!(w.take_dirty());
        assert!(!w.take_dirty(), "taken once");
        assert!(!w.hit(0x2000), "taking forgets the watches");
        w.mark_dirty();
        assert!(w.take_dirty());
        assert!(CodeWatch::dirty_from_start().take_dirty());
    }
}
