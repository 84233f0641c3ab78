//! Stand-in for `quadmpc-estimator` until it lands (the same pass-through
//! as quadmpc-sim's): measurements passed through, Euler rates from the body
//! rates via T (η̇ = T ω), velocity by backward difference of the measured
//! position. Used by the estimator service and the plant's fallback; both
//! switch to the estimator library when it exists.

use quadmpc_model::euler_rate_matrix;
use shared_types::{SensorReading, StateEstimate};

#[derive(Debug, Default)]
pub struct PassThrough {
    last: Option<SensorReading>,
}

impl PassThrough {
    pub fn step(&mut self, r: &SensorReading, ts: f64) -> StateEstimate {
        let [roll, pitch, _] = r.attitude;
        let rates = euler_rate_matrix(roll, pitch) * nalgebra::Vector3::from(r.body_rates);
        let velocity = match &self.last {
            Some(l) => std::array::from_fn(|i| (r.position[i] - l.position[i]) / ts),
            None => [0.0; 3],
        };
        self.last = Some(*r);
        StateEstimate {
            stamp: r.stamp,
            position: r.position,
            velocity,
            attitude: r.attitude,
            euler_rates: rates.into(),
            attitude_disturbance: [0.0; 3],
            applied: r.applied,
        }
    }
}
