//! glTF 2.0 (`.gltf` with external or data-URI buffers, and `.glb`) → [`Scene`].
//!
//! The JSON is parsed and validated by the `gltf` crate; everything that touches binary
//! data — buffers, accessors (strides, sparse storage, normalised integers, accessors
//! without a buffer view), images — is read here with every bound checked, so a broken file
//! is an error that names the file and the JSON path, never a panic. The material mapping
//! onto Prism's Whitted materials is documented in `docs/materials.md`.

use crate::error::{LoadReport, SceneError};
use crate::framing;
use crate::gltf_animation::{Animations, Interpolation, Track};
use crate::gltf_audit;
use crate::image_texture;
use crate::load::{LoadOptions, read_bytes};
use crate::motion_keys;
use crate::scene::{Mesh, Scene};
use gltf::accessor::{DataType, Dimensions};
use gltf::json::validation::{Checked, Validate};
use prism_core::{
    Albedo, AlphaMask, DIFFUSE_SPECULARITY, EmissiveTexture, Environment, Instance, Light,
    MIRROR_SPECULARITY, Material, MetallicRoughnessMap, Motion, MotionTarget, NormalMap, Rgb,
    Texture, UvTransform, View, Wrap,
};
use prism_math::{Mat4, Quat, Vec2, Vec3, Vec4};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The extensions Prism reads. A file that *requires* any other is refused; one that only
/// uses another gets a warning.
pub const SUPPORTED_EXTENSIONS: [&str; 8] = [
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_volume",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_mesh_quantization",
];

/// The most elements one accessor may have (a guard against a `count` that would commit
/// gigabytes for an accessor without a buffer view).
const MAX_ACCESSOR_ELEMENTS: usize = 1 << 26;

/// Evenly spaced instants at which animated nodes are sampled over the shutter (the
/// animation's own keys inside the shutter are added).
const MOTION_SAMPLES: usize = 17;

/// The nodes from a root down to a node: index, rest `(translation, rotation, scale)` and
/// local matrix of each.
type Chain = Vec<(usize, (Vec3, Quat, Vec3), Mat4)>;

/// The deepest node hierarchy followed.
const MAX_NODE_DEPTH: usize = 256;

/// Loads the glTF or GLB document `bytes` read from `path`.
pub fn load_gltf(
    path: &Path,
    bytes: &[u8],
    options: &LoadOptions,
) -> Result<(Scene, LoadReport), SceneError> {
    // A last line of defence: the `gltf` crate's accessors `unwrap` in places validation
    // should make unreachable. A panic there is still reported as an error on this file.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Loader::new(path, bytes)?.run(options)
    })) {
        Ok(result) => result,
        Err(_) => Err(invalid(
            path,
            "the glTF reader failed on this file (a bug in Prism: please report it)".into(),
        )),
    }
}

fn invalid(path: &Path, message: String) -> SceneError {
    SceneError::Invalid {
        path: path.to_owned(),
        line: None,
        column: None,
        message,
    }
}

struct Loader<'p> {
    path: &'p Path,
    dir: PathBuf,
    doc: gltf::Document,
    blob: Option<Vec<u8>>,
    buffers: Vec<Option<Result<Vec<u8>, String>>>,
    warnings: Vec<String>,
    /// Ignored features: a message each, with how often it happened.
    ignored: BTreeMap<String, usize>,
    textures: Vec<Texture>,
    texture_cache: HashMap<(usize, bool), Option<u32>>,
    /// Which accessors and images were read for the scene; the others are checked at the
    /// end, so a broken one is reported although it does not change the image.
    accessors_read: Vec<bool>,
    images_read: Vec<bool>,
}

/// A glTF material as Prism renders it.
#[derive(Clone, Copy)]
struct MappedMaterial {
    material: Material,
    emission: Rgb,
    /// The whole material is cut away (`MASK` with a constant alpha below the cutoff).
    invisible: bool,
    /// Which `TEXCOORD_n` its texture reads.
    uv_set: u32,
    /// Its normal map (glTF `normalTexture`).
    normal_map: Option<NormalMap>,
    /// Its `alphaMode: BLEND` coverage factor (base colour alpha), if it blends.
    blend: Option<f32>,
    /// Its emissive texture (glTF `emissiveTexture`, sRGB-decoded), if it emits through one.
    emissive_texture: Option<EmissiveTexture>,
    /// It emits without an emissive texture: a light source (a lamp's bulb, a Cornell box's
    /// ceiling) rather than a glowing detail, so the scene gets no default light.
    lamp: bool,
}

