//! Pure f64 geometry for the tile rasteriser: clipping outlines to a window so
//! that tiny-skia only ever sees small, exact, tile-local coordinates.
//!
//! The window is a rectangle of level texels whose sides lie on a global grid
//! ([`GRID`] texels). Every edge is split where it crosses a grid line, at a
//! point computed from the edge alone, so two windows that both hold an edge
//! hold the same pieces of it; pieces outside the window are clamped onto its
//! border, which keeps the winding number of every point inside the window
//! (a piece left of the window becomes a vertical edge on its left side;
//! pieces above, below or to the right add no winding inside). Coordinates
//! are rounded to 1/256 texel, which f32 holds exactly in a window, and which
//! is the finest step of tiny-skia's anti-aliasing; so adjacent tiles draw the
//! texels they share from identical edges.

/// Window sides lie on multiples of this many texels.
pub const GRID: i64 = 16;
/// Positions are rounded to 1/QUANTUM texel.
const QUANTUM: f64 = 256.0;
/// Deepest binary subdivision of a curve.
const MAX_CURVE_DEPTH: u32 = 40;

/// An axis-aligned rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub const EMPTY: Rect = Rect {
        x0: f64::INFINITY,
        y0: f64::INFINITY,
        x1: f64::NEG_INFINITY,
        y1: f64::NEG_INFINITY,
    };

    pub fn of_points(points: &[[f64; 2]]) -> Rect {
        points.iter().fold(Rect::EMPTY, |r, p| r.including(*p))
    }

    pub fn including(self, [x, y]: [f64; 2]) -> Rect {
        Rect {
            x0: self.x0.min(x),
            y0: self.y0.min(y),
            x1: self.x1.max(x),
            y1: self.y1.max(y),
        }
    }

    pub fn union(self, o: Rect) -> Rect {
        Rect {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    pub fn expanded(self, by: f64) -> Rect {
        Rect {
            x0: self.x0 - by,
            y0: self.y0 - by,
            x1: self.x1 + by,
            y1: self.y1 + by,
        }
    }

    pub fn scaled(self, sx: f64, sy: f64) -> Rect {
        Rect {
            x0: self.x0 * sx,
            y0: self.y0 * sy,
            x1: self.x1 * sx,
            y1: self.y1 * sy,
        }
    }

    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 <= o.x1 && o.x0 <= self.x1 && self.y0 <= o.y1 && o.y0 <= self.y1
    }

    pub fn is_empty(&self) -> bool {
        !(self.x0 <= self.x1 && self.y0 <= self.y1)
    }

    /// Whether the rectangle lies wholly in one of the four half-planes
    /// outside `window` (then its clamped outline runs along one side).
    fn outside_on_one_side(&self, w: &Rect) -> bool {
        self.x1 <= w.x0 || self.x0 >= w.x1 || self.y1 <= w.y0 || self.y0 >= w.y1
    }
}

/// A window of level texels with grid-aligned sides, and the outlines
/// clipped to it, in window-local coordinates.
#[derive(Debug)]
pub struct Clipper {
    /// The window in level texels; sides on multiples of [`GRID`].
    pub window: Rect,
    path: tiny_skia::PathBuilder,
    /// The current contour has a point.
    open: bool,
    last: [f64; 2],
    /// Parameters of the grid crossings of the edge being split.
    crossings: Vec<f64>,
}

impl Clipper {
    pub fn new(window: Rect) -> Clipper {
        debug_assert!(
            [window.x0, window.y0, window.x1, window.y1]
                .iter()
                .all(|v| v % GRID as f64 == 0.0)
        );
        Clipper {
            window,
            path: tiny_skia::PathBuilder::new(),
            open: false,
            last: [0.0; 2],
            crossings: Vec::new(),
        }
    }

    /// Starts a closed contour (a ring of a fill, or a stroke's outline).
    pub fn begin(&mut self) {
        self.end();
    }

