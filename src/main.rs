//! The `msm` command line: `msm run JOB.json` runs a job in-process and prints the
//! result JSON on standard output, progress on standard error. Exit codes: 0 on
//! success, 2 on an invalid job, 1 when the computation fails. `msm submit`
//! sends a job to a running service (`src/cli/submit.rs`).

mod cli;

use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::{Args, Parser, Subcommand};

use msm::job::{self, Limits};
use msm::{Control, Error, Progress};

use cli::progress::{Bars, Report};

#[derive(Parser)]
#[command(
    name = "msm",
    version,
    about = "Physically calibrated mass-spring models"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// parsed once per process: the serve flags' size is no reason for a box
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Run a job in-process and print its result JSON.
    Run(RunArgs),
    /// Serve the HTTP job API on an embedded store.
    #[cfg(feature = "service")]
    Serve(ServeArgs),
    /// Submit a job to a running service and print its id; with --follow,
    /// show its progress and print its result JSON.
    #[cfg(feature = "client")]
    Submit(cli::submit::SubmitArgs),
    /// Print the service's OpenAPI 3.1 document (`api/openapi.json` is its
    /// output with the default limits).
    #[cfg(feature = "service")]
    Openapi {
        /// `json` or `yaml`.
        #[arg(long, default_value = "json", value_parser = ["json", "yaml"])]
        format: String,
        /// The document of a server started with a token (`--token` or
        /// `MSM_TOKEN`): every operation but /health, /metrics and the
        /// document states the bearer requirement.
        #[arg(long)]
        with_token: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Print the JSON Schema of a job (`api/job.schema.json` is its output with
    /// the default limits).
    Schema {
        /// Print the field reference of api/job-format.md (Markdown tables)
        /// instead.
        #[arg(long)]
        markdown: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Run the paper's experiments and write validation.md and its plots
    /// (the report writer: feature `report`, on by default).
    Validate {
        /// Output directory.
        #[arg(long, default_value = "docs")]
        out: std::path::PathBuf,
        /// Only redraw the figures: E against S from OUT/validation.md's
        /// table, the cantilever profiles from their small-load jobs (seconds);
        /// validation.md stays as it is.
        #[arg(long)]
        figures: bool,
    },
}

#[cfg(feature = "service")]
#[derive(Args)]
struct ServeArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    /// Port to listen on (0: any free port; the chosen one is printed).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Data directory: the SQLite store `msm.db` and the job artifacts.
    #[arg(long, default_value = "./msm-data")]
    data: std::path::PathBuf,
    /// The job store: `sqlite` (the default: `msm.db` in the data directory,
    /// one instance), or `postgres://USER[:PASSWORD]@HOST[:PORT]/DB`, a queue
    /// several instances share (give them one `--artifacts-dir`).
    #[arg(
        long,
        env = "MSM_STORE",
        default_value = "sqlite",
        hide_env_values = true
    )]
    store: String,
    /// Where job artifacts are written and served from (default: `artifacts`
    /// in the data directory). Instances sharing a store share this directory.
    #[arg(long)]
    artifacts_dir: Option<std::path::PathBuf>,
    /// MiB kept free on the disk of the artifacts directory: a job whose
    /// artifact estimate does not fit in the free space minus this is refused
    /// (507 `storage_full`), and below it /health says `degraded`.
    #[arg(long, default_value_t = msm::service::disk::DEFAULT_RESERVE_MIB)]
    min_free_mib: u64,
    /// On a shared store: seconds a claimed job stays this instance's without
    /// a heartbeat (heartbeats come every third of it, at least once a
    /// second). An instance that stops has its running jobs queued again
    /// once their lease runs out, the attempt counted as for a crash.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..=3600))]
    lease_seconds: u64,
    /// Jobs run at once (default: number of cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Jobs that may wait in the queue; more are refused with 503.
    #[arg(long, default_value_t = 64)]
    queue: usize,
    /// Largest request body, in KiB.
    #[arg(long, default_value_t = 256)]
    max_body_kib: usize,
    /// Most `frame` events a second a running `dynamic` scene sends each
    /// event stream (its `frame_every` frames past this are skipped, and
    /// counted in the next one's `skipped`).
    #[arg(long, default_value_t = 10.0, value_parser = frame_rate)]
    max_frame_rate: f64,
    /// Largest input upload (`POST /inputs`), in MiB.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u64).range(1..=1 << 20))]
    max_input_mib: u64,
    /// Seconds running jobs get to finish on SIGTERM before they are requeued.
    #[arg(long, default_value_t = 30)]
    grace_seconds: u64,
    /// Starts charged to a job before it is given up: a job during which the
    /// server died this many times ends `failed` (`attempts_exhausted`).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    max_attempts: u32,
    /// Wall-clock limit of one job run, in seconds; past it the job is stopped
    /// and ends `failed` with code `timeout`.
    #[arg(long, default_value_t = 3600, value_parser = clap::value_parser!(u64).range(1..))]
    max_job_seconds: u64,
    /// Prune finished jobs (with their events and artifacts) older than this
    /// age, e.g. `7d`, `12h` (default: keep).
    #[arg(long, value_parser = humantime::parse_duration)]
    keep_finished: Option<std::time::Duration>,
    /// Keep at most this many finished jobs; the oldest are pruned (default: all).
    #[arg(long)]
    keep_max: Option<usize>,
    /// Bearer token every endpoint but /health, /metrics and the OpenAPI document requires (at least 16
    /// characters). Prefer the environment variable: a command line is visible
    /// to every user of the machine.
    /// (Checked in `serve`, not by clap, whose message would repeat the value.)
    #[arg(long, env = "MSM_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// Web origin (scheme://host[:port]) whose pages may call the API (CORS);
    /// repeat for several. None by default.
    #[arg(long = "cors-origin", value_name = "ORIGIN", value_parser = msm::http::parse_origin)]
    cors_origins: Vec<axum::http::HeaderValue>,
    /// Seconds a client has to send a request's headers (also how long an idle
    /// keep-alive connection stays open).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    header_timeout_seconds: u64,
    /// Seconds a request may take: the whole of a quick one, the body of
    /// POST /jobs (its admission and commit always run to their answer). Event
    /// streams are not bounded.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    request_timeout_seconds: u64,
    /// Connections served at once; more wait until one closes.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u64).range(1..))]
    max_connections: u64,
    #[command(flatten)]
    limits: LimitArgs,
}

