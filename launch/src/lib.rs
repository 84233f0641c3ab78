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

/// `n` and the noun, singular for one: "1 flight", "2 flights".
pub fn count(n: usize, noun: &str) -> String {
    // Consonant + y takes -ies ("entry"), vowel + y an s ("key").
    let stem = noun
        .strip_suffix('y')
        .filter(|s| !s.ends_with(['a', 'e', 'i', 'o', 'u']));
    match (n, stem) {
        (1, _) => format!("1 {noun}"),
        (_, Some(stem)) => format!("{n} {stem}ies"),
        _ => format!("{n} {noun}s"),
    }
}

pub mod bench;
pub mod flight;
pub mod graph;
pub mod overrides;
pub mod placement;
pub mod recorder;
pub mod recording;
pub mod replay;
pub mod report;
pub mod report_md;
pub mod run;
pub mod scenario_file;
pub mod serve;
pub mod sim;
pub mod sweep;

#[cfg(test)]
mod tests {
    #[test]
    fn counts_are_singular_for_one() {
        assert_eq!(super::count(1, "flight"), "1 flight");
        assert_eq!(super::count(0, "flight"), "0 flights");
        assert_eq!(super::count(2, "sample"), "2 samples");
        assert_eq!(super::count(3, "entry"), "3 entries");
        assert_eq!(super::count(2, "key"), "2 keys");
    }
}
