//! Pictures of the small fixed run, compared with committed goldens.
//! The backend is pinned to GL (Mesa llvmpipe in CI); goldens are for it.
//! `UPDATE_SNAPSHOTS=1 cargo test -p quadmpc-dashboard --test snapshots` rewrites them.

use quadmpc_dashboard::{DashboardModel, OffscreenRenderer, Page, PageSize, RgbaImage};
use std::path::{Path, PathBuf};

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/small-run");
/// A live swap, a kill with a fallback episode, a chattering input, a
/// compute spike and a yaw of numerical noise (see its README.md).
const SWAP_FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/swap-run");
const GOLDENS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/snapshots");
/// Smaller than the report, to keep goldens and test time small.
const SIZE: PageSize = PageSize {
    width_px: 1280,
    height_px: 720,
    pixels_per_point: 1.0,
};
/// A pixel differs when a channel is off by more than this…
const CHANNEL_TOLERANCE: u8 = 32;
/// …and a picture differs when more than this share of its pixels do (a lost
/// 3D path or plot line changes ~0.1 %).
const MAX_DIFFERING_SHARE: f64 = 0.0002;

fn renderer() -> OffscreenRenderer {
    OffscreenRenderer::new(wgpu::Backends::GL)
        .expect("GL adapter (Mesa llvmpipe) for off-screen rendering")
}

