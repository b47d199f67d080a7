//! The elliptical weighted average (Heckbert's EWA, the RenderMan default):
//! the quad's two half-axes `J = [a/2, b/2]` give the ellipse
//! `dᵀ Σ⁻¹ d ≤ 1` with `Σ = J Jᵀ`, whose smaller eigenvalue is raised to
//! `λ₁ / max_anisotropy²` (the cap widens, it never adds texels without
//! bound), and both eigenvalues are raised to at least one texel² (the
//! reconstruction: a magnified texture is interpolated smoothly over the
//! texels around the centre, not shown as blocks, as Heckbert's EWA does by
//! adding 1). Each texel centre inside weighs `exp(−2 r²) − exp(−2)`, which
//! falls to zero at the rim.
//!
//! Work is bounded by the ellipse's area plus its rows, at the level where
//! its widened minor axis spans one to two texels. An ellipse whose box of
//! texel centres is at most [`SMALL`] texels each way (a magnified or barely
//! minified texture's) weighs every texel of that box, each r² from its own
//! offsets; a larger one the span of each row, r² by differences along it.

use std::borrow::Borrow;

use super::texels;
use crate::colour::{DECODE, decode};
use crate::footprint::{self, Footprint, Quad};
use crate::pyramid::Pyramid;
use crate::source::{self, Plan, TileSource, Window};
use vtex_proto::tiling::{Layout, MAX_LEVEL_LIMIT, TexelRect};

/// Smallest variance (texel²) along any axis: the reconstruction's radius.
const RECONSTRUCTION: f64 = 1.0;
/// Falloff: a weight of `exp(−ALPHA r²)`.
const ALPHA: f64 = 2.0;

/// An ellipse in texels of one level.
#[derive(Clone, Copy, Debug)]
pub struct Ellipse {
    level: u32,
    center: [f64; 2],
    /// `r² = a dx² + b dx dy + c dy²`.
    conic: [f64; 3],
    /// The texels whose centres may lie inside.
    rect: TexelRect,
}

pub(crate) fn ellipse(fp: &Footprint, layout: &Pyramid) -> Ellipse {
    let level = fp.level;
    let center = texels(layout, level, fp.center);
    let a = texels(layout, level, fp.major);
    let b = texels(layout, level, fp.minor);
    let (conic, [hx, hy]) = conic(a, b, floor_ratio(fp.max_anisotropy));
    Ellipse {
        level,
        center,
        conic,
        rect: bounds(center, [hx, hy], index),
    }
}

/// The conic of the ellipse of half-axes `a/2`, `b/2` (texels) with its
/// eigenvalues raised as [`Ellipse`] says (`floor_ratio` the cap's, see
/// [`floor_ratio`]), and its bounding box's half-extents `(√Σxx, √Σyy)`. Without branches (both sides of each choice
/// are computed, then one is taken), so that [`Ellipses::compute`] runs
/// lookups side by side.
#[inline(always)]
fn conic(a: [f64; 2], b: [f64; 2], floor_ratio: f64) -> ([f64; 3], [f64; 2]) {
    // Σ = J Jᵀ with half-axes.
    let p = 0.25 * (a[0] * a[0] + b[0] * b[0]);
    let q = 0.25 * (a[0] * a[1] + b[0] * b[1]);
    let r = 0.25 * (a[1] * a[1] + b[1] * b[1]);
    let eigenvalues = |(p, q, r): (f64, f64, f64)| {
        let mean = 0.5 * (p + r);
        let spread = (0.25 * (p - r) * (p - r) + q * q).sqrt();
        (mean + spread, (mean - spread).max(0.0))
    };
    // Raises the small eigenvalue to `to` along its eigenvector:
    // Σ += k (λ₁I − Σ).
    let raise = |(p, q, r): (f64, f64, f64), (big, small): (f64, f64), to: f64| {
        let k = (to - small) / (big - small);
        (p + k * (big - p), q - k * q, r + k * (big - r))
    };
    let sigma = (p, q, r);
    let (big, small) = eigenvalues(sigma);
    // The smaller eigenvalue is raised once, to the larger of the cap's
    // floor and the reconstruction's (two raises along the same
    // eigenvector are one); all of Σ when the larger is below the
    // reconstruction.
    let floor = big * floor_ratio;
    let target = floor.max(RECONSTRUCTION);
    let raised = raise(sigma, (big, small), target);
    // Negated so that NaN takes the first branch.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    let (p, q, r) = if !(big >= RECONSTRUCTION) {
        (RECONSTRUCTION, 0.0, RECONSTRUCTION)
    } else if small < target && big > small {
        raised
    } else {
        sigma
    };
    let det = p * r - q * q;
    let inverse = 1.0 / det;
    let conic = if det > 0.0 && det < f64::INFINITY {
        [r * inverse, -2.0 * q * inverse, p * inverse]
    } else {
        // Not reachable for a finite footprint (det ≈ λ₁λ₂ ≥ RECONSTRUCTION²); a
        // unit disc keeps the result defined regardless.
        [1.0, 0.0, 1.0]
    };
    (conic, [p.sqrt(), r.sqrt()])
}

/// The smallest eigenvalue an ellipse keeps, as a fraction of its largest:
/// `1 / max_anisotropy²` (a product per lookup, not a division).
#[inline(always)]
fn floor_ratio(max_anisotropy: f64) -> f64 {
    1.0 / (max_anisotropy * max_anisotropy)
}

/// Texel centres (i + ½) within `center ± half`, `index` the texel index.
#[inline(always)]
fn bounds(center: [f64; 2], [hx, hy]: [f64; 2], index: impl Fn(f64) -> i64) -> TexelRect {
    TexelRect {
        x0: index(center[0] - hx - 0.5),
        y0: index(center[1] - hy - 0.5),
        x1: index(center[0] + hx - 0.5).saturating_add(2),
        y1: index(center[1] + hy - 0.5).saturating_add(2),
    }
}

/// [`ellipse`] of each quad of a batch whose footprint is common (see
/// [`footprint::area_lane`]), computed side by side: the same values (kept
/// between batches: no allocation once warm).
#[derive(Debug, Default)]
pub(crate) struct Ellipses {
    // One array per field, each filled in order, so that the loop filling
    // them runs lookups side by side.
    level: Vec<u32>,
    center: Vec<[f64; 2]>,
    conic: Vec<[f64; 3]>,
    rect: Vec<[i64; 4]>,
    common: Vec<bool>,
}

