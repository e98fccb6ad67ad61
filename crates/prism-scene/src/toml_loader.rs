//! Prism's native TOML scene format → [`Scene`]: parsing, validation and conversion.
//!
//! The format is specified in `docs/scene-format.md`; its serde schema is
//! [`crate::toml_format`]. This module walks the parsed document (keeping every byte span),
//! hands each table to the schema struct of its kind, checks what the values mean, and turns
//! byte spans into `FILE:LINE:COLUMN` in every error and warning.

use crate::error::{LoadReport, SceneError};
use crate::motion_keys;
use crate::scene::{Mesh, Scene};
use crate::source_map::LineIndex;
use crate::toml_format::{
    BoxToml, CameraToml, CheckerToml, DielectricToml, DiffuseToml, DirectionalLightToml,
    DiskLightToml, DiskToml, EnvironmentToml, IncludeToml, MeshToml, MirrorToml, MotionKeyToml,
    MotionToml, Num, PartialSpecularToml, PlaneToml, PointLightToml, RectLightToml, Scale,
    SphereLightToml, SphereToml, SpotLightToml, TransformToml, TriangleToml, Triple,
};
use prism_core::{
    Albedo, EmissiveTexture, Environment, Instance, Light, Material, Motion, MotionTarget,
    NormalMap, Shape, ShapeGeometry, Texture, TransformKey, View,
};
use prism_math::{Mat4, Rgb, Vec2, Vec3};
use serde::Deserialize;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// The keys allowed at the top level of a scene file.
const TOP_LEVEL_KEYS: [&str; 7] = [
    "background",
    "camera",
    "environment",
    "materials",
    "lights",
    "shapes",
    "include",
];
/// The values of `type` in `[materials.NAME]`.
const MATERIAL_TYPES: [&str; 4] = ["diffuse", "mirror", "partial_specular", "dielectric"];
/// The values of `type` in `[[lights]]`.
const LIGHT_TYPES: [&str; 6] = ["point", "directional", "spot", "sphere", "rect", "disk"];
/// The values of `type` in `[[shapes]]`.
const SHAPE_TYPES: [&str; 6] = ["sphere", "plane", "disk", "box", "triangle", "mesh"];

/// Parses a scene in Prism's native TOML format (`docs/scene-format.md`).
///
/// `path` is used only to name the file in errors and warnings. Every problem is a
/// [`SceneError::Invalid`] with the line and column of the offending key or value where the
/// document has one.
pub fn parse_toml(text: &str, path: &Path) -> std::result::Result<(Scene, LoadReport), SceneError> {
    parse_toml_nested(text, path, 0)
}

/// [`parse_toml`] for a file reached through `depth` levels of `[[include]]`.
pub(crate) fn parse_toml_nested(
    text: &str,
    path: &Path,
    depth: u32,
) -> std::result::Result<(Scene, LoadReport), SceneError> {
    let lines = LineIndex::new(text);
    let locate = |span: Option<Range<usize>>| match span {
        Some(s) => {
            let (line, column) = lines.locate(s.start);
            (Some(line), Some(column))
        }
        None => (None, None),
    };
    let mut builder = Builder {
        base_dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        depth,
        ..Builder::default()
    };
    match builder.document(text) {
        Ok(scene) => {
            let warnings = builder
                .warnings
                .into_iter()
                .map(|w| {
                    let loc = match locate(w.span) {
                        (Some(l), Some(c)) => format!(":{l}:{c}"),
                        _ => String::new(),
                    };
                    format!("{}{loc}: {}", path.display(), w.message)
                })
                .collect();
            Ok((
                scene,
                LoadReport {
                    warnings,
                    ..LoadReport::default()
                },
            ))
        }
        Err(p) => {
            let (line, column) = locate(p.span);
            Err(SceneError::Invalid {
                path: path.to_owned(),
                line,
                column,
                message: p.message,
            })
        }
    }
}

/// Something wrong (or worth a warning) at a place in the file.
#[derive(Debug)]
struct Problem {
    /// Byte range in the file, where known.
    span: Option<Range<usize>>,
    /// What is wrong, with the context (`shape 3 (sphere): ...`) in front.
    message: String,
}

type Result<T> = std::result::Result<T, Problem>;

/// A problem at `span` (`None` where the file has no place for it).
fn problem(span: impl Into<Option<Range<usize>>>, message: impl Into<String>) -> Problem {
    Problem {
        span: span.into(),
        message: message.into(),
    }
}

/// The state of one conversion: what has been built so far and the warnings.
#[derive(Default)]
struct Builder {
    materials: Vec<Material>,
    material_names: Vec<String>,
    /// Name → index into `materials`.
    material_index: HashMap<String, u32>,
    /// Whether each material is used by some shape.
    material_used: Vec<bool>,
    /// Where each material was defined (its key), for warnings.
    material_spans: Vec<Range<usize>>,
    shapes: Vec<Shape>,
    meshes: Vec<Mesh>,
    /// One placement per mesh.
    instances: Vec<Instance>,
    /// All `type = "triangle"` shapes, gathered into one mesh at the end.
    loose_triangles: Mesh,
    lights: Vec<Light>,
    textures: Vec<Texture>,
    /// Emission of the materials that emit (index, radiance): `emission = [..]` of this
    /// file's materials and the emission of included ones.
    emission: Vec<(u32, Rgb)>,
    /// Keyframed motion of the camera, instances and shapes.
    motion: Vec<Motion>,
    /// Normal maps of included materials (index, map); TOML materials have none.
    normal_maps: Vec<(u32, NormalMap)>,
    /// Emissive textures by material index (from included glTF files).
    emissive_textures: Vec<(u32, EmissiveTexture)>,
    /// BLEND coverage of included materials (index, alpha factor); TOML materials have none.
    blend: Vec<(u32, f32)>,
    warnings: Vec<Problem>,
    /// The folder `[[include]]` paths are relative to.
    base_dir: PathBuf,
    /// How many includes deep this file is.
    depth: u32,
}

impl Builder {
    /// The whole document.
    fn document(&mut self, text: &str) -> Result<Scene> {
        let root = DeTable::parse(text)
            .map_err(|e| problem(e.span(), format!("TOML syntax error: {}", e.message())))?;
        let mut root = root.into_inner();

        // Report the first unknown key in file order (the map itself is sorted by name).
        let unknown = root
            .keys()
            .filter(|k| !TOP_LEVEL_KEYS.contains(&k.get_ref().as_ref()))
            .min_by_key(|k| k.span().start);
        if let Some(key) = unknown {
            return Err(problem(
                key.span(),
                format!(
                    "unknown top-level key `{}`; expected one of {}",
                    key.get_ref(),
                    list(&TOP_LEVEL_KEYS)
                ),
            ));
        }

        let environment = match (root.remove("background"), root.remove("environment")) {
            (Some(_), Some(v)) => {
                return Err(problem(
                    v.span(),
                    "give either `background = [r, g, b]` or an [environment] map, not both",
                ));
            }
            (Some(v), None) => {
                let t: Triple = deserialize(v, "background")?;
                Environment::Constant(radiance(&t, "background", "background")?)
            }
            (None, Some(v)) => self.environment(v)?,
            (None, None) => Environment::Constant(Rgb::BLACK),
        };
        let camera = match root.remove("camera") {
            Some(v) => self.camera(v)?,
            None => {
                return Err(problem(
                    None,
                    "missing [camera] table (with position, look_at and fov_y)",
                ));
            }
        };
        if let Some(v) = root.remove("materials") {
            self.materials(v)?;
        }
        if let Some(v) = root.remove("lights") {
            for (i, item) in array_of_tables(v, "lights")?.into_iter().enumerate() {
                self.light(i + 1, item)?;
            }
        }
        if let Some(v) = root.remove("shapes") {
            for (i, item) in array_of_tables(v, "shapes")?.into_iter().enumerate() {
                self.shape(i + 1, item)?;
            }
        }
        if let Some(v) = root.remove("include") {
            for (i, item) in array_of_tables(v, "include")?.into_iter().enumerate() {
                let ctx = format!("include {}", i + 1);
                let inc: IncludeToml = deserialize(item, &ctx)?;
                self.include(&inc, &ctx)?;
            }
        }
        Ok(self.finish(camera, environment))
    }