impl<'p> Loader<'p> {
    fn new(path: &'p Path, bytes: &[u8]) -> Result<Self, SceneError> {
        let mut warnings = Vec::new();
        let (json, blob) = if bytes.starts_with(b"glTF") {
            let (json, bin) =
                split_glb(bytes, &mut warnings).map_err(|e| invalid(path, format!("GLB: {e}")))?;
            (json, bin.map(<[u8]>::to_vec))
        } else {
            (bytes, None)
        };
        let mut gltf = gltf::Gltf::from_slice_without_validation(json)
            .or_else(|first| relaxed_parse(json).ok_or(first))
            .map_err(|e| invalid(path, format!("not a readable glTF file: {e}")))?;
        gltf.blob = blob;
        let doc = gltf.document;
        // The `gltf` crate's validation indexes the POSITION accessor unchecked.
        let accessor_count = doc.as_json().accessors.len();
        for (m, mesh) in doc.as_json().meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                if let Some((name, a)) = prim
                    .attributes
                    .iter()
                    .find(|(_, a)| a.value() >= accessor_count)
                {
                    return Err(invalid(
                        path,
                        format!(
                            "meshes[{m}].primitives[{p}].attributes: {name:?} refers to                              accessor {}, but there are {accessor_count}",
                            a.value()
                        ),
                    ));
                }
            }
        }
        for ext in doc.extensions_required() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                return Err(invalid(
                    path,
                    format!(
                        "the file requires the extension {ext}, which Prism does not support \
                         (supported: {})",
                        SUPPORTED_EXTENSIONS.join(", ")
                    ),
                ));
            }
        }
        let root = doc.as_json();
        let mut errors = Vec::new();
        root.validate(root, gltf::json::Path::new, &mut |p, e| {
            let p = p().to_string();
            // Required extensions were checked above, against Prism's own list. The `gltf`
            // crate calls some legal omissions errors: an accessor without a buffer view
            // (zeros), a texture without a source (an extension's image), a primitive
            // without POSITION (skipped), a light of a type from a later version.
            let legal = p.starts_with("extensionsRequired")
                || (p.starts_with("accessors[") && p.ends_with("].bufferView"))
                || (p.starts_with("textures[") && p.ends_with("].source"))
                || p.ends_with("attributes[\"POSITION\"]")
                || (p.contains("khrLightsPunctual.lights[") && p.ends_with("].type"))
                || (p.starts_with("accessors[") && p.ends_with("].type"));
            if !legal {
                errors.push(format!("{p}: {e}"));
            }
        });
        if !errors.is_empty() {
            let n = errors.len();
            errors.truncate(5);
            let more = if n > 5 {
                format!(" (and {} more)", n - 5)
            } else {
                String::new()
            };
            return Err(invalid(
                path,
                format!("invalid glTF: {}{more}", errors.join("; ")),
            ));
        }
        let version = &root.asset.version;
        if !version.starts_with("2.") {
            return Err(invalid(
                path,
                format!("asset.version is {version:?}; Prism reads glTF 2.x"),
            ));
        }
        if let Some(raw) = gltf_audit::parse(json) {
            let findings = gltf_audit::audit(&raw);
            if !findings.errors.is_empty() {
                return Err(invalid(
                    path,
                    format!("invalid glTF: {}", findings.errors.join("; ")),
                ));
            }
            warnings.extend(findings.warnings);
        }
        let warnings = warnings
            .into_iter()
            .map(|w| format!("{}: {w}", path.display()))
            .collect();
        let buffers = vec![None; root.buffers.len()];
        let accessors_read = vec![false; root.accessors.len()];
        let images_read = vec![false; root.images.len()];
        Ok(Self {
            path,
            dir: path.parent().map(Path::to_owned).unwrap_or_default(),
            doc,
            blob: gltf.blob,
            buffers,
            warnings,
            ignored: BTreeMap::new(),
            textures: Vec::new(),
            texture_cache: HashMap::new(),
            accessors_read,
            images_read,
        })
    }

    fn err(&self, message: String) -> SceneError {
        invalid(self.path, message)
    }

    fn ignore(&mut self, what: impl Into<String>) {
        *self.ignored.entry(what.into()).or_insert(0) += 1;
    }

    fn run(mut self, options: &LoadOptions) -> Result<(Scene, LoadReport), SceneError> {
        let doc = self.doc.clone();
        for ext in doc.extensions_used() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) {
                self.warnings.push(format!(
                    "{}: extension {ext} is not supported; what it adds is ignored",
                    self.path.display()
                ));
            }
        }
        // Animations play when a frame time or a shutter is asked for; otherwise the scene is
        // shown at rest, as it always was.
        let animated = options.time.is_some() || options.shutter.is_some();
        let frame_time = options.time.unwrap_or(0.0);
        let animations = if doc.animations().next().is_none() {
            None
        } else if animated {
            Some(self.animations()?)
        } else {
            self.ignore(
                "animations are ignored (the scene is rendered at rest; --time or --shutter \
                 plays them)",
            );
            None
        };
        // The instants at which moving nodes are sampled into keys: evenly over the shutter
        // around the frame time, plus every key of the animation inside it.
        let shutter = options
            .shutter
            .map(|[open, close]| [frame_time + open, frame_time + close])
            .filter(|[open, close]| close > open);
        let key_times: Vec<f32> = match (&animations, shutter) {
            (Some(anim), Some([open, close])) => {
                let mut times: Vec<f32> = (0..MOTION_SAMPLES)
                    .map(|i| open + (close - open) * i as f32 / (MOTION_SAMPLES - 1) as f32)
                    .collect();
                times.extend(
                    anim.nodes
                        .values()
                        .flat_map(|n| [&n.translation, &n.rotation, &n.scale])
                        .flatten()
                        .flat_map(|t| t.times().iter().copied())
                        .filter(|&t| t > open && t < close),
                );
                times.sort_by(f32::total_cmp);
                times.dedup();
                times
            }
            _ => Vec::new(),
        };
        let mut motion = Vec::new();

        // Materials: every glTF material, then the glTF default material.
        let mut mapped = Vec::new();
        let mut names = Vec::new();
        for m in doc.materials() {
            names.push(
                m.name()
                    .map(str::to_owned)
                    .unwrap_or_else(|| format!("material {}", m.index().unwrap_or(0))),
            );
            mapped.push(self.material(&m)?);
        }
        let default_material = mapped.len() as u32;
        names.push("glTF default material".to_owned());
        // glTF's default material: base colour 1, metallic 1, roughness 1 → white Lambert.
        mapped.push(MappedMaterial {
            material: Material::Diffuse {
                albedo: Albedo::Constant(Rgb::WHITE),
            },
            emission: Rgb::BLACK,
            invisible: false,
            uv_set: 0,
            normal_map: None,
            blend: None,
            emissive_texture: None,
            lamp: false,
        });

        // Meshes: one Scene mesh per glTF mesh (all its primitives).
        let mut mesh_map: Vec<Option<u32>> = Vec::new();
        let mut meshes = Vec::new();
        for mesh in doc.meshes() {
            let m = self.mesh(&mesh, &mapped, default_material)?;
            mesh_map.push(m.map(|m| {
                meshes.push(m);
                (meshes.len() - 1) as u32
            }));
        }

        // The node hierarchy of the default scene.
        let mut instances = Vec::new();
        let mut cameras: Vec<(usize, Mat4)> = Vec::new();
        // With animations: the node chain (root first) of each camera, for its motion.
        let mut camera_chains: Vec<Chain> = Vec::new();
        let mut lights = Vec::new();
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        if scene.is_none() && doc.nodes().next().is_some() {
            self.warnings.push(format!(
                "{}: the file defines no scene: nothing is shown",
                self.path.display()
            ));
        }
        if let Some(scene) = scene {
            let mut stack: Vec<(gltf::Node, Mat4, usize, Chain)> = scene
                .nodes()
                .map(|n| (n, Mat4::IDENTITY, 0, Vec::new()))
                .collect::<Vec<_>>();
            stack.reverse();
            let mut visits = 0usize;
            while let Some((node, parent, depth, mut chain)) = stack.pop() {
                visits += 1;
                if depth > MAX_NODE_DEPTH || visits > 4 * doc.nodes().len() + 16 {
                    return Err(self.err(format!(
                        "nodes[{}]: the node hierarchy loops or is deeper than {MAX_NODE_DEPTH}",
                        node.index()
                    )));
                }
                let local = Mat4::from_cols_array_2d(&node.transform().matrix());
                let world = match &animations {
                    None => parent * local,
                    Some(anim) => {
                        let (t, r, sc) = node.transform().decomposed();
                        let rest = (Vec3::from(t), Quat::from_array(r), Vec3::from(sc));
                        chain.push((node.index(), rest, local));
                        anim.world(&chain, frame_time)
                    }
                };
                if !world.is_finite() {
                    return Err(self.err(format!(
                        "nodes[{}]: the transform is not finite",
                        node.index()
                    )));
                }
                if let Some(mesh) = node.mesh() {
                    if node.skin().is_some() {
                        self.ignore("skins are ignored (skinned meshes are shown unposed)");
                    }
                    if let Some(Some(m)) = mesh_map.get(mesh.index()) {
                        let det = world.determinant();
                        if det.abs() > 1e-30 && det.is_finite() {
                            if let Some(anim) = &animations
                                && !key_times.is_empty()
                                && anim.moves(&chain.iter().map(|c| c.0).collect::<Vec<_>>())
                            {
                                match motion_keys::sample(&key_times, |t| anim.world(&chain, t)) {
                                    Ok(keys) => motion.push(Motion {
                                        target: MotionTarget::Instance(instances.len() as u32),
                                        keys,
                                    }),
                                    Err(_) => self.ignore(
                                        "animated nodes whose placement shears (a rotated \
                                         non-uniform scale) or collapses do not move over the \
                                         shutter; they are shown at the frame time",
                                    ),
                                }
                            }
                            instances.push(Instance {
                                mesh: *m,
                                world_from_object: world,
                            });
                        } else {
                            self.ignore("nodes with a zero scale are not shown");
                        }
                    }
                }
                if let Some(camera) = node.camera() {
                    cameras.push((camera.index(), world));
                    camera_chains.push(chain.clone());
                }
                if let Some(light) = self.light(&node, world)? {
                    lights.push(light);
                }
                for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                    stack.push((child, world, depth + 1, chain.clone()));
                }
            }
        }

        let mut report = LoadReport::default();
        let root = doc.as_json();
        for (i, (c, _)) in cameras.iter().enumerate() {
            let cam = &root.cameras[*c];
            let name = cam.name.clone().unwrap_or_else(|| format!("camera {c}"));
            let kind = match (&cam.type_, &cam.perspective) {
                (Checked::Valid(gltf::json::camera::Type::Perspective), Some(p)) => {
                    format!("perspective, vertical fov {:.1}°", p.yfov.to_degrees())
                }
                _ => "orthographic".to_owned(),
            };
            report.cameras.push(format!("{i}: `{name}` ({kind})"));
        }
        let perspective = |i: usize| -> Option<f32> {
            let cam = &root.cameras[cameras[i].0];
            match (&cam.type_, &cam.perspective) {
                (Checked::Valid(gltf::json::camera::Type::Perspective), Some(p)) => Some(p.yfov),
                _ => None,
            }
        };
        let chosen = match options.camera {
            Some(n) if n >= cameras.len() => {
                return Err(self.err(format!(
                    "--camera {n}: the scene has {} camera{} (numbered from 0)",
                    cameras.len(),
                    if cameras.len() == 1 { "" } else { "s" }
                )));
            }
            Some(n) => {
                if perspective(n).is_none() {
                    return Err(self.err(format!(
                        "camera {n} is orthographic; Prism has only perspective cameras"
                    )));
                }
                Some(n)
            }
            None => {
                let first = (0..cameras.len()).find(|&i| perspective(i).is_some());
                if first.is_none() && !cameras.is_empty() {
                    self.warnings.push(format!(
                        "{}: the file has only orthographic cameras, which Prism cannot render; \
                         a camera framing the scene is used instead",
                        self.path.display()
                    ));
                }
                first
            }
        };
        let view_at = |m: Mat4, i: usize| {
            let pos = m.w_axis.truncate();
            let forward = -m.z_axis.truncate();
            View::look_at(pos, pos + forward, m.y_axis.truncate(), perspective(i)?)
        };
        let view = chosen.and_then(|i| view_at(cameras[i].1, i));
        // A camera under animated nodes moves over the shutter.
        if let (Some(anim), Some(i), Some(_)) = (&animations, chosen, view) {
            let chain = &camera_chains[i];
            if !key_times.is_empty() && anim.moves(&chain.iter().map(|c| c.0).collect::<Vec<_>>()) {
                let keys: Option<Vec<_>> = key_times
                    .iter()
                    .map(|&t| {
                        let v = view_at(anim.world(chain, t), i)?;
                        let mut key = motion_keys::key_from_matrix(t, &v.world_from_camera)?;
                        key.scale = Vec3::ONE;
                        Some(key)
                    })
                    .collect();
                match keys {
                    Some(mut keys) => {
                        for k in 1..keys.len() {
                            if keys[k - 1].rotation.dot(keys[k].rotation) < 0.0 {
                                keys[k].rotation = -keys[k].rotation;
                            }
                        }
                        motion.push(Motion {
                            target: MotionTarget::Camera,
                            keys,
                        });
                    }
                    None => self.ignore(
                        "the camera's animation passes through a degenerate placement; it is \
                         shown at the frame time",
                    ),
                }
            }
        }
        let view = match (view, shutter) {
            (Some(v), Some([open, close])) => Some(v.with_shutter(open, close)),
            (v, _) => v,
        };
        if chosen.is_some() && view.is_none() {
            self.warnings.push(format!(
                "{}: camera {} has a degenerate placement or field of view; a camera framing \
                 the scene is used instead",
                self.path.display(),
                chosen.unwrap_or(0)
            ));
        }
        report.camera_used = if view.is_some() { chosen } else { None };

        let mut scene = Scene {
            camera: view.unwrap_or_else(|| framing::framing_camera(None)),
            materials: mapped.iter().map(|m| m.material).collect(),
            material_names: names,
            meshes,
            instances,
            shapes: Vec::new(),
            lights,
            environment: Environment::default(),
            textures: std::mem::take(&mut self.textures),
            emission: Vec::new(),
            motion,
            normal_maps: Vec::new(),
            blend: Vec::new(),
            emissive_textures: Vec::new(),
        };
        if mapped.iter().any(|m| m.blend.is_some()) {
            scene.blend = mapped.iter().map(|m| m.blend).collect();
        }
        if mapped.iter().any(|m| m.normal_map.is_some()) {
            scene.normal_maps = mapped.iter().map(|m| m.normal_map).collect();
        }
        if mapped.iter().any(|m| !m.emission.is_black()) {
            scene.emission = mapped.iter().map(|m| m.emission).collect();
        }
        if mapped.iter().any(|m| m.emissive_texture.is_some()) {
            scene.emissive_textures = mapped.iter().map(|m| m.emissive_texture).collect();
        }
        if view.is_none() {
            scene.camera = framing::framing_camera(framing::scene_bounds(&scene));
            report.camera_generated = true;
            self.warnings.push(format!(
                "{}: no usable camera: the scene's camera frames its bounds (40° vertical \
                 field of view)",
                self.path.display()
            ));
        }
        if scene.lights.is_empty() && mapped.iter().any(|m| m.lamp) {
            self.warnings.push(format!(
                "{}: no lights: the scene is lit by its emissive materials (the `whitted` \
                 integrator sees each emissive triangle, or group of triangles, as a point \
                 emitter at its centre); no default light",
                self.path.display()
            ));
        } else if scene.lights.is_empty() {
            scene.lights.push(framing::default_light(&scene.camera));
            report.default_light = true;
            self.warnings.push(format!(
                "{}: no lights: added the default light (white directional, π W/m², from over \
                 the camera's right shoulder)",
                self.path.display()
            ));
        }
        self.check_unused();
        for (what, n) in std::mem::take(&mut self.ignored) {
            let times = if n > 1 {
                format!(" ({n} times)")
            } else {
                String::new()
            };
            self.warnings
                .push(format!("{}: {what}{times}", self.path.display()));
        }
        report.warnings = self.warnings;
        Ok((scene, report))
    }

    /// Reads the buffers, accessors and images the scene did not use, and warns about those
    /// that are broken: they do not change the image, but the file is not what it claims.
    fn check_unused(&mut self) {
        let doc = self.doc.clone();
        for acc in doc.accessors() {
            if !self.accessors_read[acc.index()]
                && let Err(e) = self.accessor(&acc)
            {
                self.warnings
                    .push(format!("{e} (an accessor the scene does not use)"));
            }
        }
        for i in 0..self.buffers.len() {
            if self.buffers[i].is_none()
                && let Err(e) = self.buffer(i)
            {
                self.warnings
                    .push(format!("{e} (a buffer the scene does not use)"));
            }
        }
        let images = self.doc.as_json().images.clone();
        for (i, image) in images.iter().enumerate() {
            if !self.images_read[i]
                && let Err(e) = self
                    .image_bytes(image)
                    .and_then(|b| image_texture::check(&b))
            {
                self.warnings.push(format!(
                    "{}: images[{i}]: {e} (an image the scene does not use)",
                    self.path.display()
                ));
            }
        }
    }

    // ----- buffers and accessors -----

    /// The bytes of buffer `index`, loaded on first use.
    fn buffer(&mut self, index: usize) -> Result<&[u8], SceneError> {
        if self.buffers[index].is_none() {
            let loaded = self.load_buffer(index);
            self.buffers[index] = Some(loaded);
        }
        match self.buffers[index].as_ref().expect("loaded above") {
            Ok(b) => Ok(b),
            Err(e) => Err(invalid(self.path, format!("buffers[{index}]: {e}"))),
        }
    }

    fn load_buffer(&mut self, index: usize) -> Result<Vec<u8>, String> {
        let (length, uri) = {
            let buffer = self.doc.buffers().nth(index).expect("index in range");
            let uri = match buffer.source() {
                gltf::buffer::Source::Bin => None,
                gltf::buffer::Source::Uri(uri) => Some(uri.to_owned()),
            };
            (buffer.length(), uri)
        };
        let data = match uri.as_deref() {
            None => {
                if index != 0 {
                    return Err("only the first buffer may be the GLB binary chunk".into());
                }
                match self.blob.take() {
                    Some(b) => b,
                    None => {
                        // Legal JSON (the data may be supplied by other means); Prism reads zeros.
                        self.ignore("a buffer without uri or GLB data reads as zeros");
                        if length > crate::MAX_SCENE_FILE_BYTES as usize {
                            return Err("a buffer without data claims more than 256 MiB".into());
                        }
                        vec![0; length]
                    }
                }
            }
            Some(uri) => self.uri_bytes(uri)?,
        };
        if data.len() < length {
            return Err(format!(
                "byteLength is {length} but the data has only {} bytes",
                data.len()
            ));
        }
        // A data: URI holds exactly byteLength bytes; a GLB chunk or a file may pad by 3.
        let padding = if uri.as_deref().is_some_and(|u| u.starts_with("data:")) {
            0
        } else {
            3
        };
        if data.len() > length + padding {
            self.warnings.push(format!(
                "{}: buffers[{index}]: byteLength is {length} but the data has {} bytes",
                self.path.display(),
                data.len()
            ));
        }
        Ok(data)
    }

    /// The bytes a URI refers to: a base64 `data:` URI, or a file relative to the glTF file.
    fn uri_bytes(&self, uri: &str) -> Result<Vec<u8>, String> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (header, data) = rest.split_once(',').ok_or("a data: URI without a comma")?;
            if !header.ends_with(";base64") {
                return Err("a data: URI that is not base64".into());
            }
            return base64_decode(data).ok_or_else(|| "a data: URI with invalid base64".into());
        }
        if uri.contains("://") || uri.starts_with('/') || uri.starts_with('\\') {
            return Err(format!(
                "the URI {uri:?} is not relative; Prism reads only files next to the glTF file"
            ));
        }
        let decoded = percent_decode(uri).ok_or_else(|| format!("invalid URI {uri:?}"))?;
        let path = self.dir.join(decoded);
        read_bytes(&path).map_err(|e| e.to_string())
    }

    /// Bytes of a buffer view, bounds-checked.
    fn view_bytes(&mut self, view: &gltf::buffer::View) -> Result<&[u8], SceneError> {
        self.view_bytes_at(
            view.index(),
            view.buffer().index(),
            view.offset(),
            view.length(),
        )
    }

    /// Bytes `offset..offset + length` of buffer `buffer` (buffer view `index`).
    fn view_bytes_at(
        &mut self,
        index: usize,
        buffer: usize,
        offset: usize,
        length: usize,
    ) -> Result<&[u8], SceneError> {
        let path = self.path;
        let data = self.buffer(buffer)?;
        offset
            .checked_add(length)
            .and_then(|end| data.get(offset..end))
            .ok_or_else(|| {
                invalid(
                    path,
                    format!(
                        "bufferViews[{index}]: bytes {offset}..{} lie outside buffer {buffer} \
                         ({} bytes)",
                        offset as u128 + length as u128,
                        data.len()
                    ),
                )
            })
    }

    /// The translation, rotation and scale channels of every animation (morph-target
    /// weights are ignored); a property animated by two channels keeps the first.
    fn animations(&mut self) -> Result<Animations, SceneError> {
        use gltf::json::animation::{Interpolation as I, Property};
        let root = self.doc.as_json().clone();
        let (nodes, accessors) = (root.nodes.len(), root.accessors.len());
        let mut out = Animations::default();
        for (a, anim) in root.animations.iter().enumerate() {
            for (c, channel) in anim.channels.iter().enumerate() {
                let at = format!("animations[{a}].channels[{c}]");
                let node = channel.target.node.value();
                if node >= nodes {
                    return Err(self.err(format!(
                        "{at}: target node {node} does not exist ({nodes} nodes)"
                    )));
                }
                let rotation = match channel.target.path {
                    Checked::Valid(Property::Translation) | Checked::Valid(Property::Scale) => {
                        false
                    }
                    Checked::Valid(Property::Rotation) => true,
                    _ => {
                        self.ignore("morph-target weight animations are ignored");
                        continue;
                    }
                };
                let Some(sampler) = anim.samplers.get(channel.sampler.value()) else {
                    return Err(self.err(format!(
                        "{at}: sampler {} does not exist ({} samplers)",
                        channel.sampler.value(),
                        anim.samplers.len()
                    )));
                };
                let interpolation = match sampler.interpolation {
                    Checked::Valid(I::Linear) => Interpolation::Linear,
                    Checked::Valid(I::Step) => Interpolation::Step,
                    Checked::Valid(I::CubicSpline) => Interpolation::CubicSpline,
                    Checked::Invalid => {
                        return Err(self.err(format!("{at}: unknown interpolation")));
                    }
                };
                let (input, output) = (sampler.input.value(), sampler.output.value());
                if input >= accessors || output >= accessors {
                    return Err(self.err(format!(
                        "{at}: its sampler's accessors {input} and {output} do not all exist \
                         ({accessors} accessors)"
                    )));
                }
                let doc = self.doc.clone();
                let accessor = |i: usize| doc.accessors().nth(i).expect("index checked above");
                let (times, n) = self.accessor(&accessor(input))?;
                if n != 1 {
                    return Err(self.err(format!("{at}: the input accessor must be scalar times")));
                }
                let (values, n) = self.accessor(&accessor(output))?;
                let want = if rotation { 4 } else { 3 };
                if n != want {
                    return Err(self.err(format!(
                        "{at}: the output accessor has {n} components, the property needs {want}"
                    )));
                }
                let values = values
                    .chunks_exact(n)
                    .map(|v| {
                        let w = if n == 4 { v[3] } else { 0.0 };
                        Vec4::new(v[0] as f32, v[1] as f32, v[2] as f32, w as f32)
                    })
                    .collect();
                let times = times.iter().map(|&t| t as f32).collect();
                let track = Track::new(times, values, interpolation, rotation)
                    .map_err(|e| self.err(format!("{at}: {e}")))?;
                let tracks = out.nodes.entry(node).or_default();
                let slot = match channel.target.path {
                    Checked::Valid(Property::Translation) => &mut tracks.translation,
                    Checked::Valid(Property::Rotation) => &mut tracks.rotation,
                    _ => &mut tracks.scale,
                };
                if slot.is_some() {
                    self.ignore("a second animation channel of the same node property is ignored");
                } else {
                    *slot = Some(track);
                }
            }
        }
        Ok(out)
    }

    /// An accessor's values as `f64` (exact for every component type), `count × n`
    /// components, integers normalised when the accessor says so. An accessor without a
    /// buffer view reads as zeros; sparse values are applied.
    fn accessor(&mut self, acc: &gltf::Accessor) -> Result<(Vec<f64>, usize), SceneError> {
        let at = format!("accessors[{}]", acc.index());
        self.accessors_read[acc.index()] = true;
        let raw = &self.doc.as_json().accessors[acc.index()];
        if matches!(raw.type_, Checked::Invalid) || matches!(raw.component_type, Checked::Invalid) {
            return Err(self.err(format!("{at}: unknown type or componentType")));
        }
        if acc.view().is_none() && acc.offset() != 0 {
            return Err(self.err(format!("{at}: byteOffset without a bufferView")));
        }
        let n = match acc.dimensions() {
            Dimensions::Scalar => 1,
            Dimensions::Vec2 => 2,
            Dimensions::Vec3 => 3,
            Dimensions::Vec4 => 4,
            other => {
                return Err(self.err(format!("{at}: type {other:?} is not a vertex attribute")));
            }
        };
        let dtype = acc.data_type();
        let csize = dtype.size();
        let elem = n * csize;
        let count = acc.count();
        if count > MAX_ACCESSOR_ELEMENTS {
            return Err(self.err(format!(
                "{at}: count {count} exceeds Prism's limit of {MAX_ACCESSOR_ELEMENTS}"
            )));
        }
        let mut out = vec![0.0f64; count * n];
        if let Some(view) = acc.view() {
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(self.err(format!(
                    "{at}: byteStride {stride} is smaller than an element ({elem} bytes)"
                )));
            }
            let offset = acc.offset();
            let path = self.path;
            let data = self.view_bytes(&view)?;
            if count > 0 {
                let need = offset as u128 + stride as u128 * (count as u128 - 1) + elem as u128;
                if need > data.len() as u128 {
                    return Err(invalid(
                        path,
                        format!(
                            "{at}: {count} elements at offset {offset}, stride {stride} need {need} \
                             bytes, but bufferViews[{}] has {}",
                            view.index(),
                            data.len()
                        ),
                    ));
                }
            }
            for i in 0..count {
                let base = offset + i * stride;
                for c in 0..n {
                    out[i * n + c] = component(&data[base + c * csize..], dtype);
                }
            }
        }
        if let Some(sparse) = acc.sparse() {
            let k = sparse.count();
            if k > count {
                return Err(self.err(format!(
                    "{at}: sparse.count {k} exceeds the accessor's count {count}"
                )));
            }
            let idx = sparse.indices();
            let itype = match idx.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let ioff = idx.offset();
            let path = self.path;
            let ibytes = self.view_bytes(&idx.view())?.to_vec();
            let values = sparse.values();
            let voff = values.offset();
            let vbytes = self.view_bytes(&values.view())?;
            let isz = itype.size();
            if ioff as u128 + (k * isz) as u128 > ibytes.len() as u128
                || voff as u128 + (k * elem) as u128 > vbytes.len() as u128
            {
                return Err(invalid(
                    path,
                    format!("{at}: sparse indices or values lie outside their buffer views"),
                ));
            }
            for s in 0..k {
                let i = component(&ibytes[ioff + s * isz..], itype) as usize;
                if i >= count {
                    return Err(invalid(
                        path,
                        format!("{at}: sparse index {i} is not below count {count}"),
                    ));
                }
                for c in 0..n {
                    out[i * n + c] = component(&vbytes[voff + s * elem + c * csize..], dtype);
                }
            }
        }
        self.check_values(acc, &out, n);
        if acc.normalized() {
            let scale = |v: f64, max: f64| (v / max).max(-1.0);
            let max = match dtype {
                DataType::I8 => 127.0,
                DataType::U8 => 255.0,
                DataType::I16 => 32767.0,
                DataType::U16 => 65535.0,
                DataType::U32 => 4294967295.0,
                DataType::F32 => 1.0,
            };
            if max != 1.0 {
                out.iter_mut().for_each(|v| *v = scale(*v, max));
            }
        }
        Ok((out, n))
    }

    /// Warns when accessor `acc`'s values (`n` per element, not yet normalised) hold NaN or
    /// infinities or lie outside its declared `min`/`max`.
    fn check_values(&mut self, acc: &gltf::Accessor, values: &[f64], n: usize) {
        let at = format!("{}: accessors[{}]", self.path.display(), acc.index());
        if values.iter().any(|v| !v.is_finite()) {
            self.warnings
                .push(format!("{at}: holds NaN or infinite values"));
        }
        let raw = &self.doc.as_json().accessors[acc.index()];
        let bound = |b: &Option<gltf::json::Value>| -> Option<Vec<f64>> {
            let b = b.as_ref()?.as_array()?;
            let b: Vec<f64> = b.iter().filter_map(gltf::json::Value::as_f64).collect();
            (b.len() == n).then_some(b)
        };
        let (min, max) = (bound(&raw.min), bound(&raw.max));
        // Writers round min and max to a few decimals; only a clear violation counts.
        let slack = |b: f64| 1e-4 * b.abs().max(1.0);
        let outside = values.chunks_exact(n).any(|e| {
            e.iter().enumerate().any(|(c, v)| {
                min.as_ref().is_some_and(|m| *v < m[c] - slack(m[c]))
                    || max.as_ref().is_some_and(|m| *v > m[c] + slack(m[c]))
            })
        });
        if outside {
            self.warnings.push(format!(
                "{at}: values lie outside the accessor's declared min/max"
            ));
        }
    }

    /// Vertex colours (`COLOR_n`) are not rendered; they are reported, and float colours are
    /// checked to lie in `[0, 1]` as glTF requires.
    fn vertex_colours(&mut self, prim: &gltf::Primitive) {
        for (semantic, acc) in prim.attributes() {
            if !matches!(semantic, gltf::Semantic::Colors(_)) {
                continue;
            }
            self.ignore("vertex colours (COLOR_n) are ignored");
            if acc.data_type() == DataType::F32 {
                // A broken colour accessor does not change the image: a warning.
                match self.accessor(&acc) {
                    Ok((v, _)) if v.iter().any(|c| !(0.0..=1.0).contains(c)) => {
                        self.warnings.push(format!(
                            "{}: accessors[{}]: colour values lie outside [0, 1]",
                            self.path.display(),
                            acc.index()
                        ));
                    }
                    Ok(_) => {}
                    Err(e) => self
                        .warnings
                        .push(format!("{e} (vertex colours, not shown)")),
                }
            }
        }
    }

    /// A float attribute of `want` components (positions, normals, uvs).
    fn attribute(
        &mut self,
        acc: &gltf::Accessor,
        want: usize,
        what: &str,
    ) -> Result<Vec<f64>, SceneError> {
        let (v, n) = self.accessor(acc)?;
        if n != want {
            return Err(self.err(format!(
                "accessors[{}]: {what} needs {want} components per element, this accessor has {n}",
                acc.index()
            )));
        }
        Ok(v)
    }

    // ----- meshes -----

    fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        materials: &[MappedMaterial],
        default_material: u32,
    ) -> Result<Option<Mesh>, SceneError> {
        let mi = mesh.index();
        let mut parts = Vec::new();
        for prim in mesh.primitives() {
            let at = format!("meshes[{mi}].primitives[{}]", prim.index());
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                self.ignore("points and lines are not rendered (they make no triangles)");
                continue;
            }
            let material = prim
                .material()
                .index()
                .map_or(default_material, |i| i as u32);
            let mm = materials[material as usize];
            if mm.invisible {
                continue;
            }
            if prim.morph_targets().next().is_some() {
                self.ignore("morph targets are ignored (meshes are shown at their base shape)");
            }
            let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
                self.ignore("primitives without POSITION are skipped");
                continue;
            };
            let p = self.attribute(&pos_acc, 3, "POSITION")?;
            let positions: Vec<Vec3> = p
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
                .collect();
            if let Some(i) = positions.iter().position(|v| !v.is_finite()) {
                return Err(self.err(format!(
                    "{at}: POSITION {i} is not a finite point ({})",
                    positions[i]
                )));
            }
            let vcount = positions.len();
            self.vertex_colours(&prim);
            let normals = match prim.get(&gltf::Semantic::Normals) {
                Some(acc) => {
                    let n = self.attribute(&acc, 3, "NORMAL")?;
                    if n.len() != 3 * vcount {
                        return Err(self.err(format!(
                            "{at}: NORMAL has {} elements for {vcount} positions",
                            n.len() / 3
                        )));
                    }
                    let mut bad = false;
                    let normals: Vec<Vec3> = n
                        .chunks_exact(3)
                        .map(|c| {
                            let v = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
                            v.try_normalize().unwrap_or_else(|| {
                                bad = true;
                                Vec3::ZERO
                            })
                        })
                        .collect();
                    if bad {
                        self.ignore("zero or non-finite normals are replaced by the face normal");
                    }
                    Some(normals)
                }
                None => None,
            };
            let tangents = match prim.get(&gltf::Semantic::Tangents) {
                Some(acc) if normals.is_some() => {
                    // A broken TANGENT only loses the file's tangents (the core derives its
                    // own): a warning, not an error.
                    let t = match self.attribute(&acc, 4, "TANGENT") {
                        Ok(t) if t.len() == 4 * vcount => t,
                        Ok(t) => {
                            self.warnings.push(format!(
                                "{}: {at}: TANGENT has {} elements for {vcount} positions; \
                                 tangents are derived from the uvs instead",
                                self.path.display(),
                                t.len() / 4
                            ));
                            Vec::new()
                        }
                        Err(e) => {
                            self.warnings
                                .push(format!("{e}; tangents are derived from the uvs instead"));
                            Vec::new()
                        }
                    };
                    let mut bad = false;
                    let tangents: Vec<Vec4> = t
                        .chunks_exact(4)
                        .map(|c| {
                            let v = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
                            match v.try_normalize() {
                                Some(v) => v.extend(if c[3] < 0.0 { -1.0 } else { 1.0 }),
                                None => {
                                    bad = true;
                                    Vec4::ZERO
                                }
                            }
                        })
                        .collect();
                    if bad {
                        self.ignore(
                            "zero or non-finite tangents are replaced by the triangle's own",
                        );
                    }
                    (!tangents.is_empty()).then_some(tangents)
                }
                _ => None,
            };
            let uvs = match prim.get(&gltf::Semantic::TexCoords(mm.uv_set)) {
                Some(acc) => {
                    let t = self.attribute(&acc, 2, "TEXCOORD")?;
                    if t.len() != 2 * vcount {
                        return Err(self.err(format!(
                            "{at}: TEXCOORD_{} has {} elements for {vcount} positions",
                            mm.uv_set,
                            t.len() / 2
                        )));
                    }
                    let uvs: Vec<Vec2> = t
                        .chunks_exact(2)
                        .map(|c| {
                            let v = Vec2::new(c[0] as f32, c[1] as f32);
                            if v.is_finite() { v } else { Vec2::ZERO }
                        })
                        .collect();
                    Some(uvs)
                }
                None => None,
            };
            let indices: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    let (v, n) = self.accessor(&acc)?;
                    if n != 1
                        || !matches!(
                            acc.data_type(),
                            DataType::U8 | DataType::U16 | DataType::U32
                        )
                    {
                        return Err(self.err(format!(
                            "{at}: indices must be unsigned integer scalars (accessors[{}])",
                            acc.index()
                        )));
                    }
                    let restart = match acc.data_type() {
                        DataType::U8 => 255.0,
                        DataType::U16 => 65535.0,
                        _ => 4294967295.0,
                    };
                    if v.contains(&restart) {
                        self.warnings.push(format!(
                            "{}: {at}: an index is {restart}, the primitive-restart value,                              which glTF forbids (Prism reads it as a vertex index)",
                            self.path.display()
                        ));
                    }
                    let mut out = Vec::with_capacity(v.len());
                    for (k, i) in v.into_iter().enumerate() {
                        if i as usize >= vcount {
                            return Err(self.err(format!(
                                "{at}: index {k} is {i}, but there are only {vcount} vertices"
                            )));
                        }
                        out.push(i as u32);
                    }
                    out
                }
                None => (0..vcount as u32).collect(),
            };
            let tris = triangulate(&indices, mode);
            if tris.is_empty() {
                continue;
            }
            parts.push((positions, normals, uvs, tangents, tris, material));
        }
        if parts.is_empty() {
            return Ok(None);
        }
        let any_normals = parts.iter().any(|p| p.1.is_some());
        let any_uvs = parts.iter().any(|p| p.2.is_some());
        let any_tangents = parts.iter().any(|p| p.3.is_some());
        let mut out = Mesh {
            name: mesh
                .name()
                .map(str::to_owned)
                .unwrap_or_else(|| format!("mesh {mi}")),
            normals: any_normals.then(Vec::new),
            uvs: any_uvs.then(Vec::new),
            tangents: any_tangents.then(Vec::new),
            ..Mesh::default()
        };
        for (positions, normals, uvs, tangents, tris, material) in parts {
            let base = out.positions.len() as u32;
            if any_normals && normals.is_none() {
                // glTF: without normals, flat shading. Give each triangle its own vertices.
                for t in &tris {
                    let p = t.map(|i| positions[i as usize]);
                    let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                    let b = out.positions.len() as u32;
                    out.positions.extend(p);
                    if let Some(n) = out.normals.as_mut() {
                        n.extend([face; 3]);
                    }
                    if let Some(u) = out.uvs.as_mut() {
                        match &uvs {
                            Some(uv) => u.extend(t.map(|i| uv[i as usize])),
                            None => u.extend([Vec2::ZERO; 3]),
                        }
                    }
                    if let Some(tg) = out.tangents.as_mut() {
                        tg.extend([Vec4::ZERO; 3]);
                    }
                    out.triangles.push([b, b + 1, b + 2]);
                    out.materials.push(material);
                }
                continue;
            }
            let count = positions.len();
            out.positions.extend(positions);
            if let (Some(all), Some(n)) = (out.normals.as_mut(), normals) {
                all.extend(n);
            }
            if let Some(all) = out.uvs.as_mut() {
                match uvs {
                    Some(u) => all.extend(u),
                    None => all.extend(std::iter::repeat_n(Vec2::ZERO, count)),
                }
            }
            if let Some(all) = out.tangents.as_mut() {
                match tangents {
                    Some(t) => all.extend(t),
                    None => all.extend(std::iter::repeat_n(Vec4::ZERO, count)),
                }
            }
            out.triangles
                .extend(tris.iter().map(|t| t.map(|i| i + base)));
            out.materials
                .extend(std::iter::repeat_n(material, tris.len()));
        }
        Ok(Some(out))
    }

    // ----- lights -----

    fn light(&mut self, node: &gltf::Node, world: Mat4) -> Result<Option<Light>, SceneError> {
        use gltf::json::extensions::scene::khr_lights_punctual::Type;
        let root = self.doc.as_json();
        let Some(index) = root.nodes[node.index()]
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .map(|l| l.light.value())
        else {
            return Ok(None);
        };
        let at = format!("nodes[{}].extensions.KHR_lights_punctual", node.index());
        let lights = root
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .map(|l| l.lights.as_slice())
            .unwrap_or(&[]);
        let Some(l) = lights.get(index) else {
            return Err(self.err(format!(
                "{at}: light {index} does not exist ({} lights defined)",
                lights.len()
            )));
        };
        let l = l.clone();
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return Err(self.err(format!(
                "KHR_lights_punctual.lights[{index}]: intensity must be finite and ≥ 0, got {}",
                l.intensity
            )));
        }
        if l.color.iter().any(|c| !c.is_finite() || *c < 0.0) {
            return Err(self.err(format!(
                "KHR_lights_punctual.lights[{index}]: color must be finite and ≥ 0"
            )));
        }
        if l.range.is_some() {
            self.ignore("KHR_lights_punctual `range` is ignored (lights fall off as 1/d² forever)");
        }
        let rgb = Rgb::from(l.color) * l.intensity;
        let position = world.w_axis.truncate();
        let direction = (-world.z_axis.truncate()).try_normalize();
        Ok(Some(match l.type_ {
            Checked::Valid(Type::Point) => Light::Point {
                position,
                intensity: rgb,
            },
            Checked::Valid(Type::Directional) => Light::Directional {
                direction: direction.ok_or_else(|| {
                    self.err(format!("{at}: the light's node has a degenerate rotation"))
                })?,
                irradiance: rgb,
            },
            Checked::Valid(Type::Spot) => {
                let (inner, outer) = l
                    .spot
                    .as_ref()
                    .map_or((0.0, std::f32::consts::FRAC_PI_4), |s| {
                        (s.inner_cone_angle, s.outer_cone_angle)
                    });
                let half_pi = std::f32::consts::FRAC_PI_2;
                if !(inner.is_finite()
                    && outer.is_finite()
                    && inner >= 0.0
                    && inner < outer
                    && outer <= half_pi)
                {
                    return Err(self.err(format!(
                        "KHR_lights_punctual.lights[{index}]: spot cone angles must satisfy \
                         0 ≤ inner < outer ≤ π/2, got inner {inner}, outer {outer}"
                    )));
                }
                Light::Spot {
                    position,
                    direction: direction.ok_or_else(|| {
                        self.err(format!("{at}: the light's node has a degenerate rotation"))
                    })?,
                    intensity: rgb,
                    inner_cone: inner,
                    outer_cone: outer,
                }
            }
            Checked::Invalid => {
                self.ignore("lights of an unknown type are left out");
                return Ok(None);
            }
        }))
    }

    // ----- materials and textures -----

    /// The Prism texture for a glTF texture (decoded once per texture and colour space);
    /// `None`, with a warning, when it cannot be read.
    fn texture(&mut self, texture: &gltf::Texture, srgb: bool) -> Option<u32> {
        let key = (texture.index(), srgb);
        if let Some(t) = self.texture_cache.get(&key) {
            return *t;
        }
        let result = self.decode_texture(texture, srgb);
        let t = match result {
            Ok(t) => {
                self.textures.push(t);
                Some((self.textures.len() - 1) as u32)
            }
            Err(e) => {
                self.warnings.push(format!(
                    "{}: textures[{}]: {e}; the texture is left out",
                    self.path.display(),
                    texture.index()
                ));
                None
            }
        };
        self.texture_cache.insert(key, t);
        t
    }

    fn decode_texture(&mut self, texture: &gltf::Texture, srgb: bool) -> Result<Texture, String> {
        let wrap = |w: gltf::texture::WrappingMode| match w {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let sampler = texture.sampler();
        let (ws, wt) = (wrap(sampler.wrap_s()), wrap(sampler.wrap_t()));
        let source = self.doc.as_json().textures[texture.index()].source.value();
        self.decode_image(source, srgb, ws, wt)
    }

    /// Decodes image `source` with the given colour space and wrap modes.
    fn decode_image(
        &mut self,
        source: usize,
        srgb: bool,
        ws: Wrap,
        wt: Wrap,
    ) -> Result<Texture, String> {
        let image = self
            .doc
            .as_json()
            .images
            .get(source)
            .ok_or("its image does not exist")?
            .clone();
        self.images_read[source] = true;
        let bytes = self.image_bytes(&image)?;
        image_texture::decode(&bytes, srgb, ws, wt)
    }

    /// The encoded bytes of `image` (from its buffer view or URI).
    fn image_bytes(&mut self, image: &gltf::json::Image) -> Result<Vec<u8>, String> {
        Ok(if let Some(view) = image.buffer_view {
            let (buffer, offset, length) = {
                let v = self
                    .doc
                    .views()
                    .nth(view.value())
                    .ok_or("its buffer view does not exist")?;
                (v.buffer().index(), v.offset(), v.length())
            };
            self.view_bytes_at(view.value(), buffer, offset, length)
                .map_err(|e| e.to_string())?
                .to_vec()
        } else if let Some(uri) = &image.uri {
            self.uri_bytes(uri)?
        } else {
            return Err("its image has neither a uri nor a bufferView".into());
        })
    }

    fn uv_transform(&mut self, info: &gltf::texture::Info) -> (UvTransform, u32) {
        match info.texture_transform() {
            Some(t) => {
                let m =
                    UvTransform::from_offset_rotation_scale(t.offset(), t.rotation(), t.scale());
                if m.is_finite() {
                    (m, t.tex_coord().unwrap_or(info.tex_coord()))
                } else {
                    self.ignore("non-finite KHR_texture_transform values are ignored");
                    (UvTransform::IDENTITY, info.tex_coord())
                }
            }
            None => (UvTransform::IDENTITY, info.tex_coord()),
        }
    }

    /// [`Self::uv_transform`] for a `normalTexture`, whose KHR_texture_transform the `gltf`
    /// crate does not expose: read from the extension's JSON.
    fn normal_uv_transform(&mut self, info: &gltf::material::NormalTexture) -> (UvTransform, u32) {
        let Some(t) = info.extension_value("KHR_texture_transform") else {
            return (UvTransform::IDENTITY, info.tex_coord());
        };
        let pair = |key: &str, default: [f32; 2]| -> [f32; 2] {
            match t.get(key).and_then(|v| v.as_array()).map(Vec::as_slice) {
                Some([a, b]) => [
                    a.as_f64().map_or(f32::NAN, |v| v as f32),
                    b.as_f64().map_or(f32::NAN, |v| v as f32),
                ],
                Some(_) => [f32::NAN; 2],
                None => default,
            }
        };
        let rotation = t
            .get("rotation")
            .map_or(0.0, |v| v.as_f64().map_or(f32::NAN, |v| v as f32));
        let m = UvTransform::from_offset_rotation_scale(
            pair("offset", [0.0, 0.0]),
            rotation,
            pair("scale", [1.0, 1.0]),
        );
        let set = t
            .get("texCoord")
            .and_then(|v| v.as_u64())
            .map_or(info.tex_coord(), |s| s as u32);
        if m.is_finite() {
            (m, set)
        } else {
            self.ignore("non-finite KHR_texture_transform values are ignored");
            (UvTransform::IDENTITY, info.tex_coord())
        }
    }

    fn material(&mut self, m: &gltf::Material) -> Result<MappedMaterial, SceneError> {
        let at = match m.index() {
            Some(i) => format!("materials[{i}]"),
            None => "the default material".to_owned(),
        };
        let finite01 = |v: f32| {
            if v.is_finite() {
                v.clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let pbr = m.pbr_metallic_roughness();
        let base = pbr.base_color_factor().map(finite01);
        let factor = Rgb::new(base[0], base[1], base[2]);
        let mut uv_set = 0;
        let base_texture = match pbr.base_color_texture() {
            Some(info) => {
                let (xf, set) = self.uv_transform(&info);
                uv_set = set;
                self.texture(&info.texture(), true).map(|t| (t, xf))
            }
            None => None,
        };
        let mean_of = |s: &Self, t: u32| image_texture::mean_rgb(&s.textures[t as usize]);
        let (metal_factor, rough_factor) = (
            finite01(pbr.metallic_factor()),
            finite01(pbr.roughness_factor()),
        );
        // Whether `uv_set` is already taken by a texture (Prism meshes carry one uv set).
        let mut uv_taken = base_texture.is_some();
        let normal_map = match m.normal_texture() {
            Some(info) => {
                let (uv_transform, set) = self.normal_uv_transform(&info);
                if uv_taken && set != uv_set {
                    self.ignore(
                        "a normal map reading another TEXCOORD set than the base colour reads                          the base colour's (Prism meshes carry one uv set)",
                    );
                } else {
                    uv_set = set;
                    uv_taken = true;
                }
                let scale = info.scale();
                if !scale.is_finite() {
                    return Err(self.err(format!("{at}: normalTexture.scale is {scale}")));
                }
                self.texture(&info.texture(), false)
                    .map(|texture| NormalMap {
                        texture,
                        scale,
                        uv_transform,
                    })
            }
            None => None,
        };
        let transmission = m.transmission().map_or(0.0, |t| {
            let f = finite01(t.transmission_factor());
            if t.transmission_texture().is_some() {
                // The texture's red channel scales the factor; a texture means "somewhere".
                f
            } else {
                f
            }
        });
        // A transmissive material takes the metallic-roughness texture's mean roughness: the
        // texture is decoded for it and not kept.
        let mut mr_mean = None;
        if transmission > 0.0
            && let Some(info) = pbr.metallic_roughness_texture()
        {
            self.ignore(
                "the metallic-roughness texture of transmissive materials is reduced to its \
                 mean roughness",
            );
            match self.decode_texture(&info.texture(), false) {
                Ok(t) => mr_mean = Some(image_texture::mean_rgb(&t)),
                Err(e) => self.warnings.push(format!(
                    "{}: textures[{}]: {e}; the texture is left out",
                    self.path.display(),
                    info.texture().index()
                )),
            }
        }
        // The metallic-roughness texture, read per texel (linear: B metallic, G roughness).
        let metallic_roughness = match pbr.metallic_roughness_texture() {
            Some(info) if transmission == 0.0 => {
                let (uv_transform, set) = self.uv_transform(&info);
                self.texture(&info.texture(), false).map(|texture| {
                    if uv_taken && set != uv_set {
                        self.ignore(
                            "a metallic-roughness texture reading another TEXCOORD set than \
                             the base colour or normal map reads theirs (Prism meshes carry \
                             one uv set)",
                        );
                    } else {
                        uv_set = set;
                        uv_taken = true;
                    }
                    MetallicRoughnessMap {
                        texture,
                        metallic: metal_factor,
                        roughness: rough_factor,
                        uv_transform,
                    }
                })
            }
            _ => None,
        };
        // The whole material's metallic and roughness: the factors, times the texture's mean.
        let (metal, rough) = match (&metallic_roughness, mr_mean) {
            (Some(map), _) => {
                let mean = mean_of(self, map.texture);
                (metal_factor * mean.b, rough_factor * mean.g)
            }
            (None, Some(mean)) => (metal_factor * mean.b, rough_factor * mean.g),
            (None, None) => (metal_factor, rough_factor),
        };
        if m.occlusion_texture().is_some() {
            self.ignore("occlusion textures are ignored (a ray tracer computes occlusion)");
        }
        let strength = m.emissive_strength().unwrap_or(1.0);
        let e = m.emissive_factor();
        let emission = if strength.is_finite() && e.iter().all(|c| c.is_finite()) {
            Rgb::from(e).map(|c| c.max(0.0)) * strength.max(0.0)
        } else {
            Rgb::BLACK
        };
        // The emissive texture multiplies the emission per texel (sRGB-decoded); an
        // unreadable one is left out with a warning (`Self::texture`).
        let emissive_texture = match m.emissive_texture() {
            Some(info) if !emission.is_black() => {
                let (uv_transform, set) = self.uv_transform(&info);
                self.texture(&info.texture(), true).map(|texture| {
                    if uv_taken && set != uv_set {
                        self.ignore(
                            "an emissive texture reading another TEXCOORD set than the other \
                             textures of its material reads theirs (Prism meshes carry one uv \
                             set)",
                        );
                    } else {
                        uv_set = set;
                    }
                    EmissiveTexture {
                        texture,
                        uv_transform,
                    }
                })
            }
            _ => None,
        };
        let lamp = !emission.is_black() && m.emissive_texture().is_none();
        let alpha_mode = m.alpha_mode();
        let mut invisible = false;
        let mut alpha = None;
        let mut blend = None;
        match alpha_mode {
            gltf::material::AlphaMode::Mask => {
                let cutoff = m.alpha_cutoff().unwrap_or(0.5);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(self.err(format!("{at}: alphaCutoff must be ≥ 0, got {cutoff}")));
                }
                if base_texture.is_some() {
                    alpha = Some(AlphaMask {
                        factor: base[3],
                        cutoff,
                    });
                } else if base[3] < cutoff {
                    invisible = true;
                }
            }
            gltf::material::AlphaMode::Blend => blend = Some(base[3]),
            gltf::material::AlphaMode::Opaque => {}
        }
        let albedo = match base_texture {
            Some((texture, uv_transform)) => Albedo::Texture {
                texture,
                factor,
                uv_transform,
                alpha,
            },
            None => Albedo::Constant(factor),
        };
        let material = if transmission > 0.0 {
            let mut ior = m.ior().unwrap_or(1.5);
            if !ior.is_finite() || ior < 1.0 {
                self.ignore("an IOR below 1 is raised to 1");
                ior = if ior.is_finite() { 1.0 } else { 1.5 };
            }
            if transmission < 1.0 {
                self.ignore("partial transmission (factor < 1) is rendered as full transmission");
            }
            let thin = !m.volume().is_some_and(|v| v.thickness_factor() > 0.0);
            if factor != Rgb::WHITE && !thin {
                self.ignore("the base colour tint of transmissive materials with a volume is ignored (only volume absorption colours them)");
            }
            if alpha.is_some() {
                self.ignore("alpha masks on transmissive materials are ignored");
            }
            let absorption = match m.volume() {
                _ if thin => Rgb::BLACK,
                Some(v) => {
                    let d = v.attenuation_distance();
                    let c = v.attenuation_color();
                    if d.is_finite() && d > 0.0 {
                        Rgb::new(
                            -(c[0].clamp(1e-6, 1.0)).ln() / d,
                            -(c[1].clamp(1e-6, 1.0)).ln() / d,
                            -(c[2].clamp(1e-6, 1.0)).ln() / d,
                        )
                    } else {
                        Rgb::BLACK
                    }
                }
                None => Rgb::BLACK,
            };
            if thin {
                let tint = match base_texture {
                    Some((t, _)) => {
                        self.ignore("the base colour texture of thin-walled transmissive materials is reduced to its mean colour");
                        factor * mean_of(self, t)
                    }
                    None => factor,
                };
                Material::ThinDielectric {
                    ior,
                    tint,
                    roughness: rough,
                }
            } else {
                Material::Dielectric {
                    ior,
                    absorption,
                    roughness: rough,
                }
            }
        } else if let Some(map) = metallic_roughness
            && specularity_bound(&self.textures[map.texture as usize], &map) > DIFFUSE_SPECULARITY
        {
            // Per-texel metallic and roughness: a partial specular whose `s` and roughness
            // the core reads per hit (mirror where s ≥ 0.98, diffuse where s ≤ 0.02).
            Material::PartialSpecular {
                albedo,
                specularity: (metal * (1.0 - rough) * (1.0 - rough)).clamp(0.0, 1.0),
                roughness: rough,
                metallic_roughness: Some(map),
            }
        } else {
            let s = metal * (1.0 - rough) * (1.0 - rough);
            if s >= MIRROR_SPECULARITY {
                let tint = match base_texture {
                    Some((t, _)) => factor * mean_of(self, t),
                    None => factor,
                };
                if alpha.is_some() {
                    self.ignore("alpha masks on mirror materials are ignored");
                }
                Material::Mirror {
                    tint,
                    roughness: rough,
                }
            } else if s > DIFFUSE_SPECULARITY {
                Material::PartialSpecular {
                    albedo,
                    specularity: s,
                    roughness: rough,
                    metallic_roughness: None,
                }
            } else {
                Material::Diffuse { albedo }
            }
        };
        Ok(MappedMaterial {
            material,
            emission,
            invisible,
            uv_set,
            normal_map,
            blend,
            emissive_texture,
            lamp,
        })
    }
}

/// An upper bound of the specularity `s = m·(1 − r)²` anywhere on a surface under the
/// metallic-roughness map `map` of texture `texture`: `s` grows with `m` and falls with `r`,
/// and bilinear filtering stays within the texels' range, so `s(max m, min r)` bounds it.
fn specularity_bound(texture: &Texture, map: &MetallicRoughnessMap) -> f32 {
    let (mut m, mut r) = (0.0f32, 1.0f32);
    for t in texture.texels() {
        m = m.max(t[2]);
        r = r.min(t[1]);
    }
    let (m, r) = (map.metallic * m, map.roughness * r);
    m * (1.0 - r) * (1.0 - r)
}

/// The JSON chunk and the optional BIN chunk of a GLB container, every length checked.
/// Harmless faults (unaligned chunk lengths, a BIN chunk not right after the JSON) go into
/// `warnings`.
fn split_glb<'b>(
    bytes: &'b [u8],
    warnings: &mut Vec<String>,
) -> Result<(&'b [u8], Option<&'b [u8]>), String> {
    let u32_at = |o: usize| -> Option<usize> {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let version = u32_at(4).ok_or("the 12-byte header is truncated")?;
    if version != 2 {
        return Err(format!(
            "container version {version}; Prism reads version 2"
        ));
    }
    let length = u32_at(8).ok_or("the 12-byte header is truncated")?;
    if length > bytes.len() {
        return Err(format!(
            "the header says {length} bytes, but the file has {}",
            bytes.len()
        ));
    }
    let (mut offset, mut json, mut bin) = (12usize, None, None);
    let mut chunks = 0;
    while offset + 8 <= length {
        let (len, kind) = (u32_at(offset).unwrap_or(0), u32_at(offset + 4).unwrap_or(0));
        chunks += 1;
        if len % 4 != 0 {
            warnings.push(format!(
                "GLB: the chunk at offset {offset} has a length of {len}, not a multiple of 4"
            ));
        }
        let start = offset + 8;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= length)
            .ok_or_else(|| {
                format!("a chunk of {len} bytes at offset {offset} overruns the file")
            })?;
        match kind {
            0x4E4F_534A if json.is_none() && offset == 12 => json = Some(&bytes[start..end]),
            0x4E4F_534A => return Err("a second JSON chunk".into()),
            0x004E_4942 if bin.is_none() && json.is_some() => {
                if chunks != 2 {
                    warnings.push("GLB: the BIN chunk does not follow the JSON chunk".into());
                }
                bin = Some(&bytes[start..end]);
            }
            0x004E_4942 => return Err("a misplaced or second BIN chunk".into()),
            _ => {} // unknown chunks are skipped, as the specification says
        }
        offset = end.next_multiple_of(4);
    }
    let json = json.ok_or("the first chunk is not JSON")?;
    Ok((json, bin))
}

