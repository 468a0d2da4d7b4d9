//! Image error metrics. `test` is the image being judged, `reference` the
//! ground truth; all are means over pixels and the three channels.
//!
//! - RMSE: √mean((t − r)²).
//! - relMSE: mean((t − r)² / (r² + ε)), ε = 1e-3 (Rousselle et al. 2011).
//! - SMAPE: mean(|t − r| / (|t| + |r| + ε)), in [0, 1].
//! - FLIP: mean of NVIDIA's ꟻLIP (LDR) error map, both images tonemapped by
//!   `Frame::to_srgb8` at exposure 0 (ACES filmic, then sRGB), at FLIP's
//!   default 67 pixels per degree.

pub mod flicker;

use crate::frame::Frame;

pub const REL_EPSILON: f64 = 1e-3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Errors {
    pub rmse: f64,
    pub relmse: f64,
    pub smape: f64,
    pub flip: f64,
}

#[derive(Debug, thiserror::Error)]
#[error("images differ in size: {0}x{1} against {2}x{3}")]
pub struct SizeMismatch(pub u32, pub u32, pub u32, pub u32);

fn check(test: &Frame, reference: &Frame) -> Result<(), SizeMismatch> {
    if (test.width, test.height) != (reference.width, reference.height) {
        return Err(SizeMismatch(
            test.width,
            test.height,
            reference.width,
            reference.height,
        ));
    }
    Ok(())
}

fn mean_over(test: &Frame, reference: &Frame, f: impl Fn(f64, f64) -> f64) -> f64 {
    let mut s = 0.0;
    for (t, r) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            s += f(t[c] as f64, r[c] as f64);
        }
    }
    s / (3 * test.pixels.len().max(1)) as f64
}

/// relMSE over the pixels where `mask` is set (the same formula as
/// [`relmse`]); 0 for an empty mask.
pub fn relmse_masked(test: &Frame, reference: &Frame, mask: &[bool]) -> Result<f64, SizeMismatch> {
    check(test, reference)?;
    let (mut s, mut n) = (0.0, 0usize);
    for ((t, r), _) in test
        .pixels
        .iter()
        .zip(&reference.pixels)
        .zip(mask)
        .filter(|(_, m)| **m)
    {
        for c in 0..3 {
            let (t, r) = (t[c] as f64, r[c] as f64);
            s += (t - r) * (t - r) / (r * r + REL_EPSILON);
        }
        n += 3;
    }
    Ok(s / n.max(1) as f64)
}

/// The contact band of a view: pixels (centre rays of `camera` at `w`×`h`)
/// whose first hit is an upward-facing floor-like surface (normal within 8°
/// of +y) with another face within `band` of the point, found by 16
/// horizontal probes 2 mm above it. Where blocks stand on a floor, this is
/// where contact shadows and peter-panning show.
pub fn contact_band(
    world: &crate::scene::World,
    camera: &crate::scene::Camera,
    (w, h): (u32, u32),
    band: f32,
) -> Vec<bool> {
    use crate::trace::{Ray, geometric_normal};
    use glam::Vec3;
    let bvh = world.bvh();
    let mut mask = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let dir = camera
                .direction(x as f32 + 0.5, y as f32 + 0.5, w, h)
                .normalize();
            let Some(hit) = bvh.intersect(&Ray::new(camera.position, dir), f32::INFINITY) else {
                continue;
            };
            if geometric_normal(&world.triangles[hit.tri as usize]).y.abs() < 0.99 {
                continue;
            }
            let p = camera.position + dir * hit.t + Vec3::Y * 0.002;
            mask[(y * w + x) as usize] = (0..16).any(|k| {
                let a = k as f32 * std::f32::consts::TAU / 16.0;
                bvh.occluded(&Ray::new(p, Vec3::new(a.cos(), 0.0, a.sin())), band)
            });
        }
    }
    mask
}

pub fn rmse(test: &Frame, reference: &Frame) -> Result<f64, SizeMismatch> {
    check(test, reference)?;
    Ok(mean_over(test, reference, |t, r| (t - r) * (t - r)).sqrt())
}

pub fn relmse(test: &Frame, reference: &Frame) -> Result<f64, SizeMismatch> {
    check(test, reference)?;
    Ok(mean_over(test, reference, |t, r| {
        (t - r) * (t - r) / (r * r + REL_EPSILON)
    }))
}

pub fn smape(test: &Frame, reference: &Frame) -> Result<f64, SizeMismatch> {
    check(test, reference)?;
    Ok(mean_over(test, reference, |t, r| {
        (t - r).abs() / (t.abs() + r.abs() + REL_EPSILON)
    }))
}

/// The ꟻLIP error map (values in [0, 1], row-major).
pub fn flip_map(test: &Frame, reference: &Frame) -> Result<Vec<f32>, SizeMismatch> {
    check(test, reference)?;
    let (w, h) = (test.width, test.height);
    let r = nv_flip::FlipImageRgb8::with_data(w, h, &reference.to_srgb8(0.0));
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &test.to_srgb8(0.0));
    Ok(nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec())
}

pub fn flip(test: &Frame, reference: &Frame) -> Result<f64, SizeMismatch> {
    let map = flip_map(test, reference)?;
    Ok(map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64)
}

pub fn all(test: &Frame, reference: &Frame) -> Result<Errors, SizeMismatch> {
    Ok(Errors {
        rmse: rmse(test, reference)?,
        relmse: relmse(test, reference)?,
        smape: smape(test, reference)?,
        flip: flip(test, reference)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn img(v: &[f32]) -> Frame {
        Frame::from_pixels(
            v.len() as u32,
            1,
            v.iter().map(|&x| Vec3::splat(x)).collect(),
        )
    }

    #[test]
    fn identical_images_have_zero_error() {
        let a = img(&[0.1, 0.5, 2.0, 0.0]);
        let e = all(&a, &a).unwrap();
        assert_eq!((e.rmse, e.relmse, e.smape, e.flip), (0.0, 0.0, 0.0, 0.0));
    }

    #[test]
    fn known_values() {
        let r = img(&[1.0, 1.0]);
        let t = img(&[2.0, 1.0]);
        assert!((rmse(&t, &r).unwrap() - (0.5f64).sqrt()).abs() < 1e-9);
        assert!((relmse(&t, &r).unwrap() - 0.5 / (1.0 + REL_EPSILON)).abs() < 1e-9);
        assert!((smape(&t, &r).unwrap() - 0.5 / (3.0 + REL_EPSILON)).abs() < 1e-9);
        // relMSE is relative: scaling both images leaves it (nearly) unchanged.
        let r10 = img(&[10.0, 10.0]);
        let t10 = img(&[20.0, 10.0]);
        assert!((relmse(&t10, &r10).unwrap() - 0.5).abs() < 1e-4);
    }

    #[test]
    fn flip_grows_with_the_difference() {
        let n = 32;
        let r = Frame::from_pixels(n, n, vec![Vec3::splat(0.3); (n * n) as usize]);
        let small = Frame::from_pixels(n, n, vec![Vec3::splat(0.32); (n * n) as usize]);
        let large = Frame::from_pixels(n, n, vec![Vec3::splat(0.9); (n * n) as usize]);
        let (a, b) = (flip(&small, &r).unwrap(), flip(&large, &r).unwrap());
        assert!(a > 0.0 && a < b, "{a} {b}");
    }

    #[test]
    fn size_mismatch_is_an_error() {
        assert!(all(&img(&[1.0]), &img(&[1.0, 2.0])).is_err());
    }
}
