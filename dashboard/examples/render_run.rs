//! Renders a run directory's report pages without building the launcher:
//! cargo run --release -p quadmpc-dashboard --example render_run -- DIR
//! (the same as `quadmpc report DIR`).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: render_run DIR")?;
    for page in quadmpc_dashboard::render_report(std::path::Path::new(&dir))? {
        println!("{:.2} s  {}", page.seconds, page.path.display());
    }
    Ok(())
}
