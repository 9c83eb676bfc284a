//! Drawing on an RGB8 image: lines, boxes, crosses, circles, arrows and text.
//!
//! Text is `font8x8`'s public-domain 8x8 bitmap font (plain arrays, no font file, no
//! rasterizer). The shapes are drawn here rather than with `imageproc`: its text drawing needs
//! `ab_glyph` and a TrueType font file, and the crate pulls its own `nalgebra`, `rand`,
//! `num` and `itertools` versions into the build for what is, for an overlay, four shapes
//! of a few lines each.
//!
//! Coordinates are pixels with pixel centres at integers (the convention of the frame
//! directory's boxes and of `CameraIntrinsics::project`); anything outside the image is
//! clipped, so callers may pass off-image points.

pub type Rgb = [u8; 3];

/// Width and height of one glyph at scale 1.
pub const GLYPH_PX: i64 = 8;

/// An RGB8 image being drawn on.
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    /// Packed RGB rows, `3 * width * height` bytes.
    pub rgb: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32, rgb: Vec<u8>) -> Self {
        debug_assert_eq!(rgb.len(), 3 * width as usize * height as usize);
        Self { width, height, rgb }
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb[i..i + 3].copy_from_slice(&c);
    }

    /// A `thickness_px` square centred on (x, y).
    fn dot(&mut self, x: i64, y: i64, c: Rgb, thickness_px: u32) {
        let t = i64::from(thickness_px.max(1));
        let lo = -(t - 1) / 2;
        for dy in lo..lo + t {
            for dx in lo..lo + t {
                self.put(x + dx, y + dy, c);
            }
        }
    }

    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        for y in y0.max(0)..=y1.min(h - 1) {
            for x in x0.max(0)..=x1.min(w - 1) {
                self.put(x, y, c);
            }
        }
    }

    /// A straight line (Bresenham), clipped to the image first so that a far-off endpoint
    /// costs nothing.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], c: Rgb, thickness_px: u32) {
        let margin = f64::from(thickness_px);
        let bounds = [
            -margin,
            -margin,
            f64::from(self.width) + margin,
            f64::from(self.height) + margin,
        ];
        let Some((a, b)) = clip(a, b, bounds) else {
            return;
        };
        let (mut x, mut y) = (a[0].round() as i64, a[1].round() as i64);
        let (x1, y1) = (b[0].round() as i64, b[1].round() as i64);
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = ((x1 - x).signum(), (y1 - y).signum());
        let mut err = dx + dy;
        loop {
            self.dot(x, y, c, thickness_px);
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// The outline of the xyxy box `b`.
    pub fn rect(&mut self, b: [f32; 4], c: Rgb, thickness_px: u32) {
        let [x0, y0, x1, y1] = b.map(f64::from);
        self.line([x0, y0], [x1, y0], c, thickness_px);
        self.line([x1, y0], [x1, y1], c, thickness_px);
        self.line([x1, y1], [x0, y1], c, thickness_px);
        self.line([x0, y1], [x0, y0], c, thickness_px);
    }

    /// An upright cross of half-size `r_px`.
    pub fn cross(&mut self, p: [f64; 2], r_px: f64, c: Rgb, thickness_px: u32) {
        self.line([p[0] - r_px, p[1]], [p[0] + r_px, p[1]], c, thickness_px);
        self.line([p[0], p[1] - r_px], [p[0], p[1] + r_px], c, thickness_px);
    }

    /// A circle outline of radius `r_px`, as a 32-sided polygon (smooth enough at overlay
    /// sizes).
    pub fn circle(&mut self, p: [f64; 2], r_px: f64, c: Rgb, thickness_px: u32) {
        const SIDES: usize = 32;
        let at = |i: usize| {
            let a = i as f64 * std::f64::consts::TAU / SIDES as f64;
            [p[0] + r_px * a.cos(), p[1] + r_px * a.sin()]
        };
        for i in 0..SIDES {
            self.line(at(i), at(i + 1), c, thickness_px);
        }
    }

    /// A line from `a` to `b` with a head at `b`.
    pub fn arrow(&mut self, a: [f64; 2], b: [f64; 2], c: Rgb, thickness_px: u32) {
        const HEAD_PX: f64 = 9.0;
        const HEAD_HALF_ANGLE_RAD: f64 = 0.45;
        self.line(a, b, c, thickness_px);
        let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
        let len = dx.hypot(dy);
        if len < 1.0 {
            return;
        }
        let back = dy.atan2(dx);
        for s in [-1.0, 1.0] {
            let t = back + s * HEAD_HALF_ANGLE_RAD;
            let head = [b[0] + HEAD_PX * t.cos(), b[1] + HEAD_PX * t.sin()];
            self.line(b, head, c, thickness_px);
        }
    }

    /// `s` with its top-left corner at (x, y), on a filled background when `bg` is given
    /// (legible on any image). Characters outside printable ASCII draw as `?`. Returns the
    /// width drawn, pixels.
    pub fn text(&mut self, x: i64, y: i64, s: &str, fg: Rgb, bg: Option<Rgb>) -> i64 {
        let n = s.chars().count() as i64;
        if let Some(bg) = bg {
            self.fill_rect(x - 1, y - 1, x + n * GLYPH_PX, y + GLYPH_PX, bg);
        }
        for (i, ch) in s.chars().enumerate() {
            let code = if ch.is_ascii_graphic() || ch == ' ' {
                ch as usize
            } else {
                '?' as usize
            };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            let gx = x + i as i64 * GLYPH_PX;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    // Bit 0 is the leftmost pixel.
                    if bits & (1 << col) != 0 {
                        self.put(gx + col, y + row as i64, fg);
                    }
                }
            }
        }
        n * GLYPH_PX
    }
}