impl Ellipses {
    #[inline(always)]
    pub(crate) fn compute(
        &mut self,
        quads: &[Quad],
        level0_texels: (f64, f64),
        layout: &Pyramid,
        max_anisotropy: f64,
        width: f64,
    ) {
        let max_anisotropy = footprint::anisotropy_cap(max_anisotropy);
        let floor_ratio = floor_ratio(max_anisotropy);
        let max_level = layout.max_level();
        // Indexed by a level clamped to the contract's limit: no bounds check.
        let mut scales = [[0.0f64; 2]; MAX_LEVEL_LIMIT as usize + 1];
        for (level, scale) in scales.iter_mut().enumerate().take(max_level as usize + 1) {
            *scale = layout.scale(level as u32);
        }
        let n = quads.len();
        self.level.resize(n, 0);
        self.center.resize(n, [0.0; 2]);
        self.conic.resize(n, [0.0; 3]);
        self.rect.resize(n, [0; 4]);
        self.common.resize(n, false);
        let lanes = self
            .level
            .iter_mut()
            .zip(self.center.iter_mut())
            .zip(self.conic.iter_mut())
            .zip(self.rect.iter_mut())
            .zip(self.common.iter_mut());
        for (q, ((((level_out, center_out), conic_out), rect_out), common_out)) in
            quads.iter().zip(lanes)
        {
            let (center, major, minor, level, common) =
                footprint::area_lane(q, level0_texels, max_level, max_anisotropy, width);
            let s = scales[(level as usize).min(MAX_LEVEL_LIMIT as usize)];
            // `texels`: the level's scale.
            let center = [center[0] * s[0], center[1] * s[1]];
            let a = [major[0] * s[0], major[1] * s[1]];
            let b = [minor[0] * s[0], minor[1] * s[1]];
            let (conic, half) = conic(a, b, floor_ratio);
            // `index` where its arguments are small, as they are unless the
            // level is very fine (2^40 texels) and the centre far out.
            let small = |x: f64| x.abs() < (1u64 << 51) as f64;
            let common = common
                & small(center[0] - half[0] - 0.5)
                & small(center[0] + half[0] - 0.5)
                & small(center[1] - half[1] - 0.5)
                & small(center[1] + half[1] - 0.5);
            let rect = bounds(center, half, index_small);
            *level_out = level;
            *center_out = center;
            *conic_out = conic;
            *rect_out = [rect.x0, rect.y0, rect.x1, rect.y1];
            *common_out = common;
        }
    }

    /// The ellipse of the quad at `index`, when it was common.
    #[inline(always)]
    pub(crate) fn get(&self, index: usize) -> Option<Ellipse> {
        if !*self.common.get(index)? {
            return None;
        }
        let [x0, y0, x1, y1] = self.rect[index];
        Some(Ellipse {
            level: self.level[index],
            center: self.center[index],
            conic: self.conic[index],
            rect: TexelRect { x0, y0, x1, y1 },
        })
    }
}

impl Ellipse {
    /// Level, centre, conic and bounding texels (for tests).
    #[cfg(test)]
    pub(super) fn parts(&self) -> (u32, [f64; 2], [f64; 3], TexelRect) {
        (self.level, self.center, self.conic, self.rect)
    }

    /// Calls `f(j, i0, i1, dy)` for each row `j` whose texel centres
    /// `i0..i1` may lie inside (a superset by at most the rounding at each
    /// end), `dy` the row's centre less the ellipse's.
    #[inline(always)]
    fn spans(&self, mut f: impl FnMut(i64, i64, i64, f64)) {
        let [ca, cb, cc] = self.conic;
        let half_inverse = 0.5 / ca;
        // The discriminant of ca dx² + cb dy dx + (cc dy² − 1) = 0 in dx is
        // 4 ca − (4 ca cc − cb²) dy².
        let (four_ca, narrowing) = (4.0 * ca, 4.0 * ca * cc - cb * cb);
        let x0 = self.rect.x0;
        let width = self.rect.x1.saturating_sub(x0) as f64;
        // Texel i's centre is inside for i in (lo, hi), lo and hi the roots
        // less ½: the span is floor(lo) + 1 .. floor(hi) + 1, found relative
        // to the rectangle's first column, where the numbers are small and
        // non-negative once clamped (so truncation is the floor).
        let origin = self.center[0] - 0.5 - x0 as f64 + 1.0;
        // The spans of `ROWS` rows first, then their texels: the square
        // roots of a group run side by side, not each after the last row's
        // texels. (Groups of 8 made thin ellipses turned across rows faster
        // still, and round ones, 3 to 5 rows high, slower.)
        const ROWS: usize = 4;
        let mut j0 = self.rect.y0;
        while j0 < self.rect.y1 {
            // Side by side: one array per field, and whole numbers from
            // floats without a saturating conversion (every number is
            // clamped into the rectangle first; NaN takes 0).
            let (mut starts, mut ends, mut dys) = ([0i64; ROWS], [0i64; ROWS], [0.0f64; ROWS]);
            let first = j0 as f64;
            for k in 0..ROWS {
                // (`first + k`: the row's index, exactly.)
                let dy = (first + k as f64) + 0.5 - self.center[1];
                let disc = four_ca - narrowing * dy * dy;
                // A row the ellipse misses (or a NaN) has no span: a
                // negative root makes a > b.
                let root = if disc > 0.0 { disc.sqrt() } else { -1.0 };
                let mid = origin - cb * dy * half_inverse;
                let half = root * half_inverse;
                starts[k] = index_small((mid - half).max(0.0).min(width));
                ends[k] = index_small((mid + half).max(0.0).min(width));
                dys[k] = dy;
            }
            let rows = self.rect.y1.saturating_sub(j0).min(ROWS as i64) as usize;
            for k in 0..rows {
                let (a, b) = (starts[k], ends[k]);
                if a < b {
                    f(j0 + k as i64, x0 + a, x0 + b, dys[k]);
                }
            }
            j0 += ROWS as i64;
        }
    }

