//! The quadmpc launcher library: everything behind the `quadmpc` command.

pub mod bench;
pub mod flight;
pub mod graph;
pub mod recorder;
pub mod report;
pub mod report_md;
pub mod run;
pub mod scenario_file;
pub mod serve;
pub mod sim;
