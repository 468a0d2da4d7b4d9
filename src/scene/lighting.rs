//! Light from outside the file: a sky and a sun, and the default pair a
//! file without any light of its own gets.
//!
//! Units (docs/scenes.md, "Sky, sun and the default light"):
//! - the sky is radiance in W·sr⁻¹·m⁻², like emission, arriving from every
//!   direction ω: `L(ω) = horizon + (zenith − horizon)·max(ω·up, 0)`, up = +Y
//!   (glTF's up). One colour is a uniform sky (the same from below). A
//!   horizontal surface under a uniform sky L receives πL;
//! - the sun is a directional light of irradiance `irradiance × colour` W/m²
//!   on a surface facing it, like a glTF directional light; azimuth is
//!   measured from +Z towards +X, elevation from the horizon, both in
//!   degrees.

use super::{Scene, WorldLight, WorldLightKind};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI, TAU};
use std::fmt;

/// A sky: uniform, or a gradient from the zenith down to the horizon (and
/// the horizon's colour below it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    pub zenith: Vec3,
    pub horizon: Vec3,
}

/// A sun: a directional light given by where it stands in the sky.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// Degrees from +Z towards +X.
    pub azimuth: f32,
    /// Degrees above the horizon.
    pub elevation: f32,
    /// W/m² on a surface facing the sun.
    pub irradiance: f32,
    /// Linear RGB multiplier.
    pub color: Vec3,
}

/// The default sky, for files with no light of their own.
pub const DEFAULT_SKY: Sky = Sky {
    zenith: Vec3::new(0.3, 0.4, 0.6),
    horizon: Vec3::new(0.5, 0.5, 0.5),
};

/// The default sun, for files with no light of their own.
pub const DEFAULT_SUN: Sun = Sun {
    azimuth: 30.0,
    elevation: 45.0,
    irradiance: 2.5,
    color: Vec3::new(1.0, 0.95, 0.85),
};

fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

impl Sky {
    pub fn uniform(l: Vec3) -> Self {
        Self {
            zenith: l,
            horizon: l,
        }
    }

    /// Radiance arriving from direction `w` (unit, pointing at the sky).
    pub fn radiance(&self, w: Vec3) -> Vec3 {
        self.horizon + (self.zenith - self.horizon) * w.y.max(0.0)
    }

    /// ∫ L dω over the sphere: 4π·horizon + π·(zenith − horizon).
    pub fn integral(&self) -> Vec3 {
        4.0 * PI * self.horizon + PI * (self.zenith - self.horizon)
    }

    /// The share of directions drawn from the cosine lobe about +Y (the
    /// rest uniform over the sphere), by the two terms' luminance.
    fn cosine_share(&self) -> f32 {
        let wu = 4.0 * PI * luminance(self.horizon).max(0.0);
        let wc = PI * luminance((self.zenith - self.horizon).max(Vec3::ZERO));
        if wu + wc > 0.0 { wc / (wu + wc) } else { 0.0 }
    }

    /// Solid-angle density of [`Sky::sample`].
    pub fn pdf(&self, w: Vec3) -> f32 {
        let c = self.cosine_share();
        (1.0 - c) / (4.0 * PI) + c * w.y.max(0.0) * FRAC_1_PI
    }

    /// A direction towards the sky, roughly by its radiance (a mix of the
    /// uniform sphere and the cosine lobe about +Y), and its density.
    pub fn sample(&self, u: Vec2) -> (Vec3, f32) {
        let c = self.cosine_share();
        let w = if u.x < c {
            let ux = u.x / c;
            let r = ux.sqrt();
            let phi = TAU * u.y;
            Vec3::new(r * phi.cos(), (1.0 - ux).max(0.0).sqrt(), r * phi.sin())
        } else {
            let ux = ((u.x - c) / (1.0 - c)).min(1.0);
            let y = 1.0 - 2.0 * ux;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let phi = TAU * u.y;
            Vec3::new(r * phi.cos(), y, r * phi.sin())
        };
        (w, self.pdf(w))
    }
}

