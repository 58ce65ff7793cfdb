//! A firmdl3 download of brickOS played against the open ROM over the
//! emulated IR link (host bytes from the real tool's captures), compared with
//! the direct `--firmware` path.

#[path = "support/rom.rs"]
#[allow(dead_code)]
mod rom;
use rom::*;

/// Play every host write the brick can hear (same baud), each after the
/// reply to the previous one; stop right after the final unlock.  Returns
/// the replies (opcode + data) in order.
fn play(rcx: &mut rcx::Rcx, writes: &[HostWrite]) -> Vec<Vec<u8>> {
    let mut replies = Vec::new();
    for (i, w) in writes.iter().enumerate() {
        if !baud_matches(rcx, w.baud) {
            continue;
        }
        let raw = if i + 1 == writes.len() {
            unlock_exchange(rcx, &w.bytes)
        } else {
            exchange(rcx, &w.bytes, 600)
        };
        if raw.is_empty() {
            continue;
        }
        let slow = rcx.mcu().peek(V_COMPL) != 0 || raw.len() >= 8 && raw[4] == !raw[3];
        let parsed = if slow && parse_slow_reply(&raw).is_some() {
            parse_slow_reply(&raw)
        } else {
            parse_fast_reply(&raw)
        };
        replies.push(
            parsed.unwrap_or_else(|| panic!("reply to host write {i} is malformed: {raw:02x?}")),
        );
    }
    replies
}

/// Send the final unlock and stop as soon as the ROM has switched to "run
/// firmware", before the 2 ms hold-off lets the firmware start.
fn unlock_exchange(rcx: &mut rcx::Rcx, bytes: &[u8]) -> Vec<u8> {
    let start = rcx.now() + 100;
    let (fs, end) = frames(rcx, bytes, start);
    for f in fs {
        rcx.ir_inject(f);
    }
    rcx.run_to(end);
    let (_, ok) = rcx.run_until(
        rcx::Until::State(&mut |r: &rcx::Rcx| r.mcu().peek(V_STATE) == 0x13),
        1000 * MS,
    );
    assert!(ok, "unlock did not put the ROM into state 0x13");
    rcx.take_ir_tx().iter().map(|f| f.data).collect()
}

/// Decode a fast-mode reply 55 ff 00 r d.. s (unlock: r ~r text s).
fn parse_fast_reply(bytes: &[u8]) -> Option<Vec<u8>> {
    let body = bytes.strip_prefix(&[0x55, 0xFF, 0x00])?;
    let (sum, data) = body.split_last()?;
    let mut data = data.to_vec();
    if data.len() >= 2 && data[1] == !data[0] && data[0] & 0xF7 == 0x52 {
        data.remove(1);
    }
    (data.iter().fold(0u8, |s, &b| s.wrapping_add(b)) == *sum).then_some(data)
}

fn snapshot(rcx: &rcx::Rcx) -> (Vec<u8>, [u8; 4], u16, u16) {
    let ram = (0x8000u16..0xCC00).map(|a| rcx.mcu().peek(a)).collect();
    let vars = [rcx.mcu().peek(V_STATE), rcx.mcu().peek(V_IRSTATE), 0, 0];
    (ram, vars, peek16(rcx, V_ENTRY), peek16(rcx, V_HOLDOFF))
}

fn download(capture: &str) {
    let Some(dir) = captures_dir() else {
        rcx_suite::skip(
            "the tool captures (crates/rcx-link/tests/data/captures or RCX_CAPTURES) are missing",
        );
        return;
    };
    let Some(brickos) = rcx_suite::brickos_srec() else {
        return;
    };
    let mut writes = host_writes(&dir.join(capture));
    // up to the last unlock (nqc asks for the versions afterwards)
    let is_unlock = |w: &HostWrite| {
        let op = if w.bytes.starts_with(&[0x55, 0xFF, 0x00]) {
            w.bytes.get(3)
        } else {
            w.bytes.get(1)
        };
        op.is_some_and(|&op| op & 0xF7 == 0xA5)
    };
    let last = writes
        .iter()
        .rposition(is_unlock)
        .expect("capture unlocks firmware");
    writes.truncate(last + 1);
    let mut ir = booted();
    let replies = play(&mut ir, &writes);
    // the last reply is the unlock answer, and the ROM is about to start it
    let unlock = replies.last().expect("some replies");
    assert_eq!(
        unlock[0] & 0xF7,
        0x52,
        "last reply is the unlock reply: {unlock:02x?}"
    );
    assert_eq!(&unlock[1..], UNLOCK_REPLY);
    assert!(
        replies.iter().all(|r| r[0] & 0xF7 != 0xB2 || r[1] == 0),
        "every transfer answered status 0: {replies:02x?}"
    );
    eprintln!(
        "{capture}: {} replies, unlocked after {} ms of emulated time",
        replies.len(),
        ir.now() / MS
    );
    let (ir_ram, ir_vars, ir_entry, ir_hold) = snapshot(&ir);
    assert_eq!(ir_vars[0], 0x13, "state 'run firmware' after unlock");

    // the same image through the board's direct loader
    let image = rcx::image::load_firmware(brickos, None).expect("brickOS.srec parses");
    let mut direct = booted();
    direct.load_firmware(&image).expect("direct load");
    let (d_ram, d_vars, d_entry, d_hold) = snapshot(&direct);
    assert!(
        ir_ram == d_ram,
        "0x8000..0xCBFF differ between IR download and direct load (first at 0x{:04x})",
        0x8000
            + ir_ram
                .iter()
                .zip(&d_ram)
                .position(|(a, b)| a != b)
                .unwrap_or(0)
    );
    assert_eq!((ir_vars, ir_entry), (d_vars, d_entry));
    assert_eq!(ir_entry, 0x801A, "brickOS entry kmain");
    assert!(
        (1..=2).contains(&ir_hold) && d_hold == 2,
        "hold-off {ir_hold} / {d_hold}"
    );

    // brickOS then boots to its idle display (program.c: man_stand; vis.c: '-')
    ir.run_for(1500 * MS);
    assert_eq!(ir.lcd_text(), "[     ] [-] man-body man-leg1");
}

#[test]
fn firmdl3_fast_download_of_brickos_matches_direct_load() {
    download("firmdl3-fast.jsonl");
}

#[test]
fn firmdl3_slow_download_of_brickos_matches_direct_load() {
    download("firmdl3-slow.jsonl");
}

#[test]
fn nqc_slow_download_with_block_0_matches_direct_load() {
    download("nqc-firmware.jsonl");
}

#[test]
fn nqc_firmfast_download_matches_direct_load() {
    download("nqc-firmfast.jsonl");
}
