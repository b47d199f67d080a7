//! Bilinear interpolation between the four texel centres around the centre.

use super::{Taps, texels};
use crate::colour::decode;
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
    let [x, y] = texels(layout, level, center);
    let (x, y) = (x - 0.5, y - 0.5);
    let (i, j) = (Layout::texel_index(x), Layout::texel_index(y));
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
        fx: (x - i as f64).clamp(0.0, 1.0) as f32,
        fy: (y - j as f64).clamp(0.0, 1.0) as f32,
        plan: planner.plan(layout, level, rect),
        rect,
    }
}

pub(super) fn eval<S: TileSource + ?Sized>(taps: &Taps, layout: &Pyramid, src: &S) -> [f32; 4] {
    let w = Window::planned(layout, taps.level, taps.plan, src);
    let (i, j, fx, fy) = (taps.i, taps.j, taps.fx, taps.fy);
    let [p, q, r, t] = w.quad(i, j);
    let (a, b, c, d) = (decode(p), decode(q), decode(r), decode(t));
    let mut out = [0.0; 4];
    for k in 0..4 {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bottom = c[k] + (d[k] - c[k]) * fx;
        out[k] = top + (bottom - top) * fy;
    }
    out
}