    /// One tile when the bounding box fits one (as [`Window::new`] reads
    /// it); otherwise the tiles holding the texels [`Ellipse::weigh`] reads,
    /// read texel by texel: the whole box's when it is small, each row's
    /// span's when not.
    pub(super) fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        if let Plan::One { x, y, .. } = source::plan(layout, self.level, self.rect) {
            return f(self.level, x, y);
        }
        if let Some(small) = self.small() {
            for (x, y) in layout.tiles_covering(self.level, small).iter() {
                f(self.level, x, y);
            }
        } else {
            self.spans(|j, i0, i1, _| {
                let row = TexelRect {
                    x0: i0,
                    y0: j,
                    x1: i1,
                    y1: j + 1,
                };
                for (x, y) in layout.tiles_covering(self.level, row).iter() {
                    f(self.level, x, y);
                }
            });
        }
        let (i, j) = self.nearest();
        let unit = TexelRect {
            x0: i,
            y0: j,
            x1: i.saturating_add(1),
            y1: j.saturating_add(1),
        };
        for (x, y) in layout.tiles_covering(self.level, unit).iter() {
            f(self.level, x, y);
        }
    }

    /// The texel under the centre: the answer when no texel centre lies
    /// inside (a point lookup between four centres, at the deepest level).
    fn nearest(&self) -> (i64, i64) {
        (
            Layout::texel_index(self.center[0]),
            Layout::texel_index(self.center[1]),
        )
    }

    pub(super) fn eval<S: TileSource + ?Sized>(&self, layout: &Pyramid, src: &S) -> [f32; 4] {
        let window = &Window::new(layout, self.level, self.rect, src);
        self.weigh(
            |j, i0, i1| (i0..i1).map(move |i| window.texel(i, j)),
            |i, j| window.texel(i, j),
        )
    }

    /// The level and the texels whose centres may lie inside.
    #[inline]
    pub(crate) fn reads(&self) -> (u32, TexelRect) {
        (self.level, self.rect)
    }

    /// The weighted mean of the texels inside: `row(j, i0, i1)` gives texels
    /// `i0..i1` of row `j`, `texel(i, j)` one texel (as a [`Window`] over the
    /// rectangle would).
    #[inline(always)]
    pub(crate) fn weigh<P: Borrow<[u8; 4]>, R: Iterator<Item = P>>(
        &self,
        row: impl Fn(i64, i64, i64) -> R,
        texel: impl Fn(i64, i64) -> [u8; 4],
    ) -> [f32; 4] {
        let [ca, cb, cc] = self.conic;
        // Sums in f32: at most a few hundred weights, each below 1. The
        // weights' total is the alpha sum plus what translucent texels'
        // weights lack of it (see `Sums`).
        let mut sums: Sums = ([0.0f32; 4], 0.0f32);
        if let Some(TexelRect { x0, y0, x1, y1 }) = self.small() {
            // Every texel of the box, r² from its own offsets (those outside
            // weigh 0): no spans' square roots, and rows and texels of a
            // count the same for the lookups of a grid.
            let dx = x0 as f64 + 0.5 - self.center[0];
            for j in y0..y1 {
                let dy = j as f64 + 0.5 - self.center[1];
                let radii = Direct {
                    dx,
                    ca,
                    row: (cb * dy, cc * dy * dy),
                };
                sums = weigh_row(row(j, x0, x1), radii, sums);
            }
        } else {
            self.spans(
                #[inline(always)]
                |j, i0, i1, dy| {
                    let dx = i0 as f64 + 0.5 - self.center[0];
                    // r² along the row by differences: going from dx to dx + 1 adds
                    // ca (2 dx + 1) + cb dy, which itself grows by 2 ca.
                    let radii = Differences {
                        r2: (ca * dx + cb * dy) * dx + cc * dy * dy,
                        step: ca * (2.0 * dx + 1.0) + cb * dy,
                        bend: 2.0 * ca,
                    };
                    sums = weigh_row(row(j, i0, i1), radii, sums);
                },
            );
        }
        let (sum, lacking) = sums;
        let total = sum[3] + lacking;
        if !(total > 0.0 && total < f32::INFINITY) {
            let (i, j) = self.nearest();
            return decode(texel(i, j));
        }
        sum.map(|s| s / total)
    }

    /// The texels whose centres lie within the ellipse's bounding box
    /// (`rect` less the texel it adds at each side), when it is at most
    /// [`SMALL`] texels across each way, as a magnified or barely minified
    /// texture's are: then every texel of it is weighed (its r² from its
    /// own offsets) rather than the spans of its rows.
    #[inline(always)]
    fn small(&self) -> Option<TexelRect> {
        let r = self.rect;
        // (`lo ≤ hi`: the difference as unsigned is their distance.)
        let fits = |lo: i64, hi: i64| hi.wrapping_sub(lo) as u64 <= SMALL + 2;
        (fits(r.x0, r.x1) & fits(r.y0, r.y1)).then(|| TexelRect {
            x0: r.x0.saturating_add(1),
            y0: r.y0.saturating_add(1),
            x1: r.x1.saturating_sub(1),
            y1: r.y1.saturating_sub(1),
        })
    }
}

/// `N` lookups' small ellipses at one level (see [`Ellipses::small_lanes`]),
/// weighed side by side: lane by lane the arithmetic of [`Ellipse::weigh`]
/// over the ellipse's box, in the same order, so the same values.
pub(crate) struct SmallLanes<const N: usize> {
    level: u32,
    /// Each lane's box: its first column and row, width and height (at
    /// least 1).
    x0: [i64; N],
    y0: [i64; N],
    width: [i64; N],
    height: [i64; N],
    /// The first column's offset from the centre, and the centre's row.
    dx0: [f64; N],
    cy: [f64; N],
    /// The conics' terms, lane by lane.
    ca: [f64; N],
    cb: [f64; N],
    cc: [f64; N],
    /// Each lane's `rect` (the texels its lookup may read).
    rects: [TexelRect; N],
}

impl Ellipses {
    /// Sets `lanes` to the ellipses of lookups `at..at + N` side by side,
    /// when every one was common, is [`Ellipse::small`] with a box of at
    /// least one texel, and all are at one level; else returns false (and
    /// `lanes` holds nothing of meaning). (Filled in place: returned, the
    /// lanes were copied once more.)
    #[inline(always)]
    pub(crate) fn small_lanes<const N: usize>(&self, at: usize, lanes: &mut SmallLanes<N>) -> bool {
        self.fill_small_lanes(at, lanes).is_some()
    }

