//! A flat 64 KiB test bus for unit tests and benchmarks (this crate's and
//! other crates'): every bus cycle costs a fixed number of states, and every
//! access can be logged.

use crate::{AccessKind, Bus};

/// One bus cycle as seen by [`FlatBus`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Byte read at the address, returning the value.
    Read8(u16, u8),
    /// Byte write at the address.
    Write8(u16, u8),
    /// Word read of the given kind at the (even) address.
    Read16(u16, u16, AccessKind),
    /// Word write of the given kind at the (even) address.
    Write16(u16, u16, AccessKind),
    /// Internal operation of n states.
    Internal(u32),
    /// [`Bus::odd_address`]: a word access or jump target at this odd address.
    OddAddress(u16, AccessKind),
}

/// Flat RAM over the whole address space. Costs: `byte_cost` per byte access,
/// `word_cost` per word access, n per `internal(n)`. [`FlatBus::new`] gives the
/// on-chip costs (2 and 2); [`FlatBus::external`] the external-bus costs
/// without wait states (3 and 6, h8300.md §6.1).
#[derive(Clone)]
pub struct FlatBus {
    /// The memory, big-endian words.
    pub mem: Box<[u8; 0x10000]>,
    /// States charged so far.
    pub states: u64,
    /// Accesses made, in order, when `logging` is set.
    pub log: Vec<Access>,
    /// Record accesses in `log`.
    pub logging: bool,
    /// States per byte access.
    pub byte_cost: u64,
    /// States per word access (any kind).
    pub word_cost: u64,
    /// The state the owner's run stops at, for [`Bus::run_budget`] (the
    /// JIT runs nothing while it is 0, the default).
    #[cfg(feature = "jit")]
    pub deadline: u64,
    /// Words compiled code depends on, and whether one was written.
    #[cfg(feature = "jit")]
    watch: crate::jit::CodeWatch,
}

impl std::fmt::Debug for FlatBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlatBus")
            .field("states", &self.states)
            .field("log", &self.log)
            .finish()
    }
}

impl Default for FlatBus {
    fn default() -> Self {
        Self::new()
    }
}

impl FlatBus {
    /// Zeroed memory, on-chip costs (2 states per access), logging on.
    pub fn new() -> Self {
        FlatBus {
            mem: vec![0u8; 0x10000]
                .into_boxed_slice()
                .try_into()
                .expect("64 KiB"),
            states: 0,
            log: Vec::new(),
            logging: true,
            byte_cost: 2,
            word_cost: 2,
            #[cfg(feature = "jit")]
            deadline: 0,
            #[cfg(feature = "jit")]
            watch: crate::jit::CodeWatch::default(),
        }
    }

    /// Zeroed memory with external 8-bit-bus costs: byte 3, word 6 states.
    pub fn external() -> Self {
        FlatBus {
            byte_cost: 3,
            word_cost: 6,
            ..Self::new()
        }
    }

    /// Copy `bytes` into memory at `addr` (wrapping at 0x10000).
    pub fn load(&mut self, addr: u16, bytes: &[u8]) {
        for (i, b) in bytes.iter().enumerate() {
            #[cfg(feature = "jit")]
            self.code_write(addr.wrapping_add(i as u16));
            self.mem[addr.wrapping_add(i as u16) as usize] = *b;
        }
    }

    /// Store big-endian words at `addr`.
    pub fn load_words(&mut self, addr: u16, words: &[u16]) {
        for (i, w) in words.iter().enumerate() {
            self.poke16(addr.wrapping_add(2 * i as u16), *w);
        }
    }

    /// Read a big-endian word without charging states.
    pub fn peek16(&self, addr: u16) -> u16 {
        u16::from_be_bytes([
            self.mem[addr as usize],
            self.mem[addr.wrapping_add(1) as usize],
        ])
    }

