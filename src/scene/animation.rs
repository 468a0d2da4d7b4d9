//! glTF node animation: translation, rotation and scale channels with step,
//! linear and cubic-spline interpolation, sampled at any time t.
//!
//! All channels share one clock. Before its first key a channel holds its first
//! value, after its last key its last value (glTF's rule); nothing loops by
//! itself, so channels of different lengths never drift apart.

use glam::{Quat, Vec3, Vec4};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    Translation,
    Rotation,
    Scale,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    CubicSpline,
}

/// One animated property of one node. For cubic splines `values` holds
/// (in-tangent, value, out-tangent) for each key, as glTF stores it.
#[derive(Clone, Debug)]
pub struct Channel {
    pub node: usize,
    pub property: Property,
    pub interpolation: Interpolation,
    pub times: Vec<f32>,
    pub values: Vec<Vec4>,
}

#[derive(Clone, Debug, Default)]
pub struct Animation {
    pub name: Option<String>,
    pub channels: Vec<Channel>,
}

impl Animation {
    /// The time of the last key of any channel.
    pub fn duration(&self) -> f32 {
        self.channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .fold(0.0, f32::max)
    }
}

impl Channel {
    /// Checks the invariants `sample` relies on; the message names the problem.
    pub fn validate(&self) -> Result<(), String> {
        if self.times.is_empty() {
            return Err("has no keyframes".into());
        }
        if self.times.iter().any(|t| !t.is_finite()) || self.values.iter().any(|v| !v.is_finite()) {
            return Err("has a non-finite key time or value".into());
        }
        if self.times.windows(2).any(|w| w[1] <= w[0]) {
            return Err("key times are not strictly increasing".into());
        }
        let per_key = if self.interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if self.values.len() != self.times.len() * per_key {
            return Err(format!(
                "has {} keys but {} output values (expected {})",
                self.times.len(),
                self.values.len(),
                self.times.len() * per_key
            ));
        }
        Ok(())
    }

    fn value(&self, k: usize) -> Vec4 {
        match self.interpolation {
            Interpolation::CubicSpline => self.values[3 * k + 1],
            _ => self.values[k],
        }
    }

    /// The channel's value at time `t` (a quaternion as xyzw for rotations).
    pub fn sample(&self, t: f32) -> Vec4 {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] || !t.is_finite() {
            return self.fix(self.value(0));
        }
        if t >= self.times[n - 1] {
            return self.fix(self.value(n - 1));
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        let v = match self.interpolation {
            Interpolation::Step => self.value(k),
            Interpolation::Linear => {
                let (a, b) = (self.value(k), self.value(k + 1));
                if self.property == Property::Rotation {
                    Vec4::from(
                        Quat::from_vec4(a)
                            .normalize()
                            .slerp(Quat::from_vec4(b).normalize(), s),
                    )
                } else {
                    a.lerp(b, s)
                }
            }
            Interpolation::CubicSpline => {
                let p0 = self.values[3 * k + 1];
                let m0 = self.values[3 * k + 2] * dt;
                let p1 = self.values[3 * (k + 1) + 1];
                let m1 = self.values[3 * (k + 1)] * dt;
                let (s2, s3) = (s * s, s * s * s);
                p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
                    + m0 * (s3 - 2.0 * s2 + s)
                    + p1 * (-2.0 * s3 + 3.0 * s2)
                    + m1 * (s3 - s2)
            }
        };
        self.fix(v)
    }

    fn fix(&self, v: Vec4) -> Vec4 {
        if self.property == Property::Rotation {
            let q = Quat::from_vec4(v);
            if q.length_squared() > 0.0 {
                Vec4::from(q.normalize())
            } else {
                Vec4::W
            }
        } else {
            v
        }
    }
}

/// A node's local transform as translation, rotation and scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Trs {
    pub fn apply(&mut self, channel: &Channel, t: f32) {
        let v = channel.sample(t);
        match channel.property {
            Property::Translation => self.translation = v.truncate(),
            Property::Rotation => self.rotation = Quat::from_vec4(v),
            Property::Scale => self.scale = v.truncate(),
        }
    }

    pub fn matrix(&self) -> glam::Mat4 {
        glam::Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chan(interp: Interpolation, prop: Property, times: &[f32], values: &[Vec4]) -> Channel {
        let c = Channel {
            node: 0,
            property: prop,
            interpolation: interp,
            times: times.to_vec(),
            values: values.to_vec(),
        };
        c.validate().unwrap();
        c
    }

    #[test]
    fn step_and_linear() {
        let v = [Vec4::ZERO, Vec4::splat(2.0)];
        let s = chan(Interpolation::Step, Property::Translation, &[0.0, 1.0], &v);
        assert_eq!(s.sample(0.99), Vec4::ZERO);
        assert_eq!(s.sample(1.0), Vec4::splat(2.0));
        let l = chan(
            Interpolation::Linear,
            Property::Translation,
            &[0.0, 1.0],
            &v,
        );
        assert_eq!(l.sample(0.25), Vec4::splat(0.5));
        assert_eq!(l.sample(-5.0), Vec4::ZERO);
        assert_eq!(l.sample(7.0), Vec4::splat(2.0));
    }

    #[test]
    fn rotation_slerps_at_constant_speed() {
        let a = Vec4::from(Quat::IDENTITY);
        let b = Vec4::from(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2));
        let c = chan(
            Interpolation::Linear,
            Property::Rotation,
            &[0.0, 1.0],
            &[a, b],
        );
        let q = Quat::from_vec4(c.sample(0.5));
        assert!(q.angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_4)) < 1e-5);
    }

    #[test]
    fn cubic_spline_hits_keys_and_uses_tangents() {
        // p(t) = t² on [0, 1] as a Hermite segment: p0=0, p1=1, m0=0, m1=2.
        let vals = [
            Vec4::ZERO,
            Vec4::ZERO,
            Vec4::ZERO,
            Vec4::splat(2.0),
            Vec4::ONE,
            Vec4::ZERO,
        ];
        let c = chan(
            Interpolation::CubicSpline,
            Property::Translation,
            &[0.0, 1.0],
            &vals,
        );
        for t in [0.0f32, 0.3, 0.5, 0.8, 1.0] {
            assert!((c.sample(t).x - t * t).abs() < 1e-6, "t = {t}");
        }
    }

    #[test]
    fn validation_rejects_bad_keys() {
        let bad = Channel {
            node: 0,
            property: Property::Scale,
            interpolation: Interpolation::Linear,
            times: vec![0.0, 0.0],
            values: vec![Vec4::ONE; 2],
        };
        assert!(bad.validate().is_err());
    }
}
