//! The sweep page off-screen: `render_sweep` on the fixture sweep writes
//! `report/sweep.png`, as tall as its cases need, with something drawn on it.
//! No golden: the page's layout is still young. The adapter is the one
//! `WGPU_BACKEND` names, else GL (Mesa llvmpipe).

use quadmpc_dashboard::model::sweep::{parse_rows, parse_summary};
use quadmpc_dashboard::{PageSize, RgbaImage, render_sweep};
use std::fs;
use std::path::Path;

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/sweep");

fn copy_fixture(dir: &Path) {
    for f in ["summary.json", "rows.csv", "scenario.toml"] {
        fs::copy(Path::new(FIXTURE).join(f), dir.join(f)).unwrap();
    }
}

/// How many pixels are close to `rgb` (anti-aliasing blends edges).
fn near(image: &RgbaImage, rgb: [u8; 3]) -> usize {
    image
        .pixels
        .chunks(4)
        .filter(|p| p[..3].iter().zip(rgb).all(|(a, b)| a.abs_diff(b) <= 30))
        .count()
}

#[test]
fn the_sweep_page_is_drawn_to_report_sweep_png() {
    let dir = tempfile::tempdir().unwrap();
    copy_fixture(dir.path());
    let page = render_sweep(dir.path()).expect("render the fixture sweep");
    assert_eq!(page.path, dir.path().join("report/sweep.png"));
    let image = RgbaImage::load_png(&page.path).unwrap();
    assert_eq!(image.width, PageSize::REPORT.width_px);
    // Two cases stacked do not fit a 1080-pixel screen.
    assert!(
        image.height > PageSize::REPORT.height_px,
        "{}",
        image.height
    );

    let first = &image.pixels[..4];
    let distinct = image.pixels.chunks(4).filter(|p| *p != first).count();
    assert!(
        distinct > image.pixels.len() / 4 / 50,
        "hardly anything drawn"
    );
    // lmpc's two failed flights as red crosses on the wind case's map.
    assert!(near(&image, [210, 30, 30]) > 20, "no failed flight drawn");
    // Both controllers' colours (lmpc orange, nmpc teal).
    assert!(near(&image, [240, 120, 0]) > 100);
    assert!(near(&image, [0, 160, 190]) > 100);

    // One case alone makes a shorter page.
    let one = tempfile::tempdir().unwrap();
    copy_fixture(one.path());
    let text = fs::read_to_string(one.path().join("summary.json")).unwrap();
    let mut summary = parse_summary("summary.json", &text).unwrap();
    summary.cases.truncate(1);
    let kept = summary.cases[0].case.clone();
    summary.comparisons.retain(|c| c.case == kept);
    summary.extremes.retain(|c| c.case == kept);
    let text = fs::read_to_string(one.path().join("rows.csv")).unwrap();
    let mut w = csv::Writer::from_path(one.path().join("rows.csv")).unwrap();
    for r in parse_rows("rows.csv", &text).unwrap() {
        if r.case == kept {
            w.serialize(r).unwrap();
        }
    }
    w.flush().unwrap();
    fs::write(
        one.path().join("summary.json"),
        serde_json::to_string(&summary).unwrap(),
    )
    .unwrap();
    let short = RgbaImage::load_png(&render_sweep(one.path()).unwrap().path).unwrap();
    assert!(short.height < image.height);
}
