//! `rotor_limits = "coupled"` and `offset_free = true` allocate nothing in a
//! controller step, as the defaults do (algorithms/sim/tests/steady_state_alloc.rs):
//! each MPC flies the combined 1 rad step, whose first steps hold rotor rows
//! active (the active-set path), with a nonzero disturbance estimate, and
//! its steps after the first are counted by a counting global allocator.

use quadmpc_control::{AttitudeController, build};
use quadmpc_model::Plant;
use shared_types::scenario::{FallbackSettings, MpcSettings, PlantModel, RotorLimits};
use shared_types::{AttitudeCommand, ControllerKind, Stamp, StateEstimate, VehicleParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts the allocations of the calling thread (tests run in parallel).
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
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

#[test]
fn coupled_rotor_limits_and_offset_free_steps_allocate_nothing() {
    let v = VehicleParams::default();
    for kind in [
        ControllerKind::Lmpc,
        ControllerKind::FblLmpc,
        ControllerKind::Nmpc,
    ] {
        let s = MpcSettings {
            rotor_limits: RotorLimits::Coupled,
            offset_free: true,
            np: if kind == ControllerKind::Nmpc { 20 } else { 30 },
            ..MpcSettings::default()
        };
        let mut ctrl: Box<dyn AttitudeController> =
            build(kind, &s, &FallbackSettings::default(), &v).expect("valid settings");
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