/// A second try at a document the `gltf` crate's strict schema refuses although the
/// specification allows it: animations are dropped (Prism ignores them, and newer
/// animation targets lack `node`) and a scene without `nodes` gets an empty list.
fn relaxed_parse(bytes: &[u8]) -> Option<gltf::Gltf> {
    if bytes.starts_with(b"glTF") {
        return None;
    }
    let mut v: gltf::json::Value = gltf::json::deserialize::from_slice(bytes).ok()?;
    integral_floats_to_integers(&mut v);
    let root = v.as_object_mut()?;
    root.remove("animations");
    if let Some(scenes) = root.get_mut("scenes").and_then(|s| s.as_array_mut()) {
        for s in scenes.iter_mut().filter_map(|s| s.as_object_mut()) {
            s.entry("nodes")
                .or_insert_with(|| gltf::json::Value::Array(Vec::new()));
        }
    }
    let json: gltf::json::Root = gltf::json::deserialize::from_value(v).ok()?;
    Some(gltf::Gltf {
        document: gltf::Document::from_json_without_validation(json),
        blob: None,
    })
}

/// JSON allows an integer to be written `1.0`; serde's integer fields do not.
fn integral_floats_to_integers(v: &mut gltf::json::Value) {
    use gltf::json::Value;
    match v {
        Value::Number(n) => {
            if let Some(f) = n.as_f64()
                && n.is_f64()
                && f.fract() == 0.0
                && (0.0..9.0e15).contains(&f)
            {
                *v = Value::from(f as u64);
            }
        }
        Value::Array(a) => a.iter_mut().for_each(integral_floats_to_integers),
        Value::Object(o) => o.values_mut().for_each(integral_floats_to_integers),
        _ => {}
    }
}

