//! The box filter: the mean of the texels over the quad's area, each texel a
//! constant unit square, weighted by the area of it the quad covers. The
//! level is [`EXTRA_LEVELS`] finer than the footprint's (fewer for lookups
//! with more than 4 probes, which bounds the texels covered near
//! [`MAX_COVERED`]), where the minor axis is 8 to 16 texels across.
//!
//! Two ways give the same sum (up to rounding; the tests hold them to each
//! other): from the tiles' row integrals (see [`super::integral`]), which
//! costs per row the quad spans, where the source has them (past a clamped
//! edge the row walk repeats the edge texels, past a black one the quad is
//! cut to the level, across a periodic seam it is summed in each period);
//! otherwise (a quad too large) by slices: the
//! parallelogram is cut into `probes` slices along the major axis, and each
//! slice's exact coverage of the texel grid is computed and its texels
//! summed with those weights, which costs per texel covered.

use super::coverage::Grid;
use super::integral::{Extent, RowIntegrals, channels};
use super::round::{EXACT_BELOW, ceil, floor, small_whole};
use super::{Scratch, texels};
use crate::colour::decode;
use crate::footprint::{Footprint, cross, length};
use crate::pyramid::Pyramid;
use crate::source::{self, Plan, Planner, RectRange, TileSource, Window};
use crate::wide::Isa;
use vtex_proto::tiling::{Layout, TexelRect, WrapMode};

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
/// lookups with many probes read fewer extra levels: three up to 4 probes,
/// two up to 16, one up to 64. (A long quad's mean averages its texels'
/// errors down: at country zoom 8:1, two levels give 0.71/255 RMSE against
/// the reference where three gave 0.32, and the lookup bench's ratio-8 box
/// turned 30° takes half the time.)
const MAX_COVERED: u32 = 1024;

/// A box lookup, prepared: its footprint at the level it reads, and the
/// whole quad when it is summed from row integrals.
#[derive(Clone, Debug)]
pub struct Lookup {
    fp: Footprint,
    whole: Option<Whole>,
}

impl Lookup {
    /// `planner` remembers the tile the last lookup was planned onto.
    pub(super) fn new(fp: &Footprint, layout: &Pyramid, planner: &mut Planner) -> Lookup {
        let fp = own_level(fp, layout);
        Lookup {
            whole: Whole::new(&fp, layout, planner),
            fp,
        }
    }

    /// The footprint at the level the lookup reads.
    #[cfg(test)]
    pub(super) fn footprint(&self) -> &Footprint {
        &self.fp
    }

    /// The level and plan of the one tile the lookup is summed from, when it
    /// is (so that a batch can read the next lookups there).
    pub(super) fn reads(&self) -> Option<(u32, Plan)> {
        let whole = self.whole.as_ref()?;
        matches!(whole.plan, Plan::One { .. }).then_some((self.fp.level, whole.plan))
    }

    /// The tiles whose row integrals the lookup would use (so that a batch
    /// can make them before it filters).
    pub(super) fn integrated_tiles(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        if let Some(whole) = &self.whole {
            whole.tiles(layout, self.fp.level, f);
        }
    }

    /// [`Lookup::touch`] for a reader that makes the row integrals of
    /// [`Lookup::integrated_tiles`] before it filters: then the slices are
    /// not read.
    pub(super) fn touch_integrating(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        match &self.whole {
            Some(whole) => whole.tiles(layout, self.fp.level, f),
            None => slices_touch(&self.fp, layout, f),
        }
    }

    pub(super) fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        // The sum from row integrals, and the slices it falls back to where
        // a source has none.
        self.integrated_tiles(layout, f);
        slices_touch(&self.fp, layout, f);
    }

    pub(super) fn eval<S: TileSource + ?Sized>(
        &self,
        layout: &Pyramid,
        src: &S,
        scratch: &mut Scratch,
    ) -> [f32; 4] {
        if let Some(whole) = &self.whole
            && let Some(value) = whole.mean(layout, self.fp.level, src)
        {
            return value;
        }
        by_slices(&self.fp, layout, src, scratch)
    }
}

