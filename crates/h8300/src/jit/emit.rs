//! Cranelift code for one [`Block`]: the instructions' effects in the order
//! and with the bus cycles of `exec.rs`, R0–R7 and H, N, Z, V, C in SSA
//! variables (the unused flag computations fall away), fetch and internal
//! states added up here and charged by the next bus call.

use cranelift_codegen::ir::condcodes::IntCC;
use cranelift_codegen::ir::types::{I32, I64};
use cranelift_codegen::ir::{
    AbiParam, Block as CBlock, InstBuilder, MemFlagsData, SigRef, Type, Value,
};
use cranelift_codegen::Context;
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext, Variable};
use cranelift_jit::JITModule;
use cranelift_module::Module;

use crate::table::{BitNum, BitOp, Op};
use crate::Bus;

use super::scan::{writes, Block, Insn, N_BRANCH, N_MULDIV, N_POSTINC};
use super::tramp::{self, STOP};
use super::{BlockFn, FastMemory, FastRegion};

/// Flag variables, in CCR bit order from the top.
const FH: usize = 0;
const FN: usize = 1;
const FZ: usize = 2;
const FV: usize = 3;
const FC: usize = 4;
/// CCR bit of each flag variable.
const FLAG_SHIFT: [i64; 5] = [5, 3, 2, 1, 0];
/// The CCR bits no compiled instruction changes (I, UI, U).
const CCR_KEPT: i64 = 0xD0;
/// Base of the `@aa:8` page.
const ABS8_PAGE: i64 = 0xFF00;

/// Compile `blk` for bus type `B`; `None` if Cranelift fails (the block is
/// then interpreted).
pub(super) fn compile<B: Bus>(
    module: &mut JITModule,
    ctx: &mut Context,
    fctx: &mut FunctionBuilderContext,
    blk: &Block,
    fast: &FastMemory,
) -> Option<BlockFn> {
    module.clear_context(ctx);
    let ptr = module.target_config().pointer_type();
    let mut sig = module.make_signature();
    sig.params.extend([AbiParam::new(ptr); 3]);
    sig.params.push(AbiParam::new(I64));
    sig.params.push(AbiParam::new(ptr));
    sig.returns.push(AbiParam::new(I64));
    ctx.func.signature = sig.clone();
    let id = module.declare_anonymous_function(&sig).ok()?;
    let tsig = |n: usize| {
        let mut s = module.make_signature();
        s.params.push(AbiParam::new(ptr));
        s.params.extend(std::iter::repeat_n(AbiParam::new(I32), n));
        s.returns.push(AbiParam::new(I32));
        s
    };
    let (s3, s4, s5) = (tsig(3), tsig(4), tsig(5));
    {
        let mut b = FunctionBuilder::new(&mut ctx.func, fctx);
        let sigs = [
            b.import_signature(s3),
            b.import_signature(s4),
            b.import_signature(s5),
        ];
        let mut em = Em::new(&mut b, ptr, sigs);
        em.fast_regions = fast.regions;
        em.fns = [
            tramp::read8::<B> as *const () as i64,
            tramp::write8::<B> as *const () as i64,
            tramp::read16::<B> as *const () as i64,
            tramp::write16::<B> as *const () as i64,
            tramp::fetch::<B> as *const () as i64,
        ];
        em.block(blk);
        b.seal_all_blocks();
        b.finalize(module.target_config());
    }
    let ok = module.define_function(id, ctx).is_ok();
    module.clear_context(ctx);
    if !ok {
        return None;
    }
    module.finalize_definitions().ok()?;
    let p = module.get_finalized_function(id);
    // SAFETY: `p` is the entry of a function compiled with the signature
    // `(ptr, ptr, ptr) -> i64` in the host's C calling convention.
    Some(unsafe { std::mem::transmute::<*const u8, BlockFn>(p) })
}

/// Field offsets of `FastMemory` and `FastRegion` (`repr(C)`) that the
/// code loads at run time (the rest of a region is compiled in).
const FM_NOW: i32 = 0;
const FM_WATCH: i32 = 8;
const FM_REGIONS: i32 = 16;
const FR_SIZE: i32 = std::mem::size_of::<FastRegion>() as i32;
const FR_MEM: i32 = 0;
const _: () = {
    use std::mem::offset_of;
    assert!(offset_of!(FastMemory, now) == FM_NOW as usize);
    assert!(offset_of!(FastMemory, watch) == FM_WATCH as usize);
    assert!(offset_of!(FastMemory, regions) == FM_REGIONS as usize);
    assert!(offset_of!(FastRegion, mem) == FR_MEM as usize);
};

/// Trampoline indices in `Em::fns`.
const T_READ8: usize = 0;
const T_WRITE8: usize = 1;
const T_READ16: usize = 2;
const T_WRITE16: usize = 3;
const T_FETCH: usize = 4;

struct Em<'a, 'b> {
    b: &'a mut FunctionBuilder<'b>,
    ptr: Type,
    /// Signatures of trampolines with 3, 4 and 5 `i32` arguments after the bus.
    sigs: [SigRef; 3],
    fns: [i64; 5],
    r: [Variable; 8],
    f: [Variable; 5],
    bus: Value,
    /// The block's `FastMemory`.
    fast: Value,
    regs: Value,
    ccr_ptr: Value,
    /// CCR bits kept as they came in.
    ccr_kept: Value,
    exit: cranelift_codegen::ir::Block,
    /// States charged since the last bus call.
    acc: u32,
    /// Worst-case states from the current instruction to the block's end.
    rest: u32,
    pc: u16,
    /// The current instruction's accesses asked to leave the block.
    stop: Option<Value>,
    /// Registers written.
    written: u8,
    flags_written: bool,
    /// Instructions run by earlier passes of a block that loops to its
    /// start, the states charged since its last bus call that the next
    /// call must charge first (`carry_pending` until it has), the budget
    /// left for further passes and the passes made.
    n_done: Variable,
    carry: Variable,
    carry_pending: bool,
    budget: Variable,
    passes: Variable,
    head: cranelift_codegen::ir::Block,
    /// The fast regions compiled for: their bases, lengths and costs are
    /// constants in the code, since a change of any of them drops the
    /// blocks (`Jit::refresh_fast`); an access to an address known now goes
    /// inline or through the bus without a run-time check. (`mem` is loaded
    /// at run time: the memory may move with its owner.)
    fast_regions: [FastRegion; 2],
    /// The address of the next access, when known now (`@aa:8`, `@aa:16`).
    known: Option<u16>,
    /// Instructions of this pass up to and including the current one.
    count: usize,
}

