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
        /// The scenario file (default: the embedded thesis.toml and, without
        /// --only, its two robustness sweeps).
        scenario: Option<PathBuf>,
        #[command(flatten)]
        set: Set,
        /// The run directory (must be empty or new; default: runs/<UTC time>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Fly only flights whose name contains this text.
        #[arg(long, value_name = "TEXT")]
        only: Option<String>,
        /// Do not pin a flight's services to one CPU: the kernel places them.
        #[arg(long)]
        no_pin: bool,
        /// Record every message of each flight (`mcap`: recordings/<flight>.mcap)
        /// or not (`none`); the same as `--set graph.record=...`
        /// (default: the scenario's, else mcap).
        #[arg(long, value_name = "mcap|none", value_parser = ["mcap", "none"])]
        record: Option<String>,
    },
    /// Fly a scenario in one process (same step functions, no IPC): fast checks and sweeps.
    Sim {
        /// The scenario file (default: the embedded thesis.toml).
        scenario: Option<PathBuf>,
        #[command(flatten)]
        set: Set,
        /// Also write a run directory here (must be empty or new).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Fly only flights whose name contains this text.
        #[arg(long, value_name = "TEXT")]
        only: Option<String>,
        /// Fly every flight with this attitude controller instead of the
        /// scenario's (e.g. `fallback-pd`).
        #[arg(long)]
        attitude: Option<shared_types::ControllerKind>,
    },
    /// Monte-Carlo sweep of the scenario's [sweep] draws: every controller
    /// on the same draws, in this process on all cores (or through the
    /// process graph); rows.csv, summary.json, report.md. `sweep merge`
    /// joins shards.
    Sweep(SweepCommand),
    /// Validate a scenario without flying it.
    Check {
        /// The scenario file.
        scenario: PathBuf,
        #[command(flatten)]
        set: Set,
    },
    /// Play a recorded flight back: one service fed its recorded inputs
    /// (open loop, --service), or the whole flight flown again and every
    /// message compared (closed loop, --verify).
    Replay {
        /// The run directory that holds the recording.
        run: PathBuf,
        /// The flight: its name (`thesis/circle/lmpc`) or its files' stem.
        flight: String,
        /// Open loop: the service to feed the recorded inputs (its answers
        /// are compared with the recorded ones).
        #[arg(long, value_parser = replayable)]
        service: Option<shared_types::ServiceKind>,
        /// Open loop, attitude-mpc: run this MPC instead of the one that
        /// flew, and print how its answers differ.
        #[arg(long)]
        controller: Option<shared_types::ControllerKind>,
        /// Open loop, attitude-mpc: the MPC instance of the flight to
        /// replay, as its event records number them (default: 1, the first).
        #[arg(long)]
        id: Option<u32>,
        /// Closed loop: fly the flight again from RUN/scenario.toml and
        /// check every message is identical to the recording.
        #[arg(long)]
        verify: bool,
        /// With --verify: the new run directory (default: RUN/replays/<flight>).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Re-make the dashboard images (DIR/report/*.png, off-screen) and report.md
    /// of a finished run directory.
    Report {
        /// A run directory (or a sweep directory).
        dir: PathBuf,
    },
    /// Serve the browser dashboard for the runs under DIR (or one run
    /// directory) and the live run.
    Serve {
        /// The runs to serve: a tree of run and sweep directories, or one run directory.
        #[arg(default_value = "runs")]
        dir: PathBuf,
        /// TCP port to listen on.
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// Address to listen on. Beyond loopback, POST /api/swap needs a
        /// token: from --token-file, else `QUADMPC_SERVE_TOKEN`, else a fresh
        /// one printed at start.
        #[arg(long, default_value = "127.0.0.1")]
        bind: std::net::IpAddr,
        /// The built page (default: `QUADMPC_WEB_DIR`, else dashboard/web/dist of this source tree).
        #[arg(long, value_name = "DIR")]
        web: Option<PathBuf>,
        /// File holding the token that POST requests must carry (on any bind).
        #[arg(long, value_name = "FILE")]
        token_file: Option<PathBuf>,
        /// Also serve the live run to Foxglove ("Open connection → Foxglove
        /// WebSocket") on this port of 127.0.0.1 (0: any free port); only
        /// with a loopback --bind, as that protocol has no authentication.
        #[arg(long, value_name = "PORT")]
        foxglove_port: Option<u16>,
    },
    /// Time each controller, the plant step, the IPC hop and a lock-step
    /// flight through the five processes; print a table beside the targets
    /// (`--json`: one `quadmpc.bench/1` object).
    Bench {
        /// Scenario whose vehicle and controller settings to time (default: the thesis's).
        scenario: Option<PathBuf>,
        /// Print one `quadmpc.bench/1` JSON object instead of the table.
        #[arg(long)]
        json: bool,
        /// Fewer samples: a quick look, not a measurement to quote.
        #[arg(long)]
        quick: bool,
    },
    /// The echo side of `quadmpc bench`'s IPC hop (started by the bench).
    #[command(name = "ipc-echo", hide = true)]
    IpcEcho {
        /// The iceoryx2 namespace of the hop.
        #[arg(long)]
        namespace: String,
    },
}

