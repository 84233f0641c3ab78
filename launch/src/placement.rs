//! Where a flight's services run.
//!
//! A lock-step tick is a chain of wake-ups, so the loop gains nothing from a
//! second CPU; what a hop costs depends on the host: on one VM of the CI's
//! kind a hop to the other CPU (waking an idle virtual CPU) cost many times a
//! hop on the same one, on another about the same (docs/reliability.md,
//! 'Where the services run'). So the policy is measured, not assumed: a
//! short probe times both placements once per boot of the machine and is
//! cached in the user's cache directory. The CPU itself follows the load at
//! each flight's start: the least busy allowed CPU that no other flight of
//! this run holds, and no pinning at all when even that one is busy with
//! other work — a flight pinned to a saturated CPU crawls, one the kernel
//! may move does not. A flight that is slow to start or stalls while pinned
//! is let go ([`crate::graph::Graph::unpin`]).

use crate::bench;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use shared_types::outputs::rfc3339_utc;
use shared_types::scenario::GraphSettings;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, SystemTime};

/// Environment variable naming the cache directory (tests set their own).
pub const CACHE_DIR_ENV: &str = "QUADMPC_CACHE_DIR";
const CACHE_FILE: &str = "placement.json";
const CACHE_SCHEMA: &str = "quadmpc.placement/1";
/// Round trips per placement in the probe: enough for a stable median.
const PROBE_TRIPS: usize = 300;
/// One CPU is chosen when its hop is at most this share of the hop across.
const ONE_CPU_GAIN: f64 = 0.8;
/// A CPU busier than this (with others' work) is not pinned to.
pub const SATURATED: f64 = 0.5;
/// How long the load is sampled before a flight is placed.
const LOAD_WINDOW: Duration = Duration::from_millis(30);

/// How a flight's services are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    /// All of a flight's services on one CPU, chosen by load.
    OneCpu,
    /// Wherever the kernel puts them.
    Free,
}

/// The probe's result, as cached.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    pub schema: String,
    /// `/proc/sys/kernel/random/boot_id`: a new boot or a new VM probes again.
    pub boot_id: String,
    pub measured: String,
    /// Median one-way hop, µs.
    pub one_cpu_us: f64,
    pub two_cpus_us: f64,
    pub policy: Policy,
}

/// The policy of a run and, in words, why.
#[derive(Debug, Clone)]
pub struct Decision {
    pub policy: Policy,
    pub why: String,
}

/// The run's placement policy: `--no-pin` or `graph.one_cpu_per_flight =
/// false` mean free; otherwise the cached probe, or a new one.
pub fn decide(settings: &GraphSettings, no_pin: bool) -> Decision {
    let free = |why: String| Decision {
        policy: Policy::Free,
        why,
    };
    if no_pin {
        return free("not pinned (--no-pin)".into());
    }
    if !settings.one_cpu_per_flight {
        return free("not pinned (graph.one_cpu_per_flight = false)".into());
    }
    let cpus = match quadmpc_services::cpu::allowed() {
        Ok(c) if c.len() > 1 => c,
        Ok(_) => return free("not pinned: one CPU allowed".into()),
        Err(e) => return free(format!("not pinned: {e:#}")),
    };
    let described = |p: &Probe, source: &str| Decision {
        policy: p.policy,
        why: format!(
            "{} (IPC hop {:.1} µs on one CPU, {:.1} µs across two; {source})",
            match p.policy {
                Policy::OneCpu => "a flight's services share the least busy CPU",
                Policy::Free => "not pinned",
            },
            p.one_cpu_us,
            p.two_cpus_us
        ),
    };
    let boot_id = boot_id();
    if let Some(p) = read_cache().filter(|p| p.boot_id == boot_id) {
        return described(&p, &format!("probed {}", p.measured));
    }
    // Both placements must be measured on quiet CPUs, or the probe times the
    // other work; a busy machine is not pinned this run and probes the next.
    let load = quadmpc_services::cpu::busy(&cpus[..2], LOAD_WINDOW * 3).unwrap_or_default();
    if load.iter().any(|&b| b > SATURATED) {
        return free(format!(
            "not pinned: the machine is busy (CPUs {:.0} % / {:.0} %), so the placements were not probed",
            100.0 * load.first().copied().unwrap_or(0.0),
            100.0 * load.get(1).copied().unwrap_or(0.0)
        ));
    }
    match probe(boot_id) {
        Ok(p) => {
            if let Err(e) = write_cache(&p) {
                eprintln!("warning: placement probe not cached: {e:#}");
            }
            described(&p, "probed now")
        }
        Err(e) => free(format!("not pinned: the placement probe failed: {e:#}")),
    }
}

fn probe(boot_id: String) -> Result<Probe> {
    let median = |across| -> Result<f64> {
        let hops = bench::ipc_hop(PROBE_TRIPS, across)?.context("no second CPU")?;
        Ok(quadmpc_metrics::percentiles(&hops).median)
    };
    let (one_cpu_us, two_cpus_us) = (median(false)?, median(true)?);
    Ok(Probe {
        schema: CACHE_SCHEMA.into(),
        boot_id,
        measured: rfc3339_utc(SystemTime::now()),
        one_cpu_us,
        two_cpus_us,
        policy: if one_cpu_us <= ONE_CPU_GAIN * two_cpus_us {
            Policy::OneCpu
        } else {
            Policy::Free
        },
    })
}