impl<'a, 'b> Em<'a, 'b> {
    fn new(b: &'a mut FunctionBuilder<'b>, ptr: Type, sigs: [SigRef; 3]) -> Self {
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        let p = b.block_params(entry).to_vec();
        let exit = b.create_block();
        b.append_block_param(exit, I64);
        let r = std::array::from_fn(|_| b.declare_var(I32));
        let f = std::array::from_fn(|_| b.declare_var(I32));
        for (i, v) in r.iter().enumerate() {
            let x = b
                .ins()
                .uload16(I32, MemFlagsData::trusted(), p[0], 2 * i as i32);
            b.def_var(*v, x);
        }
        let ccr = b.ins().uload8(I32, MemFlagsData::trusted(), p[1], 0);
        for (i, v) in f.iter().enumerate() {
            let s = b.ins().ushr_imm_u(ccr, FLAG_SHIFT[i]);
            let x = b.ins().band_imm_u(s, 1);
            b.def_var(*v, x);
        }
        let ccr_kept = b.ins().band_imm_u(ccr, CCR_KEPT);
        let n_done = b.declare_var(I32);
        let carry = b.declare_var(I32);
        let passes = b.declare_var(I32);
        let budget = b.declare_var(I64);
        let zero = b.ins().iconst(I32, 0);
        b.def_var(n_done, zero);
        b.def_var(carry, zero);
        b.def_var(passes, zero);
        b.def_var(budget, p[3]);
        let head = b.create_block();
        b.ins().jump(head, &[]);
        b.switch_to_block(head);
        Em {
            b,
            ptr,
            sigs,
            fns: [0; 5],
            r,
            f,
            bus: p[2],
            fast: p[4],
            regs: p[0],
            ccr_ptr: p[1],
            ccr_kept,
            exit,
            acc: 0,
            rest: 0,
            pc: 0,
            stop: None,
            written: 0,
            flags_written: false,
            n_done,
            carry,
            carry_pending: false,
            budget,
            passes,
            head,
            fast_regions: [FastRegion::NONE; 2],
            known: None,
            count: 0,
        }
    }

    // ---- values ----

    fn k(&mut self, v: i64) -> Value {
        self.b.ins().iconst(I32, v & 0xFFFF_FFFF)
    }

    fn reg(&mut self, i: u16) -> Value {
        self.b.use_var(self.r[usize::from(i & 7)])
    }

    fn set_reg(&mut self, i: u16, v: Value) {
        self.written |= 1 << (i & 7);
        self.b.def_var(self.r[usize::from(i & 7)], v);
    }

    /// Byte register `n` (0–7 high, 8–F low).
    fn r8(&mut self, n: u16) -> Value {
        let w = self.reg(n);
        if n & 8 != 0 {
            self.b.ins().band_imm_u(w, 0xFF)
        } else {
            self.b.ins().ushr_imm_u(w, 8)
        }
    }

    /// Write byte register `n`; `v` is 0–0xFF.
    fn set_r8(&mut self, n: u16, v: Value) {
        let w = self.reg(n);
        let nw = if n & 8 != 0 {
            let h = self.b.ins().band_imm_u(w, 0xFF00);
            self.b.ins().bor(h, v)
        } else {
            let l = self.b.ins().band_imm_u(w, 0xFF);
            let h = self.b.ins().ishl_imm_u(v, 8);
            self.b.ins().bor(l, h)
        };
        self.set_reg(n, nw);
    }

    fn flag(&mut self, f: usize) -> Value {
        self.b.use_var(self.f[f])
    }

    fn set_flag(&mut self, f: usize, v: Value) {
        self.flags_written = true;
        self.b.def_var(self.f[f], v);
    }

    fn set_flag_k(&mut self, f: usize, v: i64) {
        let x = self.k(v);
        self.set_flag(f, x);
    }

    /// 1 when `x` equals `imm`, else 0.
    fn eq(&mut self, x: Value, imm: i64) -> Value {
        let c = self.b.ins().icmp_imm_u(IntCC::Equal, x, imm);
        self.b.ins().uextend(I32, c)
    }

    /// Bit `n` of `x` as 0 or 1.
    fn bit(&mut self, x: Value, n: i64) -> Value {
        let s = self.b.ins().ushr_imm_u(x, n);
        self.b.ins().band_imm_u(s, 1)
    }

    fn not1(&mut self, x: Value) -> Value {
        self.b.ins().bxor_imm_u(x, 1)
    }

    fn nz8(&mut self, r: Value) {
        let n = self.b.ins().ushr_imm_u(r, 7);
        self.set_flag(FN, n);
        let z = self.eq(r, 0);
        self.set_flag(FZ, z);
    }

    fn nz16(&mut self, r: Value) {
        let n = self.b.ins().ushr_imm_u(r, 15);
        self.set_flag(FN, n);
        let z = self.eq(r, 0);
        self.set_flag(FZ, z);
    }

    /// MOV and logic flags: N, Z from the byte, V ← 0.
    fn logic_flags8(&mut self, v: Value) {
        self.nz8(v);
        self.set_flag_k(FV, 0);
    }

    fn logic_flags16(&mut self, v: Value) {
        self.nz16(v);
        self.set_flag_k(FV, 0);
    }

    fn logic8(&mut self, rd: u16, v: Value) {
        self.set_r8(rd, v);
        self.logic_flags8(v);
    }

    /// CCR as the interpreter holds it.
    fn ccr(&mut self) -> Value {
        let mut c = self.ccr_kept;
        for (i, &sh) in FLAG_SHIFT.iter().enumerate() {
            let f = self.flag(i);
            let s = self.b.ins().ishl_imm_u(f, sh);
            c = self.b.ins().bor(c, s);
        }
        c
    }

