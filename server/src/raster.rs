//! The rasteriser: one tile of one level, as premultiplied RGBA8.
//!
//! Level `L` maps the SVG canvas onto its `W × H` texels; the tile's pixels
//! cover the texels `[x·T−g, (x+1)·T+g) × [y·T−g, (y+1)·T+g)`. A pixel whose
//! texel lies outside the level shows the texel that the wrap modes give, so a
//! tile is assembled from the source windows it needs (at most two per axis,
//! where a periodic axis crosses its seam), each rendered once, and its pixels
//! gathered from them. Clamped pixels copy the edge texel; black ones stay
//! transparent.
//!
//! Each window is drawn from the texture's [`Scene`](crate::scene::Scene):
//! only the geometry near it, clipped and moved to window-local coordinates
//! in f64 (see [`draw`](crate::draw)). [`Renderer::Resvg`] renders the whole
//! tree with a transform instead; it is the reference at low levels, where it
//! is exact, and the baseline of the benchmarks.

use std::ops::Range;

use tiny_skia::{Pixmap, Transform};
use vtex_proto::colour;
use vtex_proto::tiling::{Layout, LevelSize};

use crate::draw::{self, LevelScale};
use crate::geom;
use crate::store::Texture;

/// Bumped whenever the pixels for the same input change: part of every texture id.
pub const RASTER_VERSION: u32 = 3;

/// Texels rendered around every window and thrown away: clipping disturbs the
/// pixels next to a pixmap's edge, and those must not reach a tile.
pub const RENDER_MARGIN: i64 = 8;

/// How a window of texels is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Renderer {
    /// The scene: only what touches the window, in f64 tile-local geometry.
    Scene,
    /// resvg on the whole tree with a transform.
    Resvg,
}

/// Why a tile could not be rasterised.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RasterError {
    #[error("tile ({level}, {x}, {y}) is outside the texture's levels")]
    OutOfRange { level: u32, x: u64, y: u64 },
    #[error("cannot allocate a {0}x{1} pixmap")]
    Allocation(u32, u32),
}

/// Rasterises tile `(x, y)` of `level`: `side² · 4` bytes, rows top to bottom
/// (supersampled as the texture's store was configured).
pub fn rasterise_tile(
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
) -> Result<Vec<u8>, RasterError> {
    rasterise_tile_with(Renderer::Scene, texture, level, x, y)
}

/// [`rasterise_tile`] with a chosen renderer.
pub fn rasterise_tile_with(
    renderer: Renderer,
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
) -> Result<Vec<u8>, RasterError> {
    rasterise(renderer, texture, level, x, y).map(|(tile, _)| tile)
}

/// [`rasterise_tile`] anti-aliased in linear light: the tile's texels are
/// rendered `2^factor_log2` times finer on each axis and each texel is the
/// mean of its sub-texels in linear light (tiny-skia blends anti-aliased
/// edges in sRGB, which darkens detail finer than a texel). Costs about
/// `4^factor_log2` times the plain tile.
pub fn rasterise_tile_supersampled(
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
    factor_log2: u32,
) -> Result<Vec<u8>, RasterError> {
    rasterise_at(Renderer::Scene, texture, level, x, y, factor_log2).map(|(tile, _)| tile)
}

/// [`rasterise_tile`], and how many parts of the tile resvg drew (exact at
/// moderate levels only), for the daemon's counters.
pub fn rasterise_tile_counting_fallbacks(
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
) -> Result<(Vec<u8>, usize), RasterError> {
    rasterise(Renderer::Scene, texture, level, x, y)
}

fn rasterise(
    renderer: Renderer,
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
) -> Result<(Vec<u8>, usize), RasterError> {
    let factor_log2 = match renderer {
        Renderer::Scene => texture.supersample,
        Renderer::Resvg => 0,
    };
    rasterise_at(renderer, texture, level, x, y, factor_log2)
}

/// Largest supersampling: 16 × 16 sub-texels.
pub const MAX_SUPERSAMPLE_LOG2: u32 = 4;