fn boot_id() -> String {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// `$QUADMPC_CACHE_DIR`, else `$XDG_CACHE_HOME/quadmpc`, else `~/.cache/quadmpc`.
pub fn cache_dir() -> Option<PathBuf> {
    let env = |k| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    env(CACHE_DIR_ENV)
        .or_else(|| env("XDG_CACHE_HOME").map(|d| d.join("quadmpc")))
        .or_else(|| env("HOME").map(|d| d.join(".cache").join("quadmpc")))
}

fn read_cache() -> Option<Probe> {
    let text = std::fs::read_to_string(cache_dir()?.join(CACHE_FILE)).ok()?;
    serde_json::from_str::<Probe>(&text)
        .ok()
        .filter(|p| p.schema == CACHE_SCHEMA)
}

fn write_cache(p: &Probe) -> Result<()> {
    let dir = cache_dir().context("no cache directory (HOME is not set)")?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (tmp, path) = (dir.join("placement.json.tmp"), dir.join(CACHE_FILE));
    std::fs::write(&tmp, serde_json::to_string_pretty(p)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
}

/// Hands out CPUs to the flights of a run as they start.
pub struct Placer {
    policy: Policy,
    cpus: Vec<usize>,
    /// CPUs held by flights in the air.
    held: Mutex<Vec<usize>>,
}

impl Placer {
    pub fn new(policy: Policy) -> Result<Self> {
        Ok(Self {
            policy,
            cpus: quadmpc_services::cpu::allowed()?,
            held: Mutex::new(Vec::new()),
        })
    }

    /// The CPU for a flight starting now, or `None`: not pinned. Give it
    /// back with [`Placer::release`].
    pub fn place(&self) -> Option<usize> {
        if self.policy == Policy::Free || self.cpus.len() < 2 {
            return None;
        }
        let load = quadmpc_services::cpu::busy(&self.cpus, LOAD_WINDOW)?;
        let mut held = self.held.lock().expect("not poisoned");
        let count = |c: usize| held.iter().filter(|h| **h == c).count();
        let (cpu, busy) = self.cpus.iter().copied().zip(load).min_by(|a, b| {
            (count(a.0), a.1)
                .partial_cmp(&(count(b.0), b.1))
                .expect("finite")
        })?;
        if busy > SATURATED {
            return None;
        }
        held.push(cpu);
        Some(cpu)
    }

    pub fn release(&self, cpu: Option<usize>) {
        let mut held = self.held.lock().expect("not poisoned");
        if let Some(i) = cpu.and_then(|c| held.iter().position(|h| *h == c)) {
            held.remove(i);
        }
    }
}

/// How often a pinned flight's CPU is looked at.
const PIN_CHECK_PERIOD: Duration = Duration::from_secs(1);

/// Watches the CPU a flight is pinned to: when other work takes more than
/// [`SATURATED`] of it, the flight should move off ([`crate::graph::Graph::unpin`]).
pub struct PinWatch {
    cpu: usize,
    since: std::time::Instant,
    cpu_times: quadmpc_services::cpu::CpuTimes,
    ours: u64,
}

impl PinWatch {
    pub fn new(cpu: usize, pids: impl Iterator<Item = u32>) -> Option<Self> {
        Some(Self {
            cpu,
            since: std::time::Instant::now(),
            cpu_times: *quadmpc_services::cpu::times()?.get(&cpu)?,
            ours: ticks_of(pids),
        })
    }

    /// Once a period: the share of the CPU that work other than `pids`
    /// (the flight's processes) took since the last look, if above
    /// [`SATURATED`].
    pub fn saturated(&mut self, pids: impl Iterator<Item = u32>) -> Option<f64> {
        if self.since.elapsed() < PIN_CHECK_PERIOD {
            return None;
        }
        let now = *quadmpc_services::cpu::times()?.get(&self.cpu)?;
        let ours = ticks_of(pids);
        let (total, busy) = self.cpu_times.until(&now);
        let others = busy.saturating_sub(ours.saturating_sub(self.ours));
        (self.since, self.cpu_times, self.ours) = (std::time::Instant::now(), now, ours);
        let share = others as f64 / total.max(1) as f64;
        (share > SATURATED).then_some(share)
    }
}

fn ticks_of(pids: impl Iterator<Item = u32>) -> u64 {
    pids.filter_map(quadmpc_services::cpu::process_ticks).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    fn spawn_on(cpu: usize, script: &str) -> std::process::Child {
        let mut cmd = Command::new("sh");
        cmd.args(["-c", script]);
        quadmpc_services::cpu::pin(&mut cmd, cpu);
        cmd.spawn().unwrap()
    }

    #[test]
    fn a_cpu_filled_by_other_work_is_seen_as_saturated() {
        let cpu = *quadmpc_services::cpu::allowed().unwrap().last().unwrap();
        // The flight's own process idles; a busy loop of someone else's
        // fills the CPU.
        let mut ours = spawn_on(cpu, "sleep 5");
        let mut watch = PinWatch::new(cpu, [ours.id()].into_iter()).unwrap();
        let mut other = spawn_on(cpu, "while :; do :; done");
        std::thread::sleep(PIN_CHECK_PERIOD + Duration::from_millis(200));
        let share = watch.saturated([ours.id()].into_iter());
        for c in [&mut ours, &mut other] {
            c.kill().unwrap();
            c.wait().unwrap();
        }
        let share = share.expect("the busy loop saturates the CPU");
        assert!(share > SATURATED && share <= 1.0, "{share}");
    }
}