/// The footprint at the level the box reads (never past the deepest).
#[inline(always)]
pub(super) fn own_level(fp: &Footprint, layout: &Pyramid) -> Footprint {
    // Slices cover about 4 texels each at the footprint's level. The texels
    // covered grow with each extra level, so the levels that keep them
    // within `MAX_COVERED` are counted rather than searched for (no loop).
    let covered = u64::from(fp.probes.max(1)) * 4;
    let extra = (1..=EXTRA_LEVELS)
        .map(|e| u32::from(covered << (2 * e) <= u64::from(MAX_COVERED)))
        .sum::<u32>();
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

/// The quad's parallelogram at the footprint's level, in its texel
/// coordinates: centre and the two full axes, widened to [`MIN_WIDTH`].
#[inline(always)]
fn axes(fp: &Footprint, layout: &Pyramid) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let c = texels(layout, fp.level, fp.center);
    let mut a = texels(layout, fp.level, fp.major);
    let mut b = texels(layout, fp.level, fp.minor);
    // Nearly always `a` is longer than `MIN_WIDTH` and `b` reaches further
    // across it, each by a margin far above rounding (twice, in squares):
    // then neither changes, which squares tell without the root and the
    // division below (they were the longest wait of a box lookup).
    if clear_of_min_width(a[0] * a[0] + a[1] * a[1], cross(a, b)) {
        return (c, a, b);
    }
    let mut length_a = length(a);
    if length_a < MIN_WIDTH {
        // (Whose length is exactly `MIN_WIDTH`, a power of two.)
        a = [MIN_WIDTH, 0.0];
        length_a = MIN_WIDTH;
    }
    let width = cross(a, b) / length_a;
    if width.abs() < MIN_WIDTH {
        // Push the minor axis out across the major one.
        let n = [-a[1] / length_a, a[0] / length_a];
        let push = MIN_WIDTH - width.abs();
        let sign = if width < 0.0 { -1.0 } else { 1.0 };
        b = [b[0] + sign * push * n[0], b[1] + sign * push * n[1]];
    }
    (c, a, b)
}

/// Whether axes whose major one's squared length is `squared_a` and whose
/// cross product is `across` need no widening to [`MIN_WIDTH`], by a margin
/// of two in squares (false for non-finite values).
#[inline(always)]
fn clear_of_min_width(squared_a: f64, across: f64) -> bool {
    let clear = 2.0 * MIN_WIDTH * MIN_WIDTH;
    (squared_a <= f64::MAX)
        & (squared_a >= clear)
        & (across * across <= f64::MAX)
        & (across * across >= clear * squared_a)
}

/// The slices of a footprint.
fn slices(fp: &Footprint, layout: &Pyramid) -> impl Iterator<Item = Slice> {
    let (c, a, b) = axes(fp, layout);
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

/// The whole quad, for the row-integral path: its corners (level texels),
/// signed area, bounding texels, and how they are read.
#[derive(Clone, Debug)]
struct Whole {
    corners: [[f64; 2]; 4],
    area: f64,
    rect: TexelRect,
    plan: Plan,
}

/// The quad at the level a box lookup reads (texels of that level): its
/// corners, signed area and bounding texels.
#[derive(Clone, Copy, Debug)]
struct Shape {
    corners: [[f64; 2]; 4],
    area: f64,
    rect: TexelRect,
}

impl Shape {
    /// `None` when the quad is too large for the row integrals.
    #[inline(always)]
    fn new(fp: &Footprint, layout: &Pyramid) -> Option<Shape> {
        let (c, a, b) = axes(fp, layout);
        let corners = CORNER_SIGNS.map(|(s, r)| {
            [
                c[0] + 0.5 * (s * a[0] + r * b[0]),
                c[1] + 0.5 * (s * a[1] + r * b[1]),
            ]
        });
        let (min_x, max_x) = min_max(corners.iter().map(|p| p[0]));
        let (min_y, max_y) = min_max(corners.iter().map(|p| p[1]));
        if !(fits_whole(min_x, max_x) && fits_whole(min_y, max_y)) {
            return None;
        }
        Some(Shape {
            corners,
            area: cross(a, b),
            rect: bounding_texels([min_x, max_x], [min_y, max_y]),
        })
    }
}

/// The quad's corners from its centre `c` and axes `a`, `b`: `c + (s·a +
/// r·b) / 2` for these `(s, r)`, counter-clockwise where `cross(a, b) > 0`.
const CORNER_SIGNS: [(f64, f64); 4] = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];

/// Whether a quad's extent `[lo, hi]` along an axis is small enough for the
/// row integrals (also false for NaN).
#[inline(always)]
fn fits_whole(lo: f64, hi: f64) -> bool {
    (lo > -EXACT_BELOW) & (hi < EXACT_BELOW) & (hi - lo < MAX_WHOLE_SPAN as f64)
}

/// The texels covering `[min_x, max_x] × [min_y, max_y]`, at least one,
/// for bounds that [`fits_whole`]: inside ±EXACT_BELOW, where whole numbers
/// convert exactly.
#[inline(always)]
fn bounding_texels([min_x, max_x]: [f64; 2], [min_y, max_y]: [f64; 2]) -> TexelRect {
    let x0 = small_whole(floor(min_x));
    let y0 = small_whole(floor(min_y));
    TexelRect {
        x0,
        y0,
        x1: small_whole(ceil(max_x)).max(x0 + 1),
        y1: small_whole(ceil(max_y)).max(y0 + 1),
    }
}

