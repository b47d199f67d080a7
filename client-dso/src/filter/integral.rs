//! Row integrals of a tile, so that a box average costs the rows a quad spans
//! rather than the texels it covers.
//!
//! By Green's theorem the sum of a function `f` over a polygon is the
//! boundary integral `∮ F dy`, where `F(x, y)` is `f` integrated along its
//! row from the row's start. Texels are constant squares, so along a row `F`
//! is piecewise linear and its integral `G` piecewise quadratic: a table of
//! `G` at the texel corners of every row gives the integral of `F` over any
//! stretch of a row at once, and each edge of the polygon costs one step per
//! row it crosses. The sums are exactly those of weighing each texel by the
//! area of it the polygon covers (see `coverage`, the reference the tests
//! hold this to), up to rounding.
//!
//! The table is in `f64`: `G` grows with the square of the row's length (to
//! about 35,000 across a tile), and differences of nearby values of it are
//! what the sums are made of.

use super::round::floor;
use crate::colour::decode;

/// The pixels of a tile a row walk reads, per axis the first and the last
/// (inclusive): past them the picture repeats them, as past a clamped edge
/// of a level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Extent {
    pub cols: [usize; 2],
    pub rows: [usize; 2],
}

impl Extent {
    /// Every pixel of the tile.
    pub const WHOLE: Extent = Extent {
        cols: [0, usize::MAX],
        rows: [0, usize::MAX],
    };

    /// Cut to a tile `side` pixels across (`side` > 0), and never empty.
    #[inline(always)]
    fn within(self, side: usize) -> Extent {
        let cut = |[a, b]: [usize; 2]| {
            let b = b.min(side - 1);
            [a.min(b), b]
        };
        Extent {
            cols: cut(self.cols),
            rows: cut(self.rows),
        }
    }
}

/// `G` of every pixel row of one tile, at the `side + 1` texel corners of
/// the row, per channel (premultiplied linear RGBA).
#[derive(Debug)]
pub struct RowIntegrals {
    side: usize,
    corners: Box<[[f64; 4]]>,
}

impl RowIntegrals {
    /// The table of a tile's `side × side` RGBA8 pixels (texels decoded to
    /// linear light, as the filters read them).
    pub fn new(texels: &[u8], side: usize) -> RowIntegrals {
        let mut corners = Vec::with_capacity((side + 1) * side);
        // (`max`: a zero side has no rows, and `chunks_exact` no zero chunks.)
        for row in texels.chunks_exact(side.max(1) * 4).take(side) {
            // `along` is F at the texel's left corner; `g` is G there.
            let (mut g, mut along) = ([0.0f64; 4], [0.0f64; 4]);
            corners.push(g);
            for p in row.as_chunks::<4>().0 {
                let t = decode(*p);
                for k in 0..4 {
                    let t = t[k] as f64;
                    g[k] += along[k] + 0.5 * t;
                    along[k] += t;
                }
                corners.push(g);
            }
        }
        // A short buffer (never from the cache, whose tiles are whole) gives
        // the rows it has; the rest stay zero, as missing texels read.
        corners.resize((side + 1) * side, [0.0; 4]);
        RowIntegrals {
            side,
            corners: corners.into_boxed_slice(),
        }
    }

