//! One IPC hop between two processes (half a publish → event → receive
//! round trip, the services' own plumbing), with both on one CPU as a
//! flight's services run, and on two (docs/performance.md). The echo side is this
//! executable again, started with [`ECHO_ENV`] naming its namespace.
//!
//! `cargo bench -p quadmpc-services --bench hop`

use criterion::Criterion;
use quadmpc_services::{cpu, hop};
use std::process::{Command, Stdio};
use std::time::Duration;

const ECHO_ENV: &str = "QUADMPC_HOP_BENCH_ECHO";

/// `iters` one-way hops, timed by [`hop::measure`] (the echo's start-up is
/// not in them), with this thread on `here` and the echo on `there`.
fn hops(iters: u64, here: usize, there: usize) -> Duration {
    let exe = std::env::current_exe().expect("the bench executable");
    let namespace = format!("q{}bhop", std::process::id());
    let one_way = cpu::on_cpu(here, || {
        hop::measure(&namespace, iters as usize, |ns| {
            let mut cmd = Command::new(&exe);
            cmd.env(ECHO_ENV, ns)
                .stdin(Stdio::null())
                .stdout(Stdio::null());
            cpu::pin(&mut cmd, there);
            Ok(cmd.spawn()?)
        })
    })
    .expect("CPU affinity")
    .expect("the hop");
    Duration::from_secs_f64(one_way.iter().sum::<f64>() * 1e-6)
}

fn main() {
    if let Ok(namespace) = std::env::var(ECHO_ENV) {
        hop::echo(&namespace).expect("the echo side");
        return;
    }
    let cpus = cpu::allowed().expect("the CPUs this process may use");
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .configure_from_args();
    let mut group = c.benchmark_group("ipc-hop");
    group.bench_function("one-cpu", |b| b.iter_custom(|n| hops(n, cpus[0], cpus[0])));
    if let Some(&second) = cpus.get(1) {
        group.bench_function("two-cpus", |b| b.iter_custom(|n| hops(n, cpus[0], second)));
    }
    group.finish();
    c.final_summary();
}