    /// Closes the current contour.
    pub fn end(&mut self) {
        if self.open {
            self.path.close();
            self.open = false;
        }
    }

    /// Adds the line from the previous point to `p` (level texels); the first
    /// point of a contour only moves there.
    pub fn line_to(&mut self, p: [f64; 2]) {
        if !self.open {
            self.emit(p);
            self.last = p;
            return;
        }
        let a = self.last;
        self.last = p;
        if a == p {
            return;
        }
        // Whole edge on one side outside: its clamped image is enough. An
        // edge inside one grid cell has nothing to split.
        if Rect::of_points(&[a, p]).outside_on_one_side(&self.window) || self.same_cell(a, p) {
            self.emit(p);
            return;
        }
        self.split_at_grid(a, p);
    }

    /// Whether both points lie inside the window in one grid cell.
    #[inline]
    fn same_cell(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let w = &self.window;
        let (ax, ay, bx, by) = (a[0] - w.x0, a[1] - w.y0, b[0] - w.x0, b[1] - w.y0);
        let (width, height) = (w.x1 - w.x0, w.y1 - w.y0);
        let inside = |x: f64, limit: f64| x >= 0.0 && x < limit;
        // Non-negative, so truncation is the floor.
        let cell = |x: f64| x as i64 / GRID;
        inside(ax, width)
            && inside(bx, width)
            && inside(ay, height)
            && inside(by, height)
            && cell(ax) == cell(bx)
            && cell(ay) == cell(by)
    }

    /// Adds a straight run known to lie on one side outside the window: only
    /// its last point matters once clamped.
    pub fn skip_to(&mut self, p: [f64; 2]) {
        if self.open {
            self.emit(p);
            self.last = p;
        } else {
            self.line_to(p);
        }
    }

    /// Adds a cubic Bézier from the previous point, flattened to within
    /// `tolerance` texels near the window; sub-curves whose hull lies on one
    /// side outside the window become their chords.
    pub fn cubic_to(&mut self, c1: [f64; 2], c2: [f64; 2], p: [f64; 2], tolerance: f64) {
        let p0 = self.last;
        self.subdivide([p0, c1, c2, p], tolerance, 0);
    }

    /// Halves the curve at dyadic parameters, so the pieces inside a window
    /// are the same in every window; a piece whose hull lies on one side
    /// outside clamps onto the same border run as its chord.
    fn subdivide(&mut self, c: [[f64; 2]; 4], tolerance: f64, depth: u32) {
        let hull = Rect::of_points(&c);
        if depth >= MAX_CURVE_DEPTH
            || hull.outside_on_one_side(&self.window)
            || cubic_flatness(&c) <= tolerance
        {
            self.line_to(c[3]);
            return;
        }
        let (left, right) = split_cubic(&c);
        self.subdivide(left, tolerance, depth + 1);
        self.subdivide(right, tolerance, depth + 1);
    }

    /// The outlines so far, in window-local f32 coordinates.
    pub fn finish(mut self) -> Option<tiny_skia::Path> {
        self.end();
        self.path.finish()
    }

    /// Splits `a → b` where it crosses grid lines (at points computed from the
    /// edge alone), and emits every piece clamped.
    fn split_at_grid(&mut self, a: [f64; 2], b: [f64; 2]) {
        let mut ts = std::mem::take(&mut self.crossings);
        grid_crossings(a, b, &self.window, &mut ts);
        for &t in &ts {
            self.emit(lerp(a, b, t));
        }
        self.emit(b);
        self.crossings = ts;
    }

    /// Clamps a point to the window, rounds it, and appends it.
    fn emit(&mut self, [x, y]: [f64; 2]) {
        let w = &self.window;
        let (lx, ly) = (
            local(x.clamp(w.x0, w.x1), w.x0),
            local(y.clamp(w.y0, w.y1), w.y0),
        );
        if self.open {
            self.path.line_to(lx, ly);
        } else {
            self.path.move_to(lx, ly);
            self.open = true;
        }
    }
}

