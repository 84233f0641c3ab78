//! The quadmpc launcher library: everything behind the `quadmpc` command.

/// `println!` for what the commands tell the user: a closed stdout
/// (`quadmpc run … | head -1`) is not an error, and must not panic a run
/// whose files are still to be written.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

pub mod bench;
pub mod flight;
pub mod graph;
pub mod placement;
pub mod recorder;
pub mod report;
pub mod report_md;
pub mod run;
pub mod scenario_file;
pub mod serve;
pub mod sim;
pub mod sweep;
