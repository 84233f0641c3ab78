//! Property tests: the scenario parser and the message validators never panic
//! on hostile input, and every rejection names a key and a real line.

use proptest::prelude::*;
use shared_types::scenario::Scenario;
use shared_types::{ActuatorCommand, Finite, StateEstimate};

const THESIS: &str = include_str!("../../scenarios/thesis.toml");

/// Values that stress the parser and the validator alike.
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-1.0".to_string()),
        Just("0".to_string()),
        Just("\"text\"".to_string()),
        Just("[]".to_string()),
        Just("{}".to_string()),
        Just("true".to_string()),
        Just("1e308".to_string()),
        Just("[1.0, \"a\"]".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        "[a-z_]{1,12}".prop_map(|s| format!("\"{s}\"")),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    DeleteLine(usize),
    ReplaceValue(usize, String),
    InsertKey(usize, String, String),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DeleteLine),
        (any::<usize>(), hostile_value()).prop_map(|(l, v)| Mutation::ReplaceValue(l, v)),
        (any::<usize>(), "[a-z_]{1,10}", hostile_value())
            .prop_map(|(l, k, v)| Mutation::InsertKey(l, k, v)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(src: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = src.lines().map(str::to_string).collect();
    let n = lines.len();
    if n == 0 {
        return format!("{src}\n");
    }
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i % n);
        }
        Mutation::ReplaceValue(i, v) => {
            let i = i % n;
            if let Some((key, _)) = lines[i].split_once('=') {
                lines[i] = format!("{key}= {v}");
            }
        }
        Mutation::InsertKey(i, k, v) => lines.insert(i % n, format!("{k} = {v}")),
        Mutation::Truncate(i) => return src.chars().take(i % src.len().max(1)).collect(),
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_parse_or_fail_with_key_and_line(muts in prop::collection::vec(mutation(), 1..4)) {
        let mut src = THESIS.to_string();
        for m in &muts {
            src = apply(&src, m);
        }
        match Scenario::parse(&src) {
            Ok(s) => {
                // Whatever is accepted must be flyable: validated and non-empty.
                prop_assert!(s.validate().is_ok());
                for f in s.flights() {
                    prop_assert!(f.ts_s() > 0.0 && f.flying().nc <= f.flying().np && f.ticks() > 0);
                }
            }
            Err(e) => {
                prop_assert!(!e.key.is_empty(), "error without a key: {e}");
                prop_assert!(!e.message.is_empty());
                if let Some(line) = e.line {
                    prop_assert!(line >= 1 && line <= src.lines().count() + 1, "line {line} out of range: {e}");
                }
            }
        }
    }

    #[test]
    fn finite_check_finds_any_non_finite_number(u in prop::array::uniform4(any::<f64>()), t in any::<f64>()) {
        let mut cmd = ActuatorCommand { u, ..Default::default() };
        cmd.stamp.sim_time_s = t;
        let bad = u.iter().any(|v| !v.is_finite()) || !t.is_finite();
        prop_assert_eq!(cmd.first_non_finite().is_some(), bad);
        let est = StateEstimate { applied: u, ..Default::default() };
        prop_assert_eq!(est.first_non_finite().is_some(), u.iter().any(|v| !v.is_finite()));
    }
}

#[test]
fn the_thesis_scenario_is_valid() {
    let s = Scenario::parse(THESIS).expect("thesis.toml must parse");
    assert!(!s.flights().is_empty());
}
