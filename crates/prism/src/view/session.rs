//! The viewer's state, the same with and without a window: scene, CPU core, frame buffer,
//! camera rig, integrator; one progressive pass per frame, restarted on any change.

use super::camera::CameraRig;
use super::draw::{Canvas, GLYPH_H, SCALE, SrgbTable};
use super::keys::{self, Key, KeyPress};
use super::script::Action;
use anyhow::{Context, Result};
use prism_core::{
    FrameBuffer, GlassShadows, IntegratorKind, NoProgress, RayKind, RenderCore, RenderSettings,
    Rgb, ShapeGeometry, Vec3,
};
use prism_cpu::CpuCore;
use prism_cpu::integrator::explain::{
    Explanation, LightContribution, Outcome, RayNode, TermSource,
};
use prism_math::{Aabb, Vec2};
use prism_render::{RenderSystem, Scene};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Seconds of movement a scripted tap of a movement key stands for.
pub const TAP_SECONDS: f32 = 0.1;

/// The first aperture radius `]` opens a pinhole lens to, as a fraction of the scene's size
/// (the diagonal of its bounds): 0.5 % makes depth of field plain at a few scene sizes away
/// without blurring everything.
pub const APERTURE_STEP_OF_SIZE: f32 = 0.005;

/// How many halvings below that first step `[` allows before the lens closes to a pinhole.
pub const APERTURE_HALVINGS: i32 = 4;

/// What a frame did, for the overlay and the summary.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTiming {
    /// Seconds of the render call (0 when the frame rendered nothing).
    pub render_seconds: f64,
    /// Rays traced.
    pub rays: u64,
    /// Whether a pass was rendered.
    pub rendered: bool,
}

/// The viewer's state.
pub struct Session {
    scene: Scene,
    core: CpuCore,
    frame: FrameBuffer,
    settings: RenderSettings,
    /// The camera.
    pub rig: CameraRig,
    /// Stop accumulating at this many samples per pixel (0 = never).
    pub max_spp: u32,
    /// Show the overlay.
    pub overlay: bool,
    /// Show the key list.
    pub help: bool,
    /// Exposure of the display and of PNG saves, stops.
    pub exposure: f32,
    table: SrgbTable,
    changed: bool,
    /// Timing of the last frame.
    pub last: FrameTiming,
    /// Wall-clock seconds of the last whole frame (render + display), for the overlay.
    pub frame_seconds: f64,
    /// The explained pixel whose tree is drawn over the image.
    pub explained: Option<Explanation>,
    /// The scene's name, for explanations.
    pub name: String,
    /// The aperture radius `]` opens a pinhole to (see [`APERTURE_STEP_OF_SIZE`]).
    pub aperture_step: f32,
    saves: u32,
}

/// What a click did.
#[derive(Clone, Debug, PartialEq)]
pub enum Click {
    /// The focus moved to this depth along the view axis.
    Focused(f32),
    /// Nothing is under the cursor; the focus stays.
    NothingThere,
    /// The pixel was explained: the text, as `prism explain` prints it.
    Explained(String),
}

/// The centre and a size (the bounds' diagonal) of the bounded part of `scene`.
fn scene_extent(scene: &Scene) -> (Vec3, f32) {
    let mut b = Aabb::EMPTY;
    for s in &scene.shapes {
        b = match s.geometry {
            ShapeGeometry::Sphere { center, radius } => b
                .grow(center - Vec3::splat(radius))
                .grow(center + Vec3::splat(radius)),
            ShapeGeometry::Disk { center, radius, .. } => b
                .grow(center - Vec3::splat(radius))
                .grow(center + Vec3::splat(radius)),
            ShapeGeometry::Box { min, max } => b.grow(min).grow(max),
            ShapeGeometry::Plane { point, .. } => b.grow(point),
        };
    }
    for inst in &scene.instances {
        if let Some(mesh) = scene.meshes.get(inst.mesh as usize) {
            for p in &mesh.positions {
                b = b.grow(inst.world_from_object.transform_point3(*p));
            }
        }
    }
    if b.is_empty() {
        let p = scene.camera.position();
        return (
            p - 5.0 * scene.camera.world_from_camera.z_axis.truncate(),
            10.0,
        );
    }
    (b.center(), b.extent().length().max(1e-3))
}

