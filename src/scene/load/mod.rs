//! glTF 2.0 (.gltf and .glb) loading into the scene model.
//!
//! Buffers and images are resolved here rather than by the gltf crate's
//! importer, so that every failure names the file and the reference that broke
//! (and so that a malformed URI is an error, not a panic).

pub mod check;
mod coincident;
mod contain;
pub mod limits;
mod read;

use super::animation::Trs;
use super::texture::Texture;
use super::{LightKind, LoadReport, Local, Material, Node, Perspective, PunctualLight, Scene};
use base64::Engine;
use glam::{Mat4, Quat, Vec3, Vec4};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Extensions whose content the scene model uses.
const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_lights_punctual", "KHR_materials_emissive_strength"];

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("cannot read '{path}': {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("'{path}' is not a valid glTF file: {message}")]
    Malformed { path: PathBuf, message: String },
    #[error("'{path}': {what} '{uri}' cannot be loaded: {message}")]
    Reference {
        path: PathBuf,
        what: &'static str,
        uri: String,
        message: String,
    },
    #[error("'{path}': {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(
        "'{path}' is malformed in a way the glTF parser could not report ({message}); \
         please file it as a bounce bug"
    )]
    Internal { path: PathBuf, message: String },
    #[error("no scene file '{0}', and no built-in scene of that name (built-ins: {built_ins}, and family:N[:MOTION] for scene N of the random family)", built_ins = [super::generate::BUILTIN, super::generate::GENERATED].concat().join(", "))]
    NotFound(String),
    #[error("'{spec}': {problem}")]
    Family { spec: String, problem: String },
}

/// Opens a scene by file path, or by built-in name when no such file exists.
pub fn open(spec: &str) -> Result<Scene, LoadError> {
    let path = Path::new(spec);
    if path.exists() {
        return load_file(path);
    }
    if let Some(family) = super::generate::family::parse(spec) {
        let spec = spec.to_owned();
        let (n, moving) = family.map_err(|problem| LoadError::Family {
            spec: spec.clone(),
            problem,
        })?;
        let text = super::generate::family::family(n, moving).0;
        let (path, name) = (format!("<{spec}>"), spec.replace(':', "_"));
        return load_bytes(text.as_bytes(), Path::new(&path), Path::new("."), name);
    }
    match super::generate::builtin(spec) {
        Some(text) => load_bytes(
            text.as_bytes(),
            Path::new(&format!("<built-in {spec}>")),
            Path::new("."),
            spec.into(),
        ),
        None if spec.ends_with(".gltf") || spec.ends_with(".glb") => Err(LoadError::Io {
            path: path.to_owned(),
            source: std::io::ErrorKind::NotFound.into(),
        }),
        None => Err(LoadError::NotFound(spec.into())),
    }
}

/// Loads a .gltf or .glb file.
pub fn load_file(path: &Path) -> Result<Scene, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        path: path.to_owned(),
        source,
    })?;
    let base = path.parent().map(Path::to_owned).unwrap_or_default();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    load_bytes(&bytes, path, &base, name)
}

/// Loads glTF from memory. `path` names the source in messages; relative
/// URIs resolve against `base`. Never panics: the JSON is checked before
/// the `gltf` crate reads it (`check.rs`), and a panic left in the crate or
/// the loader is turned into [`LoadError::Internal`].
pub fn load_bytes(
    bytes: &[u8],
    path: &Path,
    base: &Path,
    name: String,
) -> Result<Scene, LoadError> {
    contain::contained(path, || load_checked(bytes, path, base, name))
}

fn load_checked(bytes: &[u8], path: &Path, base: &Path, name: String) -> Result<Scene, LoadError> {
    // The parser quotes what it could not read, which can be a whole data URI.
    let malformed = |message: String| LoadError::Malformed {
        path: path.to_owned(),
        message: shorten(&message, 300),
    };
    let invalid = |message: String| LoadError::Invalid {
        path: path.to_owned(),
        message,
    };
    if bytes.is_empty() {
        return Err(malformed("the file is empty".into()));
    }
    let json = if bytes.starts_with(b"glTF") {
        gltf::Glb::from_slice(bytes)
            .map_err(|e| malformed(e.to_string()))?
            .json
    } else {
        std::borrow::Cow::Borrowed(bytes)
    };
    // Not JSON at all: the parser below says so in its own words.
    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(&json) {
        check::document(&v).map_err(invalid)?;
    }
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| malformed(e.to_string()))?;
    let mut loader = Loader {
        path,
        base,
        doc: &gltf.document,
        buffers: Vec::new(),
        report: LoadReport::default(),
        textures: Vec::new(),
        texture_map: HashMap::new(),
    };
    loader.load_buffers(gltf.blob.clone())?;
    let mut scene = loader.build(name)?;
    limits::scene(&scene).map_err(invalid)?;
    let emissive = scene
        .materials
        .iter()
        .any(|m| m.emission.max_element() > 0.0);
    if let Some(note) = emissive
        .then(|| coincident::note(&scene.world(0.0)))
        .flatten()
    {
        scene.report.notes.push(note);
    }
    Ok(scene)
}

