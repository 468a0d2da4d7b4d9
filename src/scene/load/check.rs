//! Checks of a glTF file's JSON before the `gltf` crate sees it.
//!
//! The crate trusts some references: a primitive whose POSITION names a
//! missing accessor, an image with a bufferView and no mimeType, an
//! animation channel whose sampler does not exist, an accessor that reads
//! past its bufferView, or an enum value it cannot decode can make it panic
//! instead of reporting an error. Every index, enum and byte range the
//! loader relies on is checked here first, so that such files get a message
//! in the file's own terms ("mesh 0 primitive 0: POSITION refers to
//! accessor 7, but the file has 3 accessors"). `load_bytes` also contains
//! any panic left (see `mod.rs`), as a safety net.

use serde_json::{Map, Value};

/// Accessor elements at most (2²⁸: 3 GiB of VEC3 floats), before any is read.
pub const MAX_ACCESSOR_COUNT: u64 = 1 << 28;

type Json = Map<String, Value>;

/// The whole document. `Err` is the first problem found, in words.
pub fn document(root: &Value) -> Result<(), String> {
    let Some(root) = root.as_object() else {
        return Err("the top level is not a JSON object".into());
    };
    let c = Counts::of(root);
    index(root, "scene", "the default scene", "scene", c.scenes)?;
    for (i, s) in items(root, "scenes") {
        for n in list(s, "nodes") {
            index_value(n, &format!("scene {i}"), "node", c.nodes)?;
        }
    }
    for (i, n) in items(root, "nodes") {
        let what = format!("node {i}");
        for ch in list(n, "children") {
            index_value(ch, &what, "node", c.nodes)?;
        }
        index(n, "mesh", &what, "mesh", c.meshes)?;
        index(n, "camera", &what, "camera", c.cameras)?;
        index(n, "skin", &what, "skin", c.skins)?;
        if let Some(l) = ext(n, "KHR_lights_punctual") {
            index(l, "light", &what, "light", c.lights)?;
        }
    }
    for (i, m) in items(root, "meshes") {
        for (j, p) in items(m, "primitives") {
            primitive(p, &format!("mesh {i} primitive {j}"), &c)?;
        }
    }
    let views: Vec<(u64, u64, Option<u64>)> = items(root, "bufferViews")
        .map(|(_, v)| {
            (
                int(v, "byteOffset").unwrap_or(0),
                int(v, "byteLength").unwrap_or(0),
                int(v, "byteStride"),
            )
        })
        .collect();
    let buffers: Vec<u64> = items(root, "buffers")
        .map(|(_, b)| int(b, "byteLength").unwrap_or(0))
        .collect();
    for (i, v) in items(root, "bufferViews") {
        buffer_view(v, i, &buffers)?;
    }
    for (i, a) in items(root, "accessors") {
        accessor(a, i, &views)?;
    }
    for (i, im) in items(root, "images") {
        let what = format!("image {i}");
        index(im, "bufferView", &what, "bufferView", c.views)?;
        match (im.get("uri"), im.get("bufferView")) {
            (None, None) => return Err(format!("{what} has neither a uri nor a bufferView")),
            (_, Some(_)) if !im.get("mimeType").is_some_and(Value::is_string) => {
                return Err(format!(
                    "{what} is stored in a bufferView but has no mimeType"
                ));
            }
            _ => {}
        }
    }
    for (i, t) in items(root, "textures") {
        let what = format!("texture {i}");
        index(t, "sampler", &what, "sampler", c.samplers)?;
        index(t, "source", &what, "image", c.images)?;
    }
    for (i, s) in items(root, "samplers") {
        let what = format!("sampler {i}");
        one_of(s, "magFilter", &what, &[9728, 9729])?;
        one_of(s, "minFilter", &what, &[9728, 9729, 9984, 9985, 9986, 9987])?;
        one_of(s, "wrapS", &what, &[33071, 33648, 10497])?;
        one_of(s, "wrapT", &what, &[33071, 33648, 10497])?;
    }
    for (i, m) in items(root, "materials") {
        material(m, &format!("material {i}"), c.textures)?;
    }
    for (i, a) in items(root, "animations") {
        let what = format!("animation {i}");
        let samplers = count(a, "samplers");
        for (j, ch) in items(a, "channels") {
            let owner = format!("{what} channel {j}");
            match ch.get("sampler").map(Value::as_u64) {
                None => return Err(format!("{owner} has no sampler")),
                Some(Some(k)) if k >= samplers => {
                    return Err(format!(
                        "{owner} refers to sampler {k}, but {what} has {}",
                        plural("sampler", samplers)
                    ));
                }
                _ => {}
            }
            let what = owner;
            let Some(target) = ch.get("target").and_then(Value::as_object) else {
                return Err(format!("{what} has no target"));
            };
            index(target, "node", &what, "node", c.nodes)?;
            one_of_str(
                target,
                "path",
                &what,
                &["translation", "rotation", "scale", "weights"],
            )?;
        }
        for (j, s) in items(a, "samplers") {
            let what = format!("{what} sampler {j}");
            for k in ["input", "output"] {
                index(s, k, &what, "accessor", c.accessors)?;
                if s.get(k).is_none() {
                    return Err(format!("{what} has no {k}"));
                }
            }
            one_of_str(
                s,
                "interpolation",
                &what,
                &["LINEAR", "STEP", "CUBICSPLINE"],
            )?;
        }
    }
    for (i, s) in items(root, "skins") {
        let what = format!("skin {i}");
        for j in list(s, "joints") {
            index_value(j, &what, "node", c.nodes)?;
        }
        index(s, "skeleton", &what, "node", c.nodes)?;
        index(s, "inverseBindMatrices", &what, "accessor", c.accessors)?;
    }
    for (i, cam) in items(root, "cameras") {
        one_of_str(
            cam,
            "type",
            &format!("camera {i}"),
            &["perspective", "orthographic"],
        )?;
    }
    if let Some(l) = ext(root, "KHR_lights_punctual") {
        for (i, light) in items(l, "lights") {
            one_of_str(
                light,
                "type",
                &format!("light {i}"),
                &["point", "spot", "directional"],
            )?;
        }
    }
    Ok(())
}