    // ---- arithmetic (exec.rs add8/sub8/add16/sub16) ----

    /// `a + b + cin` over `bits` bits → (result, H, V, C).
    fn add(&mut self, a: Value, b: Value, cin: Option<Value>, bits: i64) -> [Value; 4] {
        let mut s = self.b.ins().iadd(a, b);
        if let Some(c) = cin {
            s = self.b.ins().iadd(s, c);
        }
        let mask = (1 << bits) - 1;
        let r = self.b.ins().band_imm_u(s, mask);
        let ab = self.b.ins().bxor(a, b);
        let abr = self.b.ins().bxor(ab, r);
        let h = self.bit(abr, bits - 4);
        let nab = self.b.ins().bnot(ab);
        let ar = self.b.ins().bxor(a, r);
        let o = self.b.ins().band(nab, ar);
        let v = self.bit(o, bits - 1);
        let c = self.b.ins().ushr_imm_u(s, bits);
        [r, h, v, c]
    }

    /// `a − b − cin` over `bits` bits → (result, H, V, C).
    fn sub(&mut self, a: Value, b: Value, cin: Option<Value>, bits: i64) -> [Value; 4] {
        let mut d = self.b.ins().isub(a, b);
        if let Some(c) = cin {
            d = self.b.ins().isub(d, c);
        }
        let mask = (1 << bits) - 1;
        let r = self.b.ins().band_imm_u(d, mask);
        let ab = self.b.ins().bxor(a, b);
        let abr = self.b.ins().bxor(ab, r);
        let h = self.bit(abr, bits - 4);
        let ar = self.b.ins().bxor(a, r);
        let o = self.b.ins().band(ab, ar);
        let v = self.bit(o, bits - 1);
        let c = self.bit(d, bits);
        [r, h, v, c]
    }

    /// H, N, Z, V, C of an arithmetic result; `x` for ADDX/SUBX (Z only cleared).
    fn arith_flags(&mut self, [r, h, v, c]: [Value; 4], bits: i64, x: bool) {
        self.set_flag(FH, h);
        self.set_flag(FV, v);
        self.set_flag(FC, c);
        let n = self.b.ins().ushr_imm_u(r, bits - 1);
        self.set_flag(FN, n);
        let mut z = self.eq(r, 0);
        if x {
            let old = self.flag(FZ);
            z = self.b.ins().band(z, old);
        }
        self.set_flag(FZ, z);
    }

    // ---- bus calls ----

    /// The `meta` of the next bus access: the states to charge first
    /// (`acc`, and on the first access of a later pass the carry of the one
    /// before) and the worst case left.
    fn meta(&mut self) -> Value {
        debug_assert!(self.acc < 0x1_0000 && self.rest < 0x1_0000);
        let m = i64::from(self.acc) | (i64::from(self.rest) << 16);
        self.acc = 0;
        let m = self.k(m);
        if !self.carry_pending {
            return m;
        }
        self.carry_pending = false;
        let c = self.b.use_var(self.carry);
        let z = self.k(0);
        self.b.def_var(self.carry, z);
        self.b.ins().iadd(m, c)
    }

    fn call(&mut self, t: usize, args: &[Value]) -> Value {
        let f = self.b.ins().iconst(self.ptr, self.fns[t]);
        let sig = self.sigs[args.len() - 3];
        let mut all = vec![self.bus];
        all.extend_from_slice(args);
        let c = self.b.ins().call_indirect(sig, f, &all);
        self.b.inst_results(c)[0]
    }

    /// Remember the STOP bit of a data access's result.
    fn note_stop(&mut self, res: Value) {
        let s = self.b.ins().band_imm_u(res, i64::from(STOP));
        self.stop = Some(match self.stop {
            Some(p) => self.b.ins().bor(p, s),
            None => s,
        });
    }

    /// Load a field of the block's `FastMemory` (`region` None: its header).
    fn fast_field(&mut self, ty: Type, region: Option<usize>, offset: i32) -> Value {
        let at = region.map_or(0, |r| FM_REGIONS + FR_SIZE * r as i32) + offset;
        self.b
            .ins()
            .load(ty, MemFlagsData::trusted(), self.fast, at)
    }

    /// Branch to `slow` when the write to `addr` hits a word the watch marks.
    fn watch_check(&mut self, addr: Value, slow: CBlock) {
        // CodeWatch: bit (addr >> 1) of the 64-bit words.
        let w = self.b.ins().ushr_imm_u(addr, 1);
        let wi = self.b.ins().ushr_imm_u(w, 6);
        let wi = self.b.ins().uextend(I64, wi);
        let wi = self.b.ins().ishl_imm_u(wi, 3);
        let bits = self.fast_field(self.ptr, None, FM_WATCH);
        let at = self.b.ins().iadd(bits, wi);
        let word = self.b.ins().load(I64, MemFlagsData::trusted(), at, 0);
        let sh = self.b.ins().band_imm_u(w, 63);
        let sh = self.b.ins().uextend(I64, sh);
        let bit = self.b.ins().ushr(word, sh);
        let bit = self.b.ins().band_imm_u(bit, 1);
        let ok = self.b.create_block();
        self.b.ins().brif(bit, slow, &[], ok, &[]);
        self.b.switch_to_block(ok);
    }

