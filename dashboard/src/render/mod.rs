//! The 3D views, with no UI: what a scene holds ([`scene`]), the trajectory
//! scene of a page ([`trajectory`]), and a wgpu renderer that draws a scene
//! into a texture ([`gpu`]). Hosts hand the texture to egui; the view paints
//! the scene's labels on top.

pub mod gpu;
pub mod scene;
pub mod trajectory;

pub use gpu::{SCENE_FORMAT, SceneRenderer};
pub use scene::{Camera, Label, P3, Scene, Segment, Triangle, nested_width};
pub use trajectory::{BODY_AXIS_COLORS, REFERENCE_COLOR, ScenePath, nice_step, trajectory_scene};
