//! Draws a [`Scene`] with wgpu into an `Rgba8Unorm` texture that egui shows
//! (`egui_wgpu::Renderer::register_native_texture`). Lines are screen-space
//! quads so they keep their width; everything is depth-tested and 4× MSAA.
//! Uses only what WebGL2 offers (no storage buffers), so the browser build
//! draws the same way.

use super::scene::Scene;
use wgpu::util::DeviceExt;

pub const SCENE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SAMPLES: u32 = 4;

const SHADER: &str = r#"
struct Uniforms {
    view_proj: mat4x4<f32>,
    // Viewport size in pixels, pixels per point.
    viewport: vec4<f32>,
};
@group(0) @binding(0) var<uniform> u: Uniforms;

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_triangle(@location(0) p: vec3<f32>, @location(1) color: vec4<f32>) -> VsOut {
    return VsOut(u.view_proj * vec4<f32>(p, 1.0), color);
}

// One instance per segment, six vertices: a quad around a->b, widened in
// screen space and extended by half the width at each end (square caps close
// the joints of polylines).
@vertex
fn vs_line(
    @builtin(vertex_index) vi: u32,
    @location(0) a: vec3<f32>,
    @location(1) b: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) width_pt: f32,
    @location(4) layer: f32,
) -> VsOut {
    var corner = array<u32, 6>(0u, 1u, 2u, 2u, 1u, 3u);
    let c = corner[vi];
    let ca = u.view_proj * vec4<f32>(a, 1.0);
    let cb = u.view_proj * vec4<f32>(b, 1.0);
    let half_vp = u.viewport.xy * 0.5;
    let d = cb.xy / cb.w * half_vp - ca.xy / ca.w * half_vp;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if (len > 1e-6) {
        dir = d / len;
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let half_w = 0.5 * width_pt * u.viewport.z;
    let at_b = c >= 2u;
    let side = select(-1.0, 1.0, (c & 1u) == 1u);
    let along = select(-1.0, 1.0, at_b);
    let base = select(ca, cb, at_b);
    let offset_px = normal * side * half_w + dir * along * half_w;
    let offset = offset_px / half_vp * base.w;
    // Higher layers win the depth test against lower ones at (nearly) the
    // same depth: 0.5 % of the scene's depth per layer, more than the
    // centimetres by which flights that coincide differ.
    let z = base.z - layer * 5e-3 * base.w;
    return VsOut(vec4<f32>(base.xy + offset, z, base.w), color);
}

@fragment
fn fs_main(v: VsOut) -> @location(0) vec4<f32> {
    return v.color;
}
"#;

/// Pipelines for scenes; create once per device.
pub struct SceneRenderer {
    triangles: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    uniform_layout: wgpu::BindGroupLayout,
}

/// The textures one scene is drawn into: multisampled colour and depth,
/// resolved into the texture that is handed out.
struct Targets {
    resolved: wgpu::Texture,
    msaa: wgpu::Texture,
    depth: wgpu::Texture,
}

impl SceneRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniform_layout = uniform_layout(device);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let triangles = pipeline(
            device,
            &layout,
            &module,
            "vs_triangle",
            wgpu::VertexBufferLayout {
                array_stride: 16,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4],
            },
        );
        let lines = pipeline(
            device,
            &layout,
            &module,
            "vs_line",
            wgpu::VertexBufferLayout {
                array_stride: 36,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4, 3 => Float32, 4 => Float32],
            },
        );
        Self {
            triangles,
            lines,
            uniform_layout,
        }
    }

    /// Renders the scene at `size_px`; the texture can be registered with egui.
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        size_px: [u32; 2],
        pixels_per_point: f32,
    ) -> wgpu::Texture {
        let size = wgpu::Extent3d {
            width: size_px[0].max(1),
            height: size_px[1].max(1),
            depth_or_array_layers: 1,
        };
        let targets = Targets::new(device, size);
        let bind_group = self.uniforms(device, scene, size, pixels_per_point);
        let buffer = |label, contents: &[u8]| {
            (!contents.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage: wgpu::BufferUsages::VERTEX,
                })
            })
        };
        let tri_buffer = buffer("scene triangles", &triangle_bytes(scene));
        let line_buffer = buffer("scene lines", &line_bytes(scene));

        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("scene"),
        });
        {
            let msaa_view = targets.msaa.create_view(&Default::default());
            let resolved_view = targets.resolved.create_view(&Default::default());
            let depth_view = targets.depth.create_view(&Default::default());
            let mut pass = begin_pass(&mut encoder, scene, &msaa_view, &resolved_view, &depth_view);
            pass.set_bind_group(0, &bind_group, &[]);
            if let Some(b) = &tri_buffer {
                pass.set_pipeline(&self.triangles);
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..(scene.triangles.len() * 3) as u32, 0..1);
            }
            if let Some(b) = &line_buffer {
                pass.set_pipeline(&self.lines);
                pass.set_vertex_buffer(0, b.slice(..));
                pass.draw(0..6, 0..scene.segments.len() as u32);
            }
        }
        queue.submit([encoder.finish()]);
        targets.resolved
    }

    /// The camera and the viewport (pixels, pixels per point) for the shader.
    fn uniforms(
        &self,
        device: &wgpu::Device,
        scene: &Scene,
        size: wgpu::Extent3d,
        pixels_per_point: f32,
    ) -> wgpu::BindGroup {
        let mut uniforms = Vec::with_capacity(20);
        uniforms.extend(scene.camera.column_major().iter().flatten());
        uniforms.extend([size.width as f32, size.height as f32, pixels_per_point, 0.0]);
        let uniform_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene uniforms"),
            contents: &f32_bytes(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene uniforms"),
            layout: &self.uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform_buffer.as_entire_binding(),
            }],
        })
    }
}

