//! The IPC hop of `quadmpc bench` against the `quadmpc ipc-echo` process:
//! timed, and nothing left in shared memory, also when the echo fails.

use quadmpc_services::{hop, namespace};
use std::process::Command;

#[test]
fn hops_are_timed_against_the_echo_subcommand_and_leave_nothing_behind() {
    let ns = format!("q{}rhoptest", std::process::id());
    let hops = hop::measure(&ns, 300, |ns| {
        Ok(Command::new(env!("CARGO_BIN_EXE_quadmpc"))
            .args(["ipc-echo", "--namespace", ns])
            .spawn()?)
    })
    .unwrap();
    assert_eq!(hops.len(), 300);
    // A hop between two processes takes at least a wake-up: never 0, and
    // well under the 20 s the echo is given to start.
    assert!(hops.iter().all(|h| h.is_finite() && *h > 0.0 && *h < 1e6));
    assert!(namespace::leftovers(&ns).is_empty());
}

#[test]
fn an_echo_that_never_answers_is_an_error_and_leaves_nothing_behind() {
    let ns = format!("q{}rhopfail", std::process::id());
    let err = hop::measure(&ns, 10, |_| Ok(Command::new("true").spawn()?)).unwrap_err();
    assert!(
        err.to_string().contains("before answering"),
        "unexpected error: {err:#}"
    );
    assert!(namespace::leftovers(&ns).is_empty());
}
