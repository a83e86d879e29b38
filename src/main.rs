//! The `msm` command line: `msm run JOB.json` runs a job in-process and prints the
//! result JSON on standard output, progress on standard error. Exit codes: 0 on
//! success, 2 on an invalid job, 1 when the computation fails.

use std::io::Read;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use clap::{Args, Parser, Subcommand};

use msm::job::{self, Limits};
use msm::{Control, Error, Progress};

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

#[derive(Subcommand)]
enum Command {
    /// Run a job in-process and print its result JSON.
    Run(RunArgs),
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
}

impl LimitArgs {
    fn limits(&self) -> Limits {
        Limits {
            max_nodes: self.max_nodes,
            max_springs: self.max_springs,
            max_memory_bytes: (self.max_memory_gib * (1u64 << 30) as f64) as u64,
        }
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
    #[command(flatten)]
    limits: LimitArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => run(args),
    }
}

fn read_job(path: &str) -> std::io::Result<String> {
    if path == "-" {
        let mut s = String::new();
        std::io::stdin().read_to_string(&mut s)?;
        Ok(s)
    } else {
        std::fs::read_to_string(path)
    }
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
    let text = match read_job(&args.job) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", args.job);
            return ExitCode::from(2);
        }
    };
    let job = match job::parse(&text) {
        Ok(j) => j,
        Err(e) => return fail(&e),
    };
    let quiet = args.quiet;
    let report = move |p: &Progress| {
        if quiet {
            return;
        }
        match (p.iteration, p.residual) {
            (Some(it), Some(r)) => eprintln!(
                "[{}] {:5.1}%  iteration {it}  residual {r:.3e}",
                p.stage,
                100.0 * p.fraction
            ),
            _ => eprintln!("[{}] {:5.1}%", p.stage, 100.0 * p.fraction),
        }
    };
    let cancel = AtomicBool::new(false);
    let ctl = Control::new(&report, &cancel);
    match job::run(&job, &args.limits.limits(), &ctl, &mut |_, _| {}) {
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