impl Session {
    /// A session showing `scene` at `width × height` with `settings` (spp and jitter are set
    /// per pass: one jittered sample per pixel per frame).
    pub fn new(scene: Scene, width: u32, height: u32, settings: RenderSettings) -> Result<Self> {
        let mut core = CpuCore::new();
        RenderSystem::upload_scene(&scene, &mut core)
            .context("the render core refused the scene")?;
        let (centre, size) = scene_extent(&scene);
        let rig = CameraRig::new(scene.camera, centre, 0.15 * size);
        Ok(Self {
            frame: FrameBuffer::new(width, height)?,
            settings: RenderSettings {
                spp: 1,
                jitter: true,
                ..settings
            },
            scene,
            core,
            rig,
            max_spp: 0,
            overlay: true,
            help: false,
            exposure: 0.0,
            table: SrgbTable::new(1.0),
            changed: true,
            last: FrameTiming::default(),
            frame_seconds: 0.0,
            explained: None,
            name: "the view".to_string(),
            aperture_step: APERTURE_STEP_OF_SIZE * size,
            saves: 0,
        })
    }

    /// Current resolution.
    pub fn size(&self) -> (u32, u32) {
        (self.frame.width(), self.frame.height())
    }

    /// Samples per pixel accumulated so far.
    pub fn spp(&self) -> u32 {
        self.frame.samples_per_pixel()
    }

    /// The integrator or debug view shown.
    pub fn integrator(&self) -> IntegratorKind {
        self.settings.integrator
    }

    /// Restart accumulation (something changed).
    pub fn restart(&mut self) {
        self.changed = true;
    }

