use super::*;
use shared_types::Stamp;

const PATIENCE: Duration = Duration::from_millis(50);

fn answer(id: u32, tick: u64, u1: f64) -> ActuatorCommand {
    ActuatorCommand {
        stamp: Stamp::new(tick, tick as f64 * 0.01),
        controller_id: id,
        u: [u1, 0.0, 0.0, 0.0],
        ..Default::default()
    }
}

/// The verdict that flies `u1` (the tests' answers carry only U1).
fn apply(u1: f64) -> Verdict {
    Verdict::Apply([u1, 0.0, 0.0, 0.0])
}

fn handover(seq: u64, to: u32, on_time_ticks: u32) -> Handover {
    Handover {
        seq,
        to_controller: to,
        on_time_ticks,
    }
}

/// An arbiter with instance 1 active, started at `t0`.
fn flying(patience: Option<Duration>, t0: Instant) -> Arbiter {
    let mut a = Arbiter::new(patience);
    a.handover(&handover(1, 1, 0), 0).unwrap();
    a.start(t0);
    a
}

#[test]
fn the_active_answer_for_the_collected_tick_flies_and_others_are_not_applied() {
    let t0 = Instant::now();
    let mut a = flying(None, t0);
    assert!(!a.complete(3, false));
    a.take(answer(1, 2, 9.0), Some(3)).unwrap();
    assert!(
        !a.complete(3, false),
        "a late answer does not complete the tick"
    );
    a.take(answer(1, 3, 7.0), Some(3)).unwrap();
    assert!(a.complete(3, false));
    assert_eq!(a.conclude(3, t0, false), apply(7.0));
    assert_eq!((a.missed(), a.flew_fallback()), (0, false));
    assert!(!a.complete(4, false), "the answers of tick 3 are forgotten");
    a.take(answer(1, 4, 1.0), None).unwrap();
    assert!(!a.complete(4, false), "between ticks an answer is not kept");
}

#[test]
fn commands_are_checked_per_instance_and_the_fallback_id_is_reserved() {
    let mut a = flying(None, Instant::now());
    a.take(answer(1, 5, 1.0), Some(5)).unwrap();
    a.take(answer(2, 5, 1.0), Some(5)).unwrap();
    assert!(matches!(
        a.take(answer(1, 5, 1.0), Some(5)),
        Err(Rejection::OutOfOrder {
            tick: 5,
            last: 5,
            ..
        })
    ));
    assert_eq!(
        a.take(answer(FALLBACK_ID, 5, 1.0), Some(5)),
        Err(Rejection::ReservedControllerId { tick: 5 })
    );
    assert!(matches!(
        a.take(answer(2, 7, 1.0), Some(5)),
        Err(Rejection::FromTheFuture {
            tick: 7,
            current: 5,
            ..
        })
    ));
    assert!(matches!(
        a.take(answer(3, 5, f64::NAN), Some(5)),
        Err(Rejection::NonFinite { tick: 5, .. })
    ));
}

#[test]
fn lock_step_falls_back_at_the_first_missed_tick() {
    let t0 = Instant::now();
    let mut a = flying(None, t0);
    assert_eq!(a.conclude(0, t0, false), Verdict::FellBack(1));
    assert_eq!(
        (a.active(), a.missed(), a.flew_fallback()),
        (FALLBACK_ID, 1, true)
    );
    assert!(
        a.complete(1, true),
        "the fallback waits for its attitude command only"
    );
    assert!(!a.complete(1, false));
    assert_eq!(a.conclude(1, t0, true), Verdict::Fallback);
    assert_eq!(a.conclude(2, t0, false), Verdict::Fallback);
    assert_eq!(
        a.missed(),
        2,
        "a tick without the fallback's attitude command is missed"
    );
}

#[test]
fn real_time_holds_the_last_command_until_the_active_instance_timed_out() {
    let t0 = Instant::now();
    let ms = Duration::from_millis;
    let mut a = flying(Some(PATIENCE), t0);
    a.take(answer(1, 0, 5.0), Some(0)).unwrap();
    assert_eq!(a.conclude(0, t0 + ms(10), false), apply(5.0));
    assert_eq!(a.conclude(1, t0 + ms(20), false), Verdict::Hold);
    assert_eq!(a.conclude(2, t0 + ms(59), false), Verdict::Hold);
    assert_eq!((a.active(), a.missed(), a.flew_fallback()), (1, 2, false));
    assert_eq!(
        a.conclude(3, t0 + ms(60), false),
        Verdict::FellBack(1),
        "50 ms after its last answer on time"
    );
    assert_eq!(
        (a.active(), a.missed(), a.flew_fallback()),
        (FALLBACK_ID, 3, true)
    );
}

#[test]
fn the_pending_instance_is_waited_for_from_the_first_tick_published_after_the_request() {
    let t0 = Instant::now();
    let mut a = flying(None, t0);
    // Requested while tick 5 is collected: instance 2 answers from tick 6 on.
    a.handover(&handover(2, 2, 2), 6).unwrap();
    a.take(answer(1, 5, 1.0), Some(5)).unwrap();
    assert!(a.complete(5, false));
    a.conclude(5, t0, false);
    a.take(answer(1, 6, 1.0), Some(6)).unwrap();
    assert!(
        !a.complete(6, false),
        "tick 6 waits for the pending instance"
    );
    a.take(answer(2, 6, 2.0), Some(6)).unwrap();
    assert!(a.complete(6, false));
    assert_eq!(a.conclude(6, t0, false), apply(1.0));
    a.take(answer(1, 7, 1.0), Some(7)).unwrap();
    assert_eq!(a.conclude(7, t0, false), apply(1.0));
    // Its answer to tick 7 comes once tick 8 is collected: late, the count restarts.
    a.take(answer(2, 7, 2.0), Some(8)).unwrap();
    a.take(answer(1, 8, 1.0), Some(8)).unwrap();
    a.take(answer(2, 8, 2.0), Some(8)).unwrap();
    assert_eq!(a.conclude(8, t0, false), apply(1.0));
    assert_eq!(
        a.active(),
        1,
        "one answer on time after a late one is not two"
    );
    a.take(answer(1, 9, 1.0), Some(9)).unwrap();
    a.take(answer(2, 9, 2.0), Some(9)).unwrap();
    assert_eq!(
        a.conclude(9, t0, false),
        apply(2.0),
        "the second consecutive answer on time hands over, and that answer flies"
    );
    assert_eq!(a.active(), 2);
    assert!(!a.flew_fallback());
}

#[test]
fn a_replayed_or_refused_handover_leaves_the_pending_tick_alone() {
    let t0 = Instant::now();
    let mut a = flying(None, t0);
    a.handover(&handover(2, 2, 2), 3).unwrap();
    a.handover(&handover(2, 2, 2), 9).unwrap();
    assert_eq!(
        a.handover(&handover(3, FALLBACK_ID, 2), 9),
        Err(Rejection::HandoverToFallback)
    );
    a.take(answer(1, 3, 1.0), Some(3)).unwrap();
    assert!(!a.complete(3, false), "still waited for from tick 3");
}
