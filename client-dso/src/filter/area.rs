//! The box filter: the mean of the texels over the quad's area, each texel a
//! constant unit square. The quad's parallelogram is cut into `probes` slices
//! along the major axis; each slice's exact coverage of the texel grid is
//! computed and the covered texels are summed with those weights. The level
//! is [`EXTRA_LEVELS`] finer than the footprint's (fewer for lookups with
//! more than 16 probes, which bounds the texels covered near 4096), where
//! slices are 8 to 16 texels across.

use super::coverage::Grid;
use super::{Scratch, texels};
use crate::colour::decode;
use crate::footprint::{Footprint, cross, length};
use crate::pyramid::Pyramid;
use crate::source::{self, TileSource, Window};
use vtex_proto::tiling::{Layout, TexelRect};

/// Width below which a quad counts as degenerate (a segment or a point) and
/// is given this width in texels, so that it still has an area to average.
const MIN_WIDTH: f64 = 1.0 / 256.0;
/// Largest slice raster (cells); beyond it a slice is supersampled. Only
/// quads larger than level 0 or sheared almost flat get there.
const MAX_CELLS: usize = 4096;
/// Samples per side when a slice is supersampled.
const SUPERSAMPLE: usize = 8;

/// Levels finer than the footprint's (where the widened minor axis spans one
/// to two texels) that the box reads: there it spans 8 to 16, and the mean
/// of texel means over the quad is close to the mean of the picture (at one
/// texel across, an edge inside a texel is smeared over all of it).
pub const EXTRA_LEVELS: u32 = 3;
/// Texels (about) one lookup may cover: each extra level quadruples them, so
/// lookups with many probes read fewer extra levels.
const MAX_COVERED: u32 = 4096;

/// The footprint at the level the box reads (never past the deepest).
pub(super) fn own_level(fp: &Footprint, layout: &Pyramid) -> Footprint {
    // Slices cover about 4 texels each at the footprint's level.
    let mut extra = 0;
    while extra < EXTRA_LEVELS && (fp.probes.max(1) * 4) << (2 * (extra + 1)) <= MAX_COVERED {
        extra += 1;
    }
    Footprint {
        level: fp.level.saturating_add(extra).min(layout.max_level()),
        ..*fp
    }
}

/// One slice in texel coordinates of the footprint's level.
struct Slice {
    /// Corners relative to `origin`.
    verts: [[f64; 2]; 4],
    origin: (i64, i64),
    /// Columns and rows of covered cells.
    cols: usize,
    rows: usize,
}

impl Slice {
    fn rect(&self) -> TexelRect {
        TexelRect {
            x0: self.origin.0,
            y0: self.origin.1,
            x1: self.origin.0.saturating_add(self.cols as i64),
            y1: self.origin.1.saturating_add(self.rows as i64),
        }
    }

    fn exact(&self) -> bool {
        (self.cols + 2).saturating_mul(self.rows) <= MAX_CELLS
    }

    /// Supersample positions (texel coordinates, absolute) of a large slice.
    fn samples(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        let [p0, p1, _, p3] = self.verts;
        let (ea, eb) = (
            [p1[0] - p0[0], p1[1] - p0[1]],
            [p3[0] - p0[0], p3[1] - p0[1]],
        );
        (0..SUPERSAMPLE * SUPERSAMPLE).map(move |k| {
            let s = ((k % SUPERSAMPLE) as f64 + 0.5) / SUPERSAMPLE as f64;
            let t = ((k / SUPERSAMPLE) as f64 + 0.5) / SUPERSAMPLE as f64;
            let x = p0[0] + s * ea[0] + t * eb[0];
            let y = p0[1] + s * ea[1] + t * eb[1];
            (
                Layout::texel_index(x).saturating_add(self.origin.0),
                Layout::texel_index(y).saturating_add(self.origin.1),
            )
        })
    }
}

