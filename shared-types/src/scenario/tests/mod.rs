//! The scenario checks seen from the file: each test writes a scenario and
//! asserts what `Scenario::parse` answers, key and line.

use super::*;

mod bounds;
mod disturbances;
mod experiment_overrides;
mod flights;
mod offset_free;
mod parameters;
mod parse;
mod prediction;
mod rotor_limits;
mod sections;
mod sweep;
mod warnings;

pub(super) const MINIMAL: &str = r#"
name = "minimal"

[[experiments]]
name = "track"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc", "nmpc"]
"#;

pub(super) fn refused(src: &str) -> ScenarioError {
    match Scenario::parse(src) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e,
    }
}