    /// The access in region `r` at offset `off`: charge `meta`'s states and
    /// the access's, then load (the value) or store (0).
    fn fast_do(
        &mut self,
        r: usize,
        off: Value,
        value: Option<Value>,
        word: bool,
        meta: Value,
    ) -> Value {
        let now_p = self.fast_field(self.ptr, None, FM_NOW);
        let now = self.b.ins().load(I64, MemFlagsData::trusted(), now_p, 0);
        let pre = self.b.ins().band_imm_u(meta, 0xFFFF);
        let region = self.fast_regions[r];
        let cost = if word {
            region.word_states
        } else {
            region.byte_states
        };
        let add = self.b.ins().iadd_imm_s(pre, i64::from(cost));
        let add = self.b.ins().uextend(I64, add);
        let now = self.b.ins().iadd(now, add);
        self.b.ins().store(MemFlagsData::trusted(), now, now_p, 0);
        let mem = self.fast_field(self.ptr, Some(r), FR_MEM);
        let off = self.b.ins().uextend(self.ptr, off);
        let at = self.b.ins().iadd(mem, off);
        let t = MemFlagsData::trusted();
        match (value, word) {
            (None, false) => self.b.ins().uload8(I32, t, at, 0),
            (None, true) => {
                let hi = self.b.ins().uload8(I32, t, at, 0);
                let lo = self.b.ins().uload8(I32, t, at, 1);
                let hi = self.b.ins().ishl_imm_u(hi, 8);
                self.b.ins().bor(hi, lo)
            }
            (Some(v), false) => {
                self.b.ins().istore8(t, v, at, 0);
                self.k(0)
            }
            (Some(v), true) => {
                let hi = self.b.ins().ushr_imm_u(v, 8);
                self.b.ins().istore8(t, hi, at, 0);
                self.b.ins().istore8(t, v, at, 1);
                self.k(0)
            }
        }
    }

    /// Whether region `r` (as compiled for) holds an access of the known
    /// address `a`: its offset.
    fn known_in(&self, r: usize, a: u16, word: bool, write: bool) -> Option<u32> {
        let region = self.fast_regions[r];
        let lim = if write { region.write_len } else { region.len };
        let off = u32::from(a).wrapping_sub(region.base);
        let last = if word { off | 1 } else { off };
        (last < lim && !(word && a & 1 != 0)).then_some(off)
    }

    /// One data access: to fast memory inline, else through trampoline `t`
    /// with `args` (which hold `meta`). The trampoline's result (the value
    /// and the stop bit), or the value.
    fn access(
        &mut self,
        t: usize,
        addr: Value,
        value: Option<Value>,
        word: bool,
        args: &[Value],
        meta: Value,
    ) -> Value {
        let write = value.is_some();
        let regions: Vec<(usize, Option<u32>)> = match self.known.take() {
            Some(a) => {
                match (0..2).find_map(|r| self.known_in(r, a, word, write).map(|o| (r, o))) {
                    // A known address: decided now (a change of the regions
                    // drops the blocks).
                    Some((r, off)) => vec![(r, Some(off))],
                    None => return self.call(t, args),
                }
            }
            None => (0..2)
                .filter(|&r| self.fast_regions[r].len != 0)
                .map(|r| (r, None))
                .collect(),
        };
        if regions.is_empty() {
            return self.call(t, args);
        }
        if let [(r, Some(off))] = regions[..] {
            if !write {
                let off = self.k(i64::from(off));
                return self.fast_do(r, off, None, word, meta);
            }
        }
        let slow = self.b.create_block();
        let join = self.b.create_block();
        self.b.append_block_param(join, I32);
        let n = regions.len();
        for (i, (r, known)) in regions.into_iter().enumerate() {
            let off = match known {
                Some(o) => self.k(i64::from(o)),
                None => {
                    let region = self.fast_regions[r];
                    let lim = i64::from(if write { region.write_len } else { region.len });
                    let off = self.b.ins().iadd_imm_s(addr, -i64::from(region.base));
                    let inside = if word {
                        let last = self.b.ins().bor_imm_u(off, 1);
                        let inside = self.b.ins().icmp_imm_u(IntCC::UnsignedLessThan, last, lim);
                        let odd = self.b.ins().band_imm_u(addr, 1);
                        let even = self.b.ins().icmp_imm_u(IntCC::Equal, odd, 0);
                        self.b.ins().band(inside, even)
                    } else {
                        self.b.ins().icmp_imm_u(IntCC::UnsignedLessThan, off, lim)
                    };
                    let body = self.b.create_block();
                    let next = if i + 1 == n {
                        slow
                    } else {
                        self.b.create_block()
                    };
                    self.b.ins().brif(inside, body, &[], next, &[]);
                    self.b.switch_to_block(body);
                    if write {
                        self.watch_check(addr, slow);
                    }
                    let res = self.fast_do(r, off, value, word, meta);
                    self.b.ins().jump(join, &[res.into()]);
                    if next != slow {
                        self.b.switch_to_block(next);
                    }
                    continue;
                }
            };
            // A known address in region `r`, a write: only the watch check.
            self.watch_check(addr, slow);
            let res = self.fast_do(r, off, value, word, meta);
            self.b.ins().jump(join, &[res.into()]);
        }
        self.b.switch_to_block(slow);
        let r = self.call(t, args);
        self.b.ins().jump(join, &[r.into()]);
        self.b.switch_to_block(join);
        self.b.block_params(join)[0]
    }

    fn read8(&mut self, addr: Value) -> Value {
        let pc = self.k(i64::from(self.pc));
        let m = self.meta();
        let res = self.access(T_READ8, addr, None, false, &[addr, pc, m], m);
        self.note_stop(res);
        self.b.ins().band_imm_u(res, 0xFF)
    }

    fn write8(&mut self, addr: Value, v: Value) {
        let pc = self.k(i64::from(self.pc));
        let m = self.meta();
        let res = self.access(T_WRITE8, addr, Some(v), false, &[addr, v, pc, m], m);
        self.note_stop(res);
    }

    fn read16(&mut self, addr: Value, stack: bool) -> Value {
        let pc = self.k(i64::from(self.pc));
        let m = self.meta();
        let s = self.k(i64::from(stack));
        let res = self.access(T_READ16, addr, None, true, &[addr, pc, m, s], m);
        self.note_stop(res);
        self.b.ins().band_imm_u(res, 0xFFFF)
    }

    fn write16(&mut self, addr: Value, v: Value, stack: bool) {
        let pc = self.k(i64::from(self.pc));
        let m = self.meta();
        let s = self.k(i64::from(stack));
        let res = self.access(T_WRITE16, addr, Some(v), true, &[addr, v, pc, m, s], m);
        self.note_stop(res);
    }

