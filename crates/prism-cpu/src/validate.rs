//! The checks a core makes on what it receives, so that bad data is a [`CoreError`] at the
//! boundary rather than a panic or a NaN image later.

use prism_core::{
    Albedo, CoreError, CoreTri, Instance, Light, Material, Motion, MotionTarget, RenderSettings,
    Shape, ShapeGeometry, View,
};
use prism_math::{Mat4, Quat, Rgb, Vec3};

fn finite3(v: Vec3) -> bool {
    v.is_finite()
}

fn unit(v: Vec3) -> bool {
    v.is_finite() && (v.length() - 1.0).abs() < 1e-3
}

/// A mesh's arrays: three vertices per triangle, all finite.
pub fn mesh(mesh: u32, vertices: &[[f32; 4]], triangles: &[CoreTri]) -> Result<(), CoreError> {
    let bad = |reason: String| CoreError::InvalidMesh { mesh, reason };
    if vertices.len() != 3 * triangles.len() {
        return Err(bad(format!(
            "{} vertices for {} triangles (need 3 per triangle)",
            vertices.len(),
            triangles.len()
        )));
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| !v[..3].iter().all(|c| c.is_finite()))
    {
        return Err(bad(format!("vertex {i} is not finite: {:?}", vertices[i])));
    }
    for (t, tri) in triangles.iter().enumerate() {
        let finite = tri
            .normals
            .iter()
            .flatten()
            .chain(tri.uvs.iter().flatten())
            .chain(tri.tangents.iter().flatten())
            .all(|c| c.is_finite());
        if !finite {
            return Err(bad(format!(
                "triangle {t} has a non-finite normal, uv or tangent"
            )));
        }
    }
    Ok(())
}

/// An instance transform: finite and invertible.
pub fn transform(instance: usize, m: &Mat4) -> Result<(), CoreError> {
    let det = m.determinant();
    if !m.is_finite() || det == 0.0 || !det.is_finite() {
        return Err(CoreError::InvalidInstance {
            instance,
            reason: "transform must be finite and invertible".into(),
        });
    }
    Ok(())
}

/// An analytic shape's parameters.
pub fn shape(index: usize, s: &Shape) -> Result<(), CoreError> {
    let bad = |reason: &str| {
        Err(CoreError::InvalidShape {
            shape: index,
            reason: reason.into(),
        })
    };
    match s.geometry {
        ShapeGeometry::Sphere { center, radius } => {
            if !(finite3(center) && radius.is_finite() && radius > 0.0) {
                return bad("sphere needs a finite centre and a finite radius > 0");
            }
        }
        ShapeGeometry::Plane { point, normal } => {
            if !finite3(point) || !unit(normal) {
                return bad("plane needs a finite point and a unit normal");
            }
        }
        ShapeGeometry::Disk {
            center,
            normal,
            radius,
        } => {
            if !(finite3(center) && unit(normal) && radius.is_finite() && radius > 0.0) {
                return bad("disk needs a finite centre, a unit normal and a radius > 0");
            }
        }
        ShapeGeometry::Box { min, max } => {
            if !finite3(min) || !finite3(max) || !min.cmplt(max).all() {
                return bad("box needs finite corners with min < max on every axis");
            }
        }
    }
    Ok(())
}

fn reflectance(c: Rgb) -> bool {
    c.is_finite() && c.to_array().iter().all(|v| (0.0..=1.0).contains(v))
}

fn albedo_ok(a: &Albedo) -> bool {
    match a {
        Albedo::Constant(c) => reflectance(*c),
        Albedo::Checker {
            even,
            odd,
            cell_size,
            origin,
            u_axis,
            v_axis,
        } => {
            reflectance(*even)
                && reflectance(*odd)
                && cell_size.is_finite()
                && *cell_size > 0.0
                && finite3(*origin)
                && finite3(*u_axis)
                && finite3(*v_axis)
        }
        Albedo::Texture {
            factor,
            uv_transform,
            alpha,
            ..
        } => {
            reflectance(*factor)
                && uv_transform.is_finite()
                && alpha
                    .is_none_or(|a| a.factor.is_finite() && a.cutoff.is_finite() && a.cutoff >= 0.0)
        }
    }
}

