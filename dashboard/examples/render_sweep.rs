//! Renders a sweep directory's page without building the launcher:
//! cargo run -p quadmpc-dashboard --example render_sweep -- DIR
//! (writes DIR/report/sweep.png, as `quadmpc sweep` does at its end).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).ok_or("usage: render_sweep DIR")?;
    let page = quadmpc_dashboard::render_sweep(std::path::Path::new(&dir))?;
    println!("{:.2} s  {}", page.seconds, page.path.display());
    Ok(())
}
