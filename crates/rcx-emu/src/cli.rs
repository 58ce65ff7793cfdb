//! The command line as agreed in docs/cli.md, and parsers for its values.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use rcx::{Button, SensorSpec};

pub use rcx::consts::STATES_PER_MS;

/// rcx-emu: a cycle-level emulator of the LEGO Mindstorms RCX.
#[derive(Debug, Parser)]
#[command(
    name = "rcx-emu",
    version,
    about,
    args_conflicts_with_subcommands = true,
    disable_help_subcommand = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// Tools next to running a brick.
// `Replay` carries the run options; the enum is built once per process.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Disassemble a raw binary or S-record file.
    Disasm(DisasmArgs),
    /// Print a capture's packets with opcode names and arguments.
    Decode {
        /// The capture (JSON Lines).
        file: PathBuf,
    },
    /// Feed a capture's host side to a brick and compare the brick's side.
    Replay {
        /// The capture (JSON Lines).
        file: PathBuf,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Built-in benchmarks: emulated states per second, × real time.
    Bench {
        /// Emulated time to run.
        #[arg(long = "for", value_name = "DURATION", value_parser = parse_run_duration, default_value = "10s")]
        duration: u64,
    },
    /// Run scenario files (docs/scenarios.md): PASS/FAIL per expectation.
    Test(rcx_scenario::cli::TestArgs),
    /// Print this message or the help of the given subcommand.
    Help {
        /// The subcommand to explain.
        command: Option<String>,
    },
}

/// `rcx-emu help [COMMAND]`: the same text as `--help` (clap's own `help`
/// subcommand refuses `help --help`).
pub fn print_help(command: Option<&str>) -> Result<(), String> {
    use clap::CommandFactory;
    let mut cli = Cli::command();
    let text = match command {
        None => cli.render_long_help(),
        Some(name) => match cli.find_subcommand_mut(name) {
            Some(sub) => sub.render_long_help(),
            None => {
                return Err(format!(
                    "`{name}` is not a subcommand (use disasm, decode, replay, bench, test or help)"
                ))
            }
        },
    };
    print!("{text}");
    Ok(())
}

/// `disasm FILE [--base ADDR] [--start ADDR] [--len N]`.
#[derive(Debug, Args)]
pub struct DisasmArgs {
    /// Raw binary or S-record file.
    pub file: PathBuf,
    /// Load address of a raw binary.
    #[arg(long, value_parser = parse_addr, default_value = "0")]
    pub base: u16,
    /// First address to disassemble (default: the image's first byte).
    #[arg(long, value_parser = parse_addr)]
    pub start: Option<u16>,
    /// Number of bytes (default, and at most: to the end of the image).
    #[arg(long, value_parser = parse_count)]
    pub len: Option<usize>,
}

/// What a guest fault does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FaultPolicy {
    /// Report it as an event and keep running.
    Event,
    /// Stop with a non-zero exit status.
    Exit,
}

/// Emulated-time pacing: the link's one `Speed` type.
pub use rcx_link::Speed;

/// One `--press BUTTON@TIME[+HOLD]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Press {
    pub button: Button,
    pub at: u64,
    pub hold: u64,
}

/// One `--save-state FILE@TIME` (`FILE@exit`: `at` = [`SAVE_AT_EXIT`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SaveAt {
    pub path: PathBuf,
    pub at: u64,
}

/// `SaveAt::at` of `FILE@exit`: save when the run stops (limit, signal, quit).
pub const SAVE_AT_EXIT: u64 = u64::MAX;

/// One `--sensor N=SPEC`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorArg {
    pub input: u8,
    pub spec: SensorSpec,
}

