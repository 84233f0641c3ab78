//! Where processes run: a lock-step flight's services share one CPU
//! (`graph.one_cpu_per_flight`), and the benches time an IPC hop on one CPU
//! and across two.

use anyhow::{Context, Result};
use shared_types::scenario::GraphSettings;
use std::os::unix::process::CommandExt;
use std::process::Command;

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

/// The CPUs of `flights` flights flying at once when
/// `graph.one_cpu_per_flight` is set (`None` each when not): the allowed
/// CPUs in turn, starting from the one this thread runs on. The kernel
/// starts a new launcher on a CPU that is not busy, so two runs at once do
/// not both pile their flights onto the first CPU.
pub fn for_flights(settings: &GraphSettings, flights: usize) -> Result<Vec<Option<usize>>> {
    if !settings.one_cpu_per_flight {
        return Ok(vec![None; flights]);
    }
    let cpus = allowed()?;
    if cpus.is_empty() {
        return Ok(vec![None; flights]);
    }
    // SAFETY: no arguments; -1 on failure.
    let here = unsafe { libc::sched_getcpu() };
    let start = cpus
        .iter()
        .position(|&c| c as i64 == i64::from(here))
        .unwrap_or(0);
    Ok((0..flights)
        .map(|w| Some(cpus[(start + w) % cpus.len()]))
        .collect())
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
    fn flights_take_the_allowed_cpus_in_turn_or_none() {
        let cpus = allowed().unwrap();
        let mut settings = GraphSettings::default();
        assert!(settings.one_cpu_per_flight, "the default");
        let n = cpus.len();
        let got: Vec<usize> = for_flights(&settings, 2 * n)
            .unwrap()
            .into_iter()
            .map(Option::unwrap)
            .collect();
        // Each allowed CPU once in the first n flights, then again in turn.
        let mut first: Vec<usize> = got[..n].to_vec();
        first.sort_unstable();
        assert_eq!(first, cpus);
        assert_eq!(got[n..], got[..n]);
        settings.one_cpu_per_flight = false;
        assert_eq!(for_flights(&settings, 2).unwrap(), [None, None]);
    }
}