/// A material's parameters are in their domains.
pub fn material(index: usize, m: &Material) -> Result<(), CoreError> {
    let ok = (0.0..=1.0).contains(&m.roughness())
        && match m {
            Material::Diffuse { albedo } => albedo_ok(albedo),
            Material::Mirror { tint, .. } => reflectance(*tint),
            Material::PartialSpecular {
                albedo,
                specularity,
                metallic_roughness,
                ..
            } => {
                albedo_ok(albedo)
                    && (0.0..=1.0).contains(specularity)
                    && metallic_roughness.is_none_or(|map| {
                        (0.0..=1.0).contains(&map.metallic)
                            && (0.0..=1.0).contains(&map.roughness)
                            && map.uv_transform.is_finite()
                    })
            }
            Material::Dielectric {
                ior, absorption, ..
            } => {
                ior.is_finite()
                    && *ior >= 1.0
                    && absorption.is_finite()
                    && absorption.to_array().iter().all(|s| *s >= 0.0)
            }
            Material::ThinDielectric { ior, tint, .. } => {
                ior.is_finite() && *ior >= 1.0 && reflectance(*tint)
            }
        };
    if ok {
        Ok(())
    } else {
        Err(CoreError::InvalidMaterial {
            material: index,
            reason: format!("parameter out of its domain: {m:?}"),
        })
    }
}

fn radiant(c: Rgb) -> bool {
    c.is_finite() && c.to_array().iter().all(|v| *v >= 0.0)
}

/// A light's parameters.
pub fn light(index: usize, l: &Light) -> Result<(), CoreError> {
    let ok = match *l {
        Light::Point {
            position,
            intensity,
        } => finite3(position) && radiant(intensity),
        Light::Directional {
            direction,
            irradiance,
        } => unit(direction) && radiant(irradiance),
        Light::Spot {
            position,
            direction,
            intensity,
            inner_cone,
            outer_cone,
        } => {
            finite3(position)
                && unit(direction)
                && radiant(intensity)
                && inner_cone >= 0.0
                && inner_cone <= outer_cone
                && outer_cone <= std::f32::consts::FRAC_PI_2 + 1e-6
        }
        Light::Sphere {
            center,
            radius,
            radiance,
        } => finite3(center) && radius.is_finite() && radius > 0.0 && radiant(radiance),
        Light::Rect {
            corner,
            edge_u,
            edge_v,
            radiance,
        } => {
            finite3(corner)
                && finite3(edge_u)
                && finite3(edge_v)
                && edge_u.cross(edge_v).length() > 0.0
                && radiant(radiance)
        }
        Light::Disk {
            center,
            normal,
            radius,
            radiance,
        } => {
            finite3(center)
                && unit(normal)
                && radius.is_finite()
                && radius > 0.0
                && radiant(radiance)
        }
    };
    if ok {
        Ok(())
    } else {
        Err(CoreError::InvalidLight {
            light: index,
            reason: format!("bad parameters: {l:?}"),
        })
    }
}

/// The camera: finite, with a field of view in `(0, π)`.
pub fn view(v: &View) -> Result<(), CoreError> {
    if !v.world_from_camera.is_finite() || v.world_from_camera.determinant().abs() < 1e-6 {
        return Err(CoreError::InvalidView(
            "camera transform must be finite and invertible".into(),
        ));
    }
    if !(v.aperture_radius.is_finite() && v.aperture_radius >= 0.0) {
        return Err(CoreError::InvalidView(format!(
            "aperture radius must be finite and ≥ 0, got {}",
            v.aperture_radius
        )));
    }
    if !(v.focus_distance.is_finite() && v.focus_distance > 0.0) {
        return Err(CoreError::InvalidView(format!(
            "focus distance must be finite and > 0, got {}",
            v.focus_distance
        )));
    }
    if !(v.shutter_open.is_finite()
        && v.shutter_close.is_finite()
        && v.shutter_open <= v.shutter_close)
    {
        return Err(CoreError::InvalidView(format!(
            "shutter interval must be finite with open ≤ close, got [{}, {}]",
            v.shutter_open, v.shutter_close
        )));
    }
    if !(v.fov_y > 0.0 && v.fov_y < std::f32::consts::PI) {
        return Err(CoreError::InvalidView(format!(
            "vertical field of view must be in (0, π) radians, got {}",
            v.fov_y
        )));
    }
    Ok(())
}

/// Render settings a core can honour.
pub fn settings(s: &RenderSettings) -> Result<(), CoreError> {
    if s.spp == 0 {
        return Err(CoreError::InvalidSettings("spp must be at least 1".into()));
    }
    if !(s.min_weight.is_finite() && s.min_weight >= 0.0) {
        return Err(CoreError::InvalidSettings(
            "min_weight must be finite and ≥ 0".into(),
        ));
    }
    if s.threads > 4096 {
        return Err(CoreError::InvalidSettings(format!(
            "{} threads is absurd",
            s.threads
        )));
    }
    Ok(())
}

