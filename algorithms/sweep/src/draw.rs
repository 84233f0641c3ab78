//! Sample i's draws. Each parameter has its own stream, keyed by the sweep's
//! seed, the sample index and the parameter's key (its purpose), so a draw
//! does not depend on which shard or worker flies the sample, on the order
//! samples are flown, or on which other parameters the sweep draws.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution as _, StandardNormal, Uniform};
use shared_types::scenario::{
    Distribution, Draw, NORMAL_TRUNCATION_SD, NoiseSeed, Parameter, SweepSettings,
};

/// The draws of sample `sample` of the sweep with seed `seed`.
pub fn draw(settings: &SweepSettings, seed: u64, sample: u32) -> Draw {
    let mut d = Draw::default();
    for (p, dist) in settings.drawn() {
        d.set(p, value(dist, &mut stream(seed, sample, p.key())));
    }
    if settings.noise_seed == NoiseSeed::PerSample {
        // Below 2^63: a TOML integer is an i64, and the resolved scenario
        // carries the seed.
        d.noise_seed = Some(stream(seed, sample, "noise_seed").next_u64() >> 1);
    }
    d
}

/// The generator of one (seed, sample, purpose). Xoshiro256++ is a fixed
/// algorithm, so a seed gives the same numbers on every platform and
/// release. The key is hashed (FNV-1a) and expanded by `seed_from_u64`:
/// Xoshiro's state must not be mostly zeros, or its first outputs are too.
fn stream(seed: u64, sample: u32, purpose: &str) -> Xoshiro256PlusPlus {
    let key = [
        &seed.to_le_bytes()[..],
        &sample.to_le_bytes(),
        b"sweep/",
        purpose.as_bytes(),
    ]
    .concat();
    Xoshiro256PlusPlus::seed_from_u64(fnv1a(&key))
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn value(dist: &Distribution, rng: &mut Xoshiro256PlusPlus) -> f64 {
    match *dist {
        Distribution::Uniform([low, high]) if low == high => low,
        Distribution::Uniform([low, high]) => Uniform::new_inclusive(low, high)
            .expect("validated: finite, low <= high")
            .sample(rng),
        Distribution::Normal([mean, sd]) => loop {
            let z: f64 = StandardNormal.sample(rng);
            if z.abs() <= NORMAL_TRUNCATION_SD {
                break mean + sd * z;
            }
        },
    }
}

/// The parameters whose draws differ from sample to sample.
pub fn varies(settings: &SweepSettings) -> bool {
    settings.drawn().any(|(_, d)| !d.is_fixed())
}

/// Keys of the drawn parameters, in [`Parameter::ALL`] order.
pub fn drawn_keys(settings: &SweepSettings) -> Vec<&'static str> {
    settings.drawn().map(|(p, _)| Parameter::key(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> SweepSettings {
        SweepSettings {
            mass_scale: Some(Distribution::Uniform([0.8, 1.2])),
            wind_speed_m_s: Some(Distribution::Normal([3.0, 1.0])),
            ..SweepSettings::default()
        }
    }

    #[test]
    fn a_sample_draws_the_same_whatever_else_is_drawn_or_in_what_order() {
        let all = settings();
        let only_mass = SweepSettings {
            wind_speed_m_s: None,
            ..settings()
        };
        let later: Vec<Draw> = (0..50).rev().map(|i| draw(&all, 7, i)).collect();
        for (i, d) in (0..50).rev().zip(&later) {
            assert_eq!(*d, draw(&all, 7, i));
            assert_eq!(
                d.get(Parameter::MassScale),
                draw(&only_mass, 7, i).get(Parameter::MassScale)
            );
        }
    }

    #[test]
    fn draws_stay_in_their_support_and_seeds_differ() {
        let s = settings();
        let draws: Vec<Draw> = (0..2000).map(|i| draw(&s, 1, i)).collect();
        for d in &draws {
            let m = d.get(Parameter::MassScale).unwrap();
            assert!((0.8..=1.2).contains(&m), "{m}");
            let w = d.get(Parameter::WindSpeed).unwrap();
            assert!((0.0..=6.0).contains(&w), "{w}");
        }
        let mean = draws
            .iter()
            .map(|d| d.get(Parameter::MassScale).unwrap())
            .sum::<f64>()
            / 2000.0;
        assert!((mean - 1.0).abs() < 0.01, "uniform mean {mean}");
        let seeds: std::collections::BTreeSet<u64> =
            draws.iter().map(|d| d.noise_seed.unwrap()).collect();
        assert_eq!(seeds.len(), draws.len());
        assert_ne!(draw(&s, 1, 3), draw(&s, 2, 3), "the sweep seed matters");
    }
}