/// A box lookup as a batch reads it from a tile it holds: the quad at its
/// level, summed from that tile's row integrals as [`Lookup::eval`] sums it
/// when the quad is planned onto one tile (the same values).
#[derive(Clone, Copy, Debug)]
pub(crate) struct InTile {
    level: u32,
    shape: Shape,
}

impl InTile {
    /// `None` when the quad is too large for the row integrals.
    #[inline(always)]
    pub(crate) fn new(fp: &Footprint, layout: &Pyramid) -> Option<InTile> {
        let fp = own_level(fp, layout);
        Some(InTile {
            level: fp.level,
            shape: Shape::new(&fp, layout)?,
        })
    }

    /// [`InTile::new`] of four footprints side by side, each stage a loop
    /// over the four (which the compiler makes vector instructions): the
    /// same operations in the same order, so the same values. `None` unless
    /// the four read one level, none needs its axes widened to
    /// [`MIN_WIDTH`] and each fits the row integrals: those go one by one.
    #[inline(always)]
    pub(crate) fn four(fps: &[Footprint; 4], layout: &Pyramid) -> Option<FourInTile> {
        let first = &fps[0];
        // (`&`, not `&&`, here and below: one test of all the lanes, not a
        // branch per lane, which would keep them apart.)
        let one_level = fps.iter().fold(true, |all, fp| {
            all & (fp.level == first.level) & (fp.probes == first.probes)
        });
        if !one_level {
            return None;
        }
        let level = own_level(first, layout).level;
        // `texels`, lane by lane: the level's scale times each axis.
        let scale = layout.scale(level);
        let lanes = |v: fn(&Footprint) -> [f64; 2], axis: usize| -> [f64; 4] {
            channels(|k| v(&fps[k])[axis] * scale[axis])
        };
        let (cx, cy) = (lanes(|fp| fp.center, 0), lanes(|fp| fp.center, 1));
        let (ax, ay) = (lanes(|fp| fp.major, 0), lanes(|fp| fp.major, 1));
        let (bx, by) = (lanes(|fp| fp.minor, 0), lanes(|fp| fp.minor, 1));
        // `axes`' test of axes that need no widening, and `cross(a, b)`.
        let squared_a = channels(|k| ax[k] * ax[k] + ay[k] * ay[k]);
        let area = channels(|k| ax[k] * by[k] - ay[k] * bx[k]);
        let mut unwidened = true;
        for k in 0..4 {
            unwidened &= clear_of_min_width(squared_a[k], area[k]);
        }
        if !unwidened {
            return None;
        }
        // `Shape::new`'s corners and their bounds.
        let corner = |(s, r): (f64, f64), c: &[f64; 4], a: &[f64; 4], b: &[f64; 4]| -> [f64; 4] {
            channels(|k| c[k] + 0.5 * (s * a[k] + r * b[k]))
        };
        let [s0, s1, s2, s3] = CORNER_SIGNS;
        let corners = |c, a, b| {
            [
                corner(s0, c, a, b),
                corner(s1, c, a, b),
                corner(s2, c, a, b),
                corner(s3, c, a, b),
            ]
        };
        let (xs, ys) = (corners(&cx, &ax, &bx), corners(&cy, &ay, &by));
        let bounds = |v: &[[f64; 4]; 4]| -> ([f64; 4], [f64; 4]) {
            let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
            for corner in v {
                for k in 0..4 {
                    (lo[k], hi[k]) = (lo[k].min(corner[k]), hi[k].max(corner[k]));
                }
            }
            (lo, hi)
        };
        let ((min_x, max_x), (min_y, max_y)) = (bounds(&xs), bounds(&ys));
        let mut small = true;
        for k in 0..4 {
            small &= fits_whole(min_x[k], max_x[k]) & fits_whole(min_y[k], max_y[k]);
        }
        if !small {
            return None;
        }
        Some(FourInTile {
            level,
            xs,
            ys,
            area,
            bounds: [min_x, max_x, min_y, max_y],
        })
    }

    /// The level and the texels the quad covers (the rectangle a plan is
    /// made for).
    #[inline(always)]
    pub(crate) fn reads(&self) -> (u32, TexelRect) {
        (self.level, self.shape.rect)
    }