    /// Gathers the parts into a scene, adding the warnings that need the whole picture.
    fn finish(&mut self, camera: View, environment: Environment) -> Scene {
        for (i, used) in self.material_used.iter().enumerate() {
            if !used {
                self.warnings.push(problem(
                    self.material_spans[i].clone(),
                    format!(
                        "material `{}` is defined but no shape uses it",
                        self.material_names[i]
                    ),
                ));
            }
        }
        if !self.loose_triangles.triangles.is_empty() {
            self.loose_triangles.name = "triangles".to_owned();
            let mesh = self.meshes.len() as u32;
            self.meshes.push(std::mem::take(&mut self.loose_triangles));
            self.instances.push(Instance {
                mesh,
                world_from_object: Mat4::IDENTITY,
            });
        }
        if self.shapes.is_empty() && self.meshes.is_empty() {
            self.warnings.push(problem(
                None,
                "the scene has no shapes: only the background will show",
            ));
        }
        let sky = !matches!(environment, Environment::Constant(c) if c.is_black());
        if self.lights.is_empty() && self.emission.is_empty() && !sky {
            self.warnings.push(problem(
                None,
                "the scene has no lights: diffuse surfaces will be black",
            ));
        } else if self.lights.is_empty() && self.emission.is_empty() {
            self.warnings.push(problem(
                None,
                "the scene has no [[lights]]: only the `cook` integrator lights it (by its \
                 environment); under `whitted` diffuse surfaces are black",
            ));
        } else if self.lights.is_empty() {
            self.warnings.push(problem(
                None,
                "the scene has no [[lights]]: it is lit by its emissive materials (the `whitted` \
                 integrator sees each emissive triangle or sphere or disk shape as a point \
                 emitter at its centre) and, under `cook` only, by its environment",
            ));
        }
        let emission = if self.emission.is_empty() {
            Vec::new()
        } else {
            let mut e = vec![Rgb::BLACK; self.materials.len()];
            for &(i, rgb) in &self.emission {
                e[i as usize] = rgb;
            }
            e
        };
        let normal_maps = if self.normal_maps.is_empty() {
            Vec::new()
        } else {
            let mut n = vec![None; self.materials.len()];
            for &(i, map) in &self.normal_maps {
                n[i as usize] = Some(map);
            }
            n
        };
        let emissive_textures = if self.emissive_textures.is_empty() {
            Vec::new()
        } else {
            let mut n = vec![None; self.materials.len()];
            for &(i, map) in &self.emissive_textures {
                n[i as usize] = Some(map);
            }
            n
        };
        let blend = if self.blend.is_empty() {
            Vec::new()
        } else {
            let mut b = vec![None; self.materials.len()];
            for &(i, alpha) in &self.blend {
                b[i as usize] = Some(alpha);
            }
            b
        };
        Scene {
            camera,
            materials: std::mem::take(&mut self.materials),
            material_names: std::mem::take(&mut self.material_names),
            meshes: std::mem::take(&mut self.meshes),
            instances: std::mem::take(&mut self.instances),
            shapes: std::mem::take(&mut self.shapes),
            lights: std::mem::take(&mut self.lights),
            environment,
            textures: std::mem::take(&mut self.textures),
            emission,
            motion: std::mem::take(&mut self.motion),
            normal_maps,
            blend,
            emissive_textures,
        }
    }

    /// `[[include]]`: loads the file and merges its meshes, instances, materials, textures
    /// and (unless `lights = false`) lights, placed by `transform`; its camera and background
    /// are ignored. With `material`, every included triangle uses that material of this file.
    fn include(&mut self, inc: &IncludeToml, ctx: &str) -> Result<()> {
        let path = self.base_dir.join(inc.file.get_ref());
        let at = |m: String| {
            problem(
                inc.file.span(),
                format!("{ctx} (`{}`): {m}", inc.file.get_ref()),
            )
        };
        if self.depth >= MAX_INCLUDE_DEPTH {
            return Err(at(format!(
                "includes nest deeper than {MAX_INCLUDE_DEPTH} levels (does a file include itself?)"
            )));
        }
        let (scene, report) =
            crate::load::load_nested(&path, self.depth + 1).map_err(|e| at(e.to_string()))?;
        let place = match &inc.transform {
            Some(t) => transform(t, ctx)?,
            None => Mat4::IDENTITY,
        };
        let include_motion = placement_motion(&inc.motion, inc.transform.is_some(), ctx)?;
        let identity = place == Mat4::IDENTITY && include_motion.is_none();
        let override_material = match &inc.material {
            Some(name) => Some(self.material_ref(name, ctx)?),
            None => None,
        };
        // Materials and textures, re-indexed.
        let material_base = self.materials.len() as u32;
        let texture_base = self.textures.len() as u32;
        if override_material.is_none() {
            for (i, m) in scene.materials.iter().enumerate() {
                let mut m = *m;
                reindex_textures(&mut m, texture_base);
                let name = format!(
                    "{}:{}",
                    inc.file.get_ref(),
                    scene.material_names.get(i).map_or("", |n| n)
                );
                self.materials.push(m);
                self.material_names.push(name);
                self.material_used.push(true);
                self.material_spans.push(inc.file.span());
            }
            self.textures.extend(scene.textures);
            for (i, e) in scene.emission.iter().enumerate() {
                if !e.is_black() {
                    self.emission.push((material_base + i as u32, *e));
                }
            }
            for (i, map) in scene.normal_maps.iter().enumerate() {
                if let Some(map) = map {
                    let map = NormalMap {
                        texture: map.texture + texture_base,
                        ..*map
                    };
                    self.normal_maps.push((material_base + i as u32, map));
                }
            }
            for (i, map) in scene.emissive_textures.iter().enumerate() {
                if let Some(map) = map {
                    let map = EmissiveTexture {
                        texture: map.texture + texture_base,
                        ..*map
                    };
                    self.emissive_textures.push((material_base + i as u32, map));
                }
            }
            for (i, alpha) in scene.blend.iter().enumerate() {
                if let Some(alpha) = alpha {
                    self.blend.push((material_base + i as u32, *alpha));
                }
            }
        }
        let remap = |m: u32| override_material.unwrap_or(material_base + m);
        // Meshes and their placements.
        let mesh_base = self.meshes.len() as u32;
        let instance_base = self.instances.len() as u32;
        for mut mesh in scene.meshes {
            mesh.materials.iter_mut().for_each(|m| *m = remap(*m));
            self.meshes.push(mesh);
        }
        let inner_motion = |target: MotionTarget| scene.motion.iter().find(|m| m.target == target);
        for (i, inst) in scene.instances.iter().enumerate() {
            let index = instance_base + i as u32;
            let inner = inner_motion(MotionTarget::Instance(i as u32));
            let world_from_object = place * inst.world_from_object;
            self.instances.push(Instance {
                mesh: mesh_base + inst.mesh,
                world_from_object,
            });
            // A moving include or a moving included instance: the product of the two
            // placements, sampled over the union of their keys.
            if include_motion.is_none() && inner.is_none() {
                continue;
            }
            let outer_at = |t: f32| include_motion.as_ref().map_or(place, |m| m.at(t).matrix());
            let inner_at = |t: f32| inner.map_or(inst.world_from_object, |m| m.at(t).matrix());
            let moving: Vec<&Motion> = include_motion.iter().chain(inner).collect();
            let times = motion_keys::sample_times(&moving, PRODUCT_SAMPLES);
            let keys = motion_keys::sample(&times, |t| outer_at(t) * inner_at(t)).map_err(|t| {
                at(format!(
                    "instance {i} of the file cannot move with this motion: at time {t} its                      placement shears (a rotated non-uniform scale), which keys cannot express"
                ))
            })?;
            self.motion.push(Motion {
                target: MotionTarget::Instance(index),
                keys,
            });
        }
        if !scene.shapes.is_empty() && !identity {
            return Err(at(
                "has analytic shapes, which cannot be transformed: include it without `transform` or `motion`"
                    .into(),
            ));
        }
        let shape_base = self.shapes.len() as u32;
        for (i, mut shape) in scene.shapes.into_iter().enumerate() {
            shape.material = remap(shape.material);
            self.shapes.push(shape);
            if let Some(m) = inner_motion(MotionTarget::Shape(i as u32)) {
                self.motion.push(Motion {
                    target: MotionTarget::Shape(shape_base + i as u32),
                    keys: m.keys.clone(),
                });
            }
        }
        // Lights, unless the loader made them up or the include says no.
        if inc.lights.unwrap_or(true) && !report.default_light {
            for light in scene.lights {
                self.lights.push(light.transformed(&place));
            }
        }
        for w in report.warnings {
            self.warnings
                .push(problem(inc.file.span(), format!("{ctx}: {w}")));
        }
        Ok(())
    }