fn check(actual: &RgbaImage, name: &str) {
    let golden_path = Path::new(GOLDENS).join(format!("{name}.png"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::create_dir_all(GOLDENS).unwrap();
        actual.save_png(&golden_path).unwrap();
        return;
    }
    let golden = RgbaImage::load_png(&golden_path)
        .unwrap_or_else(|e| panic!("{e} — run with UPDATE_SNAPSHOTS=1 to create it"));
    assert_eq!(
        (actual.width, actual.height),
        (golden.width, golden.height),
        "{name}: size changed"
    );
    let mut diff = golden.clone();
    let mut differing = 0usize;
    for (i, (a, g)) in actual
        .pixels
        .chunks(4)
        .zip(golden.pixels.chunks(4))
        .enumerate()
    {
        let off = a
            .iter()
            .zip(g)
            .any(|(x, y)| x.abs_diff(*y) > CHANNEL_TOLERANCE);
        if off {
            differing += 1;
        }
        // Differences in red over a faded golden.
        let px = &mut diff.pixels[i * 4..i * 4 + 4];
        if off {
            px.copy_from_slice(&[255, 0, 0, 255]);
        } else {
            for c in &mut px[..3] {
                *c = 200 + *c / 5;
            }
        }
    }
    let share = differing as f64 / (actual.width * actual.height) as f64;
    if share > MAX_DIFFERING_SHARE {
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
        actual
            .save_png(&out.join(format!("{name}.actual.png")))
            .unwrap();
        diff.save_png(&out.join(format!("{name}.diff.png")))
            .unwrap();
        panic!(
            "{name}: {differing} pixels ({:.3} %) differ from {}; see {}/{name}.actual.png and .diff.png",
            100.0 * share,
            golden_path.display(),
            out.display()
        );
    }
}

/// The part of `img` from `at` (shares of its width and height) of `size`
/// (shares too).
fn region(img: &RgbaImage, at: [f64; 2], size: [f64; 2]) -> RgbaImage {
    let px = |share: f64, of: u32| (share * f64::from(of)) as u32;
    let (x0, y0) = (px(at[0], img.width), px(at[1], img.height));
    let (width, height) = (px(size[0], img.width), px(size[1], img.height));
    let pixels = (y0..y0 + height)
        .flat_map(|y| {
            let start = ((y * img.width + x0) * 4) as usize;
            img.pixels[start..start + (width * 4) as usize].to_vec()
        })
        .collect();
    RgbaImage {
        width,
        height,
        pixels,
    }
}

/// Share of pixels within `tol` of `color`.
fn share_of(img: &RgbaImage, color: [u8; 3], tol: u8) -> f64 {
    let n = img
        .pixels
        .chunks(4)
        .filter(|p| p.iter().zip(color).all(|(a, b)| a.abs_diff(b) <= tol))
        .count();
    n as f64 / (img.width * img.height) as f64
}

#[test]
fn small_run_pages_match_their_goldens() {
    let model = DashboardModel::load(Path::new(FIXTURE)).unwrap();
    let mut r = renderer();
    for page in [
        Page::Overview {
            group: "tracking/circle".into(),
        },
        Page::Overview {
            group: "attitude-thesis/step".into(),
        },
        Page::Comparison {
            experiment: "tracking".into(),
        },
    ] {
        let img = r
            .render_page(&model, &page, SIZE.fit(&model, &page))
            .unwrap();
        // Independent of the goldens: the page is not blank and shows each
        // flight in its controller's colour (plots and 3D paths).
        let white = share_of(&img, [255, 255, 255], 0);
        assert!(white < 0.95, "{page:?}: {:.1} % white", 100.0 * white);
        let controllers: &[[u8; 3]] = match &page {
            Page::Overview { group } if group.starts_with("attitude") => &[[0, 160, 190]],
            _ => &[[240, 120, 0], [0, 160, 190]],
        };
        for c in controllers {
            assert!(
                share_of(&img, *c, 12) > 0.001,
                "{page:?}: colour {c:?} missing"
            );
        }
        check(&img, &page.file_stem());
    }
}

/// The 3D view is drawn by wgpu into a texture: its paths must appear inside
/// the view's rectangle (left part of the overview), not only in the plots.
#[test]
fn the_3d_view_shows_the_flown_paths() {
    let model = DashboardModel::load(Path::new(FIXTURE)).unwrap();
    let img = renderer()
        .render_page(
            &model,
            &Page::Overview {
                group: "tracking/circle".into(),
            },
            SIZE,
        )
        .unwrap();
    let left = region(&img, [0.0, 0.2], [1.0 / 3.0, 0.5]);
    // Flown paths (2.5 pt) and the thinner reference (1.5 pt) each cover a
    // few tenths of a percent of the region when drawn (≈0.4 % and 0.18 % now).
    for c in [[240, 120, 0], [0, 160, 190], [30, 30, 30]] {
        assert!(share_of(&left, c, 12) > 0.001, "3D view lacks colour {c:?}");
    }
}

/// The time plots' rules on a flight that changed controllers: the line
/// takes each controller's colour in turn (LMPC, the fallback PD, NMPC).
#[test]
fn a_swapped_flight_is_drawn_by_the_controllers_that_flew_it() {
    let model = DashboardModel::load(Path::new(SWAP_FIXTURE)).unwrap();
    let mut r = renderer();
    let page = Page::Overview {
        group: "swap/circle".into(),
    };
    let img = r
        .render_page(&model, &page, SIZE.fit(&model, &page))
        .unwrap();
    for c in [[240, 120, 0], [0, 160, 190], [120, 120, 120]] {
        assert!(share_of(&img, c, 12) > 0.0005, "colour {c:?} missing");
    }
    // U4 chatters between its limits on ticks 230..=390: a light band in
    // NMPC's colour fills part of its plot (bottom right).
    let u4 = region(&img, [0.86, 0.5], [0.14, 0.1]);
    assert!(
        share_of(&u4, [179, 227, 236], 6) > 0.02,
        "no chatter band in the U4 plot"
    );
    check(&img, &page.file_stem());
    // The comparison's colour key names the controllers that took over too.
    let page = Page::Comparison {
        experiment: "swap".into(),
    };
    let img = r
        .render_page(&model, &page, SIZE.fit(&model, &page))
        .unwrap();
    check(&img, &page.file_stem());
}

/// A live run has no events yet: the telemetry alone must name the
/// controllers that took over in the colour key at the top of the page.
#[test]
fn a_live_swap_is_named_in_the_colour_key() {
    let run = DashboardModel::load(Path::new(SWAP_FIXTURE)).unwrap();
    let flight = &run.flights[0];
    let mut live = DashboardModel::live(&run.metrics.scenario, &run.metrics.mode);
    live.begin_flight(&flight.name, flight.kind).unwrap();
    for row in &flight.rows {
        live.push_row(&flight.name, row.clone()).unwrap();
    }
    let page = Page::Overview {
        group: "swap/circle".into(),
    };
    let img = renderer()
        .render_page(&live, &page, SIZE.fit(&live, &page))
        .unwrap();
    let key = RgbaImage {
        width: img.width,
        height: 56,
        pixels: img.pixels[..(img.width * 56 * 4) as usize].to_vec(),
    };
    // NMPC's and the fallback PD's swatches and names.
    for c in [[0, 160, 190], [120, 120, 120]] {
        assert!(share_of(&key, c, 12) > 0.0002, "colour key lacks {c:?}");
    }
}
