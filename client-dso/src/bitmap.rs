//! The bitmap baseline: a mip-mapped bitmap cut into tiles of the same
//! contract as the daemon's, so the same batch and filter code reads it and
//! vector and bitmap are compared on equal terms. Level `max_level` of the
//! layout is the given image; each coarser level is the 2 × 2 mean of the
//! next (in linear light, as a texture tool builds a pyramid), stored back as
//! premultiplied sRGB-encoded RGBA8. Nothing finer exists: a lookup that
//! wants more detail reads the finest level magnified.

use std::sync::Arc;

use vtex_proto::tiling::{Layout, LevelSize, TileKey};

use crate::cache::Tile;
use crate::colour::{DECODE, linear_to_srgb};

/// A level's pixels, rows top to bottom, premultiplied sRGB RGBA8.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u64,
    pub height: u64,
    pub rgba: Vec<u8>,
}

/// Why a pyramid could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BitmapError {
    #[error("image is {got:?}, level {level} of the layout is {want:?}")]
    Size {
        level: u32,
        got: (u64, u64),
        want: LevelSize,
    },
    #[error("cannot shrink a {size:?} image by {factors:?}")]
    Shrink {
        size: (u64, u64),
        factors: (u64, u64),
    },
}

/// Every tile of every level of `layout` (whose deepest level is `finest`),
/// keyed with `texture`; returns them with the bytes they hold.
pub fn pyramid_tiles(
    layout: &Layout,
    texture: u64,
    finest: Image,
) -> Result<Vec<Arc<Tile>>, BitmapError> {
    let max = layout.max_level();
    let want = layout.level_size(max);
    if (finest.width, finest.height) != (want.width, want.height)
        || finest.rgba.len() as u64 != want.width * want.height * 4
    {
        return Err(BitmapError::Size {
            level: max,
            got: (finest.width, finest.height),
            want,
        });
    }
    let mut tiles = Vec::new();
    let mut image = finest;
    for level in (0..=max).rev() {
        cut(layout, texture, level, &image, &mut tiles);
        if level > 0 {
            image = halve(&image, layout.level_size(level - 1));
        }
    }
    Ok(tiles)
}

/// The tiles of one level, gutters filled under the layout's wrap modes.
fn cut(layout: &Layout, texture: u64, level: u32, image: &Image, out: &mut Vec<Arc<Tile>>) {
    let (tiles_x, tiles_y) = layout.level_tiles(level);
    for y in 0..tiles_y {
        for x in 0..tiles_x {
            let r = layout.tile_texels(x, y);
            let mut texels = Vec::with_capacity(layout.tile_bytes());
            for j in r.y0..r.y1 {
                for i in r.x0..r.x1 {
                    match layout.wrap_texel(level, i, j) {
                        Some((i, j)) => {
                            let at = ((j * image.width + i) * 4) as usize;
                            texels.extend_from_slice(&image.rgba[at..at + 4]);
                        }
                        None => texels.extend_from_slice(&[0; 4]),
                    }
                }
            }
            out.push(Arc::new(Tile::new(
                TileKey {
                    texture,
                    level,
                    x,
                    y,
                },
                layout.tile_side(),
                texels.into(),
            )));
        }
    }
}

/// The next coarser level: each texel the mean of the (up to) 2 × 2 texels
/// it covers.
fn halve(image: &Image, size: LevelSize) -> Image {
    mean_blocks(image, (size.width, size.height), (2, 2))
}

/// An image `fx` × `fy` times smaller (each a power of two the image's
/// size is a multiple of): each texel the mean of the block it covers, in
/// linear light. Builds a bitmap whose texels are not square on the canvas
/// (8192 × 8192 of a 2:1 map) from a finer rasterisation.
pub fn shrink(image: &Image, fx: u64, fy: u64) -> Result<Image, BitmapError> {
    if fx == 0 || fy == 0 || !image.width.is_multiple_of(fx) || !image.height.is_multiple_of(fy) {
        return Err(BitmapError::Shrink {
            size: (image.width, image.height),
            factors: (fx, fy),
        });
    }
    Ok(mean_blocks(
        image,
        (image.width / fx, image.height / fy),
        (fx, fy),
    ))
}

/// `(w, h)` texels, each the mean of the `fx` × `fy` block of `image` at
/// `(fx·i, fy·j)` (clamped to the image's edge), averaged in linear light.
fn mean_blocks(image: &Image, (w, h): (u64, u64), (fx, fy): (u64, u64)) -> Image {
    let n = (fx * fy) as f64;
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for j in 0..h {
        for i in 0..w {
            let mut sum = [0.0f64; 4];
            for dj in 0..fy {
                for di in 0..fx {
                    let (si, sj) = (
                        (fx * i + di).min(image.width - 1),
                        (fy * j + dj).min(image.height - 1),
                    );
                    let at = ((sj * image.width + si) * 4) as usize;
                    let p = &image.rgba[at..at + 4];
                    let a = p[3] as f64 / 255.0;
                    for k in 0..3 {
                        // Premultiplied linear: decode the unpremultiplied colour.
                        let c = if p[3] == 0 {
                            0.0
                        } else {
                            unpremultiplied_linear(p[k], p[3]) * a
                        };
                        sum[k] += c;
                    }
                    sum[3] += a;
                }
            }
            let a = sum[3] / n;
            let encode = |c: f64| {
                if a <= 0.0 {
                    0
                } else {
                    ((linear_to_srgb((c / n / a).min(1.0)) * a * 255.0).round() as u8)
                        .min((a * 255.0).round() as u8)
                }
            };
            rgba.extend_from_slice(&[
                encode(sum[0]),
                encode(sum[1]),
                encode(sum[2]),
                (a * 255.0).round() as u8,
            ]);
        }
    }
    Image {
        width: w,
        height: h,
        rgba,
    }
}