/// How many of each thing the file has.
struct Counts {
    scenes: u64,
    nodes: u64,
    meshes: u64,
    cameras: u64,
    skins: u64,
    lights: u64,
    accessors: u64,
    views: u64,
    images: u64,
    samplers: u64,
    textures: u64,
    materials: u64,
}

impl Counts {
    fn of(root: &Json) -> Self {
        Self {
            scenes: count(root, "scenes"),
            nodes: count(root, "nodes"),
            meshes: count(root, "meshes"),
            cameras: count(root, "cameras"),
            skins: count(root, "skins"),
            lights: ext(root, "KHR_lights_punctual").map_or(0, |l| count(l, "lights")),
            accessors: count(root, "accessors"),
            views: count(root, "bufferViews"),
            images: count(root, "images"),
            samplers: count(root, "samplers"),
            textures: count(root, "textures"),
            materials: count(root, "materials"),
        }
    }
}

fn count(o: &Json, key: &str) -> u64 {
    o.get(key)
        .and_then(Value::as_array)
        .map_or(0, |a| a.len() as u64)
}

/// The objects of array `key` with their indices (non-objects are left to
/// the parser, which rejects them).
fn items<'a>(o: &'a Json, key: &str) -> impl Iterator<Item = (usize, &'a Json)> {
    o.get(key)
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
        .filter_map(|(i, v)| v.as_object().map(|m| (i, m)))
}

fn list<'a>(o: &'a Json, key: &str) -> impl Iterator<Item = &'a Value> {
    o.get(key).and_then(Value::as_array).into_iter().flatten()
}

fn ext<'a>(o: &'a Json, name: &str) -> Option<&'a Json> {
    o.get("extensions")?.as_object()?.get(name)?.as_object()
}

fn int(o: &Json, key: &str) -> Option<u64> {
    o.get(key).and_then(Value::as_u64)
}

/// A JSON value as a message shows it: at most 40 characters.
fn show(v: &Value) -> String {
    super::shorten(&v.to_string(), 40)
}

fn plural(what: &str, n: u64) -> String {
    if n == 1 {
        format!("1 {what}")
    } else if what.ends_with('h') {
        format!("{n} {what}es")
    } else {
        format!("{n} {what}s")
    }
}

/// `o[key]`, if present and a whole number, names one of `n` things.
fn index(o: &Json, key: &str, owner: &str, what: &str, n: u64) -> Result<(), String> {
    match o.get(key) {
        Some(v) => index_value(v, &format!("{owner}: {key}"), what, n),
        None => Ok(()),
    }
}

