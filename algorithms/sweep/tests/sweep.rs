//! A sweep's samples and statistics do not depend on how it is split:
//! shards of any size flown in any order give the rows and the summary of
//! the whole sweep; a sample's scenario is a plain scenario that reads back
//! as itself.

use quadmpc_sweep::{Sample, SummaryContext, fly_samples, summarize};
use shared_types::scenario::{Scenario, SweepSettings};
use shared_types::sweep::{SweepRow, SweepSummary};
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

const SCENARIO: &str = r#"
name = "sweep-test"
[vehicle]
drag_force_n_s_m = [0.25, 0.25, 0.1]
[plant]
model = "full"
[sensors]
attitude_sigma_rad = 0.002
[estimator]
mode = "truth"
[reference]
duration_s = 6.0
[wind]
gusts = [{ at_s = 3.0, peak_m_s = [3.0, 0.0, 0.0], rise_s = 0.5 }]
[sweep]
mass_scale = { uniform = [0.9, 1.1] }
wind_speed_m_s = { normal = [3.0, 0.8] }
gust_at_s = { uniform = [2.5, 4.0] }
[[experiments]]
name = "gusty"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc", "fbl-lmpc"]
"#;

fn scenario() -> (Scenario, SweepSettings) {
    let s = Scenario::parse(SCENARIO).expect("a valid scenario");
    let settings = s.sweep.clone().expect("has [sweep]");
    (s, settings)
}

fn fly(samples: &[u32], jobs: usize) -> Vec<SweepRow> {
    let (s, settings) = scenario();
    let rows = Mutex::new(Vec::new());
    fly_samples(
        &s,
        &settings,
        9,
        samples,
        jobs,
        &AtomicBool::new(false),
        |_, r| {
            rows.lock().unwrap().extend(r);
            Ok(())
        },
    )
    .expect("the sweep flies");
    let mut rows = rows.into_inner().unwrap();
    rows.sort_by_key(|r| r.sample);
    rows
}

fn summary(rows: &[SweepRow]) -> SweepSummary {
    let s = summarize(
        rows,
        SummaryContext {
            scenario: "sweep-test".into(),
            seed: 9,
            samples: 6,
            shard: None,
            complete: true,
            mode: "in-process".into(),
            random: true,
            draws: Vec::new(),
            wall_s: 0.0,
        },
    );
    s.without_timings()
}

#[test]
fn shards_flown_in_any_order_give_the_rows_and_summary_of_the_whole_sweep() {
    let whole = fly(&[0, 1, 2, 3, 4, 5], 2);
    assert_eq!(whole.len(), 12, "6 samples × 2 controllers");
    let mut sharded: Vec<SweepRow> = [[2, 5], [4, 1], [0, 3]]
        .iter()
        .flat_map(|shard| fly(shard, 1))
        .collect();
    sharded.sort_by_key(|r| r.sample);
    let clean = |rows: Vec<SweepRow>| {
        rows.into_iter()
            .map(SweepRow::without_timings)
            .collect::<Vec<_>>()
    };
    assert_eq!(summary(&whole), summary(&sharded));
    assert_eq!(clean(whole.clone()), clean(sharded));
    let masses: Vec<f64> = whole.iter().filter_map(|r| r.mass_scale).collect();
    assert!(
        masses.windows(2).any(|w| w[0] != w[1]),
        "the draws vary: {masses:?}"
    );
    // Paired: both controllers of a sample flew the same draws and noise.
    for pair in whole.chunks(2) {
        assert_eq!(pair[0].sample, pair[1].sample);
        assert_eq!(
            (pair[0].mass_scale, pair[0].noise_seed),
            (pair[1].mass_scale, pair[1].noise_seed)
        );
        assert_ne!(pair[0].controller, pair[1].controller);
    }
}

#[test]
fn a_samples_scenario_reads_back_as_itself_and_carries_its_draws() {
    let (s, settings) = scenario();
    for i in [0, 7, 123] {
        let sample = Sample::new(&s, &settings, 9, i).expect("valid draws");
        let text = toml::to_string(&sample.scenario).expect("serialises");
        let back = Scenario::parse(&text).expect("the resolved scenario is valid");
        assert_eq!(back, sample.scenario, "sample {i}:\n{text}");
        assert!(back.sweep.is_none(), "a sample's scenario is not a sweep");
        let gust = back.wind.gusts[0].at_s;
        assert!((2.5..=4.0).contains(&gust), "gust at {gust}");
        assert_eq!(
            back.mismatch.mass_scale,
            sample
                .draw
                .get(shared_types::scenario::Parameter::MassScale)
        );
        assert_ne!(
            back.sensors.seed, s.sensors.seed,
            "each sample seeds its own noise"
        );
    }
}

#[test]
fn every_shipped_scenario_reads_back_from_its_toml() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let s = Scenario::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let text = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::parse(&text).unwrap(), s, "{}", path.display());
    }
}
