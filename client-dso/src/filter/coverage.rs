//! Exact area coverage of a convex polygon over a grid of unit cells, by
//! signed-area accumulation (as font rasterisers do): each edge deposits, row
//! by row, the change in coverage it causes; a prefix sum along each row then
//! gives every cell's covered area.

use super::round::{ceil, floor};

/// A grid of `stride × rows` accumulators; cells are `[i, i+1) × [j, j+1)`.
/// Polygons must lie in `x ∈ [0, stride − 2]`, `y ∈ [0, rows]` (so that
/// [`floor`] and [`ceil`] are exact).
#[derive(Debug)]
pub struct Grid<'a> {
    acc: &'a mut [f64],
    stride: usize,
    rows: usize,
}

impl<'a> Grid<'a> {
    pub fn new(buffer: &'a mut Vec<f64>, stride: usize, rows: usize) -> Self {
        buffer.clear();
        buffer.resize(stride * rows, 0.0);
        Grid {
            acc: buffer.as_mut_slice(),
            stride,
            rows,
        }
    }

    /// Adds a closed polygon (either winding).
    pub fn polygon(&mut self, verts: &[[f64; 2]]) {
        for k in 0..verts.len() {
            self.edge(verts[k], verts[(k + 1) % verts.len()]);
        }
    }

    fn edge(&mut self, p0: [f64; 2], p1: [f64; 2]) {
        if p0[1] == p1[1] {
            return;
        }
        let (dir, p0, p1) = if p0[1] < p1[1] {
            (1.0, p0, p1)
        } else {
            (-1.0, p1, p0)
        };
        let dxdy = (p1[0] - p0[0]) / (p1[1] - p0[1]);
        let mut x = p0[0];
        let y0 = (floor(p0[1]).max(0.0)) as usize;
        let y1 = (ceil(p1[1]) as usize).min(self.rows);
        let last = self.stride - 1;
        // The row's top as a float, counted along (no conversion per row).
        let mut top = y0 as f64;
        for y in y0..y1 {
            let row = &mut self.acc[y * self.stride..(y + 1) * self.stride];
            let bottom = top + 1.0;
            let dy = below(bottom, p1[1]) - above(top, p0[1]);
            top = bottom;
            let xnext = x + dxdy * dy;
            let d = dy * dir;
            let (xa, xb) = if x < xnext { (x, xnext) } else { (xnext, x) };
            let xa_floor = floor(xa);
            let ia = column(xa_floor).min(last - 1);
            let xb_ceil = ceil(xb);
            let ib = column(xb_ceil).min(last);
            if ib <= ia + 1 {
                // The edge stays within one column in this row.
                let xmf = 0.5 * (x + xnext) - xa_floor;
                row[ia] += d - d * xmf;
                row[ia + 1] += d * xmf;
            } else {
                let s = 1.0 / (xb - xa);
                let fa = xa - xa_floor;
                let a0 = 0.5 * s * (1.0 - fa) * (1.0 - fa);
                let fb = xb - xb_ceil + 1.0;
                let am = 0.5 * s * fb * fb;
                row[ia] += d * a0;
                if ib == ia + 2 {
                    row[ia + 1] += d * (1.0 - a0 - am);
                } else {
                    let a1 = s * (1.5 - fa);
                    row[ia + 1] += d * (a1 - a0);
                    for cell in &mut row[ia + 2..ib - 1] {
                        *cell += d * s;
                    }
                    let a2 = a1 + (ib - ia - 3) as f64 * s;
                    row[ib - 1] += d * (1.0 - a2 - am);
                }
                row[ib] += d * am;
            }
            x = xnext;
        }
    }

    /// Turns the accumulators into covered areas, row by row.
    #[cfg(test)]
    pub fn resolve(&mut self) {
        for row in self.acc.chunks_exact_mut(self.stride) {
            let mut sum = 0.0;
            for cell in row {
                sum += *cell;
                *cell = sum.abs();
            }
        }
    }

    /// Row `j`'s accumulators before [`Grid::resolve`]: the absolute value
    /// of their running sum is each cell's covered area (what `resolve`
    /// stores), for a caller that reads each cell once.
    #[inline]
    pub fn deposits(&self, j: usize) -> &[f64] {
        &self.acc[j * self.stride..(j + 1) * self.stride]
    }

    /// Covered area of cell `(i, j)` (after [`Grid::resolve`]).
    #[cfg(test)]
    pub fn area(&self, i: usize, j: usize) -> f64 {
        self.acc[j * self.stride + i]
    }
}

/// The smaller of two numbers of the grid (plain comparisons: they are
/// finite, so `f64::min`'s NaN handling is not needed).
#[inline(always)]
fn below(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two numbers of the grid.
#[inline(always)]
fn above(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// The column index of a whole number `x` of the grid (negative counts as
/// 0): below 2^52, adding 2^52 leaves `x` as the low bits of the sum, which
/// costs less than a saturating conversion.
#[inline(always)]
fn column(x: f64) -> usize {
    const TWO_52: f64 = (1u64 << 52) as f64;
    (above(x, 0.0) + TWO_52)
        .to_bits()
        .wrapping_sub(TWO_52.to_bits()) as usize
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Area of a convex polygon clipped to one cell (Sutherland–Hodgman).
    pub(crate) fn clipped_area(poly: &[[f64; 2]], i: f64, j: f64) -> f64 {
        let mut p: Vec<[f64; 2]> = poly.to_vec();
        let planes: [(usize, f64, bool); 4] = [
            (0, i, true),
            (0, i + 1.0, false),
            (1, j, true),
            (1, j + 1.0, false),
        ];
        for (axis, at, keep_above) in planes {
            let inside = |q: &[f64; 2]| {
                if keep_above {
                    q[axis] >= at
                } else {
                    q[axis] <= at
                }
            };
            let mut out = Vec::new();
            for k in 0..p.len() {
                let (a, b) = (p[k], p[(k + 1) % p.len()]);
                if inside(&a) {
                    out.push(a);
                }
                if inside(&a) != inside(&b) {
                    let t = (at - a[axis]) / (b[axis] - a[axis]);
                    out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                }
            }
            p = out;
            if p.is_empty() {
                return 0.0;
            }
        }
        let n = p.len();
        (0..n)
            .map(|k| p[k][0] * p[(k + 1) % n][1] - p[(k + 1) % n][0] * p[k][1])
            .sum::<f64>()
            .abs()
            * 0.5
    }

    proptest! {
        #[test]
        fn coverage_is_the_exact_clipped_area(
            cx in 3.0f64..5.0, cy in 3.0f64..5.0,
            ax in -2.5f64..2.5, ay in -2.5f64..2.5, bx in -2.5f64..2.5, by in -2.5f64..2.5,
        ) {
            let c = [cx, cy];
            let p = |s: f64, t: f64| [c[0] + 0.5 * (s * ax + t * bx), c[1] + 0.5 * (s * ay + t * by)];
            let poly = [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)];
            let mut buffer = Vec::new();
            let mut grid = Grid::new(&mut buffer, 10, 8);
            grid.polygon(&poly);
            grid.resolve();
            let mut total = 0.0;
            for j in 0..8 {
                for i in 0..9 {
                    let want = clipped_area(&poly, i as f64, j as f64);
                    prop_assert!((grid.area(i, j) - want).abs() < 1e-9, "cell {},{}: {} vs {}", i, j, grid.area(i, j), want);
                    total += want;
                }
            }
            prop_assert!((total - (ax * by - ay * bx).abs()).abs() < 1e-9);
        }
    }
}
