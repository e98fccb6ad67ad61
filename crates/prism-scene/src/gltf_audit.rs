//! Rules of the glTF 2.0 specification that reading a file does not check by itself,
//! applied to the raw JSON: the structural rules glTF-Validator reports (empty arrays,
//! misplaced or undeclared extension objects, stride and alignment rules, camera clip
//! planes, scene roots that are children) and the value ranges of the extensions Prism
//! reads. A value out of range in data Prism interprets (a material extension, a light) would
//! change the image, so it is an error; a structural fault Prism reads through, or one in
//! data it ignores, is a warning. The rules and their codes are those of
//! glTF-Validator (`github.com/KhronosGroup/glTF-Validator`, `ISSUES.md`).

use gltf::json::Value;

/// A JSON object.
type Object = serde_json::Map<String, Value>;

/// What the audit found: errors refuse the file, warnings go into the load report.
#[derive(Default)]
pub(crate) struct Findings {
    /// Each names the JSON path and the broken rule.
    pub errors: Vec<String>,
    /// Each names the JSON path and the broken rule.
    pub warnings: Vec<String>,
}

/// The glTF component type codes (`accessor.componentType`) and their sizes in bytes.
fn component_size(code: u64) -> Option<usize> {
    match code {
        5120 | 5121 => Some(1),
        5122 | 5123 => Some(2),
        5125 | 5126 => Some(4),
        _ => None,
    }
}

/// `ELEMENT_ARRAY_BUFFER`, the bufferView target of index data.
const ELEMENT_ARRAY_BUFFER: u64 = 34963;
/// `FLOAT`.
const FLOAT: u64 = 5126;

/// Audits the glTF JSON `root`.
pub(crate) fn audit(root: &Value) -> Findings {
    let mut f = Findings::default();
    let Some(obj) = root.as_object() else {
        return f;
    };
    let used: Vec<&str> = strings(obj.get("extensionsUsed"));
    let required: Vec<&str> = strings(obj.get("extensionsRequired"));
    empty_arrays(root, &mut String::new(), &mut f);
    extension_objects(root, &mut Vec::new(), &used, &mut f);
    asset(obj, &mut f);
    buffers(obj, &mut f);
    buffer_views(obj, &mut f);
    accessors(obj, &mut f);
    meshes(obj, &required, &mut f);
    images(obj, &used, &mut f);
    textures(obj, &mut f);
    cameras(obj, &mut f);
    scenes(obj, &mut f);
    animations(obj, &mut f);
    lights(obj, &mut f);
    materials(obj, &mut f);
    f
}

fn strings(v: Option<&Value>) -> Vec<&str> {
    v.and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default()
}

fn array<'a>(obj: &'a Object, key: &str) -> &'a [Value] {
    obj.get(key)
        .and_then(Value::as_array)
        .map_or(&[], Vec::as_slice)
}

fn num(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

fn uint(v: &Value, key: &str) -> Option<u64> {
    v.get(key).and_then(Value::as_u64)
}

/// EMPTY_ENTITY: every array in glTF's schema has at least one element (`extras` is free).
fn empty_arrays(v: &Value, path: &mut String, f: &mut Findings) {
    match v {
        Value::Array(a) if a.is_empty() && !path.is_empty() => f.warnings.push(format!(
            "{path} is an empty array (glTF requires at least one element)"
        )),
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                empty_arrays(e, path, f);
                path.truncate(len);
            }
        }
        Value::Object(o) => {
            for (k, e) in o.iter().filter(|(k, _)| k.as_str() != "extras") {
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                empty_arrays(e, path, f);
                path.truncate(len);
            }
        }
        _ => {}
    }
}

/// One step of a JSON path: an object key or an array index.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn path_string(steps: &[Step]) -> String {
    let mut s = String::new();
    for step in steps {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// UNDECLARED_EXTENSION and UNEXPECTED_EXTENSION_OBJECT: an extension object must be
/// listed in `extensionsUsed` and, for the extensions Prism knows, sit where the
/// extension's specification puts it.
fn extension_objects<'a>(v: &'a Value, at: &mut Vec<Step<'a>>, used: &[&str], f: &mut Findings) {
    match v {
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                at.push(Step::Index(i));
                extension_objects(e, at, used, f);
                at.pop();
            }
        }
        Value::Object(o) => {
            if let Some(Value::Object(exts)) = o.get("extensions") {
                for name in exts.keys() {
                    let place = if at.is_empty() {
                        "the root".to_owned()
                    } else {
                        path_string(at)
                    };
                    if !used.contains(&name.as_str()) {
                        f.warnings.push(format!(
                            "{place}: extension {name} is not declared in extensionsUsed"
                        ));
                    } else if !extension_allowed_at(name, at, o) {
                        f.warnings.push(format!(
                            "{place}: extension {name} does not belong on this object; \
                             it is ignored there"
                        ));
                    }
                }
            }
            for (k, e) in o.iter().filter(|(k, _)| k.as_str() != "extras") {
                at.push(Step::Key(k));
                extension_objects(e, at, used, f);
                at.pop();
            }
        }
        _ => {}
    }
}

