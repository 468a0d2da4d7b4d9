//! Linear HDR frames and their files.
//!
//! A [`Frame`] holds linear RGB radiance (W·sr⁻¹·m⁻², the glTF scene's units),
//! row 0 at the top. EXR files carry exactly that, with no exposure or tonemap.
//! PNG files are for looking at: exposure `2^ev`, then the ACES filmic curve
//! (Narkowicz 2015 fit), then the sRGB transfer function. The same tonemap
//! feeds FLIP (see `metrics`).
//!
//! Every file is written atomically (a temporary file beside the target, then
//! a rename), and an existing file is only replaced when `force` is given.

use glam::Vec3;
use std::path::{Path, PathBuf};

/// The largest width or height bounce accepts.
pub const MAX_DIMENSION: u32 = 16384;

/// Exposure range of the PNG tonemap, in stops: the command line's
/// `--exposure`, the window's keys and its slider.
pub const EXPOSURE_EV: std::ops::RangeInclusive<f32> = -24.0..=24.0;

#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("image size {0}x{1} is empty: width and height must both be at least 1")]
    EmptySize(u32, u32),
    #[error("image size {0}x{1} is too large: each side may be at most {MAX_DIMENSION}")]
    TooLarge(u32, u32),
    #[error("image size {0}x{1} needs {2} bytes, which could not be allocated")]
    OutOfMemory(u32, u32, usize),
    #[error("'{0}' already exists; pass --force to overwrite it")]
    Exists(PathBuf),
    #[error("could not write '{path}': {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("could not encode '{path}': {source}")]
    Encode {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("could not read image '{path}': {source}")]
    Read {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("cannot list '{path}': {source}")]
    List {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("'{0}' holds no frame_NNNN.exr files")]
    NoFrames(PathBuf),
    #[error("'{0}' has size {1}x{2}, but {3}x{4} was expected")]
    SizeMismatch(PathBuf, u32, u32, u32, u32),
}

/// A linear RGB image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

/// Parses "WxH" (for `--size`).
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}' is not a size; write it as WIDTHxHEIGHT, e.g. 256x256"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("'{w}' is not a width in pixels"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("'{h}' is not a height in pixels"))?;
    check_size(w, h).map_err(|e| e.to_string())?;
    Ok((w, h))
}

pub fn check_size(width: u32, height: u32) -> Result<(), FrameError> {
    if width == 0 || height == 0 {
        return Err(FrameError::EmptySize(width, height));
    }
    if width > MAX_DIMENSION || height > MAX_DIMENSION {
        return Err(FrameError::TooLarge(width, height));
    }
    Ok(())
}

impl Frame {
    /// A black frame. Fails (never panics) on an empty or unallocatable size.
    pub fn new(width: u32, height: u32) -> Result<Self, FrameError> {
        check_size(width, height)?;
        let n = width as usize * height as usize;
        let mut pixels = Vec::new();
        pixels
            .try_reserve_exact(n)
            .map_err(|_| FrameError::OutOfMemory(width, height, n * std::mem::size_of::<Vec3>()))?;
        pixels.resize(n, Vec3::ZERO);
        Ok(Self {
            width,
            height,
            pixels,
        })
    }

    pub fn from_pixels(width: u32, height: u32, pixels: Vec<Vec3>) -> Self {
        assert_eq!(pixels.len(), width as usize * height as usize);
        Self {
            width,
            height,
            pixels,
        }
    }

    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Mean radiance over all pixels and channels.
    pub fn mean(&self) -> f64 {
        let s: f64 = self.pixels.iter().map(|p| (p.x + p.y + p.z) as f64).sum();
        s / (3.0 * self.pixels.len().max(1) as f64)
    }

    /// True if every value is finite.
    pub fn is_finite(&self) -> bool {
        self.pixels.iter().all(|p| p.is_finite())
    }

    /// Tonemapped 8-bit sRGB, for PNG files and FLIP.
    pub fn to_srgb8(&self, exposure_ev: f32) -> Vec<u8> {
        let scale = exposure_ev.exp2();
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for c in p.to_array() {
                out.push(encode_srgb8(aces_filmic(c * scale)));
            }
        }
        out
    }

    pub fn read_exr(path: &Path) -> Result<Self, FrameError> {
        let img = image::open(path)
            .map_err(|source| FrameError::Read {
                path: path.to_owned(),
                source,
            })?
            .to_rgb32f();
        let (w, h) = img.dimensions();
        let pixels = img.pixels().map(|p| Vec3::from_array(p.0)).collect();
        Ok(Self {
            width: w,
            height: h,
            pixels,
        })
    }

    pub fn write_exr(&self, path: &Path, force: bool) -> Result<(), FrameError> {
        let data: Vec<f32> = self.pixels.iter().flat_map(|p| p.to_array()).collect();
        let img = image::Rgb32FImage::from_raw(self.width, self.height, data)
            .expect("pixel count matches the frame size");
        write_atomic(path, force, |tmp| {
            image::DynamicImage::ImageRgb32F(img).save_with_format(tmp, image::ImageFormat::OpenExr)
        })
    }

    pub fn write_png(&self, path: &Path, exposure_ev: f32, force: bool) -> Result<(), FrameError> {
        let img = image::RgbImage::from_raw(self.width, self.height, self.to_srgb8(exposure_ev))
            .expect("pixel count matches the frame size");
        write_atomic(path, force, |tmp| {
            img.save_with_format(tmp, image::ImageFormat::Png)
        })
    }
}

