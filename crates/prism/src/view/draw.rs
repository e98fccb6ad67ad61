//! Pixels for the window: exact sRGB encoding (the PNG writer's, by table), a tiny 5×7 bitmap
//! font for the overlay, and lines for drawing ray trees.

use prism_core::Rgb;
use prism_render::output::to_srgb8;

/// Encodes linear values exactly as [`to_srgb8`] does at a fixed scale: the code of `x` is the
/// number of the 255 thresholds where the code value steps up that are `≤ x`.
///
/// Found fast through buckets of the float's bit pattern (non-negative floats order as their
/// bits): the top 15 bits of a positive `f32` (exponent and 7 mantissa bits, a bucket of
/// 1/128 of an octave, at most 0.78 % wide) index the code at the bucket's lowest value, and
/// one comparison with the next threshold finishes it: over the sRGB curve consecutive
/// thresholds are at least 0.89 % apart in value (`2.4/(254·1.055 + 0.055·255)` near white,
/// at any scale), so a bucket never holds two (checked when the table is built; a table
/// where one does steps over them one by one). The window converts every pixel every frame:
/// with a binary search over the 255 thresholds that took 11–17 ms per 800×512 frame on one
/// core of the (shared) development machine, 3.5–4 ms with buckets of 1/64 octave and four
/// comparisons.
pub struct SrgbTable {
    thresholds: [f32; 255],
    /// The thresholds followed by a NaN (never `≤ x`, not even for `x = +∞`).
    padded: [f32; 256],
    /// Per bucket `bits >> BUCKET_SHIFT` of a positive `f32` up to `+∞`, the code of the
    /// bucket's lowest value.
    bucket_code: Box<[u8; BUCKETS]>,
    /// Whether some bucket holds more than one threshold; the lookup then steps over them
    /// one by one.
    crowded: bool,
}

/// Bits of a non-negative `f32` below the bucket index.
const BUCKET_SHIFT: u32 = 16;

/// Buckets of the non-negative `f32` bit patterns (sign bit clear).
const BUCKETS: usize = 1 << (31 - BUCKET_SHIFT);