    /// Memory the table holds.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&*self.corners) + std::mem::size_of::<RowIntegrals>()
    }

    /// The sum over a closed polygon (either winding; the sign follows it)
    /// of the texels under it, each weighted by the area of it covered:
    /// `∮ F dy`, per channel. Vertices are in pixel coordinates of the tile
    /// (pixel `(i, j)` covers `[i, i + 1) × [j, j + 1)`) and lie in
    /// `[0, side]²`, or past it where `extent` says the texels repeat;
    /// `texels` are the tile's, as given to [`RowIntegrals::new`].
    #[inline(always)]
    pub fn boundary(&self, texels: &[u8], extent: Extent, verts: &[[f64; 2]]) -> [f64; 4] {
        let mut sum = [0.0f64; 4];
        if self.side == 0 {
            return sum;
        }
        let extent = extent.within(self.side);
        // The walk past the pixels only where it is asked for: its tests cost
        // the walk inside a tenth more instructions.
        let n = verts.len();
        if extent == Extent::WHOLE.within(self.side) {
            for k in 0..n {
                self.edge_inside(texels, verts[k], verts[(k + 1) % n], &mut sum);
            }
        } else {
            for k in 0..n {
                self.edge::<true>(texels, extent, verts[k], verts[(k + 1) % n], &mut sum);
            }
        }
        sum
    }

    /// [`RowIntegrals::edge`] within the tile's pixels (the extent is the
    /// whole tile), the same arithmetic in the same order, so the same sums,
    /// in two passes over [`ROWS`] rows at a time: first where the edge
    /// crosses each row and which texels those stretches end in, side by
    /// side; then the rows' tables read at those texels. (In one pass the
    /// walk kept more numbers than there are registers, and spent a third of
    /// its instructions moving them to memory and back.)
    #[inline(always)]
    fn edge_inside(&self, texels: &[u8], p: [f64; 2], q: [f64; 2], sum: &mut [f64; 4]) {
        let Some((lo, hi, sign)) = upwards(p, q) else {
            return;
        };
        let side = self.side;
        let side_f64 = side as f64;
        let first = floor(lo[1].clamp(0.0, side_f64)) as usize;
        let end = (floor(hi[1].clamp(0.0, side_f64)) as usize + 1).min(side);
        let (stride, row_bytes) = (side + 1, side * 4);
        let (Some(corners), Some(pixels)) = (
            self.corners.get(first * stride..end * stride),
            texels.get(first * row_bytes..end * row_bytes),
        ) else {
            // A short buffer: the walk that reads its missing texels as zero.
            let whole = Extent::WHOLE.within(side);
            return self.edge::<false>(texels, whole, p, q, sum);
        };
        let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        // Where the edge is at height `y`: its ends exactly, as `edge` takes them.
        let x_at = |y: f64, end: [f64; 2]| {
            if y == end[1] {
                end[0]
            } else {
                lo[0] + (y - lo[1]) * dxdy
            }
        };
        let last = (side - 1) as f64;
        let mut acc = [0.0f64; 4];
        let rows = end - first;
        let mut r0 = 0;
        while r0 < rows {
            // Each row's stretch [a, b], its rise, and the texels holding a
            // and b (from `first + r0`, side by side).
            let mut rise = [0.0f64; ROWS];
            let (mut a, mut b) = ([0.0f64; ROWS], [0.0f64; ROWS]);
            let (mut left, mut right) = ([0.0f64; ROWS], [0.0f64; ROWS]);
            let (mut i, mut j) = ([0usize; ROWS], [0usize; ROWS]);
            let bottom0 = (first + r0) as f64;
            for k in 0..ROWS {
                // (`bottom0 + k`: the row's index, exactly.)
                let bottom = bottom0 + k as f64;
                let y0 = if bottom > lo[1] { bottom } else { lo[1] };
                let top = bottom + 1.0;
                let y1 = if hi[1] <= top { hi[1] } else { top };
                let (x0, x1) = (x_at(y0, lo), x_at(y1, hi));
                rise[k] = y1 - y0;
                (a[k], b[k]) = if x0 <= x1 { (x0, x1) } else { (x1, x0) };
                (i[k], left[k]) = cell(a[k], 0.0, last);
                (j[k], right[k]) = cell(b[k], 0.0, last);
            }
            let n = (rows - r0).min(ROWS);
            for k in 0..n {
                // Texel `i` of row `r0 + k`: its corners, and its pixel.
                let (row_corners, row_texels) = ((r0 + k) * stride, (r0 + k) * side);
                let read = |i: usize| {
                    let g = corners.get(row_corners + i..row_corners + i + 2);
                    let t = pixels.as_chunks::<4>().0.get(row_texels + i);
                    match (g, t) {
                        (Some(g), Some(t)) => (g[0], g[1], decode(*t).map(f64::from)),
                        _ => ([0.0; 4], [0.0; 4], [0.0; 4]),
                    }
                };
                let (g0, g1, t) = read(i[k]);
                let (a, b, left) = (a[k], b[k], left[k]);
                let mean: [f64; 4] = if b <= left + 1.0 {
                    // Within one texel F is linear: its mean is its value midway.
                    let f = 0.5 * (a + b) - left;
                    std::array::from_fn(|c| g1[c] - g0[c] + (f - 0.5) * t[c])
                } else {
                    let ga = integral(g0, g1, t, a - left);
                    let (h0, h1, u) = read(j[k]);
                    let gb = integral(h0, h1, u, b - right[k]);
                    let scale = 1.0 / (b - a);
                    std::array::from_fn(|c| (gb[c] - ga[c]) * scale)
                };
                for c in 0..4 {
                    acc[c] += rise[k] * mean[c];
                }
            }
            r0 += ROWS;
        }
        for k in 0..4 {
            sum[k] += sign * acc[k];
        }
    }

    /// One edge's part of [`RowIntegrals::boundary`]: row by row, the rise
    /// within the row times the mean of `F` over the stretch it crosses.
    /// With `REPEATS`, rows past the extent's are its edge row again, as are
    /// columns: there `F` goes on linearly, and the rows' parts merge into
    /// one. Without, the extent is the tile's, and vertices outside it are a
    /// caller's error (clamped rather than read out of bounds).
    #[inline(always)]
    fn edge<const REPEATS: bool>(
        &self,
        texels: &[u8],
        extent: Extent,
        p: [f64; 2],
        q: [f64; 2],
        sum: &mut [f64; 4],
    ) {
        let Some((lo, hi, sign)) = upwards(p, q) else {
            return;
        };
        let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        let [first_row, last_row] = extent.rows;
        // The rows it crosses.
        let (first, end) = if REPEATS {
            // Comparisons rather than `clamp`, so that NaN takes the first row.
            let first = floor(lo[1]);
            let first = if first > first_row as f64 {
                first
            } else {
                first_row as f64
            };
            let first = if first < last_row as f64 {
                first
            } else {
                last_row as f64
            };
            (first as usize, last_row + 1)
        } else {
            let side = self.side as f64;
            let first = floor(lo[1].clamp(0.0, side)) as usize;
            (
                first,
                (floor(hi[1].clamp(0.0, side)) as usize + 1).min(self.side),
            )
        };
        let (mut y0, mut x0) = (lo[1], lo[0]);
        let mut acc = [0.0f64; 4];
        let stride = self.side + 1;
        let columns = extent.cols.map(|c| c as f64);
        // The row's top, counted along (no conversion per row).
        let mut top = first as f64;
        for row in first..end {
            top += 1.0;
            let corners = &self.corners[row * stride..(row + 1) * stride];
            let pixels = texels
                .get(row * self.side * 4..(row + 1) * self.side * 4)
                .unwrap_or_default();
            let last = hi[1] <= top || (REPEATS && row == last_row);
            let (y1, x1) = if last {
                (hi[1], hi[0])
            } else {
                (top, lo[0] + (top - lo[1]) * dxdy)
            };
            let mean = mean_along::<REPEATS>(corners, pixels, columns, x0, x1);
            let rise = y1 - y0;
            for k in 0..4 {
                acc[k] += rise * mean[k];
            }
            if last {
                break;
            }
            (y0, x0) = (y1, x1);
        }
        for k in 0..4 {
            sum[k] += sign * acc[k];
        }
    }
}