struct Loader<'a> {
    path: &'a Path,
    base: &'a Path,
    doc: &'a gltf::Document,
    buffers: Vec<Vec<u8>>,
    report: LoadReport,
    textures: Vec<Texture>,
    texture_map: HashMap<usize, usize>,
}

impl Loader<'_> {
    fn invalid(&self, message: impl Into<String>) -> LoadError {
        LoadError::Invalid {
            path: self.path.to_owned(),
            message: message.into(),
        }
    }

    fn reference(&self, what: &'static str, uri: &str, message: impl Into<String>) -> LoadError {
        let uri = if uri.len() > 80 {
            format!("{}…", &uri[..uri.floor_char_boundary(60)])
        } else {
            uri.into()
        };
        LoadError::Reference {
            path: self.path.to_owned(),
            what,
            uri,
            message: message.into(),
        }
    }

    /// Reads a URI: a base64 `data:` URI or a path relative to the file.
    fn read_uri(&self, what: &'static str, uri: &str) -> Result<Vec<u8>, LoadError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or_else(|| self.reference(what, uri, "only base64 data URIs are supported"))?;
            return base64::engine::general_purpose::STANDARD
                .decode(data.trim())
                .map_err(|e| self.reference(what, uri, format!("bad base64: {e}")));
        }
        if uri.contains("://") && !uri.starts_with("file://") {
            return Err(self.reference(
                what,
                uri,
                "only relative paths and data URIs are supported",
            ));
        }
        let rel = uri.strip_prefix("file://").unwrap_or(uri);
        let decoded = percent_decode(rel)
            .ok_or_else(|| self.reference(what, uri, "bad %-escape in the URI"))?;
        let file = self.base.join(decoded);
        std::fs::read(&file)
            .map_err(|e| self.reference(what, uri, format!("{} ({})", e, file.display())))
    }

    fn load_buffers(&mut self, mut blob: Option<Vec<u8>>) -> Result<(), LoadError> {
        for buffer in self.doc.buffers() {
            let (data, uri) = match buffer.source() {
                gltf::buffer::Source::Bin => {
                    let d = blob
                        .take()
                        .ok_or_else(|| self.invalid("the GLB file has no binary chunk"))?;
                    (d, "GLB binary chunk".to_string())
                }
                gltf::buffer::Source::Uri(uri) => (self.read_uri("buffer", uri)?, uri.to_string()),
            };
            if data.len() < buffer.length() {
                return Err(self.reference(
                    "buffer",
                    &uri,
                    format!(
                        "it has {} bytes but byteLength is {} (truncated?)",
                        data.len(),
                        buffer.length()
                    ),
                ));
            }
            self.buffers.push(data);
        }
        Ok(())
    }

    fn build(mut self, name: String) -> Result<Scene, LoadError> {
        let doc = self.doc;
        for ext in doc.extensions_used() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                self.report.ignore(ext);
            }
        }
        let scene_count = doc.scenes().len();
        let scene = match doc.default_scene() {
            Some(s) => s,
            None => {
                let s = doc
                    .scenes()
                    .next()
                    .ok_or_else(|| self.invalid("the file contains no scene"))?;
                if scene_count > 0 {
                    self.report
                        .notes
                        .push("no default scene is set; using scene 0".into());
                }
                s
            }
        };
        if scene_count > 1 {
            self.report.notes.push(format!(
                "the file has {scene_count} scenes; using scene {}",
                scene.index()
            ));
        }
        if doc.skins().len() > 0 {
            self.report
                .ignored
                .insert("skins".into(), doc.skins().len());
        }
        for cam in doc.cameras() {
            if let gltf::camera::Projection::Orthographic(_) = cam.projection() {
                self.report.ignore("orthographic cameras");
            }
        }

        // Materials: the file's, then the glTF default material.
        let mut materials = Vec::new();
        for m in doc.materials() {
            materials.push(self.material(&m)?);
        }
        let default_material = materials.len();
        materials.push(Material::DEFAULT);

        let mut meshes = Vec::new();
        for mesh in doc.meshes() {
            let mut prims = Vec::new();
            for prim in mesh.primitives() {
                if let Some(p) = self.primitive(&mesh, &prim, default_material)? {
                    prims.push(p);
                }
            }
            if mesh.weights().is_some() || mesh.primitives().any(|p| p.morph_targets().len() > 0) {
                self.report.ignore("morph targets");
            }
            meshes.push(prims);
        }

        let mut cameras = Vec::new();
        let mut camera_map = HashMap::new();
        for cam in doc.cameras() {
            if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                camera_map.insert(cam.index(), cameras.len());
                let yfov = p.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    return Err(
                        self.invalid(format!("camera {} has an invalid yfov {yfov}", cam.index()))
                    );
                }
                let (znear, zfar) = (p.znear(), p.zfar());
                if !(znear.is_finite() && znear > 0.0)
                    || zfar.is_some_and(|f| !(f.is_finite() && f > znear))
                {
                    return Err(self.invalid(format!(
                        "camera {} has invalid clip planes (znear {znear}, zfar {zfar:?})",
                        cam.index()
                    )));
                }
                cameras.push(Perspective { yfov, znear, zfar });
            }
        }

        let mut lights = Vec::new();
        if let Some(ls) = doc.lights() {
            for l in ls {
                let intensity = Vec3::from_array(l.color()) * l.intensity();
                if !intensity.is_finite() || intensity.min_element() < 0.0 {
                    return Err(self.invalid(format!(
                        "light {} has an invalid colour or intensity",
                        l.index()
                    )));
                }
                if l.range().is_some() {
                    self.report
                        .ignore("light range (inverse-square falloff is used)");
                }
                let kind = match l.kind() {
                    gltf::khr_lights_punctual::Kind::Point => LightKind::Point,
                    gltf::khr_lights_punctual::Kind::Directional => LightKind::Directional,
                    gltf::khr_lights_punctual::Kind::Spot {
                        inner_cone_angle,
                        outer_cone_angle,
                    } => {
                        let half_pi = std::f32::consts::FRAC_PI_2;
                        if !(0.0 <= inner_cone_angle
                            && inner_cone_angle < outer_cone_angle
                            && outer_cone_angle <= half_pi)
                        {
                            return Err(self.invalid(format!(
                                "spot light {} needs 0 <= innerConeAngle < outerConeAngle <= π/2 \
                                 (has {inner_cone_angle} and {outer_cone_angle})",
                                l.index()
                            )));
                        }
                        LightKind::Spot {
                            inner: inner_cone_angle,
                            outer: outer_cone_angle,
                        }
                    }
                };
                lights.push(PunctualLight { kind, intensity });
            }
        }

        let mut nodes = Vec::new();
        for n in doc.nodes() {
            let local = match n.transform() {
                gltf::scene::Transform::Matrix { matrix } => {
                    let m = Mat4::from_cols_array_2d(&matrix);
                    if !m.is_finite() {
                        return Err(
                            self.invalid(format!("node {} has a non-finite matrix", n.index()))
                        );
                    }
                    Local::Matrix(m)
                }
                gltf::scene::Transform::Decomposed {
                    translation,
                    rotation,
                    scale,
                } => {
                    let trs = Trs {
                        translation: Vec3::from_array(translation),
                        rotation: Quat::from_array(rotation),
                        scale: Vec3::from_array(scale),
                    };
                    if !(trs.translation.is_finite()
                        && trs.rotation.is_finite()
                        && trs.scale.is_finite())
                    {
                        return Err(
                            self.invalid(format!("node {} has a non-finite transform", n.index()))
                        );
                    }
                    let rotation = if trs.rotation.length_squared() > 0.0 {
                        trs.rotation.normalize()
                    } else {
                        Quat::IDENTITY
                    };
                    Local::Trs(Trs { rotation, ..trs })
                }
            };
            nodes.push(Node {
                name: n.name().map(str::to_owned),
                children: n.children().map(|c| c.index()).collect(),
                local,
                mesh: n.mesh().map(|m| m.index()),
                camera: n.camera().and_then(|c| camera_map.get(&c.index()).copied()),
                light: n.light().map(|l| l.index()),
            });
        }
        let roots: Vec<usize> = scene.nodes().map(|n| n.index()).collect();
        check_acyclic(&nodes, &roots)
            .map_err(|n| self.invalid(format!("node {n} is its own ancestor")))?;

        let animation = self.animation()?;

        let mut scene = Scene {
            name,
            textures: Arc::from(std::mem::take(&mut self.textures)),
            materials: Arc::from(materials),
            meshes,
            nodes,
            roots,
            lights,
            cameras,
            animation,
            sky: None,
            sun: None,
            report: self.report,
            anchor: glam::DVec3::ZERO,
        };
        scene.anchor = scene.bounds_centre();
        Ok(scene)
    }

    fn material(&mut self, m: &gltf::Material) -> Result<Material, LoadError> {
        let pbr = m.pbr_metallic_roughness();
        if pbr.metallic_factor() > 0.0 || pbr.metallic_roughness_texture().is_some() {
            self.report.ignore("metallic-roughness");
        }
        if m.normal_texture().is_some() {
            self.report.ignore("normal maps");
        }
        if m.occlusion_texture().is_some() {
            self.report.ignore("occlusion maps");
        }
        let alpha_cutoff = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => None,
            gltf::material::AlphaMode::Mask => Some(m.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => {
                self.report
                    .ignore("alpha blending (read as alphaMode MASK at 0.5)");
                Some(0.5)
            }
        };
        let bc = Vec4::from_array(pbr.base_color_factor());
        let albedo = bc.truncate();
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emission = Vec3::from_array(m.emissive_factor()) * strength;
        // glTF draws a double-sided material's back faces too, and its
        // emission with them; bounce's emitters light from the front only.
        if m.double_sided() && (emission.max_element() > 0.0 || m.emissive_texture().is_some()) {
            self.report
                .ignore("back-face emission of double-sided materials (emitters light from their front faces only)");
        }
        let label = m.index().map_or("default".to_string(), |i| i.to_string());
        if !albedo.is_finite()
            || albedo.min_element() < 0.0
            || !emission.is_finite()
            || emission.min_element() < 0.0
        {
            return Err(self.invalid(format!(
                "material {label} has a negative or non-finite colour"
            )));
        }
        if !bc.w.is_finite() || alpha_cutoff.is_some_and(|c| !c.is_finite()) {
            return Err(self.invalid(format!(
                "material {label} has a non-finite alpha or alphaCutoff"
            )));
        }
        if albedo.max_element() > 1.0 {
            return Err(self.invalid(format!(
                "material {label} has a base colour above 1, which creates energy"
            )));
        }
        let albedo_texture = match pbr.base_color_texture() {
            Some(info) => self.texture(&info)?,
            None => None,
        };
        let emission_texture = match m.emissive_texture() {
            Some(info) => self.texture(&info)?,
            None => None,
        };
        Ok(Material {
            name: m.name().map(str::to_owned),
            albedo,
            albedo_texture,
            emission,
            emission_texture,
            alpha: bc.w.clamp(0.0, 1.0),
            alpha_cutoff,
        })
    }
}

/// `s` cut to at most `max` bytes (at a character boundary), marked "…".
fn shorten(s: &str, max: usize) -> String {
    if s.len() <= max {
        s.to_string()
    } else {
        format!("{}…", &s[..s.floor_char_boundary(max)])
    }
}

fn check_acyclic(nodes: &[Node], roots: &[usize]) -> Result<(), usize> {
    // 0 = unseen, 1 = on the current path, 2 = done. Iterative: files can nest deeply.
    let mut state = vec![0u8; nodes.len()];
    for &r in roots {
        if state[r] == 2 {
            continue;
        }
        let mut stack = vec![(r, 0usize)];
        state[r] = 1;
        while let Some(&mut (n, ref mut next)) = stack.last_mut() {
            if let Some(&c) = nodes[n].children.get(*next) {
                *next += 1;
                match state[c] {
                    1 => return Err(c),
                    0 => {
                        state[c] = 1;
                        stack.push((c, 0));
                    }
                    _ => {}
                }
            } else {
                state[n] = 2;
                stack.pop();
            }
        }
    }
    Ok(())
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("bad%2"), None);
        assert_eq!(percent_decode("bad%zz"), None);
    }
}
