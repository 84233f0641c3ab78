//! The processes of one flight: where the service binaries are, spawning
//! them into the flight's namespace with their logs, noticing an exit the
//! moment it is reaped, and stopping them (SIGTERM, then SIGKILL after a
//! grace period). Dropping a [`Graph`] kills what is left and removes the
//! namespace's shared memory, so an error or a panic leaves nothing behind.

use anyhow::{Context, Result, bail};
use quadmpc_services::cpu;
use quadmpc_services::namespace;
use shared_types::{ControllerKind, ServiceKind};
use std::fs::File;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Environment variable naming the directory of the service binaries.
pub const BIN_DIR_ENV: &str = "QUADMPC_BIN_DIR";

/// The directory holding the five service binaries.
#[derive(Debug, Clone)]
pub struct Binaries {
    dir: PathBuf,
}

impl Binaries {
    /// `$QUADMPC_BIN_DIR`, else the directory of the running executable (or
    /// its parent, for test executables under `target/*/deps`).
    pub fn locate() -> Result<Self> {
        let mut candidates = Vec::new();
        if let Some(dir) = std::env::var_os(BIN_DIR_ENV) {
            candidates.push(PathBuf::from(dir));
        } else if let Ok(exe) = std::env::current_exe()
            && let Some(dir) = exe.parent()
        {
            candidates.push(dir.to_path_buf());
            if let Some(parent) = dir.parent() {
                candidates.push(parent.to_path_buf());
            }
        }
        let mut report = Vec::new();
        for dir in &candidates {
            let missing: Vec<&str> = ServiceKind::ALL
                .iter()
                .map(|k| k.name())
                .filter(|n| !dir.join(n).is_file())
                .collect();
            if missing.is_empty() {
                return Ok(Self { dir: dir.clone() });
            }
            report.push(format!("{} lacks {}", dir.display(), missing.join(", ")));
        }
        bail!(
            "service binaries not found ({}). Build them with `cargo build -p quadmpc-services` \
             (with --release for a release `quadmpc`), or point {BIN_DIR_ENV} at their directory",
            if report.is_empty() {
                "no directory to look in".to_string()
            } else {
                report.join("; ")
            }
        )
    }

    pub fn path(&self, kind: ServiceKind) -> PathBuf {
        self.dir.join(kind.name())
    }
}

/// One service process of the flight.
#[derive(Debug)]
pub struct Process {
    pub kind: ServiceKind,
    /// 1 for the first process of its kind in the flight, 2 for its first
    /// replacement (or the second MPC instance), and so on.
    pub instance: u32,
    /// The controller and instance id, for `attitude-mpc`.
    pub controller: Option<(ControllerKind, u32)>,
    pub pid: u32,
    pub log: PathBuf,
    pub started: Instant,
    pub ready: bool,
    /// When it reported Ready, and the newest tick then.
    pub ready_at: Option<(Instant, u64)>,
    /// Asked to stop by the launcher: its exit is expected.
    pub retiring: bool,
    /// Killed on purpose (a scenario event, or declared dead): the event
    /// record its exit belongs to.
    pub kill_record: Option<usize>,
    pub exit: Option<ExitStatus>,
    child: Child,
}

impl Process {
    pub fn alive(&self) -> bool {
        self.exit.is_none()
    }

    /// Name of the process in `metrics.json` and messages: `estimator`,
    /// `estimator#2` for a replacement, `attitude-mpc:nmpc#2` for a second
    /// MPC instance.
    pub fn label(&self) -> String {
        match (self.controller, self.instance) {
            (_, 1) => self.kind.name().to_string(),
            (Some((kind, id)), _) => format!("{}:{}#{id}", self.kind.name(), kind.name()),
            (None, n) => format!("{}#{n}", self.kind.name()),
        }
    }

    /// Name of the process in event records: `attitude-mpc (nmpc #2)`,
    /// `estimator#2`.
    pub fn describe(&self) -> String {
        match self.controller {
            Some((kind, id)) => format!("{} ({} #{id})", self.kind.name(), kind.name()),
            None => self.label(),
        }
    }

    fn signal(&self, signal: libc::c_int) {
        if self.alive() {
            // SAFETY: kill(2) on our own child's pid; it is not reaped yet, so
            // the pid cannot have been reused.
            unsafe { libc::kill(self.pid as libc::pid_t, signal) };
        }
    }
}

/// Resident memory of a process, from `/proc/<pid>/status`, KiB.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Memory {
    /// Peak resident set (`VmHWM`).
    pub peak_kib: u64,
    /// Resident set now (`VmRSS`).
    pub now_kib: u64,
}