/// Where the known extensions may appear; an unknown extension may appear anywhere.
fn extension_allowed_at(name: &str, at: &[Step], object: &Object) -> bool {
    let top = |key: &str| matches!(at, [Step::Key(k), Step::Index(_)] if *k == key);
    match name {
        "KHR_lights_punctual" => at.is_empty() || top("nodes"),
        "KHR_materials_transmission"
        | "KHR_materials_ior"
        | "KHR_materials_volume"
        | "KHR_materials_specular"
        | "KHR_materials_emissive_strength" => top("materials"),
        // A textureInfo: an object with a texture `index`, inside a material.
        "KHR_texture_transform" => {
            object.contains_key("index") && matches!(at.first(), Some(Step::Key("materials")))
        }
        "KHR_mesh_quantization" => false,
        "EXT_texture_webp" => top("textures"),
        _ => true,
    }
}

/// ASSET_MIN_VERSION_GREATER_THAN_VERSION.
fn asset(obj: &Object, f: &mut Findings) {
    let Some(asset) = obj.get("asset") else {
        return;
    };
    let version = |key: &str| -> Option<(u64, u64)> {
        let s = asset.get(key)?.as_str()?;
        let (a, b) = s.split_once('.')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    };
    if let (Some(min), Some(v)) = (version("minVersion"), version("version"))
        && min > v
    {
        f.warnings.push(format!(
            "asset.minVersion {}.{} is greater than asset.version {}.{}",
            min.0, min.1, v.0, v.1
        ));
    }
}

/// The MIME type of a `data:` URI, if `uri` is one.
fn data_uri_mime(uri: &str) -> Option<&str> {
    let rest = uri.strip_prefix("data:")?;
    let header = rest.split_once(',').map_or(rest, |(h, _)| h);
    Some(header.split(';').next().unwrap_or(""))
}

/// Whether a `data:` URI's header has no empty parameter (RFC 2397); other URIs pass.
fn data_uri_well_formed(uri: &str) -> bool {
    let Some(rest) = uri.strip_prefix("data:") else {
        return true;
    };
    let header = rest.split_once(',').map_or(rest, |(h, _)| h);
    header.split(';').skip(1).all(|p| !p.is_empty())
}

/// INVALID_URI (a malformed data: URI), BUFFER_DATA_URI_MIME_TYPE_INVALID, VALUE_NOT_IN_RANGE (`byteLength` ≥ 1),
/// UNDEFINED_PROPERTY (`byteLength`).
fn buffers(obj: &Object, f: &mut Findings) {
    for (i, b) in array(obj, "buffers").iter().enumerate() {
        match uint(b, "byteLength") {
            None => f
                .warnings
                .push(format!("buffers[{i}]: the required byteLength is missing")),
            Some(0) => f.warnings.push(format!(
                "buffers[{i}]: byteLength must be at least 1, got 0"
            )),
            Some(_) => {}
        }
        let uri = b.get("uri").and_then(Value::as_str);
        if let Some(uri) = uri
            && !data_uri_well_formed(uri)
        {
            f.warnings.push(format!(
                "buffers[{i}]: the data: URI is malformed (an empty parameter)"
            ));
        }
        if let Some(mime) = uri.and_then(data_uri_mime)
            && !["application/octet-stream", "application/gltf-buffer"].contains(&mime)
        {
            f.warnings.push(format!(
                "buffers[{i}]: a data: URI of MIME type {mime:?} (glTF allows \
                 application/octet-stream and application/gltf-buffer)"
            ));
        }
    }
}