    /// The fetch at a run-time target: the new prefetch register.
    fn fetch(&mut self, addr: Value) -> Value {
        let pc = self.k(i64::from(self.pc));
        let m = self.meta();
        self.call(T_FETCH, &[addr, pc, m])
    }

    /// Push `v`: SP −= 2, then the word at SP.
    fn push(&mut self, v: Value) {
        let sp = self.reg(7);
        let s = self.b.ins().iadd_imm_s(sp, -2);
        let s = self.b.ins().band_imm_u(s, 0xFFFF);
        self.set_reg(7, s);
        self.write16(s, v, true);
    }

    /// Pop a word: the word at SP, SP += 2.
    fn pop(&mut self) -> Value {
        let sp = self.reg(7);
        let s = self.b.ins().iadd_imm_s(sp, 2);
        let s = self.b.ins().band_imm_u(s, 0xFFFF);
        self.set_reg(7, s);
        self.read16(sp, true)
    }

    // ---- control ----

    /// States charged but not yet made a bus call: `acc`, plus the carry
    /// of the previous pass when no call took it yet.
    fn residual(&mut self) -> Value {
        let acc = self.k(i64::from(self.acc));
        if self.carry_pending {
            let c = self.b.use_var(self.carry);
            self.b.ins().iadd(acc, c)
        } else {
            acc
        }
    }

    /// Leave the block with prefetch `pf` (an `i32`) after `n` instructions
    /// of this pass: `pf | count << 32 | residual states << 48`.
    fn leave(&mut self, pf: Value, n: usize) {
        let pf = self.b.ins().uextend(I64, pf);
        let done = self.b.use_var(self.n_done);
        let count = self.b.ins().iadd_imm_s(done, n as i64);
        let count = self.b.ins().uextend(I64, count);
        let count = self.b.ins().ishl_imm_u(count, 32);
        let res = self.residual();
        let res = self.b.ins().uextend(I64, res);
        let res = self.b.ins().ishl_imm_u(res, 48);
        let out = self.b.ins().bor(pf, count);
        let out = self.b.ins().bor(out, res);
        self.b.ins().jump(self.exit, &[out.into()]);
    }

    /// A Bcc back to the block's start, taken: another pass when the budget
    /// left covers one (and `limit` passes are not made), else leave.
    fn loop_back(&mut self, blk: &Block, taken: Value, limit: i64) {
        let n = blk.insns.len();
        let max = i64::from(blk.max);
        let b = self.b.use_var(self.budget);
        let b = self.b.ins().iadd_imm_s(b, -max);
        let p = self.b.use_var(self.passes);
        let p = self.b.ins().iadd_imm_s(p, 1);
        let fits = self
            .b
            .ins()
            .icmp_imm_u(IntCC::UnsignedGreaterThanOrEqual, b, max);
        let more = self.b.ins().icmp_imm_u(IntCC::UnsignedLessThan, p, limit);
        let again = self.b.ins().band(fits, more);
        let back = self.b.create_block();
        let out = self.b.create_block();
        self.b.ins().brif(again, back, &[], out, &[]);
        self.b.switch_to_block(out);
        self.leave(taken, n);
        self.b.switch_to_block(back);
        let res = self.residual();
        self.b.def_var(self.carry, res);
        self.b.def_var(self.budget, b);
        self.b.def_var(self.passes, p);
        let done = self.b.use_var(self.n_done);
        let done = self.b.ins().iadd_imm_s(done, n as i64);
        self.b.def_var(self.n_done, done);
        self.b.ins().jump(self.head, &[]);
    }

    /// An RTS that returns from a call the block went into: when it popped
    /// that call's return address (`i.target`), the block goes on there
    /// (the fetch there costs `i.ct`, known now); else it leaves after the
    /// RTS with the fetch at the popped address, as the interpreter's RTS.
    fn return_guard(&mut self, t: Value, i: &Insn) {
        let n = self.count;
        let same = self
            .b
            .ins()
            .icmp_imm_u(IntCC::Equal, t, i64::from(i.target));
        let on = self.b.create_block();
        let out = self.b.create_block();
        self.b.ins().brif(same, on, &[], out, &[]);
        self.b.switch_to_block(out);
        // The side path's accesses must not change what the main path
        // charges: it gets the same pending states and carry.
        let (acc, carry_pending, stop) = (self.acc, self.carry_pending, self.stop);
        let pf = self.fetch(t);
        self.leave(pf, n);
        (self.acc, self.carry_pending, self.stop) = (acc, carry_pending, stop);
        self.b.switch_to_block(on);
        self.acc += i.ct;
    }

    /// After instruction `n − 1` (not the last): leave when an access asked to.
    fn check_stop(&mut self, n: usize, next: &Insn) {
        let Some(s) = self.stop.take() else { return };
        let out = self.b.create_block();
        let on = self.b.create_block();
        self.b.ins().brif(s, out, &[], on, &[]);
        self.b.switch_to_block(out);
        let pf = self.k((i64::from(next.pc) << 16) | i64::from(next.w1));
        self.leave(pf, n);
        self.b.switch_to_block(on);
    }

    fn block(&mut self, blk: &Block) {
        let mut rest: u32 = blk.max;
        let count = blk.insns.len();
        let mut ended = false;
        // Each pass starts with the carry of the one before (0 at first).
        self.carry_pending = true;
        for (k, i) in blk.insns.iter().enumerate() {
            self.pc = i.pc;
            self.count = k + 1;
            self.rest = rest;
            rest -= i.worst;
            self.stop = None;
            if let Some(pf) = self.insn(i, blk) {
                self.leave(pf, k + 1);
                ended = true;
                break;
            }
            if i.op == Op::Bcc && !i.follow {
                // A loop back to the start: `insn` closed every path.
                ended = true;
                break;
            }
            if let Some(next) = blk.insns.get(k + 1) {
                self.check_stop(k + 1, next);
            }
        }
        if !ended {
            let pf = self.k((i64::from(blk.end) << 16) | i64::from(blk.end_w1));
            self.leave(pf, count);
        }
        // The exit: registers and CCR back to the CPU.
        self.b.switch_to_block(self.exit);
        let out = self.b.block_params(self.exit)[0];
        for i in 0..8u16 {
            if self.written & (1 << i) != 0 {
                let v = self.reg(i);
                self.b
                    .ins()
                    .istore16(MemFlagsData::trusted(), v, self.regs, 2 * i32::from(i));
            }
        }
        if self.flags_written {
            let c = self.ccr();
            self.b
                .ins()
                .istore8(MemFlagsData::trusted(), c, self.ccr_ptr, 0);
        }
        self.b.ins().return_(&[out]);
    }