/// Options for running a brick.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// ROM image: exactly 16 KiB raw binary, or S-record (default: the embedded open ROM).
    #[arg(long, value_name = "FILE")]
    pub rom: Option<PathBuf>,
    /// Firmware image: S-record (.srec, .lgo) or raw binary; loaded and started as a finished download would leave it.
    #[arg(long, value_name = "FILE")]
    pub firmware: Option<PathBuf>,
    /// Load address of a raw firmware binary (default 0x8000).
    #[arg(long, value_name = "ADDR", value_parser = parse_addr)]
    pub firmware_base: Option<u16>,
    /// Start from a save state instead of booting (docs/save-states.md); --rom and --firmware then only check that the state was made with them.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["off", "firmware_base"])]
    pub load_state: Option<PathBuf>,
    /// Save the whole machine to FILE when the emulated clock reaches TIME, and run on (`FILE@exit`: when the run stops); repeatable.
    #[arg(long, value_name = "FILE@TIME", value_parser = parse_save_at)]
    pub save_state: Vec<SaveAt>,
    /// Stop after this much emulated time: 250ms, 3s, 2m, 2h or 123456states.
    #[arg(long = "for", value_name = "DURATION", value_parser = parse_run_duration)]
    pub duration: Option<u64>,
    /// Emulated time runs at N × wall time, or `max` (unpaced).
    #[arg(long, value_name = "N|max", value_parser = parse_speed)]
    pub speed: Option<Speed>,
    /// Stay switched off after reset.
    #[arg(long)]
    pub off: bool,
    /// Press on-off, run, view or prgm at emulated TIME for HOLD (default 100ms); repeatable.
    #[arg(long, value_name = "BUTTON@TIME[+HOLD]", value_parser = parse_press)]
    pub press: Vec<Press>,
    /// Input N (1–3): raw:V, touch:0/1, light:PERCENT, temp:CELSIUS, rotation:STEPS_PER_S; repeatable.
    #[arg(long, value_name = "N=SPEC", value_parser = parse_sensor)]
    pub sensor: Vec<SensorArg>,
    /// Battery voltage in mV (0–15000).
    #[arg(long, value_name = "MV", default_value_t = rcx::board::DEFAULT_BATTERY_MV, value_parser = parse_battery, allow_negative_numbers = true)]
    pub battery: u32,
    /// Print the LCD as text at exit.
    #[arg(long)]
    pub print_lcd: bool,
    /// Write events as JSON Lines to FILE (`-` = stdout).
    #[arg(long, value_name = "FILE", value_parser = parse_output_path)]
    pub events: Option<String>,
    /// Also write every change of the motor latch byte as a `latch` event.
    #[arg(long)]
    pub events_latch: bool,
    /// The IR line (`--ir SPEC`).
    #[arg(
        long,
        value_name = "SPEC",
        help = "The IR line: none, pty[:LINK], tcp-listen:[ADDR:]PORT, tcp:ADDR:PORT, stdio, serial:DEV, tower:DEV"
    )]
    pub ir: Option<String>,
    /// Do not echo host bytes back to the host.
    #[arg(long)]
    pub no_echo: bool,
    /// Record every byte on the IR medium to FILE.
    #[arg(long, value_name = "FILE", value_parser = parse_record_path)]
    pub record: Option<PathBuf>,
    /// What a guest fault does: `event` (default) or `exit`.
    #[arg(long, value_name = "POLICY", value_enum, default_value_t = FaultPolicy::Event)]
    pub fault: FaultPolicy,
    /// Interpret every instruction (a build with the `jit` feature compiles
    /// hot code; this runs the reference interpreter instead: the same
    /// states, bytes and events, slower). A build without the JIT always
    /// interprets.
    #[arg(long)]
    pub no_jit: bool,
    // The web face and the LCD picture (docs/web.md).
    /// Serve the brick's face as a web page while it runs (the URL is printed).
    #[arg(long)]
    pub ui: bool,
    /// Port of the web face (0 = any free port).
    #[arg(long, value_name = "PORT", default_value_t = 8400)]
    pub ui_port: u16,
    /// Address the web face listens on (loopback unless told otherwise).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    pub ui_addr: std::net::IpAddr,
    /// Write the LCD as a PNG picture to FILE at exit.
    #[arg(long, value_name = "FILE")]
    pub lcd_png: Option<PathBuf>,
    /// More logging (-v debug, -vv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