impl Memory {
    /// `None` once the process is gone (or on a system without `/proc`).
    pub fn of(pid: u32) -> Option<Self> {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
        let kib = |key: &str| {
            status
                .lines()
                .find_map(|l| l.strip_prefix(key))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        };
        Some(Self {
            peak_kib: kib("VmHWM:")?,
            now_kib: kib("VmRSS:")?,
        })
    }
}

/// How a process ended, in words.
pub fn describe_exit(status: &ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(0), _) => "exited normally".to_string(),
        (Some(code), _) => format!("exited with status {code}"),
        (None, Some(libc::SIGKILL)) => "was killed (SIGKILL)".to_string(),
        (None, Some(libc::SIGTERM)) => "was terminated (SIGTERM)".to_string(),
        (None, Some(sig)) => format!("was killed by signal {sig}"),
        (None, None) => "ended".to_string(),
    }
}

/// Namespace of flight `flight` of the `run`-th run of this launcher
/// process. The launcher's pid in the name lets a later run recognise what
/// a killed launcher left behind ([`sweep_dead_runs`]).
pub fn flight_namespace(run: u32, flight: usize) -> String {
    format!("q{}r{run}f{flight}", std::process::id())
}

/// Removes the shared memory of flights whose launcher is no longer alive
/// (killed with SIGKILL, so it could not clean up). Returns what was removed.
pub fn sweep_dead_runs() -> Vec<PathBuf> {
    let mut removed = Vec::new();
    for ns in namespace::existing("q") {
        // `q<pid>r<run>f<flight>`
        let pid = ns[1..]
            .split('r')
            .next()
            .and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|pid| !process_alive(pid)) {
            removed.extend(namespace::remove(&ns).unwrap_or_default());
        }
    }
    removed
}

/// A zombie (killed, not yet reaped by its parent) counts as dead.
fn process_alive(pid: u32) -> bool {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // `pid (comm) S ...`: the state follows the last ')'.
    stat.rsplit_once(')')
        .is_some_and(|(_, rest)| !rest.trim_start().starts_with('Z'))
}

/// The processes of one flight in its namespace.
pub struct Graph {
    namespace: String,
    bins: Binaries,
    plan_file: PathBuf,
    log_dir: PathBuf,
    pub procs: Vec<Process>,
    next_mpc_id: u32,
    /// The CPU every service of the flight runs on, if pinned.
    cpu: Option<usize>,
}

