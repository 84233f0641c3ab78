//! One RK4 step of each plant model (1 ms, near hover; docs/performance.md).
//!
//! `cargo bench -p quadmpc-model --bench plant`

use criterion::{Criterion, criterion_group, criterion_main};
use quadmpc_model::Plant;
use shared_types::VehicleParams;
use shared_types::scenario::PlantModel;
use std::hint::black_box;

fn rk4_step(c: &mut Criterion) {
    let vehicle = VehicleParams::default();
    // A slow vertical climb: millions of steps stay finite (constant torques
    // would spin the vehicle up without bound), and RK4 does the same work.
    let u = [vehicle.weight_n() * 1.01, 0.0, 0.0, 0.0];
    for (name, model) in [("thesis", PlantModel::Thesis), ("full", PlantModel::Full)] {
        let mut plant = Plant::new(model, &vehicle, 0.001, false);
        c.bench_function(&format!("plant-rk4-step/{name}"), |b| {
            b.iter(|| black_box(plant.advance(black_box(u), 0.001)))
        });
    }
}

criterion_group!(benches, rk4_step);
criterion_main!(benches);
