//! Frames as pictures: shading a lookup into a pixel, PNG files, the
//! side-by-side of the last frame and the contact sheet of the track.

use std::path::Path;

use tiny_skia::{IntSize, Pixmap};
use vtex_client::colour::linear_to_srgb;

/// A frame in linear light, black where the sphere is not.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    rgb: Vec<[f32; 3]>,
}

impl Frame {
    pub fn new(width: u32, height: u32) -> Frame {
        Frame {
            width,
            height,
            rgb: vec![[0.0; 3]; (width * height) as usize],
        }
    }

    /// The pixel shaded by a lookup (linear premultiplied RGBA, over black)
    /// lit by Lambert's factor.
    pub fn shade(&mut self, pixel: u32, value: [f32; 4], lambert: f32) {
        if let Some(p) = self.rgb.get_mut(pixel as usize) {
            *p = [value[0] * lambert, value[1] * lambert, value[2] * lambert];
        }
    }

    /// sRGB-encoded RGBA8, opaque.
    pub fn to_pixmap(&self) -> Pixmap {
        let mut data = Vec::with_capacity(self.rgb.len() * 4);
        for p in &self.rgb {
            for c in p {
                data.push((linear_to_srgb(c.clamp(0.0, 1.0) as f64) * 255.0).round() as u8);
            }
            data.push(255);
        }
        let size = IntSize::from_wh(self.width, self.height)
            .unwrap_or_else(|| IntSize::from_wh(1, 1).expect("a 1 × 1 size is valid"));
        Pixmap::from_vec(data, size).unwrap_or_else(|| Pixmap::new(1, 1).expect("1 × 1"))
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        self.to_pixmap()
            .save_png(path)
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Pictures side by side (equal heights), separated by `gap` black pixels.
pub fn side_by_side(pictures: &[Pixmap], gap: u32) -> Option<Pixmap> {
    stack(pictures, gap, Axis::Across)
}

/// Rows of pictures, each row side by side, rows stacked with `gap` between.
pub fn sheet(rows: &[Vec<Pixmap>], gap: u32) -> Option<Pixmap> {
    let rows: Vec<Pixmap> = rows.iter().filter_map(|r| side_by_side(r, gap)).collect();
    stack(&rows, gap, Axis::Down)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Axis {
    Across,
    Down,
}

/// Pictures one after another along `axis`, `gap` black pixels apart, on a
/// black sheet as deep as the deepest.
fn stack(pictures: &[Pixmap], gap: u32, axis: Axis) -> Option<Pixmap> {
    type Side = fn(&Pixmap) -> u32;
    let (along, across): (Side, Side) = match axis {
        Axis::Across => (Pixmap::width, Pixmap::height),
        Axis::Down => (Pixmap::height, Pixmap::width),
    };
    let depth = pictures.iter().map(across).max()?;
    let length =
        pictures.iter().map(along).sum::<u32>() + gap * (pictures.len() as u32).saturating_sub(1);
    let mut out = match axis {
        Axis::Across => Pixmap::new(length, depth)?,
        Axis::Down => Pixmap::new(depth, length)?,
    };
    out.fill(tiny_skia::Color::BLACK);
    let mut at = 0;
    for p in pictures {
        let (x, y) = match axis {
            Axis::Across => (at, 0),
            Axis::Down => (0, at),
        };
        out.draw_pixmap(
            x as i32,
            y as i32,
            p.as_ref(),
            &tiny_skia::PixmapPaint::default(),
            tiny_skia::Transform::identity(),
            None,
        );
        at += along(p) + gap;
    }
    Some(out)
}

/// A picture `factor` times smaller (box mean of the encoded values: a
/// thumbnail, not a measurement).
pub fn thumbnail(p: &Pixmap, factor: u32) -> Option<Pixmap> {
    let factor = factor.max(1);
    let (w, h) = ((p.width() / factor).max(1), (p.height() / factor).max(1));
    let mut out = Pixmap::new(w, h)?;
    let src = p.data();
    let data = out.data_mut();
    for j in 0..h {
        for i in 0..w {
            let mut sum = [0u32; 4];
            let mut n = 0;
            for dj in 0..factor {
                for di in 0..factor {
                    let (x, y) = (i * factor + di, j * factor + dj);
                    if x < p.width() && y < p.height() {
                        let at = ((y * p.width() + x) * 4) as usize;
                        for k in 0..4 {
                            sum[k] += src[at + k] as u32;
                        }
                        n += 1;
                    }
                }
            }
            let at = ((j * w + i) * 4) as usize;
            for k in 0..4 {
                data[at + k] = (sum[k] / n.max(1)) as u8;
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(w: u32, h: u32, v: u8) -> Pixmap {
        let mut p = Pixmap::new(w, h).unwrap();
        p.fill(tiny_skia::Color::from_rgba8(v, v, v, 255));
        p
    }

    #[test]
    fn a_sheet_places_each_picture_after_the_last_with_gaps() {
        let rows = vec![
            vec![filled(3, 2, 10), filled(2, 4, 20)],
            vec![filled(4, 1, 30)],
        ];
        let sheet = sheet(&rows, 1).unwrap();
        // Row 1 is 3 + 1 + 2 wide and 4 deep; row 2 is 4 x 1, one gap below.
        assert_eq!((sheet.width(), sheet.height()), (6, 6));
        let at = |x: u32, y: u32| sheet.pixel(x, y).unwrap().red();
        assert_eq!(at(0, 0), 10);
        assert_eq!(at(2, 1), 10);
        assert_eq!(at(0, 2), 0, "below the shorter picture: black");
        assert_eq!(at(3, 0), 0, "the gap");
        assert_eq!(at(4, 3), 20);
        assert_eq!(at(0, 4), 0, "the gap between rows");
        assert_eq!(at(3, 5), 30);
        assert_eq!(at(4, 5), 0, "right of the narrower row");
    }
}