/// The slices of a footprint.
fn slices(fp: &Footprint, layout: &Pyramid) -> impl Iterator<Item = Slice> {
    let c = texels(layout, fp.level, fp.center);
    let mut a = texels(layout, fp.level, fp.major);
    let mut b = texels(layout, fp.level, fp.minor);
    if length(a) < MIN_WIDTH {
        a = [MIN_WIDTH, 0.0];
    }
    let width = cross(a, b) / length(a);
    if width.abs() < MIN_WIDTH {
        // Push the minor axis out across the major one.
        let n = [-a[1] / length(a), a[0] / length(a)];
        let push = MIN_WIDTH - width.abs();
        let sign = if width < 0.0 { -1.0 } else { 1.0 };
        b = [b[0] + sign * push * n[0], b[1] + sign * push * n[1]];
    }
    let probes = fp.probes.max(1);
    let step = [a[0] / probes as f64, a[1] / probes as f64];
    (0..probes).map(move |k| {
        let t = (k as f64 + 0.5) / probes as f64 - 0.5;
        let centre = [c[0] + a[0] * t, c[1] + a[1] * t];
        let corner = |s: f64, r: f64| {
            [
                centre[0] + 0.5 * (s * step[0] + r * b[0]),
                centre[1] + 0.5 * (s * step[1] + r * b[1]),
            ]
        };
        let abs = [
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ];
        let (min_x, max_x) = min_max(abs.iter().map(|p| p[0]));
        let (min_y, max_y) = min_max(abs.iter().map(|p| p[1]));
        let origin = (Layout::texel_index(min_x), Layout::texel_index(min_y));
        let (fx, fy) = (origin.0 as f64, origin.1 as f64);
        let verts = abs.map(|p| [p[0] - fx, p[1] - fy]);
        let span = |hi: f64, lo: f64| ((hi - lo).ceil().max(1.0)).min(u32::MAX as f64) as usize;
        Slice {
            verts,
            origin,
            cols: span(max_x, fx),
            rows: span(max_y, fy),
        }
    })
}

fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

pub(super) fn touch(fp: &Footprint, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
    for slice in slices(fp, layout) {
        if slice.exact() {
            source::touch(layout, fp.level, slice.rect(), f);
        } else {
            for (i, j) in slice.samples() {
                source::touch(layout, fp.level, unit(i, j), f);
            }
        }
    }
}

fn unit(i: i64, j: i64) -> TexelRect {
    TexelRect {
        x0: i,
        y0: j,
        x1: i.saturating_add(1),
        y1: j.saturating_add(1),
    }
}

// Not inlined: inlined into the batch's loop, its loops compile worse
// (9,088 → 9,799 instructions a lookup under callgrind).
#[inline(never)]
pub(super) fn eval<S: TileSource + ?Sized>(
    fp: &Footprint,
    layout: &Pyramid,
    src: &S,
    scratch: &mut Scratch,
) -> [f32; 4] {
    let mut sum = [0.0f64; 4];
    let mut total = 0.0f64;
    for slice in slices(fp, layout) {
        if slice.exact() {
            let window = Window::new(layout, fp.level, slice.rect(), src);
            let mut grid = Grid::new(&mut scratch.coverage, slice.cols + 2, slice.rows);
            grid.polygon(&slice.verts);
            for j in 0..slice.rows {
                let y = slice.origin.1 + j as i64;
                let deposits = &grid.deposits(j)[..slice.cols];
                // The row in f32 (at most a few thousand cells), in registers.
                let (mut row_sum, mut row_total) = ([0.0f32; 4], 0.0f32);
                let mut covered = 0.0f64;
                // Cells outside the polygon weigh 0 and add nothing: no
                // branch per cell.
                let mut add = |deposit: f64, p: [u8; 4]| {
                    covered += deposit;
                    let w = covered.abs() as f32;
                    let p = decode(p);
                    for k in 0..4 {
                        row_sum[k] += w * p[k];
                    }
                    row_total += w;
                };
                match window.row(slice.origin.0, y, slice.cols) {
                    Some(pixels) => {
                        for (&d, &p) in deposits.iter().zip(pixels.as_chunks::<4>().0) {
                            add(d, p);
                        }
                    }
                    None => {
                        for (i, &d) in deposits.iter().enumerate() {
                            add(d, window.texel(slice.origin.0 + i as i64, y));
                        }
                    }
                }
                for k in 0..4 {
                    sum[k] += row_sum[k] as f64;
                }
                total += row_total as f64;
            }
        } else {
            // Each sample stands for an equal share of the slice's area.
            let share = cross(
                [
                    slice.verts[1][0] - slice.verts[0][0],
                    slice.verts[1][1] - slice.verts[0][1],
                ],
                [
                    slice.verts[3][0] - slice.verts[0][0],
                    slice.verts[3][1] - slice.verts[0][1],
                ],
            )
            .abs()
                / (SUPERSAMPLE * SUPERSAMPLE) as f64;
            for (i, j) in slice.samples() {
                let p = decode(Window::new(layout, fp.level, unit(i, j), src).texel(i, j));
                for k in 0..4 {
                    sum[k] += share * p[k] as f64;
                }
                total += share;
            }
        }
    }
    if !total.is_finite() || total <= 0.0 {
        return [0.0; 4];
    }
    let scale = 1.0 / total;
    // NaN (from an overflowing share) must not survive the clamp.
    sum.map(|s| {
        let v = (s * scale) as f32;
        if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
    })
}
