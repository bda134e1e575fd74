//! Command-line arguments, parsed by clap (builder API: see the workspace Cargo.toml for
//! why not derive). Without a subcommand `awda-run` serves a robot; `replay`, `bench` and
//! `convert` are the other modes, each with its own `--help`.

use clap::error::ErrorKind;
use clap::parser::ValueSource;
use clap::{Arg, ArgAction, ArgMatches};
use std::ffi::OsString;
use std::path::PathBuf;

/// The whole command line.
#[derive(Clone, Debug)]
pub struct Cli {
    /// The mode; none: serve a robot.
    pub command: Option<Command>,
    /// Serve flags (used when no subcommand is given).
    pub serve: ServeArgs,
    /// Log level flags, accepted by every mode.
    pub log: LogArgs,
}

/// `-v` / `-q`, accepted before or after a subcommand; the last one given wins.
#[derive(Clone, Debug)]
pub struct LogArgs {
    /// `-v`: log more (debug).
    pub verbose: bool,
    /// `-q`: log only warnings and errors.
    pub quiet: bool,
}

impl LogArgs {
    /// The log level: 1 quiet, 2 default, 3 verbose.
    pub fn level(&self) -> u8 {
        match (self.verbose, self.quiet) {
            (true, _) => 3,
            (_, true) => 1,
            _ => 2,
        }
    }
}

/// The modes other than serving.
#[derive(Clone, Debug)]
pub enum Command {
    /// Re-run a recording and check every outbound frame bit for bit.
    Replay(ReplayArgs),
    /// Control-step latency, tract vs onnxruntime, peak memory, binary size.
    Bench(BenchArgs),
    /// Write the model as a tract NNEF archive (manifest beside it).
    Convert(ConvertArgs),
}

/// Serving a robot (no subcommand).
#[derive(Clone, Debug)]
pub struct ServeArgs {
    /// `--model`: ONNX or NNEF archive (manifest beside it); none: oracle mode.
    pub model: Option<PathBuf>,
    /// `--profile`: the robot profile.
    pub profile: Option<PathBuf>,
    /// `--link`: stdio or loopback TCP.
    pub link: LinkArg,
    /// `--record`: the session recording to write.
    pub record: Option<PathBuf>,
    /// `--threads`: inference threads (at least 1).
    pub threads: usize,
    /// `--max-demo-frames`: demonstration frames accepted per episode.
    pub max_demo_frames: u16,
    /// `--token-file`: the Hello token.
    pub token_file: Option<PathBuf>,
}

/// `awda-run replay`.
#[derive(Clone, Debug)]
pub struct ReplayArgs {
    /// The recording.
    pub file: PathBuf,
    /// `--model`: the model the session was served with, if any.
    pub model: Option<PathBuf>,
}

/// `awda-run bench`.
#[derive(Clone, Debug)]
pub struct BenchArgs {
    /// `--model`: timed in tract and onnxruntime; none: the control step only.
    pub model: Option<PathBuf>,
    /// `--profile`: the robot profile.
    pub profile: Option<PathBuf>,
    /// `--threads`: inference threads for both runtimes (at least 1).
    pub threads: usize,
    /// `--steps`: control steps timed per case (at least 100).
    pub steps: usize,
    /// `--runs`: inference runs timed per runtime (at least 1).
    pub runs: usize,
    /// `--python`: the Python with onnxruntime.
    pub python: Option<PathBuf>,
    /// `--json`: also write the report here.
    pub json: Option<PathBuf>,
}

/// `awda-run convert`.
#[derive(Clone, Debug)]
pub struct ConvertArgs {
    /// `--model`: the ONNX model (manifest beside it).
    pub model: PathBuf,
    /// `--out`: the NNEF archive to write.
    pub out: PathBuf,
}

/// The flags of serving (no subcommand).
const SERVE_FLAGS: [&str; 7] = [
    "model",
    "profile",
    "link",
    "record",
    "threads",
    "max-demo-frames",
    "token-file",
];

const DEFAULT_PROFILE_HELP: &str = "The robot profile [default: profiles/metaworld-sawyer.toml]";

fn path(name: &'static str, value: &'static str, help: &'static str) -> Arg {
    Arg::new(name)
        .long(name)
        .value_name(value)
        .help(help)
        .value_parser(clap::value_parser!(PathBuf))
}

