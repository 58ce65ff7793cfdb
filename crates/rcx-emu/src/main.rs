//! rcx-emu: the command line (docs/cli.md).

mod bench;
mod cli;
mod face;
mod link;
mod run;
mod session;
mod signals;
mod terminal;
mod tools;
mod web;

use std::process::ExitCode;

use clap::error::ErrorKind;
use clap::Parser;

/// Exit status for bad options, files or unavailable features.
const EXIT_USAGE: u8 = 2;
/// Exit status for `--fault=exit`.
const EXIT_GUEST_FAULT: u8 = 3;

/// A failure: one sentence for stderr and an exit status.
#[derive(Debug)]
pub struct Failure {
    message: String,
    code: u8,
}

impl Failure {
    /// A bad option, file or unavailable feature.
    pub fn new(message: impl Into<String>) -> Self {
        Failure {
            message: message.into(),
            code: EXIT_USAGE,
        }
    }

    /// A guest fault with `--fault=exit`.
    pub fn guest(message: impl Into<String>) -> Self {
        Failure {
            message: message.into(),
            code: EXIT_GUEST_FAULT,
        }
    }
}

impl From<rcx::ImageError> for Failure {
    fn from(e: rcx::ImageError) -> Self {
        Failure::new(e.to_string())
    }
}

impl From<rcx_link::StateError> for Failure {
    fn from(e: rcx_link::StateError) -> Self {
        Failure::new(e.to_string())
    }
}

impl From<rcx::RcxError> for Failure {
    fn from(e: rcx::RcxError) -> Self {
        Failure::new(e.to_string())
    }
}

/// clap's multi-line message as one line: the text before its usage block,
/// without the `error:` prefix and tips.
fn one_sentence(message: &str) -> String {
    let parts: Vec<&str> = message
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty() && !l.starts_with("tip:"))
        .collect();
    let text = parts.join(" ");
    text.strip_prefix("error: ").unwrap_or(&text).to_string()
}

/// Write `text` to stdout. A reader that went away (`rcx-emu disasm … | head`)
/// ends the output quietly instead of a failed-print panic.
pub fn stdout_text(text: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Failure::new(format!("cannot write to stdout: {e}"))),
    }
}

fn init_logging(verbose: u8) {
    let default = match verbose {
        0 => "info",
        1 => "debug",
        _ => "trace",
    };
    // The JIT's code generator logs every function it compiles at info.
    #[cfg(feature = "jit")]
    let default = &format!("{default},cranelift_jit=warn,cranelift_codegen=warn");
    let mut builder =
        env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default));
    builder.target(env_logger::Target::Stderr);
    // One prefix everywhere: `[LEVEL target] message`. On a terminal a log
    // line first clears the status line and tells the front end to redraw it.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    builder.format(move |buf, record| {
        use std::io::Write;
        if tty {
            terminal::LOG_WRITTEN.store(true, std::sync::atomic::Ordering::Relaxed);
            write!(buf, "\r\x1b[K")?;
        }
        writeln!(
            buf,
            "[{} {}] {}",
            record.level(),
            record.target(),
            record.args()
        )
    });
    builder.init();
}

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            e.exit()
        }
        Err(e) => {
            eprintln!("rcx-emu: {}", one_sentence(&e.to_string()));
            return ExitCode::from(EXIT_USAGE);
        }
    };
    init_logging(cli.run.verbose);
    let result = match &cli.command {
        None => run::run(&cli.run),
        Some(cli::Command::Disasm(args)) => tools::disasm(args),
        Some(cli::Command::Decode { file }) => link::decode(file),
        Some(cli::Command::Replay { file, run }) => link::replay(file, run),
        Some(cli::Command::Bench { duration }) => bench::run(*duration),
        Some(cli::Command::Test(args)) => return rcx_scenario::cli::command(args),
        Some(cli::Command::Help { command }) => {
            cli::print_help(command.as_deref()).map_err(Failure::new)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("rcx-emu: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clap_errors_become_one_line() {
        let e = cli::Cli::try_parse_from(["rcx-emu", "--for", "3d"]).unwrap_err();
        let line = one_sentence(&e.to_string());
        assert!(
            !line.contains('\n') && line.contains("3d") && !line.starts_with("error:"),
            "{line}"
        );
        let e = cli::Cli::try_parse_from(["rcx-emu", "disasm"]).unwrap_err();
        let line = one_sentence(&e.to_string());
        assert!(line.contains("FILE"), "{line}");
    }
}