    #[inline(always)]
    fn fill_small_lanes<const N: usize>(&self, at: usize, lanes: &mut SmallLanes<N>) -> Option<()> {
        // One check of each array's length, then none per lane.
        let end = at.checked_add(N)?;
        let common = self.common.get(at..end)?.first_chunk::<N>()?;
        let levels = self.level.get(at..end)?.first_chunk::<N>()?;
        let centers = self.center.get(at..end)?.first_chunk::<N>()?;
        let conics = self.conic.get(at..end)?.first_chunk::<N>()?;
        let rects = self.rect.get(at..end)?.first_chunk::<N>()?;
        let level = levels[0];
        // `Ellipse::small`'s box, whose saturations a common lane's indices
        // (below 2^51 in magnitude) never reach: its width and height.
        // Wrapping throughout: a lane that is not common has indices of no
        // meaning, and is asked before its `common` is.
        let size = |[x0, y0, x1, y1]: [i64; 4]| {
            let less_two = |hi: i64, lo: i64| hi.wrapping_sub(lo).wrapping_sub(2);
            (less_two(x1, x0), less_two(y1, y0))
        };
        let fits = |n: i64| (1..=SMALL as i64).contains(&n);
        let small = |k: usize| {
            let (width, height) = size(rects[k]);
            common[k] & (levels[k] == level) & fits(width) & fits(height)
        };
        // The first lane alone first: a block of larger ellipses stops there.
        if !small(0) {
            return None;
        }
        let mut all = true;
        lanes.level = level;
        for k in 0..N {
            let [x0, y0, x1, y1] = rects[k];
            let (width, height) = size(rects[k]);
            lanes.x0[k] = x0.wrapping_add(1);
            lanes.y0[k] = y0.wrapping_add(1);
            lanes.width[k] = width;
            lanes.height[k] = height;
            // As `weigh` finds them.
            lanes.dx0[k] = lanes.x0[k] as f64 + 0.5 - centers[k][0];
            lanes.cy[k] = centers[k][1];
            [lanes.ca[k], lanes.cb[k], lanes.cc[k]] = conics[k];
            lanes.rects[k] = TexelRect { x0, y0, x1, y1 };
            all &= small(k);
        }
        all.then_some(())
    }
}

impl<const N: usize> SmallLanes<N> {
    fn new() -> Self {
        SmallLanes {
            level: 0,
            x0: [0; N],
            y0: [0; N],
            width: [0; N],
            height: [0; N],
            dx0: [0.0; N],
            cy: [0.0; N],
            ca: [0.0; N],
            cb: [0.0; N],
            cc: [0.0; N],
            rects: [NO_RECT; N],
        }
    }
}

/// A rectangle of no texels, to fill lanes before they are set.
const NO_RECT: TexelRect = TexelRect {
    x0: 0,
    y0: 0,
    x1: 0,
    y1: 0,
};

/// What blocks of lanes side by side are worked out in, kept from block to
/// block of a batch: made afresh for each block, the larger lanes (1.1 KB
/// for 8) and their weights (1 KB) were copied and cleared each time, 2% of
/// a lookup's instructions at anisotropy 8.
pub(crate) struct LaneScratch<const N: usize> {
    pub(crate) small: SmallLanes<N>,
    pub(crate) spans: SpanLanes<N>,
    pub(crate) weights: LaneWeights<N>,
}

impl<const N: usize> LaneScratch<N> {
    pub(crate) fn new() -> Self {
        LaneScratch {
            small: SmallLanes::new(),
            spans: SpanLanes::new(),
            weights: [[0.0; N]; SPAN_WIDTH],
        }
    }
}

/// The weights of a row's texels, lanes side by side: each written before
/// it is read, so never cleared.
pub(crate) type LaneWeights<const N: usize> = [[f32; N]; SPAN_WIDTH];

/// Lookups' ellipses weighed side by side, `N` lanes at one level, over
/// texels that are all opaque.
pub(crate) trait OpaqueLanes<const N: usize> {
    /// The lanes' level.
    fn level(&self) -> u32;

    /// Each lane's `rect`, as [`Ellipse::reads`] gives it: none empty (at
    /// least one texel wide and high).
    fn rects(&self) -> &[TexelRect; N];

    /// Room the weighing works in, kept from block to block (see
    /// [`LaneScratch`]).
    type Room;

    /// [`Ellipse::weigh`] of each lane, bit for bit: `row(k, j, i0, i1)`
    /// gives lane `k`'s texels `i0..i1` of row `j`, as bytes or decoded.
    /// `None` when a lane's weights do not sum to a positive finite total
    /// (`weigh` then reads the nearest texel), or a row is not all there.
    fn weigh_opaque<'t, T: OpaqueTexel + 't>(
        &self,
        row: impl Fn(usize, i64, i64, i64) -> &'t [T],
        room: &mut Self::Room,
    ) -> Option<[[f32; 4]; N]>;
}

/// An opaque texel as [`Ellipse::weigh`] adds it: premultiplied linear RGBA,
/// the values of [`decode`].
pub(crate) trait OpaqueTexel {
    fn linear(&self) -> [f32; 4];
}

impl OpaqueTexel for [u8; 4] {
    /// Its bytes read as one word and shifted out: more instructions than
    /// three loads of a byte, and faster (4% at anisotropy 8), the loop's
    /// loads being what it waits on, it seems.
    #[inline(always)]
    fn linear(&self) -> [f32; 4] {
        let bits = u32::from_le_bytes(*self);
        [
            DECODE[(bits & 0xff) as usize],
            DECODE[(bits >> 8 & 0xff) as usize],
            DECODE[(bits >> 16 & 0xff) as usize],
            1.0,
        ]
    }
}

/// A tile's texels decoded ([`decode`] of each: of an opaque texel exactly
/// the table's values and 1), one load a texel instead of a load and three
/// look-ups.
impl OpaqueTexel for [f32; 4] {
    #[inline(always)]
    fn linear(&self) -> [f32; 4] {
        *self
    }
}

/// Each lane's sums divided by its total, as [`Ellipse::weigh`] ends with
/// nothing lacking (all opaque); `None` unless every total is positive and
/// finite.
#[inline(always)]
fn means<const N: usize>(mut sums: [[f32; 4]; N]) -> Option<[[f32; 4]; N]> {
    let mut totals = [0.0f32; N];
    let mut positive = true;
    for (total, sum) in totals.iter_mut().zip(&sums) {
        *total = sum[3] + 0.0;
        positive &= *total > 0.0 && *total < f32::INFINITY;
    }
    if !positive {
        return None;
    }
    for (sum, total) in sums.iter_mut().zip(totals) {
        for s in sum {
            *s /= total;
        }
    }
    Some(sums)
}

impl<const N: usize> OpaqueLanes<N> for SmallLanes<N> {
    /// None: its box of weights (512 bytes for 8 lanes) on the stack cost
    /// less than kept in the room (392.8 against 404.8 instructions a
    /// lookup at ratio 1).
    type Room = ();