/// The parameters, in order, where `a → b` crosses the grid lines inside
/// the window (its sides included), computed from the edge alone.
fn grid_crossings(a: [f64; 2], b: [f64; 2], window: &Rect, ts: &mut Vec<f64>) {
    ts.clear();
    for axis in 0..2 {
        let (lo, hi) = (a[axis].min(b[axis]), a[axis].max(b[axis]));
        let (w0, w1) = if axis == 0 {
            (window.x0, window.x1)
        } else {
            (window.y0, window.y1)
        };
        let first = ((lo.max(w0) / GRID as f64).ceil() as i64) * GRID;
        let last = ((hi.min(w1) / GRID as f64).floor() as i64) * GRID;
        let mut g = first;
        while g <= last {
            let t = (g as f64 - a[axis]) / (b[axis] - a[axis]);
            if t > 0.0 && t < 1.0 {
                ts.push(t);
            }
            g += GRID;
        }
    }
    ts.sort_unstable_by(f64::total_cmp);
}

/// The same formula from the same endpoints in every window.
#[inline]
fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// Rounds a level-texel coordinate and makes it window-local.
#[inline]
fn local(v: f64, lo: f64) -> f32 {
    ((v * QUANTUM).round() / QUANTUM - lo) as f32
}

/// Largest distance of the control points from the chord: an upper bound of
/// the curve's distance from it.
fn cubic_flatness(c: &[[f64; 2]; 4]) -> f64 {
    let d = |p: [f64; 2], q: [f64; 2]| {
        let (ux, uy) = (
            3.0 * p[0] - 2.0 * c[0][0] - q[0],
            3.0 * p[1] - 2.0 * c[0][1] - q[1],
        );
        ux * ux + uy * uy
    };
    // Wang-style bound: max |3c1 - 2p0 - p3|, |3c2 - p0 - 2p3| over 16.
    let a = d(c[1], c[3]);
    let (vx, vy) = (
        3.0 * c[2][0] - c[0][0] - 2.0 * c[3][0],
        3.0 * c[2][1] - c[0][1] - 2.0 * c[3][1],
    );
    (a.max(vx * vx + vy * vy) / 16.0).sqrt()
}

fn split_cubic(c: &[[f64; 2]; 4]) -> ([[f64; 2]; 4], [[f64; 2]; 4]) {
    let mid = |p: [f64; 2], q: [f64; 2]| [(p[0] + q[0]) * 0.5, (p[1] + q[1]) * 0.5];
    let (ab, bc, cd) = (mid(c[0], c[1]), mid(c[1], c[2]), mid(c[2], c[3]));
    let (abc, bcd) = (mid(ab, bc), mid(bc, cd));
    let m = mid(abc, bcd);
    ([c[0], ab, abc, m], [m, bcd, cd, c[3]])
}

/// The part of segment `a → b` within `rect` as parameters `(t0, t1)`, or
/// `None` (Liang–Barsky).
pub fn clip_segment(a: [f64; 2], b: [f64; 2], rect: &Rect) -> Option<(f64, f64)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a[0] - rect.x0),
        (dx, rect.x1 - a[0]),
        (-dy, a[1] - rect.y0),
        (dy, rect.y1 - a[1]),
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
    (t0 <= t1).then_some((t0, t1))
}

