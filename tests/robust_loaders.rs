//! Byte-flipped copies of Debian's brickOS.srec (issue 10: 41 of 60 flipped
//! images used to load as raw code): each copy either loads as exactly the
//! original image (a flip that changes nothing, like a hex digit's case) or
//! is refused with the flipped byte's line and column. Seeded, CI-fast.

use rcx::image::{firmware_from_bytes, ImageError, SrecProblem};
use rcx_suite::{skip, BRICKOS_SREC};

#[test]
fn flipped_bytes_never_load_as_something_else() {
    let Ok(good) = std::fs::read(BRICKOS_SREC) else {
        skip(&format!(
            "{BRICKOS_SREC} is missing (Debian package brickos)"
        ));
        return;
    };
    let original = firmware_from_bytes("brickOS.srec", &good, None).expect("brickOS loads");
    let mut seed = 0x0bad_5eedu64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let (mut refused, mut same) = (0, 0);
    for _ in 0..600 {
        let pos = (next() % good.len() as u64) as usize;
        let mask = 1u8 << (next() % 8);
        let mut bad = good.clone();
        bad[pos] ^= mask;
        let line = 1 + bad[..pos].iter().filter(|&&b| b == b'\n').count();
        let column = pos
            - bad[..pos]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1)
            + 1;
        match firmware_from_bytes("brickOS.srec", &bad, None) {
            Ok(img) => {
                // Compared without printing: the image is not ours to show.
                assert!(
                    img == original,
                    "flip of byte {pos} (line {line}, column {column}) loaded a different image"
                );
                same += 1;
            }
            Err(ImageError::Srec {
                line: l,
                column: c,
                problem,
                ..
            }) => {
                // The error is on the flipped line; a broken line break moves
                // it to the merged line before; a record type flipped to an
                // end record names that line as the end.
                let at_flip = l == line || l + 1 == line;
                let end_here =
                    matches!(problem, SrecProblem::AfterEnd { end_line } if end_line == line);
                assert!(
                    at_flip || end_here,
                    "flip at line {line}:{column}, error at {l}:{c}: {problem}"
                );
                refused += 1;
            }
            Err(ImageError::NotSrec { .. }) => {
                assert_eq!(
                    line, 1,
                    "only a broken first line makes the file not S-record"
                );
                refused += 1;
            }
            Err(e) => panic!("flip at line {line}:{column}: unexpected {e}"),
        }
    }
    eprintln!("600 flips: {refused} refused, {same} loaded the same image");
    assert!(refused > 500);
}