/// Cross-references: instances name meshes that exist, geometry names materials that exist.
pub fn references(
    meshes: &[&[CoreTri]],
    instances: &[Instance],
    shapes: &[Shape],
    material_count: usize,
) -> Result<(), CoreError> {
    let count = material_count as u32;
    for (i, inst) in instances.iter().enumerate() {
        if inst.mesh as usize >= meshes.len() {
            return Err(CoreError::InvalidInstance {
                instance: i,
                reason: format!(
                    "mesh {} does not exist ({} meshes set)",
                    inst.mesh,
                    meshes.len()
                ),
            });
        }
    }
    for (m, tris) in meshes.iter().enumerate() {
        if let Some((t, tri)) = tris.iter().enumerate().find(|(_, t)| t.material >= count) {
            return Err(CoreError::MaterialOutOfRange {
                what: format!("mesh {m} triangle {t}"),
                material: tri.material,
                count,
            });
        }
    }
    if let Some((i, s)) = shapes.iter().enumerate().find(|(_, s)| s.material >= count) {
        return Err(CoreError::MaterialOutOfRange {
            what: format!("shape {i}"),
            material: s.material,
            count,
        });
    }
    Ok(())
}

/// The error for a bad motion of `target`, reported against what it moves.
fn motion_error(target: MotionTarget, reason: String) -> CoreError {
    match target {
        MotionTarget::Camera => CoreError::InvalidView(format!("camera motion: {reason}")),
        MotionTarget::Instance(i) => CoreError::InvalidInstance {
            instance: i as usize,
            reason: format!("motion: {reason}"),
        },
        MotionTarget::Shape(i) => CoreError::InvalidShape {
            shape: i as usize,
            reason: format!("motion: {reason}"),
        },
    }
}

/// A set of motions: at most one per target, each with at least one key, keys finite at
/// strictly increasing times with unit rotations and non-zero scales; shapes only translate
/// (identity rotation, unit scale) and the camera moves rigidly (unit scale).
pub fn motion(motions: &[Motion]) -> Result<(), CoreError> {
    for (n, m) in motions.iter().enumerate() {
        let bad = |reason: String| Err(motion_error(m.target, reason));
        if motions[..n].iter().any(|o| o.target == m.target) {
            return bad("more than one motion for the same target".into());
        }
        if m.keys.is_empty() {
            return bad("needs at least one key".into());
        }
        for (k, key) in m.keys.iter().enumerate() {
            let q = key.rotation;
            let finite = key.time.is_finite()
                && key.translation.is_finite()
                && q.is_finite()
                && key.scale.is_finite();
            if !finite {
                return bad(format!("key {k} has a NaN or infinite value"));
            }
            if k > 0 && key.time <= m.keys[k - 1].time {
                return bad(format!(
                    "key {k} at time {} does not come after key {} at time {} (times must \
                     increase)",
                    key.time,
                    k - 1,
                    m.keys[k - 1].time
                ));
            }
            if (q.length() - 1.0).abs() > 1e-3 {
                return bad(format!(
                    "key {k} rotation is not a unit quaternion (length {})",
                    q.length()
                ));
            }
            if key.scale.cmpeq(Vec3::ZERO).any() {
                return bad(format!("key {k} scale {} has a zero component", key.scale));
            }
            match m.target {
                MotionTarget::Shape(_) => {
                    if q.angle_between(Quat::IDENTITY) > 1e-4
                        || (key.scale - Vec3::ONE).abs().max_element() > 1e-6
                    {
                        return bad(format!(
                            "key {k} rotates or scales, but shapes move by translation only"
                        ));
                    }
                }
                MotionTarget::Camera => {
                    if (key.scale - Vec3::ONE).abs().max_element() > 1e-3 {
                        return bad(format!(
                            "key {k} scales by {}, but the camera moves rigidly (scale 1)",
                            key.scale
                        ));
                    }
                }
                MotionTarget::Instance(_) => {}
            }
        }
    }
    Ok(())
}

/// Motions name instances and shapes that exist.
pub fn motion_references(
    motions: &[Motion],
    instance_count: usize,
    shape_count: usize,
) -> Result<(), CoreError> {
    for m in motions {
        let (index, count, what) = match m.target {
            MotionTarget::Camera => continue,
            MotionTarget::Instance(i) => (i, instance_count, "instances"),
            MotionTarget::Shape(i) => (i, shape_count, "shapes"),
        };
        if index as usize >= count {
            return Err(motion_error(
                m.target,
                format!("it does not exist ({count} {what} set)"),
            ));
        }
    }
    Ok(())
}