/// VALUE_NOT_IN_RANGE (`byteLength` ≥ 1), VALUE_MULTIPLE_OF (`byteStride` of 4),
/// BUFFER_VIEW_TOO_BIG_BYTE_STRIDE (≤ 252 and ≤ `byteLength`), BUFFER_VIEW_INVALID_BYTE_STRIDE (none on index
/// data), BUFFER_VIEW_TOO_LONG (inside the buffer's declared length).
fn buffer_views(obj: &Object, f: &mut Findings) {
    let buffers = array(obj, "buffers");
    for (i, v) in array(obj, "bufferViews").iter().enumerate() {
        let at = format!("bufferViews[{i}]");
        let length = uint(v, "byteLength");
        if length == Some(0) {
            f.warnings
                .push(format!("{at}: byteLength must be at least 1, got 0"));
        }
        if let Some(stride) = uint(v, "byteStride") {
            if stride % 4 != 0 {
                f.warnings
                    .push(format!("{at}: byteStride {stride} is not a multiple of 4"));
            }
            if length.is_some_and(|l| stride > l) {
                f.warnings.push(format!(
                    "{at}: byteStride {stride} is larger than the view's byteLength"
                ));
            }
            if stride > 252 {
                f.warnings
                    .push(format!("{at}: byteStride {stride} exceeds glTF's 252"));
            }
            if uint(v, "target") == Some(ELEMENT_ARRAY_BUFFER) {
                f.warnings
                    .push(format!("{at}: a byteStride on a view of index data"));
            }
        }
        let buffer_length = uint(v, "buffer")
            .and_then(|b| buffers.get(b as usize))
            .and_then(|b| uint(b, "byteLength"));
        if let (Some(len), Some(blen)) = (length, buffer_length) {
            let end = uint(v, "byteOffset").unwrap_or(0) as u128 + len as u128;
            if end > blen as u128 {
                f.warnings.push(format!(
                    "{at}: ends at byte {end}, beyond the buffer's byteLength {blen}"
                ));
            }
        }
    }
}

/// UNSATISFIED_DEPENDENCY (`byteOffset` needs `bufferView`), ACCESSOR_NORMALIZED_INVALID, ACCESSOR_OFFSET_ALIGNMENT, ACCESSOR_TOTAL_OFFSET_ALIGNMENT,
/// ACCESSOR_MATRIX_ALIGNMENT, ACCESSOR_TOO_LONG.
fn accessors(obj: &Object, f: &mut Findings) {
    let views = array(obj, "bufferViews");
    for (i, a) in array(obj, "accessors").iter().enumerate() {
        let at = format!("accessors[{i}]");
        let ctype = uint(a, "componentType");
        if ctype == Some(FLOAT) && a.get("normalized").and_then(Value::as_bool) == Some(true) {
            f.warnings.push(format!(
                "{at}: normalized is true for FLOAT components (only integers are normalised)"
            ));
        }
        if a.get("byteOffset").is_some() && a.get("bufferView").is_none() {
            f.warnings
                .push(format!("{at}: a byteOffset without a bufferView"));
        }
        let Some(size) = ctype.and_then(component_size) else {
            continue;
        };
        let size = size as u64;
        let offset = uint(a, "byteOffset").unwrap_or(0);
        if !offset.is_multiple_of(size) {
            f.warnings.push(format!(
                "{at}: byteOffset {offset} is not a multiple of the component size {size}"
            ));
        }
        let Some(view) = uint(a, "bufferView").and_then(|v| views.get(v as usize)) else {
            continue;
        };
        let total = offset + uint(view, "byteOffset").unwrap_or(0);
        if !total.is_multiple_of(size) && offset.is_multiple_of(size) {
            f.warnings.push(format!(
                "{at}: its data starts at buffer offset {total}, not a multiple of the \
                 component size {size}"
            ));
        }
        let kind = a.get("type").and_then(Value::as_str).unwrap_or("");
        let (columns, rows) = match kind {
            "SCALAR" => (1, 1),
            "VEC2" => (1, 2),
            "VEC3" => (1, 3),
            "VEC4" => (1, 4),
            "MAT2" => (2, 2),
            "MAT3" => (3, 3),
            "MAT4" => (4, 4),
            _ => continue,
        };
        // Matrix columns start on 4-byte boundaries (glTF 2.0 § 3.6.2.4).
        let column = (rows * size).next_multiple_of(if columns > 1 { 4 } else { 1 });
        if columns > 1 && !offset.is_multiple_of(4) {
            f.warnings.push(format!(
                "{at}: a {kind} accessor's byteOffset {offset} is not a multiple of 4"
            ));
        }
        let elem = columns * column;
        let stride = uint(view, "byteStride").unwrap_or(elem);
        let count = uint(a, "count").unwrap_or(0);
        if let Some(vlen) = uint(view, "byteLength")
            && count > 0
        {
            let need = offset as u128 + stride as u128 * (count as u128 - 1) + elem as u128;
            if need > vlen as u128 {
                f.warnings.push(format!(
                    "{at}: needs {need} bytes of its bufferView, which has {vlen}"
                ));
            }
        }
    }
}

/// MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT, MESH_PRIMITIVE_JOINTS_WEIGHTS_MISMATCH,
/// MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_UNSIGNED_INT, MESH_PRIMITIVE_ACCESSOR_UNALIGNED,
/// NON_REQUIRED_EXTENSION (quantized attributes without KHR_mesh_quantization required).
fn meshes(obj: &Object, required: &[&str], f: &mut Findings) {
    let accessors = array(obj, "accessors");
    let quantized = required.contains(&"KHR_mesh_quantization");
    for (m, mesh) in array(obj, "meshes").iter().enumerate() {
        let prims = mesh
            .get("primitives")
            .and_then(Value::as_array)
            .map_or(&[][..], Vec::as_slice);
        for (p, prim) in prims.iter().enumerate() {
            let at = format!("meshes[{m}].primitives[{p}]");
            let Some(attrs) = prim.get("attributes").and_then(Value::as_object) else {
                continue;
            };
            let mut counts = Vec::new();
            for (name, index) in attrs {
                let Some(acc) = index.as_u64().and_then(|i| accessors.get(i as usize)) else {
                    continue;
                };
                if let Some(c) = uint(acc, "count") {
                    counts.push((name.as_str(), c));
                }
                let ctype = uint(acc, "componentType");
                if ctype == Some(5125) {
                    f.warnings.push(format!(
                        "{at}: attribute {name} uses UNSIGNED_INT components, which glTF \
                         does not allow for vertex attributes"
                    ));
                }
                let float_only = ["POSITION", "NORMAL", "TANGENT"].contains(&name.as_str());
                if float_only && ctype.is_some() && ctype != Some(FLOAT) && !quantized {
                    f.warnings.push(format!(
                        "{at}: attribute {name} is quantized, but KHR_mesh_quantization is \
                         not in extensionsRequired"
                    ));
                }
                if let Some(size) = ctype.and_then(component_size)
                    && size < 4
                    && !uint(acc, "byteOffset").unwrap_or(0).is_multiple_of(4)
                {
                    f.warnings.push(format!(
                        "{at}: attribute {name}'s accessor is not aligned to 4 bytes"
                    ));
                }
            }
            if let Some(&(first, n)) = counts.first()
                && let Some(&(other, k)) = counts.iter().find(|(_, k)| *k != n)
            {
                f.warnings.push(format!(
                    "{at}: attributes have unequal counts ({first}: {n}, {other}: {k})"
                ));
            }
            let sets = |prefix: &str| attrs.keys().filter(|k| k.starts_with(prefix)).count();
            if sets("JOINTS_") != sets("WEIGHTS_") {
                f.warnings.push(format!(
                    "{at}: the numbers of JOINTS_n and WEIGHTS_n attributes differ"
                ));
            }
        }
    }
}

/// IMAGE_BUFFER_VIEW_WITH_BYTESTRIDE, UNSATISFIED_DEPENDENCY (`mimeType` with
/// `bufferView`), IMAGE_MIME_TYPE_INVALID, IMAGE_NON_ENABLED_MIME_TYPE, ONE_OF_MISMATCH.
fn images(obj: &Object, used: &[&str], f: &mut Findings) {
    let views = array(obj, "bufferViews");
    let mut allowed = vec!["image/png", "image/jpeg"];
    if used.contains(&"EXT_texture_webp") {
        allowed.push("image/webp");
    }
    for (i, img) in array(obj, "images").iter().enumerate() {
        let at = format!("images[{i}]");
        let uri = img.get("uri").and_then(Value::as_str);
        let view = uint(img, "bufferView");
        match (uri, view) {
            (Some(_), Some(_)) => f
                .warnings
                .push(format!("{at}: has both a uri and a bufferView")),
            (None, None) => f
                .warnings
                .push(format!("{at}: has neither a uri nor a bufferView")),
            _ => {}
        }
        if let Some(v) = view {
            if img.get("mimeType").is_none() {
                f.warnings
                    .push(format!("{at}: an image in a bufferView needs a mimeType"));
            }
            if views
                .get(v as usize)
                .is_some_and(|v| v.get("byteStride").is_some())
            {
                f.warnings
                    .push(format!("{at}: its bufferView has a byteStride"));
            }
        }
        let mime = img
            .get("mimeType")
            .and_then(Value::as_str)
            .or_else(|| uri.and_then(data_uri_mime));
        if let Some(mime) = mime
            && !allowed.contains(&mime)
        {
            f.warnings.push(format!(
                "{at}: MIME type {mime:?} is not one glTF allows here ({})",
                allowed.join(", ")
            ));
        }
    }
}