    /// Emit one instruction; a jump's new prefetch register when it ends the block.
    fn insn(&mut self, i: &Insn, blk: &Block) -> Option<Value> {
        let w1 = i.w1;
        let rd = w1 & 0xF;
        let rs = (w1 >> 4) & 0xF;
        let rop = (w1 >> 8) & 0xF;
        let imm = i64::from(w1 & 0xFF);
        let next = i.pc.wrapping_add(2);
        // Most forms: one fetch (the prefetch of the next instruction).
        self.acc += i.c2;
        match i.op {
            Op::Nop => {}
            Op::Stc => {
                let c = self.ccr();
                self.set_r8(rd, c);
            }
            Op::AddB | Op::SubB | Op::CmpB | Op::AddxReg | Op::SubxReg => {
                let a = self.r8(rd);
                let b = self.r8(rs);
                self.alu8(i.op, rd, a, b);
            }
            Op::AddImm | Op::CmpImm | Op::AddxImm | Op::SubxImm => {
                let a = self.r8(rop);
                let b = self.k(imm);
                self.alu8(i.op, rop, a, b);
            }
            Op::AddW | Op::SubW | Op::CmpW => {
                let a = self.reg(rd);
                let b = self.reg(rs);
                let res = if i.op == Op::AddW {
                    self.add(a, b, None, 16)
                } else {
                    self.sub(a, b, None, 16)
                };
                if i.op != Op::CmpW {
                    self.set_reg(rd, res[0]);
                }
                self.arith_flags(res, 16, false);
            }
            Op::Neg => {
                let z = self.k(0);
                let a = self.r8(rd);
                let res = self.sub(z, a, None, 8);
                self.set_r8(rd, res[0]);
                self.arith_flags(res, 8, false);
            }
            Op::Inc | Op::Dec => {
                let a = self.r8(rd);
                let (d, edge) = if i.op == Op::Inc {
                    (1, 0x7F)
                } else {
                    (-1, 0x80)
                };
                let s = self.b.ins().iadd_imm_s(a, d);
                let r = self.b.ins().band_imm_u(s, 0xFF);
                self.set_r8(rd, r);
                self.nz8(r);
                let v = self.eq(a, edge);
                self.set_flag(FV, v);
            }
            Op::Adds1 | Op::Adds2 | Op::Subs1 | Op::Subs2 => {
                let d = match i.op {
                    Op::Adds1 => 1,
                    Op::Adds2 => 2,
                    Op::Subs1 => -1,
                    _ => -2,
                };
                let a = self.reg(rd);
                let s = self.b.ins().iadd_imm_s(a, d);
                let r = self.b.ins().band_imm_u(s, 0xFFFF);
                self.set_reg(rd, r);
            }
            Op::MovB => {
                let v = self.r8(rs);
                self.logic8(rd, v);
            }
            Op::MovImm8 => {
                let v = self.k(imm);
                self.logic8(rop, v);
            }
            Op::MovW => {
                let v = self.reg(rs);
                self.set_reg(rd, v);
                self.logic_flags16(v);
            }
            Op::MovImm16 => {
                self.acc += i.c4;
                let v = self.k(i64::from(i.w2));
                self.set_reg(rd, v);
                self.logic_flags16(v);
            }
            Op::OrReg | Op::XorReg | Op::AndReg => {
                let a = self.r8(rd);
                let b = self.r8(rs);
                let v = self.logic(i.op, a, b);
                self.logic8(rd, v);
            }
            Op::OrImm | Op::XorImm | Op::AndImm => {
                let a = self.r8(rop);
                let b = self.k(imm);
                let v = self.logic(i.op, a, b);
                self.logic8(rop, v);
            }
            Op::Not => {
                let a = self.r8(rd);
                let v = self.b.ins().bxor_imm_u(a, 0xFF);
                self.logic8(rd, v);
            }
            Op::Shll
            | Op::Shal
            | Op::Shlr
            | Op::Shar
            | Op::Rotl
            | Op::Rotr
            | Op::Rotxl
            | Op::Rotxr => self.shift(i.op, rd),
            Op::Mulxu => {
                self.acc += N_MULDIV;
                let m = self.r8(rs);
                let a = self.reg(rd);
                let a = self.b.ins().band_imm_u(a, 0xFF);
                let p = self.b.ins().imul(a, m);
                self.set_reg(rd, p);
            }
            Op::Divxu => {
                self.acc += N_MULDIV;
                let d = self.r8(rs);
                let a = self.reg(rd);
                let dz = self.b.ins().icmp_imm_u(IntCC::Equal, d, 0);
                let one = self.k(1);
                let dd = self.b.ins().select(dz, one, d);
                let q = self.b.ins().udiv(a, dd);
                let m = self.b.ins().urem(a, dd);
                let q = self.b.ins().band_imm_u(q, 0xFF);
                let m = self.b.ins().ishl_imm_u(m, 8);
                let res = self.b.ins().bor(m, q);
                let r = self.b.ins().select(dz, a, res);
                self.set_reg(rd, r);
                let n = self.b.ins().ushr_imm_u(d, 7);
                self.set_flag(FN, n);
                let z = self.b.ins().uextend(I32, dz);
                self.set_flag(FZ, z);
            }
            Op::LoadAbs8 => {
                let a = self.k(ABS8_PAGE | imm);
                self.known = Some((ABS8_PAGE | imm) as u16);
                let v = self.read8(a);
                self.logic8(rop, v);
            }
            Op::StoreAbs8 => {
                let v = self.r8(rop);
                let a = self.k(ABS8_PAGE | imm);
                self.known = Some((ABS8_PAGE | imm) as u16);
                self.write8(a, v);
                self.logic_flags8(v);
            }
            Op::LoadBInd | Op::LoadBPostInc | Op::LoadBDisp16 | Op::LoadBAbs16 => {
                let ea = self.mov_ea(i, 1);
                let v = self.read8(ea);
                self.logic8(rd, v);
            }
            Op::LoadWInd | Op::LoadWPostInc | Op::LoadWDisp16 | Op::LoadWAbs16 => {
                let ea = self.mov_ea(i, 2);
                let v = self.read16(ea, false);
                self.set_reg(rd, v);
                self.logic_flags16(v);
            }
            Op::StoreBInd | Op::StoreBPreDec | Op::StoreBDisp16 | Op::StoreBAbs16 => {
                let v = self.r8(rd);
                let ea = self.mov_ea(i, 1);
                self.write8(ea, v);
                self.logic_flags8(v);
            }
            Op::StoreWInd | Op::StoreWPreDec | Op::StoreWDisp16 | Op::StoreWAbs16 => {
                let v = self.reg(rd);
                let ea = self.mov_ea(i, 2);
                self.write16(ea, v, false);
                self.logic_flags16(v);
            }
            Op::Prefix => {
                let (op, num) = i.bit?;
                let abs = w1 & 0x0200 != 0;
                let ea = if abs {
                    self.k(ABS8_PAGE | imm)
                } else {
                    self.reg(rs)
                };
                let known = abs.then_some((ABS8_PAGE | imm) as u16);
                let bit = self.bit_number(num, (i.w2 >> 4) & 0xF);
                self.known = known;
                let v = self.read8(ea);
                self.acc += i.c4;
                if let Some(nv) = self.bit_apply(op, bit, v) {
                    self.known = known;
                    self.write8(ea, nv);
                }
            }
            Op::Bcc => {
                self.acc += i.ct;
                if i.follow {
                    // BRA: the block goes on at the target.
                    return None;
                }
                let taken = self.k((i64::from(i.target) << 16) | i64::from(i.tw));
                let seq = self.k((i64::from(next) << 16) | i64::from(blk.end_w1));
                let cc = rop;
                let first = blk.insns[0].pc;
                if i.target == first && cc != 1 {
                    // A loop: passes while the budget lasts. The carry and
                    // count stay well inside their 16-bit fields.
                    let limit = (30_000 / (i64::from(blk.max) + 1)).clamp(1, 255);
                    if cc == 0 {
                        self.loop_back(blk, taken, limit);
                    } else {
                        let t = self.condition(cc);
                        let yes = self.b.create_block();
                        let no = self.b.create_block();
                        self.b.ins().brif(t, yes, &[], no, &[]);
                        self.b.switch_to_block(no);
                        self.leave(seq, blk.insns.len());
                        self.b.switch_to_block(yes);
                        self.loop_back(blk, taken, limit);
                    }
                    return None;
                }
                return Some(match cc {
                    0 => taken,
                    1 => seq,
                    _ => {
                        let t = self.condition(cc);
                        self.b.ins().select(t, taken, seq)
                    }
                });
            }
            Op::Bsr => {
                self.acc += i.ct;
                let r = self.k(i64::from(next));
                self.push(r);
                if i.follow {
                    return None;
                }
                return Some(self.k((i64::from(i.target) << 16) | i64::from(i.tw)));
            }
            Op::JmpAbs | Op::JsrAbs => {
                self.acc += N_BRANCH + i.ct;
                if i.op == Op::JsrAbs {
                    let r = self.k(i64::from(i.pc.wrapping_add(4)));
                    self.push(r);
                }
                if i.follow {
                    return None;
                }
                return Some(self.k((i64::from(i.target) << 16) | i64::from(i.tw)));
            }
            Op::JmpInd | Op::JsrInd => {
                let t = self.reg(rs);
                let pf = self.fetch(t);
                if i.op == Op::JsrInd {
                    let r = self.k(i64::from(next));
                    self.push(r);
                }
                return Some(pf);
            }
            Op::Rts => {
                let t = self.pop();
                self.acc += N_BRANCH;
                if i.follow {
                    self.return_guard(t, i);
                    return None;
                }
                return Some(self.fetch(t));
            }
            Op::BsetImm
            | Op::BsetReg
            | Op::BnotImm
            | Op::BnotReg
            | Op::BclrImm
            | Op::BclrReg
            | Op::BtstImm
            | Op::BtstReg
            | Op::Bst
            | Op::Bist
            | Op::Bor
            | Op::Bior
            | Op::Bxor
            | Op::Bixor
            | Op::Band
            | Op::Biand
            | Op::Bld
            | Op::Bild => {
                let (op, num) = i.op.bit_kind()?;
                let bit = self.bit_number(num, rs);
                let v = self.r8(rd);
                if let Some(nv) = self.bit_apply(op, bit, v) {
                    self.set_r8(rd, nv);
                }
            }
            // `scan` admits nothing else.
            _ => return None,
        }
        None
    }