fn count(name: &'static str, min: usize, default: &'static str, help: &'static str) -> Arg {
    Arg::new(name)
        .long(name)
        .value_name("N")
        .help(help)
        .default_value(default)
        .value_parser(move |s: &str| number(s).map(|n| n.max(min)))
}

fn model(help: &'static str) -> Arg {
    path("model", "M.onnx", help)
}

fn profile() -> Arg {
    path("profile", "P.toml", DEFAULT_PROFILE_HELP)
}

/// The clap definition of the command line.
pub fn command() -> clap::Command {
    // listed after each mode's own flags
    let global = |a: Arg| {
        a.global(true)
            .action(ArgAction::SetTrue)
            .display_order(1000)
    };
    clap::Command::new("awda-run")
        .version(env!("CARGO_PKG_VERSION"))
        .about("The AWDA runtime: serves a robot over the awda-schema protocol")
        .long_about(
            "The AWDA runtime: serves a robot over the awda-schema protocol (stdio or \
             loopback TCP); logs go to stderr. Without --model, plans come only by SetPlan \
             (oracle mode); with --token-file (or $AWDA_TOKEN) every Hello must be a \
             HelloToken carrying the token.",
        )
        .arg(global(
            Arg::new("verbose")
                .short('v')
                .long("verbose")
                .help("Log more (debug)")
                .overrides_with("quiet"),
        ))
        .arg(global(
            Arg::new("quiet")
                .short('q')
                .long("quiet")
                .help("Log only warnings and errors")
                .overrides_with("verbose"),
        ))
        .arg(model(
            "The model (ONNX, or an NNEF archive), manifest beside it; none: oracle mode",
        ))
        .arg(profile())
        .arg(
            Arg::new("link")
                .long("link")
                .value_name("stdio|tcp:127.0.0.1:PORT")
                .help("The robot link: stdio, or tcp: and a loopback address")
                .default_value("stdio")
                .value_parser(parse_link),
        )
        .arg(path(
            "record",
            "FILE",
            "Record the session to this file (for replay)",
        ))
        .arg(count("threads", 1, "1", "Inference threads (at least 1)"))
        .arg(
            Arg::new("max-demo-frames")
                .long("max-demo-frames")
                .value_name("N")
                .help("Demonstration frames accepted per episode (1 to 65535)")
                .default_value("64")
                .value_parser(|s: &str| number(s).map(|n| n.clamp(1, u16::MAX as usize) as u16)),
        )
        .arg(path(
            "token-file",
            "F",
            "Every Hello must be a HelloToken with the token in this file (else $AWDA_TOKEN)",
        ))
        .subcommand(
            clap::Command::new("replay")
                .about("Re-run a recording and check every outbound frame bit for bit")
                .arg(
                    Arg::new("file")
                        .value_name("FILE")
                        .help("The recording (--record of a served session)")
                        .required(true)
                        .value_parser(clap::value_parser!(PathBuf)),
                )
                .arg(model("The model the session was served with, if any")),
        )
        .subcommand(
            clap::Command::new("bench")
                .about("Control-step latency, tract vs onnxruntime, peak memory, binary size")
                .arg(model(
                    "The model to time in tract and onnxruntime; none: the control step only",
                ))
                .arg(profile())
                .arg(count(
                    "threads",
                    1,
                    "1",
                    "Inference threads for both runtimes (at least 1)",
                ))
                .arg(count(
                    "steps",
                    100,
                    "20000",
                    "Control steps timed per case (under 100 counts as 100)",
                ))
                .arg(count(
                    "runs",
                    1,
                    "30",
                    "Inference runs timed per runtime (at least 1)",
                ))
                .arg(path(
                    "python",
                    "PY",
                    "The Python with onnxruntime [default: .venv/bin/python when it exists]",
                ))
                .arg(path("json", "FILE", "Also write the report to this file")),
        )
        .subcommand(
            clap::Command::new("convert")
                .about("Write the model as a tract NNEF archive (manifest beside it)")
                .arg(model("The ONNX model (its manifest beside it)").required(true))
                .arg(path("out", "M.nnef.tar", "The NNEF archive to write").required(true)),
        )
}

