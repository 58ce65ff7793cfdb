//! [`CodeWatch`]: the words a bus must report writes to (docs/cpu.md, "Issue 9, JIT prototype").

/// One bit per even address: the words the JIT compiled code from
/// or prefetches. Empty until the first watch, so a bus that never runs
/// blocks pays one length check per write.
#[derive(Clone, Debug, Default)]
pub struct CodeWatch {
    bits: Vec<u64>,
}

impl CodeWatch {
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
}