    #[inline(always)]
    fn level(&self) -> u32 {
        self.level
    }

    #[inline(always)]
    fn rects(&self) -> &[TexelRect; N] {
        &self.rects
    }

    /// The weights of the widest and tallest box first, lanes side by side
    /// (each lane's outside its own box unused); then each lane's texels,
    /// row by row as `weigh` adds them.
    #[inline(always)]
    fn weigh_opaque<'t, T: OpaqueTexel + 't>(
        &self,
        row: impl Fn(usize, i64, i64, i64) -> &'t [T],
        (): &mut (),
    ) -> Option<[[f32; 4]; N]> {
        let width = self
            .width
            .iter()
            .fold(0, |a, &b| a.max(b))
            .min(SMALL as i64);
        let height = self
            .height
            .iter()
            .fold(0, |a, &b| a.max(b))
            .min(SMALL as i64);
        // By row, then column, then lane.
        let mut weights = [[[0.0f32; N]; SMALL as usize]; SMALL as usize];
        for (r, weights) in (0..height).zip(&mut weights) {
            let (mut row0, mut row1, mut dx) = ([0.0f64; N], [0.0f64; N], self.dx0);
            for k in 0..N {
                let dy = (self.y0[k] + r) as f64 + 0.5 - self.cy[k];
                row0[k] = self.cb[k] * dy;
                row1[k] = self.cc[k] * dy * dy;
            }
            for (_, weights) in (0..width).zip(weights) {
                for k in 0..N {
                    // `Direct::next`.
                    let d = dx[k];
                    dx[k] += 1.0;
                    weights[k] = weight((self.ca[k] * d + row0[k]) * d + row1[k]);
                }
            }
        }
        let mut sums = [[0.0f32; 4]; N];
        for (k, sums) in sums.iter_mut().enumerate() {
            // Kept in registers through the lane's texels.
            let mut sum = [0.0f32; 4];
            let (x0, x1) = (self.x0[k], self.x0[k] + self.width[k]);
            for (r, weights) in (0..self.height[k]).zip(weights.iter()) {
                for (p, weights) in row(k, self.y0[k] + r, x0, x1).iter().zip(weights) {
                    let w = weights[k];
                    // As `weigh_row` adds it.
                    for (sum, p) in sum.iter_mut().zip(p.linear()) {
                        *sum += w * p;
                    }
                }
            }
            *sums = sum;
        }
        means(sums)
    }
}

/// Rows of the tallest rectangle [`SpanLanes`] takes: lanes whose ellipses
/// cross more go one by one (at anisotropy 8 a rectangle is 4 to 12 rows
/// high, 16 to 20 wide).
const SPAN_ROWS: i64 = 16;
/// Columns of the widest rectangle [`SpanLanes`] takes.
const SPAN_WIDTH: usize = 32;

/// `N` lookups' larger ellipses at one level (see [`Ellipses::span_lanes`]),
/// weighed side by side: each lane's rows as [`Ellipse::spans`] finds their
/// spans and [`Ellipse::weigh`] walks them, r² by the same differences.
pub(crate) struct SpanLanes<const N: usize> {
    level: u32,
    /// Each lane's rectangle's first column and row, and its height.
    x0: [i64; N],
    y0: [i64; N],
    height: [i64; N],
    /// Terms of `spans`, lane by lane: the rectangle's width, the centre's
    /// offset into it, the discriminant's terms and `0.5 / ca`.
    width: [f64; N],
    origin: [f64; N],
    four_ca: [f64; N],
    narrowing: [f64; N],
    half_inverse: [f64; N],
    /// The centre and the conic's terms.
    center: [[f64; 2]; N],
    conic: [[f64; 3]; N],
    /// Each lane's `rect` (the texels its lookup may read).
    rects: [TexelRect; N],
}

impl Ellipses {
    /// Sets `lanes` to the ellipses of lookups `at..at + N` side by side,
    /// when every one was common, is not [`Ellipse::small`], has a rectangle
    /// at most [`SPAN_ROWS`] high and [`SPAN_WIDTH`] wide, and all are at
    /// one level; else returns false (and `lanes` holds nothing of meaning).
    #[inline(always)]
    pub(crate) fn span_lanes<const N: usize>(&self, at: usize, lanes: &mut SpanLanes<N>) -> bool {
        self.fill_span_lanes(at, lanes).is_some()
    }

    #[inline(always)]
    fn fill_span_lanes<const N: usize>(&self, at: usize, lanes: &mut SpanLanes<N>) -> Option<()> {
        lanes.level = self.get(at)?.level;
        for k in 0..N {
            let e = self.get(at.checked_add(k)?)?;
            let height = e.rect.y1.wrapping_sub(e.rect.y0);
            let width = e.rect.x1.wrapping_sub(e.rect.x0);
            let fits = (1..=SPAN_ROWS).contains(&height) & (1..=SPAN_WIDTH as i64).contains(&width);
            if e.level != lanes.level || e.small().is_some() || !fits {
                return None;
            }
            // As `spans` finds them.
            let [ca, cb, cc] = e.conic;
            lanes.x0[k] = e.rect.x0;
            lanes.y0[k] = e.rect.y0;
            lanes.height[k] = height;
            lanes.width[k] = e.rect.x1.saturating_sub(e.rect.x0) as f64;
            lanes.origin[k] = e.center[0] - 0.5 - e.rect.x0 as f64 + 1.0;
            lanes.four_ca[k] = 4.0 * ca;
            lanes.narrowing[k] = 4.0 * ca * cc - cb * cb;
            lanes.half_inverse[k] = 0.5 / ca;
            lanes.center[k] = e.center;
            lanes.conic[k] = e.conic;
            lanes.rects[k] = e.rect;
        }
        Some(())
    }
}

impl<const N: usize> SpanLanes<N> {
    fn new() -> Self {
        SpanLanes {
            level: 0,
            x0: [0; N],
            y0: [0; N],
            height: [0; N],
            width: [0.0; N],
            origin: [0.0; N],
            four_ca: [0.0; N],
            narrowing: [0.0; N],
            half_inverse: [0.0; N],
            center: [[0.0; 2]; N],
            conic: [[0.0; 3]; N],
            rects: [NO_RECT; N],
        }
    }
}

impl<const N: usize> OpaqueLanes<N> for SpanLanes<N> {
    type Room = LaneWeights<N>;

    #[inline(always)]
    fn level(&self) -> u32 {
        self.level
    }

