//! What `quadmpc sweep` writes (docs/robustness.md, 'Sweeps'): `rows.csv`,
//! one [`SweepRow`] per (sample, case, controller), and `summary.json`, a
//! [`SweepSummary`] computed from the rows alone, so a merge of shards
//! recomputes it exactly.

use serde::{Deserialize, Serialize};

/// Schema tag of `summary.json`.
pub const SUMMARY_SCHEMA: &str = "quadmpc.sweep/1";

/// One flight of a sweep. The drawn values are empty when the sweep does
/// not draw them; everything from `failed` on is the flight's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Sample index i: its draws depend on (sweep seed, i, purpose) only.
    pub sample: u32,
    /// The flight's name without its controller: what the flights of a
    /// pair share.
    pub case: String,
    pub controller: String,
    pub mass_scale: Option<f64>,
    pub inertia_scale: Option<f64>,
    pub payload_kg: Option<f64>,
    pub payload_at_s: Option<f64>,
    pub wind_speed_m_s: Option<f64>,
    pub wind_direction_rad: Option<f64>,
    pub turbulence_w20_m_s: Option<f64>,
    pub gust_at_s: Option<f64>,
    pub push_at_s: Option<f64>,
    pub push_scale: Option<f64>,
    pub start_roll_rad: Option<f64>,
    pub start_pitch_rad: Option<f64>,
    /// Seed of the sensors' noise and of the turbulence.
    pub noise_seed: u64,
    /// Diverged, left the envelope or touched the ground after take-off.
    pub failed: bool,
    pub failure: String,
    /// Tracking: 3-D position error from the path's start on, m; attitude
    /// tests: the norm of the roll, pitch, yaw error, rad.
    pub rmse: f64,
    pub max_err: f64,
    /// "m" or "rad".
    pub unit: String,
    pub max_tilt_rad: f64,
    /// Largest share, over U2..U4, of ticks with the delivered torque at its limit.
    pub torque_sat_frac: f64,
    /// Share of ticks with some rotor at 0 rpm or at its top speed.
    pub rotor_sat_frac: f64,
    /// The attitude controller's compute per tick, µs (timing: not
    /// reproducible).
    pub solve_p50_us: f64,
    pub solve_p99_us: f64,
    pub solve_max_us: f64,
    /// In-process: ticks whose attitude-controller compute exceeded the
    /// sample time (a real-time loop would have missed them); through the
    /// process graph: the plant's count.
    pub missed_ticks: u64,
    pub wall_s: f64,
}

impl SweepRow {
    /// The row without what depends on the machine's speed (compute, missed
    /// ticks, wall time): what any split of a sweep reproduces exactly.
    pub fn without_timings(self) -> Self {
        Self {
            solve_p50_us: 0.0,
            solve_p99_us: 0.0,
            solve_max_us: 0.0,
            missed_ticks: 0,
            wall_s: 0.0,
            ..self
        }
    }
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    pub schema: String,
    pub scenario: String,
    pub seed: u64,
    /// Samples asked for (0..samples, before sharding).
    pub samples: u32,
    /// Samples whose every flight is in the rows.
    pub samples_flown: u32,
    /// The shard these rows are (`None`: all shards, or a merge).
    pub shard: Option<Shard>,
    /// Every sample asked for (of this shard) was flown; false after Ctrl-C.
    pub complete: bool,
    /// "in-process" or "graph".
    pub mode: String,
    /// The draws change the flights. When false every sample is the same
    /// flight, and comparisons use `practical_threshold_pct` instead of a test.
    pub random: bool,
    /// A difference of the means of at least this share of the larger, %,
    /// is called a difference in a deterministic sweep; in a random one a
    /// significant difference below it is said to be small.
    pub practical_threshold_pct: f64,
    /// What was drawn, one phrase per parameter, e.g. "mass_scale ~ U(0.8, 1.2)".
    pub draws: Vec<String>,
    pub cases: Vec<CaseSummary>,
    /// Every comparison made, Holm-corrected together.
    pub comparisons: Vec<Comparison>,
    /// The worst and best sample of each (case, controller) by RMSE.
    pub extremes: Vec<Extreme>,
    /// Wall time of the sweep (a merge: the sum over its shards), s.
    pub wall_s: f64,
}

impl SweepSummary {
    /// The summary without what depends on the machine's speed, as
    /// [`SweepRow::without_timings`].
    pub fn without_timings(mut self) -> Self {
        self.wall_s = 0.0;
        for c in self.cases.iter_mut().flat_map(|c| c.controllers.iter_mut()) {
            (
                c.solve_p50_us,
                c.solve_p99_us,
                c.solve_max_us,
                c.missed_ticks,
            ) = (0.0, 0.0, 0.0, 0);
        }
        self
    }
}

/// Shard `index` of `count`: the samples with i mod count = index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

/// The flights of one case: every controller on the same draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    pub case: String,
    /// "m" or "rad".
    pub unit: String,
    pub controllers: Vec<ControllerSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerSummary {
    pub controller: String,
    /// Samples flown.
    pub n: u32,
    pub failures: u32,
    pub failure_rate: f64,
    /// Wilson score interval of the failure rate, 95 %.
    pub failure_interval: [f64; 2],
    /// Over the flights that did not fail (`None`: all failed).
    pub rmse: Option<Stat>,
    pub max_err: Option<Stat>,
    pub torque_sat_frac: Option<Stat>,
    /// Median over flights of each flight's p50 and p99, and the largest
    /// compute of any tick, µs.
    pub solve_p50_us: f64,
    pub solve_p99_us: f64,
    pub solve_max_us: f64,
    pub missed_ticks: u64,
}

/// A sample statistic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    pub n: u32,
    pub mean: f64,
    /// Sample standard deviation (n − 1); `None` for n < 2.
    pub sd: Option<f64>,
    /// 95 % Student-t interval of the mean; `None` for n < 2.
    pub ci95: Option<[f64; 2]>,
    /// CVaR at α = 0.5: the mean of the worst (largest) half.
    pub cvar50: f64,
    pub min: f64,
    pub max: f64,
}

/// Controller `a` against `b` on one metric of one case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub case: String,
    /// "rmse", "max_err" or "failures".
    pub metric: String,
    pub a: String,
    pub b: String,
    /// Samples compared: both finished (rmse, max_err), or both flown (failures).
    pub n: u32,
    /// Mean of a − b (failures: rate of a − rate of b).
    pub mean_diff: f64,
    /// The difference relative to the larger of the two means, %.
    pub relative_pct: Option<f64>,
    /// 95 % interval of the mean paired difference (unadjusted).
    pub ci95: Option<[f64; 2]>,
    /// The interval at the level Holm's procedure gives this comparison.
    pub ci_holm: Option<[f64; 2]>,
    /// "paired t", "McNemar exact" or "practical threshold".
    pub test: String,
    pub p_value: Option<f64>,
    pub p_holm: Option<f64>,
    /// McNemar: samples where only a failed, and only b.
    pub discordant: Option<[u32; 2]>,
    pub significant: bool,
    /// e.g. "lmpc lower by 0.012 m (3.1 %)" or "no significant difference".
    pub verdict: String,
}

/// A sample worth a second look, with the command that flies it again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Extreme {
    pub case: String,
    pub controller: String,
    /// "worst" or "best".
    pub which: String,
    pub sample: u32,
    pub rmse: f64,
    pub failed: bool,
    /// Relative to the sweep directory.
    pub scenario_file: String,
    pub command: String,
}