    /// The mean over the quad from a tile's texels and row integrals, the
    /// tile's first pixel at level texel `origin` (shifted as
    /// [`Plan::One`] shifts it), when the quad was planned onto that tile.
    #[inline(always)]
    pub(crate) fn mean(&self, table: &RowIntegrals, origin: (i64, i64), isa: Isa) -> [f32; 4] {
        let sum = sum_in(table, origin, Extent::WHOLE, &self.shape.corners);
        mean(sum, self.shape.area, isa)
    }
}

/// Four box lookups' [`InTile`]s as [`InTile::four`] makes them, lane by
/// lane (each lane's quad is taken apart from them, not copied whole).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FourInTile {
    level: u32,
    /// The corners' coordinates, corner by corner, lane by lane.
    xs: [[f64; 4]; 4],
    ys: [[f64; 4]; 4],
    area: [f64; 4],
    /// The quads' bounds, lane by lane: the least and greatest `x`, then
    /// `y` (the texels each covers are found from them when asked for).
    bounds: [[f64; 4]; 4],
}

impl FourInTile {
    /// The level, and the range of the texels the four quads cover (the
    /// rectangles [`InTile::reads`] gives of each lane): from the bounds'
    /// extremes over the lanes, as `floor` and `ceil` keep their order.
    #[inline(always)]
    pub(crate) fn reads(&self) -> (u32, RectRange) {
        let [min_x, max_x, min_y, max_y] = &self.bounds;
        // (Comparisons, where `f64::min` also tests for NaN: `four` made
        // the bounds finite.)
        let (min, max) = (
            |a: f64, b: f64| if a < b { a } else { b },
            |a: f64, b: f64| if a > b { a } else { b },
        );
        let least = |v: &[f64; 4]| min(min(v[0], v[1]), min(v[2], v[3]));
        let greatest = |v: &[f64; 4]| max(max(v[0], v[1]), max(v[2], v[3]));
        let (x0, y0) = (
            [least(min_x), greatest(min_x)].map(|x| small_whole(floor(x))),
            [least(min_y), greatest(min_y)].map(|y| small_whole(floor(y))),
        );
        // `bounding_texels`' far corner, at least one past the first.
        let (x1, y1) = (
            small_whole(ceil(greatest(max_x))).max(x0[1] + 1),
            small_whole(ceil(greatest(max_y))).max(y0[1] + 1),
        );
        (self.level, RectRange { x0, y0, x1, y1 })
    }

    /// [`InTile::mean`] of each lane, all four planned onto the tile whose
    /// first pixel is at level texel `origin`, when each is a rectangle
    /// aligned with the texels (`None` otherwise: then they go one by one).
    #[inline(always)]
    pub(crate) fn means(
        &self,
        table: &RowIntegrals,
        origin: (i64, i64),
        isa: Isa,
    ) -> Option<[[f32; 4]; 4]> {
        // `sum_in`'s corners relative to the tile.
        let (ox, oy) = (origin.0 as f64, origin.1 as f64);
        let local = |v: &[[f64; 4]; 4], o: f64| {
            let shift = |c: &[f64; 4]| channels(|k| c[k] - o);
            [shift(&v[0]), shift(&v[1]), shift(&v[2]), shift(&v[3])]
        };
        let sums = table.rectangles(isa, &local(&self.xs, ox), &local(&self.ys, oy))?;
        // `mean`'s: `four`'s test made each area finite and not zero (its
        // square is at least `2·MIN_WIDTH²` times the major axis's, itself
        // at least that), so the four scales are one division.
        let scale = channels(|k| 1.0 / self.area[k]);
        let mut means = [[0.0f32; 4]; 4];
        for (k, out) in means.iter_mut().enumerate() {
            *out = crate::wide::unit_scaled(isa, sums[k], scale[k]);
        }
        Some(means)
    }

    /// Lane `k`'s quad (`k < 4`).
    #[inline(always)]
    pub(crate) fn lane(&self, k: usize) -> InTile {
        let corner = |j: usize| [self.xs[j][k], self.ys[j][k]];
        InTile {
            level: self.level,
            shape: Shape {
                corners: [corner(0), corner(1), corner(2), corner(3)],
                area: self.area[k],
                rect: bounding_texels(
                    [self.bounds[0][k], self.bounds[1][k]],
                    [self.bounds[2][k], self.bounds[3][k]],
                ),
            },
        }
    }
}

/// Rows or columns beyond which a quad is summed by slices (a quad that
/// large is one larger than level 0 or sheared almost flat), which bound
/// their work by supersampling.
const MAX_WHOLE_SPAN: i64 = 1024;

impl Whole {
    /// `None` when the row integrals are not used: the quad is too large.
    fn new(fp: &Footprint, layout: &Pyramid, planner: &mut Planner) -> Option<Whole> {
        let Shape {
            corners,
            area,
            rect,
        } = Shape::new(fp, layout)?;
        Some(Whole {
            corners,
            area,
            rect,
            plan: planner.plan(layout, fp.level, rect),
        })
    }