/// Longest `--for`: 1000 hours of emulated time.
pub const MAX_RUN_STATES: u64 = 1000 * 3600 * 1000 * STATES_PER_MS;
/// Slowest and fastest `--speed` factors (beyond them pacing is meaningless:
/// a wait per slice longer than a minute, or shorter than the loop's turn).
pub const SPEED_RANGE: (f64, f64) = (1e-3, 1e4);
/// Highest `--battery` in mV (six alkaline cells fresh are about 9.6 V).
pub const MAX_BATTERY_MV: u32 = 15_000;

/// `250ms`, `3s`, `2m`, `2h`, `1500us`, `123456states` → states (zero allowed:
/// `--press run@0ms`).
pub fn parse_duration(s: &str) -> Result<u64, String> {
    use rcx_link::duration::{parse_states, DurationError};
    parse_states(s, MAX_RUN_STATES).map_err(|e| match e {
        DurationError::Malformed => format!(
            "`{}` is not a duration (use e.g. 250ms, 3s, 2m, 2h or 123456states)",
            s.trim()
        ),
        DurationError::TooLong => format!(
            "`{}` is longer than the 1000 hours a run may last",
            s.trim()
        ),
    })
}

/// `--for`: a [`parse_duration`] longer than zero and at most 1000 hours.
pub fn parse_run_duration(s: &str) -> Result<u64, String> {
    match parse_duration(s)? {
        0 => Err(format!(
            "`{s}` is no time at all: give --for a duration longer than zero (e.g. 250ms)"
        )),
        states => Ok(states),
    }
}

/// `--battery MV`: millivolts, 0 to [`MAX_BATTERY_MV`].
pub fn parse_battery(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(mv) if mv <= MAX_BATTERY_MV => Ok(mv),
        _ => Err(format!(
            "`{s}` is not a battery voltage (give millivolts from 0 to {MAX_BATTERY_MV}, e.g. 9000)"
        )),
    }
}

/// `--events FILE` / `--record FILE`: `-` or a path that is not a symlink
/// (the writers also open with O_NOFOLLOW; this gives the sentence early).
pub fn parse_output_path(s: &str) -> Result<String, String> {
    check_output_path(s).map(|()| s.to_string())
}

/// [`parse_output_path`] as a path (`--record`).
pub fn parse_record_path(s: &str) -> Result<PathBuf, String> {
    check_output_path(s).map(|()| PathBuf::from(s))
}

fn check_output_path(s: &str) -> Result<(), String> {
    if s.is_empty() {
        return Err("the output file name is empty".to_string());
    }
    if s != "-" && std::fs::symlink_metadata(s).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(format!(
            "`{s}` is a symlink; rcx-emu does not write through one (remove it or give another path)"
        ));
    }
    Ok(())
}

/// `0x8000`, `$8000`, `8000h` or decimal → 16-bit address.
pub fn parse_addr(s: &str) -> Result<u16, String> {
    let t = s.trim();
    let parsed = if let Some(h) = t
        .strip_prefix("0x")
        .or_else(|| t.strip_prefix("0X"))
        .or_else(|| t.strip_prefix('$'))
    {
        u16::from_str_radix(h, 16)
    } else if let Some(h) = t.strip_suffix('h').or_else(|| t.strip_suffix('H')) {
        u16::from_str_radix(h, 16)
    } else {
        t.parse::<u16>()
    };
    parsed.map_err(|_| format!("`{s}` is not a 16-bit address (use e.g. 0x8000)"))
}

