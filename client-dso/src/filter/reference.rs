//! The ground truth the other filters are measured against: the mean over
//! the exact quad (its parallelogram, no anisotropy cap, no widening), by
//! stratified supersampling at the level where its shorter axis spans 8 to 16
//! texels — there the texel grid is fine against the quad, so the texel model
//! barely matters — clamped to the deepest level. Two samples per texel along
//! each axis, at most `MAX_SAMPLES_MAJOR × MAX_SAMPLES_MINOR`; the level is
//! coarser where the longer axis would span more than `MAX_TEXELS_MAJOR`.

use super::texels;
use crate::colour::decode;
use crate::footprint::{Footprint, cross, finest_level_spanning_one_texel, length};
use crate::pyramid::Pyramid;
use crate::source::{Plan, TileSource, Window};
use vtex_proto::tiling::{Layout, TexelRect};

/// Levels finer than the one where the shorter axis spans a texel.
const EXTRA_LEVELS: i64 = 3;
const MAX_SAMPLES_MAJOR: u32 = 2048;
const MAX_TEXELS_MAJOR: f64 = (MAX_SAMPLES_MAJOR / 2) as f64;
const MAX_SAMPLES_MINOR: u32 = 64;

/// The sample grid of one lookup, in texels of its level.
#[derive(Clone, Copy, Debug)]
pub struct Grid {
    level: u32,
    /// Corner of the parallelogram and its two edge vectors.
    origin: [f64; 2],
    major: [f64; 2],
    minor: [f64; 2],
    samples: (u32, u32),
    /// The texels the samples fall in.
    rect: TexelRect,
}

impl Grid {
    pub(super) fn new(fp: &Footprint, layout: &Pyramid) -> Grid {
        let max_level = layout.max_level();
        let level0 = texels(layout, 0, [1.0, 1.0]);
        let a0 = [fp.major[0] * level0[0], fp.major[1] * level0[1]];
        let b0 = [fp.minor[0] * level0[0], fp.minor[1] * level0[1]];
        let long = length(a0);
        let width = if long > 0.0 {
            cross(a0, b0).abs() / long
        } else {
            0.0
        };
        // Fine enough for the shorter axis, but not so fine that the longer
        // one spans more than MAX_TEXELS_MAJOR texels (which bounds the work
        // and the tiles of a needle-thin quad; across it, samples then share
        // texels).
        let by_width = finest_level_spanning_one_texel(width).saturating_add(EXTRA_LEVELS);
        let by_length = if long > 0.0 {
            (MAX_TEXELS_MAJOR / long).log2().floor() as i64
        } else {
            i64::MAX
        };
        let level = by_width.min(by_length).clamp(0, max_level as i64) as u32;
        let center = texels(layout, level, fp.center);
        let major = texels(layout, level, fp.major);
        let minor = texels(layout, level, fp.minor);
        let count = |extent: f64, cap: u32| (2.0 * extent).ceil().clamp(2.0, cap as f64) as u32;
        let samples = (
            count(length(major), MAX_SAMPLES_MAJOR),
            count(length(minor), MAX_SAMPLES_MINOR),
        );
        let origin = [
            center[0] - 0.5 * (major[0] + minor[0]),
            center[1] - 0.5 * (major[1] + minor[1]),
        ];
        let xs = [0.0, major[0], minor[0], major[0] + minor[0]].map(|d| origin[0] + d);
        let ys = [0.0, major[1], minor[1], major[1] + minor[1]].map(|d| origin[1] + d);
        let lo = |v: [f64; 4]| Layout::texel_index(v.into_iter().fold(f64::INFINITY, f64::min));
        let hi = |v: [f64; 4]| {
            Layout::texel_index(v.into_iter().fold(f64::NEG_INFINITY, f64::max)).saturating_add(1)
        };
        Grid {
            level,
            origin,
            major,
            minor,
            samples,
            rect: TexelRect {
                x0: lo(xs),
                y0: lo(ys),
                x1: hi(xs),
                y1: hi(ys),
            },
        }
    }

    /// Every tile the rectangle of sampled texels crosses (the texel-by-texel
    /// read below takes each texel from the tile whose interior holds it).
    pub(super) fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        for (x, y) in layout.tiles_covering(self.level, self.rect).iter() {
            f(self.level, x, y);
        }
    }

    pub(super) fn eval<S: TileSource + ?Sized>(&self, layout: &Pyramid, src: &S) -> [f32; 4] {
        let window = Window::planned(layout, self.level, Plan::Scattered, src);
        let (n, m) = self.samples;
        let mut sum = [0.0f64; 4];
        for t in 0..m {
            let ft = (t as f64 + 0.5) / m as f64;
            let row = [
                self.origin[0] + ft * self.minor[0],
                self.origin[1] + ft * self.minor[1],
            ];
            for s in 0..n {
                let fs = (s as f64 + 0.5) / n as f64;
                let i = Layout::texel_index(row[0] + fs * self.major[0]);
                let j = Layout::texel_index(row[1] + fs * self.major[1]);
                let p = decode(window.texel(i, j));
                for k in 0..4 {
                    sum[k] += p[k] as f64;
                }
            }
        }
        let count = n as f64 * m as f64;
        sum.map(|s| (s / count) as f32)
    }
}
