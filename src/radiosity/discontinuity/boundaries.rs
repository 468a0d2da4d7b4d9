//! The boundaries of direct light on each triangle: the wedges that
//! sources cast through silhouette edges, seen along rays, and contacts.

use super::cut::barycentrics;
use super::{CONTACT, MAX_SOURCES, SAMPLES, bits, plane_of, sigma};
use crate::scene::{World, WorldLightKind};
use crate::trace::{Bvh, Ray, geometric_normal, triangle_area};
use glam::{DVec3, Vec3};
use std::collections::HashMap;

#[derive(Clone, Copy, Debug)]
pub(super) enum Source {
    /// A point, and whether its shadows are hard (a punctual light) or the
    /// corner of an area light's.
    Point(Vec3, bool),
    /// Light travelling along this unit direction.
    Along(Vec3),
}

/// A boundary on one triangle: the plane it cuts along, its ends, and
/// whether it is a seam (D0).
#[derive(Clone, Copy, Debug)]
pub(super) struct Boundary {
    pub(super) plane: (DVec3, f64),
    pub(super) ends: [Vec3; 2],
    pub(super) seam: bool,
}

/// The scene's sources, brightest emitter vertices first.
fn sources(world: &World) -> Vec<Source> {
    let mut power: HashMap<[u32; 3], (Vec3, f64)> = HashMap::new();
    for t in 0..world.triangles.len() {
        let e = world.mean_emission(t).max_element() as f64;
        let area = triangle_area(&world.triangles[t]) as f64;
        if e > 0.0 && area > 0.0 {
            for p in world.triangles[t] {
                power.entry(bits(p)).or_insert((p, 0.0)).1 += e * area;
            }
        }
    }
    let mut corners: Vec<(Vec3, f64)> = power.into_values().collect();
    corners.sort_by(|a, b| b.1.total_cmp(&a.1).then(bits(a.0).cmp(&bits(b.0))));
    let mut out: Vec<Source> = corners
        .into_iter()
        .take(MAX_SOURCES)
        .map(|(p, _)| Source::Point(p, false))
        .collect();
    for l in &world.lights {
        out.push(match l.kind {
            WorldLightKind::Directional => Source::Along(l.direction.normalize()),
            WorldLightKind::Point | WorldLightKind::Spot { .. } => Source::Point(l.position, true),
        });
    }
    out
}

/// Edges by their ends' bits (lower first): the ends and their faces.
type Edges = Vec<([Vec3; 2], Vec<u32>)>;
type EdgeMap = HashMap<([u32; 3], [u32; 3]), ([Vec3; 2], Vec<u32>)>;
/// Where the wedge carries an edge's point p(u): (p, its landing point).
type Land = Box<dyn Fn(f64) -> Option<(DVec3, DVec3)>>;

fn edges(world: &World) -> Edges {
    let mut map: EdgeMap = HashMap::new();
    for (t, tri) in world.triangles.iter().enumerate() {
        if triangle_area(tri) <= 0.0 {
            continue;
        }
        for i in 0..3 {
            let (mut a, mut b) = (tri[i], tri[(i + 1) % 3]);
            if bits(b) < bits(a) {
                std::mem::swap(&mut a, &mut b);
            }
            map.entry((bits(a), bits(b)))
                .or_insert(([a, b], Vec::new()))
                .1
                .push(t as u32);
        }
    }
    let mut out: Edges = map.into_values().collect();
    out.sort_by_key(|(e, _)| (bits(e[0]), bits(e[1])));
    out
}

/// Whether the segment from `from` to `to` is clear, its ends excluded.
fn clear(bvh: &Bvh, from: Vec3, to: Vec3) -> bool {
    let d = to - from;
    !bvh.occluded(&Ray::new(from + d * 1e-4, d * (1.0 - 2e-4)), 1.0)
}