/// A byte count, decimal or 0x-hex.
pub fn parse_count(s: &str) -> Result<usize, String> {
    let t = s.trim();
    let parsed = match t.strip_prefix("0x") {
        Some(h) => usize::from_str_radix(h, 16),
        None => t.parse(),
    };
    parsed.map_err(|_| format!("`{s}` is not a byte count"))
}

/// `N` (within [`SPEED_RANGE`]) or `max`: `Speed`'s one parser, then the range.
pub fn parse_speed(s: &str) -> Result<Speed, String> {
    let (lo, hi) = SPEED_RANGE;
    match s.trim().parse::<Speed>() {
        Ok(Speed::Times(v)) if !(lo..=hi).contains(&v) => Err(format!(
            "`{s}` is not a speed (give a factor from {lo} to {hi}, or `max`)"
        )),
        Ok(speed) => Ok(speed),
        Err(_) => Err(format!(
            "`{s}` is not a speed (give a factor from {lo} to {hi}, or `max`)"
        )),
    }
}

/// `BUTTON@TIME[+HOLD]`.
pub fn parse_press(s: &str) -> Result<Press, String> {
    let (name, when) = s
        .split_once('@')
        .ok_or_else(|| format!("`{s}` is not BUTTON@TIME[+HOLD]"))?;
    let button = Button::from_name(name.trim())
        .ok_or_else(|| format!("`{name}` is not a button (use on-off, run, view or prgm)"))?;
    let (at, hold) = match when.split_once('+') {
        Some((at, hold)) => (parse_duration(at)?, parse_duration(hold)?),
        None => (parse_duration(when)?, 100 * STATES_PER_MS),
    };
    if hold == 0 {
        return Err(format!("`{s}`: the hold time must be longer than zero"));
    }
    Ok(Press { button, at, hold })
}

/// `FILE@TIME` (the last `@` splits; TIME in [`parse_duration`]'s units,
/// emulated) or `FILE@exit`.
pub fn parse_save_at(s: &str) -> Result<SaveAt, String> {
    let (file, when) = s
        .rsplit_once('@')
        .ok_or_else(|| format!("`{s}` is not FILE@TIME (e.g. brick.state@2s)"))?;
    let at = if when == "exit" {
        SAVE_AT_EXIT
    } else {
        parse_duration(when)?
    };
    check_output_path(file)?;
    Ok(SaveAt {
        path: PathBuf::from(file),
        at,
    })
}

/// `N=SPEC` with N in 1–3.
pub fn parse_sensor(s: &str) -> Result<SensorArg, String> {
    let (n, spec) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not N=SPEC"))?;
    let input: u8 = match n.trim().parse() {
        Ok(v @ 1..=3) => v,
        _ => return Err(format!("`{n}` is not an input number (1–3)")),
    };
    let spec: SensorSpec = spec
        .parse()
        .map_err(|e: rcx::sensor::SensorSpecError| e.to_string())?;
    check_sensor_range(s, spec)?;
    Ok(SensorArg { input, spec })
}