/// Splits `s` into lines of at most `max_chars` characters, at spaces where it can.
pub fn wrap(s: &str, max_chars: usize) -> Vec<String> {
    let max_chars = max_chars.max(1);
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in s.split(' ') {
        let mut word: String = word.to_owned();
        loop {
            let len = line.chars().count();
            let need = word.chars().count() + usize::from(len > 0);
            if len + need <= max_chars {
                if len > 0 {
                    line.push(' ');
                }
                line.push_str(&word);
                break;
            }
            if len > 0 {
                lines.push(std::mem::take(&mut line));
                continue;
            }
            // A word longer than a line: cut it.
            let head: String = word.chars().take(max_chars).collect();
            word = word.chars().skip(max_chars).collect();
            lines.push(head);
            if word.is_empty() {
                break;
            }
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Liang-Barsky: the part of segment `a`-`b` inside `[x0, y0, x1, y1]`, if any.
fn clip(a: [f64; 2], b: [f64; 2], [x0, y0, x1, y1]: [f64; 4]) -> Option<([f64; 2], [f64; 2])> {
    if !(a.iter().chain(&b).all(|v| v.is_finite())) {
        return None;
    }
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a[0] - x0),
        (dx, x1 - a[0]),
        (-dy, a[1] - y0),
        (dy, y1 - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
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
    (t0 <= t1).then(|| {
        (
            [a[0] + t0 * dx, a[1] + t0 * dy],
            [a[0] + t1 * dx, a[1] + t1 * dy],
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blank() -> Canvas {
        Canvas::new(20, 10, vec![0; 20 * 10 * 3])
    }

    fn lit(c: &Canvas) -> usize {
        c.rgb.chunks(3).filter(|p| p != &[0, 0, 0]).count()
    }

    #[test]
    fn line_is_clipped_and_far_endpoints_are_cheap() {
        let mut c = blank();
        c.line([-1e12, 5.0], [1e12, 5.0], [255, 0, 0], 1);
        assert_eq!(lit(&c), 20);
        let mut c = blank();
        c.line([-50.0, -50.0], [-10.0, -10.0], [255, 0, 0], 1);
        assert_eq!(lit(&c), 0);
        c.line([f64::NAN, 0.0], [5.0, 5.0], [255, 0, 0], 1);
        assert_eq!(lit(&c), 0);
    }

    #[test]
    fn text_draws_glyphs_and_a_background() {
        let mut c = blank();
        assert_eq!(c.text(1, 1, "A", [255, 255, 255], None), 8);
        let white = c.rgb.chunks(3).filter(|p| p == &[255, 255, 255]).count();
        // 'A' in font8x8 has 22 pixels set.
        assert!(white > 10 && white < 40, "{white}");
        let mut c = blank();
        c.text(0, 0, " ", [255, 255, 255], Some([1, 2, 3]));
        assert!(c.rgb.chunks(3).any(|p| p == [1, 2, 3]));
    }

    #[test]
    fn wrap_breaks_at_spaces_and_cuts_long_words() {
        assert_eq!(wrap("ab cd ef", 5), vec!["ab cd", "ef"]);
        assert_eq!(wrap("abcdefg", 3), vec!["abc", "def", "g"]);
        assert_eq!(wrap("", 3), Vec::<String>::new());
    }
}
