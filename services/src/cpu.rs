//! Where processes run: the mechanics (which CPUs are allowed, how busy
//! each is, pinning a process and letting it go again) under the launcher's
//! placement of a flight's services, and the benches' hop on one CPU and
//! across two.

use anyhow::{Context, Result};
use std::os::unix::process::CommandExt;
use std::process::Command;
use std::time::Duration;

fn set_of(cpus: &[usize]) -> libc::cpu_set_t {
    // SAFETY: a zeroed cpu_set_t is an empty set; CPU_SET stays inside it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    set
}

/// Sets the CPUs of the calling thread (`0`: the caller).
fn set_affinity(set: &libc::cpu_set_t) -> std::io::Result<()> {
    // SAFETY: a valid set of the size given.
    match unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) } {
        0 => Ok(()),
        _ => Err(std::io::Error::last_os_error()),
    }
}

/// The CPUs this thread may run on, in order.
pub fn allowed() -> Result<Vec<usize>> {
    let mut set = set_of(&[]);
    // SAFETY: the kernel fills a set of the size given.
    if unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) } != 0
    {
        return Err(std::io::Error::last_os_error()).context("cannot read the CPU affinity");
    }
    Ok((0..libc::CPU_SETSIZE as usize)
        .filter(|&c| unsafe { libc::CPU_ISSET(c, &set) })
        .collect())
}

/// Share of time each CPU in `cpus` was busy (not idle, not waiting for
/// I/O) over `window`, from `/proc/stat`, in the order given: the load of
/// everything on the machine, ours included. `None` without `/proc/stat`.
pub fn busy(cpus: &[usize], window: Duration) -> Option<Vec<f64>> {
    let before = times()?;
    std::thread::sleep(window);
    let after = times()?;
    Some(
        cpus.iter()
            .map(|c| {
                let (Some(a), Some(b)) = (before.get(c), after.get(c)) else {
                    return 0.0;
                };
                let (total, busy) = a.until(b);
                if total == 0 {
                    0.0
                } else {
                    busy as f64 / total as f64
                }
            })
            .collect(),
    )
}

/// What `/proc/stat` counts of one CPU, in clock ticks (`USER_HZ`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuTimes {
    pub total: u64,
    /// Idle or waiting for I/O.
    pub idle: u64,
}

impl CpuTimes {
    /// Clock ticks (all, busy) from `self` until `later`.
    pub fn until(&self, later: &CpuTimes) -> (u64, u64) {
        let total = later.total.saturating_sub(self.total);
        (
            total,
            total.saturating_sub(later.idle.saturating_sub(self.idle)),
        )
    }
}

/// Clock ticks a process has run (user + system), from `/proc/<pid>/stat`.
pub fn process_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) state ...`: utime and stime are the 12th and 13th fields after ')'.
    let mut fields = stat.rsplit_once(')')?.1.split_whitespace().skip(11);
    Some(fields.next()?.parse::<u64>().ok()? + fields.next()?.parse::<u64>().ok()?)
}

/// Every CPU's counters now.
pub fn times() -> Option<std::collections::BTreeMap<usize, CpuTimes>> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    Some(
        stat.lines()
            .filter_map(|l| {
                let rest = l.strip_prefix("cpu")?;
                let (id, fields) = rest.split_once(' ')?;
                let id: usize = id.parse().ok()?;
                let v: Vec<u64> = fields
                    .split_whitespace()
                    .filter_map(|f| f.parse().ok())
                    .collect();
                // user nice system idle iowait irq softirq steal
                let total = v.iter().take(8).sum();
                let idle = v.get(3).copied().unwrap_or(0) + v.get(4).copied().unwrap_or(0);
                Some((id, CpuTimes { total, idle }))
            })
            .collect(),
    )
}

/// Lets a running process use every CPU this thread may use again.
pub fn unpin(pid: u32) -> Result<()> {
    let set = set_of(&allowed()?);
    // SAFETY: a valid set of the size given, for a pid we started.
    match unsafe {
        libc::sched_setaffinity(
            pid as libc::pid_t,
            std::mem::size_of::<libc::cpu_set_t>(),
            &set,
        )
    } {
        0 => Ok(()),
        _ => Err(std::io::Error::last_os_error())
            .with_context(|| format!("cannot unpin process {pid}")),
    }
}

/// The process `cmd` starts runs on `cpu` only.
pub fn pin(cmd: &mut Command, cpu: usize) {
    let set = set_of(&[cpu]);
    // SAFETY: sched_setaffinity only, async-signal-safe.
    unsafe {
        cmd.pre_exec(move || set_affinity(&set));
    }
}

/// Runs `f` with the calling thread on `cpu` only, then restores its CPUs.
pub fn on_cpu<R>(cpu: usize, f: impl FnOnce() -> R) -> Result<R> {
    let before = set_of(&allowed()?);
    set_affinity(&set_of(&[cpu])).with_context(|| format!("cannot run on CPU {cpu}"))?;
    let r = f();
    set_affinity(&before).context("cannot restore the CPU affinity")?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CPUs a process may use, from /proc.
    fn allowed_list(pid: u32) -> String {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .unwrap()
            .trim()
            .to_string()
    }

    #[test]
    fn a_pinned_command_runs_on_its_cpu_only() {
        let last = *allowed().unwrap().last().unwrap();
        let mut cmd = Command::new("sleep");
        cmd.arg("5");
        pin(&mut cmd, last);
        let mut child = cmd.spawn().unwrap();
        let list = allowed_list(child.id());
        child.kill().unwrap();
        child.wait().unwrap();
        assert_eq!(list, last.to_string());
    }

    #[test]
    fn on_cpu_moves_the_thread_and_restores_it() {
        let before = allowed().unwrap();
        let last = *before.last().unwrap();
        let inside = on_cpu(last, || allowed().unwrap()).unwrap();
        assert_eq!(inside, vec![last]);
        assert_eq!(allowed().unwrap(), before);
    }

    #[test]
    fn a_busy_loop_shows_as_a_busy_cpu_and_an_unpinned_process_may_use_all() {
        let cpus = allowed().unwrap();
        let last = *cpus.last().unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let spin = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                on_cpu(last, || {
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        std::hint::spin_loop();
                    }
                })
            })
        };
        let load = busy(&[last], Duration::from_millis(200)).unwrap();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        spin.join().unwrap().unwrap();
        assert!(
            load[0] > 0.8,
            "CPU {last} was {:.0} % busy",
            100.0 * load[0]
        );

        let mut cmd = Command::new("sleep");
        cmd.arg("5");
        pin(&mut cmd, last);
        let mut child = cmd.spawn().unwrap();
        unpin(child.id()).unwrap();
        let list = allowed_list(child.id());
        child.kill().unwrap();
        child.wait().unwrap();
        let whole = allowed_list(std::process::id());
        assert_eq!(list, whole);
    }
}