fn unpremultiplied_linear(c: u8, a: u8) -> f64 {
    if a == 255 {
        DECODE[c as usize] as f64
    } else {
        crate::colour::srgb_to_linear((c as f64 / a as f64).min(1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch;
    use crate::cache::TileCache;
    use crate::client::Texture;
    use crate::filter::{Filter, Settings};
    use vtex_proto::tiling::WrapMode;

    fn layout() -> Layout {
        Layout::new(64.0, 32.0, 16, 2, 2, [WrapMode::Periodic, WrapMode::Clamp]).unwrap()
    }

    #[test]
    fn a_wrong_size_is_refused() {
        let image = Image {
            width: 10,
            height: 10,
            rgba: vec![0; 400],
        };
        assert!(matches!(
            pyramid_tiles(&layout(), 1, image),
            Err(BitmapError::Size { level: 2, .. })
        ));
    }

    #[test]
    fn shrinking_averages_blocks_in_linear_light() {
        // 4 × 2 columns alternating black and white, shrunk 2 × 1: half light.
        let mut rgba = Vec::new();
        for _ in 0..2 {
            for i in 0..4 {
                let v = if i % 2 == 0 { 0 } else { 255 };
                rgba.extend_from_slice(&[v, v, v, 255]);
            }
        }
        let image = Image {
            width: 4,
            height: 2,
            rgba,
        };
        let half = shrink(&image, 2, 1).unwrap();
        assert_eq!((half.width, half.height), (2, 2));
        assert!(half.rgba.chunks(4).all(|p| p == [188, 188, 188, 255]));
        // Shrinking by 1 × 1 changes nothing; 1 × 2 averages equal rows.
        assert_eq!(shrink(&image, 1, 1).unwrap().rgba, image.rgba);
        assert_eq!(shrink(&image, 1, 2).unwrap().rgba, image.rgba[..16]);
        assert!(matches!(
            shrink(&image, 3, 1),
            Err(BitmapError::Shrink { .. })
        ));
        assert!(matches!(
            shrink(&image, 0, 1),
            Err(BitmapError::Shrink { .. })
        ));
    }

    #[test]
    fn levels_are_linear_means_and_filters_read_them() {
        // Level 2 is 64 x 32: columns alternate black and white.
        let layout = layout();
        let size = layout.level_size(2);
        let mut rgba = Vec::new();
        for _ in 0..size.height {
            for i in 0..size.width {
                let v = if i % 2 == 0 { 0 } else { 255 };
                rgba.extend_from_slice(&[v, v, v, 255]);
            }
        }
        let finest = Image {
            width: size.width,
            height: size.height,
            rgba,
        };
        let tiles = pyramid_tiles(&layout, 9, finest).unwrap();
        let count: u64 = (0..=2)
            .map(|l| layout.level_tiles(l).0 * layout.level_tiles(l).1)
            .sum();
        assert_eq!(tiles.len() as u64, count);
        // Level 1 is uniform half light: sRGB code 188 (0.5 linear), not 128.
        let tile = tiles.iter().find(|t| t.key.level == 1).unwrap();
        let centre = ((8 * layout.tile_side() + 8) * 4) as usize;
        assert_eq!(&tile.texels[centre..centre + 4], &[188, 188, 188, 255]);
        // Through the batch: a texel-sized bilinear lookup at level 1 reads it.
        let cache = TileCache::new(1 << 24);
        for t in &tiles {
            cache.insert(Arc::clone(t));
        }
        let texture = Texture::new(9, "bitmap", layout);
        let s = layout.level_size(1);
        let (w, h) = (s.width as f64, s.height as f64);
        let quad = [
            [10.0 / w, 5.0 / h],
            [11.0 / w, 5.0 / h],
            [11.0 / w, 6.0 / h],
            [10.0 / w, 6.0 / h],
        ];
        let mut out = [[0.0; 4]];
        batch::run(
            &texture,
            &Settings::new(Filter::Bilinear),
            &[quad],
            &mut out,
            &cache,
            |_| unreachable!("every tile is cached"),
        )
        .unwrap();
        assert!((out[0][0] - DECODE[188]).abs() < 1e-6, "{:?}", out[0]);
        assert!((DECODE[188] - 0.5).abs() < 0.003);
    }
}