    /// Calls `f` with each tile the sum reads: one, or those of its
    /// [`Whole::parts`].
    fn tiles(&self, layout: &Pyramid, level: u32, f: &mut impl FnMut(u32, u64, u64)) {
        match self.plan {
            Plan::One { x, y, .. } => f(level, x, y),
            Plan::Scattered => self.parts(layout, level, |x, y, _, _| f(level, x, y)),
        }
    }

    /// The parts of a quad that fits no one tile's pixels: per tile whose
    /// interior (shifted by whole periods) it crosses, `f(x, y, shift,
    /// rect)` with the rectangle (level texels, as the quad's) of its part
    /// there: the tile's interior, cut to the level at a black edge (past it
    /// the texels are transparent black, which add nothing), and reaching on
    /// past a clamped edge (past it the edge texels repeat, as the row walk
    /// reads them; see [`Extent`]).
    fn parts(
        &self,
        layout: &Pyramid,
        level: u32,
        mut f: impl FnMut(u64, u64, (i64, i64), [f64; 4]),
    ) {
        let size = layout.level_size(level);
        let t = u64::from(layout.tile_size());
        let [wrap_u, wrap_v] = layout.wrap();
        let r = self.rect;
        for (y, shift_y, [y0, y1]) in axis_parts(r.y0, r.y1, size.height, t, wrap_v) {
            for (x, shift_x, [x0, x1]) in axis_parts(r.x0, r.x1, size.width, t, wrap_u) {
                f(x, y, (shift_x, shift_y), [x0, y0, x1, y1]);
            }
        }
    }

    /// The mean over the quad from the tiles' row integrals; `None` when a
    /// tile, or its integrals, is not at hand.
    fn mean<S: TileSource + ?Sized>(
        &self,
        layout: &Pyramid,
        level: u32,
        src: &S,
    ) -> Option<[f32; 4]> {
        // In the AVX2 build: the row walk is four channels of f64 at a time.
        crate::wide::vectorized(
            #[inline(always)]
            || self.mean_here(layout, level, src),
        )
    }

    #[inline(always)]
    fn mean_here<S: TileSource + ?Sized>(
        &self,
        layout: &Pyramid,
        level: u32,
        src: &S,
    ) -> Option<[f32; 4]> {
        let mut sum = [0.0f64; 4];
        match self.plan {
            Plan::One { x, y, shift } => {
                let whole = Extent::WHOLE;
                sum = part(layout, level, src, (x, y), shift, whole, &self.corners)?
            }
            Plan::Scattered => {
                let mut missing = false;
                self.parts(layout, level, |x, y, shift, rect| {
                    let (poly, n) = clip(&self.corners, rect);
                    if n < 3 || missing {
                        return;
                    }
                    let extent = level_extent(layout, level, (x, y));
                    match part(layout, level, src, (x, y), shift, extent, &poly[..n]) {
                        Some(s) => (0..4).for_each(|k| sum[k] += s[k]),
                        None => missing = true,
                    }
                });
                if missing {
                    return None;
                }
                // (Stored by the parts' function channel by channel.)
                return Some(mean(sum, self.area, Isa::PLAIN));
            }
        }
        // The sum has the winding's sign, as the area does.
        Some(mean(sum, self.area, crate::wide::isa()))
    }
}

/// The sum over a polygon (level texels) inside tile `(x, y)`, or past it
/// where `extent` lets it, from its row integrals (`shift`: as in
/// [`Plan::One`]).
#[inline(always)]
fn part<S: TileSource + ?Sized>(
    layout: &Pyramid,
    level: u32,
    src: &S,
    (x, y): (u64, u64),
    shift: (i64, i64),
    extent: Extent,
    poly: &[[f64; 2]],
) -> Option<[f64; 4]> {
    let table = src.integrals(level, x, y)?;
    let (ox, oy) = layout.tile_origin(x, y);
    Some(sum_in(table, (ox - shift.0, oy - shift.1), extent, poly))
}

/// The sum over a polygon (level texels) from a tile's row integrals, the
/// tile's first pixel at level texel `origin`.
#[inline(always)]
fn sum_in(table: &RowIntegrals, origin: (i64, i64), extent: Extent, poly: &[[f64; 2]]) -> [f64; 4] {
    let origin = [origin.0 as f64, origin.1 as f64];
    let local = |p: [f64; 2]| [p[0] - origin[0], p[1] - origin[1]];
    // A whole quad's corners as they are (no array of the clipped size to
    // fill and copy through).
    if let &[a, b, c, d] = poly {
        return table.boundary(extent, &[local(a), local(b), local(c), local(d)]);
    }
    let mut clipped = [[0.0; 2]; CLIPPED];
    for (l, &p) in clipped.iter_mut().zip(poly) {
        *l = local(p);
    }
    table.boundary(extent, &clipped[..poly.len().min(CLIPPED)])
}