impl Targets {
    fn new(device: &wgpu::Device, size: wgpu::Extent3d) -> Self {
        let target = |label, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        Self {
            resolved: target(
                "scene",
                SCENE_FORMAT,
                1,
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
            ),
            msaa: target(
                "scene msaa",
                SCENE_FORMAT,
                SAMPLES,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
            depth: target(
                "scene depth",
                DEPTH_FORMAT,
                SAMPLES,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
        }
    }
}

fn uniform_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("scene uniforms"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

/// A depth-tested, multisampled pipeline of the scene shader with the vertex
/// stage `entry`.
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    buffer: wgpu::VertexBufferLayout,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            buffers: &[Some(buffer)],
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: SAMPLES,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: SCENE_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Clears to the scene's background and depth 1, resolving into `resolved`.
fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    scene: &Scene,
    msaa: &wgpu::TextureView,
    resolved: &wgpu::TextureView,
    depth: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    // The target stores sRGB bytes as they are (egui samples user
    // textures in gamma space), so the clear value is the byte / 255.
    let [r, g, b, _] = scene.background.to_array().map(|c| f64::from(c) / 255.0);
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("scene"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: msaa,
            depth_slice: None,
            resolve_target: Some(resolved),
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                store: wgpu::StoreOp::Discard,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Three vertices per triangle: position, then colour as four bytes.
fn triangle_bytes(scene: &Scene) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(scene.triangles.len() * 48);
    for t in &scene.triangles {
        for p in t.p {
            bytes.extend(f32_bytes(&p));
            bytes.extend(t.color.to_array());
        }
    }
    bytes
}

/// One instance per segment: both ends, colour, width and layer.
fn line_bytes(scene: &Scene) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(scene.segments.len() * 36);
    for s in &scene.segments {
        bytes.extend(f32_bytes(&s.a));
        bytes.extend(f32_bytes(&s.b));
        bytes.extend(s.color.to_array());
        bytes.extend(s.width.to_ne_bytes());
        bytes.extend(s.layer.to_ne_bytes());
    }
    bytes
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_ne_bytes()).collect()
}