    #[inline(always)]
    fn rects(&self) -> &[TexelRect; N] {
        &self.rects
    }

    /// Row by row of the rectangles, the lanes side by side: each lane's
    /// span of the row as `spans` finds it (a row it misses, or past its
    /// rectangle, has none), then the weights of the widest span's texels,
    /// lanes side by side (each lane's past its own span unused), then each
    /// lane's texels, as `weigh` adds them. (Rows a lane has no span in add
    /// nothing, as in `weigh`.)
    #[inline(always)]
    fn weigh_opaque<'t, T: OpaqueTexel + 't>(
        &self,
        row: impl Fn(usize, i64, i64, i64) -> &'t [T],
        weights: &mut LaneWeights<N>,
    ) -> Option<[[f32; 4]; N]> {
        let mut sums = [[0.0f32; 4]; N];
        let height = self.height.iter().fold(0, |a, &b| a.max(b)).min(SPAN_ROWS);
        for r in 0..height {
            let (mut start, mut len) = ([0i64; N], [0i64; N]);
            let (mut r2, mut step, mut bend) = ([0.0f64; N], [0.0f64; N], [0.0f64; N]);
            for k in 0..N {
                // `spans`' arithmetic, for row `j`.
                let j = self.y0[k] + r;
                let dy = j as f64 + 0.5 - self.center[k][1];
                let disc = self.four_ca[k] - self.narrowing[k] * dy * dy;
                let root = if disc > 0.0 { disc.sqrt() } else { -1.0 };
                let [ca, cb, cc] = self.conic[k];
                let mid = self.origin[k] - cb * dy * self.half_inverse[k];
                let half = root * self.half_inverse[k];
                let a = index_small((mid - half).max(0.0).min(self.width[k]));
                let b = index_small((mid + half).max(0.0).min(self.width[k]));
                len[k] = if r < self.height[k] && a < b {
                    b - a
                } else {
                    0
                };
                start[k] = self.x0[k] + a;
                // `weigh`'s differences from the span's first texel.
                let dx = start[k] as f64 + 0.5 - self.center[k][0];
                r2[k] = (ca * dx + cb * dy) * dx + cc * dy * dy;
                step[k] = ca * (2.0 * dx + 1.0) + cb * dy;
                bend[k] = 2.0 * ca;
            }
            let width = len.iter().fold(0, |a, &b| a.max(b)).min(SPAN_WIDTH as i64);
            for (_, weights) in (0..width).zip(weights.iter_mut()) {
                for k in 0..N {
                    // `Differences::next`.
                    let x = r2[k];
                    r2[k] += step[k];
                    step[k] += bend[k];
                    weights[k] = weight(x);
                }
            }
            for (k, sum) in sums.iter_mut().enumerate() {
                if len[k] == 0 {
                    continue;
                }
                let j = self.y0[k] + r;
                let texels = row(k, j, start[k], start[k] + len[k]);
                if texels.len() as i64 != len[k] {
                    return None;
                }
                // Kept in registers through the row.
                let mut s = *sum;
                for (p, weights) in texels.iter().zip(weights.iter()) {
                    let w = weights[k];
                    // As `weigh_row` adds it.
                    for (s, p) in s.iter_mut().zip(p.linear()) {
                        *s += w * p;
                    }
                }
                *sum = s;
            }
        }
        means(sums)
    }
}

/// The widest and tallest box whose texels are all weighed (see
/// [`Ellipse::small`]): the round ellipse of variance 1, the
/// reconstruction's, spans 2 (its centres within one texel of the centre).
const SMALL: u64 = 4;

/// The r² of a row's texels, one after the other.
trait Radii {
    fn next(&mut self) -> f64;
}

/// r² by differences (see [`Ellipse::weigh`]).
#[derive(Clone, Copy)]
struct Differences {
    r2: f64,
    step: f64,
    bend: f64,
}

impl Radii for Differences {
    #[inline(always)]
    fn next(&mut self) -> f64 {
        let r2 = self.r2;
        self.r2 += self.step;
        self.step += self.bend;
        r2
    }
}

/// r² of each texel from its own offset `dx` (growing by 1), `row` the terms
/// of the row's `dy`: `(ca dx + cb dy) dx + cc dy²`.
#[derive(Clone, Copy)]
struct Direct {
    dx: f64,
    ca: f64,
    row: (f64, f64),
}

impl Radii for Direct {
    #[inline(always)]
    fn next(&mut self) -> f64 {
        let dx = self.dx;
        self.dx += 1.0;
        (self.ca * dx + self.row.0) * dx + self.row.1
    }
}

/// A lookup's running sums: of weighted texels, and of what the weights of
/// translucent texels lack of their weighted alpha (`w − w·a`), so that the
/// weights' total is `sum[3]` plus it: an opaque texel adds nothing to it,
/// and no total is kept beside the alpha sum for the map's opaque texels.
type Sums = ([f32; 4], f32);

/// `sums` with a row's texels added, `radii` their r². Opaque texels are
/// decoded here; from the first translucent one on the row goes to
/// [`weigh_translucent`], so that the loop holds no call (around which its
/// sums would be kept in memory).
#[inline(always)]
fn weigh_row(
    mut texels: impl Iterator<Item = impl Borrow<[u8; 4]>>,
    mut radii: impl Radii,
    (mut sum, lacking): Sums,
) -> Sums {
    while let Some(p) = texels.next() {
        // Read by reference, byte by byte (a copy is one load, then shifts).
        let p = p.borrow();
        let w = weight(radii.next());
        if p[3] != 255 {
            return weigh_translucent(*p, w, texels, radii, (sum, lacking));
        }
        // `decode` of an opaque texel.
        let p = [
            DECODE[p[0] as usize],
            DECODE[p[1] as usize],
            DECODE[p[2] as usize],
            1.0,
        ];
        for k in 0..4 {
            sum[k] += w * p[k];
        }
    }
    (sum, lacking)
}

/// [`weigh_row`] from texel `p` (of weight `w`) on, given the sums so far.
#[cold]
#[inline(never)]
fn weigh_translucent(
    p: [u8; 4],
    w: f32,
    texels: impl Iterator<Item = impl Borrow<[u8; 4]>>,
    mut radii: impl Radii,
    (mut sum, mut lacking): Sums,
) -> Sums {
    let mut add = |p: [u8; 4], w: f32| {
        let p = decode(p);
        for k in 0..4 {
            sum[k] += w * p[k];
        }
        lacking += w - w * p[3];
    };
    add(p, w);
    for p in texels {
        let w = weight(radii.next());
        add(*p.borrow(), w);
    }
    (sum, lacking)
}