/// The pixels of tile `(x, y)` that hold texels of the level, on a clamped
/// axis (past them the edge texels repeat); every pixel on the others.
fn level_extent(layout: &Pyramid, level: u32, (x, y): (u64, u64)) -> Extent {
    let size = layout.level_size(level);
    let (ox, oy) = layout.tile_origin(x, y);
    let [wrap_u, wrap_v] = layout.wrap();
    let reach = |wrap: WrapMode, origin: i64, n: u64| match wrap {
        WrapMode::Clamp => {
            let n = i64::try_from(n).unwrap_or(i64::MAX);
            let first = usize::try_from(-origin).unwrap_or(0);
            [first, usize::try_from(n - 1 - origin).unwrap_or(0)]
        }
        WrapMode::Periodic | WrapMode::Black => Extent::WHOLE.cols,
    };
    Extent {
        cols: reach(wrap_u, ox, size.width),
        rows: reach(wrap_v, oy, size.height),
    }
}

/// [`Whole::parts`] along one axis of `n` texels in tiles of `t`, for the
/// quad's texels `[i0, i1)`: each tile, the shift of its pixels, and the
/// stretch of the axis (level texels, shifted) its part takes.
fn axis_parts(
    i0: i64,
    i1: i64,
    n: u64,
    t: u64,
    wrap: WrapMode,
) -> impl Iterator<Item = (u64, i64, [f64; 2])> {
    let level_n = n;
    let (n, t) = (
        i64::try_from(n).unwrap_or(i64::MAX),
        i64::try_from(t).unwrap_or(i64::MAX),
    );
    // A periodic axis: each period the texels cross, shifted onto the level.
    let periods = match wrap {
        WrapMode::Periodic => i0.div_euclid(n)..=(i1 - 1).div_euclid(n),
        WrapMode::Clamp | WrapMode::Black => 0..=0,
    };
    periods.flat_map(move |period| {
        // Where the period starts, in the quad's texels.
        let start = period * n;
        let (a, b) = match wrap {
            WrapMode::Periodic => ((i0 - start).max(0), (i1 - start).min(n)),
            WrapMode::Clamp | WrapMode::Black => {
                wrap.texels_read(i0, i1, level_n).unwrap_or((0, 0))
            }
        };
        let tiles = if a < b { a / t..(b - 1) / t + 1 } else { 0..0 };
        tiles.map(move |tile| {
            let (lo, hi) = (tile * t, ((tile + 1) * t).min(n));
            let reach = |edge: bool, at: i64, past: f64| if edge { past } else { at as f64 };
            let clamp = wrap == WrapMode::Clamp;
            let stretch = [
                reach(clamp && lo == 0, lo + start, f64::NEG_INFINITY),
                reach(clamp && hi == n, hi + start, f64::INFINITY),
            ];
            // As `Plan::One` shifts: what moves the quad's texels onto the level.
            (tile as u64, -start, stretch)
        })
    })
}

/// Vertices a quad clipped to a rectangle may have.
const CLIPPED: usize = 8;

/// A convex polygon clipped to the rectangle `[x0, y0, x1, y1]`
/// (Sutherland–Hodgman), and its vertex count.
fn clip(poly: &[[f64; 2]], rect: [f64; 4]) -> ([[f64; 2]; CLIPPED], usize) {
    let mut now = [[0.0; 2]; CLIPPED];
    let mut n = poly.len().min(CLIPPED);
    now[..n].copy_from_slice(&poly[..n]);
    for (axis, bound, below) in [
        (0, rect[0], false),
        (0, rect[2], true),
        (1, rect[1], false),
        (1, rect[3], true),
    ] {
        let keep = |p: [f64; 2]| {
            if below {
                p[axis] <= bound
            } else {
                p[axis] >= bound
            }
        };
        let mut next = [[0.0; 2]; CLIPPED];
        let mut m = 0;
        let mut push = |p: [f64; 2]| {
            // A convex quad gains at most one vertex per side: never full.
            if m < CLIPPED {
                next[m] = p;
                m += 1;
            }
        };
        for k in 0..n {
            let (p, q) = (now[k], now[(k + 1) % n]);
            if keep(p) {
                push(p);
            }
            if keep(p) != keep(q) {
                let t = (bound - p[axis]) / (q[axis] - p[axis]);
                let mut cut = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                cut[axis] = bound;
                push(cut);
            }
        }
        (now, n) = (next, m);
        if n == 0 {
            break;
        }
    }
    (now, n)
}

