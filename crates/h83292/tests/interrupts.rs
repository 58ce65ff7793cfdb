//! Interrupt acceptance at the exact boundary where CCR.I clears, with the
//! request pending (masked) all along: after ANDC (one more instruction,
//! h8300.md §7.2) and right after RTE (no extra instruction). Hand-assembled
//! on-chip code, so no assembler is needed.
mod common;

use common::*;
use h83292::testboard::TestBoard;
use h83292::Mcu;

/// IRQ0 (P4.2, level-sensed) held low from power-on while I = 1: the main
/// code enables it, clears I with ANDC and spins; the handler writes a marker
/// and returns with RTE twice (the request is still there, so it is taken
/// again at once), then disables it and sleeps.
#[test]
fn masked_request_is_taken_after_andc_and_right_after_rte() {
    let mut rom = sleeping_rom();
    let main: [u8; 16] = [
        0x79, 0x07, 0xFF, 0x80, // 0x0100 mov.w #0xff80,r7          4
        0xF8, 0x01, //             0x0104 mov.b #1,r0l               2
        0x38, 0xC7, //             0x0106 mov.b r0l,@IER:8           2 + 3
        0x06, 0x7F, //             0x0108 andc #0x7f,ccr             2
        0x00, 0x00, //             0x010A nop                        2
        0x40, 0xFE, //             0x010C bra .
        0x40, 0xFE, //             0x010E bra .
    ];
    rom[0x100..0x110].copy_from_slice(&main);
    let handler: [u8; 20] = [
        0x6A, 0x88, 0x90, 0x00, // 0x0200 mov.b r0l,@0x9000:16  (marker)  4 + 3
        0x0A, 0x09, //             0x0204 inc r1l                          2
        0xA9, 0x03, //             0x0206 cmp.b #3,r1l                     2
        0x47, 0x02, //             0x0208 beq 0x020c                       4
        0x56, 0x70, //             0x020A rte                              10
        0xF0, 0x00, //             0x020C mov.b #0,r0h
        0x30, 0xC7, //             0x020E mov.b r0h,@IER:8
        0x01, 0x80, //             0x0210 sleep
        0x40, 0xFC, //             0x0212 bra 0x0210
    ];
    rom[0x200..0x214].copy_from_slice(&handler);
    let mut board = TestBoard::new();
    board.pins[4] = 0xFB; // P4.2 low: IRQ0 requested (ISCR = 0: level)
    let mut m = Mcu::new(rom, board);
    m.run_until(2000);
    let marks: Vec<u64> = m.ext().markers.iter().map(|w| w.0).collect();
    // Reset: vector 2 + fetch 2; then 4 + 2 + 5 + 2 (ANDC) = state 17; the
    // NOP after ANDC still runs (19), entry + first instruction's write: 18.
    let first = 4 + 4 + 2 + 5 + 2 + 2 + 18;
    // From the marker (first state of the write): write 3, inc 2, cmp 2,
    // beq 4, RTE 10 = 21 to the next acceptance, + 18.
    let again = 21 + 18;
    assert_eq!(marks, vec![first, first + again, first + 2 * again]);
    assert_eq!(m.cpu().r[1] & 0xFF, 3);
    assert_eq!(m.cpu().pc, 0x0212, "asleep in the handler's tail");
}

/// The return address an FRT compare-match A interrupt stacks when the
/// program enables it (TIER.OCIAE, a module register, with OCFA already
/// set) by the code at 0x0112 of `tail`; the handler at 0x0200 stores it
/// at 0x9000.
fn ocia_return_address(tail: &[u8]) -> u16 {
    let mut rom = sleeping_rom();
    let head: [u8; 18] = [
        0x79, 0x07, 0xFF, 0x80, // 0x0100 mov.w #0xff80,r7
        0xF0, 0x00, //             0x0104 mov.b #0,r0h
        0x30, 0x94, //             0x0106 mov.b r0h,@OCRAH:8
        0xF0, 0x10, //             0x0108 mov.b #0x10,r0h
        0x30, 0x95, //             0x010A mov.b r0h,@OCRAL:8  (match at FRC 0x10)
        0xF9, 0x40, //             0x010C mov.b #64,r1l
        0x1A, 0x09, //             0x010E dec r1l
        0x46, 0xFC, //             0x0110 bne 0x010E           (OCFA is set by now)
    ];
    rom[0x100..0x112].copy_from_slice(&head);
    rom[0x112..0x112 + tail.len()].copy_from_slice(tail);
    let handler: [u8; 12] = [
        0x6F, 0x71, 0x00, 0x02, // 0x0200 mov.w @(2,r7),r1   (stacked PC)
        0x6B, 0x81, 0x90, 0x00, // 0x0204 mov.w r1,@0x9000:16
        0x01, 0x80, //             0x0208 sleep
        0x40, 0xFC, //             0x020A bra 0x0208
    ];
    rom[0x200..0x20C].copy_from_slice(&handler);
    let mut m = Mcu::new(rom, TestBoard::new());
    m.run_until(5000);
    let marks = &m.ext().markers;
    assert_eq!(marks.len(), 2, "the handler ran once: {marks:?}");
    u16::from_be_bytes([marks[0].2, marks[1].2])
}

/// A write to a module's register does not end the CPU's run by itself
/// (docs/mcu.md, "Register writes"), but one that makes a request appear
/// while CCR.I is clear is followed by the interrupt at the next boundary,
/// and one made while I is set by the interrupt right after the ANDC that
/// clears I and the one instruction after it.
#[test]
fn a_module_write_that_makes_a_request_is_seen_at_the_next_boundary() {
    let nops = [0x00u8; 16];
    let mut unmasked = vec![
        0xF8, 0x08, // 0x0112 mov.b #OCIAE,r0l
        0x06, 0x7F, // 0x0114 andc #0x7f,ccr
        0x00, 0x00, // 0x0116 nop
        0x38, 0x90, // 0x0118 mov.b r0l,@TIER:8
    ];
    unmasked.extend_from_slice(&nops); // 0x011A…
    assert_eq!(ocia_return_address(&unmasked), 0x011A);
    let mut masked = vec![
        0xF8, 0x08, // 0x0112 mov.b #OCIAE,r0l
        0x38, 0x90, // 0x0114 mov.b r0l,@TIER:8  (I = 1: pending, masked)
        0x00, 0x00, // 0x0116 nop
        0x00, 0x00, // 0x0118 nop
        0x06, 0x7F, // 0x011A andc #0x7f,ccr
        0x00, 0x00, // 0x011C nop (runs: no interrupt right after a CCR write)
    ];
    masked.extend_from_slice(&nops); // 0x011E…
    assert_eq!(ocia_return_address(&masked), 0x011E);
}
