//! The real process graph, launched by `quadmpc run`: five services over
//! iceoryx2, lock-step, each test in its own temp directory and namespaces.

use quadmpc_tests::{Circle, Run, leftovers_of, max_error_from};
use shared_types::ServiceKind;
use shared_types::scenario::Scenario;
use std::time::Duration;

/// Generous wall-clock bound of a test run (the machine is shared).
const LIMIT: Duration = Duration::from_secs(600);

/// Circle (take-off at 1 s, path from 2 s), 5 s of sim time, truth estimator.
fn circle(controllers: &str, events: &str) -> String {
    Circle {
        head: "[estimator]\nmode = \"truth\"",
        controllers,
        events,
        ..Circle::default()
    }
    .toml()
}

#[test]
fn a_short_circle_flies_through_five_processes_with_each_controller() {
    // The three flights at once, each its own graph in its own namespace.
    let src = circle(r#""lmpc", "fbl-lmpc", "nmpc""#, "")
        .replace("[graph]", "[graph]\nparallel_flights = 3");
    let scenario = Scenario::parse(&src).unwrap();
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    assert!(m.complete);
    assert_eq!(m.mode, "lock-step");
    assert_eq!(m.tracking.len(), 3);
    for ((t, s), plan) in m.tracking.iter().zip(&m.services).zip(scenario.flights()) {
        assert!(t.complete && !t.diverged, "{}: {:?}", t.flight, t.diagnosis);
        assert_eq!(t.ticks, plan.ticks(), "{}", t.flight);
        assert_eq!(t.missed_ticks, 0, "{}", t.flight);
        let rows = done.telemetry(&t.flight);
        assert_eq!(rows.len() as u64, plan.ticks());
        assert!(
            rows.iter()
                .all(|r| r.controller == plan.controller.name() && r.controller_id == 1)
        );
        // Airborne after take-off, and on the path.
        assert!(
            rows.iter().filter(|r| r.t_s > 2.0).all(|r| r.z_m > 1.0),
            "{}",
            t.flight
        );
        assert!(
            max_error_from(&rows, 3.0) < 1.0,
            "{}: {}",
            t.flight,
            max_error_from(&rows, 3.0)
        );
        // Every service is its own process, timed on its own.
        assert_eq!(s.services.len(), 5, "{:?}", s.services.keys());
        let mut pids: Vec<u32> = s.services.values().map(|v| v.pid).collect();
        pids.dedup();
        assert_eq!(pids.len(), 5);
        for kind in ServiceKind::ALL {
            let v = &s.services[kind.name()];
            // One answer per control tick (the plant: one state per interval).
            assert_eq!(v.messages, plan.ticks(), "{}", kind.name());
            assert!(v.compute_us.median > 0.0 && v.compute_us.p99 >= v.compute_us.median);
            assert_eq!(v.rejected, 0);
        }
        assert!(s.ticks_per_s > 0.0 && (0.0..=1.0).contains(&s.ipc_share));

        // Lock-step is deterministic and runs the same steps as the
        // in-process loop: the same flight, number for number.
        let local = quadmpc_sim::fly(&plan, None).unwrap();
        assert_eq!(local.telemetry.len(), rows.len());
        for (a, b) in rows.iter().zip(&local.telemetry) {
            let same = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + y.abs());
            assert!(
                same(a.x_m, b.x_m)
                    && same(a.y_m, b.y_m)
                    && same(a.z_m, b.z_m)
                    && same(a.u2_nm, b.u2_nm)
                    && same(a.u4_nm, b.u4_nm),
                "{} tick {}: graph {a:?}\nin-process {b:?}",
                t.flight,
                a.tick
            );
        }
    }
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}

