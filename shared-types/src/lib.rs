//! Everything two parts of quadmpc must agree on, defined once: the fixed-layout
//! messages of the control loop, the iceoryx2 service settings, the vehicle
//! parameter set, the scenario schema, and the schemas of the run directory.
//!
//! Conventions (see `docs/conventions.md`): world frame z up, body frame x
//! forward / y left / z up, ZYX Euler angles (roll φ about x, pitch θ about y,
//! yaw ψ about z), SI units throughout.

pub mod api;
pub mod frames;
pub mod graph;
pub mod messages;
pub mod outputs;
pub mod scenario;
pub mod services;
pub mod sweep;
pub mod thesis;
pub mod vehicle;

pub use messages::*;
pub use vehicle::VehicleParams;

/// The attitude controllers a scenario can name, with the stable numeric id the
/// messages carry. Id 0 is the permanent fallback controller inside the plant.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum ControllerKind {
    #[serde(rename = "fallback-pd")]
    FallbackPd,
    #[serde(rename = "lmpc")]
    Lmpc,
    #[serde(rename = "fbl-lmpc")]
    FblLmpc,
    #[serde(rename = "nmpc")]
    Nmpc,
    /// FBL+LMPC on the online parameter estimate (docs/thesis.md,
    /// 'Adaptive FBL+LMPC').
    #[serde(rename = "adaptive-fbl-lmpc")]
    AdaptiveFblLmpc,
}

impl ControllerKind {
    /// Every MPC a flight can fly or be swapped to.
    pub const MPC: [ControllerKind; 4] =
        [Self::Lmpc, Self::FblLmpc, Self::Nmpc, Self::AdaptiveFblLmpc];
    /// The thesis's three MPCs: what its tables and findings compare.
    pub const THESIS: [ControllerKind; 3] = [Self::Lmpc, Self::FblLmpc, Self::Nmpc];
    /// Every controller, in order of declaration (the id a message carries).
    pub const ALL: [ControllerKind; 5] = [
        Self::FallbackPd,
        Self::Lmpc,
        Self::FblLmpc,
        Self::Nmpc,
        Self::AdaptiveFblLmpc,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::FallbackPd => "fallback-pd",
            Self::Lmpc => "lmpc",
            Self::FblLmpc => "fbl-lmpc",
            Self::Nmpc => "nmpc",
            Self::AdaptiveFblLmpc => "adaptive-fbl-lmpc",
        }
    }

    /// The kind a message carries as `u32` (order of declaration).
    pub fn from_u32(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| *k as u32 == v)
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The MPCs' names, comma-separated, for messages that list them.
    pub fn mpc_names() -> String {
        Self::MPC.map(Self::name).join(", ")
    }

    /// Human-readable name as the thesis writes it, for tables.
    pub fn label(self) -> &'static str {
        match self {
            Self::FallbackPd => "fallback PD",
            Self::Lmpc => "LMPC",
            Self::FblLmpc => "FBL+LMPC",
            Self::Nmpc => "NMPC",
            Self::AdaptiveFblLmpc => "adaptive FBL+LMPC",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| {
            format!(
                "unknown controller '{s}' (expected one of: {}, fallback-pd)",
                Self::mpc_names()
            )
        })
    }
}