/// The cutting job for one world: its sources, edges and the silhouettes.
pub(super) struct Search<'a> {
    world: &'a World,
    bvh: &'a Bvh,
    edges: Edges,
    /// Per source: indices of its silhouette edges.
    pub(super) silhouettes: Vec<(Source, Vec<u32>)>,
    /// Distance under which a point is on a plane.
    eps: f64,
    /// Distance under which an edge touches a receiver.
    contact: f64,
}

impl<'a> Search<'a> {
    pub(super) fn new(world: &'a World, bvh: &'a Bvh) -> Self {
        let edges = edges(world);
        let normals: Vec<Vec3> = world.triangles.iter().map(geometric_normal).collect();
        let silhouettes = sources(world)
            .into_iter()
            .map(|s| {
                let facing = |t: u32| {
                    let n = normals[t as usize];
                    let f = match s {
                        Source::Point(p, _) => n.dot(p - world.triangles[t as usize][0]),
                        Source::Along(d) => -n.dot(d),
                    };
                    f > 0.0
                };
                let sil = (0..edges.len() as u32)
                    .filter(|&k| {
                        let (ends, faces) = &edges[k as usize];
                        if let Source::Point(p, _) = s
                            && (bits(p) == bits(ends[0]) || bits(p) == bits(ends[1]))
                        {
                            return false;
                        }
                        // Every corner of an area light: the wedges
                        // between the penumbra's outer and inner boundaries
                        // cut the penumbra finer (only the outer two gave
                        // 0.0059 instead of 0.0048 at 4 240 elements).
                        faces.len() != 2 || facing(faces[0]) != facing(faces[1])
                    })
                    .collect();
                (s, sil)
            })
            .collect();
        Self {
            world,
            bvh,
            edges,
            silhouettes,
            eps: 1e-5 * world.diagonal().max(1e-6) as f64,
            contact: CONTACT * world.diagonal().max(1e-6) as f64,
        }
    }

    pub(super) fn tests(&self) -> f64 {
        let wedges: usize = self.silhouettes.iter().map(|(_, s)| s.len()).sum();
        (wedges + self.edges.len()) as f64 * self.world.triangles.len() as f64
    }