    /// Effective address of a MOV with the states before its access and the
    /// @Rn+ / @-Rn register update (exec.rs `mov_ea`).
    fn mov_ea(&mut self, i: &Insn, step: i64) -> Value {
        let rn = (i.w1 >> 4) & 7;
        use Op::*;
        match i.op {
            LoadBInd | LoadWInd | StoreBInd | StoreWInd => self.reg(rn),
            LoadBPostInc | LoadWPostInc => {
                self.acc += N_POSTINC;
                let a = self.reg(rn);
                let s = self.b.ins().iadd_imm_s(a, step);
                let s = self.b.ins().band_imm_u(s, 0xFFFF);
                self.set_reg(rn, s);
                a
            }
            StoreBPreDec | StoreWPreDec => {
                self.acc += N_POSTINC;
                let a = self.reg(rn);
                let s = self.b.ins().iadd_imm_s(a, -step);
                let s = self.b.ins().band_imm_u(s, 0xFFFF);
                self.set_reg(rn, s);
                s
            }
            LoadBDisp16 | LoadWDisp16 | StoreBDisp16 | StoreWDisp16 => {
                self.acc += i.c4;
                let a = self.reg(rn);
                let s = self.b.ins().iadd_imm_s(a, i64::from(i.w2));
                self.b.ins().band_imm_u(s, 0xFFFF)
            }
            _ => {
                self.acc += i.c4;
                self.known = Some(i.w2);
                self.k(i64::from(i.w2))
            }
        }
    }