/// Rows [`RowIntegrals::edge_inside`] plans at once.
const ROWS: usize = 8;

/// The mean of `F` over `[a, b]` (either order) along a row: `corners` are
/// the row's `G` at its texel corners, `pixels` its texels, `[first, last]`
/// the indices of the texels it reads (before them, and with `REPEATS`
/// after them, F goes on linearly, as if they repeated).
#[inline(always)]
fn mean_along<const REPEATS: bool>(
    corners: &[[f64; 4]],
    pixels: &[u8],
    [first, last]: [f64; 2],
    a: f64,
    b: f64,
) -> [f64; 4] {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let (i, left) = cell(a, first, last);
    let (g0, g1, t) = at(corners, pixels, i);
    if b <= left + 1.0 || (REPEATS && left >= last) {
        // Within one texel (or past the last) F is linear: its mean is its
        // value midway.
        let f = 0.5 * (a + b) - left;
        return std::array::from_fn(|k| g1[k] - g0[k] + (f - 0.5) * t[k]);
    }
    let ga = integral(g0, g1, t, a - left);
    let (j, right) = cell(b, first, last);
    let (h0, h1, u) = at(corners, pixels, j);
    let gb = integral(h0, h1, u, b - right);
    let scale = 1.0 / (b - a);
    std::array::from_fn(|k| (gb[k] - ga[k]) * scale)
}

