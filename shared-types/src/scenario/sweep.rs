//! `[sweep]`: the distributions `quadmpc sweep` draws from (docs/robustness.md,
//! 'Sweeps'). A [`Draw`] is one sample's values; applied to the scenario it
//! gives the scenario that sample flies, which is itself a plain scenario
//! (no `[sweep]`), so any sample can be flown again with `quadmpc run`.

use super::Scenario;
use super::error::{Invalid, invalid};
use super::mismatch::Payload;
use super::wind::Turbulence;
use serde::{Deserialize, Serialize};

/// Most samples one sweep may ask for.
pub const MAX_SAMPLES: u32 = 10_000_000;

/// A normal draw outside mean ± this many standard deviations is drawn again.
pub const NORMAL_TRUNCATION_SD: f64 = 3.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSettings {
    /// Samples when the command line gives none.
    #[serde(default = "default_samples")]
    pub samples: u32,
    /// Seed when the command line gives none.
    #[serde(default = "one")]
    pub seed: u64,
    #[serde(default)]
    pub noise_seed: NoiseSeed,
    #[serde(default)]
    pub mass_scale: Option<Distribution>,
    #[serde(default)]
    pub inertia_scale: Option<Distribution>,
    #[serde(default)]
    pub payload_kg: Option<Distribution>,
    #[serde(default)]
    pub payload_at_s: Option<Distribution>,
    #[serde(default)]
    pub wind_speed_m_s: Option<Distribution>,
    #[serde(default)]
    pub wind_direction_rad: Option<Distribution>,
    #[serde(default)]
    pub turbulence_w20_m_s: Option<Distribution>,
    #[serde(default)]
    pub gust_at_s: Option<Distribution>,
    #[serde(default)]
    pub push_at_s: Option<Distribution>,
    #[serde(default)]
    pub push_scale: Option<Distribution>,
    #[serde(default)]
    pub start_roll_rad: Option<Distribution>,
    #[serde(default)]
    pub start_pitch_rad: Option<Distribution>,
}

fn default_samples() -> u32 {
    100
}

fn one() -> u64 {
    1
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            samples: default_samples(),
            seed: one(),
            noise_seed: NoiseSeed::default(),
            mass_scale: None,
            inertia_scale: None,
            payload_kg: None,
            payload_at_s: None,
            wind_speed_m_s: None,
            wind_direction_rad: None,
            turbulence_w20_m_s: None,
            gust_at_s: None,
            push_at_s: None,
            push_scale: None,
            start_roll_rad: None,
            start_pitch_rad: None,
        }
    }
}

/// Whether each sample flies its own noise: the sensors' seed and the
/// turbulence's, drawn from the sample's stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseSeed {
    #[default]
    PerSample,
    /// The scenario's seeds in every sample.
    Fixed,
}

/// `{ uniform = [low, high] }` or `{ normal = [mean, sd] }` (truncated at
/// ±[`NORMAL_TRUNCATION_SD`] sd).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Distribution {
    Uniform([f64; 2]),
    Normal([f64; 2]),
}

impl Distribution {
    /// The smallest and largest value it can give.
    pub fn support(&self) -> [f64; 2] {
        match *self {
            Self::Uniform(range) => range,
            Self::Normal([mean, sd]) => [
                mean - NORMAL_TRUNCATION_SD * sd,
                mean + NORMAL_TRUNCATION_SD * sd,
            ],
        }
    }

    /// Whether it gives one value only.
    pub fn is_fixed(&self) -> bool {
        let [low, high] = self.support();
        low == high
    }

    pub fn describe(&self) -> String {
        match self {
            Self::Uniform([a, b]) => format!("U({a}, {b})"),
            Self::Normal([m, s]) => format!("N({m}, {s}²) within ±{NORMAL_TRUNCATION_SD} sd"),
        }
    }

    fn validate(&self) -> Result<(), Invalid> {
        let (kind, [a, b]) = match *self {
            Self::Uniform(r) => ("uniform", r),
            Self::Normal(r) => ("normal", r),
        };
        if !(a.is_finite() && b.is_finite()) {
            return invalid(kind, format!("must be two finite numbers, got [{a}, {b}]"));
        }
        match self {
            Self::Uniform(_) if a > b => invalid(
                kind,
                format!("[low, high] needs low <= high, got [{a}, {b}]"),
            ),
            Self::Normal(_) if b < 0.0 => {
                invalid(kind, format!("[mean, sd] needs sd >= 0, got sd = {b}"))
            }
            _ => Ok(()),
        }
    }
}

/// What a sweep can draw. The key is the `[sweep]` key, the column of
/// rows.csv and the purpose of the draw's random stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Parameter {
    MassScale,
    InertiaScale,
    PayloadKg,
    PayloadAtS,
    WindSpeed,
    WindDirection,
    TurbulenceW20,
    GustAtS,
    PushAtS,
    PushScale,
    StartRoll,
    StartPitch,
}

