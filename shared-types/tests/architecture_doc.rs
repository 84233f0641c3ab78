//! docs/architecture.md draws the process graph of `shared_types::graph`:
//! the diagram and the table between its markers are generated from it, so
//! the picture a newcomer reads first cannot drift from the code.
//! `QUADMPC_BLESS=1 cargo test -p quadmpc-shared-types --test architecture_doc`
//! redraws them after a change of the table.

use shared_types::graph::{LOOP, Node, RECORDED, Wake};
use shared_types::services::{CONTROL, STATUS, Topic};

const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/architecture.md");
const BEGIN: &str = "<!-- generated from shared_types::graph: edit the table, then bless -->\n";
const END: &str = "<!-- end of generated part -->\n";

fn id(n: &Node) -> String {
    n.service.name().replace('-', "_")
}

fn short(t: &Topic) -> &'static str {
    t.name.trim_start_matches("quadmpc/")
}

/// One box per service, one arrow per topic from its writer to each reader
/// (ending in a circle where the reader takes its latest value without
/// waiting), dotted arrows to the launcher for what it records, and arrows
/// from the launcher for what a service reads of it.
fn mermaid() -> String {
    let mut out = String::from("```mermaid\nflowchart LR\n");
    for n in &LOOP {
        let (name, step) = (n.service.name(), n.step);
        out.push_str(&format!("    {}[\"{name}<br/><i>{step}</i>\"]\n", id(n)));
    }
    out.push_str("    launcher[(\"launcher<br/><i>recorder</i>\")]\n");
    for writer in &LOOP {
        for topic in writer.writes {
            for reader in LOOP.iter().filter(|r| r.reads.contains(topic)) {
                let (w, t, r) = (id(writer), short(topic), id(reader));
                out.push_str(&format!("    {w} -- {t} --> {r}\n"));
            }
            for reader in LOOP.iter().filter(|r| r.context.contains(topic)) {
                let (w, t, r) = (id(writer), short(topic), id(reader));
                out.push_str(&format!("    {w} -- {t}, latest --o {r}\n"));
            }
            if RECORDED.contains(topic) {
                let (w, t) = (id(writer), short(topic));
                out.push_str(&format!("    {w} -. {t} .-> launcher\n"));
            }
        }
    }
    for reader in &LOOP {
        let from_launcher = reader
            .reads
            .iter()
            .filter(|t| !LOOP.iter().any(|w| w.writes.contains(t)));
        for topic in from_launcher {
            let (t, r) = (short(topic), id(reader));
            out.push_str(&format!("    launcher -- {t} --> {r}\n"));
        }
    }
    out.push_str("```\n");
    out
}

fn wake(w: Wake) -> &'static str {
    match w {
        Wake::Clock => "its clock",
        Wake::EachSample => "each sample",
        Wake::PairEither => "a pair of one tick, either input",
        Wake::PairFirst => "a pair of one tick, the first input",
    }
}

fn table() -> String {
    let topics = |ts: &[Topic]| {
        ts.iter()
            .map(|t| format!("`{}`", t.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out = String::from(
        "| service | step | reads | latest of | writes | woken by | stage |\n|---|---|---|---|---|---|---|\n",
    );
    for n in &LOOP {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} |\n",
            n.service.name(),
            n.step,
            topics(n.reads),
            topics(n.context),
            topics(n.writes),
            wake(n.wake),
            n.stage
        ));
    }
    out.push_str(
        "\n\"Latest of\": read without waiting, the last sample of the tick or before \
         (it is sent before an input of the same tick, so it is there when that input is).\n",
    );
    out.push_str(&format!(
        "\nEvery service also reads `{}` and writes `{}` (the launcher's supervision).\n",
        CONTROL.name, STATUS.name
    ));
    out
}

#[test]
fn docs_architecture_md_draws_the_graph_table() {
    let doc = std::fs::read_to_string(DOC).expect("docs/architecture.md exists");
    let generated = format!("{BEGIN}\n{}\n{}\n{END}", mermaid(), table());
    let (Some(a), Some(b)) = (doc.find(BEGIN), doc.find(END)) else {
        panic!("docs/architecture.md has no generated part ({BEGIN:?} … {END:?})");
    };
    let current = &doc[a..b + END.len()];
    if std::env::var_os("QUADMPC_BLESS").is_some() {
        std::fs::write(DOC, doc.replace(current, &generated)).unwrap();
        return;
    }
    assert_eq!(
        current, generated,
        "docs/architecture.md does not draw shared_types::graph; redraw it with \
         QUADMPC_BLESS=1 cargo test -p quadmpc-shared-types --test architecture_doc"
    );
}
