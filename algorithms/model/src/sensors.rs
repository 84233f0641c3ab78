//! Noisy sensors: attitude, body rates and position, plus the thesis's
//! Gaussian output disturbance on the measured angles.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use shared_types::scenario::{FlightPlan, SensorSettings};
use shared_types::{SensorReading, Stamp, VehicleState};

#[derive(Debug)]
pub struct Sensors {
    rng: StdRng,
    attitude_sigma: f64,
    body_rate_sigma: f64,
    position_sigma: f64,
}

impl Sensors {
    /// The sensors of one flight, seeded from its plan.
    pub fn for_flight(plan: &FlightPlan) -> Self {
        Self::new(&plan.sensors, plan.disturbance_sigma_rad, plan.sensors.seed)
    }

    /// `disturbance_sigma_rad` adds to the attitude noise (independent
    /// Gaussians, so the variances add). The same seed gives the same noise.
    pub fn new(settings: &SensorSettings, disturbance_sigma_rad: f64, seed: u64) -> Self {
        Self {
            rng: StdRng::seed_from_u64(seed),
            attitude_sigma: settings.attitude_sigma_rad.hypot(disturbance_sigma_rad),
            body_rate_sigma: settings.body_rate_sigma_rad_s,
            position_sigma: settings.position_sigma_m,
        }
    }

    pub fn measure(
        &mut self,
        tick: u64,
        t: f64,
        s: &VehicleState,
        applied: [f64; 4],
    ) -> SensorReading {
        SensorReading {
            stamp: Stamp::new(tick, t),
            attitude: self.noisy(s.attitude, self.attitude_sigma),
            body_rates: self.noisy(s.body_rates, self.body_rate_sigma),
            position: self.noisy(s.position, self.position_sigma),
            applied,
        }
    }

    fn noisy(&mut self, v: [f64; 3], sigma: f64) -> [f64; 3] {
        if sigma == 0.0 {
            return v;
        }
        let n = Normal::new(0.0, sigma).expect("σ validated as finite and >= 0");
        v.map(|x| x + n.sample(&mut self.rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_configured_spread_and_is_reproducible() {
        let settings = SensorSettings {
            attitude_sigma_rad: 0.03,
            ..Default::default()
        };
        let mut a = Sensors::new(&settings, 0.04, 7);
        let mut b = Sensors::new(&settings, 0.04, 7);
        let s = VehicleState::default();
        let n = 20_000;
        let mut sum_sq = 0.0;
        for k in 0..n {
            let ra = a.measure(k, 0.0, &s, [0.0; 4]);
            let rb = b.measure(k, 0.0, &s, [0.0; 4]);
            assert_eq!(ra, rb);
            sum_sq += ra.attitude[0] * ra.attitude[0];
            assert_eq!(ra.position, [0.0; 3]);
        }
        let sigma = (sum_sq / n as f64).sqrt();
        assert!((sigma - 0.05).abs() < 0.002, "σ = {sigma}");
    }
}
