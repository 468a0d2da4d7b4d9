//! Reading accessor data: the triangles of a primitive and the keyframes of
//! an animation channel, each checked against what the scene model needs.

use super::{LoadError, Loader};
use crate::scene::Primitive;
use crate::scene::animation::{Animation, Channel, Interpolation, Property};
use crate::scene::texture::{Texture, Wrap};
use glam::{Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};

impl Loader<'_> {
    /// The scene texture for `info`, decoded once per glTF texture; none
    /// for a texture coordinate set other than 0 (noted).
    pub(super) fn texture(
        &mut self,
        info: &gltf::texture::Info,
    ) -> Result<Option<usize>, LoadError> {
        if info.tex_coord() != 0 {
            self.report.ignore("texture coordinate sets other than 0");
            return Ok(None);
        }
        let tex = info.texture();
        if let Some(&i) = self.texture_map.get(&tex.index()) {
            return Ok(Some(i));
        }
        let image = tex.source();
        let (bytes, uri) = match image.source() {
            gltf::image::Source::Uri { uri, .. } => (self.read_uri("image", uri)?, uri.to_string()),
            gltf::image::Source::View { view, .. } => {
                let uri = format!("bufferView {}", view.index());
                let buf = &self.buffers[view.buffer().index()];
                let bytes = buf
                    .get(view.offset()..view.offset().saturating_add(view.length()))
                    .ok_or_else(|| {
                        self.reference("image", &uri, "the bufferView lies outside its buffer")
                    })?;
                (bytes.to_vec(), uri)
            }
        };
        let img =
            crate::scene::texture::decode(&bytes).map_err(|e| self.reference("image", &uri, e))?;
        let sampler = tex.sampler();
        let t = Texture::from_srgb_image(
            &img,
            Wrap::from(sampler.wrap_s()),
            Wrap::from(sampler.wrap_t()),
        );
        self.textures.push(t);
        let idx = self.textures.len() - 1;
        self.texture_map.insert(tex.index(), idx);
        Ok(Some(idx))
    }

    fn check_accessor(
        &self,
        what: &str,
        a: &gltf::Accessor,
        dims: Dimensions,
        types: &[DataType],
    ) -> Result<(), LoadError> {
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return Err(self.invalid(format!(
                "{what}: accessor {} is {:?} of {:?}, expected {:?} of {:?}",
                a.index(),
                a.dimensions(),
                a.data_type(),
                dims,
                types
            )));
        }
        if a.count() == 0 {
            return Err(self.invalid(format!("{what}: accessor {} has count 0", a.index())));
        }
        Ok(())
    }

    fn out_of_range(&self, what: &str) -> LoadError {
        self.invalid(format!(
            "{what}: accessor data lies outside its buffer (truncated or bad offsets)"
        ))
    }

    pub(super) fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        default_material: usize,
    ) -> Result<Option<Primitive>, LoadError> {
        use gltf::mesh::Mode;
        let what = format!(
            "mesh {} primitive {}",
            mesh.name()
                .map_or(mesh.index().to_string(), |n| format!("'{n}'")),
            prim.index()
        );
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.report.ignore("point and line primitives");
            return Ok(None);
        }
        let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
            self.report.ignore("primitives without POSITION");
            return Ok(None);
        };
        self.check_accessor(&what, &pos_acc, Dimensions::Vec3, &[DataType::F32])?;
        let buffers = &self.buffers;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| self.out_of_range(&what))?
            .map(Vec3::from_array)
            .collect();
        if positions.len() != pos_acc.count() {
            return Err(self.out_of_range(&what));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(self.invalid(format!(
                "{what}: vertex {i} has a non-finite position {}",
                positions[i]
            )));
        }
        let n = positions.len();
        let mut normals = match prim.get(&gltf::Semantic::Normals) {
            Some(acc) => {
                self.check_accessor(&what, &acc, Dimensions::Vec3, &[DataType::F32])?;
                let v: Vec<Vec3> = reader
                    .read_normals()
                    .ok_or_else(|| self.out_of_range(&what))?
                    .map(Vec3::from_array)
                    .collect();
                if v.len() != n {
                    return Err(self.out_of_range(&what));
                }
                if let Some(i) = v.iter().position(|p| !p.is_finite()) {
                    return Err(self.invalid(format!("{what}: vertex {i} has a non-finite normal")));
                }
                Some(v)
            }
            None => None,
        };
        let uvs: Vec<Vec2> = match prim.get(&gltf::Semantic::TexCoords(0)) {
            Some(acc) => {
                self.check_accessor(
                    &what,
                    &acc,
                    Dimensions::Vec2,
                    &[DataType::F32, DataType::U8, DataType::U16],
                )?;
                let v: Vec<Vec2> = reader
                    .read_tex_coords(0)
                    .ok_or_else(|| self.out_of_range(&what))?
                    .into_f32()
                    .map(Vec2::from_array)
                    .collect();
                if v.len() != n {
                    return Err(self.out_of_range(&what));
                }
                v
            }
            None => Vec::new(),
        };
        let colors: Vec<u32> = match prim.get(&gltf::Semantic::Colors(0)) {
            Some(acc) => {
                let dims = acc.dimensions();
                if !matches!(dims, Dimensions::Vec3 | Dimensions::Vec4) {
                    return Err(
                        self.invalid(format!("{what}: COLOR_0 is {dims:?}, not VEC3 or VEC4"))
                    );
                }
                self.check_accessor(
                    &what,
                    &acc,
                    dims,
                    &[DataType::F32, DataType::U8, DataType::U16],
                )?;
                let v: Vec<u32> = reader
                    .read_colors(0)
                    .ok_or_else(|| self.out_of_range(&what))?
                    .into_rgba_f32()
                    .map(|c| crate::scene::pack_color(glam::Vec4::from_array(c)))
                    .collect();
                if v.len() != n {
                    return Err(self.out_of_range(&what));
                }
                v
            }
            None => Vec::new(),
        };
        let flat: Vec<u32> = match prim.indices() {
            Some(acc) => {
                self.check_accessor(
                    &what,
                    &acc,
                    Dimensions::Scalar,
                    &[DataType::U8, DataType::U16, DataType::U32],
                )?;
                let v: Vec<u32> = reader
                    .read_indices()
                    .ok_or_else(|| self.out_of_range(&what))?
                    .into_u32()
                    .collect();
                if v.len() != acc.count() {
                    return Err(self.out_of_range(&what));
                }
                if let Some(&bad) = v.iter().find(|&&i| i as usize >= n) {
                    return Err(self.invalid(format!(
                        "{what}: index {bad} is out of range ({n} vertices)"
                    )));
                }
                v
            }
            None => (0..n as u32).collect(),
        };
        let tris: Vec<[u32; 3]> = match mode {
            Mode::Triangles => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            Mode::TriangleStrip => (2..flat.len())
                .map(|i| {
                    if i % 2 == 0 {
                        [flat[i - 2], flat[i - 1], flat[i]]
                    } else {
                        [flat[i - 1], flat[i - 2], flat[i]]
                    }
                })
                .collect(),
            _ => (2..flat.len())
                .map(|i| [flat[0], flat[i - 1], flat[i]])
                .collect(),
        };
        let mut indices = Vec::with_capacity(tris.len());
        for t in tris {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let area2 = (b - a).cross(c - a).length();
            if area2 > 0.0 && area2.is_finite() {
                indices.push(t);
            } else {
                self.report.degenerate_triangles += 1;
            }
        }
        if normals.is_none() {
            normals = Some(vertex_normals(&positions, &indices));
        }
        let material = prim.material().index().unwrap_or(default_material);
        Ok(Some(Primitive {
            positions,
            normals: normals.unwrap_or_default(),
            uvs,
            colors,
            indices,
            material,
        }))
    }

    pub(super) fn animation(&mut self) -> Result<Option<Animation>, LoadError> {
        let count = self.doc.animations().len();
        let Some(anim) = self.doc.animations().next() else {
            return Ok(None);
        };
        if count > 1 {
            self.report.notes.push(format!(
                "the file has {count} animations; playing animation 0"
            ));
        }
        let buffers = &self.buffers;
        let mut channels = Vec::new();
        for ch in anim.channels() {
            let what = format!("animation 0 channel {}", ch.index());
            let property = match ch.target().property() {
                gltf::animation::Property::Translation => Property::Translation,
                gltf::animation::Property::Rotation => Property::Rotation,
                gltf::animation::Property::Scale => Property::Scale,
                gltf::animation::Property::MorphTargetWeights => {
                    self.report.ignore("morph-target animation");
                    continue;
                }
            };
            let interpolation = match ch.sampler().interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let input = ch.sampler().input();
            self.check_accessor(&what, &input, Dimensions::Scalar, &[DataType::F32])?;
            let reader = ch.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
            let times: Vec<f32> = reader
                .read_inputs()
                .ok_or_else(|| self.out_of_range(&what))?
                .collect();
            use gltf::animation::util::ReadOutputs;
            let values: Vec<Vec4> = match reader
                .read_outputs()
                .ok_or_else(|| self.out_of_range(&what))?
            {
                ReadOutputs::Translations(it) => {
                    it.map(|v| Vec3::from_array(v).extend(0.0)).collect()
                }
                ReadOutputs::Scales(it) => it.map(|v| Vec3::from_array(v).extend(0.0)).collect(),
                ReadOutputs::Rotations(r) => r.into_f32().map(Vec4::from_array).collect(),
                ReadOutputs::MorphTargetWeights(_) => continue,
            };
            let c = Channel {
                node: ch.target().node().index(),
                property,
                interpolation,
                times,
                values,
            };
            c.validate()
                .map_err(|m| self.invalid(format!("{what} {m}")))?;
            channels.push(c);
        }
        Ok(Some(Animation {
            name: anim.name().map(str::to_owned),
            channels,
        }))
    }
}

/// Area-weighted vertex normals for primitives that have none.
fn vertex_normals(positions: &[Vec3], indices: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or_zero()).collect()
}