#[derive(Args, Clone, Copy)]
struct LimitArgs {
    /// Most nodes a job may build.
    #[arg(long, default_value_t = Limits::default().max_nodes)]
    max_nodes: u64,
    /// Most springs a job may build.
    #[arg(long, default_value_t = Limits::default().max_springs)]
    max_springs: u64,
    /// Most memory a job's estimate may reach, in GiB.
    #[arg(long, default_value_t = (Limits::default().max_memory_bytes >> 30) as f64)]
    max_memory_gib: f64,
    /// Most bytes of artifact files a job may write, in GiB.
    #[arg(long, default_value_t = (Limits::default().max_artifact_bytes >> 30) as f64)]
    max_artifact_gib: f64,
    /// Most scenes in one job.
    #[arg(long, default_value_t = Limits::default().max_scenes)]
    max_scenes: u64,
    /// Most drying steps of a scene.
    #[arg(long, default_value_t = Limits::default().max_steps)]
    max_steps: u64,
    /// Highest `max_breaks` of a drying scene.
    #[arg(long, default_value_t = Limits::default().max_breaks)]
    max_breaks: u64,
    /// Most sample points of a scene (cantilever, point_force `samples`).
    #[arg(long, default_value_t = Limits::default().max_samples)]
    max_samples: u64,
    /// Most cells per side of a homogenize lattice cell.
    #[arg(long, default_value_t = Limits::default().max_cells)]
    max_cells: u64,
    /// Highest `solver.max_iterations`.
    #[arg(long, default_value_t = Limits::default().max_iterations)]
    max_iterations: u64,
    /// Most seeds of an ensemble (`network.seeds`).
    #[arg(long, default_value_t = Limits::default().max_seeds)]
    max_seeds: u64,
    /// Most triangles of a mesh shape.
    #[arg(long, default_value_t = Limits::default().max_triangles)]
    max_triangles: u64,
    /// Most bytes of `frame` events one event stream of a `dynamic` scene
    /// may carry, in MiB: a job whose frames would take more is refused.
    #[arg(long, default_value_t = (Limits::default().max_frame_bytes >> 20) as f64)]
    max_frame_mib: f64,
}

impl LimitArgs {
    fn limits(&self) -> Limits {
        let gib = |v: f64| (v * (1u64 << 30) as f64) as u64;
        Limits {
            max_nodes: self.max_nodes,
            max_springs: self.max_springs,
            max_memory_bytes: gib(self.max_memory_gib),
            max_artifact_bytes: gib(self.max_artifact_gib),
            max_scenes: self.max_scenes,
            max_steps: self.max_steps,
            max_breaks: self.max_breaks,
            max_samples: self.max_samples,
            max_cells: self.max_cells,
            max_iterations: self.max_iterations,
            max_seeds: self.max_seeds,
            max_triangles: self.max_triangles,
            max_frame_bytes: (self.max_frame_mib * (1u64 << 20) as f64) as u64,
        }
    }
}

#[cfg(feature = "service")]
fn frame_rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(r) if r > 0.0 && r <= 1000.0 => Ok(r),
        _ => Err(format!(
            "must be a rate in (0, 1000] frames a second, got {s:?}"
        )),
    }
}