impl SrgbTable {
    /// The table for `scale` (= 2^exposure).
    pub fn new(scale: f32) -> Self {
        let mut thresholds = [f32::INFINITY; 255];
        for (k, t) in thresholds.iter_mut().enumerate() {
            let want = k as u8 + 1;
            // Smallest non-negative f32 x with to_srgb8(x, scale) >= want (bits order = value
            // order for non-negative floats).
            let (mut lo, mut hi) = (0u32, f32::MAX.to_bits());
            if to_srgb8(f32::from_bits(hi), scale) < want {
                continue;
            }
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if to_srgb8(f32::from_bits(mid), scale) >= want {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *t = f32::from_bits(lo);
        }
        // Every bucket of a non-negative f32 (those above +∞'s, `0x7F80_0000`, hold NaNs,
        // handled before the lookup).
        let bucket_code: Box<[u8; BUCKETS]> = (0..BUCKETS)
            .map(|b| {
                let lowest = f32::from_bits((b as u32) << BUCKET_SHIFT);
                thresholds.partition_point(|&t| t <= lowest) as u8
            })
            .collect::<Box<[u8]>>()
            .try_into()
            .expect("BUCKETS codes");
        let mut padded = [f32::NAN; 256];
        padded[..255].copy_from_slice(&thresholds);
        let finite = (f32::INFINITY.to_bits() >> BUCKET_SHIFT) as usize;
        let crowded = bucket_code[..finite].iter().enumerate().any(|(b, &code)| {
            let highest = f32::from_bits((((b as u32) + 1) << BUCKET_SHIFT) - 1);
            thresholds.partition_point(|&t| t <= highest) > code as usize + 1
        });
        Self {
            thresholds,
            padded,
            bucket_code,
            crowded,
        }
    }

    /// `to_srgb8(x, scale)`.
    #[inline]
    pub fn encode(&self, x: f32) -> u8 {
        // NaN, negative values and zero encode as 0 (every threshold is positive).
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        let mut code = self.bucket_code[(x.to_bits() >> BUCKET_SHIFT) as usize % BUCKETS];
        if self.crowded {
            while code < 255 && self.thresholds[code as usize] <= x {
                code += 1;
            }
            return code;
        }
        code + u8::from(self.padded[code as usize] <= x)
    }

    /// The smallest linear value that [`SrgbTable::encode`] maps to `code` (so encoding it
    /// gives `code` back exactly); 0 for code 0, and infinity for a code the scale never
    /// reaches.
    pub fn decode(&self, code: u8) -> f32 {
        match code {
            0 => 0.0,
            k => self.thresholds[k as usize - 1],
        }
    }

    /// A pixel as softbuffer's `0x00RRGGBB` (always inlined into the display's loop over a
    /// row, not called per pixel with the colour passed through memory).
    #[inline(always)]
    pub fn pixel(&self, c: Rgb) -> u32 {
        (self.encode(c.r) as u32) << 16 | (self.encode(c.g) as u32) << 8 | self.encode(c.b) as u32
    }
}

/// A `0x00RRGGBB` image being drawn on.
pub struct Canvas<'a> {
    /// Pixels, row-major.
    pub pixels: &'a mut [u32],
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// Glyph cell: 5×7 pixels plus one column and one row of spacing, times [`SCALE`].
pub const GLYPH_W: u32 = 6;
/// Glyph line height before scaling.
pub const GLYPH_H: u32 = 9;

/// The classic 5×7 font, ASCII 32..=126, five column bytes per glyph (bit 0 at the top).
const FONT: [[u8; 5]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00],
    [0x00, 0x00, 0x5F, 0x00, 0x00],
    [0x00, 0x07, 0x00, 0x07, 0x00],
    [0x14, 0x7F, 0x14, 0x7F, 0x14],
    [0x24, 0x2A, 0x7F, 0x2A, 0x12],
    [0x23, 0x13, 0x08, 0x64, 0x62],
    [0x36, 0x49, 0x55, 0x22, 0x50],
    [0x00, 0x05, 0x03, 0x00, 0x00],
    [0x00, 0x1C, 0x22, 0x41, 0x00],
    [0x00, 0x41, 0x22, 0x1C, 0x00],
    [0x08, 0x2A, 0x1C, 0x2A, 0x08],
    [0x08, 0x08, 0x3E, 0x08, 0x08],
    [0x00, 0x50, 0x30, 0x00, 0x00],
    [0x08, 0x08, 0x08, 0x08, 0x08],
    [0x00, 0x60, 0x60, 0x00, 0x00],
    [0x20, 0x10, 0x08, 0x04, 0x02],
    [0x3E, 0x51, 0x49, 0x45, 0x3E],
    [0x00, 0x42, 0x7F, 0x40, 0x00],
    [0x42, 0x61, 0x51, 0x49, 0x46],
    [0x21, 0x41, 0x45, 0x4B, 0x31],
    [0x18, 0x14, 0x12, 0x7F, 0x10],
    [0x27, 0x45, 0x45, 0x45, 0x39],
    [0x3C, 0x4A, 0x49, 0x49, 0x30],
    [0x01, 0x71, 0x09, 0x05, 0x03],
    [0x36, 0x49, 0x49, 0x49, 0x36],
    [0x06, 0x49, 0x49, 0x29, 0x1E],
    [0x00, 0x36, 0x36, 0x00, 0x00],
    [0x00, 0x56, 0x36, 0x00, 0x00],
    [0x08, 0x14, 0x22, 0x41, 0x00],
    [0x14, 0x14, 0x14, 0x14, 0x14],
    [0x00, 0x41, 0x22, 0x14, 0x08],
    [0x02, 0x01, 0x51, 0x09, 0x06],
    [0x32, 0x49, 0x79, 0x41, 0x3E],
    [0x7E, 0x11, 0x11, 0x11, 0x7E],
    [0x7F, 0x49, 0x49, 0x49, 0x36],
    [0x3E, 0x41, 0x41, 0x41, 0x22],
    [0x7F, 0x41, 0x41, 0x22, 0x1C],
    [0x7F, 0x49, 0x49, 0x49, 0x41],
    [0x7F, 0x09, 0x09, 0x01, 0x01],
    [0x3E, 0x41, 0x41, 0x51, 0x32],
    [0x7F, 0x08, 0x08, 0x08, 0x7F],
    [0x00, 0x41, 0x7F, 0x41, 0x00],
    [0x20, 0x40, 0x41, 0x3F, 0x01],
    [0x7F, 0x08, 0x14, 0x22, 0x41],
    [0x7F, 0x40, 0x40, 0x40, 0x40],
    [0x7F, 0x02, 0x04, 0x02, 0x7F],
    [0x7F, 0x04, 0x08, 0x10, 0x7F],
    [0x3E, 0x41, 0x41, 0x41, 0x3E],
    [0x7F, 0x09, 0x09, 0x09, 0x06],
    [0x3E, 0x41, 0x51, 0x21, 0x5E],
    [0x7F, 0x09, 0x19, 0x29, 0x46],
    [0x46, 0x49, 0x49, 0x49, 0x31],
    [0x01, 0x01, 0x7F, 0x01, 0x01],
    [0x3F, 0x40, 0x40, 0x40, 0x3F],
    [0x1F, 0x20, 0x40, 0x20, 0x1F],
    [0x7F, 0x20, 0x18, 0x20, 0x7F],
    [0x63, 0x14, 0x08, 0x14, 0x63],
    [0x03, 0x04, 0x78, 0x04, 0x03],
    [0x61, 0x51, 0x49, 0x45, 0x43],
    [0x00, 0x00, 0x7F, 0x41, 0x41],
    [0x02, 0x04, 0x08, 0x10, 0x20],
    [0x41, 0x41, 0x7F, 0x00, 0x00],
    [0x04, 0x02, 0x01, 0x02, 0x04],
    [0x40, 0x40, 0x40, 0x40, 0x40],
    [0x00, 0x01, 0x02, 0x04, 0x00],
    [0x20, 0x54, 0x54, 0x54, 0x78],
    [0x7F, 0x48, 0x44, 0x44, 0x38],
    [0x38, 0x44, 0x44, 0x44, 0x20],
    [0x38, 0x44, 0x44, 0x48, 0x7F],
    [0x38, 0x54, 0x54, 0x54, 0x18],
    [0x08, 0x7E, 0x09, 0x01, 0x02],
    [0x08, 0x14, 0x54, 0x54, 0x3C],
    [0x7F, 0x08, 0x04, 0x04, 0x78],
    [0x00, 0x44, 0x7D, 0x40, 0x00],
    [0x20, 0x40, 0x44, 0x3D, 0x00],
    [0x00, 0x7F, 0x10, 0x28, 0x44],
    [0x00, 0x41, 0x7F, 0x40, 0x00],
    [0x7C, 0x04, 0x18, 0x04, 0x78],
    [0x7C, 0x08, 0x04, 0x04, 0x78],
    [0x38, 0x44, 0x44, 0x44, 0x38],
    [0x7C, 0x14, 0x14, 0x14, 0x08],
    [0x08, 0x14, 0x14, 0x18, 0x7C],
    [0x7C, 0x08, 0x04, 0x04, 0x08],
    [0x48, 0x54, 0x54, 0x54, 0x20],
    [0x04, 0x3F, 0x44, 0x40, 0x20],
    [0x3C, 0x40, 0x40, 0x20, 0x7C],
    [0x1C, 0x20, 0x40, 0x20, 0x1C],
    [0x3C, 0x40, 0x30, 0x40, 0x3C],
    [0x44, 0x28, 0x10, 0x28, 0x44],
    [0x0C, 0x50, 0x50, 0x50, 0x3C],
    [0x44, 0x64, 0x54, 0x4C, 0x44],
    [0x00, 0x08, 0x36, 0x41, 0x00],
    [0x00, 0x00, 0x7F, 0x00, 0x00],
    [0x00, 0x41, 0x36, 0x08, 0x00],
    [0x08, 0x04, 0x08, 0x10, 0x08],
];