    /// The boundaries on triangle `r`.
    pub(super) fn boundaries(&self, r: usize) -> Vec<Boundary> {
        let tri = self.world.triangles[r];
        let Some(rp) = plane_of(
            (tri[1] - tri[0])
                .as_dvec3()
                .cross((tri[2] - tri[0]).as_dvec3()),
            tri[0],
        ) else {
            return Vec::new();
        };
        let (lo, hi) = (
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        let pad = Vec3::splat(self.contact as f32);
        let mut out = Vec::new();
        // Contacts: edges in this triangle's plane, within its box, whose
        // faces leave the plane.
        for (ends, faces) in &self.edges {
            if faces.contains(&(r as u32))
                || ends.iter().any(|&e| sigma(rp, e).abs() > self.contact)
                || ends[0].max(ends[1]).cmplt(lo - pad).any()
                || ends[0].min(ends[1]).cmpgt(hi + pad).any()
            {
                continue;
            }
            // The cut: the plane of a face that leaves the receiver, or,
            // for a face parallel to it (a lamp just below a ceiling), the
            // plane through the edge along that face's normal; from the
            // face, so that both triangles of a floor get the same plane.
            let leaving = faces.iter().find_map(|&f| {
                let t = self.world.triangles[f as usize];
                let n = geometric_normal(&t).as_dvec3();
                if n.dot(rp.0).abs() < 0.999 {
                    plane_of(n, t[0])
                } else {
                    plane_of((ends[1] - ends[0]).as_dvec3().cross(n), ends[0])
                }
            });
            if let Some(plane) = leaving {
                out.push(Boundary {
                    plane,
                    ends: *ends,
                    seam: true,
                });
            }
        }
        for (source, sil) in &self.silhouettes {
            for &k in sil {
                let (ends, faces) = &self.edges[k as usize];
                if faces.contains(&(r as u32)) {
                    continue;
                }
                if let Some(b) = self.wedge(*source, *ends, r, rp) {
                    out.push(b);
                }
            }
        }
        out
    }

    /// The boundary that the wedge from `source` through the edge `ends`
    /// casts on triangle `r` (plane `rp`), where it is seen.
    fn wedge(
        &self,
        source: Source,
        ends: [Vec3; 2],
        r: usize,
        rp: (DVec3, f64),
    ) -> Option<Boundary> {
        let (sa, sb) = (sigma(rp, ends[0]), sigma(rp, ends[1]));
        if sa.abs() <= self.contact && sb.abs() <= self.contact {
            return None; // a contact
        }
        let (a, b) = (ends[0].as_dvec3(), ends[1].as_dvec3());
        // The edge's points p(u) that the wedge carries onto the plane, and
        // where they land.
        let (plane, land): (_, Land) = match source {
            Source::Point(s, hard) => {
                let s = s.as_dvec3();
                let ss = sigma(rp, s.as_vec3());
                if ss.abs() <= self.eps {
                    return None;
                }
                let plane = plane_of((a - s).cross(b - s), ends[0])?;
                let land = move |u: f64| {
                    let p = a + (b - a) * u;
                    let sp = sa + (sb - sa) * u;
                    // On the far side of the edge from s: sp between 0 and ss.
                    let t = ss / (ss - sp);
                    (sp * ss >= 0.0 && (1.0..1e4).contains(&t)).then(|| (p, s + (p - s) * t))
                };
                ((plane, hard), Box::new(land))
            }
            Source::Along(d) => {
                let d = d.as_dvec3();
                let nd = rp.0.dot(d);
                if nd.abs() < 1e-6 {
                    return None;
                }
                let plane = plane_of((b - a).cross(d), ends[0])?;
                let land = move |u: f64| {
                    let p = a + (b - a) * u;
                    let sp = sa + (sb - sa) * u;
                    let t = -sp / nd;
                    (t >= 0.0).then(|| (p, p + d * t))
                };
                ((plane, true), Box::new(land))
            }
        };
        let ((plane, hard), tri) = (plane, self.world.triangles[r]);
        let inside = |x: DVec3| {
            let b = barycentrics(&tri, x.as_vec3());
            b.x >= -1e-4 && b.y >= -1e-4 && b.x + b.y <= 1.0 + 1e-4
        };
        let seen = |p: DVec3, x: DVec3| {
            let (p, x) = (p.as_vec3(), x.as_vec3());
            let near = p.distance(x) <= self.eps as f32;
            let to_edge = match source {
                Source::Point(s, _) => clear(self.bvh, s, p),
                Source::Along(d) => !self.bvh.occluded(
                    &Ray::new(p - d * 1e-4 * self.world.diagonal(), -d),
                    f32::INFINITY,
                ),
            };
            to_edge && (near || clear(self.bvh, p, x))
        };
        let (mut first, mut last) = (None, None);
        for k in 0..=SAMPLES {
            let u = k as f64 / SAMPLES as f64;
            if let Some((p, x)) = land(u)
                && inside(x)
                && seen(p, x)
            {
                first.get_or_insert(u);
                last = Some(u);
            }
        }
        let (first, last) = (first?, last?);
        let h = 0.5 / SAMPLES as f64;
        // The landed ends: the seen span, half a step wider, within the part
        // of the edge that lands at all.
        let end = |u: f64, toward: f64| {
            let mut u = u.clamp(0.0, 1.0);
            for _ in 0..8 {
                if let Some((_, x)) = land(u) {
                    return Some(x.as_vec3());
                }
                u = 0.5 * (u + toward);
            }
            land(toward).map(|(_, x)| x.as_vec3())
        };
        let ends = [end(first - h, first)?, end(last + h, last)?];
        (ends[0].distance(ends[1]) > 0.0).then_some(Boundary {
            plane,
            ends,
            seam: hard,
        })
    }
}
