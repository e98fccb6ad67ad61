//! The viewer's keys, by name (for scripts and the F1 list) and from winit's key codes.

use winit::keyboard::KeyCode;

/// A key the viewer knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// A letter, digit, `=`/`-` or `[`/`]` (upper-case letters).
    Char(char),
    /// Tab.
    Tab,
    /// Space.
    Space,
    /// Escape.
    Escape,
    /// F1.
    F1,
    /// F12.
    F12,
}

/// A key with the modifiers that matter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KeyPress {
    /// The key.
    pub key: Key,
    /// Shift held.
    pub shift: bool,
}

/// The movement keys and their direction in the camera frame (right, up, backward).
pub const MOVE_KEYS: [(char, [f32; 3]); 6] = [
    ('W', [0.0, 0.0, -1.0]),
    ('S', [0.0, 0.0, 1.0]),
    ('A', [-1.0, 0.0, 0.0]),
    ('D', [1.0, 0.0, 0.0]),
    ('Q', [0.0, -1.0, 0.0]),
    ('E', [0.0, 1.0, 0.0]),
];

/// The key list F1 shows.
pub const HELP: &[&str] = &[
    "W/S A/D Q/E  fly forward/back, left/right, down/up (Shift: 4x)",
    "right drag   look around (orbit mode: swing around the centre)",
    "scroll       field of view",
    "O            orbit mode on/off      R  reset camera",
    "Tab          next view (Shift: previous)",
    "C            cook / whitted",
    "1..9, 0      whitted cook normals albedo depth rays rays-primary",
    "             rays-shadow rays-reflection rays-refraction",
    "             (Tab also: recursion-depth bvh-cost)",
    "[ / ]        aperture half / double (below the smallest: pinhole)",
    "click        focus on the depth under the cursor",
    "= / -        exposure +/- half a stop",
    "Ctrl+click   explain the pixel (ray tree drawn, text on stdout)",
    "G            glass shadows block / transmit (shadow rays through solid glass)",
    "H            overlay on/off         F1 this list",
    "F12          save PNG (Shift: EXR)  Esc quit",
];

/// Parses a key name: `W`, `tab`, `F12`, `Shift+F12`, `Space`, `Esc`, `1`, `=`.
pub fn parse_key(name: &str) -> Option<KeyPress> {
    let (shift, base) = match name.split_once('+') {
        Some((m, k)) if m.eq_ignore_ascii_case("shift") && !k.is_empty() => (true, k),
        _ => (false, name),
    };
    let lower = base.to_ascii_lowercase();
    let key = match lower.as_str() {
        "tab" => Key::Tab,
        "space" => Key::Space,
        "esc" | "escape" => Key::Escape,
        "f1" => Key::F1,
        "f12" => Key::F12,
        _ => {
            let mut chars = base.chars();
            let c = chars.next()?.to_ascii_uppercase();
            if chars.next().is_some() || !(c.is_ascii_alphanumeric() || "=-[]".contains(c)) {
                return None;
            }
            Key::Char(c)
        }
    };
    Some(KeyPress { key, shift })
}

/// The viewer key of winit's physical `code`, if it is one.
pub fn from_code(code: KeyCode, shift: bool) -> Option<KeyPress> {
    use KeyCode as K;
    let key = match code {
        K::Tab => Key::Tab,
        K::Space => Key::Space,
        K::Escape => Key::Escape,
        K::F1 => Key::F1,
        K::F12 => Key::F12,
        K::Equal | K::NumpadAdd => Key::Char('='),
        K::Minus | K::NumpadSubtract => Key::Char('-'),
        K::BracketLeft => Key::Char('['),
        K::BracketRight => Key::Char(']'),
        _ => {
            let name = format!("{code:?}");
            let c = name
                .strip_prefix("Key")
                .or_else(|| name.strip_prefix("Digit"))
                .filter(|s| s.len() == 1)?
                .chars()
                .next()?;
            Key::Char(c)
        }
    };
    Some(KeyPress { key, shift })
}

/// The camera-frame direction of a movement key.
pub fn movement(key: Key) -> Option<[f32; 3]> {
    match key {
        Key::Char(c) => MOVE_KEYS.iter().find(|(k, _)| *k == c).map(|(_, d)| *d),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_codes_agree() {
        assert_eq!(
            parse_key("Shift+F12"),
            Some(KeyPress {
                key: Key::F12,
                shift: true
            })
        );
        assert_eq!(parse_key("w"), from_code(KeyCode::KeyW, false));
        assert_eq!(parse_key("7"), from_code(KeyCode::Digit7, false));
        assert_eq!(parse_key("Tab"), from_code(KeyCode::Tab, false));
        assert_eq!(parse_key("]"), from_code(KeyCode::BracketRight, false));
        assert_eq!(parse_key("["), from_code(KeyCode::BracketLeft, false));
        assert_eq!(parse_key("Banana"), None);
        assert_eq!(movement(Key::Char('W')), Some([0.0, 0.0, -1.0]));
        assert_eq!(movement(Key::Char('R')), None);
    }
}