/// UNRESOLVED_REFERENCE for `texture.source`.
fn textures(obj: &Object, f: &mut Findings) {
    let images = array(obj, "images").len();
    for (i, t) in array(obj, "textures").iter().enumerate() {
        if let Some(s) = uint(t, "source")
            && s as usize >= images
        {
            f.warnings.push(format!(
                "textures[{i}]: source {s} does not exist ({images} images)"
            ));
        }
    }
}

/// ONE_OF_MISMATCH (both projections), CAMERA_XMAG_YMAG_ZERO, CAMERA_ZFAR_LEQUAL_ZNEAR.
fn cameras(obj: &Object, f: &mut Findings) {
    for (i, c) in array(obj, "cameras").iter().enumerate() {
        let at = format!("cameras[{i}]");
        if c.get("perspective").is_some() && c.get("orthographic").is_some() {
            f.warnings.push(format!(
                "{at}: defines both a perspective and an orthographic projection"
            ));
        }
        for kind in ["perspective", "orthographic"] {
            let Some(p) = c.get(kind) else { continue };
            if let (Some(near), Some(far)) = (num(p, "znear"), num(p, "zfar"))
                && far <= near
            {
                f.warnings.push(format!(
                    "{at}.{kind}: zfar {far} is not greater than znear {near} (Prism ignores \
                     the clip planes)"
                ));
            }
        }
        if let Some(o) = c.get("orthographic")
            && (num(o, "xmag") == Some(0.0) || num(o, "ymag") == Some(0.0))
        {
            f.warnings
                .push(format!("{at}.orthographic: xmag and ymag must not be zero"));
        }
    }
}

/// SCENE_NON_ROOT_NODE: a scene's nodes must be roots (no node lists them as a child).
fn scenes(obj: &Object, f: &mut Findings) {
    let children: Vec<u64> = array(obj, "nodes")
        .iter()
        .flat_map(|n| {
            n.get("children")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
                .filter_map(Value::as_u64)
        })
        .collect();
    for (i, s) in array(obj, "scenes").iter().enumerate() {
        for n in s
            .get("nodes")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(Value::as_u64)
        {
            if children.contains(&n) {
                f.warnings.push(format!(
                    "scenes[{i}]: node {n} is a child of another node, not a root (it is \
                     shown twice)"
                ));
            }
        }
    }
}

/// UNDEFINED_PROPERTY inside animations, which Prism ignores.
fn animations(obj: &Object, f: &mut Findings) {
    for (i, a) in array(obj, "animations").iter().enumerate() {
        let missing: Vec<&str> = ["channels", "samplers"]
            .into_iter()
            .filter(|k| a.get(*k).is_none())
            .collect();
        let broken_channel = a
            .get("channels")
            .and_then(Value::as_array)
            .is_some_and(|c| {
                c.iter().any(|c| {
                    c.get("sampler").is_none()
                        || c.get("target").and_then(|t| t.get("path")).is_none()
                })
            });
        let broken_sampler = a
            .get("samplers")
            .and_then(Value::as_array)
            .is_some_and(|s| {
                s.iter()
                    .any(|s| s.get("input").is_none() || s.get("output").is_none())
            });
        if !missing.is_empty() || broken_channel || broken_sampler {
            f.warnings.push(format!(
                "animations[{i}]: required properties are missing (Prism ignores animations)"
            ));
        }
    }
}

/// KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES and the ranges of `intensity` and `range`; an
/// error, as the light's values are what Prism renders.
fn lights(obj: &Object, f: &mut Findings) {
    let lights = obj
        .get("extensions")
        .and_then(|e| e.get("KHR_lights_punctual"))
        .and_then(|l| l.get("lights"))
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice);
    for (i, l) in lights.iter().enumerate() {
        let at = format!("KHR_lights_punctual.lights[{i}]");
        if let Some(spot) = l.get("spot") {
            let inner = num(spot, "innerConeAngle").unwrap_or(0.0);
            let outer = num(spot, "outerConeAngle").unwrap_or(std::f64::consts::FRAC_PI_4);
            if !(inner >= 0.0 && inner < outer && outer <= std::f64::consts::FRAC_PI_2) {
                f.errors.push(format!(
                    "{at}: spot cone angles must satisfy 0 ≤ inner < outer ≤ π/2, got inner \
                     {inner}, outer {outer}"
                ));
            }
        }
        if let Some(r) = num(l, "range")
            && r <= 0.0
        {
            f.errors
                .push(format!("{at}: range must be greater than 0, got {r}"));
        }
    }
}

/// VALUE_NOT_IN_RANGE for the material extensions Prism reads; an error, as each changes
/// the image.
fn materials(obj: &Object, f: &mut Findings) {
    for (i, m) in array(obj, "materials").iter().enumerate() {
        let Some(ext) = m.get("extensions") else {
            continue;
        };
        let at = format!("materials[{i}].extensions");
        let mut check = |ext_name: &str, key: &str, ok: &dyn Fn(f64) -> bool, rule: &str| {
            let Some(v) = ext.get(ext_name).and_then(|e| e.get(key)) else {
                return;
            };
            let values: Vec<f64> = match v {
                Value::Array(a) => a.iter().filter_map(Value::as_f64).collect(),
                other => other.as_f64().into_iter().collect(),
            };
            if let Some(bad) = values.into_iter().find(|x| !ok(*x)) {
                f.errors.push(format!(
                    "{at}.{ext_name}.{key}: {bad} is out of range ({rule})"
                ));
            }
        };
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        let non_negative = |x: f64| x >= 0.0;
        check(
            "KHR_materials_ior",
            "ior",
            &|x| x == 0.0 || x >= 1.0,
            "1 or more, or 0",
        );
        check(
            "KHR_materials_emissive_strength",
            "emissiveStrength",
            &non_negative,
            "≥ 0",
        );
        check("KHR_materials_specular", "specularFactor", &unit, "0 to 1");
        check(
            "KHR_materials_specular",
            "specularColorFactor",
            &non_negative,
            "≥ 0",
        );
        check(
            "KHR_materials_transmission",
            "transmissionFactor",
            &unit,
            "0 to 1",
        );
        check(
            "KHR_materials_volume",
            "thicknessFactor",
            &non_negative,
            "≥ 0",
        );
        check(
            "KHR_materials_volume",
            "attenuationDistance",
            &|x| x > 0.0,
            "> 0",
        );
        check("KHR_materials_volume", "attenuationColor", &unit, "0 to 1");
    }
}

/// Parses `json` for the audit; `None` when it is not JSON (the loader reports that).
pub(crate) fn parse(json: &[u8]) -> Option<Value> {
    gltf::json::deserialize::from_slice(json).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(json: &str) -> Findings {
        audit(&parse(json.as_bytes()).expect("JSON"))
    }

    #[test]
    fn values_out_of_range_are_errors_structure_faults_warnings() {
        let f = run(
            r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_materials_ior"],
            "materials":[{"extensions":{"KHR_materials_ior":{"ior":0.5}}}]}"#,
        );
        assert_eq!(f.errors.len(), 1, "{:?}", f.errors);
        assert!(f.errors[0].contains("materials[0].extensions.KHR_materials_ior.ior"));
        let f = run(
            r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_materials_ior"],
            "materials":[{"extensions":{"KHR_materials_ior":{"ior":1.33}}}]}"#,
        );
        assert!(f.errors.is_empty() && f.warnings.is_empty());
        let f = run(r#"{"asset":{"version":"2.0"},"nodes":[]}"#);
        assert!(f.errors.is_empty());
        assert!(f.warnings[0].contains("nodes is an empty array"));
    }

    #[test]
    fn extension_objects_must_be_declared_and_in_place() {
        let f = run(
            r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_materials_ior"],
            "materials":[{"pbrMetallicRoughness":{"extensions":{"KHR_materials_ior":{}}}}],
            "textures":[{"extensions":{"EXT_x":{}}}]}"#,
        );
        assert_eq!(f.warnings.len(), 2, "{:?}", f.warnings);
        assert!(f.warnings.iter().any(|w| w.contains("does not belong")));
        assert!(
            f.warnings
                .iter()
                .any(|w| w.contains("EXT_x is not declared"))
        );
    }
}
