//! The window's events: winit's callbacks into the viewer.

use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::{Key as WKey, NamedKey};
use winit::window::WindowId;

use std::time::Instant;

use super::script::Key;
use super::App;
use crate::Error;

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() {
            if let Err(e) = self.start(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if matches!(
            event,
            WindowEvent::KeyboardInput { .. }
                | WindowEvent::MouseWheel { .. }
                | WindowEvent::CursorMoved { .. }
        ) {
            self.pending_input
                .get_or_insert_with(|| (Instant::now(), false));
        }
        let r = match event {
            WindowEvent::CloseRequested => self.finish(event_loop),
            WindowEvent::Resized(size) => {
                // Zero-sized is how a minimised window reports itself.
                self.minimised = size.width == 0 || size.height == 0;
                match self.live.as_mut() {
                    Some(l) if !self.minimised => l
                        .swapchain
                        .recreate((size.width, size.height))
                        .map_err(Error::from),
                    _ => Ok(()),
                }
            }
            WindowEvent::Occluded(hidden) => {
                self.minimised = hidden;
                Ok(())
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                if button == MouseButton::Left {
                    if down {
                        self.pressed_at = self.cursor;
                    } else if let (Some((x0, y0)), Some((x, y))) =
                        (self.pressed_at.take(), self.cursor)
                    {
                        // A release where the press was (within 2 px) is a click: probe the
                        // frame pixel under it (the window shows the frame scaled).
                        if (x - x0).abs() <= 2.0 && (y - y0).abs() <= 2.0 {
                            if let Some(l) = &self.live {
                                let s = l.window.inner_size();
                                let px =
                                    (x / s.width.max(1) as f64 * self.view.width as f64) as u32;
                                let py =
                                    (y / s.height.max(1) as f64 * self.view.height as f64) as u32;
                                let (px, py) =
                                    (px.min(self.view.width - 1), py.min(self.view.height - 1));
                                if let Err(e) = self.probe(px, py) {
                                    self.fail(event_loop, e);
                                }
                            }
                        }
                    }
                }
                match button {
                    MouseButton::Left => self.left = down,
                    MouseButton::Right => self.right = down,
                    _ => {}
                }
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x, y)) = self.cursor.replace((position.x, position.y)) {
                    let (dx, dy) = ((position.x - x) as f32, (position.y - y) as f32);
                    if self.left {
                        self.camera.orbit(dx, dy);
                    } else if self.right {
                        self.camera.pan(dx, dy);
                    }
                }
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                self.camera.zoom(steps);
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let name = match &event.logical_key {
                    WKey::Named(NamedKey::ArrowUp) => Some("up".to_string()),
                    WKey::Named(NamedKey::ArrowDown) => Some("down".to_string()),
                    WKey::Named(NamedKey::ArrowLeft) => Some("left".to_string()),
                    WKey::Named(NamedKey::ArrowRight) => Some("right".to_string()),
                    WKey::Named(NamedKey::Escape) => Some("escape".to_string()),
                    WKey::Character(c) => Some(c.to_string()),
                    _ => None,
                };
                match name.as_deref().and_then(Key::parse) {
                    Some(k) => self.key(event_loop, k),
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        };
        if let Err(e) = r {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() || self.error.is_some() || self.finished {
            return;
        }
        if let Err(e) = self.draw(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        // The swapchain (and its surface) go before the window they were made for.
        if let Some(live) = self.live.as_mut() {
            let _ = live.device.wait_idle();
        }
    }
}