/// Readings a sensor can give: light 0–100 %, temperature −31–93 °C (what
/// the 10-bit code of brickOS's formula spans), rotation up to ±10 000
/// steps per second.
fn check_sensor_range(s: &str, spec: SensorSpec) -> Result<(), String> {
    let (value, lo, hi, unit) = match spec {
        SensorSpec::Light(v) => (v, 0.0, 100.0, "%"),
        SensorSpec::Temperature(v) => (v, -31.0, 93.0, " °C"),
        SensorSpec::Rotation(v) => (v, -10_000.0, 10_000.0, " steps/s"),
        SensorSpec::Raw(_) | SensorSpec::Touch(_) => return Ok(()),
    };
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(format!(
            "`{s}`: {value}{unit} is outside what the sensor reads ({lo}{unit} to {hi}{unit})"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations() {
        assert_eq!(parse_duration("250ms"), Ok(4_000_000));
        assert_eq!(parse_duration("3s"), Ok(48_000_000));
        assert_eq!(parse_duration("2m"), Ok(1_920_000_000));
        assert_eq!(parse_duration("123456states"), Ok(123_456));
        assert_eq!(parse_duration("1.5ms"), Ok(24_000));
        assert_eq!(parse_duration("2h"), Ok(2 * 3600 * 16_000_000));
        assert_eq!(parse_duration("0ms"), Ok(0));
        for bad in [
            "",
            "ms",
            "3",
            "3d",
            "1.5states",
            "-1s",
            "1e400s",
            "inf",
            "NaN",
            "1001h",
        ] {
            assert!(parse_duration(bad).is_err(), "{bad}");
        }
        for bad in ["0s", "0.00001us", "0states"] {
            let e = parse_run_duration(bad).unwrap_err();
            assert!(e.contains("longer than zero"), "{e}");
        }
    }

    #[test]
    fn addresses_speeds_presses_sensors() {
        assert_eq!(parse_addr("0x8000"), Ok(0x8000));
        assert_eq!(parse_addr("8000h"), Ok(0x8000));
        assert_eq!(parse_addr("32768"), Ok(0x8000));
        assert!(parse_addr("0x10000").is_err());
        assert_eq!(parse_speed("max"), Ok(Speed::Max));
        assert_eq!(parse_speed("2.5"), Ok(Speed::Times(2.5)));
        for bad in [
            "0", "-1", "1e-23", "1e-300", "1e-6", "inf", "NaN", "1e9", "fast",
        ] {
            let e = parse_speed(bad).unwrap_err();
            assert!(e.contains("0.001 to 10000"), "{e}");
        }
        assert_eq!(parse_speed("0.001"), Ok(Speed::Times(0.001)));
        assert_eq!(
            parse_press("run@1s"),
            Ok(Press {
                button: Button::Run,
                at: 16_000_000,
                hold: 1_600_000
            })
        );
        assert_eq!(
            parse_press("on-off@0ms+2s"),
            Ok(Press {
                button: Button::OnOff,
                at: 0,
                hold: 32_000_000
            })
        );
        assert!(parse_press("stop@1s").is_err());
        assert!(parse_press("run").is_err());
        assert!(parse_press("run@1s+0ms").is_err());
        assert_eq!(
            parse_sensor("2=touch:1"),
            Ok(SensorArg {
                input: 2,
                spec: SensorSpec::Touch(true)
            })
        );
        assert!(parse_sensor("4=touch:1").is_err());
        assert!(parse_sensor("1=touch").is_err());
        assert!(parse_sensor("1=light:55").is_ok() && parse_sensor("1=temp:-20").is_ok());
        for bad in [
            "1=light:200",
            "1=light:-1",
            "2=temp:-500",
            "2=temp:150",
            "3=rotation:1e9",
        ] {
            let e = parse_sensor(bad).unwrap_err();
            assert!(e.contains("outside what the sensor reads"), "{bad}: {e}");
        }
    }

    /// Random option values (seeded, CI-fast): no parser panics, and every
    /// value a parser accepts lies within its documented range.
    #[test]
    fn random_option_values_never_panic_and_stay_in_range() {
        const PIECES: [&str; 24] = [
            "0", "1", "9", ".", "-", "+", "e", "E", "x", "0x", "$", "h", "ms", "us", "s", "m",
            "states", "max", "inf", "nan", ":", "=", "@", " ",
        ];
        const KINDS: [&str; 6] = ["raw:", "touch:", "light:", "temp:", "rotation:", ""];
        let mut seed = 0xC0FF_EE00_D15E_A5E5u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for round in 0..5_000 {
            let n = 1 + next() % 6;
            let mut v = String::new();
            for _ in 0..n {
                v.push_str(PIECES[(next() % PIECES.len() as u64) as usize]);
            }
            if let Ok(states) = parse_duration(&v) {
                assert!(states <= MAX_RUN_STATES, "{v}");
            }
            if let Ok(states) = parse_run_duration(&v) {
                assert!(states > 0 && states <= MAX_RUN_STATES, "{v}");
            }
            if let Ok(Speed::Times(f)) = parse_speed(&v) {
                assert!((SPEED_RANGE.0..=SPEED_RANGE.1).contains(&f), "{v}");
            }
            if let Ok(mv) = parse_battery(&v) {
                assert!(mv <= MAX_BATTERY_MV, "{v}");
            }
            let _ = parse_addr(&v);
            let _ = parse_count(&v);
            let _ = parse_press(&format!("run@{v}"));
            let kind = KINDS[(next() % KINDS.len() as u64) as usize];
            let spec = format!("{}={kind}{v}", 1 + next() % 4);
            if let Ok(arg) = parse_sensor(&spec) {
                assert!((1..=3).contains(&arg.input), "{spec}");
                match arg.spec {
                    SensorSpec::Light(p) => assert!((0.0..=100.0).contains(&p), "{spec}"),
                    SensorSpec::Temperature(c) => assert!((-31.0..=93.0).contains(&c), "{spec}"),
                    SensorSpec::Rotation(r) => assert!(r.abs() <= 10_000.0, "{spec}"),
                    SensorSpec::Raw(r) => assert!(r <= 1023, "{spec}"),
                    SensorSpec::Touch(_) => {}
                }
            }
            // Through clap too (every 10th value): an error, never a panic.
            if round % 10 != 0 {
                continue;
            }
            for opt in [
                "--for",
                "--speed",
                "--battery",
                "--sensor",
                "--press",
                "--ir",
            ] {
                if let Err(e) = Cli::try_parse_from(["rcx-emu", opt, v.as_str()]) {
                    assert!(!e.to_string().is_empty());
                }
            }
        }
    }

    #[test]
    fn battery_output_paths_and_help() {
        assert_eq!(parse_battery("9000"), Ok(9000));
        for bad in ["-5", "99999", "9V", ""] {
            let e = parse_battery(bad).unwrap_err();
            assert!(e.contains("0 to 15000"), "{e}");
        }
        // A negative value reaches the parser instead of clap's "unexpected argument".
        let e = Cli::try_parse_from(["rcx-emu", "--battery", "-5"]).unwrap_err();
        assert!(e.to_string().contains("not a battery voltage"), "{e}");
        let dir = std::env::temp_dir().join(format!("rcx-cli-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let link = dir.join("events.jsonl");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/etc/passwd", &link).unwrap();
        let l = link.to_str().unwrap();
        assert!(parse_output_path(l).unwrap_err().contains("symlink"));
        assert!(parse_record_path(l).is_err());
        assert_eq!(parse_output_path("-"), Ok("-".to_string()));
        std::fs::remove_dir_all(&dir).ok();
        let cli = Cli::try_parse_from(["rcx-emu", "help", "disasm"]).unwrap();
        assert!(
            matches!(cli.command, Some(Command::Help { command: Some(ref c) }) if c == "disasm")
        );
        let e = Cli::try_parse_from(["rcx-emu", "help", "--help"]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::DisplayHelp);
        assert!(print_help(Some("bogus")).is_err());
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
        let cli = Cli::try_parse_from([
            "rcx-emu",
            "--for",
            "1s",
            "--fault=exit",
            "--press",
            "run@10ms",
            "-vv",
        ])
        .unwrap();
        assert_eq!(
            (cli.run.duration, cli.run.fault, cli.run.verbose),
            (Some(16_000_000), FaultPolicy::Exit, 2)
        );
        let cli = Cli::try_parse_from([
            "rcx-emu", "disasm", "x.bin", "--base", "0x8000", "--len", "16",
        ])
        .unwrap();
        assert!(matches!(
            cli.command,
            Some(Command::Disasm(DisasmArgs {
                base: 0x8000,
                len: Some(16),
                ..
            }))
        ));
    }
}
