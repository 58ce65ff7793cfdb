#![warn(missing_docs)]
//! What every rcx-emu test shares: when a test may skip, and how it says so
//! (docs/testing.md). One rule for the whole workspace:
//!
//! * A test that needs something this machine lacks (a Debian tool, a file a
//!   Debian package installs) calls [`skip`] and returns. Locally that prints
//!   `SKIPPED: why` and the test passes; when `CI` is `true` or `1` (as
//!   `.ci/run` sets it) it panics, so a skip is a failure there.
//! * `SKIPPED: …` goes to the process's standard error directly, not through
//!   the test harness's capture: it shows in `cargo test` output next to the
//!   `ok` of the test that skipped, without `--nocapture`.
//! * A test that needs a proprietary file of the user's (a LEGO ROM dump or
//!   firmware, named by `RCX_ROM`, `RCX_FIRMWARE`, `RCX_FIRMWARE_DIR`) is not
//!   skipped but `ignored` unless the variable is set (the top-level
//!   package's build.rs turns each set variable into a `cfg`), so the summary
//!   counts it. Run explicitly without the file, [`user_file`] skips it with
//!   a message and never fails: CI has no LEGO files.

use std::io::Write;
use std::path::PathBuf;

/// True when this run is CI (`CI=true` or `CI=1`), where a skip is a failure.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// Print `SKIPPED: why` on the real standard error (past the harness's
/// capture); under CI, panic instead: the test fails.
pub fn skip(why: &str) {
    if in_ci() {
        panic!("CI is set and a required tool or file is missing: {why}");
    }
    say_skipped(why);
}

fn say_skipped(why: &str) {
    // Not `eprintln!`: the harness captures that and shows it only on failure.
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

/// Where Debian's `brickos` package installs the brickOS kernel image.
pub const BRICKOS_SREC: &str = "/usr/lib/brickos/brickOS.srec";

/// [`BRICKOS_SREC`] when it is installed; else [`skip`] (a failure under CI)
/// and `None`.
pub fn brickos_srec() -> Option<&'static std::path::Path> {
    let path = std::path::Path::new(BRICKOS_SREC);
    if path.exists() {
        Some(path)
    } else {
        skip(&format!(
            "{BRICKOS_SREC} is not installed (apt install brickos)"
        ));
        None
    }
}

/// The executable `tool` on `PATH`, if any.
pub fn which(tool: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(tool))
        .find(|p| p.is_file())
}

/// True when every tool in `tools` is on `PATH`; otherwise [`skip`]s naming
/// the first one missing and `package` (where Debian has it).
pub fn have_tools(tools: &[&str], package: &str) -> bool {
    match tools.iter().find(|t| which(t).is_none()) {
        Some(t) => {
            skip(&format!("{t} is not installed (Debian package {package})"));
            false
        }
        None => true,
    }
}

/// The user's file named by environment variable `var` (`what` describes
/// it), or `None` after printing `SKIPPED: …` when `var` is unset or empty;
/// never a failure, also under CI (no LEGO files there). A set variable
/// naming no file is a failure: the user asked for that file.
pub fn user_file(var: &str, what: &str) -> Option<PathBuf> {
    match std::env::var_os(var) {
        Some(p) if !p.is_empty() => {
            let path = PathBuf::from(p);
            assert!(path.exists(), "{var}={}: no such file", path.display());
            Some(path)
        }
        _ => {
            say_skipped(&format!(
                "set {var} to {what} to run this test (a proprietary LEGO file; CI has none, so this is not a failure)"
            ));
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn which_finds_a_shell_and_not_a_made_up_tool() {
        assert!(which("sh").is_some());
        assert!(which("no-such-tool-rcx-emu").is_none());
        assert!(have_tools(&["sh"], "dash"));
    }
}