    /// Changes the resolution (a restart).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if (width, height) != self.size() {
            self.frame = FrameBuffer::new(width.max(1), height.max(1))?;
            self.explained = None;
            self.changed = true;
        }
        Ok(())
    }

    /// Whether shadow rays pass through solid glass (`G` toggles it).
    pub fn glass_shadows(&self) -> GlassShadows {
        self.settings.glass_shadows
    }

    /// Sets whether shadow rays pass through solid glass (a restart when it changes).
    pub fn set_glass_shadows(&mut self, rule: GlassShadows) {
        if rule != self.settings.glass_shadows {
            self.settings.glass_shadows = rule;
            self.changed = true;
        }
    }

    /// Switches integrator (a restart).
    pub fn set_integrator(&mut self, kind: IntegratorKind) {
        if kind != self.settings.integrator {
            self.settings.integrator = kind;
            self.changed = true;
        }
    }

    /// Sets the lens's aperture radius (scene units, 0 = pinhole; a restart when it changes).
    pub fn set_aperture(&mut self, radius: f32) {
        let before = self.rig.view().aperture_radius;
        self.rig.set_aperture(radius);
        if self.rig.view().aperture_radius != before {
            self.changed = true;
        }
    }

    /// `]` (`wider`) doubles the aperture, opening a pinhole to [`Session::aperture_step`];
    /// `[` halves it, closing to a pinhole below [`APERTURE_HALVINGS`] halvings of the step.
    pub fn step_aperture(&mut self, wider: bool) {
        let r = self.rig.view().aperture_radius;
        let smallest = self.aperture_step * 0.5f32.powi(APERTURE_HALVINGS);
        let next = match (wider, r > 0.0) {
            (true, false) => self.aperture_step,
            (true, true) => 2.0 * r,
            (false, _) if r < 1.5 * smallest => 0.0,
            (false, _) => 0.5 * r,
        };
        self.set_aperture(next);
    }

    /// Sets the focus distance along the view axis (a restart when it changes); returns false
    /// unless it is finite and > 0.
    pub fn set_focus(&mut self, distance: f32) -> bool {
        let before = self.rig.view().focus_distance;
        let ok = self.rig.set_focus(distance);
        if self.rig.view().focus_distance != before {
            self.changed = true;
        }
        ok
    }

    /// A click on pixel `(x, y)`: with `explain`, explains it (the tree is then drawn over the
    /// image); otherwise focuses the lens on what the pixel shows, at its depth along the
    /// view axis (the thin lens focuses on a plane perpendicular to it).
    pub fn click(&mut self, x: u32, y: u32, explain: bool) -> Result<Click> {
        let (w, h) = self.size();
        if explain {
            let e = self.explain(x, y)?.clone();
            let (v, home) = (self.rig.view(), self.rig.home());
            let name = if (v.world_from_camera, v.fov_y) == (home.world_from_camera, home.fov_y) {
                self.name.clone()
            } else {
                format!("{} from the viewer's camera", self.name)
            };
            let text = crate::explain_cmd::to_text(&e, &self.scene, &name, w, h);
            return Ok(Click::Explained(text));
        }
        match self.first_hit(x, y)? {
            Some(p) => {
                let depth = self.rig.axial_depth(p);
                if self.set_focus(depth) {
                    Ok(Click::Focused(depth))
                } else {
                    Ok(Click::NothingThere)
                }
            }
            None => Ok(Click::NothingThere),
        }
    }

    /// Where the pinhole camera ray through the centre of pixel `(x, y)` first hits, if it
    /// hits anything (the primary ray of `prism explain`'s tree).
    fn first_hit(&mut self, x: u32, y: u32) -> Result<Option<Vec3>> {
        let (w, h) = self.size();
        let view = self.rig.view();
        self.core
            .set_view(&view.with_lens(0.0, view.focus_distance))?;
        let centre = RenderSettings {
            jitter: false,
            ..self.settings
        };
        let e = self.core.explain_pixel(&centre, w, h, x, y, 0);
        self.core.set_view(&view)?;
        let e = e.context("cannot trace the pixel")?;
        Ok(e.root.hit().map(|hit| hit.point))
    }

    /// Moves the camera by `dir` (camera frame, unit steps) for `seconds` at the rig's speed.
    pub fn fly(&mut self, dir: Vec3, seconds: f32) {
        if dir != Vec3::ZERO {
            self.rig.translate(dir * (self.rig.speed * seconds));
            self.changed = true;
        }
    }

    /// Applies a scripted action; returns `Some(seconds)` for a pause, and `Err` for a failed
    /// save. `Quit` is handled by the caller.
    pub fn apply(&mut self, action: &Action) -> Result<Option<f32>> {
        match action {
            Action::Key(name) => {
                if let Some(k) = keys::parse_key(name) {
                    self.key(k)?;
                }
            }
            Action::Move(d) => {
                self.rig.translate(*d);
                self.changed = true;
            }
            Action::Turn(yaw, pitch) => {
                self.rig.turn(yaw.to_radians(), pitch.to_radians());
                self.changed = true;
            }
            Action::Fov(deg) => {
                self.rig.set_fov_deg(*deg);
                self.changed = true;
            }
            Action::LookAt(p, t, fov) => {
                if !self.rig.look_at(*p, *t, *fov) {
                    anyhow::bail!("look-at: {p:?} → {t:?} does not define a camera");
                }
                self.changed = true;
            }
            Action::Orbit(on) => {
                self.rig.set_orbit(*on);
                self.changed = true;
            }
            Action::Integrator(k) => self.set_integrator(*k),
            Action::Aperture(r) => self.set_aperture(*r),
            Action::Focus(d) => {
                if !self.set_focus(*d) {
                    anyhow::bail!("focus: {d} is not a distance > 0");
                }
            }
            Action::Click { x, y, explain } => {
                let (w, h) = self.size();
                if *x >= w || *y >= h {
                    anyhow::bail!("click: pixel ({x}, {y}) is outside the {w}×{h} image");
                }
                super::say(self.click(*x, *y, *explain)?.message(*x, *y));
            }
            Action::Grab(path) => self.grab(path)?,
            Action::Resize(w, h) => self.resize(*w, *h)?,
            Action::Save(path) => self.save(path)?,
            Action::Pause(s) => return Ok(Some(*s)),
            Action::Quit => {}
        }
        Ok(None)
    }

    /// A key press (movement keys: a tap of [`TAP_SECONDS`]). Returns false for Escape.
    pub fn key(&mut self, k: KeyPress) -> Result<bool> {
        if let Some(d) = keys::movement(k.key) {
            let boost = if k.shift { 4.0 } else { 1.0 };
            self.fly(Vec3::from(d), TAP_SECONDS * boost);
            return Ok(true);
        }
        match k.key {
            Key::Escape => return Ok(false),
            Key::F1 => self.help = !self.help,
            Key::F12 => {
                self.saves += 1;
                let ext = if k.shift { "exr" } else { "png" };
                let path = PathBuf::from(format!("prism-view-{:04}.{ext}", self.saves));
                self.save(&path)?;
                super::say(format_args!("saved {}", path.display()));
            }
            Key::Tab => {
                let all = IntegratorKind::ALL;
                let i = all
                    .iter()
                    .position(|&x| x == self.integrator())
                    .unwrap_or(0);
                let n = all.len();
                let j = if k.shift {
                    (i + n - 1) % n
                } else {
                    (i + 1) % n
                };
                self.set_integrator(all[j]);
            }
            Key::Char('R') => {
                self.rig.reset();
                self.changed = true;
            }
            Key::Char('O') => {
                let on = !self.rig.orbit;
                self.rig.set_orbit(on);
                self.changed = true;
            }
            Key::Char('H') => self.overlay = !self.overlay,
            Key::Char('G') => self.set_glass_shadows(match self.glass_shadows() {
                GlassShadows::Block => GlassShadows::Transmit,
                GlassShadows::Transmit => GlassShadows::Block,
            }),
            Key::Char('C') => self.set_integrator(if self.integrator() == IntegratorKind::Cook {
                IntegratorKind::Whitted
            } else {
                IntegratorKind::Cook
            }),
            Key::Char(']') => self.step_aperture(true),
            Key::Char('[') => self.step_aperture(false),
            Key::Char('=') => self.set_exposure(self.exposure + 0.5),
            Key::Char('-') => self.set_exposure(self.exposure - 0.5),
            Key::Char(c @ '0'..='9') => {
                let i = if c == '0' {
                    9
                } else {
                    c as usize - '1' as usize
                };
                if let Some(&kind) = IntegratorKind::ALL.get(i) {
                    self.set_integrator(kind);
                }
            }
            _ => {}
        }
        Ok(true)
    }

    fn set_exposure(&mut self, stops: f32) {
        self.exposure = stops.clamp(-20.0, 20.0);
        self.table = SrgbTable::new(2f32.powf(self.exposure));
    }

    /// Renders one pass (1 spp), after clearing the frame buffer if anything changed; renders
    /// nothing once `max_spp` samples are in.
    pub fn render_frame(&mut self) -> Result<FrameTiming> {
        if self.changed {
            self.core.set_view(&self.rig.view())?;
            self.frame.clear();
            self.changed = false;
        }
        if self.max_spp > 0 && self.frame.samples_per_pixel() >= self.max_spp {
            self.last = FrameTiming::default();
            return Ok(self.last);
        }
        let start = Instant::now();
        self.core
            .render(&self.settings, &mut self.frame, &NoProgress)
            .context("rendering failed")?;
        self.last = FrameTiming {
            render_seconds: start.elapsed().as_secs_f64(),
            rays: self.core.stats().rays.total(),
            rendered: true,
        };
        Ok(self.last)
    }

    /// The image as it would be written to a file of `path`'s format.
    fn pixels_for(&self, path: &Path) -> Result<Vec<Rgb>> {
        let format = prism_render::image_format_for(path)?;
        Ok(crate::integrator_arg::for_format(
            self.integrator(),
            format,
            self.frame.to_rgb(),
        ))
    }

    /// Writes the current image (PNG with the display exposure; EXR/PFM linear, raw).
    pub fn save(&self, path: &Path) -> Result<()> {
        let (w, h) = self.size();
        let pixels = self.pixels_for(path)?;
        prism_render::write_image(path, w, h, &pixels, self.exposure)?;
        Ok(())
    }

    /// Explains pixel `(x, y)` of the current view — the Whitted tree of the camera ray
    /// through its centre, as `prism explain --pixel X,Y` — and keeps the tree for drawing.
    pub fn explain(&mut self, x: u32, y: u32) -> Result<&Explanation> {
        let (w, h) = self.size();
        self.core.set_view(&self.rig.view())?;
        let centre = RenderSettings {
            jitter: false,
            ..self.settings
        };
        let e = self
            .core
            .explain_pixel(&centre, w, h, x, y, 0)
            .context("cannot explain the pixel")?;
        Ok(self.explained.insert(e))
    }

    /// Writes the picture the window shows (image, ray tree, overlay, key list) as a PNG.
    pub fn grab(&self, path: &Path) -> Result<()> {
        if prism_render::image_format_for(path)? != prism_render::ImageFormat::Png {
            anyhow::bail!(
                "{}: a grab is the displayed picture, written as .png",
                path.display()
            );
        }
        let (w, h) = self.size();
        let mut shown = vec![0u32; (w * h) as usize];
        self.display(&mut shown);
        // Linear values that the PNG writer encodes back to exactly the displayed bytes.
        let unit = SrgbTable::new(1.0);
        let pixels: Vec<Rgb> = shown
            .iter()
            .map(|&p| {
                let c = |shift: u32| unit.decode((p >> shift) as u8);
                Rgb::new(c(16), c(8), c(0))
            })
            .collect();
        prism_render::write_image(path, w, h, &pixels, 0.0)?;
        Ok(())
    }

    /// The image for the window: `0x00RRGGBB` pixels with overlay, key list and ray tree.
    pub fn display(&self, out: &mut [u32]) {
        let (w, h) = self.size();
        // Every pixel, every frame: spread over the cores by rows, and for the images read
        // straight from the frame buffer (no image-sized temporaries to allocate and fault
        // in); the same pixels either way.
        if crate::integrator_arg::displays_as_is(self.integrator()) {
            out.par_chunks_mut(w as usize).enumerate().for_each_init(
                || vec![0.0f32; 3 * w as usize],
                |means, (y, row)| {
                    self.frame.row_means(y as u32, means);
                    for (o, c) in row.iter_mut().zip(means.chunks_exact(3)) {
                        *o = self.table.pixel(Rgb::new(c[0], c[1], c[2]));
                    }
                },
            );
        } else {
            let pixels = crate::integrator_arg::display(self.integrator(), self.frame.to_rgb());
            out.par_chunks_mut(w as usize)
                .zip(pixels.par_chunks(w as usize))
                .for_each(|(o, p)| {
                    for (o, p) in o.iter_mut().zip(p) {
                        *o = self.table.pixel(*p);
                    }
                });
        }
        let mut canvas = Canvas {
            pixels: out,
            width: w,
            height: h,
        };
        if let Some(e) = &self.explained {
            self.draw_tree(&mut canvas, &e.root);
        }
        if self.overlay {
            canvas.text_box(4, 4, &self.overlay_lines(), 0xFFFFFF);
        }
        if self.help {
            let lines: Vec<String> = keys::HELP.iter().map(|s| s.to_string()).collect();
            let y = if self.overlay {
                let n = self.overlay_lines().len() as u32;
                4 + n * GLYPH_H * SCALE + 2 * SCALE + 4
            } else {
                4
            };
            canvas.text_box(4, y, &lines, 0xFFFF80);
        }
    }

    /// The overlay's text.
    pub fn overlay_lines(&self) -> Vec<String> {
        let (w, h) = self.size();
        let t = self.last.render_seconds;
        let mrays = if t > 0.0 {
            self.last.rays as f64 / t / 1e6
        } else {
            0.0
        };
        let fps = if self.frame_seconds > 0.0 {
            1.0 / self.frame_seconds
        } else {
            0.0
        };
        let mode = if self.rig.orbit { "orbit" } else { "fly" };
        let converged = if self.max_spp > 0 && self.spp() >= self.max_spp {
            " (done)"
        } else {
            ""
        };
        vec![
            format!(
                "frame {:.1} ms ({fps:.1} fps)  render {:.1} ms",
                self.frame_seconds * 1e3,
                t * 1e3
            ),
            format!("{mrays:.2} Mrays/s  spp {}{converged}", self.spp()),
            format!(
                "{} view, {w}x{h}, glass shadows {}",
                self.integrator().name(),
                self.glass_shadows().name()
            ),
            format!(
                "{mode} camera, fov {:.1}, exposure {:+.1}",
                self.rig.fov_deg(),
                self.exposure
            ),
            self.lens_line(),
            "F1 keys".to_string(),
        ]
    }

    /// The overlay's lens line: pinhole, or aperture radius and focus distance.
    pub fn lens_line(&self) -> String {
        let v = self.rig.view();
        if v.aperture_radius > 0.0 {
            format!(
                "lens aperture {:.4}, focus {:.3}",
                v.aperture_radius, v.focus_distance
            )
        } else {
            format!("lens pinhole (focus {:.3})", v.focus_distance)
        }
    }

    /// Draws the explained ray tree projected into the current view, coloured by kind.
    fn draw_tree(&self, canvas: &mut Canvas, root: &RayNode) {
        let (w, h) = self.size();
        let view = self.rig.view();
        let camera_from_world = view.world_from_camera.inverse();
        let tan_half = (0.5 * view.fov_y).tan();
        let aspect = w as f32 / h as f32;
        let project = |p: Vec3| -> Option<(f32, f32)> {
            let c = camera_from_world.transform_point3(p);
            if c.z > -1e-4 {
                return None;
            }
            let ndc = Vec2::new(c.x / (-c.z * tan_half * aspect), c.y / (-c.z * tan_half));
            Some((
                (0.5 + 0.5 * ndc.x) * w as f32,
                (0.5 - 0.5 * ndc.y) * h as f32,
            ))
        };
        // A segment, clipped against the near plane in 3-D before projecting.
        let segment = |canvas: &mut Canvas, a: Vec3, b: Vec3, colour: u32| {
            let near = 1e-3;
            let ca = camera_from_world.transform_point3(a);
            let cb = camera_from_world.transform_point3(b);
            let (mut a, mut b) = (a, b);
            if ca.z > -near && cb.z > -near {
                return;
            }
            if ca.z > -near {
                a = a + (b - a) * ((ca.z + near) / (ca.z - cb.z));
            } else if cb.z > -near {
                b = b + (a - b) * ((cb.z + near) / (cb.z - ca.z));
            }
            if let (Some(pa), Some(pb)) = (project(a), project(b)) {
                canvas.line(pa, pb, colour);
            }
        };
        let colour = |k: RayKind| match k {
            RayKind::Primary => 0xFFFFFF,
            RayKind::Shadow => 0xFFD040,
            RayKind::Reflection => 0x40A0FF,
            RayKind::Refraction => 0x40FF60,
        };
        for node in root.walk() {
            let c = colour(node.kind);
            match &node.outcome {
                Outcome::Miss { .. } => {
                    segment(canvas, node.origin, node.origin + node.dir * 1e3, c);
                }
                Outcome::Hit(hit) => {
                    // The primary ray would be a single point: draw its hit as a cross.
                    if node.kind == RayKind::Primary {
                        if let Some((x, y)) = project(hit.point) {
                            canvas.line((x - 4.0, y), (x + 4.0, y), c);
                            canvas.line((x, y - 4.0), (x, y + 4.0), c);
                        }
                    } else {
                        segment(canvas, node.origin, hit.point, c);
                    }
                    for t in &hit.terms {
                        if let TermSource::Direct(d) = &t.source {
                            for l in &d.lights {
                                if let LightContribution::Shadow {
                                    origin,
                                    dir,
                                    distance,
                                    blocked,
                                    ..
                                } = *l
                                {
                                    let end = origin + dir * distance.min(1e3);
                                    let c = if blocked {
                                        0x802020
                                    } else {
                                        colour(RayKind::Shadow)
                                    };
                                    segment(canvas, origin, end, c);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

impl Click {
    /// What the viewer prints for a click on pixel `(x, y)`.
    pub fn message(&self, x: u32, y: u32) -> String {
        match self {
            Click::Focused(d) => format!("focus {d:.4} (pixel {x},{y})"),
            Click::NothingThere => {
                format!("nothing under pixel {x},{y} to focus on; the focus stays")
            }
            Click::Explained(text) => text.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn session() -> Session {
        let settings = RenderSettings::default();
        Session::new(prism_scene::builtin_default(), 32, 20, settings).unwrap()
    }

    #[test]
    fn the_display_is_the_table_of_each_pixels_mean() {
        let mut s = session();
        s.overlay = false;
        let (w, h) = s.size();
        let mut shown = vec![0u32; (w * h) as usize];
        for exposure in [0.0, 1.5] {
            s.set_exposure(exposure);
            // Three samples: means that are not the sums scaled by a power of two.
            for _ in 0..3 {
                s.render_frame().unwrap();
            }
            s.display(&mut shown);
            let table = SrgbTable::new(2f32.powf(exposure));
            for y in 0..h {
                for x in 0..w {
                    let want = table.pixel(s.frame.pixel(x, y));
                    assert_eq!(shown[(y * w + x) as usize], want, "({x}, {y}), {exposure}");
                }
            }
            assert!(shown.iter().any(|&p| p != 0), "the picture is not black");
            s.restart();
        }
    }

    #[test]
    fn aperture_keys_double_halve_and_close_to_a_pinhole() {
        let mut s = session();
        let step = s.aperture_step;
        assert!(step > 0.0);
        let aperture = |s: &Session| s.rig.view().aperture_radius;
        assert_eq!(aperture(&s), 0.0);
        s.step_aperture(false);
        assert_eq!(aperture(&s), 0.0);
        s.step_aperture(true);
        assert_eq!(aperture(&s), step);
        s.step_aperture(true);
        assert_eq!(aperture(&s), 2.0 * step);
        for k in 0..=APERTURE_HALVINGS {
            s.step_aperture(false);
            assert_eq!(aperture(&s), step * 0.5f32.powi(k));
        }
        s.step_aperture(false);
        assert_eq!(aperture(&s), 0.0);
    }

    #[test]
    fn clicks_focus_on_hits_and_keep_the_focus_on_misses() {
        let mut s = session();
        let before = s.rig.view().focus_distance;
        // The top row sees the black sky above the floor.
        assert_eq!(s.click(16, 0, false).unwrap(), Click::NothingThere);
        assert_eq!(s.rig.view().focus_distance, before);
        let Click::Focused(d) = s.click(16, 19, false).unwrap() else {
            panic!("the bottom row sees the floor");
        };
        assert_eq!(s.rig.view().focus_distance, d);
        assert!(
            d > 0.0 && d < before,
            "the floor near the camera: {d} vs {before}"
        );
        assert!(s.click(40, 0, false).is_err());
    }

    #[test]
    fn the_glass_shadows_key_lets_light_through_the_glass_balls_and_back() {
        let mut s = session();
        let total = |s: &mut Session| {
            s.render_frame().unwrap();
            s.frame
                .to_rgb()
                .iter()
                .map(|c| c.r + c.g + c.b)
                .sum::<f32>()
        };
        assert_eq!(s.glass_shadows(), GlassShadows::Block);
        let blocked = total(&mut s);
        s.key(keys::parse_key("G").unwrap()).unwrap();
        assert_eq!(s.glass_shadows(), GlassShadows::Transmit);
        assert!(
            s.overlay_lines()
                .iter()
                .any(|l| l.contains("glass shadows transmit"))
        );
        let transmitted = total(&mut s);
        assert_eq!(s.spp(), 1, "the toggle restarts the accumulation");
        assert!(
            transmitted > blocked,
            "the floor behind the glass balls is lit: {transmitted} vs {blocked}"
        );
        s.key(keys::parse_key("G").unwrap()).unwrap();
        assert_eq!(total(&mut s), blocked);
    }
}