fn index_value(v: &Value, owner: &str, what: &str, n: u64) -> Result<(), String> {
    match v.as_u64() {
        Some(i) if i >= n => Err(format!(
            "{owner} refers to {what} {i}, but the file has {}",
            plural(what, n)
        )),
        // Not a whole number: the parser reports it.
        _ => Ok(()),
    }
}

fn one_of(o: &Json, key: &str, owner: &str, allowed: &[u64]) -> Result<(), String> {
    match o.get(key) {
        Some(v) if !v.as_u64().is_some_and(|x| allowed.contains(&x)) => Err(format!(
            "{owner}: {key} {} is not one of glTF's values ({})",
            show(v),
            allowed
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        )),
        _ => Ok(()),
    }
}

fn one_of_str(o: &Json, key: &str, owner: &str, allowed: &[&str]) -> Result<(), String> {
    match o.get(key) {
        Some(v) if !v.as_str().is_some_and(|x| allowed.contains(&x)) => Err(format!(
            "{owner}: {key} {} is not one of glTF's values ({})",
            show(v),
            allowed.join(", ")
        )),
        _ => Ok(()),
    }
}

fn primitive(p: &Json, what: &str, c: &Counts) -> Result<(), String> {
    if let Some(attrs) = p.get("attributes").and_then(Value::as_object) {
        for (name, v) in attrs {
            index_value(v, &format!("{what}: {name}"), "accessor", c.accessors)?;
        }
    }
    index(p, "indices", what, "accessor", c.accessors)?;
    index(p, "material", what, "material", c.materials)?;
    for (t, target) in list(p, "targets").enumerate() {
        for (name, v) in target.as_object().into_iter().flatten() {
            index_value(
                v,
                &format!("{what}: morph target {t} {name}"),
                "accessor",
                c.accessors,
            )?;
        }
    }
    one_of(p, "mode", what, &[0, 1, 2, 3, 4, 5, 6])
}

fn material(m: &Json, what: &str, textures: u64) -> Result<(), String> {
    let pbr = m.get("pbrMetallicRoughness").and_then(Value::as_object);
    let infos = [
        ("baseColorTexture", pbr),
        ("metallicRoughnessTexture", pbr),
        ("normalTexture", Some(m)),
        ("occlusionTexture", Some(m)),
        ("emissiveTexture", Some(m)),
    ];
    for (key, owner) in infos {
        if let Some(info) = owner.and_then(|o| o.get(key)).and_then(Value::as_object) {
            index(info, "index", &format!("{what} {key}"), "texture", textures)?;
        }
    }
    one_of_str(m, "alphaMode", what, &["OPAQUE", "MASK", "BLEND"])
}

fn buffer_view(v: &Json, i: usize, buffers: &[u64]) -> Result<(), String> {
    let what = format!("bufferView {i}");
    index(v, "buffer", &what, "buffer", buffers.len() as u64)?;
    let (Some(b), Some(len)) = (int(v, "buffer"), int(v, "byteLength")) else {
        return Ok(());
    };
    let offset = int(v, "byteOffset").unwrap_or(0);
    let size = buffers[b as usize];
    if offset.checked_add(len).is_none_or(|end| end > size) {
        return Err(format!(
            "{what} spans bytes {offset}..{} of buffer {b}, which has {size} bytes",
            offset.saturating_add(len)
        ));
    }
    if let Some(s) = int(v, "byteStride")
        && !(4..=252).contains(&s)
    {
        return Err(format!("{what}: byteStride {s} is outside glTF's 4..=252"));
    }
    Ok(())
}

/// Bytes of one component of `componentType`.
fn component_size(t: u64) -> Option<u64> {
    match t {
        5120 | 5121 => Some(1),
        5122 | 5123 => Some(2),
        5125 | 5126 => Some(4),
        _ => None,
    }
}

fn components(t: &str) -> Option<u64> {
    Some(match t {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => return None,
    })
}

