//! `view --script FILE`: timed input events for tests and recorded demos. One event a line,
//! `FRAME EVENT [ARGS]`, applied before frame FRAME (counted from 0) is drawn; `#` starts a
//! comment. Events:
//!
//! | event | args | what it does |
//! |---|---|---|
//! | `key` | a key name (see `Key`) | a key press |
//! | `drag` | dx dy (pixels) | left drag: orbit |
//! | `pan` | dx dy (pixels) | right drag: pan |
//! | `wheel` | steps | zoom |
//! | `click` | x y (frame pixels) | probe that pixel (as `tetradisp probe`) |
//! | `resize` | w h | asks the window for that inner size |
//! | `minimise`, `restore` | — | asks the window to (un)minimise |
//! | `quit` | — | closes the viewer |
//!
//! Frame numbers rather than seconds keep a script deterministic on a machine of any speed.

use std::path::Path;

use crate::{Error, Result};

/// The keys the viewer knows (also the names `key` takes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// `m`, `n`: the next and the previous method of the table.
    NextMethod,
    PreviousMethod,
    /// `]`, `[`: the method's knob up and down (N ± 1; tess px/edge ÷/× √2; pom steps × / ÷ 2).
    KnobUp,
    KnobDown,
    /// `g`: the mapping, affine or smooth; `t`: the shell, tight or loose; `v`: the smooth
    /// mapping's hand-over; `x`: the colour texture; `=`, `-`: the displacement scale × / ÷ 1.25.
    Mapping,
    LooseShell,
    Handover,
    ColorTexture,
    ScaleUp,
    ScaleDown,
    /// `a`: adaptive sampling; `e`: exact intersection.
    Auto,
    Exact,
    /// `d`: where the hits are shaded, `--shading` auto, deferred, forward in turn.
    Shading,
    /// `l`: the wireframe overlay; `f`: the heat map (fragments, then samples per pixel,
    /// then off) in place of the image.
    Wireframe,
    Heatmap,
    /// `h`: the HUD on and off.
    Hud,
    /// `k`: add the current camera to the recorded path (`--record-path`).
    Keyframe,
    /// `c`: a RenderDoc capture of the next presented frame (under RenderDoc only).
    Capture,
    /// `p`: print the view as a scene file.
    PrintView,
    /// `o`: write a screenshot (PNG, PFM, frame report).
    Screenshot,
    /// `1`, `2`, `3`: the driver switches --no-conservative-depth, --early-fragment-tests
    /// and --no-terminate.
    NoConservativeDepth,
    EarlyFragmentTests,
    NoTerminate,
    /// The arrow keys fly (the letters are taken by the switches above).
    Forward,
    Back,
    Left,
    Right,
    Quit,
}