#[derive(Args)]
struct RunArgs {
    /// Job file, or `-` for standard input.
    job: String,
    /// Print compact JSON instead of pretty-printed.
    #[arg(long)]
    compact: bool,
    /// Print no progress on standard error.
    #[arg(long, short)]
    quiet: bool,
    /// Write the solved scenes' artifact files into this directory: the
    /// formats the job asks for (`artifacts`; by default the small summaries).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Artifact formats for every scene, replacing the job's: `all`, `none`,
    /// or a comma-separated list (summary, vtu, vtp, vtk, npz, json, lammps,
    /// lammps.gz).
    #[arg(long, value_parser = msm::job::spec::Artifacts::from_arg)]
    artifacts: Option<msm::job::spec::Artifacts>,
    #[command(flatten)]
    limits: LimitArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => run(args),
        #[cfg(feature = "service")]
        Command::Serve(args) => serve(args),
        #[cfg(feature = "client")]
        Command::Submit(args) => cli::submit::submit(args),
        #[cfg(feature = "service")]
        Command::Openapi {
            format,
            with_token,
            limits,
        } => {
            let doc = msm::http::openapi::document(&limits.limits(), with_token);
            print!(
                "{}",
                match format.as_str() {
                    "yaml" => msm::http::openapi::to_yaml(&doc),
                    _ => msm::http::openapi::to_json(&doc),
                }
            );
            ExitCode::SUCCESS
        }
        Command::Schema { markdown, limits } => {
            let limits = limits.limits();
            if markdown {
                print!("{}", job::schema::markdown(&limits));
            } else {
                print!("{}", job::schema::to_text(&job::schema::document(&limits)));
            }
            ExitCode::SUCCESS
        }
        #[cfg(feature = "report")]
        Command::Validate { out, figures } => {
            let log = |name: &str| eprintln!("[validate] {name}");
            let done = if figures {
                cli::validate::figures(&out, &log)
            } else {
                cli::validate::write(&out, &log)
            };
            match done {
                Ok(()) => {
                    eprintln!(
                        "wrote {}",
                        out.join(if figures { "" } else { "validation.md" })
                            .display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e),
            }
        }
        #[cfg(not(feature = "report"))]
        Command::Validate { .. } => {
            eprintln!("{NO_REPORT}");
            ExitCode::from(2)
        }
    }
}

/// What `msm validate` says in a build without the report writer.
#[cfg(not(feature = "report"))]
const NO_REPORT: &str = "msm validate: this msm was built without the report writer (feature `report`, on by default); build it with `cargo build --release --features report`, or run `cargo run --release --features report -- validate --out docs`";

/// Lock `<data>/msm.lock` (advisory, exclusive, released when the process
/// ends, also on kill -9), or say which lock is taken.
#[cfg(feature = "service")]
fn lock_data_dir(data: &std::path::Path) -> Result<std::fs::File, String> {
    std::fs::create_dir_all(data)
        .map_err(|e| format!("cannot create the data directory {}: {e}", data.display()))?;
    let path = data.join("msm.lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| format!("cannot open the lock file {}: {e}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(format!(
            "another msm serve is using the data directory {}: its lock file {} is held",
            data.display(),
            path.display()
        )),
        Err(std::fs::TryLockError::Error(e)) => Err(format!("cannot lock {}: {e}", path.display())),
    }
}

