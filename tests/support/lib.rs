//! Shared helpers for the top-level integration tests in `tests/`: the
//! workspace's one skip rule (crates/test-support, docs/testing.md).

pub use test_support::{brickos_srec, in_ci, skip, user_file, which, BRICKOS_SREC};

/// `RCX_FIRMWARE_DIR`: a folder with LEGO's published firmwares
/// (firm0309.lgo, firm0328.lgo, firm0332.lgo), or `None` after SKIPPED.
pub fn lego_firmware_dir() -> Option<std::path::PathBuf> {
    user_file(
        "RCX_FIRMWARE_DIR",
        "a folder holding firm0309.lgo, firm0328.lgo and firm0332.lgo",
    )
}