    /// `[environment]`: an equirectangular map (read now, relative to this file) times
    /// `scale`.
    fn environment(&mut self, value: Spanned<DeValue<'_>>) -> Result<Environment> {
        let ctx = "[environment]";
        if let Some(table) = value.get_ref().as_table() {
            misplaced_background(table, ctx)?;
        }
        let env: EnvironmentToml = deserialize(value, ctx)?;
        let scale = match &env.scale {
            None => Rgb::WHITE,
            Some(Scale::Uniform(n)) => {
                if n.value < 0.0 {
                    return Err(problem(
                        n.span.clone(),
                        format!("{ctx}: scale must be ≥ 0, got {}", n.value),
                    ));
                }
                Rgb::splat(n.value)
            }
            Some(Scale::PerAxis(t)) => radiance(t, ctx, "scale")?,
        };
        let path = self.base_dir.join(env.map.get_ref());
        let at = |m: String| {
            problem(
                env.map.span(),
                format!(
                    "{ctx}: map `{}` ({}): {m}",
                    env.map.get_ref(),
                    path.display()
                ),
            )
        };
        let bytes = std::fs::read(&path).map_err(|e| at(format!("cannot read it: {e}")))?;
        let texture = crate::image_texture::decode_radiance(&bytes).map_err(at)?;
        if scale.is_black() || texture.texels().iter().all(|t| t[..3] == [0.0; 3]) {
            self.warnings.push(problem(
                env.map.span(),
                format!("{ctx}: the map (times scale) is black: it gives no light"),
            ));
        }
        let index = self.textures.len() as u32;
        self.textures.push(texture);
        Ok(Environment::Map {
            texture: index,
            scale,
        })
    }

