//! Row integrals of a tile, so that a box average costs the rows a quad spans
//! rather than the texels it covers.
//!
//! By Green's theorem the sum of a function `f` over a polygon is the
//! boundary integral `∮ F dy`, where `F(x, y)` is `f` integrated along its
//! row from the row's start. Texels are constant squares, so along a row `F`
//! is piecewise linear and its integral `G` piecewise quadratic: a table of
//! `F` and `G` at the texel corners of every row gives the integral of `F`
//! over any stretch of a row at once (and its mean over a stretch within
//! one texel, the common step of a steep edge, from `F` alone), and each
//! edge of the polygon costs one step per row it crosses. The sums are
//! exactly those of weighing each texel by the area of it the polygon covers
//! (see `coverage`, the reference the tests hold this to), up to rounding.
//!
//! An edge within one column of texels (a steep edge of a quad nearly
//! upright on the texture) reads `F` at the column's two corners only, and
//! the rows it crosses whole add up to sums down the column: two more
//! tables, of `F` summed down each column of corners and of `F` weighted by
//! its row index summed so, give them in one step whatever their number
//! (the edge's position across the texel moves linearly with the row, hence
//! the weighted sums). An upright edge reads no row at all: the first of
//! those tables is the running sum of the texels from the tile's corner,
//! bilinear within a texel, and the edge's part is its difference between
//! the ends.
//!
//! The tables are in `f64`: `G` grows with the square of the row's length
//! (to about 35,000 across a tile), the weighted column sums with the cube
//! of the side (to about 2^23), and differences of nearby values of them are
//! what the sums are made of. They hold 32 times the tile's bytes (four
//! tables of 4 channels of 8 bytes per texel corner, a quarter each): `F`
//! saves a steep edge's step reading and decoding the texel, the column
//! tables a steep edge's steps through its whole rows.

use super::round::{EXACT_BELOW, floor, nearest_small, small_whole};
use crate::colour::decode;
use crate::wide::Isa;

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

/// `F` and `G` of every pixel row of one tile, at the `side + 1` texel
/// corners of the row, per channel (premultiplied linear RGBA).
#[derive(Debug)]
pub struct RowIntegrals {
    side: usize,
    /// `side`, and a row's corners `side + 1`, as floats (a conversion from
    /// `usize` is several instructions, which the walk would repeat).
    side_f64: f64,
    stride_f64: f64,
    /// `F` at the corners: the row's texels summed from its start.
    sums: Box<[[f64; 4]]>,
    /// `G` at the corners.
    integrals: Box<[[f64; 4]]>,
    /// Down each column of corners, `F` summed over the rows above (row
    /// `r` of `side + 1` rows holds the sum over rows `0..r`), and the same
    /// sum with each row's `F` weighted by its index: an edge within one
    /// column of texels crosses its whole rows in one step, whatever their
    /// number. (The first is also the running sum of the texels from the
    /// tile's corner, which an upright edge reads at its two ends.)
    column_sums: Box<[[f64; 4]]>,
    column_moments: Box<[[f64; 4]]>,
}

impl RowIntegrals {
    /// The table of a tile's `side × side` RGBA8 pixels (texels decoded to
    /// linear light, as the filters read them).
    pub fn new(texels: &[u8], side: usize) -> RowIntegrals {
        let corners = (side + 1) * side;
        let (mut sums, mut integrals) = (Vec::with_capacity(corners), Vec::with_capacity(corners));
        // (`max`: a zero side has no rows, and `chunks_exact` no zero chunks.)
        for row in texels.chunks_exact(side.max(1) * 4).take(side) {
            // `f` is F at the texel's left corner; `g` is G there.
            let (mut f, mut g) = ([0.0f64; 4], [0.0f64; 4]);
            sums.push(f);
            integrals.push(g);
            for p in row.as_chunks::<4>().0 {
                let t = decode(*p);
                for k in 0..4 {
                    let t = t[k] as f64;
                    g[k] += f[k] + 0.5 * t;
                    f[k] += t;
                }
                sums.push(f);
                integrals.push(g);
            }
        }
        // A short buffer (never from the cache, whose tiles are whole) gives
        // the rows it has; the rest stay zero, as missing texels read.
        sums.resize(corners, [0.0; 4]);
        integrals.resize(corners, [0.0; 4]);
        let stride = side + 1;
        let mut column_sums = vec![[0.0f64; 4]; stride * stride];
        let mut column_moments = vec![[0.0f64; 4]; stride * stride];
        for (r, row) in sums.chunks_exact(stride).enumerate() {
            let weight = r as f64;
            let (above, below) = column_sums.split_at_mut((r + 1) * stride);
            let (moments_above, moments_below) = column_moments.split_at_mut((r + 1) * stride);
            let (p, m) = (&above[r * stride..], &moments_above[r * stride..]);
            for (k, f) in row.iter().enumerate() {
                for c in 0..4 {
                    below[k][c] = p[k][c] + f[c];
                    moments_below[k][c] = m[k][c] + weight * f[c];
                }
            }
        }
        RowIntegrals {
            side,
            side_f64: side as f64,
            stride_f64: stride as f64,
            sums: sums.into_boxed_slice(),
            integrals: integrals.into_boxed_slice(),
            column_sums: column_sums.into_boxed_slice(),
            column_moments: column_moments.into_boxed_slice(),
        }
    }