impl Cli {
    /// Parses a command line (program name first); `--help`, `--version` and usage
    /// errors come back as clap errors (`Error::exit` prints them, exit 0 or 2).
    pub fn try_parse_from<I, T>(argv: I) -> Result<Self, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        let m = command().try_get_matches_from(argv)?;
        if m.subcommand().is_some() {
            // serve flags belong to serving: refused before a subcommand, not dropped
            if let Some(id) = SERVE_FLAGS
                .iter()
                .find(|id| m.value_source(id) == Some(ValueSource::CommandLine))
            {
                return Err(command().error(
                    ErrorKind::ArgumentConflict,
                    format!("--{id} is a serve flag: it does not go with a subcommand"),
                ));
            }
        }
        let log = LogArgs {
            verbose: m.get_flag("verbose"),
            quiet: m.get_flag("quiet"),
        };
        let command = match m.subcommand() {
            None => None,
            Some(("replay", s)) => Some(Command::Replay(ReplayArgs {
                file: req(s, "file"),
                model: opt(s, "model"),
            })),
            Some(("bench", s)) => Some(Command::Bench(BenchArgs {
                model: opt(s, "model"),
                profile: opt(s, "profile"),
                threads: req(s, "threads"),
                steps: req(s, "steps"),
                runs: req(s, "runs"),
                python: opt(s, "python"),
                json: opt(s, "json"),
            })),
            Some(("convert", s)) => Some(Command::Convert(ConvertArgs {
                model: req(s, "model"),
                out: req(s, "out"),
            })),
            Some((other, _)) => unreachable!("subcommand {other} is not defined"),
        };
        let serve = ServeArgs {
            model: opt(&m, "model"),
            profile: opt(&m, "profile"),
            link: req(&m, "link"),
            record: opt(&m, "record"),
            threads: req(&m, "threads"),
            max_demo_frames: req(&m, "max-demo-frames"),
            token_file: opt(&m, "token-file"),
        };
        Ok(Self {
            command,
            serve,
            log,
        })
    }

    /// Parses this process's arguments; prints help, version or the usage error and
    /// exits (0 or 2) when there is nothing to run.
    pub fn parse() -> Self {
        Self::try_parse_from(std::env::args_os()).unwrap_or_else(|e| e.exit())
    }
}

fn opt<T: Clone + Send + Sync + 'static>(m: &ArgMatches, name: &str) -> Option<T> {
    m.get_one::<T>(name).cloned()
}

/// A value that is required or has a default: clap has refused the line without it.
fn req<T: Clone + Send + Sync + 'static>(m: &ArgMatches, name: &str) -> T {
    opt(m, name).unwrap_or_else(|| unreachable!("--{name} is required or has a default"))
}

/// Where the robot link is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LinkArg {
    /// stdin / stdout.
    Stdio,
    /// Listen on this loopback address.
    Tcp(String),
}

/// `--link`: `stdio`, or `tcp:` and an address whose resolutions are all loopback.
fn parse_link(v: &str) -> Result<LinkArg, String> {
    match v {
        "stdio" => Ok(LinkArg::Stdio),
        t if t.starts_with("tcp:") => {
            let addr = &t[4..];
            // the resolved addresses must all be loopback, whatever the spelling
            awda_run::tcp::loopback_addrs(addr)?;
            Ok(LinkArg::Tcp(addr.to_string()))
        }
        _ => Err("expected stdio or tcp:127.0.0.1:PORT".into()),
    }
}