/// Reads a frame set: every `frame_NNNN.exr` in `dir`, in order.
pub fn read_sequence(dir: &Path) -> Result<Vec<Frame>, FrameError> {
    let entries = std::fs::read_dir(dir).map_err(|source| FrameError::List {
        path: dir.to_owned(),
        source,
    })?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            n.starts_with("frame_") && n.ends_with(".exr")
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(FrameError::NoFrames(dir.to_owned()));
    }
    let frames: Vec<Frame> = paths
        .iter()
        .map(|p| Frame::read_exr(p))
        .collect::<Result<_, _>>()?;
    let (w, h) = (frames[0].width, frames[0].height);
    for (p, f) in paths.iter().zip(&frames) {
        if (f.width, f.height) != (w, h) {
            return Err(FrameError::SizeMismatch(p.clone(), f.width, f.height, w, h));
        }
    }
    Ok(frames)
}

/// Refuses to replace an existing file unless `force`.
pub fn check_overwrite(path: &Path, force: bool) -> Result<(), FrameError> {
    if !force && path.exists() {
        return Err(FrameError::Exists(path.to_owned()));
    }
    Ok(())
}

/// Writes through `write` into a temporary file beside `path`, then renames it
/// into place, so that a reader never sees a half-written file.
pub fn write_atomic(
    path: &Path,
    force: bool,
    write: impl FnOnce(&Path) -> image::ImageResult<()>,
) -> Result<(), FrameError> {
    check_overwrite(path, force)?;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|source| FrameError::Write {
        path: path.to_owned(),
        source,
    })?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Keep the extension last: the encoders pick the format from it.
    let tmp = dir.join(format!(".{}.{}.tmp.{name}", std::process::id(), unique()));
    if let Err(source) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(FrameError::Encode {
            path: path.to_owned(),
            source,
        });
    }
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        FrameError::Write {
            path: path.to_owned(),
            source,
        }
    })
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// ACES filmic tonemap curve, Narkowicz 2015 fit. Maps [0, ∞) to [0, 1].
pub fn aces_filmic(x: f32) -> f32 {
    let x = x.max(0.0);
    let (a, b, c, d, e) = (2.51, 0.03, 2.43, 0.59, 0.14);
    ((x * (a * x + b)) / (x * (c * x + d) + e)).clamp(0.0, 1.0)
}

pub fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

fn encode_srgb8(x: f32) -> u8 {
    let v = linear_to_srgb(x.clamp(0.0, 1.0)) * 255.0 + 0.5;
    if v.is_nan() { 0 } else { v as u8 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_parsing() {
        assert_eq!(parse_size("64x32"), Ok((64, 32)));
        assert!(parse_size("0x32").is_err());
        assert!(parse_size("64").is_err());
        assert!(parse_size("99999x2").is_err());
        assert!(parse_size("-1x2").is_err());
    }

    #[test]
    fn srgb_round_trip() {
        for i in 0..=100 {
            let x = i as f32 / 100.0;
            assert!((srgb_to_linear(linear_to_srgb(x)) - x).abs() < 1e-5);
        }
    }

    #[test]
    fn exr_round_trip_and_no_overwrite() {
        let dir = std::env::temp_dir().join(format!("bounce-frame-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("a.exr");
        let _ = std::fs::remove_file(&path);
        let mut f = Frame::new(3, 2).unwrap();
        f.pixels[1] = Vec3::new(1.5, 2.25, 1e4);
        f.pixels[5] = Vec3::new(0.001, 0.0, 7.0);
        f.write_exr(&path, false).unwrap();
        assert_eq!(Frame::read_exr(&path).unwrap(), f);
        assert!(matches!(
            f.write_exr(&path, false),
            Err(FrameError::Exists(_))
        ));
        f.write_exr(&path, true).unwrap();
        let leftovers = std::fs::read_dir(&dir).unwrap().filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains(".tmp.")
        });
        assert_eq!(leftovers.count(), 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