fn slices_touch(fp: &Footprint, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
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

/// The sum over the quad's slices, texel by texel: where there are no row
/// integrals, and the reference they are tested against.
// Not inlined: inlined into the batch's loop, its loops compile worse
// (9,088 → 9,799 instructions a lookup under callgrind).
#[inline(never)]
pub(super) fn by_slices<S: TileSource + ?Sized>(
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
    crate::wide::vectorized(
        #[inline(always)]
        || mean(sum, total, crate::wide::isa()),
    )
}

/// `sum / total`, bounded to [0, 1] (NaN, from an overflowing share, and
/// −0 as +0): 0 for a total that is not finite or is zero, with the
/// instructions of `isa` (see [`crate::wide::unit_scaled`]).
#[inline(always)]
fn mean(sum: [f64; 4], total: f64, isa: Isa) -> [f32; 4] {
    if !total.is_finite() || total == 0.0 {
        return [0.0; 4];
    }
    crate::wide::unit_scaled(isa, sum, 1.0 / total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::tests::{WRAPS, level0, parallelogram, quads_within, world};
    use crate::footprint::{self, Quad};
    use crate::source::tests::{Synthetic, hashed_texel};
    use proptest::prelude::*;

    proptest! {
        // About a third of the quads lie partly outside the texture and do
        // not fit one tile: they are not summed from row integrals.
        #![proptest_config(ProptestConfig { max_global_rejects: 1 << 20, ..ProptestConfig::default() })]

        /// The sum from row integrals is the sum by slices (the covered area
        /// of each texel, texel by texel), over seams, tile borders, edges and
        /// every wrap mode, wherever it is used.
        #[test]
        fn row_integrals_give_the_slices_mean(
            quad in quads_within(-4.0..-1.0, 0.0..5.0), wu in 0usize..3, wv in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let source = Synthetic::integrated(layout, hashed_texel);
            let pyramid = Pyramid::new(layout);
            let fp = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
            let fp = own_level(&fp, &pyramid);
            let whole = Whole::new(&fp, &pyramid, &mut Planner::default());
            prop_assume!(whole.is_some());
            let got = whole.unwrap().mean(&pyramid, fp.level, &source).unwrap();
            let want = by_slices(&fp, &pyramid, &source, &mut Scratch::default());
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() < 2e-5, "{got:?} vs {want:?} ({fp:?})");
            }
        }

        /// The same past the level's edges and corners, near and far (past a
        /// clamped edge the edge texels repeat, past a black one none), and
        /// across a periodic seam.
        #[test]
        fn row_integrals_give_the_slices_mean_past_the_edges(
            u in -2.0f64..3.0, v in -2.0f64..3.0, log_size in -4.0f64..-1.5,
            angle in 0.0f64..std::f64::consts::TAU, stretch in 1.0f64..8.0,
            wu in 0usize..3, wv in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let source = Synthetic::integrated(layout, hashed_texel);
            let pyramid = Pyramid::new(layout);
            let size = 10f64.powf(log_size);
            let (c, s) = (angle.cos() * size, angle.sin() * size);
            let quad = parallelogram([u, v], [stretch * c, stretch * s], [-s, c]);
            let fp = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
            let fp = own_level(&fp, &pyramid);
            let whole = Whole::new(&fp, &pyramid, &mut Planner::default());
            prop_assert!(whole.is_some(), "{fp:?}");
            let got = whole.unwrap().mean(&pyramid, fp.level, &source).unwrap();
            let want = by_slices(&fp, &pyramid, &source, &mut Scratch::default());
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() < 2e-5, "{got:?} vs {want:?} ({fp:?})");
            }
        }
    }

    /// `InTile::four`'s quads, bit for bit, as `InTile::new` makes them one
    /// by one.
    fn same_quads(four: &FourInTile, fps: &[Footprint; 4], layout: &Pyramid) -> Result<(), String> {
        for (k, fp) in fps.iter().enumerate() {
            let got = &four.lane(k);
            let want = InTile::new(fp, layout).ok_or("made four, not one")?;
            let bits = |q: &InTile| {
                let s = q.shape;
                (
                    q.level,
                    s.corners.map(|p| p.map(f64::to_bits)),
                    s.area.to_bits(),
                    s.rect,
                )
            };
            if bits(got) != bits(&want) {
                return Err(format!("{got:?} against {want:?}"));
            }
        }
        let rects: Vec<TexelRect> = (0..4).map(|k| four.lane(k).reads().1).collect();
        let range = RectRange::of(&rects).ok_or("no rectangles")?;
        if four.reads() != (four.level, range) {
            return Err(format!(
                "range {:?} against {range:?} of {rects:?}",
                four.reads()
            ));
        }
        Ok(())
    }

    proptest! {
        /// Four footprints' quads made side by side are those made one by
        /// one, wherever they are made so: nearby quads of one size and
        /// turn (one level), with any lane's axes shrunk or grown (none then,
        /// or another level) or made non-finite.
        #[test]
        fn four_quads_are_each_alone(
            quad in quads_within(-4.0..-1.0, 0.0..3.0),
            offsets in prop::array::uniform4((-0.01f64..0.01, -0.01f64..0.01)),
            odd in prop::option::of((0usize..4, prop_oneof![Just(1e-9), Just(0.5), Just(2.0), Just(f64::NAN), Just(f64::INFINITY)])),
            wu in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WrapMode::Clamp]);
            let pyramid = Pyramid::new(layout);
            let lanes: [Quad; 4] = std::array::from_fn(|k| {
                let (du, dv) = offsets[k];
                let mut q = quad.map(|p| [p[0] + du, p[1] + dv]);
                if let Some((lane, scale)) = odd && lane == k {
                    q = q.map(|p| [q[0][0] + (p[0] - q[0][0]) * scale, q[0][1] + (p[1] - q[0][1]) * scale]);
                }
                q
            });
            let fp = |q: &Quad| footprint::footprint(q, level0(&layout), layout.max_level(), 32.0)
                .unwrap_or(Footprint::isotropic([f64::NAN; 2], 0.0));
            let fps = lanes.map(|q| fp(&q));
            if let Some(four) = InTile::four(&fps, &pyramid) {
                prop_assert_eq!(same_quads(&four, &fps, &pyramid), Ok(()));
            } else {
                // Made one by one only where a lane differs in level or
                // probes, needs widening, or is too large.
                let alone = fps.map(|fp| InTile::new(&fp, &pyramid));
                let one_level = fps.iter().all(|f| (f.level, f.probes) == (fps[0].level, fps[0].probes));
                prop_assert!(odd.is_some() || !one_level || alone.iter().any(Option::is_none),
                    "{fps:?}");
            }
        }
    }

    /// A grid's neighbouring quads, as the lookup bench's, are made four at
    /// once.
    #[test]
    fn a_grid_s_quads_are_made_four_at_once() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let pyramid = Pyramid::new(layout);
        let step = 1.0 / 8192.0;
        let fps: [Footprint; 4] = std::array::from_fn(|k| {
            let c = [0.3 + k as f64 * step, 0.6];
            let quad = parallelogram(c, [step, 0.0], [0.0, step]);
            footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap()
        });
        let four = InTile::four(&fps, &pyramid).expect("made four at once");
        assert_eq!(same_quads(&four, &fps, &pyramid), Ok(()));
    }

    /// Three levels finer than the footprint up to 4 probes, two up to 16,
    /// one up to 64 (as `MAX_COVERED` says), never past the deepest level.
    #[test]
    fn more_probes_read_fewer_extra_levels() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let pyramid = Pyramid::new(layout);
        let deepest = layout.max_level();
        for probes in 0..=80u32 {
            for level in [0, 2, deepest - 1, deepest] {
                let fp = Footprint {
                    probes,
                    level,
                    ..Footprint::isotropic([0.5, 0.5], level as f64)
                };
                let extra = match probes.max(1) {
                    1..=4 => 3,
                    5..=16 => 2,
                    17..=64 => 1,
                    _ => 0,
                };
                assert_eq!(
                    own_level(&fp, &pyramid).level,
                    (level + extra).min(deepest),
                    "{probes} probes at level {level}"
                );
            }
        }
    }

    #[test]
    fn clipping_keeps_the_part_inside() {
        let square = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let area = |p: &[[f64; 2]]| {
            0.5 * (0..p.len())
                .map(|k| {
                    let (a, b) = (p[k], p[(k + 1) % p.len()]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum::<f64>()
        };
        let (p, n) = clip(&square, [1.0, -1.0, 3.0, 2.5]);
        assert_eq!(area(&p[..n]), 2.0 * 2.5);
        // A diamond cut by a box on all four sides: an octagon.
        let diamond = [[2.0, -1.0], [5.0, 2.0], [2.0, 5.0], [-1.0, 2.0]];
        let (p, n) = clip(&diamond, [0.0, 0.0, 4.0, 4.0]);
        assert_eq!(n, 8);
        assert!((area(&p[..n]) - (18.0 - 4.0)).abs() < 1e-12);
        let (_, n) = clip(&square, [5.0, 5.0, 6.0, 6.0]);
        assert_eq!(n, 0);
    }
}