    /// `[camera]`.
    fn camera(&mut self, value: Spanned<DeValue<'_>>) -> Result<View> {
        let span = value.span();
        let ctx = "[camera]";
        if let Some(table) = value.get_ref().as_table() {
            misplaced_background(table, ctx)?;
        }
        let c: CameraToml = deserialize(value, ctx)?;
        let position = vec3(&c.position);
        let target = vec3(&c.look_at);
        let forward = (target - position).try_normalize().ok_or_else(|| {
            problem(
                c.look_at.span.clone(),
                format!(
                    "{ctx}: look_at must differ from position, both are {}",
                    show3(position)
                ),
            )
        })?;
        let up = match &c.up {
            Some(t) => direction(t, ctx, "up")?,
            None => Vec3::Y,
        };
        // |forward × up| = sin of the angle between them; below 1e-4 (0.006°) the frame is
        // numerically meaningless.
        if forward.cross(up).length() < 1e-4 {
            return Err(problem(
                c.up.as_ref().map_or(span, |t| t.span.clone()),
                format!(
                    "{ctx}: up {} is parallel to the view direction {} (position → look_at); \
                     choose an up that is not",
                    show3(up),
                    show3(forward)
                ),
            ));
        }
        let fov = c.fov_y.value;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(problem(
                c.fov_y.span.clone(),
                format!("{ctx}: fov_y must be in (0, 180) degrees, got {fov}"),
            ));
        }
        let view = View::look_at(position, target, up, fov.to_radians()).ok_or_else(|| {
            problem(
                c.position.span.clone(),
                format!("{ctx}: these values do not define a camera"),
            )
        })?;
        let aperture = match (&c.aperture_radius, &c.f_number) {
            (Some(_), Some(n)) => {
                return Err(problem(
                    n.span.clone(),
                    format!("{ctx}: give aperture_radius or f_number, not both"),
                ));
            }
            (Some(a), None) if !(a.value.is_finite() && a.value >= 0.0) => {
                return Err(problem(
                    a.span.clone(),
                    format!("{ctx}: aperture_radius must be ≥ 0, got {}", a.value),
                ));
            }
            (Some(a), None) => a.value,
            (None, Some(n)) if !(n.value.is_finite() && n.value > 0.0) => {
                return Err(problem(
                    n.span.clone(),
                    format!("{ctx}: f_number must be > 0, got {}", n.value),
                ));
            }
            (None, Some(n)) => view.aperture_radius_for_f_number(n.value),
            (None, None) => 0.0,
        };
        let focus = match &c.focus_distance {
            Some(f) if !(f.value.is_finite() && f.value > 0.0) => {
                return Err(problem(
                    f.span.clone(),
                    format!("{ctx}: focus_distance must be > 0, got {}", f.value),
                ));
            }
            Some(f) => f.value,
            None => view.focus_distance,
        };
        let (open, close) = match &c.shutter {
            None => (0.0, 0.0),
            Some(s) => {
                let [open, close] = [s.items[0].value, s.items[1].value];
                if open > close {
                    return Err(problem(
                        s.span.clone(),
                        format!(
                            "{ctx}: shutter must be [open, close] with open ≤ close, got \
                             [{open}, {close}]"
                        ),
                    ));
                }
                (open, close)
            }
        };
        if let Some(keys) = &c.motion {
            check_key_times(keys.get_ref().iter().map(|k| &k.time), keys.span(), ctx)?;
            let mut out: Vec<TransformKey> = Vec::with_capacity(keys.get_ref().len());
            for (i, k) in keys.get_ref().iter().enumerate() {
                let kctx = format!("{ctx}: motion key {i}");
                let p = k.position.as_ref().map_or(position, vec3);
                let l = k.look_at.as_ref().map_or(target, vec3);
                let u = match &k.up {
                    Some(t) => direction(t, &kctx, "up")?,
                    None => up,
                };
                let v = View::look_at(p, l, u, fov.to_radians());
                let key = v
                    .and_then(|v| motion_keys::key_from_matrix(k.time.value, &v.world_from_camera));
                let Some(mut key) = key else {
                    return Err(problem(
                        k.time.span.clone(),
                        format!(
                            "{kctx}: position {}, look_at {} and up {} do not define a camera \
                             (look_at at the position, or up along the view)",
                            show3(p),
                            show3(l),
                            show3(u)
                        ),
                    ));
                };
                // A rigid transform: the scale is 1 up to rounding.
                key.scale = Vec3::ONE;
                if let Some(prev) = out.last()
                    && prev.rotation.dot(key.rotation) < 0.0
                {
                    key.rotation = -key.rotation;
                }
                out.push(key);
            }
            self.motion.push(Motion {
                target: MotionTarget::Camera,
                keys: out,
            });
        }
        Ok(view.with_lens(aperture, focus).with_shutter(open, close))
    }

    /// `[materials.NAME]`, in file order.
    fn materials(&mut self, value: Spanned<DeValue<'_>>) -> Result<()> {
        let span = value.span();
        let DeValue::Table(table) = value.into_inner() else {
            return Err(problem(
                span,
                "`materials` must be a table of named materials: write [materials.NAME]",
            ));
        };
        let mut entries: Vec<_> = table.into_iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        for (key, value) in entries {
            let name = key.get_ref().to_string();
            let what = format!("material `{name}`");
            let (kind, body) = split_type(value, &what, &MATERIAL_TYPES)?;
            let ctx = format!("{what} ({})", kind.get_ref());
            let (material, emission) = match kind.get_ref().as_str() {
                "diffuse" => {
                    let body_span = body.span();
                    let m: DiffuseToml = deserialize(body, &ctx)?;
                    let material = Material::Diffuse {
                        albedo: albedo(m.color, m.checker, body_span, &ctx)?,
                    };
                    (material, m.emission)
                }
                "mirror" => {
                    let m: MirrorToml = deserialize(body, &ctx)?;
                    let tint = match &m.tint {
                        Some(t) => reflectance(t, &ctx, "tint")?,
                        None => Rgb::WHITE,
                    };
                    let material = Material::Mirror {
                        tint,
                        roughness: roughness(&m.roughness, &ctx)?,
                    };
                    (material, m.emission)
                }
                "partial_specular" => {
                    let body_span = body.span();
                    let m: PartialSpecularToml = deserialize(body, &ctx)?;
                    let s = &m.specularity;
                    if !(0.0..=1.0).contains(&s.value) {
                        return Err(problem(
                            s.span.clone(),
                            format!("{ctx}: specularity must be in [0, 1], got {}", s.value),
                        ));
                    }
                    let material = Material::PartialSpecular {
                        albedo: albedo(m.color, m.checker, body_span, &ctx)?,
                        specularity: s.value,
                        roughness: roughness(&m.roughness, &ctx)?,
                        metallic_roughness: None,
                    };
                    (material, m.emission)
                }
                _ => {
                    let m: DielectricToml = deserialize(body, &ctx)?;
                    (dielectric(&m, &ctx)?, m.emission)
                }
            };
            if self.material_index.contains_key(&name) {
                // TOML itself refuses duplicate keys; this is only a guard.
                return Err(problem(key.span(), format!("{what} is defined twice")));
            }
            if let Some(t) = &emission {
                let e = radiance(t, &ctx, "emission")?;
                if !e.is_black() {
                    self.emission.push((self.materials.len() as u32, e));
                }
            }
            self.material_index
                .insert(name.clone(), self.materials.len() as u32);
            self.materials.push(material);
            self.material_names.push(name);
            self.material_used.push(false);
            self.material_spans.push(key.span());
        }
        Ok(())
    }

    /// The index of the material a shape names, marking it used.
    fn material_ref(&mut self, name: &Spanned<String>, ctx: &str) -> Result<u32> {
        match self.material_index.get(name.get_ref()) {
            Some(&i) => {
                self.material_used[i as usize] = true;
                Ok(i)
            }
            None => {
                let defined = if self.material_names.is_empty() {
                    "no materials are defined (add a [materials.NAME] table)".to_owned()
                } else {
                    format!("defined materials: {}", list(&self.material_names))
                };
                Err(problem(
                    name.span(),
                    format!("{ctx}: unknown material `{}`; {defined}", name.get_ref()),
                ))
            }
        }
    }

    /// The `index`-th (from 1) `[[lights]]`.
    fn light(&mut self, index: usize, value: Spanned<DeValue<'_>>) -> Result<()> {
        let what = format!("light {index}");
        let (kind, body) = split_type(value, &what, &LIGHT_TYPES)?;
        let ctx = format!("{what} ({})", kind.get_ref());
        let light = match kind.get_ref().as_str() {
            "point" => {
                let l: PointLightToml = deserialize(body, &ctx)?;
                Light::Point {
                    position: vec3(&l.position),
                    intensity: self.strength(l.color.as_ref(), &l.intensity, &ctx, "intensity")?,
                }
            }
            "directional" => {
                let l: DirectionalLightToml = deserialize(body, &ctx)?;
                Light::Directional {
                    direction: direction(&l.direction, &ctx, "direction")?,
                    irradiance: self.strength(l.color.as_ref(), &l.intensity, &ctx, "intensity")?,
                }
            }
            "sphere" => {
                let l: SphereLightToml = deserialize(body, &ctx)?;
                Light::Sphere {
                    center: vec3(&l.center),
                    radius: positive(&l.radius, &ctx, "radius")?,
                    radiance: self.strength(l.color.as_ref(), &l.radiance, &ctx, "radiance")?,
                }
            }
            "rect" => {
                let l: RectLightToml = deserialize(body, &ctx)?;
                let (edge_u, edge_v) = (vec3(&l.edge_u), vec3(&l.edge_v));
                if is_degenerate(Vec3::ZERO, edge_u, edge_v) {
                    return Err(problem(
                        l.edge_v.span.clone(),
                        format!(
                            "{ctx}: edge_u {} and edge_v {} must be non-zero and not parallel",
                            show3(edge_u),
                            show3(edge_v)
                        ),
                    ));
                }
                Light::Rect {
                    corner: vec3(&l.corner),
                    edge_u,
                    edge_v,
                    radiance: self.strength(l.color.as_ref(), &l.radiance, &ctx, "radiance")?,
                }
            }
            "disk" => {
                let l: DiskLightToml = deserialize(body, &ctx)?;
                Light::Disk {
                    center: vec3(&l.center),
                    normal: direction(&l.normal, &ctx, "normal")?,
                    radius: positive(&l.radius, &ctx, "radius")?,
                    radiance: self.strength(l.color.as_ref(), &l.radiance, &ctx, "radiance")?,
                }
            }
            _ => {
                let l: SpotLightToml = deserialize(body, &ctx)?;
                // Defaults of KHR_lights_punctual: innerConeAngle 0, outerConeAngle π/4.
                let inner = l.inner_cone.as_ref().map_or(0.0, |n| n.value);
                let outer = l.outer_cone.as_ref().map_or(45.0, |n| n.value);
                let at = |n: &Option<Num>| n.as_ref().map(|n| n.span.clone());
                if !(outer > 0.0 && outer <= 90.0) {
                    return Err(problem(
                        at(&l.outer_cone),
                        format!("{ctx}: outer_cone must be in (0, 90] degrees, got {outer}"),
                    ));
                }
                if !(inner >= 0.0 && inner < outer) {
                    return Err(problem(
                        at(&l.inner_cone).or(at(&l.outer_cone)),
                        format!(
                            "{ctx}: inner_cone must be in [0, outer_cone) degrees; got inner_cone \
                             {inner}, outer_cone {outer}{}",
                            if l.outer_cone.is_none() {
                                " (the default)"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
                Light::Spot {
                    position: vec3(&l.position),
                    direction: direction(&l.direction, &ctx, "direction")?,
                    intensity: self.strength(l.color.as_ref(), &l.intensity, &ctx, "intensity")?,
                    inner_cone: inner.to_radians(),
                    outer_cone: outer.to_radians(),
                }
            }
        };
        self.lights.push(light);
        Ok(())
    }

    /// `color × intensity` of a light, both ≥ 0 (`key` names the strength: `intensity` or
    /// `radiance`).
    fn strength(
        &mut self,
        color: Option<&Triple>,
        intensity: &Num,
        ctx: &str,
        key: &str,
    ) -> Result<Rgb> {
        let c = match color {
            Some(t) => radiance(t, ctx, "color")?,
            None => Rgb::WHITE,
        };
        let i = intensity.value;
        if i < 0.0 {
            return Err(problem(
                intensity.span.clone(),
                format!("{ctx}: {key} must be ≥ 0, got {i}"),
            ));
        }
        let rgb = c * i;
        if !rgb.is_finite() {
            return Err(problem(
                intensity.span.clone(),
                format!("{ctx}: color × {key} overflows single precision"),
            ));
        }
        if rgb.is_black() {
            self.warnings.push(problem(
                intensity.span.clone(),
                format!("{ctx}: gives no light (color × {key} is zero)"),
            ));
        }
        Ok(rgb)
    }

    /// The `index`-th (from 1) `[[shapes]]`.
    fn shape(&mut self, index: usize, value: Spanned<DeValue<'_>>) -> Result<()> {
        let what = format!("shape {index}");
        let (kind, body) = split_type(value, &what, &SHAPE_TYPES)?;
        let ctx = format!("{what} ({})", kind.get_ref());
        let (geometry, material, motion) = match kind.get_ref().as_str() {
            "sphere" => {
                let s: SphereToml = deserialize(body, &ctx)?;
                let g = ShapeGeometry::Sphere {
                    center: vec3(&s.center),
                    radius: positive(&s.radius, &ctx, "radius")?,
                };
                (g, self.material_ref(&s.material, &ctx)?, s.motion)
            }
            "plane" => {
                let s: PlaneToml = deserialize(body, &ctx)?;
                let g = ShapeGeometry::Plane {
                    point: vec3(&s.point),
                    normal: direction(&s.normal, &ctx, "normal")?,
                };
                (g, self.material_ref(&s.material, &ctx)?, s.motion)
            }
            "disk" => {
                let s: DiskToml = deserialize(body, &ctx)?;
                let g = ShapeGeometry::Disk {
                    center: vec3(&s.center),
                    normal: direction(&s.normal, &ctx, "normal")?,
                    radius: positive(&s.radius, &ctx, "radius")?,
                };
                (g, self.material_ref(&s.material, &ctx)?, s.motion)
            }
            "box" => {
                let s: BoxToml = deserialize(body, &ctx)?;
                let (min, max) = (vec3(&s.min), vec3(&s.max));
                for (axis, name) in ["x", "y", "z"].iter().enumerate() {
                    if min[axis] >= max[axis] {
                        return Err(problem(
                            s.max.items[axis].span.clone(),
                            format!(
                                "{ctx}: min must be < max on every axis; on {name}, min is {} \
                                 and max is {}",
                                min[axis], max[axis]
                            ),
                        ));
                    }
                }
                (
                    ShapeGeometry::Box { min, max },
                    self.material_ref(&s.material, &ctx)?,
                    s.motion,
                )
            }
            "triangle" => {
                let t: TriangleToml = deserialize(body, &ctx)?;
                return self.triangle(&t, &ctx);
            }
            _ => {
                let m: MeshToml = deserialize(body, &ctx)?;
                return self.mesh(m, index, &ctx);
            }
        };
        if let Some(keys) = &motion {
            let keys = motion_keys_toml(keys, &ctx, true)?;
            self.motion.push(Motion {
                target: MotionTarget::Shape(self.shapes.len() as u32),
                keys,
            });
        }
        self.shapes.push(Shape { geometry, material });
        Ok(())
    }

    /// A `type = "triangle"` shape, added to the mesh of loose triangles.
    fn triangle(&mut self, t: &TriangleToml, ctx: &str) -> Result<()> {
        let [a, b, c] = [0, 1, 2].map(|i| vec3(&t.vertices.items[i]));
        if is_degenerate(a, b, c) {
            return Err(problem(
                t.vertices.span.clone(),
                format!(
                    "{ctx}: the vertices {}, {}, {} are collinear or coincide (zero area)",
                    show3(a),
                    show3(b),
                    show3(c)
                ),
            ));
        }
        let material = self.material_ref(&t.material, ctx)?;
        let mesh = &mut self.loose_triangles;
        let first = mesh.positions.len() as u32;
        mesh.positions.extend([a, b, c]);
        mesh.triangles.push([first, first + 1, first + 2]);
        mesh.materials.push(material);
        Ok(())
    }

    /// A `type = "mesh"` shape.
    fn mesh(&mut self, m: MeshToml, index: usize, ctx: &str) -> Result<()> {
        let material = self.material_ref(&m.material, ctx)?;
        let positions: Vec<Vec3> = m.positions.get_ref().iter().map(vec3).collect();
        let count = positions.len();
        if count > u32::MAX as usize {
            return Err(problem(
                m.positions.span(),
                format!("{ctx}: more than 2³² positions"),
            ));
        }
        if m.triangles.get_ref().is_empty() {
            return Err(problem(
                m.triangles.span(),
                format!("{ctx}: triangles is empty"),
            ));
        }
        let mut triangles = Vec::with_capacity(m.triangles.get_ref().len());
        let mut degenerate: Option<(usize, Range<usize>)> = None;
        let mut degenerate_count = 0usize;
        for (t, tri) in m.triangles.get_ref().iter().enumerate() {
            let idx = [0, 1, 2].map(|k| *tri.items[k].get_ref());
            for (k, &i) in idx.iter().enumerate() {
                if i as usize >= count {
                    return Err(problem(
                        tri.items[k].span(),
                        format!(
                            "{ctx}: triangle {t} refers to vertex {i}, but there are only {count} \
                             positions (indices count from 0)"
                        ),
                    ));
                }
            }
            let [a, b, c] = idx.map(|i| positions[i as usize]);
            if is_degenerate(a, b, c) {
                degenerate_count += 1;
                degenerate.get_or_insert((t, tri.span.clone()));
            }
            triangles.push(idx);
        }
        if let Some((t, span)) = degenerate {
            self.warnings.push(problem(
                span,
                format!(
                    "{ctx}: {degenerate_count} degenerate (zero-area) triangle{}, the first is \
                     triangle {t}; they can never be hit",
                    if degenerate_count == 1 { "" } else { "s" }
                ),
            ));
        }
        let normals = match &m.normals {
            None => None,
            Some(ns) => {
                if ns.get_ref().len() != count {
                    return Err(problem(
                        ns.span(),
                        format!(
                            "{ctx}: normals must have one entry per position ({count}), got {}",
                            ns.get_ref().len()
                        ),
                    ));
                }
                let mut out = Vec::with_capacity(count);
                for (i, n) in ns.get_ref().iter().enumerate() {
                    out.push(direction(n, ctx, &format!("normals[{i}]"))?);
                }
                Some(out)
            }
        };
        let uvs = match &m.uvs {
            None => None,
            Some(us) => {
                if us.get_ref().len() != count {
                    return Err(problem(
                        us.span(),
                        format!(
                            "{ctx}: uvs must have one entry per position ({count}), got {}",
                            us.get_ref().len()
                        ),
                    ));
                }
                Some(
                    us.get_ref()
                        .iter()
                        .map(|uv| Vec2::new(uv.items[0].value, uv.items[1].value))
                        .collect(),
                )
            }
        };
        let world_from_object = match &m.transform {
            Some(t) => transform(t, ctx)?,
            None => Mat4::IDENTITY,
        };
        if let Some(motion) = placement_motion(&m.motion, m.transform.is_some(), ctx)? {
            self.motion.push(Motion {
                target: MotionTarget::Instance(self.instances.len() as u32),
                ..motion
            });
        }
        let mesh_index = self.meshes.len() as u32;
        let triangle_count = triangles.len();
        self.meshes.push(Mesh {
            name: m.name.clone().unwrap_or_else(|| format!("shape {index}")),
            positions,
            normals,
            uvs,
            tangents: None,
            triangles,
            materials: vec![material; triangle_count],
        });
        self.instances.push(Instance {
            mesh: mesh_index,
            world_from_object,
        });
        Ok(())
    }
}

/// Deserialises one value of the document into its schema type; a serde error gets `ctx` in
/// front and keeps toml's span (the offending key or value).
fn deserialize<'i, T: Deserialize<'i>>(value: Spanned<DeValue<'i>>, ctx: &str) -> Result<T> {
    T::deserialize(ValueDeserializer::from(value))
        .map_err(|e| problem(e.span(), format!("{ctx}: {}", e.message())))
}

/// The items of `[[name]]`, each a table.
fn array_of_tables<'i>(
    value: Spanned<DeValue<'i>>,
    name: &str,
) -> Result<Vec<Spanned<DeValue<'i>>>> {
    let span = value.span();
    let DeValue::Array(mut array) = value.into_inner() else {
        return Err(problem(
            span,
            format!("`{name}` must be an array of tables: write each entry as [[{name}]]"),
        ));
    };
    // `DeArray` only lends its items; move them out.
    let items = array
        .iter_mut()
        .map(|item| {
            let span = item.span();
            std::mem::replace(item, Spanned::new(span, DeValue::Boolean(false)))
        })
        .collect();
    Ok(items)
}

/// Splits a tagged table into its `type` (checked against `kinds`) and the other keys.
fn split_type<'i>(
    value: Spanned<DeValue<'i>>,
    what: &str,
    kinds: &[&str],
) -> Result<(Spanned<String>, Spanned<DeValue<'i>>)> {
    let span = value.span();
    let DeValue::Table(mut table) = value.into_inner() else {
        return Err(problem(span, format!("{what} must be a table")));
    };
    misplaced_background(&table, what)?;
    let Some(kind) = table.remove("type") else {
        return Err(problem(
            span,
            format!(
                "{what}: missing `type`; expected one of {}",
                quoted_list(kinds)
            ),
        ));
    };
    let kind_span = kind.span();
    let DeValue::String(name) = kind.into_inner() else {
        return Err(problem(
            kind_span,
            format!(
                "{what}: `type` must be a string, one of {}",
                quoted_list(kinds)
            ),
        ));
    };
    if !kinds.contains(&name.as_ref()) {
        return Err(problem(
            kind_span,
            format!(
                "{what}: unknown type \"{name}\"; expected one of {}",
                quoted_list(kinds)
            ),
        ));
    }
    Ok((
        Spanned::new(kind_span, name.into_owned()),
        Spanned::new(span, DeValue::Table(table)),
    ))
}

/// A `background = ...` written after a `[header]` lands in that table (TOML's rule): say so
/// instead of calling it an unknown key of the table.
fn misplaced_background(table: &DeTable<'_>, ctx: &str) -> Result<()> {
    match table.get_key_value("background") {
        Some((key, _)) => Err(problem(
            key.span(),
            format!(
                "{ctx}: `background` is a top-level key, but TOML puts every key after a [header] \
                 into that header's table; move it above the first [header]"
            ),
        )),
        None => Ok(()),
    }
}

/// `a, b, c`.
fn list<S: AsRef<str>>(items: &[S]) -> String {
    items
        .iter()
        .map(AsRef::as_ref)
        .collect::<Vec<_>>()
        .join(", ")
}

/// `"a", "b", "c"`.
fn quoted_list(items: &[&str]) -> String {
    items
        .iter()
        .map(|s| format!("\"{s}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `[x, y, z]` for messages.
fn show3(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// A triple as a vector (no check: any finite value is a point).
fn vec3(t: &Triple) -> Vec3 {
    Vec3::from_array(t.values())
}

/// A triple as a unit direction; zero length is an error.
fn direction(t: &Triple, ctx: &str, key: &str) -> Result<Vec3> {
    let v = vec3(t);
    // Dividing by the largest component first keeps tiny but non-zero vectors (say 1e-30,
    // whose squared length underflows) usable.
    let largest = v.abs().max_element();
    match (v / largest).try_normalize().filter(|_| largest > 0.0) {
        Some(n) => Ok(n),
        None => Err(problem(
            t.span.clone(),
            format!(
                "{ctx}: {key} must be a non-zero direction, got {}",
                show3(v)
            ),
        )),
    }
}

/// A number that must be > 0.
fn positive(n: &Num, ctx: &str, key: &str) -> Result<f32> {
    if n.value > 0.0 {
        Ok(n.value)
    } else {
        Err(problem(
            n.span.clone(),
            format!("{ctx}: {key} must be > 0, got {}", n.value),
        ))
    }
}

/// Red, green, blue: the names of a triple's channels in messages.
const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// A reflectance: every channel in `[0, 1]`.
fn reflectance(t: &Triple, ctx: &str, key: &str) -> Result<Rgb> {
    for (i, n) in t.items.iter().enumerate() {
        if !(0.0..=1.0).contains(&n.value) {
            return Err(problem(
                n.span.clone(),
                format!(
                    "{ctx}: {key} is a reflectance, every channel must be in [0, 1]; {} is {}",
                    CHANNELS[i], n.value
                ),
            ));
        }
    }
    Ok(Rgb::from(t.values()))
}

/// A radiance or light colour: every channel ≥ 0.
fn radiance(t: &Triple, ctx: &str, key: &str) -> Result<Rgb> {
    for (i, n) in t.items.iter().enumerate() {
        if n.value < 0.0 {
            return Err(problem(
                n.span.clone(),
                format!(
                    "{ctx}: {key} must be ≥ 0 in every channel; {} is {}",
                    CHANNELS[i], n.value
                ),
            ));
        }
    }
    Ok(Rgb::from(t.values()))
}

/// The reflectance of a diffuse or partially specular material: `color` or `checker`.
fn albedo(
    color: Option<Triple>,
    checker: Option<Spanned<CheckerToml>>,
    table: Range<usize>,
    ctx: &str,
) -> Result<Albedo> {
    match (color, checker) {
        (Some(_), Some(c)) => Err(problem(
            c.span(),
            format!("{ctx}: give either color or checker, not both"),
        )),
        (None, None) => Err(problem(
            table,
            format!("{ctx}: needs color = [r, g, b] or checker = {{ even = [..], odd = [..] }}"),
        )),
        (Some(c), None) => Ok(Albedo::Constant(reflectance(&c, ctx, "color")?)),
        (None, Some(c)) => checker_albedo(c.get_ref(), ctx),
    }
}

/// `checker = { ... }`.
fn checker_albedo(c: &CheckerToml, ctx: &str) -> Result<Albedo> {
    let ctx = format!("{ctx}: checker");
    let even = reflectance(&c.even, &ctx, "even")?;
    let odd = reflectance(&c.odd, &ctx, "odd")?;
    let cell_size = match &c.cell_size {
        Some(n) => positive(n, &ctx, "cell_size")?,
        None => 1.0,
    };
    let origin = c.origin.as_ref().map_or(Vec3::ZERO, vec3);
    let u_axis = match &c.u_axis {
        Some(t) => direction(t, &ctx, "u_axis")?,
        None => Vec3::X,
    };
    let v_axis = match &c.v_axis {
        Some(t) => direction(t, &ctx, "v_axis")?,
        None => Vec3::Z,
    };
    if u_axis.cross(v_axis).length() < 1e-4 {
        let span = c
            .v_axis
            .as_ref()
            .or(c.u_axis.as_ref())
            .map(|t| t.span.clone());
        return Err(problem(
            span,
            format!(
                "{ctx}: u_axis {} and v_axis {} are parallel; they must span a plane",
                show3(u_axis),
                show3(v_axis)
            ),
        ));
    }
    Ok(Albedo::Checker {
        even,
        odd,
        cell_size,
        origin,
        u_axis,
        v_axis,
    })
}

/// `type = "dielectric"`: index of refraction and Beer absorption, or with `thin = true` a
/// thin-walled slab of that index and a transmission tint.
fn dielectric(m: &DielectricToml, ctx: &str) -> Result<Material> {
    let ior = m.ior.value;
    if ior < 1.0 {
        return Err(problem(
            m.ior.span.clone(),
            format!("{ctx}: ior must be ≥ 1 (it is relative to vacuum), got {ior}"),
        ));
    }
    let thin = m.thin.as_ref().is_some_and(|t| *t.get_ref());
    if thin {
        let volume_key = m
            .absorption
            .as_ref()
            .or(m.attenuation_color.as_ref())
            .map(|t| t.span.clone())
            .or(m.attenuation_distance.as_ref().map(|d| d.span.clone()));
        if let Some(span) = volume_key {
            return Err(problem(
                span,
                format!(
                    "{ctx}: a thin dielectric (thin = true) has no inside to absorb in;                      colour what it passes with tint"
                ),
            ));
        }
        let tint = match &m.tint {
            Some(t) => reflectance(t, ctx, "tint")?,
            None => Rgb::WHITE,
        };
        return Ok(Material::ThinDielectric {
            ior,
            tint,
            roughness: roughness(&m.roughness, ctx)?,
        });
    }
    if let Some(t) = &m.tint {
        return Err(problem(
            t.span.clone(),
            format!(
                "{ctx}: tint is for thin dielectrics (thin = true); solid glass is coloured \
                 by absorption or attenuation_color"
            ),
        ));
    }
    let absorption = match (&m.absorption, &m.attenuation_color, &m.attenuation_distance) {
        (Some(_), Some(c), _) => {
            return Err(problem(
                c.span.clone(),
                format!(
                    "{ctx}: give absorption, or attenuation_color with attenuation_distance, \
                     not both"
                ),
            ));
        }
        (Some(_), None, Some(d)) => {
            return Err(problem(
                d.span.clone(),
                format!(
                    "{ctx}: attenuation_distance goes with attenuation_color, not with absorption"
                ),
            ));
        }
        (Some(a), None, None) => radiance(a, ctx, "absorption")?,
        (None, Some(c), Some(d)) => {
            let distance = positive(d, ctx, "attenuation_distance")?;
            let mut sigma = [0.0f32; 3];
            for (i, n) in c.items.iter().enumerate() {
                if !(n.value > 0.0 && n.value <= 1.0) {
                    return Err(problem(
                        n.span.clone(),
                        format!(
                            "{ctx}: attenuation_color must be in (0, 1] in every channel; {} is {}",
                            CHANNELS[i], n.value
                        ),
                    ));
                }
                // KHR_materials_volume: σa = −ln(c) / d (`+ 0.0` turns −0 into +0 for c = 1).
                sigma[i] = -n.value.ln() / distance + 0.0;
                if !sigma[i].is_finite() {
                    return Err(problem(
                        d.span.clone(),
                        format!("{ctx}: attenuation_distance {distance} is too small"),
                    ));
                }
            }
            Rgb::from(sigma)
        }
        (None, Some(c), None) => {
            return Err(problem(
                c.span.clone(),
                format!("{ctx}: attenuation_color needs attenuation_distance (> 0) as well"),
            ));
        }
        (None, None, Some(d)) => {
            return Err(problem(
                d.span.clone(),
                format!("{ctx}: attenuation_distance needs attenuation_color as well"),
            ));
        }
        (None, None, None) => Rgb::BLACK,
    };
    Ok(Material::Dielectric {
        ior,
        absorption,
        roughness: roughness(&m.roughness, ctx)?,
    })
}

/// The optional `roughness` key: in `[0, 1]`, default 0.
fn roughness(r: &Option<Num>, ctx: &str) -> Result<f32> {
    match r {
        None => Ok(0.0),
        Some(n) if (0.0..=1.0).contains(&n.value) => Ok(n.value),
        Some(n) => Err(problem(
            n.span.clone(),
            format!("{ctx}: roughness must be in [0, 1], got {}", n.value),
        )),
    }
}

/// `transform = { translate, rotate_degrees, scale }` → `T · Rz · Ry · Rx · S`.
fn transform(t: &TransformToml, ctx: &str) -> Result<Mat4> {
    let ctx = format!("{ctx}: transform");
    let translate = t.translate.as_ref().map_or(Vec3::ZERO, vec3);
    let r = t.rotate_degrees.as_ref().map_or(Vec3::ZERO, vec3);
    let scale = match &t.scale {
        None => Vec3::ONE,
        Some(Scale::Uniform(n)) => {
            if n.value == 0.0 {
                return Err(problem(
                    n.span.clone(),
                    format!("{ctx}: scale must not be 0"),
                ));
            }
            Vec3::splat(n.value)
        }
        Some(Scale::PerAxis(s)) => {
            for (n, axis) in s.items.iter().zip(["x", "y", "z"]) {
                if n.value == 0.0 {
                    return Err(problem(
                        n.span.clone(),
                        format!("{ctx}: scale must not be 0 on any axis; {axis} is 0"),
                    ));
                }
            }
            vec3(s)
        }
    };
    let m = Mat4::from_translation(translate)
        * Mat4::from_rotation_z(r.z.to_radians())
        * Mat4::from_rotation_y(r.y.to_radians())
        * Mat4::from_rotation_x(r.x.to_radians())
        * Mat4::from_scale(scale);
    // Scales like 1e-20 on every axis are not 0, but their determinant underflows to 0.
    if !m.is_finite() || m.determinant() == 0.0 || !m.inverse().is_finite() {
        let span = match &t.scale {
            Some(Scale::Uniform(n)) => Some(n.span.clone()),
            Some(Scale::PerAxis(s)) => Some(s.span.clone()),
            None => None,
        };
        return Err(problem(
            span,
            format!("{ctx}: the matrix is not invertible (is a scale too close to 0?)"),
        ));
    }
    Ok(m)
}

/// Whether a triangle has (numerically) zero area: `|e1 × e2| ≤ 1e-7 · |e1| · |e2|`, i.e. the
/// sine of its angle at `a` is below 1e-7, or an edge has zero length.
fn is_degenerate(a: Vec3, b: Vec3, c: Vec3) -> bool {
    let (e1, e2) = (b - a, c - a);
    let cross = e1.cross(e2).length();
    // Written so that a NaN (from coordinates near f32::MAX) counts as degenerate too.
    cross.partial_cmp(&(1e-7 * e1.length() * e2.length())) != Some(std::cmp::Ordering::Greater)
}

/// How deep `[[include]]` may nest.
const MAX_INCLUDE_DEPTH: u32 = 8;

/// Shifts the texture indices a material refers to by `base`.
fn reindex_textures(m: &mut Material, base: u32) {
    if let Material::PartialSpecular {
        metallic_roughness: Some(map),
        ..
    } = m
    {
        map.texture += base;
    }
    let albedo = match m {
        Material::Diffuse { albedo } | Material::PartialSpecular { albedo, .. } => albedo,
        _ => return,
    };
    if let Albedo::Texture { texture, .. } = albedo {
        *texture += base;
    }
}

/// Samples per key interval where a moving placement is a product of transforms (moving
/// includes, moving included instances), so that the product's path is followed.
const PRODUCT_SAMPLES: u32 = 8;

/// The times of `motion = [...]` keys: at least one, strictly increasing.
fn check_key_times<'a>(
    times: impl Iterator<Item = &'a Num>,
    span: Range<usize>,
    ctx: &str,
) -> Result<()> {
    let mut prev: Option<f32> = None;
    let mut count = 0;
    for t in times {
        if let Some(p) = prev
            && t.value <= p
        {
            return Err(problem(
                t.span.clone(),
                format!(
                    "{ctx}: motion key times must increase, but {} follows {p}",
                    t.value
                ),
            ));
        }
        prev = Some(t.value);
        count += 1;
    }
    if count == 0 {
        return Err(problem(
            span,
            format!("{ctx}: motion needs at least one key {{ time = ..., ... }}"),
        ));
    }
    Ok(())
}

/// `motion = [{ time, translate, rotate_degrees, scale }, ...]` → keys; with
/// `translation_only` (shapes), `rotate_degrees` and `scale` are refused.
fn motion_keys_toml(
    keys: &Spanned<Vec<MotionKeyToml>>,
    ctx: &str,
    translation_only: bool,
) -> Result<Vec<TransformKey>> {
    check_key_times(keys.get_ref().iter().map(|k| &k.time), keys.span(), ctx)?;
    let mut out = Vec::with_capacity(keys.get_ref().len());
    for (i, k) in keys.get_ref().iter().enumerate() {
        let kctx = format!("{ctx}: motion key {i}");
        if translation_only {
            let span = match (&k.rotate_degrees, &k.scale) {
                (Some(r), _) => Some(r.span.clone()),
                (None, Some(Scale::Uniform(n))) => Some(n.span.clone()),
                (None, Some(Scale::PerAxis(t))) => Some(t.span.clone()),
                (None, None) => None,
            };
            if let Some(span) = span {
                return Err(problem(
                    span,
                    format!(
                        "{kctx}: analytic shapes move by translation only (no rotate_degrees \
                         or scale); use a mesh to rotate or scale"
                    ),
                ));
            }
        }
        let t = TransformToml {
            translate: k.translate.clone(),
            rotate_degrees: k.rotate_degrees.clone(),
            scale: k.scale.clone(),
        };
        // The same checks (and the same meaning) as `transform`.
        transform(&t, &kctx)?;
        let r = k.rotate_degrees.as_ref().map_or(Vec3::ZERO, vec3);
        let scale = match &k.scale {
            None => Vec3::ONE,
            Some(Scale::Uniform(n)) => Vec3::splat(n.value),
            Some(Scale::PerAxis(s)) => vec3(s),
        };
        let mut key = TransformKey {
            time: k.time.value,
            translation: k.translate.as_ref().map_or(Vec3::ZERO, vec3),
            rotation: motion_keys::euler_degrees(r.x, r.y, r.z),
            scale,
        };
        if let Some(prev) = out.last().map(|p: &TransformKey| p.rotation)
            && prev.dot(key.rotation) < 0.0
        {
            key.rotation = -key.rotation;
        }
        out.push(key);
    }
    Ok(out)
}

/// The `motion` of a mesh or include (its placement over time, instead of `transform`), with
/// target [`MotionTarget::Instance`]`(0)` for the caller to replace.
fn placement_motion(motion: &MotionToml, has_transform: bool, ctx: &str) -> Result<Option<Motion>> {
    let Some(keys) = motion else {
        return Ok(None);
    };
    if has_transform {
        return Err(problem(
            keys.span(),
            format!(
                "{ctx}: give either transform or motion, not both (motion keys are the whole \
                 placement at each time)"
            ),
        ));
    }
    Ok(Some(Motion {
        target: MotionTarget::Instance(0),
        keys: motion_keys_toml(keys, ctx, false)?,
    }))
}