fn rasterise_at(
    renderer: Renderer,
    texture: &Texture,
    level: u32,
    x: u64,
    y: u64,
    factor_log2: u32,
) -> Result<(Vec<u8>, usize), RasterError> {
    let layout = &texture.layout;
    if !layout.contains(&vtex_proto::tiling::TileKey {
        texture: texture.id,
        level,
        x,
        y,
    }) {
        return Err(RasterError::OutOfRange { level, x, y });
    }
    let size = layout.level_size(level);
    let side = layout.tile_side();
    let (ox, oy) = layout.tile_origin(x, y);
    let [wrap_u, wrap_v] = layout.wrap();
    let columns: Vec<Option<u64>> = (0..side as i64)
        .map(|i| wrap_u.texel(ox + i, size.width))
        .collect();
    let rows: Vec<Option<u64>> = (0..side as i64)
        .map(|j| wrap_v.texel(oy + j, size.height))
        .collect();

    let mut tile = vec![0u8; side as usize * side as usize * 4];
    let mut fallbacks = 0;
    for window_y in source_windows(&rows) {
        for window_x in source_windows(&columns) {
            if factor_log2 == 0 {
                let window = render_window(renderer, texture, size, &window_x, &window_y)?;
                fallbacks += window.fallbacks;
                gather(
                    &mut tile, side, &window, &window_x, &window_y, &columns, &rows,
                );
            } else {
                let k = 1u64 << factor_log2.min(MAX_SUPERSAMPLE_LOG2);
                let fine = LevelSize {
                    width: size.width * k,
                    height: size.height * k,
                };
                let scaled = |r: &Range<u64>| r.start * k..r.end * k;
                let window = render_window(
                    renderer,
                    texture,
                    fine,
                    &scaled(&window_x),
                    &scaled(&window_y),
                )?;
                fallbacks += window.fallbacks;
                gather_downsampled(
                    &mut tile, side, &window, k, &window_x, &window_y, &columns, &rows,
                );
            }
        }
    }
    Ok((tile, fallbacks))
}

/// The rendering of a grid-aligned rectangle of texels that holds a window.
struct Window {
    pixmap: Pixmap,
    /// Level texel of the pixmap's first pixel.
    origin: (i64, i64),
    /// Parts drawn by resvg.
    fallbacks: usize,
}

/// Renders the texels `xs × ys` of a level, with a margin around them.
fn render_window(
    renderer: Renderer,
    texture: &Texture,
    size: LevelSize,
    xs: &Range<u64>,
    ys: &Range<u64>,
) -> Result<Window, RasterError> {
    let scale = (
        size.width as f64 / texture.layout.width(),
        size.height as f64 / texture.layout.height(),
    );
    let whole_level = *xs == (0..size.width) && *ys == (0..size.height);
    let (x0, y0, x1, y1) = geom::grid_window(
        xs.start as i64,
        ys.start as i64,
        xs.end as i64,
        ys.end as i64,
        RENDER_MARGIN,
    );
    let (w, h) = ((x1 - x0) as u32, (y1 - y0) as u32);
    let mut pixmap = Pixmap::new(w, h).ok_or(RasterError::Allocation(w, h))?;
    let fallbacks = match renderer {
        Renderer::Scene => {
            let window = geom::Rect {
                x0: x0 as f64,
                y0: y0 as f64,
                x1: x1 as f64,
                y1: y1 as f64,
            };
            draw::draw_window(
                &texture.scene,
                LevelScale {
                    sx: scale.0,
                    sy: scale.1,
                    single_window: whole_level,
                },
                window,
                &mut pixmap.as_mut(),
            )
            .fallbacks
        }
        Renderer::Resvg => {
            let transform = Transform::from_row(
                scale.0 as f32,
                0.0,
                0.0,
                scale.1 as f32,
                -(x0 as f64) as f32,
                -(y0 as f64) as f32,
            );
            resvg::render(&texture.tree, transform, &mut pixmap.as_mut());
            0
        }
    };
    Ok(Window {
        pixmap,
        origin: (x0, y0),
        fallbacks,
    })
}

/// Copies into the tile every pixel whose source texel the window holds.
fn gather(
    tile: &mut [u8],
    side: u32,
    window: &Window,
    xs: &Range<u64>,
    ys: &Range<u64>,
    columns: &[Option<u64>],
    rows: &[Option<u64>],
) {
    let data = window.pixmap.data();
    let stride = window.pixmap.width() as usize * 4;
    let (ox, oy) = window.origin;
    for (j, row) in rows.iter().enumerate() {
        let Some(sy) = row.filter(|sy| ys.contains(sy)) else {
            continue;
        };
        let src_row = &data[(sy as i64 - oy) as usize * stride..][..stride];
        let dst_row = &mut tile[j * side as usize * 4..][..side as usize * 4];
        for (i, column) in columns.iter().enumerate() {
            let Some(sx) = column.filter(|sx| xs.contains(sx)) else {
                continue;
            };
            let s = (sx as i64 - ox) as usize * 4;
            dst_row[i * 4..i * 4 + 4].copy_from_slice(&src_row[s..s + 4]);
        }
    }
}