impl Key {
    pub fn parse(name: &str) -> Option<Key> {
        Some(match name {
            "m" => Key::NextMethod,
            "n" => Key::PreviousMethod,
            "]" => Key::KnobUp,
            "[" => Key::KnobDown,
            "a" => Key::Auto,
            "g" => Key::Mapping,
            "t" => Key::LooseShell,
            "v" => Key::Handover,
            "x" => Key::ColorTexture,
            "=" => Key::ScaleUp,
            "-" => Key::ScaleDown,
            "e" => Key::Exact,
            "d" => Key::Shading,
            "l" => Key::Wireframe,
            "f" => Key::Heatmap,
            "h" => Key::Hud,
            "k" => Key::Keyframe,
            "c" => Key::Capture,
            "p" => Key::PrintView,
            "o" => Key::Screenshot,
            "1" => Key::NoConservativeDepth,
            "2" => Key::EarlyFragmentTests,
            "3" => Key::NoTerminate,
            "up" => Key::Forward,
            "down" => Key::Back,
            "left" => Key::Left,
            "right" => Key::Right,
            "q" | "escape" => Key::Quit,
            _ => return None,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    Key(Key),
    Drag(f32, f32),
    Pan(f32, f32),
    Wheel(f32),
    Click(u32, u32),
    Resize(u32, u32),
    Minimise,
    Restore,
    Quit,
}

/// A script's events in frame order.
pub struct Script {
    events: Vec<(u64, Event)>,
    next: usize,
}

impl Script {
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::input::read(path, crate::input::Limit::Scene)
            .map_err(|e| Error::file(path, format!("reading: {e}")))?;
        let text = String::from_utf8(bytes).map_err(|_| Error::file(path, "not UTF-8"))?;
        Self::parse(&text).map_err(|m| Error::file(path, m))
    }

    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        let mut events = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |m: &str| format!("line {}: {m}: {line:?}", n + 1);
            let words: Vec<&str> = line.split_whitespace().collect();
            let frame: u64 = words[0]
                .parse()
                .map_err(|_| bad("a line starts with a frame number"))?;
            let num = |i: usize| -> std::result::Result<f32, String> {
                words
                    .get(i)
                    .and_then(|w| w.parse::<f32>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad("a finite number is missing"))
            };
            let size = |i: usize| -> std::result::Result<u32, String> {
                words
                    .get(i)
                    .and_then(|w| w.parse::<u32>().ok())
                    .filter(|v| (1..=16384).contains(v))
                    .ok_or_else(|| bad("a size within 1..=16384 is missing"))
            };
            let coord = |i: usize| -> std::result::Result<u32, String> {
                words
                    .get(i)
                    .and_then(|w| w.parse::<u32>().ok())
                    .filter(|v| *v < 16384)
                    .ok_or_else(|| bad("a pixel coordinate within 0..16384 is missing"))
            };
            let event = match words.get(1).copied() {
                Some("key") => Event::Key(
                    words
                        .get(2)
                        .and_then(|k| Key::parse(k))
                        .ok_or_else(|| bad("an unknown key"))?,
                ),
                Some("drag") => Event::Drag(num(2)?, num(3)?),
                Some("pan") => Event::Pan(num(2)?, num(3)?),
                Some("wheel") => Event::Wheel(num(2)?),
                Some("click") => Event::Click(coord(2)?, coord(3)?),
                Some("resize") => Event::Resize(size(2)?, size(3)?),
                Some("minimise") => Event::Minimise,
                Some("restore") => Event::Restore,
                Some("quit") => Event::Quit,
                _ => return Err(bad("an unknown event")),
            };
            events.push((frame, event));
        }
        events.sort_by_key(|(f, _)| *f);
        Ok(Self { events, next: 0 })
    }

    /// The events due before frame `frame` is drawn.
    pub fn due(&mut self, frame: u64) -> Vec<Event> {
        let mut out = Vec::new();
        while let Some(&(f, e)) = self.events.get(self.next) {
            if f > frame {
                break;
            }
            out.push(e);
            self.next += 1;
        }
        out
    }

    pub fn finished(&self) -> bool {
        self.next >= self.events.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_parse_in_frame_order_and_refuse_what_they_cannot_mean() {
        let mut s =
            Script::parse("# a demo\n5 key m\n2 drag 10 -4\n5 resize 1 1\n9 quit\n").unwrap();
        assert_eq!(s.due(1), vec![]);
        assert_eq!(s.due(2), vec![Event::Drag(10.0, -4.0)]);
        assert_eq!(
            s.due(6),
            vec![Event::Key(Key::NextMethod), Event::Resize(1, 1)]
        );
        assert!(!s.finished());
        assert_eq!(s.due(100), vec![Event::Quit]);
        assert!(s.finished());
        for bad in [
            "x key m",
            "1 key zz",
            "1 drag 1",
            "1 drag nan 1",
            "1 resize 0 5",
            "1 jump",
        ] {
            assert!(Script::parse(bad).is_err(), "{bad}");
        }
    }
}
