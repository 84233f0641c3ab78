//! Off-screen rendering of dashboard pages to PNG, on any wgpu adapter
//! (in CI: Mesa llvmpipe through GL/EGL, no display): the host that puts the
//! view and the renderer together for `quadmpc report` and `quadmpc sweep`.

mod image;
mod readback;
mod sweep;

pub use image::RgbaImage;
pub use sweep::render_sweep;

use crate::model::{DashboardModel, LoadError, Page};
use crate::render::{SCENE_FORMAT, SceneRenderer};
use crate::view::{self, ViewState};
use std::path::{Path, PathBuf};
use std::task::{Context, Poll, Wake, Waker};
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no wgpu adapter for backends {backends:?} (set WGPU_BACKEND=gl for Mesa llvmpipe): {source}"
    )]
    NoAdapter {
        backends: wgpu::Backends,
        source: wgpu::RequestAdapterError,
    },
    #[error("cannot open a wgpu device on {adapter}: {source}")]
    NoDevice {
        adapter: String,
        source: wgpu::RequestDeviceError,
    },
    #[error("reading back the rendered page failed: {0}")]
    Readback(String),
    #[error("cannot write {path}: {message}")]
    Write { path: PathBuf, message: String },
    #[error("cannot read image {path}: {message}")]
    Read { path: PathBuf, message: String },
}

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// Size of a rendered page.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PageSize {
    pub width_px: u32,
    pub height_px: u32,
    pub pixels_per_point: f32,
}

impl PageSize {
    /// What `quadmpc report` writes: full HD, text at 1.25× for legibility.
    pub const REPORT: Self = Self {
        width_px: 1920,
        height_px: 1080,
        pixels_per_point: 1.25,
    };

    /// This size, taller when the page's tables need it.
    pub fn fit(self, model: &DashboardModel, page: &Page) -> Self {
        self.fit_height(view::page_height(model, page))
    }

    /// This size, taller when the page needs `points` of height.
    pub fn fit_height(self, points: f32) -> Self {
        let needed = (points * self.pixels_per_point).ceil() as u32;
        Self {
            height_px: self.height_px.max(needed),
            ..self
        }
    }
}

/// A wgpu device with the egui and scene renderers; reuse it for many pages.
pub struct OffscreenRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    egui: egui_wgpu::Renderer,
    scenes: SceneRenderer,
    adapter: String,
}

