//! View and projection matrices: right-handed, camera looking down −Z,
//! depth in [0, 1] as wgpu wants it.

use glam::{Mat4, Vec3, Vec4};

/// World → view for an eye looking along `dir` with `up` roughly up.
pub fn look_to(eye: Vec3, dir: Vec3, up: Vec3) -> Mat4 {
    let f = dir.normalize();
    let s = f.cross(up).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        Vec4::new(s.x, u.x, -f.x, 0.0),
        Vec4::new(s.y, u.y, -f.y, 0.0),
        Vec4::new(s.z, u.z, -f.z, 0.0),
        Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// Perspective with vertical field of view `yfov`; `far = None` is infinite.
pub fn perspective(yfov: f32, aspect: f32, near: f32, far: Option<f32>) -> Mat4 {
    let h = 1.0 / (0.5 * yfov).tan();
    let w = h / aspect;
    let (a, b) = match far {
        Some(f) => (f / (near - f), near * f / (near - f)),
        None => (-1.0, -near),
    };
    Mat4::from_cols(
        Vec4::new(w, 0.0, 0.0, 0.0),
        Vec4::new(0.0, h, 0.0, 0.0),
        Vec4::new(0.0, 0.0, a, -1.0),
        Vec4::new(0.0, 0.0, b, 0.0),
    )
}

/// A general (possibly off-centre) perspective frustum, l, r, b, t on the
/// near plane, in reversed-Z, infinite-far form: depth `near / d` at view
/// distance d (1 on the near plane, → 0 at infinity). A float depth buffer
/// then keeps the same relative precision, about 2⁻²⁴ of d, at every
/// distance; standard Z loses it as d²/near (1.5 mm at 5 m with a 1 mm near
/// plane), which let light through thin walls.
pub fn frustum_reversed(l: f32, r: f32, b: f32, t: f32, n: f32) -> Mat4 {
    Mat4::from_cols(
        Vec4::new(2.0 * n / (r - l), 0.0, 0.0, 0.0),
        Vec4::new(0.0, 2.0 * n / (t - b), 0.0, 0.0),
        Vec4::new((r + l) / (r - l), (t + b) / (t - b), 0.0, -1.0),
        Vec4::new(0.0, 0.0, n, 0.0),
    )
}

/// `orthographic` with depth reversed (near 1, far 0), to share the
/// comparison of [`frustum_reversed`] views.
pub fn orthographic_reversed(l: f32, r: f32, b: f32, t: f32, n: f32, f: f32) -> Mat4 {
    let flip = Mat4::from_cols(
        Vec4::X,
        Vec4::Y,
        Vec4::new(0.0, 0.0, -1.0, 0.0),
        Vec4::new(0.0, 0.0, 1.0, 1.0),
    );
    flip * orthographic(l, r, b, t, n, f)
}

pub fn orthographic(l: f32, r: f32, b: f32, t: f32, n: f32, f: f32) -> Mat4 {
    let (rw, rh, rd) = (1.0 / (r - l), 1.0 / (t - b), 1.0 / (n - f));
    Mat4::from_cols(
        Vec4::new(2.0 * rw, 0.0, 0.0, 0.0),
        Vec4::new(0.0, 2.0 * rh, 0.0, 0.0),
        Vec4::new(0.0, 0.0, rd, 0.0),
        Vec4::new(-(l + r) * rw, -(t + b) * rh, rd * n, 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perspective_maps_near_and_far() {
        let p = perspective(1.0, 1.5, 0.1, Some(10.0));
        assert!(p.project_point3(Vec3::new(0.0, 0.0, -0.1)).z.abs() < 1e-6);
        assert!((p.project_point3(Vec3::new(0.0, 0.0, -10.0)).z - 1.0).abs() < 1e-5);
        let inf = perspective(1.0, 1.5, 0.1, None);
        assert!(inf.project_point3(Vec3::new(0.0, 0.0, -1e6)).z < 1.0);
        // The top of the field of view is y = 1.
        let y = (0.5f32).tan();
        assert!((p.project_point3(Vec3::new(0.0, y, -1.0)).y - 1.0).abs() < 1e-5);
    }

    #[test]
    fn look_to_puts_the_target_ahead() {
        let v = look_to(Vec3::new(1.0, 2.0, 3.0), Vec3::X, Vec3::Y);
        let p = v.transform_point3(Vec3::new(5.0, 2.0, 3.0));
        assert!((p - Vec3::new(0.0, 0.0, -4.0)).length() < 1e-5);
    }

    #[test]
    fn half_frustum_covers_the_upper_half() {
        let n = 0.01;
        let half = frustum_reversed(-n, n, 0.0, n, n);
        let p = half.project_point3(Vec3::new(0.0, 0.0, -1.0));
        assert!((p.y + 1.0).abs() < 1e-5 && p.z > 0.0 && p.z < 1.0);
        let p = half.project_point3(Vec3::new(0.0, 1.0, -1.0));
        assert!((p.y - 1.0).abs() < 1e-5);
    }

    #[test]
    fn reversed_views_put_near_at_one_and_far_towards_zero() {
        let n = 1e-6;
        let p = frustum_reversed(-n, n, 0.0, n, n);
        assert!((p.project_point3(Vec3::new(0.0, 0.0, -n)).z - 1.0).abs() < 1e-6);
        let z = p.project_point3(Vec3::new(0.0, 0.5, -1.0));
        assert!((z.z - n).abs() < 1e-12 && (z.y - 0.0).abs() < 1e-5);
        // 1 mm apart at 5 m is 2000 float steps apart.
        let a = p.project_point3(Vec3::new(0.0, 0.0, -5.0)).z;
        let b = p.project_point3(Vec3::new(0.0, 0.0, -5.001)).z;
        assert!((a - b) / (a * f32::EPSILON) > 1000.0);
        let o = orthographic_reversed(-2.0, 2.0, -1.0, 1.0, 0.0, 4.0);
        assert!((o.transform_point3(Vec3::new(0.0, 0.0, 0.0)).z - 1.0).abs() < 1e-6);
        assert!(o.transform_point3(Vec3::new(0.0, 0.0, -4.0)).z.abs() < 1e-6);
    }

    #[test]
    fn orthographic_maps_the_box() {
        let o = orthographic(-2.0, 2.0, -1.0, 1.0, 0.0, 4.0);
        let p = o.transform_point3(Vec3::new(2.0, -1.0, -4.0));
        assert!((p - Vec3::new(1.0, -1.0, 1.0)).length() < 1e-6);
    }
}