/// `G` at `f` (in `[0, 1]`) across a texel, from `G` at its corners and the
/// texel.
#[inline(always)]
fn integral(g0: [f64; 4], g1: [f64; 4], t: [f64; 4], f: f64) -> [f64; 4] {
    let bend = 0.5 * f * (1.0 - f);
    std::array::from_fn(|k| g0[k] + f * (g1[k] - g0[k]) - bend * t[k])
}

/// The texel holding `x` along a row whose texels read are `first` to
/// `last` (those for `x` before and after them), as an index and as the
/// number.
#[inline(always)]
fn cell(x: f64, first: f64, last: f64) -> (usize, f64) {
    const TWO_52: f64 = (1u64 << 52) as f64;
    // Comparisons rather than `clamp`, written so that NaN takes `first` or
    // `last`: an index out of the row is never made.
    let x = if x > first { x } else { first };
    let whole = floor(x);
    let whole = if whole <= last { whole } else { last };
    // A whole number below 2^52 is the low bits of itself plus 2^52 (less
    // than a saturating conversion costs).
    let index = (whole + TWO_52).to_bits().wrapping_sub(TWO_52.to_bits()) as usize;
    (index, whole)
}

/// `G` at texel `i`'s left and right corners, and the texel (zero where
/// the row has no pixels).
#[inline(always)]
fn at(corners: &[[f64; 4]], pixels: &[u8], i: usize) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let t = match pixels.as_chunks::<4>().0.get(i) {
        Some(p) => decode(*p).map(f64::from),
        None => [0.0; 4],
    };
    (corners[i], corners[i + 1], t)
}

