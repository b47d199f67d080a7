//! The texel under the centre.

use super::{Taps, texels, unorm};
use crate::footprint::Footprint;
use crate::pyramid::Pyramid;
use crate::source::{TileSource, Window, plan};
use vtex_proto::tiling::{Layout, TexelRect};

pub(super) fn prepare(fp: &Footprint, layout: &Pyramid) -> Taps {
    let [x, y] = texels(layout, fp.level, fp.center);
    let (i, j) = (Layout::texel_index(x), Layout::texel_index(y));
    let rect = TexelRect {
        x0: i,
        y0: j,
        x1: i.saturating_add(1),
        y1: j.saturating_add(1),
    };
    Taps {
        level: fp.level,
        i,
        j,
        fx: 0.0,
        fy: 0.0,
        plan: plan(layout, fp.level, rect),
        rect,
    }
}

pub(super) fn eval<S: TileSource + ?Sized>(taps: &Taps, layout: &Pyramid, src: &S) -> [f32; 4] {
    unorm(Window::planned(layout, taps.level, taps.plan, src).texel(taps.i, taps.j))
}
