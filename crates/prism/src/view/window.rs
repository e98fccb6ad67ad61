//! The viewer's window: winit for events, softbuffer to show the pixels (no GPU).

use super::keys::{self, KeyPress};
use super::session::Session;
use super::{RunSummary, ViewPlan, after_frame, apply_script};
use anyhow::{Context, Result, anyhow};
use prism_core::Vec3;
use std::collections::HashSet;
use std::num::NonZeroU32;
use std::rc::Rc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{ModifiersState, PhysicalKey};
use winit::raw_window_handle::{HasWindowHandle, RawWindowHandle};
use winit::window::{Window, WindowId};

/// Radians of turn per pixel of mouse motion.
const LOOK_PER_PIXEL: f32 = 0.004;
/// Degrees of field of view per scroll notch.
const FOV_PER_NOTCH: f32 = 2.0;
/// The frame interval while nothing needs rendering.
const IDLE: Duration = Duration::from_millis(33);

struct App {
    session: Session,
    plan: ViewPlan,
    window: Option<Rc<Window>>,
    surface: Option<softbuffer::Surface<Rc<Window>, Rc<Window>>>,
    surface_size: (u32, u32),
    frame: u64,
    held: HashSet<char>,
    mods: ModifiersState,
    cursor: (f64, f64),
    look: Option<(f64, f64)>,
    last_frame: Instant,
    paused_until: Option<Instant>,
    quit_after: bool,
    error: Option<anyhow::Error>,
    summary: RunSummary,
    start: Instant,
}

/// Opens the window and runs until it is closed, Escape, `quit` or the frame limit.
pub fn run(session: Session, plan: ViewPlan) -> Result<Option<(RunSummary, (u32, u32))>> {
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow!(
            "cannot open a window ({e}); use `prism view --headless` to run without one, \
             or `prism render` to write an image"
        )
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        session,
        plan,
        window: None,
        surface: None,
        surface_size: (0, 0),
        frame: 0,
        held: HashSet::new(),
        mods: ModifiersState::empty(),
        cursor: (0.0, 0.0),
        look: None,
        last_frame: Instant::now(),
        paused_until: None,
        quit_after: false,
        error: None,
        summary: RunSummary::default(),
        start: Instant::now(),
    };
    event_loop
        .run_app(&mut app)
        .context("the window's event loop failed")?;
    if let Some(e) = app.error {
        return Err(e);
    }
    app.summary.seconds = app.start.elapsed().as_secs_f64();
    Ok(Some((app.summary, app.session.size())))
}