    fn alu8(&mut self, op: Op, rd: u16, a: Value, b: Value) {
        let c = self.flag(FC);
        let res = match op {
            Op::AddB | Op::AddImm => self.add(a, b, None, 8),
            Op::AddxReg | Op::AddxImm => self.add(a, b, Some(c), 8),
            Op::SubxReg | Op::SubxImm => self.sub(a, b, Some(c), 8),
            _ => self.sub(a, b, None, 8),
        };
        if !matches!(op, Op::CmpB | Op::CmpImm) {
            self.set_r8(rd, res[0]);
        }
        let x = matches!(op, Op::AddxReg | Op::AddxImm | Op::SubxReg | Op::SubxImm);
        self.arith_flags(res, 8, x);
    }

    fn logic(&mut self, op: Op, a: Value, b: Value) -> Value {
        match op {
            Op::OrReg | Op::OrImm => self.b.ins().bor(a, b),
            Op::XorReg | Op::XorImm => self.b.ins().bxor(a, b),
            _ => self.b.ins().band(a, b),
        }
    }

    /// Shifts and rotates: N, Z from the result, V, C, H kept (exec.rs).
    fn shift(&mut self, op: Op, rd: u16) {
        let a = self.r8(rd);
        let hi = self.bit(a, 7);
        let lo = self.b.ins().band_imm_u(a, 1);
        let l1 = self.b.ins().ishl_imm_u(a, 1);
        let l1 = self.b.ins().band_imm_u(l1, 0xFF);
        let r1 = self.b.ins().ushr_imm_u(a, 1);
        let (r, c) = match op {
            Op::Shll | Op::Shal => (l1, hi),
            Op::Shlr => (r1, lo),
            Op::Shar => {
                let s = self.b.ins().band_imm_u(a, 0x80);
                (self.b.ins().bor(r1, s), lo)
            }
            Op::Rotl => (self.b.ins().bor(l1, hi), hi),
            Op::Rotr => {
                let s = self.b.ins().ishl_imm_u(lo, 7);
                (self.b.ins().bor(r1, s), lo)
            }
            Op::Rotxl => {
                let c = self.flag(FC);
                (self.b.ins().bor(l1, c), hi)
            }
            _ => {
                let c = self.flag(FC);
                let s = self.b.ins().ishl_imm_u(c, 7);
                (self.b.ins().bor(r1, s), lo)
            }
        };
        self.set_r8(rd, r);
        self.nz8(r);
        if op == Op::Shal {
            let x = self.b.ins().bxor(a, l1);
            let v = self.bit(x, 7);
            self.set_flag(FV, v);
        } else {
            self.set_flag_k(FV, 0);
        }
        self.set_flag(FC, c);
    }

    /// The bit number of a bit operation: `#xx:3` from `field`, or the low
    /// three bits of the byte register `field`.
    fn bit_number(&mut self, num: BitNum, field: u16) -> Value {
        match num {
            BitNum::Imm => self.k(i64::from(field & 7)),
            BitNum::Reg => {
                let r = self.r8(field);
                self.b.ins().band_imm_u(r, 7)
            }
        }
    }

    /// exec.rs `bit_apply`: the new byte for writing forms.
    fn bit_apply(&mut self, op: BitOp, bit: Value, v: Value) -> Option<Value> {
        let one = self.k(1);
        let m = self.b.ins().ishl(one, bit);
        let sh = self.b.ins().ushr(v, bit);
        let b = self.b.ins().band_imm_u(sh, 1);
        let set = self.b.ins().bor(v, m);
        let nm = self.b.ins().bxor_imm_u(m, 0xFF);
        let clr = self.b.ins().band(v, nm);
        let c = self.flag(FC);
        let new = match op {
            BitOp::Bset => set,
            BitOp::Bclr => clr,
            BitOp::Bnot => self.b.ins().bxor(v, m),
            BitOp::Bst => self.b.ins().select(c, set, clr),
            BitOp::Bist => self.b.ins().select(c, clr, set),
            _ => {
                let (f, x) = match op {
                    BitOp::Btst => (FZ, self.not1(b)),
                    BitOp::Bld => (FC, b),
                    BitOp::Bild => (FC, self.not1(b)),
                    BitOp::Band => (FC, self.b.ins().band(c, b)),
                    BitOp::Biand => {
                        let nb = self.not1(b);
                        (FC, self.b.ins().band(c, nb))
                    }
                    BitOp::Bor => (FC, self.b.ins().bor(c, b)),
                    BitOp::Bior => {
                        let nb = self.not1(b);
                        (FC, self.b.ins().bor(c, nb))
                    }
                    BitOp::Bxor => (FC, self.b.ins().bxor(c, b)),
                    _ => {
                        let nb = self.not1(b);
                        (FC, self.b.ins().bxor(c, nb))
                    }
                };
                self.set_flag(f, x);
                return None;
            }
        };
        debug_assert!(writes(op));
        Some(new)
    }

    /// Branch condition `cc` (2–15) on the flags as 0 or 1 (exec.rs `condition_rule`).
    fn condition(&mut self, cc: u16) -> Value {
        let c = self.flag(FC);
        let v = self.flag(FV);
        let z = self.flag(FZ);
        let n = self.flag(FN);
        let t = match cc >> 1 {
            1 => {
                let x = self.b.ins().bor(c, z);
                self.not1(x)
            }
            2 => self.not1(c),
            3 => self.not1(z),
            4 => self.not1(v),
            5 => self.not1(n),
            6 => {
                let x = self.b.ins().bxor(n, v);
                self.not1(x)
            }
            _ => {
                let x = self.b.ins().bxor(n, v);
                let y = self.b.ins().bor(z, x);
                self.not1(y)
            }
        };
        if cc & 1 != 0 {
            self.not1(t)
        } else {
            t
        }
    }
}