    /// Write a big-endian word without charging states.
    pub fn poke16(&mut self, addr: u16, v: u16) {
        #[cfg(feature = "jit")]
        {
            self.code_write(addr);
            self.code_write(addr.wrapping_add(1));
        }
        let [h, l] = v.to_be_bytes();
        self.mem[addr as usize] = h;
        self.mem[addr.wrapping_add(1) as usize] = l;
    }
}

impl Bus for FlatBus {
    #[inline(always)]
    fn read8(&mut self, addr: u16) -> u8 {
        let v = self.mem[addr as usize];
        self.states += self.byte_cost;
        if self.logging {
            self.log.push(Access::Read8(addr, v));
        }
        v
    }

    #[inline(always)]
    fn write8(&mut self, addr: u16, value: u8) {
        #[cfg(feature = "jit")]
        self.code_write(addr);
        self.mem[addr as usize] = value;
        self.states += self.byte_cost;
        if self.logging {
            self.log.push(Access::Write8(addr, value));
        }
    }

    #[inline(always)]
    fn read16(&mut self, addr: u16, kind: AccessKind) -> u16 {
        // The CPU only passes even addresses; masking lets the two bytes be one load.
        let i = usize::from(addr & 0xFFFE);
        let v = u16::from_be_bytes([self.mem[i], self.mem[i + 1]]);
        self.states += self.word_cost;
        if self.logging {
            self.log.push(Access::Read16(addr, v, kind));
        }
        v
    }

    #[inline(always)]
    fn write16(&mut self, addr: u16, value: u16, kind: AccessKind) {
        #[cfg(feature = "jit")]
        self.code_write(addr);
        let i = usize::from(addr & 0xFFFE);
        [self.mem[i], self.mem[i + 1]] = value.to_be_bytes();
        self.states += self.word_cost;
        if self.logging {
            self.log.push(Access::Write16(addr, value, kind));
        }
    }

    fn odd_address(&mut self, addr: u16, kind: AccessKind) {
        if self.logging {
            self.log.push(Access::OddAddress(addr, kind));
        }
    }

    #[inline(always)]
    fn internal(&mut self, states: u32) {
        self.states += u64::from(states);
        if self.logging {
            self.log.push(Access::Internal(states));
        }
    }

    #[cfg(feature = "jit")]
    #[inline(always)]
    fn run_budget(&self) -> u64 {
        self.deadline.saturating_sub(self.states)
    }

    /// Every fetch is plain memory at `word_cost` states (at most 255).
    #[cfg(feature = "jit")]
    fn fetch_cost(&mut self, _addr: u16) -> Option<u8> {
        u8::try_from(self.word_cost).ok()
    }

    #[cfg(feature = "jit")]
    fn code_peek(&mut self, addr: u16) -> u16 {
        self.peek16(addr & 0xFFFE)
    }

    #[cfg(feature = "jit")]
    fn watch_code(&mut self, addr: u16) {
        self.watch.set(addr);
    }

    /// All of memory, while accesses are not logged.
    #[cfg(feature = "jit")]
    #[inline(always)]
    fn fast_memory(&mut self) -> Option<crate::jit::FastMemory> {
        if self.logging {
            return None;
        }
        let all = crate::jit::FastRegion {
            mem: self.mem.as_mut_ptr(),
            base: 0,
            len: 0x1_0000,
            write_len: 0x1_0000,
            byte_states: u32::try_from(self.byte_cost).ok()?,
            word_states: u32::try_from(self.word_cost).ok()?,
        };
        Some(crate::jit::FastMemory {
            now: &mut self.states,
            watch: self.watch.bits(),
            regions: [all, crate::jit::FastRegion::NONE],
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
}

#[cfg(feature = "jit")]
impl FlatBus {
    /// A write to `addr` is about to be made: compiled code of a watched word is stale.
    #[inline(always)]
    fn code_write(&mut self, addr: u16) {
        self.watch.note_write(addr);
    }
}
