//! Reading the file: what toml refuses, and locating what the checks refuse.

use super::super::*;
use super::MINIMAL;
use super::refused;

#[test]
fn unknown_key_names_key_and_line() {
    let src = MINIMAL.replace(
        "kind = \"tracking\"",
        "kind = \"tracking\"\ncolour = \"red\"",
    );
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("colour"), "{e}");
}

#[test]
fn impossible_values_name_key_and_line() {
    let src = format!("{MINIMAL}\n[vehicle]\nmass_kg = -1.0\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "vehicle.mass_kg");
    assert_eq!(e.line, Some(11), "{e}");

    let src = format!("{MINIMAL}\n[controllers.lmpc]\nnp = 3\nnc = 5\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "controllers.lmpc.nc");
    assert_eq!(e.line, Some(12), "{e}");

    let src = format!("{MINIMAL}\n[controllers.nmpc]\nts_s = 0.0125\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "controllers.nmpc.ts_s");
    assert!(e.message.contains("multiple"), "{e}");
}

#[test]
fn wrong_type_is_reported_with_line() {
    let src = format!("{MINIMAL}\n[plant]\nstep_s = \"fast\"\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.line, Some(11), "{e}");
    assert!(e.key.contains("step_s"), "{e}");
}

#[test]
fn a_missing_field_names_its_table_and_the_field() {
    let src = MINIMAL.replace("kind = \"tracking\"\n", "");
    assert_ne!(src, MINIMAL);
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "experiments.kind", "{e}");
    let header = src
        .lines()
        .position(|l| l.trim() == "[[experiments]]")
        .unwrap()
        + 1;
    assert_eq!(e.line, Some(header), "{e}");
}

#[test]
fn a_file_larger_than_the_cap_is_refused_before_parsing() {
    let src = format!("{MINIMAL}#{}\n", "x".repeat(MAX_SCENARIO_BYTES));
    let e = refused(&src);
    assert_eq!(e.key, "(file)", "{e}");
    assert!(e.message.contains("MiB"), "{e}");
}