    /// Memory the table holds.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(&*self.sums)
            + std::mem::size_of_val(&*self.integrals)
            + std::mem::size_of_val(&*self.column_sums)
            + std::mem::size_of_val(&*self.column_moments)
            + std::mem::size_of::<RowIntegrals>()
    }

    /// The sum over a closed polygon (either winding; the sign follows it)
    /// of the texels under it, each weighted by the area of it covered:
    /// `∮ F dy`, per channel. Vertices are in pixel coordinates of the tile
    /// (pixel `(i, j)` covers `[i, i + 1) × [j, j + 1)`) and lie in
    /// `[0, side]²`, or past it where `extent` says the texels repeat.
    #[inline(always)]
    pub fn boundary(&self, extent: Extent, verts: &[[f64; 2]]) -> [f64; 4] {
        let mut sum = [0.0f64; 4];
        if self.side == 0 {
            return sum;
        }
        let extent = extent.within(self.side);
        // The walk past the pixels only where it is asked for: its tests cost
        // the walk inside a tenth more instructions.
        // Edge `k` ends at the next vertex, the last at the first (chosen,
        // not taken modulo: an integer division per edge is a long wait).
        let n = verts.len();
        let next = |k: usize| verts[if k + 1 < n { k + 1 } else { 0 }];
        if extent == Extent::WHOLE.within(self.side) {
            if let Some(sum) = self.rectangle(verts) {
                return sum;
            }
            for (k, &p) in verts.iter().enumerate() {
                sum = self.edge_inside(p, next(k), sum);
            }
        } else {
            for (k, &p) in verts.iter().enumerate() {
                self.edge::<true>(extent, p, next(k), &mut sum);
            }
        }
        sum
    }

    /// [`RowIntegrals::edge`] within the tile's pixels (the extent is the
    /// whole tile): an upright edge by [`RowIntegrals::edge_vertical`]; an
    /// edge within one column of texels (any steep edge of a quad nearly
    /// upright) by [`RowIntegrals::edge_in_column`], with no plan per row;
    /// any other by [`RowIntegrals::edge_planned`].
    #[inline(always)]
    fn edge_inside(&self, p: [f64; 2], q: [f64; 2], mut sum: [f64; 4]) -> [f64; 4] {
        let Some(edge) = upwards(p, q) else {
            return sum;
        };
        if p[0] == q[0] {
            return self.edge_vertical(edge, sum);
        }
        let rows = self.rows_crossed(edge);
        let (lo, hi, _) = edge;
        let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        match self.column_of(edge) {
            Some(column) => self.edge_in_column(edge, rows, column, &mut sum),
            None if (SHALLOW..=EXACT_BELOW).contains(&dxdy.abs()) => {
                self.edge_across_rows(edge, rows, dxdy, &mut sum)
            }
            None => self.edge_planned(edge, rows, &mut sum),
        }
        sum
    }

    /// [`RowIntegrals::boundary`] of a rectangle aligned with the texels,
    /// inside the tile (`None` for any other polygon): its two upright
    /// edges as [`RowIntegrals::edge_vertical`] reads them, its level ones
    /// adding nothing, with no loop over edges. (Through the loop, where
    /// the sum goes to the stack and back from edge to edge, the lookup
    /// bench's box took about a fifth longer, and in some processes nearly
    /// twice as long.)
    #[inline(always)]
    fn rectangle(&self, verts: &[[f64; 2]]) -> Option<[f64; 4]> {
        let &[a, b, c, d] = verts else {
            return None;
        };
        // `∫ F dy` along `p → q` upright is the running sum at `q` less that
        // at `p`: from a level edge first, the two upright ones are `b → c`
        // and `d → a`; from an upright one first, `a → b` and `c → d`, the
        // same four corners in the other order, so the other sign.
        let (level_first, upright_first) = aligned(a, b, c, d);
        let (sign, x1, y1) = if level_first {
            (1.0, b[0], c[1])
        } else if upright_first {
            (-1.0, c[0], b[1])
        } else {
            return None;
        };
        // Each corner's texel, found once per column and once per row.
        let (column0, column1) = (self.cell(a[0]), self.cell(x1));
        let (row0, row1) = (self.cell(a[1]), self.cell(y1));
        let (s00, s10) = (
            self.running_sum_in(column0, row0),
            self.running_sum_in(column1, row0),
        );
        let (s11, s01) = (
            self.running_sum_in(column1, row1),
            self.running_sum_in(column0, row1),
        );
        Some(channels(|k| sign * ((s00[k] - s10[k]) + (s11[k] - s01[k]))))
    }

    /// [`RowIntegrals::boundary`] (inside the tile) of four quads, corner
    /// `j` of lane `k` at `(xs[j][k], ys[j][k])`, when each is a rectangle
    /// aligned with the texels (`None` otherwise): each lane's
    /// [`RowIntegrals::rectangle`], which is the reference; with AVX2 the
    /// same sums from [`crate::wide::rectangle_sums`], the four lanes'
    /// tests, cells and indices side by side.
    #[inline(always)]
    pub(crate) fn rectangles(
        &self,
        isa: Isa,
        xs: &[[f64; 4]; 4],
        ys: &[[f64; 4]; 4],
    ) -> Option<[[f64; 4]; 4]> {
        if self.side == 0 {
            return None;
        }
        if isa.is_wide() {
            // `rectangle`'s tests, and the far corner and sign they give.
            let (mut sign, mut x1, mut y1) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
            let mut every = true;
            for k in 0..4 {
                let corner = |j: usize| [xs[j][k], ys[j][k]];
                let [a, b, c, d] = [corner(0), corner(1), corner(2), corner(3)];
                let (level_first, upright_first) = aligned(a, b, c, d);
                every &= level_first | upright_first;
                (sign[k], x1[k], y1[k]) = if level_first {
                    (1.0, b[0], c[1])
                } else {
                    (-1.0, c[0], b[1])
                };
            }
            if !every {
                return None;
            }
            let shape = (self.side_f64, self.side + 1);
            let (x, y) = ([xs[0], x1], [ys[0], y1]);
            let sums = crate::wide::rectangle_sums(isa, &self.column_sums, shape, &x, &y, &sign);
            if sums.is_some() {
                return sums;
            }
        }
        let mut sums = [[0.0f64; 4]; 4];
        for (k, sum) in sums.iter_mut().enumerate() {
            let corner = |j: usize| [xs[j][k], ys[j][k]];
            *sum = self.rectangle(&[corner(0), corner(1), corner(2), corner(3)])?;
        }
        Some(sums)
    }

    /// [`RowIntegrals::edge_inside`] of an edge upright at `x`: `∫ F dy`
    /// from `lo` to `hi` is the running sum of the texels over the rectangle
    /// from the tile's corner to `(x, hi)` less that to `(x, lo)`, and the
    /// column table is that sum at the texel corners. Within a texel it is
    /// bilinear in `x` and `y` (its cross term is the texel's value), so
    /// each end costs one texel's four corners, whatever the rows between:
    /// the upright edges of a quad aligned with the texture (a grid whose
    /// texture coordinates are its parameters) cost the same at any zoom.
    #[inline(always)]
    fn edge_vertical(&self, (lo, hi, sign): Upwards, sum: [f64; 4]) -> [f64; 4] {
        let (below, above) = (self.running_sum(lo), self.running_sum(hi));
        channels(|k| sum[k] + sign * (above[k] - below[k]))
    }

    /// The sum of the texels, each weighted by the area of it covered, over
    /// the rectangle from the tile's corner to `p` (inside the tile; NaN
    /// reads the corner texel and gives NaN).
    #[inline(always)]
    fn running_sum(&self, p: [f64; 2]) -> [f64; 4] {
        self.running_sum_in(self.cell(p[0]), self.cell(p[1]))
    }

    /// The texel (column or row, whole) holding `v` inside the tile, the
    /// last one for `v` on the tile's far border, and `v` across it.
    #[inline(always)]
    fn cell(&self, v: f64) -> (f64, f64) {
        let whole = floor(within(v, self.side_f64 - 1.0));
        (whole, v - whole)
    }

    /// [`RowIntegrals::cell`] of a row border's crossing at `x`, its column
    /// as an index, from `x − ½` rounded to the nearest whole number (held
    /// in `[0, side − 1]`): where `x` is on a texels' border that is either
    /// of the two, and both give `G` there exactly, as `G` is continuous.
    /// Fewer instructions than a floor, in the walk's loop.
    #[inline(always)]
    fn crossing_cell(&self, x: f64) -> (u32, f64) {
        // (Comparisons, NaN taking column 0, as in `within`.)
        let t = x - 0.5;
        let t = if t > -0.5 { t } else { -0.5 };
        let last = self.side_f64 - 1.0;
        let (whole, column) = nearest_small(if t < last { t } else { last });
        (column, x - whole)
    }

    /// [`RowIntegrals::running_sum`] at a point given by its [`RowIntegrals::cell`]s.
    #[inline(always)]
    fn running_sum_in(&self, (column, across): (f64, f64), (row, down): (f64, f64)) -> [f64; 4] {
        let at = whole_index(row * self.stride_f64 + column);
        let stride = self.side + 1;
        // The texel's corners in its row of corners and the next (one test
        // of the bounds for both).
        let Some((&[s00, s10, ..], &[s01, s11])) = self
            .column_sums
            .get(at..at + stride + 2)
            .map(|corners| corners.split_at(stride))
        else {
            return [0.0; 4];
        };
        let (upper, lower) = (along(s00, s10, across), along(s01, s11, across));
        along(upper, lower, down)
    }

    /// The pixel rows an edge inside the tile crosses.
    #[inline(always)]
    fn rows_crossed(&self, (lo, hi, _): Upwards) -> std::ops::Range<usize> {
        let side = self.side_f64;
        let first = floor(within(lo[1], side));
        let end = floor(within(hi[1], side)) + 1.0;
        whole_index(first)..whole_index(if end < side { end } else { side })
    }

    /// The column of texels (its left border) an edge inside the tile lies
    /// within, if it does (never for NaN).
    #[inline(always)]
    fn column_of(&self, (lo, hi, _): Upwards) -> Option<f64> {
        let side = self.side_f64;
        let (left, right) = if lo[0] <= hi[0] {
            (lo[0], hi[0])
        } else {
            (hi[0], lo[0])
        };
        let column = floor(within(left, side - 1.0));
        (left >= column && right <= column + 1.0).then_some(column)
    }

    /// [`RowIntegrals::edge`] over `first..end` inside the tile, the same
    /// arithmetic in the same order, so the same sums, in two passes over
    /// [`ROWS`] rows at a time: first where the edge crosses each row and
    /// which texels those stretches end in, side by side; then the rows'
    /// tables read at those texels. (In one pass the walk kept more numbers
    /// than there are registers, and spent a third of its instructions
    /// moving them to memory and back.)
    #[inline(always)]
    fn edge_planned(
        &self,
        (lo, hi, sign): Upwards,
        std::ops::Range { start: first, end }: std::ops::Range<usize>,
        sum: &mut [f64; 4],
    ) {
        let (sums, integrals) = (&self.sums[..], &self.integrals[..]);
        let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        // Where the edge is at height `y`: its ends exactly, as `edge` takes them.
        let x_at = |y: f64, end: [f64; 2]| {
            if y == end[1] {
                end[0]
            } else {
                lo[0] + (y - lo[1]) * dxdy
            }
        };
        let columns = [0.0, self.side_f64 - 1.0];
        let mut acc = [0.0f64; 4];
        let rows = end - first;
        let mut r0 = 0;
        let mut crossings = Crossings::<ROWS>::NONE;
        // Row `first + r0`'s index, and where it starts in `sums` and
        // `integrals`, counted along as numbers (whole, and exact).
        let bottom_first = first as f64;
        let (mut bottom0, mut start0) = (bottom_first, bottom_first * self.stride_f64);
        let offsets: [f64; ROWS] = std::array::from_fn(|k| k as f64 * self.stride_f64);
        while r0 < rows {
            // Where the edge crosses each row (from `first + r0`, side by side).
            for (k, offset) in offsets.iter().enumerate() {
                // (`bottom0 + k`: the row's index, exactly.)
                let bottom = bottom0 + k as f64;
                let y0 = if bottom > lo[1] { bottom } else { lo[1] };
                let top = bottom + 1.0;
                let y1 = if hi[1] <= top { hi[1] } else { top };
                let (x0, x1) = (x_at(y0, lo), x_at(y1, hi));
                let start = start0 + offset;
                crossings.set::<false>(k, start, (x0, x1, y1 - y0), columns);
            }
            let n = (rows - r0).min(ROWS);
            for k in 0..n {
                let part = crossings.part(k, sums, integrals);
                for c in 0..4 {
                    acc[c] += part[c];
                }
            }
            r0 += ROWS;
            bottom0 += ROWS as f64;
            start0 += ROWS as f64 * self.stride_f64;
        }
        for k in 0..4 {
            sum[k] += sign * acc[k];
        }
    }

    /// [`RowIntegrals::edge_inside`] of an edge `lo → hi` (upwards, its sum
    /// taking `sign`) at least [`SHALLOW`], over pixel rows `rows`, from
    /// where it crosses the rows' borders. In each row `∫ F dy` is `(G(x1) −
    /// G(x0)) / dxdy` between the row's two crossings, so the edge's sum is
    /// `G` of the last row at `hi` less `G` of the first at `lo`, plus at
    /// each border between rows `G` of the row below less `G` of the row
    /// above at the one crossing there, all over `dxdy`: one texel found and
    /// two rows read a border, where the row plan finds two texels a row.
    /// The same sums as the row plan's up to rounding (a difference of `G`
    /// over a row's stretch loses about `G`'s last bit over `dxdy`, hence
    /// the bound on the slope).
    #[inline(always)]
    fn edge_across_rows(
        &self,
        (lo, hi, sign): Upwards,
        std::ops::Range { start: first, end }: std::ops::Range<usize>,
        dxdy: f64,
        sum: &mut [f64; 4],
    ) {
        let Some(last) = end.checked_sub(1).filter(|&last| last >= first) else {
            return;
        };
        let (to, from) = (
            self.integral_at(last, hi[0]),
            self.integral_at(first, lo[0]),
        );
        let mut acc = channels(|k| to[k] - from[k]);
        // The tables of one length, and the indices `u32` (a tile's corners
        // are far fewer than 2^32), so that the compiler knows the end of a
        // range of corners does not overflow: one test of the bounds a
        // border, not three.
        let (sums, integrals) = self.sums_and_integrals();
        let stride = (self.side + 1) as u32;
        // Each border between rows `first ..= last`, at its height `border`;
        // and where the row below it starts in the tables.
        let mut border = first as f64;
        let mut below = first as u32 * stride;
        // (`first..last`, as many as `first + 1..=last`, whose iterator
        // costs more.)
        for _ in first..last {
            border += 1.0;
            let (column, across) = self.crossing_cell(lo[0] + (border - lo[1]) * dxdy);
            let at = (below + column) as usize;
            below += stride;
            let corners = at..at + stride as usize + 2;
            // Both rows' corners in both tables (indexed in the slices of
            // them, whose length is known: no more tests).
            let (Some(gs), Some(fs)) = (integrals.get(corners.clone()), sums.get(corners)) else {
                continue;
            };
            let stride = stride as usize;
            let (g_below, g_above) = (gs[0], gs[stride]);
            let (f0_below, f1_below, f0_above, f1_above) =
                (fs[0], fs[1], fs[stride], fs[stride + 1]);
            // `G` below less `G` above, as one `integral` of the differences.
            let difference = |a: [f64; 4], b: [f64; 4]| channels(|k| a[k] - b[k]);
            let part = integral(
                difference(g_below, g_above),
                difference(f0_below, f0_above),
                difference(f1_below, f1_above),
                across,
            );
            for k in 0..4 {
                acc[k] += part[k];
            }
        }
        let scale = sign / dxdy;
        for k in 0..4 {
            sum[k] += scale * acc[k];
        }
    }

    /// `F`'s and `G`'s tables cut to one length, so that the compiler knows
    /// a range of corners that lies in one lies in the other.
    #[inline(always)]
    fn sums_and_integrals(&self) -> (&[[f64; 4]], &[[f64; 4]]) {
        let length = self.sums.len().min(self.integrals.len());
        (&self.sums[..length], &self.integrals[..length])
    }

    /// `G` of row `row` at `x` (inside the tile; its texel by rounding, as
    /// a border's crossing's: on a texels' border either gives `G` there).
    #[inline(always)]
    fn integral_at(&self, row: usize, x: f64) -> [f64; 4] {
        let (column, across) = self.crossing_cell(x);
        // (One length and `u32`, as in `edge_across_rows`: one test.)
        let (sums, integrals) = self.sums_and_integrals();
        let at = (row as u32 * (self.side + 1) as u32 + column) as usize;
        match (sums.get(at..at + 2), integrals.get(at)) {
            (Some(&[f0, f1]), Some(&g0)) => integral(g0, f0, f1, across),
            _ => [0.0; 4],
        }
    }

    /// [`RowIntegrals::edge_inside`] of an edge `lo → hi` (upwards, its sum
    /// taking `sign`) within the column of texels from `column` (whole, in
    /// `[0, side)`) to `column + 1`, over pixel rows `rows`: in each row,
    /// the rise times `F` midway up the row's stretch, which on a stretch
    /// within one texel is its mean; the first and last rows one by one,
    /// the rows between at once from the column tables. The same sums as
    /// the row plan's up to rounding (`F` midway is reached from the edge's
    /// lower end here, from the stretch's ends there).
    #[inline(always)]
    fn edge_in_column(
        &self,
        (lo, hi, sign): Upwards,
        rows: std::ops::Range<usize>,
        column: f64,
        sum: &mut [f64; 4],
    ) {
        let stride = self.side + 1;
        let c = whole_index(column);
        let Some(table) = self.sums.get(rows.start * stride..rows.end * stride) else {
            return;
        };
        if c + 1 >= stride {
            return;
        }
        let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
        let across = lo[0] - column;
        // A row the edge may cross in part (the first and the last): the
        // rise within it times `F` midway up its stretch.
        let in_part = |row: &[[f64; 4]], bottom: f64, acc: &mut [f64; 4]| {
            let top = bottom + 1.0;
            let y0 = if bottom > lo[1] { bottom } else { lo[1] };
            let y1 = if hi[1] <= top { hi[1] } else { top };
            let x = across + (0.5 * (y0 + y1) - lo[1]) * dxdy;
            let part = along(row[c], row[c + 1], x);
            let rise = y1 - y0;
            for k in 0..4 {
                acc[k] += part[k] * rise;
            }
        };
        let mut acc = [0.0f64; 4];
        let Some((last, body)) = table
            .len()
            .checked_sub(stride)
            .map(|at| (&table[at..], &table[..at]))
        else {
            return;
        };
        if let Some((first, _)) = body.split_at_checked(stride) {
            in_part(first, rows.start as f64, &mut acc);
            // The rows between, `a..b`, crossed whole: a rise of 1, and the
            // midpoint `x_r = x_a + (r − a)·dxdy` across the texel.
            let (a, b) = (rows.start + 1, rows.end - 1);
            let x_a = across + (rows.start as f64 + 1.5 - lo[1]) * dxdy;
            acc = self.whole_rows_in_column(acc, (a, b), c, (x_a, dxdy));
        }
        in_part(last, (rows.end - 1) as f64, &mut acc);
        for k in 0..4 {
            sum[k] += sign * acc[k];
        }
    }

    /// `acc` plus the sum over rows `a..b` of `F` at `x_r = x_a + (r −
    /// a)·dxdy` across the texel from corner `c`, `f0_r + x_r·(f1_r − f0_r)`,
    /// from the columns' sums, with `Σ (r − a)·g_r = Σ r·g_r − a·Σ g_r`.
    #[inline(always)]
    fn whole_rows_in_column(
        &self,
        mut acc: [f64; 4],
        (a, b): (usize, usize),
        c: usize,
        (x_a, dxdy): (f64, f64),
    ) -> [f64; 4] {
        let stride = self.side + 1;
        // A column table's values at corners `c` and `c + 1` of row `r`.
        let at = |table: &[[f64; 4]], r: usize| match table.get(r * stride + c..) {
            Some([left, right, ..]) => (*left, *right),
            _ => ([0.0; 4], [0.0; 4]),
        };
        let (sums_a, sums_b) = (at(&self.column_sums, a), at(&self.column_sums, b));
        let (moments_a, moments_b) = (at(&self.column_moments, a), at(&self.column_moments, b));
        let a = a as f64;
        for (k, acc) in acc.iter_mut().enumerate() {
            // Σ f0_r and Σ f1_r over the rows; their difference is the
            // column's texels summed, `Σ (f1_r − f0_r)`.
            let (f0, f1) = (sums_b.0[k] - sums_a.0[k], sums_b.1[k] - sums_a.1[k]);
            let texels = f1 - f0;
            // Σ r·(f1_r − f0_r), then Σ (r − a)·(f1_r − f0_r).
            let weighted = (moments_b.1[k] - moments_a.1[k]) - (moments_b.0[k] - moments_a.0[k]);
            let moment = weighted - a * texels;
            *acc += f0 + x_a * texels + dxdy * moment;
        }
        acc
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
            let corners = row * stride..(row + 1) * stride;
            let (sums, integrals) = (&self.sums[corners.clone()], &self.integrals[corners]);
            let last = hi[1] <= top || (REPEATS && row == last_row);
            let (y1, x1) = if last {
                (hi[1], hi[0])
            } else {
                (top, lo[0] + (top - lo[1]) * dxdy)
            };
            let mut crossing = Crossings::<1>::NONE;
            crossing.set::<REPEATS>(0, 0.0, (x0, x1, y1 - y0), columns);
            let part = crossing.part(0, sums, integrals);
            for k in 0..4 {
                acc[k] += part[k];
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
const ROWS: usize = 4;

/// The least slope (`|dx/dy|`, texels across a row) of an edge walked by
/// [`RowIntegrals::edge_across_rows`]; a steeper one is planned row by row,
/// where a stretch within one texel reads `F` alone.
const SHALLOW: f64 = 1.0 / 16.0;

/// Where an edge crosses `N` rows, as each row's part of the edge's sum
/// reads it (side by side, one array per field, so that the compiler plans
/// the rows in vector instructions): the stretch `[a, b]` along the row
/// (either order), its rise, and the texels holding its ends.
#[derive(Clone, Copy, Debug)]
struct Crossings<const N: usize> {
    /// The texels holding `a` and `b`, as indices of the table; the same
    /// when the stretch is within one texel (there `F` is linear, and its
    /// mean over the stretch is its value midway).
    i: [usize; N],
    j: [usize; N],
    /// Across texel `i`: the stretch's midpoint when within it, else `a`.
    x: [f64; N],
    /// `b` across texel `j`.
    xb: [f64; N],
    /// The rise, and when not within one texel divided by `b - a` (the
    /// mean's scale).
    weight: [f64; N],
}

impl<const N: usize> Crossings<N> {
    const NONE: Crossings<N> = Crossings {
        i: [0; N],
        j: [0; N],
        x: [0.0; N],
        xb: [0.0; N],
        weight: [0.0; N],
    };

    /// Row `k`'s crossing, the row's corners in the table from `start` on.
    /// `[first, last]` are the indices of the texels the row reads (before
    /// them, and with `REPEATS` after them, F goes on linearly, as if they
    /// repeated).
    #[inline(always)]
    fn set<const REPEATS: bool>(
        &mut self,
        k: usize,
        start: f64,
        (a, b, rise): (f64, f64, f64),
        [first, last]: [f64; 2],
    ) {
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        let (i, left) = cell(a, start, first, last);
        let (j, right) = cell(b, start, first, last);
        let within = b <= left + 1.0 || (REPEATS && left >= last);
        self.i[k] = i;
        self.j[k] = if within { i } else { j };
        self.x[k] = if within {
            0.5 * (a + b) - left
        } else {
            a - left
        };
        self.xb[k] = b - right;
        self.weight[k] = if within { rise } else { rise / (b - a) };
    }

    /// Row `k`'s part, its rise times the mean of `F` over its stretch, from
    /// the table's `F` and `G` at the texel corners.
    #[inline(always)]
    fn part(&self, k: usize, sums: &[[f64; 4]], integrals: &[[f64; 4]]) -> [f64; 4] {
        let i = self.i[k];
        let Some(&[f0, f1]) = sums.get(i..i + 2) else {
            return [0.0; 4];
        };
        let (x, weight) = (self.x[k], self.weight[k]);
        let j = self.j[k];
        if j == i {
            return along(f0, f1, x).map(|v| v * weight);
        }
        let (Some(&g0), Some(&[h0, h1]), Some(&g1)) =
            (integrals.get(i), sums.get(j..j + 2), integrals.get(j))
        else {
            return [0.0; 4];
        };
        let (ga, gb) = (integral(g0, f0, f1, x), integral(g1, h0, h1, self.xb[k]));
        channels(|c| (gb[c] - ga[c]) * weight)
    }
}

/// Whether the quad `a b c d` is a rectangle aligned with the texels from a
/// level edge first, and whether from an upright edge first (`&`, not
/// `&&`: one test, where four lanes are tested side by side).
#[inline(always)]
fn aligned(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> (bool, bool) {
    let level_first = (a[1] == b[1]) & (b[0] == c[0]) & (c[1] == d[1]) & (d[0] == a[0]);
    let upright_first = (a[0] == b[0]) & (b[1] == c[1]) & (c[0] == d[0]) & (d[1] == a[1]);
    (level_first, upright_first)
}

/// `[f(0), f(1), f(2), f(3)]`, four channels (or lanes) written out: a
/// call of `std::array::from_fn`, which is not always inlined, is compiled
/// apart from the AVX2 build that calls it, its lanes one by one.
#[inline(always)]
pub(super) fn channels(mut f: impl FnMut(usize) -> f64) -> [f64; 4] {
    [f(0), f(1), f(2), f(3)]
}

/// `F` at `x` across a texel (or, past it, going on linearly), from `F` at
/// its corners: within one texel F is linear, so this is also its mean over
/// any stretch there whose midpoint is `x`.
#[inline(always)]
fn along(f0: [f64; 4], f1: [f64; 4], x: f64) -> [f64; 4] {
    channels(|k| f0[k] + x * (f1[k] - f0[k]))
}

/// `G` at `x` (in `[0, 1]`) across a texel, from `G` at its left corner and
/// `F` at both.
#[inline(always)]
fn integral(g0: [f64; 4], f0: [f64; 4], f1: [f64; 4], x: f64) -> [f64; 4] {
    channels(|k| g0[k] + x * (f0[k] + 0.5 * x * (f1[k] - f0[k])))
}

/// The texel holding `x` along a row whose texels read are `first` to
/// `last` (those for `x` before and after them), as the number, and as an
/// index into a table where the row starts at `start` (a whole number).
#[inline(always)]
fn cell(x: f64, start: f64, first: f64, last: f64) -> (usize, f64) {
    // Comparisons rather than `clamp`, written so that NaN takes `first` or
    // `last`: an index out of the row is never made.
    let x = if x > first { x } else { first };
    let whole = floor(x);
    let whole = if whole <= last { whole } else { last };
    (whole_index(start + whole), whole)
}

/// A whole number in `[0, EXACT_BELOW)` as an index, by [`small_whole`]
/// (less than a saturating conversion costs).
#[inline(always)]
fn whole_index(whole: f64) -> usize {
    small_whole(whole) as usize
}

/// `x` in `[0, hi]` (`hi ≥ 0`), NaN as 0: comparisons, where `clamp` also
/// tests its bounds.
#[inline(always)]
fn within(x: f64, hi: f64) -> f64 {
    let x = if x > 0.0 { x } else { 0.0 };
    if x < hi { x } else { hi }
}

/// An edge from its lower end to its upper, and the sign its part of the
/// boundary sum takes going so.
type Upwards = ([f64; 2], [f64; 2], f64);

/// Edge `p → q` [`Upwards`]; `None` for a level edge, which crosses no row
/// and adds nothing.
#[inline(always)]
fn upwards(p: [f64; 2], q: [f64; 2]) -> Option<Upwards> {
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
        texels_of(seed, SIDE)
    }

    fn texels_of(seed: u64, side: usize) -> Vec<u8> {
        (0..side * side)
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

    proptest! {
        /// Four rectangles aligned with the texels summed side by side (in
        /// AVX2 where the CPU has it) are each summed alone by `rectangle`,
        /// bit for bit, in either winding, on the tile's borders and with
        /// NaN among the coordinates; a lane that is no rectangle makes
        /// them `None`, as it does alone.
        #[test]
        fn four_rectangles_are_each_alone(
            seed in any::<u64>(),
            rects in prop::array::uniform4((0.0..=SIDE as f64, 0.0..=SIDE as f64, 0.0..=SIDE as f64, 0.0..=SIDE as f64, any::<bool>())),
            odd in prop::option::of((0usize..4, prop_oneof![Just(f64::NAN), Just(-0.0), Just(0.0), Just(SIDE as f64), Just(-1.0)])),
            askew in prop::option::of(0usize..4),
            baseline in any::<bool>(),
        ) {
            let table = RowIntegrals::new(&texels(seed), SIDE);
            let corners: [[[f64; 2]; 4]; 4] = std::array::from_fn(|k| {
                let (mut x0, y0, x1, y1, level_first) = rects[k];
                if let Some((lane, v)) = odd && lane == k {
                    x0 = v;
                }
                let mut c = if level_first {
                    [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
                } else {
                    [[x0, y0], [x0, y1], [x1, y1], [x1, y0]]
                };
                if askew == Some(k) {
                    c[2][0] += 0.25;
                }
                c
            });
            let xs = std::array::from_fn(|j| std::array::from_fn(|k| corners[k][j][0]));
            let ys = std::array::from_fn(|j| std::array::from_fn(|k| corners[k][j][1]));
            let alone: Option<Vec<[f64; 4]>> = corners.iter().map(|c| table.rectangle(c)).collect();
            crate::wide::BASELINE.set(baseline);
            let four = crate::wide::vectorized(|| table.rectangles(crate::wide::isa(), &xs, &ys));
            crate::wide::BASELINE.set(false);
            let bits = |sums: &[[f64; 4]]| sums.iter().map(|s| s.map(f64::to_bits)).collect::<Vec<_>>();
            prop_assert_eq!(four.map(|f| bits(&f)), alone.map(|a| bits(&a)));
        }
    }

    /// The side and table of a tile of [`SIDE`] or, `whole`, of the cache's
    /// size (where the tables' values are largest and lose the most).
    fn small_or_whole_tile(seed: u64, whole: bool) -> (usize, RowIntegrals) {
        let side = if whole { 256 } else { SIDE };
        (side, RowIntegrals::new(&texels_of(seed, side), side))
    }

    /// `v` (a fraction of the tile's side) in pixels, `snapped` to a whole
    /// number (a texel's border).
    fn in_pixels(v: f64, side: usize, snapped: bool) -> f64 {
        let v = v * side as f64;
        if snapped { v.round() } else { v }
    }

    /// An edge's sums by [`RowIntegrals::edge_inside`] and by the general
    /// walk, in a tile `side` texels across.
    fn inside_and_walked(
        table: &RowIntegrals,
        side: usize,
        p: [f64; 2],
        q: [f64; 2],
    ) -> ([f64; 4], [f64; 4]) {
        let mut walked = [0.0f64; 4];
        table.edge::<false>(Extent::WHOLE.within(side), p, q, &mut walked);
        (table.edge_inside(p, q, [0.0; 4]), walked)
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
            let got = table.boundary(Extent::WHOLE, &poly);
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
            if let Some(edge) = upwards(p, q) {
                table.edge_planned(edge, table.rows_crossed(edge), &mut got);
            }
            table.edge::<false>(whole, p, q, &mut want);
            prop_assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{:?} vs {:?}", got, want);
        }

        /// An edge at least [`SHALLOW`] across a row, walked by where it
        /// crosses the rows' borders, has the general walk's sums up to
        /// rounding, in a small tile and in one of the cache's size (where
        /// `G` reaches about 2^15 and its differences lose the most), on
        /// texel borders and the tile's too; and `edge_inside` takes it.
        #[test]
        fn the_walk_across_rows_is_the_general_walk(
            seed in any::<u64>(),
            p in prop::array::uniform2(0.0f64..=1.0),
            q in prop::array::uniform2(0.0f64..=1.0),
            snap in 0u8..16,
            whole_tile in any::<bool>(),
        ) {
            let (side, table) = small_or_whole_tile(seed, whole_tile);
            let on = |v: f64, bit: u8| in_pixels(v, side, snap & bit != 0);
            let (p, q) = ([on(p[0], 1), on(p[1], 2)], [on(q[0], 4), on(q[1], 8)]);
            let edge = upwards(p, q);
            prop_assume!(edge.is_some());
            let edge @ (lo, hi, _) = edge.expect("not level");
            let dxdy = (hi[0] - lo[0]) / (hi[1] - lo[1]);
            prop_assume!(dxdy.abs() >= SHALLOW && table.column_of(edge).is_none());
            let mut across = [0.0f64; 4];
            table.edge_across_rows(edge, table.rows_crossed(edge), dxdy, &mut across);
            let (inside, want) = inside_and_walked(&table, side, p, q);
            let bound = if whole_tile { 1e-9 } else { 1e-11 };
            for k in 0..4 {
                prop_assert!((across[k] - want[k]).abs() <= bound * (1.0 + want[k].abs()), "{:?} vs {:?}", across, want);
            }
            prop_assert_eq!(inside.map(f64::to_bits), across.map(f64::to_bits));
        }

        /// An edge within one column of texels, walked without a plan per
        /// row, has the general walk's sums up to rounding; and it is taken
        /// that way (on its column's borders too), an edge leaving the
        /// column is not.
        #[test]
        fn the_walk_in_a_column_is_the_general_walk(
            seed in any::<u64>(),
            column in 0..SIDE,
            across in prop::array::uniform2(0.0f64..=1.0),
            ys in prop::array::uniform2(0.0f64..SIDE as f64),
            snap in 0u8..16,
            out in 1e-9f64..0.5,
        ) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            let on = |v: f64, bit: u8| if snap & bit != 0 { v.round() } else { v };
            let x = |t: f64| column as f64 + t;
            let (p, q) = ([x(on(across[0], 1)), on(ys[0], 2)], [x(on(across[1], 4)), on(ys[1], 8)]);
            let (got, want) = inside_and_walked(&table, SIDE, p, q);
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() <= 1e-12 * (1.0 + want[k].abs()), "{:?} vs {:?}", got, want);
            }
            if let Some(edge) = upwards(p, q) {
                // On the border of two columns, an edge lies in the right one.
                let on_right = p[0] == x(1.0) && q[0] == x(1.0) && column + 1 < SIDE;
                let expected = column as f64 + if on_right { 1.0 } else { 0.0 };
                prop_assert_eq!(table.column_of(edge), Some(expected));
                // Past the column's right border by `out`, the edge is planned.
                let beyond = upwards([x(0.5), p[1]], [x(1.0 + out), q[1]]).expect("not level");
                prop_assert_eq!(table.column_of(beyond), None);
            }
        }

        /// The same in a tile of the cache's size, where the columns'
        /// weighted sums reach about 2^23 (and their differences lose the
        /// most to rounding): the in-column walk's sums stay within 1e-7 of
        /// the general walk's, far below what an f32 mean over the texels a
        /// box reads (at least one) can show.
        #[test]
        fn the_walk_in_a_column_is_the_general_walk_in_a_whole_tile(
            seed in any::<u64>(),
            column in 0..256usize,
            across in prop::array::uniform2(0.0f64..=1.0),
            ys in prop::array::uniform2(0.0f64..256.0),
        ) {
            const TILE: usize = 256;
            let table = RowIntegrals::new(&texels_of(seed, TILE), TILE);
            let x = |t: f64| column as f64 + t;
            let (p, q) = ([x(across[0]), ys[0]], [x(across[1]), ys[1]]);
            let (got, want) = inside_and_walked(&table, TILE, p, q);
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() <= 1e-7, "{:?} vs {:?}", got, want);
            }
        }

        /// An upright edge, read from the running sums at its ends, has the
        /// general walk's sums up to rounding, in a small tile and in one of
        /// the cache's size (where the running sums reach 2^16 and their
        /// differences lose the most); on texel borders and the tile's too.
        #[test]
        fn an_upright_edge_is_the_general_walk(
            seed in any::<u64>(),
            x in 0.0f64..=1.0,
            ys in prop::array::uniform2(0.0f64..=1.0),
            snap in 0u8..8,
            whole_tile in any::<bool>(),
        ) {
            let (side, table) = small_or_whole_tile(seed, whole_tile);
            let on = |v: f64, bit: u8| in_pixels(v, side, snap & bit != 0);
            let (p, q) = ([on(x, 1), on(ys[0], 2)], [on(x, 1), on(ys[1], 4)]);
            let (got, want) = inside_and_walked(&table, side, p, q);
            for k in 0..4 {
                prop_assert!((got[k] - want[k]).abs() <= 1e-9 * (1.0 + want[k].abs()), "{:?} vs {:?}", got, want);
            }
        }

        /// Rectangles aligned with the texels but not on their borders, from
        /// any corner (a level or an upright edge first) in either winding,
        /// are read from the running sums at their corners, and sum each
        /// texel by the area of it covered, as the walk edge by edge does.
        #[test]
        fn axis_aligned_rectangles_sum_the_covered_areas(
            seed in any::<u64>(),
            x in prop::array::uniform2(0.0f64..=SIDE as f64),
            y in prop::array::uniform2(0.0f64..=SIDE as f64),
            first in 0usize..4,
            reversed in any::<bool>(),
        ) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            let mut poly = [[x[0], y[0]], [x[1], y[0]], [x[1], y[1]], [x[0], y[1]]];
            poly.rotate_left(first);
            if reversed {
                poly.reverse();
            }
            let area = 0.5 * (0..4).map(|k| {
                let (a, b) = (poly[k], poly[(k + 1) % 4]);
                a[0] * b[1] - b[0] * a[1]
            }).sum::<f64>();
            prop_assert!(table.rectangle(&poly).is_some());
            // A corner moved off the rectangle makes it another polygon.
            let mut moved = poly;
            moved[first % 4][first % 2] += 1e-6;
            prop_assert!(table.rectangle(&moved).is_none() || x[0] == x[1] || y[0] == y[1]);
            let got = table.boundary(Extent::WHOLE, &poly);
            let want = naive(&tex, &poly);
            let mut walked = [0.0f64; 4];
            for k in 0..4 {
                walked = table.edge_inside(poly[k], poly[(k + 1) % 4], walked);
            }
            for k in 0..4 {
                prop_assert!((got[k] * area.signum() - want[k]).abs() < 1e-9, "channel {}: {:?} vs {:?}", k, got, want);
                prop_assert!((got[k] - walked[k]).abs() < 1e-9, "channel {}: {:?} vs {:?}", k, got, walked);
            }
        }

        #[test]
        fn axis_aligned_rectangles_sum_their_texels(seed in any::<u64>(), x0 in 0usize..SIDE, y0 in 0usize..SIDE, w in 1usize..6, h in 1usize..6) {
            let tex = texels(seed);
            let table = RowIntegrals::new(&tex, SIDE);
            let (x1, y1) = ((x0 + w).min(SIDE), (y0 + h).min(SIDE));
            let (fx0, fy0, fx1, fy1) = (x0 as f64, y0 as f64, x1 as f64, y1 as f64);
            let got = table.boundary(Extent::WHOLE, &[[fx0, fy0], [fx1, fy0], [fx1, fy1], [fx0, fy1]]);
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
            table.boundary(Extent::WHOLE, &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
            [0.0; 4]
        );
    }
}
