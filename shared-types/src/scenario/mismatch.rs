//! `[mismatch]`: the vehicle the plant flies instead of `[vehicle]`
//! (docs/robustness.md, 'Model mismatch'). The controllers, the estimator and
//! the position loop keep `[vehicle]`; only the plant flies these values,
//! each a scale of the nominal one or an absolute value, and the payloads
//! added at their times.

use super::error::{Invalid, invalid};
use super::limits::MAX_EVENTS;
use super::wind::{positive, time};
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    pub mass_scale: Option<f64>,
    pub mass_kg: Option<f64>,
    pub inertia_scale: Option<[f64; 3]>,
    pub inertia_kg_m2: Option<[f64; 3]>,
    pub arm_length_scale: Option<f64>,
    pub arm_length_m: Option<f64>,
    pub kf_scale: Option<f64>,
    pub kf_n_per_rpm2: Option<f64>,
    pub km_scale: Option<f64>,
    pub km_nm_per_rpm2: Option<f64>,
    pub payloads: Vec<Payload>,
}

/// Mass (and inertia) added to the plant's vehicle from `at_s` on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    pub at_s: f64,
    pub mass_kg: f64,
    /// Added to the vehicle's `[Ixx, Iyy, Izz]`, kg·m².
    #[serde(default)]
    pub inertia_kg_m2: [f64; 3],
}

/// The mismatched quantities: scale key, absolute key (the `[vehicle]` key).
const QUANTITIES: [(&str, &str); 5] = [
    ("mass_scale", "mass_kg"),
    ("inertia_scale", "inertia_kg_m2"),
    ("arm_length_scale", "arm_length_m"),
    ("kf_scale", "kf_n_per_rpm2"),
    ("km_scale", "km_nm_per_rpm2"),
];

fn pick(scale: Option<f64>, value: Option<f64>, nominal: f64) -> f64 {
    value.unwrap_or(nominal * scale.unwrap_or(1.0))
}

impl Mismatch {
    /// The vehicle the plant flies before any payload.
    pub fn apply(&self, nominal: &VehicleParams) -> VehicleParams {
        let inertia = self.inertia_kg_m2.unwrap_or_else(|| {
            let scale = self.inertia_scale.unwrap_or([1.0; 3]);
            std::array::from_fn(|i| nominal.inertia_kg_m2[i] * scale[i])
        });
        VehicleParams {
            mass_kg: pick(self.mass_scale, self.mass_kg, nominal.mass_kg),
            inertia_kg_m2: inertia,
            arm_length_m: pick(
                self.arm_length_scale,
                self.arm_length_m,
                nominal.arm_length_m,
            ),
            kf_n_per_rpm2: pick(self.kf_scale, self.kf_n_per_rpm2, nominal.kf_n_per_rpm2),
            km_nm_per_rpm2: pick(self.km_scale, self.km_nm_per_rpm2, nominal.km_nm_per_rpm2),
            ..nominal.clone()
        }
    }

    /// The vehicle the plant flies at time `t`: [`Mismatch::apply`] with
    /// every payload from `at_s <= t` on board.
    pub fn vehicle_at(&self, nominal: &VehicleParams, t: f64) -> VehicleParams {
        let mut v = self.apply(nominal);
        for p in self.payloads.iter().filter(|p| p.at_s <= t) {
            v.mass_kg += p.mass_kg;
            for (i, extra) in v.inertia_kg_m2.iter_mut().zip(p.inertia_kg_m2) {
                *i += extra;
            }
        }
        v
    }

    /// Whether `(scale set, absolute set)` for each of [`QUANTITIES`].
    fn set(&self) -> [(bool, bool); 5] {
        [
            (self.mass_scale.is_some(), self.mass_kg.is_some()),
            (self.inertia_scale.is_some(), self.inertia_kg_m2.is_some()),
            (self.arm_length_scale.is_some(), self.arm_length_m.is_some()),
            (self.kf_scale.is_some(), self.kf_n_per_rpm2.is_some()),
            (self.km_scale.is_some(), self.km_nm_per_rpm2.is_some()),
        ]
    }

    /// The key that set the `[vehicle]` field `field`, if any did.
    fn key_of(&self, field: &str) -> Option<&'static str> {
        let (i, _) = QUANTITIES.iter().enumerate().find(|(_, q)| q.1 == field)?;
        match self.set()[i] {
            (_, true) => Some(QUANTITIES[i].1),
            (true, false) => Some(QUANTITIES[i].0),
            (false, false) => None,
        }
    }

    /// Checked against the nominal vehicle (itself valid): one key per
    /// quantity, scales > 0, a plant vehicle that is physical and can hover,
    /// with and without each payload.
    pub fn validate(&self, nominal: &VehicleParams) -> Result<(), Invalid> {
        for ((scale, value), set) in QUANTITIES.iter().zip(self.set()) {
            if set == (true, true) {
                return invalid(value, format!("set {scale} or {value}, not both"));
            }
        }
        let scales = [
            ("mass_scale", self.mass_scale),
            ("arm_length_scale", self.arm_length_scale),
            ("kf_scale", self.kf_scale),
            ("km_scale", self.km_scale),
        ];
        for (key, s) in scales {
            if let Some(s) = s {
                positive(key, s)?;
            }
        }
        if let Some(s) = self.inertia_scale
            && s.iter().any(|v| !(v.is_finite() && *v > 0.0))
        {
            return invalid(
                "inertia_scale",
                format!("each scale must be > 0, got {s:?}"),
            );
        }
        self.apply(nominal).validate().map_err(|(field, why)| {
            // Cannot hover: the mass or the thrust constant did it.
            let key = self
                .key_of(field)
                .or_else(|| self.key_of("mass_kg"))
                .or_else(|| self.key_of("kf_n_per_rpm2"))
                .unwrap_or("");
            Invalid::new(key, format!("the plant's vehicle: {why}"))
        })?;
        self.validate_payloads(nominal)
    }

    fn validate_payloads(&self, nominal: &VehicleParams) -> Result<(), Invalid> {
        if self.payloads.len() > MAX_EVENTS {
            return invalid(
                "payloads",
                format!("{} payloads; at most {MAX_EVENTS}", self.payloads.len()),
            );
        }
        for (i, p) in self.payloads.iter().enumerate() {
            validate_payload(p)
                .and_then(|()| can_hover(&self.vehicle_at(nominal, p.at_s)))
                .map_err(|e| e.within(&format!("payloads[{i}]")))?;
        }
        Ok(())
    }
}

fn validate_payload(p: &Payload) -> Result<(), Invalid> {
    time("at_s", p.at_s)?;
    if !(p.mass_kg.is_finite() && p.mass_kg >= 0.0) {
        return invalid(
            "mass_kg",
            format!("must be a mass >= 0 kg, got {}", p.mass_kg),
        );
    }
    if p.inertia_kg_m2
        .iter()
        .any(|v| !(v.is_finite() && *v >= 0.0))
    {
        return invalid(
            "inertia_kg_m2",
            format!("each moment must be >= 0, got {:?}", p.inertia_kg_m2),
        );
    }
    Ok(())
}

fn can_hover(v: &VehicleParams) -> Result<(), Invalid> {
    if v.max_thrust_n() <= v.weight_n() {
        return invalid(
            "mass_kg",
            format!(
                "with this payload the rotors cannot lift the vehicle: max thrust {:.2} N <= weight {:.2} N",
                v.max_thrust_n(),
                v.weight_n()
            ),
        );
    }
    Ok(())
}