/// A window of level texels, grown to the grid with at least `margin` texels
/// on every side.
pub fn grid_window(x0: i64, y0: i64, x1: i64, y1: i64, margin: i64) -> (i64, i64, i64, i64) {
    let down = |v: i64| (v - margin).div_euclid(GRID) * GRID;
    let up = |v: i64| (v + margin + GRID - 1).div_euclid(GRID) * GRID;
    (down(x0), down(y0), up(x1), up(y1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window() -> Rect {
        Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 32.0,
            y1: 32.0,
        }
    }

    /// Winding number of a point for a polygon (naive reference).
    fn winding(points: &[(f32, f32)], (px, py): (f32, f32)) -> i32 {
        let mut w = 0;
        for i in 0..points.len() {
            let (a, b) = (points[i], points[(i + 1) % points.len()]);
            if a.1 <= py && b.1 > py && (b.0 - a.0) * (py - a.1) - (px - a.0) * (b.1 - a.1) > 0.0 {
                w += 1;
            } else if a.1 > py
                && b.1 <= py
                && (b.0 - a.0) * (py - a.1) - (px - a.0) * (b.1 - a.1) < 0.0
            {
                w -= 1;
            }
        }
        w
    }

    fn contour_points(path: &tiny_skia::Path) -> Vec<(f32, f32)> {
        path.points().iter().map(|p| (p.x, p.y)).collect()
    }

    #[test]
    fn clamping_keeps_the_winding_inside() {
        // A big triangle around the window, and one crossing it.
        for ring in [
            vec![[-100.0, -100.0], [300.0, -50.0], [-50.0, 400.0]],
            vec![[-10.0, 5.0], [50.0, 20.0], [10.0, 60.0], [20.0, 10.0]],
            vec![[5.0, -40.0], [6.0, 80.0], [7.0, -40.0]],
        ] {
            let mut clipper = Clipper::new(window());
            clipper.begin();
            for p in &ring {
                clipper.line_to(*p);
            }
            clipper.line_to(ring[0]);
            let clipped = contour_points(&clipper.finish().unwrap());
            let original: Vec<(f32, f32)> =
                ring.iter().map(|p| (p[0] as f32, p[1] as f32)).collect();
            for y in 0..32 {
                for x in 0..32 {
                    let p = (x as f32 + 0.37, y as f32 + 0.61);
                    assert_eq!(
                        winding(&clipped, p),
                        winding(&original, p),
                        "{ring:?} at {p:?}"
                    );
                }
            }
            assert!(
                clipped
                    .iter()
                    .all(|&(x, y)| (0.0..=32.0).contains(&x) && (0.0..=32.0).contains(&y))
            );
        }
    }

    #[test]
    fn pieces_do_not_depend_on_the_window() {
        // One edge seen from two overlapping windows: the pieces inside both agree.
        let (a, b) = ([3.3, 1.7], [61.9, 40.2]);
        let pieces = |w: Rect| {
            let mut c = Clipper::new(w);
            c.begin();
            c.line_to(a);
            c.line_to(b);
            let shift = (w.x0 as f32, w.y0 as f32);
            contour_points(&c.finish().unwrap())
                .into_iter()
                .map(|(x, y)| (x + shift.0, y + shift.1))
                .filter(|&(x, y)| x > 16.0 && x < 48.0 && y > 16.0 && y < 32.0)
                .collect::<Vec<_>>()
        };
        let left = pieces(Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 48.0,
            y1: 48.0,
        });
        let right = pieces(Rect {
            x0: 16.0,
            y0: 16.0,
            x1: 80.0,
            y1: 64.0,
        });
        assert!(!left.is_empty());
        assert_eq!(left, right);
    }

    #[test]
    fn liang_barsky() {
        let r = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        assert_eq!(
            clip_segment([-10.0, 5.0], [20.0, 5.0], &r),
            Some((1.0 / 3.0, 2.0 / 3.0))
        );
        assert_eq!(clip_segment([-10.0, 15.0], [20.0, 15.0], &r), None);
        assert_eq!(clip_segment([2.0, 2.0], [3.0, 3.0], &r), Some((0.0, 1.0)));
    }

    #[test]
    fn windows_snap_to_the_grid() {
        assert_eq!(grid_window(-4, 252, 260, 516, 8), (-16, 240, 272, 528));
        assert_eq!(grid_window(1020, 0, 1024, 4, 8), (1008, -16, 1040, 16));
    }
}
