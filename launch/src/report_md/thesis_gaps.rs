//! The gaps to the thesis larger than twice, each with what tests its cause.

use super::{label, table_head, table_row};
use quadmpc_metrics::findings::thesis_gaps::{GAP_FACTOR, Quantity, ThesisGap};
use quadmpc_metrics::format::num;
use std::fmt::Write as _;

pub(super) fn section(s: &mut String, gaps: &[ThesisGap]) {
    if gaps.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "### Gaps to the thesis beyond {}×\n\n\
         Our figures at the thesis's attitude settings that differ from its own by more than {}× \
         either way (overshoots closer than 1 percentage point, settling times closer than one \
         sample and efforts that cancel to about 0 left out). \"Tested by\" is what the run flew \
         or measured otherwise, and whether that brings the figure within {}× of the thesis: \
         where nothing does, the gap is unexplained.\n",
        num(GAP_FACTOR),
        num(GAP_FACTOR),
        num(GAP_FACTOR)
    );
    table_head(
        s,
        &[
            "flight",
            "quantity",
            "ours",
            "thesis",
            "×",
            "tested by",
            "verdict",
        ],
    );
    for g in gaps {
        let tests: Vec<String> = g
            .tests
            .iter()
            .map(|t| {
                format!(
                    "{} (`{}`): {}{}",
                    t.varies,
                    t.flight,
                    shown(t.value),
                    if t.closes {
                        ", within"
                    } else {
                        ", still beyond"
                    }
                )
            })
            .collect();
        table_row(
            s,
            &[
                format!("`{}` ({})", g.flight, label(g.controller.name())),
                quantity(g.quantity),
                shown(g.ours),
                num(g.thesis),
                if g.factor.is_finite() {
                    num(g.factor)
                } else {
                    "∞".into()
                },
                if tests.is_empty() {
                    "nothing in this run".into()
                } else {
                    tests.join("; ")
                },
                if g.explained() {
                    "a tested setting closes it".into()
                } else {
                    "**unexplained**".into()
                },
            ],
        );
    }
    s.push('\n');
}

fn shown(v: Option<f64>) -> String {
    v.map_or("never".into(), num)
}

fn quantity(q: Quantity) -> String {
    const AXES: [&str; 3] = ["φ", "θ", "ψ"];
    match q {
        Quantity::Overshoot(a) => format!("overshoot {} (%)", AXES[a]),
        Quantity::Settling(a) => format!("settling {} (s)", AXES[a]),
        Quantity::Effort(i) => format!("signed \\|∫U{} dt\\| (N·m·s)", i + 2),
    }
}
