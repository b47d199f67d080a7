//! The texel under the centre.

use super::{Taps, texels};
use crate::colour::decode;
use crate::pyramid::Pyramid;
use crate::source::{Planner, TileSource, Window};
use vtex_proto::tiling::{Layout, TexelRect};

pub(super) fn prepare(
    center: [f64; 2],
    level: u32,
    layout: &Pyramid,
    planner: &mut Planner,
) -> Taps {
    let [x, y] = texels(layout, level, center);
    let (i, j) = (Layout::texel_index(x), Layout::texel_index(y));
    let rect = TexelRect {
        x0: i,
        y0: j,
        x1: i.saturating_add(1),
        y1: j.saturating_add(1),
    };
    Taps {
        level,
        i,
        j,
        fx: 0.0,
        fy: 0.0,
        plan: planner.plan(layout, level, rect),
        rect,
    }
}

pub(super) fn eval<S: TileSource + ?Sized>(taps: &Taps, layout: &Pyramid, src: &S) -> [f32; 4] {
    decode(Window::planned(layout, taps.level, taps.plan, src).texel(taps.i, taps.j))
}
