//! No allocation in the steady-state step of any service: every step the
//! services run each tick (trajectory reference, sensors, estimator,
//! position loop, each attitude controller, plant) is flown in a closed
//! loop on the thesis's circle, warmed up, and then counted by a counting
//! global allocator over many ticks.
//!
//! The circle is the disturbed one (σ = 0.02 rad): with the thesis's
//! truth estimator the MPCs' torque limits bind on some ticks, so the QPs'
//! active-set path is counted too.
//! `rotor_limits = "coupled"` and `offset_free = true` allocate nothing
//! either: each MPC flies the combined 1 rad step, whose first steps hold
//! rotor rows active (the active-set path), with a nonzero disturbance
//! estimate.
//!
//! clarabel 0.11 allocates inside every solve, on its side (its timers, see
//! [`quadmpc_control::qp::QpSolves`]); those allocations are counted on a
//! bare clarabel solver, and each controller step may make exactly that
//! many per clarabel solve it ran — none of its own.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use quadmpc_control::AttitudeController;
use quadmpc_control::position::PositionController;
use quadmpc_estimator::Estimator;
use quadmpc_model::{Plant, Sensors};
use quadmpc_trajectory::Reference;
use shared_types::scenario::{
    EstimatorMode, FallbackSettings, FlightPlan, MpcSettings, NmpcMode, PlantModel, RotorLimits,
    Scenario,
};
use shared_types::{AttitudeCommand, ControllerKind, Stamp, StateEstimate, VehicleParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::BTreeMap;

/// Counts the allocations (and reallocations) of the calling thread, so
/// tests running in parallel do not see each other's.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every call is forwarded to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f`, adding the allocations it made to `tally[name]`.
fn counted<R>(
    tally: &mut BTreeMap<&'static str, u64>,
    name: &'static str,
    f: impl FnOnce() -> R,
) -> R {
    let before = allocations();
    let r = f();
    *tally.entry(name).or_default() += allocations() - before;
    r
}

/// The thesis's circle with `controller`, with the angle disturbance or
/// without (the Kalman filters are built for the undisturbed flights).
fn circle(estimator: EstimatorMode, controller: ControllerKind, nmpc: NmpcMode) -> FlightPlan {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/thesis.toml");
    let mut scenario = Scenario::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    scenario.estimator.mode = estimator;
    scenario.controllers.nmpc.mode = nmpc;
    scenario
        .flights()
        .into_iter()
        .find(|f| {
            f.name.contains("circle") && f.controller == controller && f.disturbance_sigma_rad > 0.0
        })
        .unwrap_or_else(|| panic!("thesis.toml has a circle with {controller}"))
}

/// Allocations clarabel makes in one solve of a warm QP, on its side.
fn allocations_per_clarabel_solve() -> u64 {
    // min ½(3z0² + 2z1²) − 1.5z0 + 10z1 s.t. −1 ≤ z ≤ 1.
    let p = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], vec![3.0, 2.0]);
    let a = CscMatrix::new(
        4,
        2,
        vec![0, 2, 4],
        vec![0, 2, 1, 3],
        vec![1.0, -1.0, 1.0, -1.0],
    );
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(4)];
    let mut qp = DefaultSolver::new(&p, &[-1.5, 10.0], &a, &[1.0; 4], &cones, settings).unwrap();
    qp.solve();
    const SOLVES: u64 = 100;
    let mut q = vec![-1.5, 10.0];
    let before = allocations();
    for k in 0..SOLVES {
        q[0] = -1.5 + 0.01 * k as f64;
        qp.update_q(&q).unwrap();
        qp.solve();
        assert_eq!(qp.solution.status, SolverStatus::Solved);
    }
    let n = allocations() - before;
    assert_eq!(n % SOLVES, 0, "clarabel allocates the same in every solve");
    n / SOLVES
}

/// Flies the circle, counting the allocations of each step after
/// `WARM_UP` ticks. Returns the allocations by step.
fn steady_state_allocations(
    estimator_mode: EstimatorMode,
    controller: ControllerKind,
    nmpc: NmpcMode,
) -> BTreeMap<&'static str, u64> {
    const WARM_UP: u64 = 300;
    const COUNTED: u64 = 2000;
    let plan = circle(estimator_mode, controller, nmpc);
    let ts = plan.ts_s();
    assert!(
        plan.ticks() >= WARM_UP + COUNTED,
        "the circle is long enough"
    );
    let reference = Reference::new(&plan).unwrap();
    let mut position = PositionController::for_flight(&plan).unwrap();
    let mut attitude = quadmpc_control::for_flight(&plan, controller).unwrap();
    let mut plant = Plant::for_flight(&plan);
    let mut sensors = Sensors::for_flight(&plan);
    let mut estimator = Estimator::for_flight(&plan).unwrap();
    let mut applied = [0.0; 4];
    let mut warm = BTreeMap::new();
    let mut steady = BTreeMap::new();
    for tick in 0..WARM_UP + COUNTED {
        let tally = if tick < WARM_UP {
            &mut warm
        } else {
            &mut steady
        };
        let t = tick as f64 * ts;
        let truth = plant.state();
        let reading = counted(tally, "sensors", || {
            sensors.measure(tick, t, &truth, applied)
        });
        let est = counted(tally, "estimator", || estimator.step(&reading));
        let sp = counted(tally, "trajectory", || reference.setpoint(tick, t));
        let cmd = counted(tally, "position loop", || position.step(&sp, &est));
        let before = attitude.qp_solves();
        let out = counted(tally, "attitude controller", || attitude.step(&cmd, &est));
        let qps = attitude.qp_solves() - before;
        *tally.entry("clarabel solves").or_default() += qps.interior_point;
        *tally.entry("active-set solves").or_default() += qps.active_set;
        applied = counted(tally, "plant", || plant.advance(out.u, ts));
    }
    let end = plant.state();
    assert!(
        (end.position[2] - 3.0).abs() < 0.5,
        "the circle was flown (z = {} m at the end)",
        end.position[2]
    );
    steady
}

