//! Textures as diffuse GI reads them: linear RGB, bilinear, with glTF wrap modes.

use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    Clamp,
    Mirror,
}

impl From<gltf::texture::WrappingMode> for Wrap {
    fn from(m: gltf::texture::WrappingMode) -> Self {
        match m {
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
        }
    }
}

/// A texture decoded to linear RGB (the sRGB transfer function removed),
/// with its alpha channel when it has one that is not all opaque.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
    /// Linear alpha per texel; empty when the image is opaque.
    pub alpha: Vec<f32>,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
}

impl Texture {
    /// From an sRGB-encoded image (glTF base colour and emissive textures).
    pub fn from_srgb_image(img: &image::DynamicImage, wrap_s: Wrap, wrap_t: Wrap) -> Self {
        let rgb = img.to_rgb32f();
        let texels = rgb
            .pixels()
            .map(|p| Vec3::new(p.0[0], p.0[1], p.0[2]).map(crate::frame::srgb_to_linear))
            .collect();
        let alpha = if img.color().has_alpha() {
            let a: Vec<f32> = img.to_rgba32f().pixels().map(|p| p.0[3]).collect();
            if a.iter().all(|&x| x >= 1.0) {
                Vec::new()
            } else {
                a
            }
        } else {
            Vec::new()
        };
        Self {
            width: rgb.width(),
            height: rgb.height(),
            texels,
            alpha,
            wrap_s,
            wrap_t,
        }
    }

    /// The mean texel, used to weigh emissive triangles.
    pub fn mean(&self) -> Vec3 {
        self.texels.iter().copied().sum::<Vec3>() / self.texels.len().max(1) as f32
    }

    fn texel(&self, x: i64, y: i64, ws: Wrap, wt: Wrap) -> Vec3 {
        let x = wrap(x, self.width as i64, ws);
        let y = wrap(y, self.height as i64, wt);
        self.texels[(y * self.width as i64 + x) as usize]
    }

    /// Bilinear lookup with the texture's wrap modes. glTF's uv origin is
    /// the top-left texel.
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        self.sample_wrapped(uv, self.wrap_s, self.wrap_t)
    }

    /// Bilinear lookup with the given wrap modes.
    pub fn sample_wrapped(&self, uv: Vec2, ws: Wrap, wt: Wrap) -> Vec3 {
        self.bilinear(uv, |x, y| self.texel(x, y, ws, wt))
    }

    /// Bilinear alpha with the texture's wrap modes (1 for an opaque image).
    pub fn sample_alpha(&self, uv: Vec2) -> f32 {
        self.sample_alpha_wrapped(uv, self.wrap_s, self.wrap_t)
    }

    /// Bilinear alpha with the given wrap modes (1 for an opaque image).
    pub fn sample_alpha_wrapped(&self, uv: Vec2, ws: Wrap, wt: Wrap) -> f32 {
        if self.alpha.is_empty() {
            return 1.0;
        }
        let a = |x: i64, y: i64| {
            let x = wrap(x, self.width as i64, ws);
            let y = wrap(y, self.height as i64, wt);
            Vec3::splat(self.alpha[(y * self.width as i64 + x) as usize])
        };
        self.bilinear(uv, a).x
    }

    fn bilinear(&self, uv: Vec2, texel: impl Fn(i64, i64) -> Vec3) -> Vec3 {
        if !uv.is_finite() {
            return texel(0, 0);
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        // Clamp far-away coordinates to keep the integer maths in range.
        let (x0, y0) = (x0.clamp(-1e9, 1e9) as i64, y0.clamp(-1e9, 1e9) as i64);
        let a = texel(x0, y0).lerp(texel(x0 + 1, y0), fx);
        let b = texel(x0, y0 + 1).lerp(texel(x0 + 1, y0 + 1), fx);
        a.lerp(b, fy)
    }
}

fn wrap(i: i64, n: i64, mode: Wrap) -> i64 {
    match mode {
        Wrap::Clamp => i.clamp(0, n - 1),
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Mirror => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    }
}

/// Texture side length at most, texels.
pub const MAX_TEXTURE_SIDE: u32 = 16384;
/// Memory a texture's decoder may allocate at most, bytes.
pub const MAX_TEXTURE_BYTES: u64 = 1 << 30;

/// Decodes a PNG or JPEG texture within [`MAX_TEXTURE_SIDE`] and
/// [`MAX_TEXTURE_BYTES`]: a file that claims 65536² texels is refused
/// before anything that size is allocated.
pub fn decode(bytes: &[u8]) -> Result<image::DynamicImage, String> {
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(MAX_TEXTURE_BYTES);
    reader.limits(limits);
    reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => format!(
            "{e} (bounce decodes textures up to {MAX_TEXTURE_SIDE}² texels and {} MiB)",
            MAX_TEXTURE_BYTES >> 20
        ),
        e => e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_modes() {
        assert_eq!(wrap(-1, 4, Wrap::Repeat), 3);
        assert_eq!(wrap(5, 4, Wrap::Clamp), 3);
        assert_eq!(wrap(4, 4, Wrap::Mirror), 3);
        assert_eq!(wrap(-1, 4, Wrap::Mirror), 0);
    }

    #[test]
    fn bilinear_interpolates_between_texel_centres() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![Vec3::ZERO, Vec3::ONE],
            alpha: Vec::new(),
            wrap_s: Wrap::Clamp,
            wrap_t: Wrap::Clamp,
        };
        assert_eq!(t.sample(Vec2::new(0.25, 0.5)), Vec3::ZERO);
        assert_eq!(t.sample(Vec2::new(0.75, 0.5)), Vec3::ONE);
        assert!((t.sample(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
    }
}
