//! Flicker: temporal error of a frame sequence against a reference sequence.
//!
//! TE = mean over t ≥ 1 and pixels (and channels) of
//! |(F_t − F_{t−1}) − (R_t − R_{t−1})|, divided by mean(R). With a static
//! view R is constant, so TE is the mean absolute frame-to-frame change
//! relative to the mean radiance.

use super::SizeMismatch;
use crate::frame::Frame;

/// TE of each step t − 1 → t (so `frames.len() − 1` values), relative to the
/// mean of the reference over all frames (or of `frames` without one).
pub fn temporal_errors(
    frames: &[Frame],
    reference: Option<&[Frame]>,
) -> Result<Vec<f64>, SizeMismatch> {
    let norm_src = reference.unwrap_or(frames);
    let mean: f64 = norm_src.iter().map(|f| f.mean()).sum::<f64>() / norm_src.len().max(1) as f64;
    let mut out = Vec::new();
    for t in 1..frames.len() {
        let (a, b) = (&frames[t - 1], &frames[t]);
        check(a, b)?;
        let mut s = 0.0f64;
        match reference {
            Some(r) => {
                let (ra, rb) = (&r[t - 1], &r[t]);
                check(a, ra)?;
                check(a, rb)?;
                for i in 0..a.pixels.len() {
                    let d = (b.pixels[i] - a.pixels[i]) - (rb.pixels[i] - ra.pixels[i]);
                    s += (d.x.abs() + d.y.abs() + d.z.abs()) as f64;
                }
            }
            None => {
                for i in 0..a.pixels.len() {
                    let d = b.pixels[i] - a.pixels[i];
                    s += (d.x.abs() + d.y.abs() + d.z.abs()) as f64;
                }
            }
        }
        let per_px = s / (3 * a.pixels.len().max(1)) as f64;
        out.push(if mean > 0.0 { per_px / mean } else { 0.0 });
    }
    Ok(out)
}

/// Mean of `temporal_errors` (0 for fewer than two frames).
pub fn temporal_error(frames: &[Frame], reference: Option<&[Frame]>) -> Result<f64, SizeMismatch> {
    let v = temporal_errors(frames, reference)?;
    Ok(if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    })
}

fn check(a: &Frame, b: &Frame) -> Result<(), SizeMismatch> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(SizeMismatch(a.width, a.height, b.width, b.height));
    }
    Ok(())
}

/// min, median, 90th percentile, max.
pub fn distribution(v: &[f64]) -> Option<[f64; 4]> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    Some([s[0], at(0.5), at(0.9), s[s.len() - 1]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn img(v: f32) -> Frame {
        Frame::from_pixels(2, 1, vec![Vec3::splat(v); 2])
    }

    #[test]
    fn static_view_te_is_the_mean_change() {
        let f = [img(1.0), img(1.5), img(1.0)];
        // |Δ| = 0.5 each step; mean radiance 7/6.
        let te = temporal_error(&f, None).unwrap();
        assert!((te - 0.5 / (3.5 / 3.0)).abs() < 1e-9);
        assert_eq!(temporal_error(&[img(1.0), img(1.0)], None).unwrap(), 0.0);
    }

    #[test]
    fn following_the_reference_has_no_temporal_error() {
        let r = [img(1.0), img(2.0), img(3.0)];
        let f = [img(1.1), img(2.1), img(3.1)]; // biased but not flickering
        assert!(temporal_error(&f, Some(&r)).unwrap() < 1e-6);
        let g = [img(1.0), img(1.0), img(1.0)]; // frozen while the scene changes
        assert!((temporal_error(&g, Some(&r)).unwrap() - 0.5).abs() < 1e-9);
    }
}
