//! Command-line arguments (hand-parsed: a handful of flags do not need a parser crate).

use std::path::PathBuf;

/// Usage text.
pub const USAGE: &str = "\
usage:
  awda-run [--model M.onnx] [--profile P.toml] [--link stdio|tcp:127.0.0.1:PORT]
           [--record FILE] [--threads N] [--max-demo-frames N] [--token-file F] [-v | -q]
      serve a robot; without --model, plans come only by SetPlan (oracle mode);
      with --token-file (or $AWDA_TOKEN) every Hello must be a HelloToken with it
  awda-run replay FILE [--model M.onnx]
      re-run a recording and check every outbound frame bit for bit
  awda-run bench [--model M.onnx] [--profile P.toml] [--threads N] [--steps N]
           [--runs N] [--python PY] [--json FILE]
      control-step latency, tract vs onnxruntime, peak memory, binary size
  awda-run convert --model M.onnx --out M.nnef.tar
      write the model as a tract NNEF archive (manifest beside it)";

/// Where the robot link is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LinkArg {
    /// stdin / stdout.
    Stdio,
    /// Listen on this loopback address.
    Tcp(String),
}

/// Parsed arguments.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Args {
    /// Subcommand: serve (none), `replay`, `bench`, `convert`.
    pub command: Option<String>,
    /// Positional argument (the replay file).
    pub file: Option<PathBuf>,
    /// `--model`.
    pub model: Option<PathBuf>,
    /// `--profile`.
    pub profile: Option<PathBuf>,
    /// `--link`.
    pub link: LinkArg,
    /// `--record`.
    pub record: Option<PathBuf>,
    /// `--token-file`.
    pub token_file: Option<PathBuf>,
    /// `--threads`.
    pub threads: usize,
    /// `--max-demo-frames`.
    pub max_demo_frames: u16,
    /// Log level (0..3).
    pub level: u8,
    /// `--steps` (bench).
    pub steps: usize,
    /// `--runs` (bench).
    pub runs: usize,
    /// `--python` (bench).
    pub python: Option<PathBuf>,
    /// `--json` (bench).
    pub json: Option<PathBuf>,
    /// `--out` (convert).
    pub out: Option<PathBuf>,
}

/// Parses `argv` (without the program name).
pub fn parse(argv: &[String]) -> Result<Args, String> {
    let mut a = Args {
        command: None,
        file: None,
        model: None,
        profile: None,
        link: LinkArg::Stdio,
        record: None,
        token_file: None,
        threads: 1,
        max_demo_frames: 64,
        level: 2,
        steps: 20_000,
        runs: 30,
        python: None,
        json: None,
        out: None,
    };
    let mut it = argv.iter();
    while let Some(arg) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match arg.as_str() {
            "--model" => a.model = Some(value("--model")?.into()),
            "--profile" => a.profile = Some(value("--profile")?.into()),
            "--record" => a.record = Some(value("--record")?.into()),
            "--token-file" => a.token_file = Some(value("--token-file")?.into()),
            "--python" => a.python = Some(value("--python")?.into()),
            "--json" => a.json = Some(value("--json")?.into()),
            "--out" => a.out = Some(value("--out")?.into()),
            "--link" => {
                let v = value("--link")?;
                a.link = match v.as_str() {
                    "stdio" => LinkArg::Stdio,
                    t if t.starts_with("tcp:") => {
                        let addr = &t[4..];
                        // the resolved addresses must all be loopback, whatever the spelling
                        awda_run::tcp::loopback_addrs(addr)
                            .map_err(|e| format!("--link {t}: {e}"))?;
                        LinkArg::Tcp(addr.to_string())
                    }
                    _ => return Err(format!("--link {v}: expected stdio or tcp:127.0.0.1:PORT")),
                }
            }
            "--threads" => a.threads = number(&value("--threads")?, "--threads")?.max(1),
            "--steps" => a.steps = number(&value("--steps")?, "--steps")?.max(100),
            "--runs" => a.runs = number(&value("--runs")?, "--runs")?.max(1),
            "--max-demo-frames" => {
                a.max_demo_frames = number(&value("--max-demo-frames")?, "--max-demo-frames")?
                    .clamp(1, u16::MAX as usize) as u16
            }
            "-v" | "--verbose" => a.level = 3,
            "-q" | "--quiet" => a.level = 1,
            "-h" | "--help" => return Err(String::new()),
            "replay" | "bench" | "convert" if a.command.is_none() => a.command = Some(arg.clone()),
            s if s.starts_with('-') => return Err(format!("unknown option {s}")),
            s if a.command.as_deref() == Some("replay") && a.file.is_none() => {
                a.file = Some(s.into())
            }
            s => return Err(format!("unexpected argument {s}")),
        }
    }
    Ok(a)
}

fn number(s: &str, name: &str) -> Result<usize, String> {
    s.parse().map_err(|_| format!("{name} {s}: not a number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Result<Args, String> {
        parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>())
    }

    #[test]
    fn parses_serve_replay_bench() {
        let a = args("--model m.onnx --profile p.toml --link tcp:127.0.0.1:5000 --record r.bin")
            .unwrap();
        assert_eq!(a.link, LinkArg::Tcp("127.0.0.1:5000".into()));
        assert_eq!(a.record, Some("r.bin".into()));
        let a = args("replay r.bin").unwrap();
        assert_eq!(
            (a.command.as_deref(), a.file),
            (Some("replay"), Some("r.bin".into()))
        );
        assert_eq!(args("bench --threads 2").unwrap().threads, 2);
        assert!(args("--link tcp:0.0.0.0:5000").is_err());
        assert!(args("--link tcp:[::]:5000").is_err());
        assert_eq!(
            args("--link tcp:127.0.0.2:5000").unwrap().link,
            LinkArg::Tcp("127.0.0.2:5000".into())
        );
        assert_eq!(
            args("--token-file t.txt").unwrap().token_file,
            Some("t.txt".into())
        );
        assert!(args("--bogus").is_err());
        assert!(args("--threads x").is_err());
    }
}
