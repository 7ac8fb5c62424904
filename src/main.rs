//! Command line only: parse the arguments, start MPI for a run (and only
//! for a run: `--help`, `--version`, `check`, `verify` and `analyse` work on a
//! login node without `mpirun`), hand over to the driver.
//!
//!   dropmpi SCENE.toml [--set key.path=value]... [--output DIR] [--restart CHECKPOINT] [--threads N]
//!   dropmpi check SCENE.toml [--set key.path=value]... [--cores C]   (C: suggest ranks x threads)
//!   dropmpi verify FILE...      (snapshots and checkpoints: whole, checksums match)
//!   dropmpi analyse OUT_DIR [--json] [--particles] [--rest-speed V]   (docs/analysis.md)
//!
//! Exit codes: 0 done, 1 output (I/O) error, 2 bad input, 3 the run became
//! unstable, 4 stopped on SIGTERM after writing a checkpoint.

use dropmpi::domain::Domain;
use dropmpi::run::{self, RunError};
use dropmpi::scene;
use std::io::Write;
use std::path::PathBuf;

/// The most cores `check --cores` advises on: the advice prices every
/// split and grid of the cores, and on the thinnest plain slabs each of its
/// points is a ghost on hundreds of ranks (`scaling::decompose::loads`), so
/// its time grows with the cores (about half a minute at 4096).
const MAX_CORES: usize = 4096;

const USAGE: &str = "usage: dropmpi SCENE.toml [--set key.path=value]... [--output DIR] [--restart CHECKPOINT] [--threads N]\n       dropmpi check SCENE.toml [--set key.path=value]... [--cores C]\n       dropmpi verify SNAPSHOT_OR_CHECKPOINT.h5...\n       dropmpi analyse OUT_DIR [--json] [--particles] [--rest-speed V]";

struct Args {
    check: bool,
    /// `dropmpi verify FILE...`: the files.
    verify: Vec<String>,
    scene: String,
    overrides: Vec<String>,
    output: Option<String>,
    restart: Option<String>,
    /// `check --cores C`: also suggest ranks x threads for C cores.
    cores: Option<usize>,
}

fn parse_args(raw: &[String]) -> Result<Args, String> {
    let mut args = Args {
        check: false,
        verify: Vec::new(),
        scene: String::new(),
        overrides: Vec::new(),
        output: None,
        restart: None,
        cores: None,
    };
    let mut rest = raw.iter();
    let mut positional = Vec::new();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--set" => args
                .overrides
                .push(rest.next().ok_or("--set needs key.path=value")?.clone()),
            // Sugar for `--set decomposition.threads=N`: validated with the scene.
            "--threads" => args.overrides.push(format!(
                "decomposition.threads={}",
                rest.next().ok_or("--threads needs a number")?
            )),
            s if s.starts_with("--threads=") => args
                .overrides
                .push(format!("decomposition.threads={}", &s["--threads=".len()..])),
            "--cores" => {
                let value = rest.next().ok_or("--cores needs a number of cores")?;
                args.cores = Some(
                    value
                        .parse()
                        .ok()
                        .filter(|c| (1..=MAX_CORES).contains(c))
                        .ok_or(format!("--cores needs a whole number from 1 to {MAX_CORES} (the layout advice predicts every split of them, up to {MAX_CORES} ranks)"))?,
                );
            }
            "--output" => args.output = Some(rest.next().ok_or("--output needs a directory")?.clone()),
            "--restart" => args.restart = Some(rest.next().ok_or("--restart needs a checkpoint file")?.clone()),
            s if s.starts_with("--restart=") => args.restart = Some(s["--restart=".len()..].to_string()),
            s if s.starts_with("--set=") => args.overrides.push(s["--set=".len()..].to_string()),
            s if s.starts_with("--output=") => args.output = Some(s["--output=".len()..].to_string()),
            s if s.starts_with('-') => return Err(format!("unknown option '{s}'")),
            _ => positional.push(a.clone()),
        }
    }
    match positional.as_slice() {
        [cmd] if cmd == "verify" => return Err("verify needs at least one file".into()),
        [cmd, files @ ..] if cmd == "verify" => {
            if !args.overrides.is_empty() || args.output.is_some() || args.restart.is_some() {
                return Err("verify takes only files".into());
            }
            args.verify = files.to_vec();
        }
        _ if args.cores.is_some() && positional.first().is_none_or(|c| c != "check") => {
            return Err("--cores goes with check".into())
        }
        [cmd, file] if cmd == "check" => {
            args.check = true;
            args.scene = file.clone();
        }
        [file] => args.scene = file.clone(),
        _ => return Err("expected one scene file".into()),
    }
    Ok(args)
}

