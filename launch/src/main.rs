//! `quadmpc`: fly MPC attitude-control studies through a process graph and report them.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "quadmpc",
    version,
    about = "Model predictive attitude control of a quadcopter, as a process graph"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly a scenario through the process graph and write the run directory
    /// (no file: the embedded thesis experiment matrix).
    Run {
        scenario: Option<PathBuf>,
        #[arg(long)]
        out: Option<PathBuf>,
        /// Do not pin a flight's services to one CPU: the kernel places them.
        #[arg(long)]
        no_pin: bool,
    },
    /// Fly a scenario in one process (same step functions, no IPC): fast checks and sweeps.
    Sim {
        scenario: Option<PathBuf>,
        #[arg(long)]
        out: Option<PathBuf>,
        /// Fly only flights whose name contains this text.
        #[arg(long)]
        only: Option<String>,
        /// Fly every flight with this attitude controller instead of the
        /// scenario's (e.g. `fallback-pd`).
        #[arg(long)]
        attitude: Option<shared_types::ControllerKind>,
    },
    /// Validate a scenario without flying it.
    Check { scenario: PathBuf },
    /// Re-make the dashboard images (DIR/report/*.png, off-screen) and report.md
    /// of a finished run directory.
    Report { dir: PathBuf },
    /// Serve the browser dashboard for the runs under DIR (or one run
    /// directory) and the live run.
    Serve {
        #[arg(default_value = "runs")]
        dir: PathBuf,
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Address to listen on. Beyond loopback, POST /api/swap needs a
        /// token: from --token-file, else `QUADMPC_SERVE_TOKEN`, else a fresh
        /// one printed at start.
        #[arg(long, default_value = "127.0.0.1")]
        bind: std::net::IpAddr,
        /// The built page (default: `QUADMPC_WEB_DIR`, else dashboard/web/dist of this source tree).
        #[arg(long)]
        web: Option<PathBuf>,
        /// File holding the token that POST requests must carry (on any bind).
        #[arg(long)]
        token_file: Option<PathBuf>,
    },
    /// Time each controller, the plant step, the IPC hop and a lock-step
    /// flight through the five processes; print a table beside the targets
    /// (`--json`: one `quadmpc.bench/1` object).
    Bench {
        /// Scenario whose vehicle and controller settings to time (default: the thesis's).
        scenario: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Fewer samples: a quick look, not a measurement to quote.
        #[arg(long)]
        quick: bool,
    },
    /// The echo side of `quadmpc bench`'s IPC hop (started by the bench).
    #[command(name = "ipc-echo", hide = true)]
    IpcEcho {
        #[arg(long)]
        namespace: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            no_pin,
        } => quadmpc::run::main(scenario.as_deref(), out.as_deref(), no_pin),
        Command::Sim {
            scenario,
            out,
            only,
            attitude,
        } => quadmpc::sim::main_with(
            scenario.as_deref(),
            out.as_deref(),
            only.as_deref(),
            attitude,
        ),
        Command::Check { scenario } => quadmpc::scenario_file::check(&scenario),
        Command::Report { dir } => quadmpc::report::main(&dir),
        Command::Serve {
            dir,
            port,
            bind,
            web,
            token_file,
        } => quadmpc::serve::main(&dir, bind, port, web.as_deref(), token_file.as_deref()),
        Command::Bench {
            scenario,
            json,
            quick,
        } => quadmpc::bench::main(scenario.as_deref(), json, quick),
        Command::IpcEcho { namespace } => quadmpc_services::hop::echo(&namespace),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