impl OffscreenRenderer {
    /// Opens the first adapter of `backends` (no surface, no display).
    pub fn new(backends: wgpu::Backends) -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .map_err(|source| RenderError::NoAdapter { backends, source })?;
        let info = adapter.get_info();
        let name = format!("{} ({:?})", info.name, info.backend);
        let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("quadmpc dashboard"),
            required_limits:
                wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|source| RenderError::NoDevice {
            adapter: name.clone(),
            source,
        })?;
        // Predictable output for snapshot tests: no dithering noise, the same texture filtering everywhere.
        let egui = egui_wgpu::Renderer::new(
            &device,
            SCENE_FORMAT,
            egui_wgpu::RendererOptions::PREDICTABLE,
        );
        let scenes = SceneRenderer::new(&device);
        Ok(Self {
            device,
            queue,
            egui,
            scenes,
            adapter: name,
        })
    }

    /// The backends `WGPU_BACKEND` names, else GL (works on Mesa llvmpipe with no extra packages).
    pub fn backends_from_env() -> wgpu::Backends {
        wgpu::Backends::from_env().unwrap_or(wgpu::Backends::GL)
    }

    /// Adapter name and backend, for logs.
    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    /// Draws one page; a fresh egui context each time, so a page looks the
    /// same whatever was drawn before it.
    pub fn render_page(
        &mut self,
        model: &DashboardModel,
        page: &Page,
        size: PageSize,
    ) -> Result<RgbaImage, RenderError> {
        self.render_ui(size, |ui, state| view::ui(ui, model, page, state))
    }

    /// Draws what `draw` puts into a page of `size`, its 3D views included.
    pub fn render_ui(
        &mut self,
        size: PageSize,
        mut draw: impl FnMut(&mut egui::Ui, &mut ViewState),
    ) -> Result<RgbaImage, RenderError> {
        let ctx = egui::Context::default();
        view::apply_style(&ctx);
        let input = self.raw_input(size);
        let mut state = ViewState::default();
        let mut textures = Vec::new();
        // Pass 1 lays out the page and asks for its 3D views; later passes
        // settle sizes that egui learns from the previous pass (tables, grids).
        let mut last = None;
        for pass in 0..3 {
            let mut out = ctx.run_ui(input.clone(), |ui| draw(ui, &mut state));
            self.update_textures(&mut out.textures_delta, &mut state);
            textures.extend(self.render_scenes(&mut state));
            if pass == 2 {
                last = Some(out);
            }
        }
        let out = last.expect("three passes ran");
        let primitives = ctx.tessellate(out.shapes, out.pixels_per_point);
        let image = self.draw(&primitives, size)?;
        for slot in state.scenes.values() {
            if let Some(id) = slot.texture {
                self.egui.free_texture(&id);
            }
        }
        for t in textures {
            t.destroy();
        }
        Ok(image)
    }

    /// A screen of `size` at its pixels per point, for one egui pass.
    fn raw_input(&self, size: PageSize) -> egui::RawInput {
        let ppp = size.pixels_per_point;
        let mut input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(size.width_px as f32, size.height_px as f32) / ppp,
            )),
            max_texture_side: Some(self.device.limits().max_texture_dimension_2d as usize),
            ..Default::default()
        };
        input
            .viewports
            .entry(egui::ViewportId::ROOT)
            .or_default()
            .native_pixels_per_point = Some(ppp);
        input
    }

    /// Applies a pass's texture changes (fonts, images) and frees the
    /// textures of replaced 3D views.
    fn update_textures(&mut self, delta: &mut egui::TexturesDelta, state: &mut ViewState) {
        for (id, deltas) in &delta.set {
            for delta in deltas {
                self.egui
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
        for id in &delta.free {
            self.egui.free_texture(id);
        }
        delta.clear();
        for id in state.stale_textures.drain(..) {
            self.egui.free_texture(&id);
        }
    }

    /// Renders the 3D views the pass asked for and hands them to egui; the
    /// caller destroys the returned textures once the page is drawn.
    fn render_scenes(&mut self, state: &mut ViewState) -> Vec<wgpu::Texture> {
        let mut textures = Vec::new();
        for slot in state.pending_scenes() {
            let tex = self.scenes.render(
                &self.device,
                &self.queue,
                &slot.scene,
                slot.size_px,
                slot.pixels_per_point,
            );
            let view = tex.create_view(&Default::default());
            slot.texture = Some(self.egui.register_native_texture(
                &self.device,
                &view,
                wgpu::FilterMode::Nearest,
            ));
            textures.push(tex);
        }
        textures
    }

    fn draw(
        &mut self,
        primitives: &[egui::ClippedPrimitive],
        size: PageSize,
    ) -> Result<RgbaImage, RenderError> {
        let (w, h) = (size.width_px, size.height_px);
        let target = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("page"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: SCENE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = target.create_view(&Default::default());
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: size.pixels_per_point,
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("page"),
            });
        let user =
            self.egui
                .update_buffers(&self.device, &self.queue, &mut encoder, primitives, &screen);
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("page"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.egui
                .render(&mut pass.forget_lifetime(), primitives, &screen);
        }
        let image = readback::read(&self.device, &self.queue, user, encoder, &target);
        target.destroy();
        image
    }
}

/// What one page took, for the launcher's log.
#[derive(Debug, Clone)]
pub struct RenderedPage {
    pub path: PathBuf,
    pub seconds: f64,
}

/// Renders every page of the run in `dir` to `dir/report/<page>.png`.
pub fn render_report(dir: &Path) -> Result<Vec<RenderedPage>, ReportError> {
    let model = DashboardModel::load(dir)?;
    let mut renderer = OffscreenRenderer::new(OffscreenRenderer::backends_from_env())?;
    let out_dir = report_dir(dir)?;
    let mut pages = Vec::new();
    for page in model.pages() {
        let start = Instant::now();
        let image = renderer.render_page(&model, &page, PageSize::REPORT.fit(&model, &page))?;
        let path = out_dir.join(format!("{}.png", page.file_stem()));
        image.save_png(&path)?;
        pages.push(RenderedPage {
            path,
            seconds: start.elapsed().as_secs_f64(),
        });
    }
    Ok(pages)
}

/// `DIR/report`, made if need be.
fn report_dir(dir: &Path) -> Result<PathBuf, RenderError> {
    let out_dir = dir.join("report");
    std::fs::create_dir_all(&out_dir).map_err(|e| RenderError::Write {
        path: out_dir.clone(),
        message: e.to_string(),
    })?;
    Ok(out_dir)
}

/// wgpu's native futures complete on the calling thread; park until they do.
fn block_on<F: std::future::Future>(fut: F) -> F::Output {
    struct Unpark(std::thread::Thread);
    impl Wake for Unpark {
        fn wake(self: std::sync::Arc<Self>) {
            self.0.unpark();
        }
    }
    let waker = Waker::from(std::sync::Arc::new(Unpark(std::thread::current())));
    let mut cx = Context::from_waker(&waker);
    let mut fut = std::pin::pin!(fut);
    loop {
        match fut.as_mut().poll(&mut cx) {
            Poll::Ready(v) => return v,
            Poll::Pending => std::thread::park(),
        }
    }
}