#[test]
fn a_real_time_flight_keeps_the_wall_clock_pace() {
    let src = circle(r#""lmpc""#, "")
        .replace("duration_s = 5.0", "duration_s = 3.0")
        .replace("[graph]", "[graph]\nmode = \"real-time\"");
    let plan = &Scenario::parse(&src).unwrap().flights()[0];
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    assert_eq!(m.mode, "real-time");
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(done.telemetry(&t.flight).len() as u64, plan.ticks());
    // Paced by the wall clock, not as fast as it can (lock-step: ~0.1 s).
    assert!(t.wall_s >= 3.0 - plan.ts_s(), "{} s wall", t.wall_s);
    // A service that missed its wake-ups would miss every tick; a machine
    // loaded by the other tests running beside this one may miss some.
    assert!(
        t.missed_ticks * 2 < plan.ticks(),
        "{} of {} ticks missed",
        t.missed_ticks,
        plan.ticks()
    );
}

#[test]
fn a_swap_in_flight_misses_no_tick_and_is_bumpless() {
    let src = circle(r#""lmpc""#, r#"{ at = 2.5, swap = "nmpc" }"#);
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(t.missed_ticks, 0);
    let e = &m.events[0];
    assert_eq!(
        (e.kind.as_str(), e.recovered, e.missed_ticks),
        ("swap", true, 0),
        "{e:?}"
    );
    assert!(e.handover_ms.is_some_and(|h| h > 0.0), "{e:?}");
    assert_eq!(
        (e.from.as_str(), e.to.as_str()),
        ("attitude-mpc (lmpc #1)", "attitude-mpc (nmpc #2)")
    );

    let rows = done.telemetry(&t.flight);
    // The clock holds at the event's tick 250 until the new instance is
    // ready; it shadows ticks 250..=258 and its 10th on-time answer (tick
    // 259) is the first one applied.
    let first = rows
        .iter()
        .position(|r| r.controller_id == 2)
        .expect("nmpc flew");
    assert_eq!(rows[first].tick, 259, "switch tick");
    assert!(rows[first..].iter().all(|r| r.controller == "nmpc"));
    assert!(rows[..first].iter().all(|r| r.controller == "lmpc"));
    // Bumpless: the torque step at the switch is no larger than the
    // largest step of the second before it.
    let step = |i: usize| {
        let (a, b) = (&rows[i - 1], &rows[i]);
        (a.u2_nm - b.u2_nm)
            .abs()
            .max((a.u3_nm - b.u3_nm).abs())
            .max((a.u4_nm - b.u4_nm).abs())
    };
    let before = (first - 100..first).map(step).fold(0.0, f64::max);
    assert!(
        step(first) <= before.max(1e-3),
        "switch step {} vs {before}",
        step(first)
    );
    // No transient beyond the normal tracking error.
    let normal = max_error_from(&rows[..first], 2.5);
    let after = max_error_from(&rows[first..], 0.0);
    assert!(
        after <= 1.5 * normal + 0.02,
        "after the swap {after} m, before {normal} m"
    );
    // The old process was stopped.
    assert!(m.services[0].services.contains_key("attitude-mpc:nmpc#2"));
    assert!(done.leftovers().is_empty());
}

#[test]
fn a_killed_mpc_is_replaced_and_the_fallback_flies_meanwhile() {
    let src = circle(r#""lmpc""#, r#"{ at = 2.0, kill = "attitude-mpc" }"#);
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    let e = &m.events[0];
    assert_eq!((e.kind.as_str(), e.recovered), ("kill", true), "{e:?}");
    assert_eq!(
        (e.from.as_str(), e.to.as_str()),
        ("attitude-mpc (lmpc #1)", "attitude-mpc (lmpc #2)")
    );
    // The dead process's iceoryx2 node was found and cleaned before the restart.
    assert!(
        e.detail.contains("1 dead iceoryx2 node(s) cleaned up"),
        "{e:?}"
    );
    // The dead instance's tick is missed once; the fallback flies the next ones.
    assert_eq!(t.missed_ticks, 1, "{e:?}");
    assert_eq!(e.missed_ticks, 1);

    let rows = done.telemetry(&t.flight);
    let killed = rows
        .iter()
        .position(|r| r.controller == "fallback-pd")
        .expect("the fallback flew");
    assert_eq!(rows[killed].tick, 200, "the fallback flies the killed tick");
    let back = rows
        .iter()
        .position(|r| r.controller_id == 2)
        .expect("the new MPC flew");
    assert!(
        rows[killed..back]
            .iter()
            .all(|r| r.controller == "fallback-pd")
    );
    assert!(
        rows[back..]
            .iter()
            .all(|r| r.controller == "lmpc" && r.controller_id == 2)
    );
    // The flight did not crash: airborne, error bounded.
    assert!(rows.iter().filter(|r| r.t_s > 2.0).all(|r| r.z_m > 1.0));
    assert!(
        max_error_from(&rows, 2.0) < 1.0,
        "{}",
        max_error_from(&rows, 2.0)
    );
    assert!(done.leftovers().is_empty());
}

#[test]
fn shared_memory_of_a_killed_run_does_not_break_the_next_run() {
    // A long flight, killed hard mid-air: launcher and services alike, so
    // nobody can clean up.
    let long = circle(r#""lmpc""#, "").replace("duration_s = 5.0", "duration_s = 40.0");
    let first = Run::start(&long);
    first.wait_for(LIMIT, |dir| dir.join("live.json").is_file());
    std::thread::sleep(Duration::from_millis(300));
    // Stopped first, so it neither restarts the services nor lets them
    // exit cleanly on its death.
    first.signal(libc::SIGSTOP);
    let services = children_of(first.pid);
    assert_eq!(services.len(), 5, "services of the first run: {services:?}");
    for pid in &services {
        // SAFETY: kill(2) with a pid we just read from /proc.
        unsafe { libc::kill(*pid as libc::pid_t, libc::SIGKILL) };
    }
    first.signal(libc::SIGKILL);
    let first_pid = first.pid;
    std::thread::sleep(Duration::from_millis(100));
    let garbage = leftovers_of(first_pid);
    assert!(
        !garbage.is_empty(),
        "the killed run left nothing: the test tests nothing"
    );

    let done = Run::start(&circle(r#""lmpc""#, "")).wait(LIMIT);
    done.expect_success();
    assert!(done.metrics().complete);
    assert!(
        leftovers_of(first_pid).is_empty(),
        "the next run swept the killed run's shared memory"
    );
    assert!(done.stdout().contains("removed"), "{}", done.stdout());
    assert!(done.leftovers().is_empty());
    drop(first);
}

/// Pids of the direct children of `parent`, spawned from any of its threads (from /proc).
fn children_of(parent: u32) -> Vec<u32> {
    std::fs::read_dir(format!("/proc/{parent}/task"))
        .into_iter()
        .flatten()
        .flatten()
        .flat_map(|task| {
            std::fs::read_to_string(task.path().join("children"))
                .unwrap_or_default()
                .split_whitespace()
                .filter_map(|p| p.parse().ok())
                .collect::<Vec<u32>>()
        })
        .collect()
}

#[test]
fn a_live_swap_request_swaps_the_mpc() {
    // What `quadmpc serve`'s /api/swap sends while a run flies. Lock-step
    // flies far faster than real time: the flight must outlast the request
    // and the handover (a process start plus N on-time ticks) on a loaded machine.
    let run =
        Run::start(&circle(r#""lmpc""#, "").replace("duration_s = 5.0", "duration_s = 600.0"));
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/circle_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 1000)
    });
    let live = run.live();
    {
        use quadmpc_services::{namespace, topic::Outbox};
        let node = namespace::node(&live.namespace, "swap-client").unwrap();
        let out =
            Outbox::<shared_types::SwapRequest>::open(&node, &shared_types::services::SWAP_REQUEST)
                .unwrap();
        let kind = shared_types::ControllerKind::FblLmpc as u32;
        let reached = out
            .send_counted(shared_types::SwapRequest {
                seq: 1,
                controller_kind: kind,
                requester: std::process::id(),
            })
            .unwrap();
        assert_eq!(reached, 1, "the launcher listens for swap requests");
        // A sample lives as long as its publisher: keep it until the
        // launcher has acted on it (started the new MPC).
        run.wait_for(LIMIT, |dir| {
            dir.join("logs/circle_circle_lmpc/attitude-mpc-2.log")
                .is_file()
        });
    }
    let done = run.wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    assert_eq!(m.events.len(), 1, "{:?}\n{}", m.events, done.stderr());
    let e = &m.events[0];
    assert_eq!(
        (e.kind.as_str(), e.to.as_str(), e.recovered, e.missed_ticks),
        ("swap", "attitude-mpc (fbl-lmpc #2)", true, 0),
        "{e:?}"
    );
    let rows = done.telemetry(&m.tracking[0].flight);
    assert_eq!(rows.last().unwrap().controller, "fbl-lmpc");
    // Say where a missed tick fell, and what the plant logged, if one did.
    let first_miss = rows
        .iter()
        .find(|r| r.missed_ticks > 0)
        .map(|r| (r.tick, r.t_s, r.controller.clone(), r.controller_id));
    let plant_log =
        std::fs::read_to_string(done.run.run_dir().join("logs/circle_circle_lmpc/plant.log"))
            .unwrap_or_default();
    assert_eq!(
        m.tracking[0].missed_ticks, 0,
        "first missed tick {first_miss:?}; swap event {e:?}; plant log:\n{plant_log}"
    );
}

#[test]
fn a_burst_of_scenario_swaps_is_coalesced_and_never_exceeds_the_ports() {
    // Six swaps inside one handover window: the first flies, the rest wait
    // in one slot where the latest wins; it is started once the first has
    // taken over and the MPC it replaced has exited (here: nmpc, already
    // flying, so it is not started at all). On a busy machine that exit may
    // come after the flight's end: then the last is recorded as not started
    // for that reason, never dropped.
    let swaps = ["nmpc", "fbl-lmpc", "lmpc", "nmpc", "fbl-lmpc", "nmpc"]
        .iter()
        .enumerate()
        .map(|(i, c)| format!(r#"{{ at = {:.2}, swap = "{c}" }}"#, 2.0 + 0.01 * i as f64))
        .collect::<Vec<_>>()
        .join(", ");
    let scenario = circle(r#""lmpc""#, &swaps).replace("duration_s = 5.0", "duration_s = 20.0");
    let done = Run::start(&scenario).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    let swaps: Vec<_> = m.events.iter().filter(|e| e.kind == "swap").collect();
    assert_eq!(swaps.len(), 6, "{swaps:?}");
    assert!(
        swaps[0].recovered && swaps[0].to == "attitude-mpc (nmpc #2)",
        "{:?}",
        swaps[0]
    );
    for e in &swaps[1..5] {
        assert!(
            !e.recovered && e.detail.contains("replaced by the swap"),
            "{e:?}"
        );
    }
    assert!(
        swaps[5].detail.contains("nmpc flies already")
            || swaps[5]
                .detail
                .contains("the flight ended before the swap under way"),
        "{:?}",
        swaps[5]
    );
    // Two MPC processes in all: the first and the one swap started.
    let mpcs: Vec<&String> = m.services[0]
        .services
        .keys()
        .filter(|k| k.starts_with("attitude-mpc"))
        .collect();
    assert_eq!(mpcs.len(), 2, "{mpcs:?}");
    let rows = done.telemetry(&t.flight);
    assert_eq!(rows.last().unwrap().controller, "nmpc");
    assert!(done.leftovers().is_empty());
}

#[test]
fn quick_live_swap_requests_are_answered_one_swap_at_a_time() {
    use quadmpc_services::{namespace, topic::Inbox, topic::Outbox};
    use shared_types::services::{LOOP_BUFFER, SWAP_REPLY, SWAP_REQUEST};
    use shared_types::{ControllerKind, SwapReply, SwapRequest, SwapVerdict};
    // The accepted swap's handover takes 5 000 ticks (a third of a second
    // at full speed, longer on a loaded machine): the eight requests all
    // meet it under way, however the sender is scheduled between them.
    let run = Run::start(
        &circle(r#""lmpc""#, "")
            .replace("duration_s = 5.0", "duration_s = 200.0")
            .replace(
                "handover_on_time_ticks = 10",
                "handover_on_time_ticks = 5000",
            ),
    );
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/circle_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 1000)
    });
    let live = run.live();
    let verdicts = {
        let node = namespace::node(&live.namespace, "swap-client").unwrap();
        let replies = Inbox::<SwapReply>::open(&node, &SWAP_REPLY, LOOP_BUFFER).unwrap();
        let out = Outbox::<SwapRequest>::open(&node, &SWAP_REQUEST).unwrap();
        // Eight at once, as from a viewer clicking fast; the last is the
        // controller that flies already.
        let kinds = [
            ControllerKind::Nmpc,
            ControllerKind::FblLmpc,
            ControllerKind::Nmpc,
            ControllerKind::FblLmpc,
            ControllerKind::Nmpc,
            ControllerKind::FblLmpc,
            ControllerKind::FallbackPd,
            ControllerKind::Lmpc,
        ];
        for (seq, kind) in kinds.iter().enumerate() {
            out.send(SwapRequest {
                seq: seq as u64 + 1,
                controller_kind: *kind as u32,
                requester: std::process::id(),
            })
            .unwrap();
        }
        let mut verdicts = Vec::new();
        run.wait_for(LIMIT, |_| {
            while let Some(r) = replies.receive().unwrap() {
                assert_eq!(r.requester, std::process::id());
                verdicts.push((r.seq, SwapVerdict::from_u32(r.verdict).unwrap()));
            }
            verdicts.len() == kinds.len()
        });
        verdicts
    };
    use SwapVerdict::*;
    assert_eq!(
        verdicts,
        [
            (1, Accepted),
            (2, InProgress),
            (3, AlreadyFlying),
            (4, InProgress),
            (5, AlreadyFlying),
            (6, InProgress),
            (7, NotAnMpc),
            (8, InProgress)
        ]
    );
    let done = run.wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let swaps: Vec<_> = m.events.iter().filter(|e| e.kind == "swap").collect();
    assert_eq!(swaps.len(), 1, "{swaps:?}");
    assert!(swaps[0].recovered, "{:?}", swaps[0]);
    let rows = done.telemetry(&m.tracking[0].flight);
    assert_eq!(rows.last().unwrap().controller, "nmpc");
}