/// Pixel size of one font dot.
pub const SCALE: u32 = 2;

impl Canvas<'_> {
    /// Sets pixel `(x, y)` when it is inside.
    #[inline]
    pub fn put(&mut self, x: i64, y: i64, colour: u32) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[(y as u32 * self.width + x as u32) as usize] = colour;
        }
    }

    /// Darkens the rectangle `[x, x + w) × [y, y + h)` to a quarter (a text background).
    pub fn shade(&mut self, x: u32, y: u32, w: u32, h: u32) {
        for yy in y..(y + h).min(self.height) {
            for xx in x..(x + w).min(self.width) {
                let p = &mut self.pixels[(yy * self.width + xx) as usize];
                *p = (*p >> 2) & 0x003F_3F3F;
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)`; characters outside ASCII show as `?`.
    pub fn text(&mut self, x: u32, y: u32, text: &str, colour: u32) {
        for (i, ch) in text.chars().enumerate() {
            let code = ch as u32;
            let glyph = if (32..=126).contains(&code) {
                FONT[(code - 32) as usize]
            } else {
                FONT[('?' as u32 - 32) as usize]
            };
            let gx = x + i as u32 * GLYPH_W * SCALE;
            for (col, bits) in glyph.iter().enumerate() {
                for row in 0..7 {
                    if bits >> row & 1 == 1 {
                        for dy in 0..SCALE {
                            for dx in 0..SCALE {
                                self.put(
                                    (gx + col as u32 * SCALE + dx) as i64,
                                    (y + row * SCALE + dy) as i64,
                                    colour,
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// Lines of text on a darkened box, from `(x, y)`.
    pub fn text_box(&mut self, x: u32, y: u32, lines: &[String], colour: u32) {
        let w = lines
            .iter()
            .map(|l| l.chars().count() as u32)
            .max()
            .unwrap_or(0);
        let (cw, ch) = (GLYPH_W * SCALE, GLYPH_H * SCALE);
        self.shade(
            x,
            y,
            w * cw + 2 * SCALE,
            lines.len() as u32 * ch + 2 * SCALE,
        );
        for (i, line) in lines.iter().enumerate() {
            self.text(x + SCALE, y + SCALE + i as u32 * ch, line, colour);
        }
    }

    /// A line from `a` to `b` (pixel coordinates; clipped to a sane range first).
    pub fn line(&mut self, a: (f32, f32), b: (f32, f32), colour: u32) {
        let lim = 4.0 * (self.width.max(self.height) as f32);
        let (mut a, mut b) = (a, b);
        if !clip(&mut a, &mut b, -lim, lim) {
            return;
        }
        let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as i64;
        for i in 0..=steps {
            let t = i as f32 / steps as f32;
            let x = a.0 + t * (b.0 - a.0);
            let y = a.1 + t * (b.1 - a.1);
            self.put(x.floor() as i64, y.floor() as i64, colour);
        }
    }
}

/// Clips segment `a–b` to the square `[lo, hi]²` (Liang–Barsky); false when nothing is left.
fn clip(a: &mut (f32, f32), b: &mut (f32, f32), lo: f32, hi: f32) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [
        (-dx, a.0 - lo),
        (dx, hi - a.0),
        (-dy, a.1 - lo),
        (dy, hi - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 || !t0.is_finite() || !t1.is_finite() {
        return false;
    }
    let (ax, ay) = *a;
    *a = (ax + t0 * dx, ay + t0 * dy);
    *b = (ax + t1 * dx, ay + t1 * dy);
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_encodes_exactly_as_the_png_writer() {
        for scale in [1.0f32, 2.0, 0.5] {
            let table = SrgbTable::new(scale);
            let mut x = 0.0f32;
            while x < 2.5 {
                assert_eq!(
                    table.encode(x),
                    to_srgb8(x, scale),
                    "x = {x}, scale {scale}"
                );
                x = x * 1.001 + 1e-7;
            }
            for t in table.thresholds {
                if t.is_finite() {
                    let below = f32::from_bits(t.to_bits().saturating_sub(1));
                    assert_eq!(table.encode(t), to_srgb8(t, scale));
                    assert_eq!(table.encode(below), to_srgb8(below, scale));
                }
            }
            for code in 0..=255u8 {
                let x = table.decode(code);
                if x.is_finite() {
                    assert_eq!(table.encode(x), code);
                }
            }
            assert_eq!(table.encode(f32::NAN), 0);
            assert_eq!(table.encode(-1.0), 0);
            assert_eq!(table.encode(f32::INFINITY), to_srgb8(f32::INFINITY, scale));
            // Every bucket's lowest value and the float just below it, against the binary
            // search over the thresholds, by the branch-free count (what these scales use)
            // and by the one-by-one steps of a crowded table.
            assert!(!table.crowded, "scale {scale}");
            let mut stepping = SrgbTable::new(scale);
            stepping.crowded = true;
            for b in 0..table.bucket_code.len() as u32 {
                let lowest = b << BUCKET_SHIFT;
                let highest = lowest | ((1 << BUCKET_SHIFT) - 1);
                for x in [lowest, lowest.saturating_sub(1), lowest | 0x5A5B, highest] {
                    let x = f32::from_bits(x);
                    let want = table.thresholds.partition_point(|&t| t <= x) as u8;
                    assert_eq!(table.encode(x), want, "x = {x}, scale {scale}");
                    assert_eq!(stepping.encode(x), want, "x = {x}, scale {scale}");
                }
            }
            assert_eq!(table.encode(-1.0), 0);
            assert_eq!(table.encode(f32::INFINITY), 255);
        }
    }

    #[test]
    fn text_and_lines_draw_inside_only() {
        let mut px = vec![0u32; 40 * 20];
        let mut c = Canvas {
            pixels: &mut px,
            width: 40,
            height: 20,
        };
        c.text(0, 0, "Hi", 0xFFFFFF);
        c.line((-100.0, 10.0), (1000.0, 10.0), 0x00FF00);
        c.line((5.0, f32::NAN), (5.0, 5.0), 0x00FF00);
        assert!(px.contains(&0xFFFFFF));
        assert!((0..40).all(|x| px[10 * 40 + x] == 0x00FF00));
    }
}