impl Parameter {
    pub const ALL: [Parameter; 12] = [
        Self::MassScale,
        Self::InertiaScale,
        Self::PayloadKg,
        Self::PayloadAtS,
        Self::WindSpeed,
        Self::WindDirection,
        Self::TurbulenceW20,
        Self::GustAtS,
        Self::PushAtS,
        Self::PushScale,
        Self::StartRoll,
        Self::StartPitch,
    ];

    pub fn key(self) -> &'static str {
        match self {
            Self::MassScale => "mass_scale",
            Self::InertiaScale => "inertia_scale",
            Self::PayloadKg => "payload_kg",
            Self::PayloadAtS => "payload_at_s",
            Self::WindSpeed => "wind_speed_m_s",
            Self::WindDirection => "wind_direction_rad",
            Self::TurbulenceW20 => "turbulence_w20_m_s",
            Self::GustAtS => "gust_at_s",
            Self::PushAtS => "push_at_s",
            Self::PushScale => "push_scale",
            Self::StartRoll => "start_roll_rad",
            Self::StartPitch => "start_pitch_rad",
        }
    }

    /// The values that mean something: (low, low inclusive, high).
    fn domain(self) -> (f64, bool, f64) {
        use std::f64::consts::FRAC_PI_2;
        match self {
            Self::MassScale | Self::InertiaScale | Self::PushScale => (0.0, false, f64::INFINITY),
            Self::PayloadKg
            | Self::PayloadAtS
            | Self::WindSpeed
            | Self::TurbulenceW20
            | Self::GustAtS
            | Self::PushAtS => (0.0, true, f64::INFINITY),
            Self::WindDirection => (f64::NEG_INFINITY, true, f64::INFINITY),
            Self::StartRoll | Self::StartPitch => (-FRAC_PI_2, false, FRAC_PI_2),
        }
    }
}

impl SweepSettings {
    pub fn distribution(&self, p: Parameter) -> Option<&Distribution> {
        match p {
            Parameter::MassScale => self.mass_scale.as_ref(),
            Parameter::InertiaScale => self.inertia_scale.as_ref(),
            Parameter::PayloadKg => self.payload_kg.as_ref(),
            Parameter::PayloadAtS => self.payload_at_s.as_ref(),
            Parameter::WindSpeed => self.wind_speed_m_s.as_ref(),
            Parameter::WindDirection => self.wind_direction_rad.as_ref(),
            Parameter::TurbulenceW20 => self.turbulence_w20_m_s.as_ref(),
            Parameter::GustAtS => self.gust_at_s.as_ref(),
            Parameter::PushAtS => self.push_at_s.as_ref(),
            Parameter::PushScale => self.push_scale.as_ref(),
            Parameter::StartRoll => self.start_roll_rad.as_ref(),
            Parameter::StartPitch => self.start_pitch_rad.as_ref(),
        }
    }

    /// The parameters drawn, with their distributions.
    pub fn drawn(&self) -> impl Iterator<Item = (Parameter, &Distribution)> + '_ {
        Parameter::ALL
            .into_iter()
            .filter_map(|p| self.distribution(p).map(|d| (p, d)))
    }

    /// One phrase per drawn parameter, e.g. "mass_scale ~ U(0.8, 1.2)".
    pub fn describe(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .drawn()
            .map(|(p, d)| format!("{} ~ {}", p.key(), d.describe()))
            .collect();
        if self.noise_seed == NoiseSeed::PerSample {
            out.push("noise_seed per sample".to_string());
        }
        out
    }

    /// The distributions, what each needs of the scenario, and the
    /// scenario at every end of every range.
    pub(super) fn validate(&self, scenario: &Scenario) -> Result<(), Invalid> {
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return invalid(
                "samples",
                format!("must be 1..={MAX_SAMPLES}, got {}", self.samples),
            );
        }
        for (p, d) in self.drawn() {
            d.validate().map_err(|e| e.within(p.key()))?;
            let [low, high] = d.support();
            let (min, inclusive, max) = p.domain();
            let below = if inclusive { low < min } else { low <= min };
            if below || high >= max {
                let open = if inclusive { "[" } else { "(" };
                return invalid(
                    p.key(),
                    format!(
                        "draws from [{low}, {high}], which leaves {open}{min}, {max}): narrow the distribution"
                    ),
                );
            }
        }
        self.validate_needs(scenario)?;
        // Each end of each range, the other draws at the middle of theirs
        // (a payload's time needs its mass to mean anything).
        let mut middle = Draw::default();
        for (p, d) in self.drawn() {
            let [low, high] = d.support();
            middle.set(p, low + (high - low) / 2.0);
        }
        for (p, d) in self.drawn() {
            for end in d.support() {
                let mut draw = middle;
                draw.set(p, end);
                if let Err(e) = draw.apply(scenario).validate() {
                    return invalid(
                        p.key(),
                        format!("at {end} the scenario is invalid: {}: {}", e.key, e.message),
                    );
                }
            }
        }
        Ok(())
    }

    fn validate_needs(&self, scenario: &Scenario) -> Result<(), Invalid> {
        let pairs = [
            (Parameter::PayloadKg, Parameter::PayloadAtS),
            (Parameter::PayloadAtS, Parameter::PayloadKg),
        ];
        for (p, needs) in pairs {
            if self.distribution(p).is_some() && self.distribution(needs).is_none() {
                return invalid(p.key(), format!("needs {} as well", needs.key()));
            }
        }
        let has_start = scenario.experiments.iter().any(|e| e.start.is_some());
        let needs = [
            (
                Parameter::GustAtS,
                !scenario.wind.gusts.is_empty(),
                "a gust in [[wind.gusts]]",
            ),
            (
                Parameter::PushAtS,
                !scenario.pushes.is_empty(),
                "a push in [[pushes]]",
            ),
            (
                Parameter::PushScale,
                !scenario.pushes.is_empty(),
                "a push in [[pushes]]",
            ),
            (
                Parameter::StartRoll,
                has_start,
                "an experiment with a `start`",
            ),
            (
                Parameter::StartPitch,
                has_start,
                "an experiment with a `start`",
            ),
        ];
        for (p, present, what) in needs {
            if self.distribution(p).is_some() && !present {
                return invalid(
                    p.key(),
                    format!("moves or scales {what}, and the scenario has none"),
                );
            }
        }
        Ok(())
    }
}