impl Sun {
    /// Unit direction from the scene towards the sun.
    pub fn towards(&self) -> Vec3 {
        let (az, el) = (self.azimuth.to_radians(), self.elevation.to_radians());
        Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
    }

    pub fn light(&self) -> WorldLight {
        WorldLight {
            kind: WorldLightKind::Directional,
            position: Vec3::ZERO,
            direction: -self.towards(),
            intensity: self.color * self.irradiance,
        }
    }
}

fn triple(s: &str) -> Result<Vec3, String> {
    let v = numbers(s)?;
    match v[..] {
        [r, g, b] => Ok(Vec3::new(r, g, b)),
        _ => Err(format!("'{s}' is not R,G,B")),
    }
}

fn numbers(s: &str) -> Result<Vec<f32>, String> {
    s.split(',')
        .map(|x| {
            let v: f32 = x
                .trim()
                .parse()
                .map_err(|_| format!("'{x}' is not a number"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("'{x}' is not finite"))
            }
        })
        .collect()
}

fn colour(c: Vec3, what: &str) -> Result<Vec3, String> {
    if c.min_element() < 0.0 {
        Err(format!("{what} {c} is negative"))
    } else {
        Ok(c)
    }
}

impl std::str::FromStr for Sky {
    type Err = String;

    /// `R,G,B` (uniform) or `R,G,B:R,G,B` (zenith:horizon).
    fn from_str(s: &str) -> Result<Self, String> {
        let (z, h) = match s.split_once(':') {
            Some((z, h)) => (triple(z)?, triple(h)?),
            None => {
                let l = triple(s)?;
                (l, l)
            }
        };
        Ok(Sky {
            zenith: colour(z, "the zenith radiance")?,
            horizon: colour(h, "the horizon radiance")?,
        })
    }
}

impl std::str::FromStr for Sun {
    type Err = String;

    /// `AZIMUTH,ELEVATION,IRRADIANCE[,R,G,B]`.
    fn from_str(s: &str) -> Result<Self, String> {
        let v = numbers(s)?;
        let (azimuth, elevation, irradiance, color) = match v[..] {
            [a, e, i] => (a, e, i, Vec3::ONE),
            [a, e, i, r, g, b] => (a, e, i, Vec3::new(r, g, b)),
            _ => return Err(format!("'{s}' is not AZIMUTH,ELEVATION,IRRADIANCE[,R,G,B]")),
        };
        if !(-90.0..=90.0).contains(&elevation) {
            return Err(format!("elevation {elevation} is outside -90..90 degrees"));
        }
        if irradiance < 0.0 {
            return Err(format!("irradiance {irradiance} is negative"));
        }
        Ok(Sun {
            azimuth,
            elevation,
            irradiance,
            color: colour(color, "the sun's colour")?,
        })
    }
}

fn rgb(c: Vec3) -> String {
    format!("{},{},{}", c.x, c.y, c.z)
}

impl fmt::Display for Sky {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        if self.zenith == self.horizon {
            write!(f, "sky {} W/(sr·m²)", rgb(self.zenith))
        } else {
            write!(
                f,
                "sky {} at the zenith, {} at the horizon W/(sr·m²)",
                rgb(self.zenith),
                rgb(self.horizon)
            )
        }
    }
}

impl fmt::Display for Sun {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "sun at azimuth {}°, elevation {}°, {} W/m²",
            self.azimuth, self.elevation, self.irradiance
        )?;
        if self.color != Vec3::ONE {
            write!(f, " × {}", rgb(self.color))?;
        }
        Ok(())
    }
}

/// What the command line asks of the lighting (`--sky`, `--sun`,
/// `--no-default-light`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Request {
    pub sky: Option<Sky>,
    pub sun: Option<Sun>,
    pub no_default: bool,
}

impl Scene {
    /// Whether the file lights itself: an instanced punctual light or an
    /// emissive material on an instanced mesh.
    pub fn has_own_light(&self) -> bool {
        let reached = self.world_transforms(0.0);
        self.nodes.iter().zip(&reached).any(|(n, m)| {
            m.is_some()
                && (n
                    .light
                    .is_some_and(|l| self.lights[l].intensity.max_element() > 0.0)
                    || n.mesh.is_some_and(|mesh| {
                        self.meshes[mesh].iter().any(|p| {
                            let m = &self.materials[p.material];
                            m.is_emissive()
                                && m.emission_texture
                                    .is_none_or(|t| self.textures[t].mean().max_element() > 0.0)
                        })
                    }))
        })
    }

