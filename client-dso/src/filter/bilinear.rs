//! Bilinear interpolation between the four texel centres around the centre.

use super::{Taps, texels};
use crate::colour::{DECODE, decode};
use crate::pyramid::Pyramid;
use crate::source::{Planner, TileSource, Window};
use vtex_proto::tiling::{Layout, TexelRect};

/// The 2 x 2 texels and the weights of the far column and row.
pub(super) fn prepare(
    center: [f64; 2],
    level: u32,
    layout: &Pyramid,
    planner: &mut Planner,
) -> Taps {
    let (i, j, fx, fy) = origin(center, level, layout);
    let rect = TexelRect {
        x0: i,
        y0: j,
        x1: i.saturating_add(2),
        y1: j.saturating_add(2),
    };
    Taps {
        level,
        i,
        j,
        fx,
        fy,
        plan: planner.plan(layout, level, rect),
        rect,
    }
}

/// The first of the 2 x 2 texels around `center` at `level`, and the
/// weights of the far column and row.
#[inline]
fn origin(center: [f64; 2], level: u32, layout: &Pyramid) -> (i64, i64, f32, f32) {
    let [x, y] = texels(layout, level, center);
    let (x, y) = (x - 0.5, y - 0.5);
    let (i, j) = (Layout::texel_index(x), Layout::texel_index(y));
    (
        i,
        j,
        (x - i as f64).clamp(0.0, 1.0) as f32,
        (y - j as f64).clamp(0.0, 1.0) as f32,
    )
}

pub(super) fn eval<S: TileSource + ?Sized>(taps: &Taps, layout: &Pyramid, src: &S) -> [f32; 4] {
    let w = Window::planned(layout, taps.level, taps.plan, src);
    blend(w.quad(taps.i, taps.j), taps.fx, taps.fy)
}

/// Texels `(i, j)`, `(i+1, j)`, `(i, j+1)`, `(i+1, j+1)` decoded and
/// interpolated.
#[inline(always)]
pub(crate) fn blend(texels: [[u8; 4]; 4], fx: f32, fy: f32) -> [f32; 4] {
    let [p, q, r, t] = texels;
    if p[3] & q[3] & r[3] & t[3] == 255 {
        // Opaque (nearly every texel of a map): no branch per texel, and
        // alpha is 1 (what interpolating ones gives for weights in [0, 1]).
        let c = |k: usize| opaque_channel(&texels, k, fx, fy);
        return [c(0), c(1), c(2), 1.0];
    }
    let (a, b, c, d) = (decode(p), decode(q), decode(r), decode(t));
    std::array::from_fn(|k| lerp(lerp(a[k], b[k], fx), lerp(c[k], d[k], fx), fy))
}

/// Channel `k` of [`blend`] of four opaque texels. (A function, not a
/// closure, so that it can be inlined by order: where the compiler chose, a
/// lookup resolved ahead in an incoherent batch called it, 12% more
/// instructions.)
#[inline(always)]
fn opaque_channel([p, q, r, t]: &[[u8; 4]; 4], k: usize, fx: f32, fy: f32) -> f32 {
    let d = |v: &[u8; 4]| DECODE[v[k] as usize];
    lerp(lerp(d(p), d(q), fx), lerp(d(r), d(t), fx), fy)
}

/// The interpolation every bilinear read uses (the batch's blocks too, so
/// that their values are the same bit for bit).
#[inline(always)]
pub(crate) fn lerp(x: f32, y: f32, w: f32) -> f32 {
    x + (y - x) * w
}