/// One component of type `dtype` at the start of `bytes` (little-endian), as `f64`.
fn component(bytes: &[u8], dtype: DataType) -> f64 {
    match dtype {
        DataType::I8 => bytes[0] as i8 as f64,
        DataType::U8 => bytes[0] as f64,
        DataType::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        DataType::U32 => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        DataType::F32 => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
    }
}

/// Triangles from an index list under a glTF primitive mode (lists, strips, fans); a
/// trailing incomplete triangle is dropped.
fn triangulate(indices: &[u32], mode: gltf::mesh::Mode) -> Vec<[u32; 3]> {
    use gltf::mesh::Mode;
    let n = indices.len();
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        Mode::TriangleStrip if n >= 3 => (0..n - 2)
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i], indices[i + 1], indices[i + 2]]
                } else {
                    [indices[i + 1], indices[i], indices[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan if n >= 3 => (1..n - 1)
            .map(|i| [indices[i], indices[i + 1], indices[0]])
            .collect(),
        _ => Vec::new(),
    }
}

/// Standard base64 (RFC 4648, `+/`, optional `=` padding, whitespace ignored).
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// `%XX` escapes of a relative URI decoded (UTF-8).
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
    fn base64_and_percent_decoding() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert!(base64_decode("a*b").is_none());
        assert_eq!(percent_decode("a%20b.bin").unwrap(), "a b.bin");
        assert!(percent_decode("bad%2").is_none());
    }

    #[test]
    fn strips_and_fans() {
        use gltf::mesh::Mode;
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(
            triangulate(&idx, Mode::TriangleStrip),
            vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]
        );
        assert_eq!(
            triangulate(&idx, Mode::TriangleFan),
            vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert_eq!(triangulate(&idx, Mode::Triangles), vec![[0, 1, 2]]);
        assert!(triangulate(&[0, 1], Mode::TriangleStrip).is_empty());
    }
}
