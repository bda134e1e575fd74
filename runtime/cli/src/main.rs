//! `awda-run`: the runtime binary. See `awda-run --help`.

use awda_infer::{LoadOptions, Model};
use awda_run::bench::{self, BenchOptions};
use awda_run::input::Threaded;
use awda_run::profile::load_profile;
use awda_run::record::{Header, Recorder};
use awda_run::serve::{End, Link, Never};
use awda_run::session::Session;
use awda_run::{error, info, log};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod args;
use args::{BenchArgs, Cli, Command, ConvertArgs, LinkArg, ReplayArgs, ServeArgs};

/// Where the profile is when `--profile` is not given.
const DEFAULT_PROFILE: &str = "profiles/metaworld-sawyer.toml";

fn main() -> ExitCode {
    // --help and --version exit 0 on stdout; a usage error exits 2 on stderr
    let cli = Cli::parse();
    log::set_level(cli.log.level());
    let result = match &cli.command {
        None => serve(&cli.serve),
        Some(Command::Replay(a)) => replay(a),
        Some(Command::Bench(a)) => run_bench(a),
        Some(Command::Convert(a)) => convert(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            error!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn profile_path(profile: &Option<PathBuf>) -> PathBuf {
    profile
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_PROFILE))
}

fn load_model(path: &Path, threads: usize) -> Result<Model, String> {
    let started = Instant::now();
    let m = Model::load(path, LoadOptions { threads }).map_err(|e| e.to_string())?;
    let mf = m.manifest();
    info!(
        "model `{}` ({}): T {} at {}x{}, attributes {:?}, loaded in {:.0} ms",
        mf.model_id,
        path.display(),
        mf.frames,
        mf.width,
        mf.height,
        mf.attributes.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        started.elapsed().as_secs_f64() * 1e3
    );
    Ok(m)
}

/// Peak resident memory of this process (Linux `VmHWM`), KiB.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn serve(a: &ServeArgs) -> Result<ExitCode, String> {
    let path = profile_path(&a.profile);
    let (profile, profile_text) = load_profile(&path)?;
    let model = a
        .model
        .as_deref()
        .map(|m| load_model(m, a.threads))
        .transpose()?;
    if model.is_none() {
        info!("no model: plans come by SetPlan only (oracle mode)");
    }
    let token = awda_run::token::load(
        a.token_file.as_deref(),
        std::env::var(awda_run::token::TOKEN_ENV).ok(),
    )?;
    if token.is_some() {
        info!("a token is required: every Hello must be a HelloToken carrying it");
    }
    let limits = profile.link;
    let mut session = Session::new(profile, model, a.max_demo_frames);
    session.set_token(token);
    let mut recorder = match &a.record {
        Some(file) => {
            let f = std::fs::File::create(file).map_err(|e| format!("{}: {e}", file.display()))?;
            let header = Header {
                profile: profile_text,
                model: a.model.as_ref().map(|m| m.display().to_string()),
                max_demo_frames: a.max_demo_frames,
                threads: a.threads,
            };
            info!("recording to {}", file.display());
            Some(Recorder::new(BufWriter::new(f), &header).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    let clock = Instant::now();
    let result = match &a.link {
        LinkArg::Stdio => {
            let mut link = Link::default();
            let mut stdin = Threaded::new(std::io::stdin());
            let stdout = std::io::stdout().lock();
            link.serve(
                &mut session,
                &mut stdin,
                BufWriter::new(stdout),
                recorder.as_mut(),
                clock,
                &mut Never,
            )
            .map(|end| end == End::Closed && session.refused())
        }
        LinkArg::Tcp(addr) => {
            let addrs = awda_run::tcp::loopback_addrs(addr)?;
            let listener =
                std::net::TcpListener::bind(&addrs[..]).map_err(|e| format!("{addr}: {e}"))?;
            // the bound address, so `tcp:127.0.0.1:0` (any free port) tells which
            let bound = listener.local_addr().map_err(|e| format!("{addr}: {e}"))?;
            info!("listening on {bound}");
            awda_run::tcp::serve(
                &listener,
                &mut session,
                limits,
                recorder.as_mut(),
                clock,
                a.record.is_some(),
            )
            .map(|served| served.refused)
        }
    };
    if let Some(r) = recorder.as_mut() {
        r.flush().map_err(|e| e.to_string())?;
    }
    info!("link closed; peak_rss_kib={}", peak_rss_kib().unwrap_or(0));
    match result {
        Ok(false) => Ok(ExitCode::SUCCESS),
        Ok(true) => {
            error!("the robot's Hello was refused (see the error above)");
            Ok(ExitCode::from(3))
        }
        Err(e) => Err(format!("link: {e}")),
    }
}

fn replay(a: &ReplayArgs) -> Result<ExitCode, String> {
    let report = awda_run::replay::replay(&a.file, a.model.as_deref())?;
    println!(
        "{} frames in, {} frames out: {}",
        report.frames_in,
        report.frames_out,
        report.verdict()
    );
    Ok(if report.mismatch.is_none() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn run_bench(a: &BenchArgs) -> Result<ExitCode, String> {
    let path = profile_path(&a.profile);
    let (profile, _) = load_profile(&path)?;
    let python = a.python.clone().or_else(|| {
        let venv = PathBuf::from(".venv/bin/python");
        venv.exists().then_some(venv)
    });
    let opts = BenchOptions {
        profile,
        profile_path: path,
        model: a.model.clone(),
        threads: a.threads,
        steps: a.steps,
        runs: a.runs,
        python,
    };
    let report = bench::run(&opts)?;
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    println!("{text}");
    if let Some(file) = &a.json {
        std::fs::write(file, text + "\n").map_err(|e| format!("{}: {e}", file.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(feature = "onnx")]
fn convert(a: &ConvertArgs) -> Result<ExitCode, String> {
    awda_infer::convert_to_nnef(&a.model, &a.out).map_err(|e| e.to_string())?;
    info!("wrote {} (manifest beside it)", a.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The deploy build has no ONNX reader: models come converted.
#[cfg(not(feature = "onnx"))]
fn convert(a: &ConvertArgs) -> Result<ExitCode, String> {
    Err(format!(
        "cannot write {}: this build reads NNEF only; convert {} with a full awda-run build",
        a.out.display(),
        a.model.display()
    ))
}