/// One sample's values: `None` for what the sweep does not draw.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Draw {
    values: [Option<f64>; Parameter::ALL.len()],
    /// The sensors' and the turbulence's seed; `None`: the scenario's.
    pub noise_seed: Option<u64>,
}

impl Draw {
    pub fn get(&self, p: Parameter) -> Option<f64> {
        self.values[p as usize]
    }

    pub fn set(&mut self, p: Parameter, value: f64) {
        self.values[p as usize] = Some(value);
    }

    /// The scenario this sample flies, without `[sweep]`: each drawn value
    /// replaces what the scenario says of it (docs/robustness.md, 'Sweeps').
    pub fn apply(&self, scenario: &Scenario) -> Scenario {
        let mut s = scenario.clone();
        s.sweep = None;
        let m = &mut s.mismatch;
        if let Some(v) = self.get(Parameter::MassScale) {
            (m.mass_scale, m.mass_kg) = (Some(v), None);
        }
        if let Some(v) = self.get(Parameter::InertiaScale) {
            (m.inertia_scale, m.inertia_kg_m2) = (Some([v; 3]), None);
        }
        if let (Some(mass_kg), Some(at_s)) = (
            self.get(Parameter::PayloadKg),
            self.get(Parameter::PayloadAtS),
        ) {
            m.payloads.push(Payload {
                at_s,
                mass_kg,
                inertia_kg_m2: [0.0; 3],
            });
        }
        self.apply_wind(&mut s);
        self.apply_pushes(&mut s);
        for exp in &mut s.experiments {
            if let Some(start) = &mut exp.start {
                if let Some(roll) = self.get(Parameter::StartRoll) {
                    start.attitude_rad[0] = roll;
                }
                if let Some(pitch) = self.get(Parameter::StartPitch) {
                    start.attitude_rad[1] = pitch;
                }
            }
        }
        if let Some(seed) = self.noise_seed {
            s.sensors.seed = seed;
            if let Some(t) = &mut s.wind.turbulence {
                t.seed = seed;
            }
        }
        s
    }

    fn apply_wind(&self, s: &mut Scenario) {
        let w = &mut s.wind;
        let [x, y, _] = w.mean_m_s;
        let speed = self.get(Parameter::WindSpeed).unwrap_or(x.hypot(y));
        let direction = self
            .get(Parameter::WindDirection)
            .unwrap_or(if x == 0.0 && y == 0.0 {
                0.0
            } else {
                y.atan2(x)
            });
        if self.get(Parameter::WindSpeed).is_some() || self.get(Parameter::WindDirection).is_some()
        {
            w.mean_m_s[0] = speed * direction.cos();
            w.mean_m_s[1] = speed * direction.sin();
        }
        if let Some(w20) = self.get(Parameter::TurbulenceW20) {
            let t = w.turbulence.get_or_insert(Turbulence {
                intensity: None,
                w20_m_s: None,
                altitude_m: None,
                seed: 1,
            });
            (t.intensity, t.w20_m_s) = (None, Some(w20));
        }
        if let (Some(at), Some(first)) = (self.get(Parameter::GustAtS), w.gusts.first()) {
            let shift = at - first.at_s;
            for g in &mut w.gusts {
                g.at_s += shift;
            }
        }
    }

    fn apply_pushes(&self, s: &mut Scenario) {
        if let (Some(at), Some(first)) = (self.get(Parameter::PushAtS), s.pushes.first()) {
            let shift = at - first.at_s;
            for p in &mut s.pushes {
                p.at_s += shift;
            }
        }
        if let Some(k) = self.get(Parameter::PushScale) {
            for p in &mut s.pushes {
                p.force_n = p.force_n.map(|f| f * k);
                p.torque_nm = p.torque_nm.map(|t| t * k);
            }
        }
    }
}