/// [`Layout::texel_index`], without its clamps and correction where the
/// coordinate is small: adding 1.5 · 2^52 rounds it to an integer, which is
/// then the low bits of the sum.
#[inline(always)]
fn index(x: f64) -> i64 {
    if x.abs() >= (1u64 << 51) as f64 || x.is_nan() {
        return Layout::texel_index(x);
    }
    index_small(x)
}

/// [`index`] of an `x` with `|x| < 2^51` (any other `x` gives a number
/// of no meaning, without a panic: lanes that are not common compute it too).
#[inline(always)]
fn index_small(x: f64) -> i64 {
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let y = x + ROUND;
    let k = (y.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    if y - ROUND > x { k.wrapping_sub(1) } else { k }
}

/// Intervals of [`WEIGHTS`] over `r² ∈ [0, 1]`.
const STEPS: usize = 2048;

/// `exp(−ALPHA r²) − exp(−ALPHA)` at `r² = k / STEPS` and its slope per
/// step there, read at the nearest knot along its tangent: a call to `exp`
/// per texel cost more than the rest of the texel's work. In `f32`, as the
/// sums are: within 1.7e-7 of the exponentials (a table of `f64` was within
/// 1.2e-7, 1.5e-7 once its weight was made `f32`), half the memory, and
/// the last steps from the table to the sums `f32` arithmetic, with no
/// conversion between. Knots past
/// `STEPS` are never read: they make the table a power of two long, so that
/// masking the index bounds it. Values and slopes are in two arrays, so that
/// a knot's index addresses both without a shift.
static WEIGHTS: Weights = weights();

/// [`WEIGHTS`]' length.
const KNOTS: usize = 2 * STEPS;

struct Weights {
    value: [f32; KNOTS],
    slope: [f32; KNOTS],
}

/// The weight of a texel centre at `r²`: zero from the rim out, so that a
/// span's ends (rounded outwards) need no test. `r²` is finite (a quadratic
/// form of finite numbers) and not negative but for rounding (a positive
/// definite form, summed by differences along a row): a rounding below 0
/// reads the first knot, as 0 does, so no lower clamp is needed. (NaN, which
/// does not occur, would read the rim's zero.)
#[inline(always)]
fn weight(r2: f64) -> f32 {
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let x = r2.min(1.0) * STEPS as f64;
    // The nearest knot: adding 1.5 · 2^52 rounds x to an integer, which is
    // then the low bits of the sum (no conversion instruction), and at most
    // STEPS: the mask changes nothing, but for the compiler bounds it.
    let y = x + ROUND;
    let k = y.to_bits() as usize & (KNOTS - 1);
    WEIGHTS.value[k] + WEIGHTS.slope[k] * (x - (y - ROUND)) as f32
}

/// `e^−x` for `x ∈ [0, ALPHA]`, by its series (`exp` is not `const`).
const fn exp_neg(x: f64) -> f64 {
    let (mut term, mut sum, mut n) = (1.0f64, 1.0f64, 1);
    while n < 40 {
        term = term * -x / n as f64;
        sum += term;
        n += 1;
    }
    sum
}

const fn weights() -> Weights {
    let rim = exp_neg(ALPHA);
    let mut table = Weights {
        value: [0.0; KNOTS],
        slope: [0.0; KNOTS],
    };
    let mut k = 0;
    while k <= STEPS {
        let e = exp_neg(ALPHA * k as f64 / STEPS as f64);
        table.value[k] = (e - rim) as f32;
        table.slope[k] = (-ALPHA / STEPS as f64 * e) as f32;
        k += 1;
    }
    // Exactly zero at the rim, where every r² ≥ 1 lands.
    table.value[STEPS] = 0.0;
    table
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The table follows the exponential it replaces.
        #[test]
        fn weights_are_the_exponential(r2 in 0.0f64..1.0) {
            let want = (-ALPHA * r2).exp() - (-ALPHA).exp();
            let got = f64::from(weight(r2));
            prop_assert!((got - want).abs() <= 1.7e-7, "{} vs {}", got, want);
            prop_assert!(weight(r2) >= 0.0);
        }
    }

    /// Eigenvalues and the unit eigenvector of the larger, of a symmetric
    /// 2 × 2 matrix `[[p, q], [q, r]]`, by the characteristic polynomial.
    fn eigen((p, q, r): (f64, f64, f64)) -> (f64, f64, [f64; 2]) {
        let mean = 0.5 * (p + r);
        let spread = (0.25 * (p - r) * (p - r) + q * q).sqrt();
        let big = mean + spread;
        let v = if q.abs() > 1e-300 {
            [q, big - p]
        } else if p >= r {
            [1.0, 0.0]
        } else {
            [0.0, 1.0]
        };
        let n = v[0].hypot(v[1]);
        (big, mean - spread, [v[0] / n, v[1] / n])
    }

    proptest! {
        /// The conic's ellipse is Σ = J Jᵀ with its larger eigenvalue kept
        /// (and its axis), its smaller raised to the larger of the cap's
        /// floor and the reconstruction's; the unit circle of variance 1 when
        /// even the larger is below it.
        #[test]
        fn the_ellipse_is_sigma_with_its_smaller_eigenvalue_raised(
            a in prop::array::uniform2(-40.0f64..40.0),
            b in prop::array::uniform2(-40.0f64..40.0),
            max_anisotropy in 1.0f64..64.0,
        ) {
            let (big, small, axis) = eigen((
                0.25 * (a[0] * a[0] + b[0] * b[0]),
                0.25 * (a[0] * a[1] + b[0] * b[1]),
                0.25 * (a[1] * a[1] + b[1] * b[1]),
            ));
            let ([ca, cb, cc], half) = conic(a, b, floor_ratio(max_anisotropy));
            // Σ' is the inverse of the conic's matrix [[ca, cb/2], [cb/2, cc]].
            let det = ca * cc - 0.25 * cb * cb;
            let sigma = (cc / det, -0.5 * cb / det, ca / det);
            let (got_big, got_small, got_axis) = eigen(sigma);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1.0);
            if big < RECONSTRUCTION {
                prop_assert!(close(got_big, 1.0) && close(got_small, 1.0), "{:?}", sigma);
            } else {
                let want_small = small.max(big / (max_anisotropy * max_anisotropy)).max(RECONSTRUCTION);
                prop_assert!(close(got_big, big), "{} vs {}", got_big, big);
                prop_assert!(close(got_small, want_small), "{} vs {}", got_small, want_small);
                if big > 1.001 * want_small {
                    // The same major axis (up to its sign).
                    let dot = (axis[0] * got_axis[0] + axis[1] * got_axis[1]).abs();
                    prop_assert!(dot > 1.0 - 1e-9, "axes {:?} vs {:?}", axis, got_axis);
                }
            }
            prop_assert!(close(half[0], sigma.0.sqrt()) && close(half[1], sigma.2.sqrt()));
        }
    }

    proptest! {
        #[test]
        fn index_is_the_texel_index(x in prop::num::f64::ANY, small in -1e6f64..1e6) {
            prop_assert_eq!(index(x), Layout::texel_index(x));
            prop_assert_eq!(index(small), Layout::texel_index(small));
            let k = small as i64 as f64;
            prop_assert_eq!(index(k), Layout::texel_index(k));
        }
    }

    /// Lanes side by side weigh as each lookup's `weigh` alone, bit for bit,
    /// small ellipses' and larger ones', over opaque texels: eight ellipses
    /// of one shape (up to 24 texels long, turned any way, some jittered),
    /// their centres a step apart.
    #[test]
    fn lanes_weigh_as_each_lookup_alone() {
        use proptest::test_runner::{Config, TestRunner};
        // An opaque texture of `SIDE` x `SIDE` texels, every lane's inside.
        const SIDE: i64 = 160;
        let texel = |i: i64, j: i64| {
            let h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            let b = h.rotate_left(29).to_le_bytes();
            [b[0], b[1], b[2], 255]
        };
        let texels: Vec<[u8; 4]> = (0..SIDE * SIDE)
            .map(|k| texel(k % SIDE, k / SIDE))
            .collect();
        let decoded: Vec<[f32; 4]> = texels.iter().map(|&p| decode(p)).collect();
        let at = |j: i64, i0: i64, i1: i64| (j * SIDE + i0) as usize..(j * SIDE + i1) as usize;
        let row = |j: i64, i0: i64, i1: i64| &texels[at(j, i0, i1)];
        let strategy = (
            prop::array::uniform2(60.0f64..100.0),
            0.3f64..24.0,
            0.3f64..3.0,
            0.0f64..std::f64::consts::PI,
            prop::array::uniform2(-2.0f64..2.0),
            prop::array::uniform8(0.9f64..1.1),
        );
        let taken = std::cell::Cell::new([0usize; 2]);
        let mut runner = TestRunner::new(Config {
            cases: 2048,
            ..Config::default()
        });
        runner
            .run(&strategy, |(center, major, minor, angle, step, jitter)| {
                let (s, c) = angle.sin_cos();
                let mut ellipses = Ellipses::default();
                for (k, grow) in jitter.into_iter().enumerate() {
                    let a = [major * grow * c, major * grow * s];
                    let b = [-minor * s, minor * c];
                    let center = [
                        center[0] + k as f64 * step[0],
                        center[1] + k as f64 * step[1],
                    ];
                    let (conic, half) = conic(a, b, floor_ratio(8.0));
                    let r = bounds(center, half, index_small);
                    ellipses.level.push(0);
                    ellipses.center.push(center);
                    ellipses.conic.push(conic);
                    ellipses.rect.push([r.x0, r.y0, r.x1, r.y1]);
                    ellipses.common.push(true);
                }
                let alone: [[f32; 4]; 8] = std::array::from_fn(|k| {
                    let e = ellipses.get(k).unwrap();
                    e.weigh(|j, i0, i1| row(j, i0, i1).iter(), texel)
                });
                let bytes = |_: usize, j: i64, i0: i64, i1: i64| row(j, i0, i1);
                let decoded = |_: usize, j: i64, i0: i64, i1: i64| &decoded[at(j, i0, i1)];
                let mut scratch = LaneScratch::<8>::new();
                let small = ellipses.small_lanes(0, &mut scratch.small);
                let spans = ellipses.span_lanes(0, &mut scratch.spans);
                prop_assert!(!(small && spans));
                // From the texels' bytes, then from them decoded.
                let side_by_side = if small {
                    let small = &scratch.small;
                    let values = [
                        small.weigh_opaque(bytes, &mut ()),
                        small.weigh_opaque(decoded, &mut ()),
                    ];
                    (values, 0)
                } else if spans {
                    let (spans, weights) = (&scratch.spans, &mut scratch.weights);
                    let values = [
                        spans.weigh_opaque(bytes, weights),
                        spans.weigh_opaque(decoded, weights),
                    ];
                    (values, 1)
                } else {
                    return Ok(());
                };
                let ([Some(values), Some(from_decoded)], kind) = side_by_side else {
                    return Err(TestCaseError::fail("no values"));
                };
                let mut t = taken.get();
                t[kind] += 1;
                taken.set(t);
                for ((got, decoded), want) in values.iter().zip(&from_decoded).zip(&alone) {
                    prop_assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits));
                    prop_assert_eq!(decoded.map(f32::to_bits), want.map(f32::to_bits));
                }
                Ok(())
            })
            .unwrap();
        // (Of 2,048 cases, about 330 small and 1,160 larger.)
        let taken = taken.get();
        assert!(taken[0] >= 200 && taken[1] >= 200, "{taken:?}");
    }

    /// The bound [`WEIGHTS`] states, over a fine sweep (whose worst is
    /// 1.66e-7).
    #[test]
    fn weights_stay_within_their_bound() {
        let worst = (0..=1_000_000)
            .map(|k| k as f64 / 1e6)
            .map(|r2| (f64::from(weight(r2)) - ((-ALPHA * r2).exp() - (-ALPHA).exp())).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1.7e-7, "{worst:e}");
    }

    #[test]
    fn weights_fall_to_zero_at_the_rim() {
        assert_eq!(WEIGHTS.value[STEPS], 0.0);
        assert!((f64::from(WEIGHTS.value[0]) - (1.0 - (-ALPHA).exp())).abs() < 6e-8);
        assert!(weight(1.0 - 1e-12) < 1e-9);
        for outside in [1.0, 1.0 + 1e-12, 1.5, 1e300, f64::INFINITY] {
            assert_eq!(weight(outside), 0.0, "r² = {outside}");
        }
        // Rounding below zero: the first knot, along its tangent.
        assert_eq!(weight(-1e-12), WEIGHTS.value[0]);
    }
}