/// Edge `p → q` from its lower end to its upper, and the sign its part of
/// the boundary sum takes going so; `None` for a level edge, which crosses
/// no row and adds nothing.
#[inline(always)]
fn upwards(p: [f64; 2], q: [f64; 2]) -> Option<([f64; 2], [f64; 2], f64)> {
    if p[1] == q[1] {
        None
    } else if p[1] < q[1] {
        Some((p, q, 1.0))
    } else {
        Some((q, p, -1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::coverage::tests::clipped_area;
    use proptest::prelude::*;

    const SIDE: usize = 12;

    fn texels(seed: u64) -> Vec<u8> {
        (0..SIDE * SIDE)
            .flat_map(|k| {
                let h = (k as u64 ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let a = (h >> 56) as u8;
                // Premultiplied: no channel above alpha.
                [
                    (h >> 8) as u8 % (a.max(1)),
                    (h >> 16) as u8 % (a.max(1)),
                    (h >> 24) as u8 % (a.max(1)),
                    a,
                ]
            })
            .collect()
    }

    /// Each texel weighted by its clipped area, summed: the definition.
    fn naive(texels: &[u8], poly: &[[f64; 2]]) -> [f64; 4] {
        let mut sum = [0.0; 4];
        for j in 0..SIDE {
            for i in 0..SIDE {
                let w = clipped_area(poly, i as f64, j as f64);
                let p = (j * SIDE + i) * 4;
                let t = decode([texels[p], texels[p + 1], texels[p + 2], texels[p + 3]]);
                for k in 0..4 {
                    sum[k] += w * t[k] as f64;
                }
            }
        }
        sum
    }

    proptest! {
        #[test]
        fn boundary_sums_are_the_covered_areas_sums(
            seed in any::<u64>(),
            cx in 4.0f64..8.0, cy in 4.0f64..8.0,
            ax in -4.0f64..4.0, ay in -4.0f64..4.0, bx in -4.0f64..4.0, by in -4.0f64..4.0,
            snap in 0u8..4,
        ) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            // Corners on texel borders and axis-aligned edges are the
            // special cases of the row walk: snap some (the centre to a
            // whole number and the axes to even ones keep a parallelogram).
            let (x, y) = (snap & 1 != 0, snap & 2 != 0);
            let whole = |v: f64, on: bool| if on { v.round() } else { v };
            let even = |v: f64, on: bool| if on { 2.0 * (0.5 * v).round() } else { v };
            let (cx, ax, bx) = (whole(cx, x), even(ax, x), even(bx, x));
            let (cy, ay, by) = (whole(cy, y), even(ay, y), even(by, y));
            let p = |s: f64, t: f64| [cx + 0.5 * (s * ax + t * bx), cy + 0.5 * (s * ay + t * by)];
            let poly = [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)];
            let area = 0.5 * (0..4).map(|k| {
                let (a, b) = (poly[k], poly[(k + 1) % 4]);
                a[0] * b[1] - b[0] * a[1]
            }).sum::<f64>();
            let got = table.boundary(&tex, Extent::WHOLE, &poly);
            let want = naive(&tex, &poly);
            for k in 0..4 {
                // ∮ F dy has the polygon's orientation; the covered areas have none.
                prop_assert!((got[k] * area.signum() - want[k]).abs() < 1e-9, "channel {}: {:?} vs {:?}", k, got, want);
            }
        }

        /// The two-pass walk inside a tile is the one-pass walk, bit for bit,
        /// on edges anywhere in the tile (on texel borders too).
        #[test]
        fn the_walk_inside_is_the_general_walk(
            seed in any::<u64>(),
            p in prop::array::uniform2(0.0f64..SIDE as f64),
            q in prop::array::uniform2(0.0f64..SIDE as f64),
            snap in 0u8..16,
        ) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            let on = |v: f64, bit: u8| if snap & bit != 0 { v.round() } else { v };
            let (p, q) = ([on(p[0], 1), on(p[1], 2)], [on(q[0], 4), on(q[1], 8)]);
            let whole = Extent::WHOLE.within(SIDE);
            let (mut got, mut want) = ([0.0f64; 4], [0.0f64; 4]);
            table.edge_inside(&tex, p, q, &mut got);
            table.edge::<false>(&tex, whole, p, q, &mut want);
            prop_assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{:?} vs {:?}", got, want);
        }

        #[test]
        fn axis_aligned_rectangles_sum_their_texels(seed in any::<u64>(), x0 in 0usize..SIDE, y0 in 0usize..SIDE, w in 1usize..6, h in 1usize..6) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            let (x1, y1) = ((x0 + w).min(SIDE), (y0 + h).min(SIDE));
            let (fx0, fy0, fx1, fy1) = (x0 as f64, y0 as f64, x1 as f64, y1 as f64);
            let got = table.boundary(&tex, Extent::WHOLE, &[[fx0, fy0], [fx1, fy0], [fx1, fy1], [fx0, fy1]]);
            let mut want = [0.0f64; 4];
            for j in y0..y1 {
                for i in x0..x1 {
                    let p = (j * SIDE + i) * 4;
                    let t = decode([tex[p], tex[p + 1], tex[p + 2], tex[p + 3]]);
                    for k in 0..4 {
                        want[k] += t[k] as f64;
                    }
                }
            }
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() < 1e-9, "{:?} vs {:?}", got, want);
            }
        }
    }

    #[test]
    fn a_tile_of_no_side_sums_nothing() {
        let table = RowIntegrals::new(&[], 0);
        assert_eq!(
            table.boundary(&[], Extent::WHOLE, &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
            [0.0; 4]
        );
    }
}