#[cfg(feature = "service")]
fn serve(args: ServeArgs) -> ExitCode {
    use std::io::Write;
    use std::sync::Arc;
    use std::time::Duration;

    use msm::http::{self, AppState};
    use msm::service::scheduler::{Config, Scheduler};
    use msm::service::store::{JobStore, PgStore, SqliteStore};

    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    // one server per data directory: an advisory lock held for the process's
    // life, taken before the store is touched
    let _lock = match lock_data_dir(&args.data) {
        Ok(f) => f,
        Err(m) => {
            eprintln!("error: {m}");
            return ExitCode::from(1);
        }
    };
    // an empty MSM_TOKEN (e.g. compose's `${MSM_TOKEN:-}`) means no token
    let token = args.token.as_deref().filter(|t| !t.is_empty());
    let token = match token.map(http::auth::Token::new).transpose() {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: invalid --token (or MSM_TOKEN): {e}");
            return ExitCode::from(2);
        }
    };
    let lease = Duration::from_secs(args.lease_seconds);
    let opened: msm::Result<Arc<dyn JobStore>> = match args.store.as_str() {
        "sqlite" => SqliteStore::open(&args.data.join("msm.db")).map(|s| Arc::new(s) as _),
        url if url.starts_with("postgres://") || url.starts_with("postgresql://") => {
            PgStore::open(url, lease).map(|s| Arc::new(s) as _)
        }
        _ => {
            eprintln!("error: --store (or MSM_STORE) must be `sqlite` or a postgres:// address");
            return ExitCode::from(2);
        }
    };
    let store = match opened {
        Ok(s) => s,
        // an unreachable database at start: exit non-zero without serving
        // (an orchestrator's restart policy, or the operator, starts it again)
        Err(e) if msm::service::store::is_unavailable(&e) => {
            eprintln!(
                "error: cannot reach the job store at start ({}); msm serve exits without serving: start it again once the database answers",
                e.message()
            );
            return ExitCode::from(1);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let artifacts = args
        .artifacts_dir
        .clone()
        .unwrap_or_else(|| args.data.join("artifacts"));
    let workers = args.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2)
    });
    let mut disk = msm::service::disk::Disk::new(artifacts.clone())
        .with_reserve(args.min_free_mib.saturating_mul(1 << 20));
    if args.store == "sqlite" {
        disk = disk.with_data(args.data.clone());
    }
    let config = Config {
        disk,
        max_attempts: args.max_attempts,
        max_job: std::time::Duration::from_secs(args.max_job_seconds),
        keep_finished: args.keep_finished,
        keep_max: args.keep_max,
        lease,
        max_frame_rate: args.max_frame_rate,
        ..Config::new(artifacts.clone(), workers, args.queue, args.limits.limits())
    };
    let runtime = tokio::runtime::Runtime::new().expect("tokio runtime");
    runtime.block_on(async move {
        let scheduler = match Scheduler::new(store, config) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        };
        let listener = match tokio::net::TcpListener::bind((args.host.as_str(), args.port)).await {
            Ok(l) => l,
            Err(e) => {
                eprintln!("error: cannot listen on {}:{}: {e}", args.host, args.port);
                return ExitCode::from(1);
            }
        };
        let addr = listener.local_addr().expect("bound address");
        let stop = match http::stop_signals() {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: cannot install the signal handlers: {e}");
                return ExitCode::from(1);
            }
        };
        println!("msm listening on http://{addr}");
        let _ = std::io::stdout().flush();
        let state = AppState {
            scheduler,
            artifacts,
            max_body: args.max_body_kib * 1024,
            max_input: args.max_input_mib << 20,
            request_timeout: Duration::from_secs(args.request_timeout_seconds),
        };
        let access = http::Access {
            token,
            cors_origins: args.cors_origins.clone(),
        };
        let conns = http::server::Connections {
            header_timeout: Duration::from_secs(args.header_timeout_seconds),
            max: args.max_connections as usize,
            drain: Duration::from_secs(5),
        };
        let grace = Duration::from_secs(args.grace_seconds);
        match http::serve(listener, state, &access, conns, grace, stop).await {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(1)
            }
        }
    })
}

fn fail(e: &Error) -> ExitCode {
    eprintln!("error: {e}");
    println!("{}", serde_json::to_string_pretty(&e.to_json()).unwrap());
    if e.is_input_error() {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

fn run(args: RunArgs) -> ExitCode {
    let text = match cli::read_job(&args.job) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", args.job);
            return ExitCode::from(2);
        }
    };
    // without --out nothing is written, and nothing is budgeted
    let none = msm::job::spec::Artifacts::List(Vec::new());
    let artifacts = match (&args.out, &args.artifacts) {
        (Some(_), a) => a.as_ref(),
        (None, None) => Some(&none),
        (None, Some(_)) => {
            eprintln!("error: --artifacts needs --out DIR, where the files go");
            return ExitCode::from(2);
        }
    };
    // a mesh `file` is relative to the job file (to the working directory
    // for a job on standard input)
    let dir = match args.job.as_str() {
        "-" => std::path::PathBuf::from("."),
        path => std::path::Path::new(path)
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    std::path::Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(std::path::Path::new("."))
            .to_path_buf(),
    };
    let sources = job::sources::Sources::local(&dir);
    let plan = match job::admit_in(&text, &args.limits.limits(), artifacts, &sources) {
        Ok(p) => p,
        Err(e) => return fail(&e),
    };
    let bars = Bars::new(args.quiet);
    let report = |p: &Progress| {
        bars.report(&Report {
            stage: p.stage,
            fraction: p.fraction,
            iteration: p.iteration.map(|i| i as u64),
            residual: p.residual,
            figures: p.detail,
            overall: None,
            eta_seconds: None,
        })
    };
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&report, &cancel);
    let ran = msm::pipeline::run(&plan, &ctl, &mut |_, _| {}, args.out.as_deref());
    bars.finish();
    match ran {
        Ok(result) => {
            let out = if args.compact {
                serde_json::to_string(&result)
            } else {
                serde_json::to_string_pretty(&result)
            };
            println!("{}", out.expect("results serialise"));
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}