/// As [`gather`] from a window `k` times finer: each pixel the mean of its
/// `k × k` sub-texels, in linear light (premultiplied).
#[allow(clippy::too_many_arguments)]
fn gather_downsampled(
    tile: &mut [u8],
    side: u32,
    window: &Window,
    k: u64,
    xs: &Range<u64>,
    ys: &Range<u64>,
    columns: &[Option<u64>],
    rows: &[Option<u64>],
) {
    let data = window.pixmap.data();
    let stride = window.pixmap.width() as usize * 4;
    let (ox, oy) = window.origin;
    let share = 1.0 / (k * k) as f32;
    for (j, row) in rows.iter().enumerate() {
        let Some(sy) = row.filter(|sy| ys.contains(sy)) else {
            continue;
        };
        let dst_row = &mut tile[j * side as usize * 4..][..side as usize * 4];
        for (i, column) in columns.iter().enumerate() {
            let Some(sx) = column.filter(|sx| xs.contains(sx)) else {
                continue;
            };
            let mut sum = [0.0f32; 4];
            for b in 0..k {
                let fy = (sy * k + b) as i64 - oy;
                let src_row = &data[fy as usize * stride..][..stride];
                for a in 0..k {
                    let fx = ((sx * k + a) as i64 - ox) as usize * 4;
                    let p = colour::decode([
                        src_row[fx],
                        src_row[fx + 1],
                        src_row[fx + 2],
                        src_row[fx + 3],
                    ]);
                    for c in 0..4 {
                        sum[c] += p[c];
                    }
                }
            }
            let alpha = sum[3] * share;
            let code = |c: f32| {
                if alpha > 0.0 {
                    let unpremultiplied = (c * share / alpha).min(1.0);
                    ((colour::encode_u8(unpremultiplied) as f32 * alpha).round() as u8)
                        .min((alpha * 255.0).round() as u8)
                } else {
                    0
                }
            };
            dst_row[i * 4..i * 4 + 4].copy_from_slice(&[
                code(sum[0]),
                code(sum[1]),
                code(sum[2]),
                (alpha * 255.0).round() as u8,
            ]);
        }
    }
}

/// The source texel ranges a tile axis needs, merged: one range unless a
/// periodic axis crosses its seam.
fn source_windows(sources: &[Option<u64>]) -> Vec<Range<u64>> {
    let mut ranges: Vec<Range<u64>> = Vec::new();
    for &s in sources.iter().flatten() {
        match ranges.iter_mut().find(|r| r.start <= s + 1 && s <= r.end) {
            Some(r) => {
                r.start = r.start.min(s);
                r.end = r.end.max(s + 1);
            }
            None => ranges.push(s..s + 1),
        }
    }
    ranges.sort_by_key(|r| r.start);
    // Ranges grown from both ends may now touch.
    let mut merged: Vec<Range<u64>> = Vec::with_capacity(ranges.len());
    for r in ranges {
        match merged.last_mut() {
            Some(last) if r.start <= last.end => last.end = last.end.max(r.end),
            _ => merged.push(r),
        }
    }
    merged
}

/// Renders the texels `[x0, x0+w) × [y0, y0+h)` of a level as one pixmap,
/// with no wrapping: the reference that stitched tiles are compared against.
pub fn render_region(
    renderer: Renderer,
    texture: &Texture,
    level: u32,
    (x0, y0): (u64, u64),
    (w, h): (u32, u32),
) -> Result<Pixmap, RasterError> {
    let layout: &Layout = &texture.layout;
    let size = layout.level_size(level);
    let window = render_window(
        renderer,
        texture,
        size,
        &(x0..x0 + w as u64),
        &(y0..y0 + h as u64),
    )?;
    let (ox, oy) = window.origin;
    let rect =
        tiny_skia::IntRect::from_xywh((x0 as i64 - ox) as i32, (y0 as i64 - oy) as i32, w, h)
            .ok_or(RasterError::Allocation(w, h))?;
    window
        .pixmap
        .clone_rect(rect)
        .ok_or(RasterError::Allocation(w, h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtex_proto::tiling::WrapMode;

    #[test]
    fn windows_merge_and_split_at_the_seam() {
        let wrap = |origin: i64, n: u64, mode: WrapMode| -> Vec<Option<u64>> {
            (0..264).map(|i| mode.texel(origin + i, n)).collect()
        };
        assert_eq!(
            source_windows(&wrap(252, 1024, WrapMode::Periodic)),
            vec![252..516]
        );
        assert_eq!(
            source_windows(&wrap(-4, 1024, WrapMode::Periodic)),
            vec![0..260, 1020..1024]
        );
        // A level narrower than the tile: every texel, once.
        assert_eq!(
            source_windows(&wrap(-4, 256, WrapMode::Periodic)),
            vec![0..256]
        );
        assert_eq!(
            source_windows(&wrap(-4, 128, WrapMode::Clamp)),
            vec![0..128]
        );
        assert_eq!(
            source_windows(&wrap(-4, 128, WrapMode::Black)),
            vec![0..128]
        );
        assert_eq!(source_windows(&[None, None]), Vec::<Range<u64>>::new());
    }
}