    /// Adds the requested sky and sun; if the file has no light of its own
    /// and none was asked for, the default pair (unless `no_default`).
    /// Returns the note that says a default was added, if one was.
    pub fn apply_lighting(&mut self, r: &Request) -> Option<String> {
        self.sky = r.sky;
        self.sun = r.sun;
        if r.sky.is_some() || r.sun.is_some() || r.no_default || self.has_own_light() {
            return None;
        }
        self.sky = Some(DEFAULT_SKY);
        self.sun = Some(DEFAULT_SUN);
        Some(format!(
            "the file has no light; added the default {DEFAULT_SKY} and {DEFAULT_SUN} \
             (set them with --sky R,G,B[:R,G,B] and --sun AZ,EL,IRR[,R,G,B], or turn them off with --no-default-light)"
        ))
    }

    /// One line per light that a render of this scene uses.
    pub fn light_lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        let world = self.world(0.0);
        let emissive = (0..world.triangles.len())
            .filter(|&t| world.mean_emission(t).max_element() > 0.0)
            .count();
        if emissive > 0 {
            out.push(format!("emissive surfaces: {emissive} triangles"));
        }
        let file_lights = world.lights.len() - usize::from(self.sun.is_some());
        for l in &world.lights[..file_lights] {
            let kind = match l.kind {
                WorldLightKind::Point => "point".to_string(),
                WorldLightKind::Spot { cos_outer, .. } => {
                    format!("spot ({:.0}° cone)", cos_outer.acos().to_degrees())
                }
                WorldLightKind::Directional => "directional".to_string(),
            };
            let unit = if l.kind == WorldLightKind::Directional {
                "W/m²"
            } else {
                "W/sr"
            };
            out.push(format!("{kind} light, {} {unit}", rgb(l.intensity)));
        }
        if let Some(s) = &self.sky {
            out.push(s.to_string());
        }
        if let Some(s) = &self.sun {
            out.push(s.to_string());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sky_sampling_density_integrates_to_one_and_matches_draws() {
        let sky: Sky = "1,1,1:0.2,0.2,0.2".parse().unwrap();
        // ∫ pdf dω by a midpoint rule over (cos θ, φ).
        let n = 400;
        let mut sum = 0.0;
        for i in 0..n {
            let y = -1.0 + (i as f32 + 0.5) * 2.0 / n as f32;
            sum += sky.pdf(Vec3::new((1.0 - y * y).sqrt(), y, 0.0)) * 2.0 / n as f32 * TAU;
        }
        assert!((sum - 1.0).abs() < 1e-3, "∫ pdf = {sum}");
        // The draws' mean cosine matches the density's.
        let mut rng = crate::sampling::stream(1, 2);
        let m = 200_000;
        let mean: f32 = (0..m)
            .map(|_| sky.sample(crate::sampling::uniform2(&mut rng)).0.y)
            .sum::<f32>()
            / m as f32;
        let c = sky.cosine_share();
        assert!((mean - c * 2.0 / 3.0).abs() < 5e-3, "{mean}");
    }

    #[test]
    fn flags_parse_and_refuse_nonsense() {
        assert_eq!(
            "0.5,0.5,0.5".parse::<Sky>().unwrap(),
            Sky::uniform(Vec3::splat(0.5))
        );
        assert!("1,2".parse::<Sky>().is_err());
        assert!("-1,0,0".parse::<Sky>().is_err());
        let s: Sun = "90,30,3,1,0.5,0.25".parse().unwrap();
        assert!((s.towards() - Vec3::new(0.866_025_4, 0.5, 0.0)).length() < 1e-5);
        assert!("0,100,1".parse::<Sun>().is_err());
        assert!("0,10,nan".parse::<Sun>().is_err());
    }
}
