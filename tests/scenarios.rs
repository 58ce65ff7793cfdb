//! The committed scenarios (tests/data/scenarios) run through the library
//! behind `rcx-emu test`: all pass but must-fail.toml, which fails with the
//! message checked here; runs are deterministic; LEGO-firmware scenarios run
//! only with RCX_FIRMWARE_DIR (ignored otherwise; never a CI failure).

use std::path::{Path, PathBuf};

use rcx_scenario::report::{junit, lines, Totals};
use rcx_scenario::{run_files, FileResult};
use rcx_suite::{skip, BRICKOS_SREC};

#[path = "support/rom.rs"]
#[allow(dead_code)]
mod rom;

fn scenarios(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenario folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn name(p: &Path) -> &str {
    p.file_name().and_then(|n| n.to_str()).unwrap_or("")
}

#[test]
fn committed_scenarios_pass_and_must_fail_fails_with_its_message() {
    let mut files = scenarios("tests/data/scenarios");
    assert!(files.len() >= 10, "at least ten scenarios: {files:?}");
    if !Path::new(BRICKOS_SREC).exists() {
        skip(&format!(
            "{BRICKOS_SREC} is missing (Debian package brickos): brickOS scenarios not run"
        ));
        files.retain(|f| !name(f).starts_with("brickos"));
    }
    let results = run_files(&files, 2, |_, _| {});
    for (f, r) in files.iter().zip(&results) {
        let text = lines(f, r).join("\n");
        match (name(f), r) {
            ("must-fail.toml", FileResult::Ran(ran)) => {
                assert_eq!(ran.outcomes.len(), 1, "{text}");
                let o = &ran.outcomes[0];
                assert!(!o.passed, "{text}");
                assert_eq!(
                    format!("expected {}; got {}", o.expected, o.got),
                    "expected motor A forward: motor A fwd 100±10 % throughout from 0.200 s to 0.500 s; got float at 0.200 s"
                );
                assert_eq!(o.at, 200 * 16_000);
                assert!(text.starts_with("FAIL "), "{text}");
                assert!(text.contains("events around 0.200 s"), "{text}");
                // The power-on press and the switch-on tone are among the events shown.
                assert!(text.contains(r#""kind":"sound""#), "{text}");
                let xml = junit(std::slice::from_ref(f), std::slice::from_ref(r));
                assert!(
                    xml.contains(r#"<failure message="expected motor A forward: motor A fwd 100±10 % throughout"#),
                    "{xml}"
                );
            }
            (_, FileResult::Ran(ran)) => {
                assert!(!ran.outcomes.is_empty(), "{text}");
                assert!(ran.outcomes.iter().all(|o| o.passed), "{text}");
            }
            (_, other) => panic!("{} did not run: {other:?}", f.display()),
        }
    }
    let t = Totals::of(&results);
    assert_eq!((t.files_failed, t.failed, t.exit_code()), (1, 1, 1));
}

/// The stand-in firmware of the LEGO-firmware work, assembled at test time.
#[test]
fn stand_in_firmware_scenario_passes() {
    let Some(code) = rom::assemble(include_str!("data/asm/lego-stand-in.s")) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("rcx-scenario-stand-in-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("lego-stand-in.bin"), &code).unwrap();
    let toml = dir.join("lego-stand-in.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/scenarios/stand-in/lego-stand-in.toml"),
        &toml,
    )
    .unwrap();
    let r = run_files(std::slice::from_ref(&toml), 1, |_, _| {});
    let text = lines(&toml, &r[0]).join("\n");
    match &r[0] {
        FileResult::Ran(ran) => {
            assert_eq!(ran.outcomes.len(), 5, "{text}");
            assert!(ran.outcomes.iter().all(|o| o.passed), "{text}");
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenario_runs_the_same_twice() {
    if !Path::new(BRICKOS_SREC).exists() {
        skip(&format!(
            "{BRICKOS_SREC} is missing (Debian package brickos)"
        ));
        return;
    }
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/scenarios/brickos-spin-capture.toml");
    let files = vec![file.clone(), file];
    let r = run_files(&files, 2, |_, _| {});
    match (&r[0], &r[1]) {
        (FileResult::Ran(a), FileResult::Ran(b)) => {
            assert_eq!(a.outcomes, b.outcomes);
            assert_eq!(a.states, b.states);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_files_get_one_error_naming_file_line_and_key() {
    let dir = std::env::temp_dir().join(format!("rcx-scenario-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("syntax.toml", "[[expect]\n", "syntax.toml:1:"),
        (
            "key.toml",
            "[[input]]\nat = \"1s\"\npres = \"run\"\n",
            "key.toml:3:1: unknown field `pres`",
        ),
        (
            "value.toml",
            "[[input]]\nat = \"soon\"\npress = \"run\"\n",
            "value.toml:2:6: `soon` is not a duration",
        ),
        (
            "missing.toml",
            "[load]\nfirmware = \"no-such.srec\"\n",
            "missing.toml: cannot load: ",
        ),
    ];
    let files: Vec<PathBuf> = cases
        .iter()
        .map(|(n, text, _)| {
            let p = dir.join(n);
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let results = run_files(&files, 2, |_, _| {});
    for ((_, _, want), (f, r)) in cases.iter().zip(files.iter().zip(&results)) {
        let text = lines(f, r);
        assert_eq!(text.len(), 1, "{text:?}");
        assert!(
            text[0].starts_with("ERROR ") && text[0].contains(want),
            "{text:?} lacks {want}"
        );
        assert!(!text[0].contains('\n'));
    }
    assert_eq!(Totals::of(&results).exit_code(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// LEGO firmware is the user's: ignored unless RCX_FIRMWARE_DIR is set (docs/testing.md).
#[test]
#[cfg_attr(
    not(rcx_firmware_dir),
    ignore = "needs RCX_FIRMWARE_DIR=a folder with LEGO's firmwares"
)]
fn lego_firmware_scenarios_with_rcx_firmware_dir() {
    if rcx_suite::user_file(
        "RCX_FIRMWARE_DIR",
        "a folder holding firm0309.lgo, firm0328.lgo and firm0332.lgo",
    )
    .is_none()
    {
        return;
    }
    let files = scenarios("tests/data/scenarios/lego");
    let results = run_files(&files, 2, |_, _| {});
    let report: Vec<String> = files
        .iter()
        .zip(&results)
        .flat_map(|(f, r)| lines(f, r))
        .collect();
    let t = Totals::of(&results);
    assert_eq!(t.files_passed, files.len(), "{}", report.join("\n"));
}

/// tests/data/scenarios/from-state: scenarios with `state = …` start from
/// save states made here (as its README's commands make them), in a
/// temporary folder beside copies of the files; all pass. A damaged state
/// is a load error naming the file.
#[test]
fn scenarios_start_from_save_states() {
    use rcx_link::{Medium, SaveState};
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenarios/from-state");
    let dir = std::env::temp_dir().join(format!("rcx-from-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let save = |rcx: &rcx::Rcx, name: &str| {
        SaveState::capture(rcx, &Medium::new(true), Vec::new(), None)
            .save(&dir.join(name))
            .unwrap();
    };
    let mut open = rcx::Rcx::new(None).unwrap();
    open.run_to(16_000_000);
    save(&open, "open-rom-idle.state");
    let mut names = vec!["open-rom-alive.toml", "open-rom-buttons.toml"];
    if Path::new(BRICKOS_SREC).exists() {
        let image = rcx::image::load_firmware(Path::new(BRICKOS_SREC), None).unwrap();
        let mut b = rcx::Rcx::new(None).unwrap();
        b.load_firmware(&image).unwrap();
        b.run_for(16_000_000);
        save(&b, "brickos.state");
        names.push("brickos-on-off.toml");
    } else {
        skip(&format!(
            "{BRICKOS_SREC} is missing (Debian package brickos): brickOS from-state scenario not run"
        ));
    }
    let files: Vec<PathBuf> = names
        .iter()
        .map(|n| {
            let to = dir.join(n);
            std::fs::copy(src.join(n), &to).unwrap();
            to
        })
        .collect();
    let results = run_files(&files, 2, |_, _| {});
    for (f, r) in files.iter().zip(&results) {
        let text = lines(f, r).join("\n");
        match r {
            FileResult::Ran(ran) => {
                assert!(!ran.outcomes.is_empty(), "{text}");
                assert!(ran.outcomes.iter().all(|o| o.passed), "{text}");
                // The timeline starts at the state's time, not at power-on.
                assert!(ran.states > 16_000_000, "{text}");
            }
            other => panic!("{} did not run: {other:?}", f.display()),
        }
    }
    // A damaged state: a load error that names it.
    let mut bytes = std::fs::read(dir.join("open-rom-idle.state")).unwrap();
    let n = bytes.len();
    bytes[n - 7] ^= 0x55;
    std::fs::write(dir.join("open-rom-idle.state"), &bytes).unwrap();
    let r = rcx_scenario::run_file(&files[0]);
    match r {
        FileResult::Error(e) => {
            let e = e.to_string();
            assert!(
                e.contains("open-rom-idle.state") && e.contains("corrupted"),
                "{e}"
            );
        }
        other => panic!("a damaged state must not run: {other:?}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A firmware stuck on an undefined instruction faults 889,000 times a
/// second; the board reports a few summaries instead (rcx::repeat), and the
/// `faults` check still counts every fault they stand for.
#[test]
fn a_fault_loop_is_counted_through_its_summaries() {
    let dir = std::env::temp_dir().join(format!("rcx-scen-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // 0x8000: undefined word 0x5700; bra back to it.
    std::fs::write(dir.join("loop.bin"), [0x57, 0x00, 0x40, 0xFC]).unwrap();
    let toml = dir.join("fault-loop.toml");
    std::fs::write(
        &toml,
        r#"
[load]
firmware = "loop.bin"

[[expect]]
name = "a million faults"
from = "1s"
to = "2s"
faults = 1000

[[expect]]
name = "room for them all"
from = "1s"
to = "2s"
faults = 1000000
"#,
    )
    .unwrap();
    let r = run_files(std::slice::from_ref(&toml), 1, |_, _| {});
    let text = lines(&toml, &r[0]).join("\n");
    let FileResult::Ran(ran) = &r[0] else {
        panic!("did not run: {text}");
    };
    assert_eq!(ran.outcomes.len(), 2, "{text}");
    let (few, many) = (&ran.outcomes[0], &ran.outcomes[1]);
    assert!(!few.passed && many.passed, "{text}");
    // One second of 18-state passes, to within one 100 ms summary gap.
    let counted: u64 = few
        .got
        .split(' ')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("a count first: {}", few.got));
    assert!(
        (888_888 - 89_000..=888_888 + 89_000).contains(&counted),
        "{counted} faults counted: {text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
