//! The thesis's own figures (Chapter 5), kept in one place so the report and
//! the dashboard set the same numbers beside ours.
//!
//! Caveats that travel with them: the thesis's RMSE and IAE are given in "%"
//! with no stated base; its effort is the signed |∫U dt|, which cancels to ~0
//! for symmetric motions; its attitude tests use Ts 0.1 s, Np 20, Nc 3.

use crate::ControllerKind;

/// Overshoot (%) and 2 % settling time (s) per axis `[roll, pitch, yaw]` for the
/// simultaneous 1 rad step (Tables 5.1–5.3).
pub struct StepFigures {
    pub controller: ControllerKind,
    pub table: &'static str,
    pub overshoot_pct: [f64; 3],
    pub settling_s: [f64; 3],
}

pub const STEP: [StepFigures; 3] = [
    StepFigures {
        controller: ControllerKind::Lmpc,
        table: "5.1",
        overshoot_pct: [54.9, 11.7, 0.0],
        settling_s: [1.87, 2.33, 0.2],
    },
    StepFigures {
        controller: ControllerKind::FblLmpc,
        table: "5.2",
        overshoot_pct: [7.29, 7.29, 7.29],
        settling_s: [0.24, 0.24, 0.24],
    },
    StepFigures {
        controller: ControllerKind::Nmpc,
        table: "5.3",
        overshoot_pct: [4.0, 4.0, 5.0],
        settling_s: [0.26, 0.27, 0.24],
    },
];

/// Signed |∫U dt| for `[U2, U3, U4]` per controller (Table 5.4: step, 5.5: sine).
pub struct EffortFigures {
    pub controller: ControllerKind,
    pub step: [f64; 3],
    pub sine: [f64; 3],
}

pub const EFFORT: [EffortFigures; 3] = [
    EffortFigures {
        controller: ControllerKind::Lmpc,
        step: [0.3071, 0.3339, 5.503e-16],
        sine: [1.391, 1.418, 0.001086],
    },
    EffortFigures {
        controller: ControllerKind::FblLmpc,
        step: [0.4572, 0.4572, 1.73e-14],
        sine: [1.304, 1.329, 0.002483],
    },
    EffortFigures {
        controller: ControllerKind::Nmpc,
        step: [1.827e-13, 1.827e-13, 1.5e-15],
        sine: [0.01314, 0.01314, 0.002676],
    },
];

/// Tracking RMSE "%" (no stated base) per axis `[x, y, z]`
/// (Tables 5.7/5.10/5.13, compared in 5.15–5.17).
pub struct TrackingFigures {
    pub trajectory: &'static str,
    pub controller: ControllerKind,
    pub table: &'static str,
    pub rmse_pct: [f64; 3],
    /// IAE "%" (Tables 5.8/5.11/5.14).
    pub iae_pct: [f64; 3],
}

pub const TRACKING: [TrackingFigures; 9] = [
    TrackingFigures {
        trajectory: "circle",
        controller: ControllerKind::Lmpc,
        table: "5.15",
        rmse_pct: [0.4164, 0.4855, 0.2317],
        iae_pct: [1645.8, 1801.7, 124.1],
    },
    TrackingFigures {
        trajectory: "circle",
        controller: ControllerKind::FblLmpc,
        table: "5.15",
        rmse_pct: [0.2145, 0.2755, 0.1723],
        iae_pct: [847.1750, 879.6616, 75.0850],
    },
    TrackingFigures {
        trajectory: "circle",
        controller: ControllerKind::Nmpc,
        table: "5.15",
        rmse_pct: [0.1911, 0.2705, 0.1549],
        iae_pct: [686.5882, 787.3296, 87.2579],
    },
    TrackingFigures {
        trajectory: "helix",
        controller: ControllerKind::Lmpc,
        table: "5.16",
        rmse_pct: [1.3963, 1.3978, 0.1278],
        iae_pct: [5528.7, 5521.0, 559.5],
    },
    TrackingFigures {
        trajectory: "helix",
        controller: ControllerKind::FblLmpc,
        table: "5.16",
        rmse_pct: [0.7664, 0.6605, 0.0613],
        iae_pct: [3006.8, 2603.8, 266.3],
    },
    TrackingFigures {
        trajectory: "helix",
        controller: ControllerKind::Nmpc,
        table: "5.16",
        rmse_pct: [0.5990, 0.5556, 0.0138],
        iae_pct: [2329.0, 2187.7, 48.3],
    },
    TrackingFigures {
        trajectory: "figure-eight",
        controller: ControllerKind::Lmpc,
        table: "5.17",
        rmse_pct: [2.0951, 1.4084, 0.0854],
        iae_pct: [8297.2, 5562.8, 155.4],
    },
    TrackingFigures {
        trajectory: "figure-eight",
        controller: ControllerKind::FblLmpc,
        table: "5.17",
        rmse_pct: [0.3843, 0.3245, 0.0516],
        iae_pct: [1509.7, 1282.2, 23.5],
    },
    TrackingFigures {
        trajectory: "figure-eight",
        controller: ControllerKind::Nmpc,
        table: "5.17",
        rmse_pct: [0.2957, 0.2793, 0.0418],
        iae_pct: [1153.7, 1103.2, 50.7],
    },
];

pub fn step(controller: ControllerKind) -> Option<&'static StepFigures> {
    STEP.iter().find(|f| f.controller == controller)
}

pub fn effort(controller: ControllerKind) -> Option<&'static EffortFigures> {
    EFFORT.iter().find(|f| f.controller == controller)
}

pub fn tracking(trajectory: &str, controller: ControllerKind) -> Option<&'static TrackingFigures> {
    TRACKING
        .iter()
        .find(|f| f.trajectory == trajectory && f.controller == controller)
}