fn accessor(a: &Json, i: usize, views: &[(u64, u64, Option<u64>)]) -> Result<(), String> {
    let what = format!("accessor {i}");
    index(a, "bufferView", &what, "bufferView", views.len() as u64)?;
    let ty = a.get("type");
    let comp = a.get("componentType");
    let (Some(comp), Some(ty)) = (comp, ty) else {
        return Err(format!("{what} needs a componentType and a type"));
    };
    let Some(csize) = comp.as_u64().and_then(component_size) else {
        return Err(format!(
            "{what}: componentType {} is not one of glTF's (5120, 5121, 5122, 5123, 5125, 5126)",
            show(comp)
        ));
    };
    let Some(n) = ty.as_str().and_then(components) else {
        return Err(format!(
            "{what}: type {} is not one of glTF's (SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3, MAT4)",
            show(ty)
        ));
    };
    let count = int(a, "count").unwrap_or(0);
    if count > MAX_ACCESSOR_COUNT {
        return Err(format!(
            "{what} claims {count} elements; bounce reads at most {MAX_ACCESSOR_COUNT}"
        ));
    }
    if let Some(vi) = int(a, "bufferView")
        && count > 0
    {
        let (_, len, stride) = views[vi as usize];
        let elem = csize * n;
        let stride = stride.unwrap_or(elem);
        if stride < elem {
            return Err(format!(
                "{what}: elements of {elem} bytes do not fit bufferView {vi}'s stride of {stride}"
            ));
        }
        let offset = int(a, "byteOffset").unwrap_or(0);
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        if end.is_none_or(|e| e > len) {
            return Err(format!(
                "{what}: {count} elements from byte {offset} run past the end of bufferView {vi} ({len} bytes)"
            ));
        }
    }
    if let Some(s) = a.get("sparse").and_then(Value::as_object) {
        let sc = int(s, "count").unwrap_or(0);
        if sc > count {
            return Err(format!("{what}: {sc} sparse values for {count} elements"));
        }
        for part in ["indices", "values"] {
            if let Some(p) = s.get(part).and_then(Value::as_object) {
                let owner = format!("{what} sparse {part}");
                index(p, "bufferView", &owner, "bufferView", views.len() as u64)?;
                let size = if part == "indices" {
                    let t = p.get("componentType").and_then(Value::as_u64);
                    match t {
                        Some(5121) => 1,
                        Some(5123) => 2,
                        Some(5125) => 4,
                        _ => {
                            return Err(format!(
                                "{owner}: componentType is not one of glTF's (5121, 5123, 5125)"
                            ));
                        }
                    }
                } else {
                    csize * n
                };
                if let Some(vi) = int(p, "bufferView") {
                    let len = views[vi as usize].1;
                    let offset = int(p, "byteOffset").unwrap_or(0);
                    let end = sc.checked_mul(size).and_then(|x| x.checked_add(offset));
                    if end.is_none_or(|e| e > len) {
                        return Err(format!(
                            "{owner}: {sc} entries run past the end of bufferView {vi} ({len} bytes)"
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn base() -> Value {
        json!({
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": 36}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": [{"mesh": 0}],
            "scenes": [{"nodes": [0]}]
        })
    }

    #[test]
    fn a_good_file_passes() {
        assert_eq!(document(&base()), Ok(()));
    }

    #[test]
    fn bad_references_are_named_in_the_files_terms() {
        let mut v = base();
        v["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7);
        assert_eq!(
            document(&v).unwrap_err(),
            "mesh 0 primitive 0: POSITION refers to accessor 7, but the file has 1 accessor"
        );
        let mut v = base();
        v["images"] = json!([{"bufferView": 0}]);
        assert!(document(&v).unwrap_err().contains("no mimeType"));
        let mut v = base();
        v["animations"] = json!([{"channels": [{"sampler": 3, "target": {"node": 0, "path": "scale"}}], "samplers": []}]);
        assert_eq!(
            document(&v).unwrap_err(),
            "animation 0 channel 0 refers to sampler 3, but animation 0 has 0 samplers"
        );
        let mut v = base();
        v["meshes"][0]["primitives"][0]["mode"] = json!(99);
        assert!(document(&v).unwrap_err().contains("mode 99"));
    }

    #[test]
    fn byte_ranges_are_checked_before_reading() {
        let mut v = base();
        v["accessors"][0]["count"] = json!(4);
        assert!(document(&v).unwrap_err().contains("run past the end"));
        let mut v = base();
        v["accessors"][0]["count"] = json!(1_000_000_000u64);
        assert!(
            document(&v)
                .unwrap_err()
                .contains("claims 1000000000 elements")
        );
        let mut v = base();
        v["bufferViews"][0]["byteStride"] = json!(4);
        assert!(document(&v).unwrap_err().contains("stride"));
        let mut v = base();
        v["bufferViews"][0]["byteLength"] = json!(u64::MAX);
        assert!(
            document(&v)
                .unwrap_err()
                .contains("buffer 0, which has 36 bytes")
        );
    }
}
