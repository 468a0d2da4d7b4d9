//! The camera uniform the renderer's and the radiosity display's raster and
//! compute passes share (`Camera` in `shaders/common.wgsl`).

use super::projection;
use crate::scene::{Camera, Sky};
use glam::{Mat4, Vec2, Vec3};

crate::gpu_struct! {
    /// Must match `Camera` in `shaders/common.wgsl`.
    pub struct CameraU [pub CAMERA_SIZE = 192] {
        view_proj: [f32; 16],
        position: [f32; 4],
        size: [f32; 4],
        inv_view_proj: [f32; 16],
        sky_zenith: [f32; 4],
        sky_horizon: [f32; 4],
    }
}

/// The camera uniform for an image of `(w, h)` pixels, its projection
/// shifted by `jitter` pixels.
pub fn camera_uniform(
    camera: &Camera,
    (w, h): (u32, u32),
    jitter: Vec2,
    sky: Option<Sky>,
) -> CameraU {
    let aspect = w as f32 / h as f32;
    let znear = camera.znear.max(1e-6);
    let proj = projection::perspective(
        camera.yfov,
        aspect,
        znear,
        camera.zfar.filter(|&f| f > znear),
    );
    let proj = Mat4::from_translation(Vec3::new(
        2.0 * jitter.x / w as f32,
        -2.0 * jitter.y / h as f32,
        0.0,
    )) * proj;
    let view = projection::look_to(camera.position, camera.forward, camera.up);
    let vp = proj * view;
    let sky = sky.unwrap_or(Sky::uniform(Vec3::ZERO));
    CameraU {
        view_proj: vp.to_cols_array(),
        position: camera.position.extend(1.0).to_array(),
        size: [w as f32, h as f32, 0.0, 0.0],
        inv_view_proj: vp.inverse().to_cols_array(),
        sky_zenith: sky.zenith.extend(0.0).to_array(),
        sky_horizon: sky.horizon.extend(0.0).to_array(),
    }
}