impl Graph {
    /// Removes anything an earlier run left under the same namespace.
    pub fn new(
        namespace: &str,
        bins: &Binaries,
        plan_file: &Path,
        log_dir: &Path,
        cpu: Option<usize>,
    ) -> Result<Self> {
        namespace::remove(namespace)?;
        std::fs::create_dir_all(log_dir)
            .with_context(|| format!("cannot create {}", log_dir.display()))?;
        Ok(Self {
            namespace: namespace.to_string(),
            bins: bins.clone(),
            plan_file: plan_file.to_path_buf(),
            log_dir: log_dir.to_path_buf(),
            procs: Vec::new(),
            next_mpc_id: 1,
            cpu,
        })
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The next MPC started gets instance id `id` (a replay of instance
    /// `id` of a recorded flight tags its answers as that one did).
    pub fn number_mpcs_from(&mut self, id: u32) {
        self.next_mpc_id = id;
    }

    /// Starts a service; `controller` is required for `attitude-mpc` and
    /// gets the next instance id. Returns the process's index.
    pub fn spawn(
        &mut self,
        kind: ServiceKind,
        controller: Option<ControllerKind>,
    ) -> Result<usize> {
        let instance = self.procs.iter().filter(|p| p.kind == kind).count() as u32 + 1;
        let log = self.log_dir.join(match instance {
            1 => format!("{}.log", kind.name()),
            n => format!("{}-{n}.log", kind.name()),
        });
        let out = File::create(&log).with_context(|| format!("cannot create {}", log.display()))?;
        let err = out.try_clone()?;
        let mut cmd = Command::new(self.bins.path(kind));
        cmd.arg("--namespace")
            .arg(&self.namespace)
            .arg("--plan")
            .arg(&self.plan_file)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            // Own process group: a Ctrl-C in the terminal reaches only the
            // launcher, which then stops the graph in order.
            .process_group(0);
        let controller = match (kind, controller) {
            (ServiceKind::AttitudeMpc, Some(c)) => {
                let id = self.next_mpc_id;
                self.next_mpc_id += 1;
                cmd.arg("--controller")
                    .arg(c.name())
                    .arg("--id")
                    .arg(id.to_string());
                Some((c, id))
            }
            (ServiceKind::AttitudeMpc, None) => bail!("attitude-mpc needs a controller"),
            _ => None,
        };
        // SAFETY: prctl only, async-signal-safe. If the launcher dies without
        // stopping its children (SIGKILL), they get SIGTERM and exit.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        if let Some(c) = self.cpu {
            cpu::pin(&mut cmd, c);
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start {}", self.bins.path(kind).display()))?;
        self.procs.push(Process {
            kind,
            instance,
            controller,
            pid: child.id(),
            log,
            started: Instant::now(),
            ready: false,
            ready_at: None,
            retiring: false,
            kill_record: None,
            exit: None,
            child,
        });
        Ok(self.procs.len() - 1)
    }

    /// Reaps exited children; returns the indices of those that exited now.
    pub fn reap(&mut self) -> Vec<usize> {
        let mut exited = Vec::new();
        for (i, p) in self.procs.iter_mut().enumerate() {
            if p.exit.is_none()
                && let Ok(Some(status)) = p.child.try_wait()
            {
                p.exit = Some(status);
                exited.push(i);
            }
        }
        exited
    }

    pub fn by_pid(&self, pid: u32) -> Option<usize> {
        self.procs.iter().position(|p| p.pid == pid)
    }

    /// The newest living process of a kind (for `attitude-mpc`: of an instance id).
    pub fn living(&self, kind: ServiceKind, mpc_id: Option<u32>) -> Option<usize> {
        self.procs.iter().rposition(|p| {
            p.kind == kind && p.alive() && (mpc_id.is_none() || p.controller.map(|c| c.1) == mpc_id)
        })
    }

    /// The CPU the flight's services are pinned to, if any.
    pub fn cpu(&self) -> Option<usize> {
        self.cpu
    }

    /// Lets every living process (and those started later) use all allowed
    /// CPUs: a pinned flight that cannot get ahead on its CPU moves off it.
    pub fn unpin(&mut self) -> Result<()> {
        self.cpu = None;
        for p in self.procs.iter().filter(|p| p.alive()) {
            cpu::unpin(p.pid)?;
        }
        Ok(())
    }

    pub fn kill(&mut self, i: usize) {
        self.procs[i].signal(libc::SIGKILL);
    }

    /// SIGSTOP: the process lives on but does nothing (a hung service).
    pub fn freeze(&mut self, i: usize) {
        self.procs[i].signal(libc::SIGSTOP);
    }

    /// Asks a process to stop (SIGTERM); its exit is then expected.
    pub fn retire(&mut self, i: usize) {
        self.procs[i].retiring = true;
        self.procs[i].signal(libc::SIGTERM);
    }

    /// Waits up to `grace` for every process to exit by itself, then sends
    /// SIGTERM and waits `grace` again, then SIGKILL. Returns the labels of
    /// the processes that had to be terminated or killed.
    pub fn shutdown(&mut self, grace: Duration) -> Vec<String> {
        for p in &mut self.procs {
            p.retiring = true;
        }
        let mut forced = Vec::new();
        for signal in [None, Some(libc::SIGTERM), Some(libc::SIGKILL)] {
            if let Some(sig) = signal {
                for p in self.procs.iter().filter(|p| p.alive()) {
                    forced.push(format!(
                        "{} ({})",
                        p.label(),
                        if sig == libc::SIGKILL {
                            "SIGKILL"
                        } else {
                            "SIGTERM"
                        }
                    ));
                    p.signal(sig);
                }
            }
            let until = Instant::now() + grace;
            while self.procs.iter().any(Process::alive) && Instant::now() < until {
                self.reap();
                std::thread::sleep(Duration::from_millis(2));
            }
            if !self.procs.iter().any(Process::alive) {
                break;
            }
        }
        // SIGKILL cannot be refused; reap what it left.
        for p in &mut self.procs {
            if p.exit.is_none() {
                p.exit = p.child.wait().ok();
            }
        }
        forced
    }

    /// The last lines of a process's log, for error messages.
    pub fn log_tail(&self, i: usize, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.procs[i].log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }
}

impl Drop for Graph {
    fn drop(&mut self) {
        for p in &self.procs {
            p.signal(libc::SIGKILL);
        }
        for p in &mut self.procs {
            if p.exit.is_none() {
                p.exit = p.child.wait().ok();
            }
        }
        if let Err(e) = namespace::remove(&self.namespace) {
            eprintln!("warning: {e:#}");
        }
    }
}