/// `--set key=value`, repeatable: one scenario setting overridden by its
/// dotted TOML path before validation.
#[derive(clap::Args)]
struct Set {
    /// Override a scenario setting by its dotted TOML path, before validation
    /// (repeatable): `reference.duration_s=10`, `experiments[0].controllers=["lmpc"]`,
    /// `plant.model=full` (a bare word is a string).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepCommand {
    #[command(subcommand)]
    merge: Option<SweepMerge>,
    #[command(flatten)]
    fly: SweepFly,
}

#[derive(Subcommand)]
enum SweepMerge {
    /// Join the shards of one sweep and recompute its statistics from the
    /// merged rows; refuses missing or duplicate samples.
    Merge {
        /// The shards' sweep directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged sweep directory (must be empty or new).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

#[derive(clap::Args)]
struct SweepFly {
    /// The scenario; its [sweep] table says what to draw.
    #[arg(required = true)]
    scenario: Option<PathBuf>,
    #[command(flatten)]
    set: Set,
    /// Samples (default: [sweep] samples, else 100).
    #[arg(long)]
    samples: Option<u32>,
    /// Seed of the draws (default: [sweep] seed, else 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Samples flown at once (default: one per CPU).
    #[arg(long)]
    jobs: Option<usize>,
    /// Fly the samples with i mod N = I (default: from SLURM_ARRAY_* or
    /// JOB_COMPLETION_INDEX, else all).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// N for a Kubernetes Indexed Job (else QUADMPC_SHARDS).
    #[arg(long)]
    shards: Option<u32>,
    /// Fly through the process graph (five processes per flight) instead of in this process.
    #[arg(long)]
    graph: bool,
    /// Which samples keep their telemetry as run directories.
    #[arg(long, value_enum, default_value = "extremes")]
    telemetry: quadmpc::sweep::Telemetry,
    /// The sweep directory (must be empty or new).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

fn sweep(cmd: SweepCommand) -> anyhow::Result<()> {
    if let Some(SweepMerge::Merge { dirs, out }) = cmd.merge {
        return quadmpc::sweep::merge::main(&dirs, &out);
    }
    let f = cmd.fly;
    let out = f
        .out
        .ok_or_else(|| anyhow::anyhow!("sweep: --out DIR is required"))?;
    quadmpc::sweep::main(&quadmpc::sweep::SweepArgs {
        scenario: f.scenario.expect("required by clap"),
        set: f.set.set,
        samples: f.samples,
        seed: f.seed,
        jobs: f.jobs,
        shard: f.shard,
        shards: f.shards,
        graph: f.graph,
        out,
        telemetry: f.telemetry,
    })
}

/// A service name, for `replay --service`.
fn replayable(name: &str) -> Result<shared_types::ServiceKind, String> {
    shared_types::ServiceKind::ALL
        .into_iter()
        .find(|k| k.name() == name)
        .ok_or_else(|| format!("'{name}': one of attitude-mpc, position-pid, estimator"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            mut set,
            out,
            only,
            no_pin,
            record,
        } => quadmpc::run::main(&quadmpc::run::RunArgs {
            scenario: scenario.as_deref(),
            set: {
                set.set
                    .extend(record.map(|r| format!("graph.record=\"{r}\"")));
                &set.set
            },
            out: out.as_deref(),
            only: only.as_deref(),
            no_pin,
        }),
        Command::Sim {
            scenario,
            set,
            out,
            only,
            attitude,
        } => quadmpc::sim::main(&quadmpc::sim::SimArgs {
            scenario: scenario.as_deref(),
            set: &set.set,
            out: out.as_deref(),
            only: only.as_deref(),
            attitude,
        }),
        Command::Sweep(cmd) => sweep(cmd),
        Command::Check { scenario, set } => quadmpc::scenario_file::check(&scenario, &set.set),
        Command::Report { dir } => quadmpc::report::main(&dir),
        Command::Replay {
            run,
            flight,
            service,
            controller,
            id,
            verify,
            out,
        } => quadmpc::replay::main(&quadmpc::replay::ReplayArgs {
            run: &run,
            flight: &flight,
            service,
            controller,
            id,
            verify,
            out: out.as_deref(),
        }),
        Command::Serve {
            dir,
            port,
            bind,
            web,
            token_file,
            foxglove_port,
        } => quadmpc::serve::main(
            &dir,
            bind,
            port,
            web.as_deref(),
            token_file.as_deref(),
            foxglove_port,
        ),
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