fn number(s: &str) -> Result<usize, String> {
    s.parse().map_err(|_| format!("{s}: not a number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("awda-run").chain(s.split_whitespace()))
    }

    #[test]
    fn definition_is_consistent() {
        command().debug_assert();
    }

    #[test]
    fn parses_serve_replay_bench_convert() {
        let a = args("--model m.onnx --profile p.toml --link tcp:127.0.0.1:5000 --record r.bin")
            .unwrap();
        assert!(a.command.is_none());
        assert_eq!(a.serve.link, LinkArg::Tcp("127.0.0.1:5000".into()));
        assert_eq!(a.serve.record, Some("r.bin".into()));
        assert_eq!(a.serve.model, Some("m.onnx".into()));
        assert_eq!(a.serve.profile, Some("p.toml".into()));
        assert_eq!((a.serve.threads, a.serve.max_demo_frames), (1, 64));
        assert_eq!(args("").unwrap().serve.link, LinkArg::Stdio);
        match args("replay r.bin --model m.onnx").unwrap().command {
            Some(Command::Replay(r)) => {
                assert_eq!((r.file, r.model), ("r.bin".into(), Some("m.onnx".into())))
            }
            other => panic!("expected replay, got {other:?}"),
        }
        match args("bench --threads 2 --steps 5 --runs 0 --json j.json")
            .unwrap()
            .command
        {
            Some(Command::Bench(b)) => {
                assert_eq!((b.threads, b.steps, b.runs), (2, 100, 1));
                assert_eq!(b.json, Some("j.json".into()));
            }
            other => panic!("expected bench, got {other:?}"),
        }
        match args("convert --model m.onnx --out m.nnef.tar")
            .unwrap()
            .command
        {
            Some(Command::Convert(c)) => {
                assert_eq!((c.model, c.out), ("m.onnx".into(), "m.nnef.tar".into()))
            }
            other => panic!("expected convert, got {other:?}"),
        }
        assert_eq!(
            args("--token-file t.txt").unwrap().serve.token_file,
            Some("t.txt".into())
        );
        assert_eq!(
            args("--link tcp:127.0.0.2:5000").unwrap().serve.link,
            LinkArg::Tcp("127.0.0.2:5000".into())
        );
        assert_eq!(
            args("--max-demo-frames 0").unwrap().serve.max_demo_frames,
            1
        );
        assert_eq!(
            args("--max-demo-frames 100000")
                .unwrap()
                .serve
                .max_demo_frames,
            u16::MAX
        );
        assert_eq!(args("--threads 0").unwrap().serve.threads, 1);
    }

    #[test]
    fn log_level_flags_anywhere_last_wins() {
        assert_eq!(args("").unwrap().log.level(), 2);
        assert_eq!(args("-q").unwrap().log.level(), 1);
        assert_eq!(args("--verbose").unwrap().log.level(), 3);
        assert_eq!(args("-v -q").unwrap().log.level(), 1);
        assert_eq!(args("-q -v").unwrap().log.level(), 3);
        assert_eq!(args("replay r.bin -q").unwrap().log.level(), 1);
        assert_eq!(args("-v bench").unwrap().log.level(), 3);
    }

    #[test]
    fn refuses_bad_input() {
        let kind = |s: &str| args(s).unwrap_err().kind();
        assert_eq!(kind("--bogus"), ErrorKind::UnknownArgument);
        assert_eq!(kind("--threads x"), ErrorKind::ValueValidation);
        assert_eq!(kind("--threads"), ErrorKind::InvalidValue);
        assert_eq!(kind("--link tcp:0.0.0.0:5000"), ErrorKind::ValueValidation);
        assert_eq!(kind("--link tcp:[::]:5000"), ErrorKind::ValueValidation);
        assert_eq!(kind("--link serial"), ErrorKind::ValueValidation);
        assert_eq!(kind("replay"), ErrorKind::MissingRequiredArgument);
        assert_eq!(
            kind("convert --model m.onnx"),
            ErrorKind::MissingRequiredArgument
        );
        // serve flags belong to serving: not silently dropped before a subcommand
        assert_eq!(kind("--record r.bin replay x"), ErrorKind::ArgumentConflict);
        assert_eq!(kind("--model m.onnx bench"), ErrorKind::ArgumentConflict);
        // flags of another mode are refused, not ignored
        assert_eq!(kind("replay r.bin --steps 5"), ErrorKind::UnknownArgument);
        assert_eq!(kind("bench --record r.bin"), ErrorKind::UnknownArgument);
        assert_eq!(kind("replay a b"), ErrorKind::UnknownArgument);
    }

    #[test]
    fn help_per_subcommand() {
        for (argv, flags) in [
            (
                "--help",
                &["--model", "--link", "--record", "--token-file"][..],
            ),
            ("replay --help", &["FILE", "--model"][..]),
            (
                "bench --help",
                &["--steps", "--runs", "--python", "--json"][..],
            ),
            ("convert --help", &["--model", "--out"][..]),
        ] {
            let e = args(argv).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::DisplayHelp, "{argv}");
            let text = e.to_string();
            for f in flags {
                assert!(text.contains(f), "{argv}: no {f} in\n{text}");
            }
        }
        assert!(!args("replay --help")
            .unwrap_err()
            .to_string()
            .contains("--steps"));
    }
}