/// The X11 window id, for screenshots and xdotool.
fn window_id(window: &Window) -> Option<u64> {
    match window.window_handle().ok()?.as_raw() {
        // `c_ulong`: 64 bits here, 32 on some platforms.
        #[allow(clippy::unnecessary_cast)]
        RawWindowHandle::Xlib(h) => Some(h.window as u64),
        RawWindowHandle::Xcb(h) => Some(h.window.get() as u64),
        _ => None,
    }
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    /// Copies the session's picture to the window.
    fn present(&mut self) -> Result<()> {
        let (Some(surface), Some(_)) = (self.surface.as_mut(), self.window.as_ref()) else {
            return Ok(());
        };
        let (w, h) = self.session.size();
        if self.surface_size != (w, h) {
            let nz = |v: u32| NonZeroU32::new(v).unwrap_or(NonZeroU32::MIN);
            surface
                .resize(nz(w), nz(h))
                .map_err(|e| anyhow!("cannot size the window's buffer: {e}"))?;
            self.surface_size = (w, h);
        }
        // Converted straight into softbuffer's buffer (shared memory with the X server when
        // it has MIT-SHM): no image-sized copy.
        let mut buffer = surface
            .buffer_mut()
            .map_err(|e| anyhow!("cannot draw into the window: {e}"))?;
        self.session.display(&mut buffer);
        buffer
            .present()
            .map_err(|e| anyhow!("cannot show the frame: {e}"))?;
        Ok(())
    }

    /// One frame: script, held keys, render, show, dumps.
    fn step(&mut self) -> Result<()> {
        let now = Instant::now();
        let dt = (now - self.last_frame).as_secs_f32().min(0.1);
        self.last_frame = now;
        let (pause, quit) = apply_script(&mut self.session, &self.plan, self.frame)?;
        if let Some((w, h)) = self.resize_request()
            && let Some(window) = &self.window
        {
            let _ = window.request_inner_size(PhysicalSize::new(w, h));
        }
        let mut dir = Vec3::ZERO;
        for c in &self.held {
            if let Some(d) = keys::movement(keys::Key::Char(*c)) {
                dir += Vec3::from(d);
            }
        }
        let boost = if self.mods.shift_key() { 4.0 } else { 1.0 };
        self.session.fly(dir, dt * boost);
        let t0 = Instant::now();
        let timing = self.session.render_frame()?;
        self.present()?;
        self.session.frame_seconds = t0.elapsed().as_secs_f64().max(dt as f64);
        self.summary.frames += 1;
        self.summary.render_seconds += timing.render_seconds;
        self.summary.rays += timing.rays;
        after_frame(&self.session, &self.plan, self.frame)?;
        if let Some(s) = pause {
            super::say(format_args!(
                "paused at frame {} (spp {})",
                self.frame,
                self.session.spp()
            ));
            self.paused_until = Some(Instant::now() + Duration::from_secs_f32(s));
        }
        self.quit_after = quit;
        self.frame += 1;
        Ok(())
    }

    /// The window size the script asked for, when it differs from the window's.
    fn resize_request(&self) -> Option<(u32, u32)> {
        let window = self.window.as_ref()?;
        let s = window.inner_size();
        let (w, h) = self.session.size();
        ((s.width, s.height) != (w, h)).then_some((w, h))
    }

    fn done(&self) -> bool {
        self.quit_after || self.plan.frames.is_some_and(|n| self.frame >= n)
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, k: KeyPress, pressed: bool, repeat: bool) {
        if let Some(c) = match k.key {
            keys::Key::Char(c) if keys::movement(k.key).is_some() => Some(c),
            _ => None,
        } {
            if pressed {
                self.held.insert(c);
            } else {
                self.held.remove(&c);
            }
            return;
        }
        if !pressed || repeat {
            return;
        }
        match self.session.key(k) {
            Ok(true) => {}
            Ok(false) => event_loop.exit(),
            Err(e) => eprintln!("error: {e:#}"),
        }
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let (w, h) = self.session.size();
        let attrs = Window::default_attributes()
            .with_title("prism view")
            .with_inner_size(PhysicalSize::new(w, h));
        let made = event_loop
            .create_window(attrs)
            .map_err(|e| anyhow!("cannot open a window: {e}"))
            .and_then(|window| {
                let window = Rc::new(window);
                let context = softbuffer::Context::new(window.clone())
                    .map_err(|e| anyhow!("cannot reach the display for drawing: {e}"))?;
                let surface = softbuffer::Surface::new(&context, window.clone())
                    .map_err(|e| anyhow!("cannot draw into the window: {e}"))?;
                Ok((window, surface))
            });
        match made {
            Ok((window, surface)) => {
                if let Some(id) = window_id(&window) {
                    super::say(format_args!("window id {id}"));
                }
                self.window = Some(window);
                self.surface = Some(surface);
                self.start = Instant::now();
                self.last_frame = Instant::now();
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Err(e) = self.session.resize(size.width.max(1), size.height.max(1)) {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.present() {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::ModifiersChanged(m) => self.mods = m.state(),
            WindowEvent::KeyboardInput { event, .. } => {
                let pressed = event.state == ElementState::Pressed;
                let Some(k) = (match event.physical_key {
                    PhysicalKey::Code(code) => keys::from_code(code, self.mods.shift_key()),
                    PhysicalKey::Unidentified(_) => None,
                }) else {
                    return;
                };
                if self.paused_until.is_some() {
                    // Space ends a scripted pause; other keys wait (Ctrl+click still works).
                    if pressed && k.key == keys::Key::Space {
                        self.paused_until = None;
                    }
                    return;
                }
                self.key(event_loop, k, pressed, event.repeat);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let Some((lx, ly)) = self.look {
                    let (dx, dy) = ((x - lx) as f32, (y - ly) as f32);
                    self.session
                        .rig
                        .turn(dx * LOOK_PER_PIXEL, -dy * LOOK_PER_PIXEL);
                    self.session.restart();
                    self.look = Some((x, y));
                }
                self.cursor = (x, y);
            }
            WindowEvent::MouseInput { state, button, .. } => match button {
                MouseButton::Right => {
                    self.look = (state == ElementState::Pressed).then_some(self.cursor);
                }
                MouseButton::Left if state == ElementState::Pressed => {
                    let (w, h) = self.session.size();
                    let (x, y) = (self.cursor.0.max(0.0) as u32, self.cursor.1.max(0.0) as u32);
                    if x < w && y < h {
                        match self.session.click(x, y, self.mods.control_key()) {
                            Ok(c) => super::say(c.message(x, y)),
                            Err(e) => eprintln!("error: {e:#}"),
                        }
                    }
                }
                _ => {}
            },
            WindowEvent::MouseWheel { delta, .. } => {
                let notches = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                let fov = self.session.rig.fov_deg() - notches * FOV_PER_NOTCH;
                self.session.rig.set_fov_deg(fov);
                self.session.restart();
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_none() || self.error.is_some() {
            return;
        }
        if let Some(until) = self.paused_until {
            if Instant::now() < until {
                event_loop.set_control_flow(ControlFlow::WaitUntil(until));
                return;
            }
            self.paused_until = None;
        }
        if self.done() {
            event_loop.exit();
            return;
        }
        if let Err(e) = self.step() {
            self.fail(event_loop, e);
            return;
        }
        if self.done() && self.paused_until.is_none() {
            event_loop.exit();
            return;
        }
        // Converged and idle: no need to spin; otherwise render the next frame at once.
        let idle = !self.session.last.rendered && self.held.is_empty() && self.look.is_none();
        event_loop.set_control_flow(if idle {
            ControlFlow::WaitUntil(Instant::now() + IDLE)
        } else {
            ControlFlow::Poll
        });
    }
}