fn assert_none(estimator: EstimatorMode, controller: ControllerKind, nmpc: NmpcMode) {
    let per_solve = allocations_per_clarabel_solve();
    let mut steady = steady_state_allocations(estimator, controller, nmpc);
    let solves = steady.remove("clarabel solves").unwrap_or(0);
    let active_set = steady.remove("active-set solves").unwrap_or(0);
    // The Kalman filter smooths the disturbance away, so no limit binds;
    // the thesis's FBL+LMPC clips its input after a QP without the limits.
    let limits_bind = estimator == EstimatorMode::Truth && controller != ControllerKind::FblLmpc;
    assert!(
        !limits_bind || active_set > 0,
        "{controller}: a limit was active on some steady-state tick (no active-set solve seen)"
    );
    let attitude = steady.get_mut("attitude controller").expect("counted");
    assert!(
        *attitude >= per_solve * solves,
        "clarabel's own allocations ({per_solve} per solve, {solves} solves) are in the count"
    );
    *attitude -= per_solve * solves;
    let allocating: Vec<String> = steady
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(step, n)| format!("{step}: {n}"))
        .collect();
    assert!(
        allocating.is_empty(),
        "{controller} ({nmpc:?}), {estimator:?} estimator: our allocations in 2000 steady-state ticks \
         ({active_set} active-set solves; {solves} clarabel solves, {per_solve} allocations \
         each inside clarabel, not counted): {}",
        allocating.join(", ")
    );
}

#[test]
fn the_counting_allocator_sees_an_allocation() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert_eq!(allocations() - before, 1);
    drop(v);
}

// The thesis's estimator setting: the controllers see the disturbed
// measurements, so the torque limits bind on some ticks.
#[test]
fn lmpc_loop_allocates_nothing_in_steady_state() {
    assert_none(EstimatorMode::Truth, ControllerKind::Lmpc, NmpcMode::Rti);
}

#[test]
fn fbl_lmpc_loop_allocates_nothing_in_steady_state() {
    assert_none(EstimatorMode::Truth, ControllerKind::FblLmpc, NmpcMode::Rti);
}

#[test]
fn nmpc_rti_loop_allocates_nothing_in_steady_state() {
    assert_none(EstimatorMode::Truth, ControllerKind::Nmpc, NmpcMode::Rti);
}

#[test]
fn nmpc_converged_loop_allocates_nothing_in_steady_state() {
    assert_none(
        EstimatorMode::Truth,
        ControllerKind::Nmpc,
        NmpcMode::Converged,
    );
}

#[test]
fn kalman_estimator_allocates_nothing_in_steady_state() {
    assert_none(EstimatorMode::Kalman, ControllerKind::Lmpc, NmpcMode::Rti);
}

#[test]
fn coupled_rotor_limits_and_offset_free_steps_allocate_nothing() {
    let v = VehicleParams::default();
    for kind in ControllerKind::THESIS {
        let s = MpcSettings {
            rotor_limits: RotorLimits::Coupled,
            offset_free: true,
            np: if kind == ControllerKind::Nmpc { 20 } else { 30 },
            ..MpcSettings::default()
        };
        let mut ctrl: Box<dyn AttitudeController> =
            quadmpc_control::build(kind, &s, &FallbackSettings::default(), &v)
                .expect("valid settings");
        let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, true);
        let mut applied = [v.weight_n(), 0.0, 0.0, 0.0];
        let (mut counted, mut active_set, mut interior_point) = (0, 0, 0);
        for k in 0..300u64 {
            let st = plant.state();
            let est = StateEstimate {
                stamp: Stamp::new(k, k as f64 * s.ts_s),
                attitude: st.attitude,
                euler_rates: st.euler_rates,
                angular_accel_disturbance: [0.5, -0.3, 0.1],
                applied,
                ..Default::default()
            };
            let cmd = AttitudeCommand {
                stamp: est.stamp,
                thrust: v.weight_n(),
                roll: 1.0,
                pitch: 1.0,
                yaw: 1.0,
            };
            let before = (allocations(), ctrl.qp_solves());
            let u = ctrl.step(&cmd, &est).u;
            let solves = ctrl.qp_solves() - before.1;
            if k > 0 {
                counted += allocations() - before.0;
                active_set += solves.active_set;
                interior_point += solves.interior_point;
            }
            applied = plant.advance(u, s.ts_s);
        }
        assert!(active_set > 0, "{kind}: no limit was ever active");
        // The active set answers every QP of this flight; clarabel, which
        // allocates on its side in every solve, would have to be allowed for.
        assert_eq!(interior_point, 0, "{kind}: clarabel solves");
        assert_eq!(counted, 0, "{kind}: allocations in 299 steps");
    }
}