fn init_logger(rank: i32) {
    // Rank 0 reports progress; other ranks only warnings, unless RUST_LOG says otherwise.
    let default = if rank == 0 { "info" } else { "warn" };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default))
        .format(move |buf, record| writeln!(buf, "[{} rank {rank}] {}", record.level(), record.args()))
        .init();
}

/// The rank a launcher gave this process, read from its environment (MPICH
/// and Intel MPI `PMI_RANK`, Open MPI `OMPI_COMM_WORLD_RANK`, Slurm
/// `SLURM_PROCID`): the commands that need no MPI run without it, and under
/// `mpirun -n N` only the first process prints.
fn launcher_rank() -> i32 {
    ["PMI_RANK", "OMPI_COMM_WORLD_RANK", "SLURM_PROCID"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse().ok())
        .unwrap_or(0)
}

/// One line on stdout; a closed pipe (`| head`) is not an error of the command.
fn say(line: &str) {
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// The commands that need no MPI (`--help`, `--version`, `analyse`, `verify`,
/// `check`), so that they work on a login node without `mpirun`; `None` for a run.
fn command_without_mpi(raw: &[String]) -> Option<i32> {
    let root = launcher_rank() == 0;
    if raw.iter().any(|a| a == "--help" || a == "-h") {
        if root {
            say(USAGE);
        }
        return Some(0);
    }
    if raw.iter().any(|a| a == "--version") {
        if root {
            use dropmpi::io::provenance::{COMMIT, VERSION};
            say(&format!("dropmpi {VERSION} (commit {COMMIT})"));
        }
        return Some(0);
    }
    if raw.first().is_some_and(|a| a == "analyse") {
        // Reading only: the first process analyses, the others have nothing to do.
        return Some(if root { analyse(&raw[1..]) } else { 0 });
    }
    let args = match parse_args(raw) {
        Ok(a) => a,
        Err(e) => {
            if root {
                eprintln!("error: {e}\n{USAGE}");
            }
            return Some(2);
        }
    };
    let report = |message: String| {
        if root {
            eprintln!("error: {message}");
        }
    };
    if !args.verify.is_empty() {
        // One line per file, from the first process.
        let mut bad = false;
        for file in &args.verify {
            match dropmpi::io::verify::verify_file(std::path::Path::new(file)) {
                Ok(summary) => {
                    if root {
                        say(&format!("{file}: ok: {summary}"));
                    }
                }
                Err(e) => {
                    bad = true;
                    report(e);
                }
            }
        }
        return Some(if bad { 2 } else { 0 });
    }
    if args.check {
        let setup = match scene::load(&args.scene, &args.overrides) {
            Ok(s) => s,
            Err(e) => {
                report(e.to_string());
                return Some(2);
            }
        };
        return Some(match dropmpi::setup::check_and_lay_out(&setup, args.cores) {
            Ok(summary) => {
                if root {
                    say(&format!("{}: ok: {summary}", args.scene));
                }
                0
            }
            Err(e) => {
                report(e.in_file(&args.scene).to_string());
                2
            }
        });
    }
    None
}

/// Whether the command line asks for a run, the one command that starts MPI
/// (a command line that does not parse is reported without it).
fn is_run(raw: &[String]) -> bool {
    let flag = |f: &str| raw.iter().any(|a| a == f);
    if flag("--help") || flag("-h") || flag("--version") || raw.first().is_some_and(|a| a == "analyse") {
        return false;
    }
    parse_args(raw).is_ok_and(|a| !a.check && a.verify.is_empty())
}

/// A run: the scene on every rank of `domain`.
fn run_main(domain: &Domain, raw: &[String]) -> i32 {
    let args = match parse_args(raw) {
        Ok(a) => a,
        Err(e) => {
            if domain.is_root() {
                eprintln!("error: {e}\n{USAGE}");
            }
            return 2;
        }
    };
    let report = |message: String| {
        if domain.is_root() {
            eprintln!("error: {message}");
        }
    };
    let setup = match scene::load(&args.scene, &args.overrides) {
        Ok(s) => s,
        Err(e) => {
            report(e.to_string());
            return 2;
        }
    };
    let output = PathBuf::from(args.output.clone().unwrap_or_else(|| setup.scene.output.dir.clone()));
    let restart = args.restart.as_ref().map(PathBuf::from);
    let outcome = run::run_scene(&setup, domain, &output, restart.as_deref());
    // The outcome also as a file: a job script cannot always trust mpirun's
    // exit code (MPICH's mpirun, itself given SIGTERM, may exit 0 after its
    // ranks exited 4). Written only where the run wrote its output.
    let status = match &outcome {
        Ok(_) => Some("0 finished".to_string()),
        Err(RunError::Unstable(m)) => Some(format!("3 unstable: {m}")),
        Err(RunError::Stopped(m)) => Some(format!("4 {m}")),
        _ => None,
    };
    if let (Some(text), true) = (status, domain.is_root()) {
        let _ = std::fs::write(output.join("run-status"), text + "\n");
    }
    match outcome {
        Ok(_) => 0,
        Err(RunError::Scene(e)) => {
            report(e.in_file(&args.scene).to_string());
            2
        }
        Err(RunError::Unstable(m)) => {
            report(format!("{}: {m}", args.scene));
            3
        }
        Err(RunError::Stopped(m)) => {
            report(m);
            4
        }
        Err(RunError::Io(m)) => {
            // Every rank agreed on this failure (Domain::agree), so all of
            // them return here and MPI finalises normally: no abort, no hang.
            report(m);
            1
        }
    }
}

/// `dropmpi analyse OUT_DIR [--json] [--particles] [--rest-speed V]`.
fn analyse(raw: &[String]) -> i32 {
    use dropmpi::analysis::{analyse_dir, Options};
    let mut options = Options::default();
    let (mut json, mut dir) = (false, None);
    let mut rest = raw.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--json" => json = true,
            "--particles" => options.particles = true,
            "--rest-speed" => {
                let value = rest.next().and_then(|v| v.parse::<f64>().ok());
                match value {
                    Some(v) if v.is_finite() && v >= 0.0 => options.rest_speed = v,
                    _ => {
                        eprintln!("error: --rest-speed needs a speed (a number >= 0, reduced units)");
                        return 2;
                    }
                }
            }
            s if s.starts_with('-') => {
                eprintln!("error: analyse: unknown option '{s}'\n{USAGE}");
                return 2;
            }
            s if dir.is_none() => dir = Some(PathBuf::from(s)),
            _ => {
                eprintln!("error: analyse takes one output directory\n{USAGE}");
                return 2;
            }
        }
    }
    let Some(dir) = dir else {
        eprintln!("error: analyse needs a run's output directory\n{USAGE}");
        return 2;
    };
    match analyse_dir(&dir, &options) {
        Ok(analysis) => {
            let text = if json {
                match serde_json::to_string_pretty(&analysis) {
                    Ok(t) => t + "\n",
                    Err(e) => {
                        eprintln!("error: analyse: cannot write JSON: {e}");
                        return 1;
                    }
                }
            } else {
                analysis.text()
            };
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error of the analysis.
            let _ = out.write_all(text.as_bytes());
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

fn main() {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    if !is_run(&raw) {
        init_logger(launcher_rank());
        let code = command_without_mpi(&raw).unwrap_or(0);
        std::process::exit(code);
    }
    let code = {
        // Funneled: a rank's threads (`--threads`) compute, only the main
        // thread calls MPI (src/threads.rs).
        let Some((universe, level)) = mpi::initialize_with_threading(mpi::Threading::Funneled) else {
            eprintln!("error: MPI could not be initialised");
            std::process::exit(1);
        };
        let domain = Domain::new(universe.world());
        init_logger(domain.rank);
        if level < mpi::Threading::Funneled {
            log::warn!(
                "this MPI library grants {level:?} threading, not Funneled: a run with more than one thread per \
                 rank (--threads) is outside what it supports; use --threads 1 or an MPI built with threads"
            );
        }
        run_main(&domain, &raw)
        // The universe is dropped here: MPI_Finalize before exit.
    };
    std::process::exit(code);
}
