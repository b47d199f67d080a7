//! Lookups read from the tiles the batch's last lookups read: while a
//! lookup's texels fit one of those tiles (as the
//! [`Planner`](crate::source::Planner) would find), it reads a slice the
//! batch already holds, with no plan, no search and no dispatch per lookup
//! (point, bilinear and trilinear: a fixed 1 x 1 or 2 x 2 read). The
//! arithmetic is the filters' own, so the values are the same as through
//! [`Prepared::eval`](crate::filter::Prepared::eval).

use super::Lanes;
use crate::client::Texture;
use crate::colour::{self, DECODE, Output, decode};
use crate::filter::integral::RowIntegrals;
use crate::filter::round::{self, floor};
use crate::filter::{self, Settings, area, bilinear, gaussian};
use crate::footprint::{self, Footprint, Quad};
use crate::source::PlanBounds;
use crate::wide::opaque_rgba;
use vtex_proto::tiling::{Layout, TexelRect, WrapMode};

pub(super) const POINT: u8 = 0;
pub(super) const BILINEAR: u8 = 1;
pub(super) const TRILINEAR: u8 = 2;
pub(super) const GAUSSIAN: u8 = 3;
pub(super) const BOX: u8 = 4;

/// A tile of the batch the last lookup at its level (parity) read: the level,
/// the level texel of its first pixel (in the period last read, as
/// [`Plan::One`](crate::source::Plan::One) shifts it) and its entry in the
/// batch's tiles.
#[derive(Clone, Copy, Debug)]
pub(super) struct Hot {
    pub level: u32,
    pub ox: i64,
    pub oy: i64,
    pub entry: usize,
}

/// A hot tile's texels (at least `side²` pixels), with its level's scale
/// and its first pixel's texel as floats.
#[derive(Clone, Copy, Debug)]
pub(super) struct HotTexels<'a> {
    pub level: u32,
    pub ox: i64,
    pub oy: i64,
    pub scale: [f64; 2],
    pub origin: [f64; 2],
    pub side: usize,
    /// `side` as a float (a conversion from usize costs several
    /// instructions per lookup).
    pub side_f64: f64,
    pub texels: &'a [u8],
    /// The texels decoded, where the tile has them (see
    /// [`Tile::serve`](crate::cache::Tile::serve)).
    pub decoded: Option<&'a [[f32; 4]]>,
    /// Whether every texel is opaque (see [`Tile::opaque`]).
    ///
    /// [`Tile::opaque`]: crate::cache::Tile::opaque
    pub opaque: bool,
}

/// Magnitudes below which [`floor`] is exact.
const FLOOR_LIMIT: f64 = round::EXACT_BELOW;

impl HotTexels<'_> {
    /// For texel coordinates `xy` of the tile's level: the byte offset of
    /// texel `floor(xy)` and the fractional parts, when the `n x n` texels
    /// from it lie in the tile. The same texel as [`Layout::texel_index`]
    /// finds (`floor` is exact in its range, the differences are of
    /// integers), in float arithmetic with one conversion.
    ///
    /// [`Layout::texel_index`]: vtex_proto::tiling::Layout::texel_index
    #[inline(always)]
    fn locate(&self, xy: [f64; 2], n: f64) -> Option<(usize, [f64; 2])> {
        let f = [floor(xy[0]), floor(xy[1])];
        let (inside, at) = self.place(f, n);
        if !(inside & (xy[0].abs() < FLOOR_LIMIT) & (xy[1].abs() < FLOOR_LIMIT)) {
            return None;
        }
        Some((at, [xy[0] - f[0], xy[1] - f[1]]))
    }

    /// Whether the `n x n` texels from texel `f` (integers) lie in the tile,
    /// and the byte offset of the first; the offset is meaningless (but
    /// computed without a panic) when they do not.
    #[inline(always)]
    fn place(&self, f: [f64; 2], n: f64) -> (bool, usize) {
        let limit = self.side_f64 - (n - 1.0);
        let d = [f[0] - self.origin[0], f[1] - self.origin[1]];
        let inside = (d[0] >= 0.0) & (d[0] < limit) & (d[1] >= 0.0) & (d[1] < limit);
        (
            inside,
            crate::wide::texel_offset(d[1] * self.side_f64 + d[0]),
        )
    }
}

impl HotTexels<'_> {
    /// Whether the tile's pixels hold every texel of `rect` (of its level).
    #[inline(always)]
    fn holds(&self, rect: TexelRect) -> bool {
        let side = self.side as u64;
        let d = |a: i64, o: i64| a.wrapping_sub(o) as u64;
        let (x0, x1) = (d(rect.x0, self.ox), d(rect.x1, self.ox));
        let (y0, y1) = (d(rect.y0, self.oy), d(rect.y1, self.oy));
        x0 <= x1 && x1 <= side && y0 <= y1 && y1 <= side
    }

    /// Texels `i0..i1` of row `j` of `texels`, the tile's bytes or decoded
    /// texels (inside the tile where [`HotTexels::holds`] said so; else
    /// what of them `texels` has).
    #[inline(always)]
    fn row<'t, T>(&self, texels: &'t [T], j: i64, i0: i64, i1: i64) -> &'t [T] {
        let at = (j - self.oy) as usize * self.side + (i0 - self.ox) as usize;
        let end = at + (i1 - i0) as usize;
        texels.get(at..end).unwrap_or(&[])
    }

    /// Texel `(i, j)`, which [`HotTexels::holds`] said the tile has.
    #[inline(always)]
    fn texel(&self, i: i64, j: i64) -> [u8; 4] {
        let at = ((j - self.oy) as usize * self.side + (i - self.ox) as usize) * 4;
        match self.texels.get(at..at + 4) {
            Some(p) => [p[0], p[1], p[2], p[3]],
            None => [0; 4],
        }
    }
}

/// Hot tiles, two per level parity (see [`SLOTS`]).
pub(super) type Held<'a> = [Option<HotTexels<'a>>; SLOTS];

/// For box lookups, per slot of [`Held`]: the rectangles the plan that made
/// its tile hot holds, and the tile's row integrals (kept apart: the other
/// filters' lookups copy hot tiles, some per lookup).
pub(super) type Planned<'a> = [Option<(PlanBounds, &'a RowIntegrals)>; SLOTS];

/// Hot tiles kept: two per level parity (trilinear lookups alternate two
/// levels), the last made hot first, since a grid across a tile border
/// alternates between two tiles.
pub(super) const SLOTS: usize = 4;

/// The slot a tile of `level` made hot takes.
#[inline(always)]
pub(super) fn slot(level: u32) -> usize {
    2 * (level & 1) as usize
}

/// The hot tile of `level` in the slot `k` (0 or 1) of its parity.
#[inline(always)]
fn held<'h, 'a>(hot: &'h Held<'a>, level: u32, k: usize) -> Option<&'h HotTexels<'a>> {
    hot[(slot(level) + k) % SLOTS]
        .as_ref()
        .filter(|t| t.level == level)
}

/// [`point`]'s value at `center`, read from a hot tile of `level`.
#[inline(always)]
fn read_point(hot: &Held<'_>, level: u32, center: [f64; 2]) -> Option<[f32; 4]> {
    // Not `or_else`: it is not inlined here, and this runs per lookup.
    match read_point_in(hot, level, center, 0) {
        Some(value) => Some(value),
        None => read_point_in(hot, level, center, 1),
    }
}

#[inline(always)]
fn read_point_in(hot: &Held<'_>, level: u32, center: [f64; 2], k: usize) -> Option<[f32; 4]> {
    let t = held(hot, level, k)?;
    let xy = [center[0] * t.scale[0], center[1] * t.scale[1]];
    let (at, _) = t.locate(xy, 1.0)?;
    let p = t.texels.get(at..at + 4)?;
    Some(decode([p[0], p[1], p[2], p[3]]))
}

/// [`bilinear`]'s value at `center`, read from a hot tile of `level`.
#[inline(always)]
fn read_bilinear(hot: &Held<'_>, level: u32, center: [f64; 2]) -> Option<[f32; 4]> {
    // Not `or_else`: it is not inlined here, and this runs per lookup.
    match read_bilinear_in(hot, level, center, 0) {
        Some(value) => Some(value),
        None => read_bilinear_in(hot, level, center, 1),
    }
}

#[inline(always)]
fn read_bilinear_in(hot: &Held<'_>, level: u32, center: [f64; 2], k: usize) -> Option<[f32; 4]> {
    let t = held(hot, level, k)?;
    let xy = [center[0] * t.scale[0] - 0.5, center[1] * t.scale[1] - 0.5];
    let (at, frac) = t.locate(xy, 2.0)?;
    let below = at + t.side * 4;
    let top = t.texels.get(at..at + 8)?;
    let bottom = t.texels.get(below..below + 8)?;
    let px = |s: &[u8], k: usize| [s[k], s[k + 1], s[k + 2], s[k + 3]];
    // The weights are in [0, 1] already (x − floor(x) where `floor` is
    // exact): the clamp `bilinear::prepare` applies changes nothing here.
    Some(bilinear::blend(
        [px(top, 0), px(top, 4), px(bottom, 0), px(bottom, 4)],
        frac[0] as f32,
        frac[1] as f32,
    ))
}

/// An isotropic lookup's value (before [`colour::finish`]) when its taps lie
/// in `hot`.
#[inline(always)]
fn lookup<const KIND: u8>(hot: &Held<'_>, center: [f64; 2], lod: f64) -> Option<[f32; 4]> {
    match KIND {
        POINT => read_point(hot, (lod + 0.5) as u32, center),
        BILINEAR => read_bilinear(hot, (lod + 0.5) as u32, center),
        _ => {
            let (coarse, fine, weight) = footprint::level_pair(lod);
            let a = read_bilinear(hot, coarse, center)?;
            if weight <= 0.0 {
                return Some(a);
            }
            let b = read_bilinear(hot, fine, center)?;
            Some(filter::mix(a, b, weight))
        }
    }
}

/// The texel rectangles (with their levels) a lookup of `KIND` reads, the
/// same the hot path checks, so that tiles holding them can be made hot
/// ahead of it; `None` for a lookup with a non-finite corner.
#[inline(always)]
pub(super) fn reads<const KIND: u8>(
    texture: &Texture,
    settings: &Settings,
    quad: &Quad,
    lanes: &Lanes,
    index: usize,
) -> Option<[Option<(u32, TexelRect)>; 2]> {
    let layout = &texture.pyramid;
    if KIND == GAUSSIAN {
        let e = match lanes.ellipses.get(index) {
            Some(e) => e,
            None => ellipse(texture, settings, quad)?,
        };
        // The texels it reads (past a clamped or black edge, fewer).
        let (level, rect) = e.reads();
        let rect = match inside_level(layout, level, rect) {
            true => rect,
            false => layout.texels_read(level, rect).unwrap_or(rect),
        };
        return Some([Some((level, rect)), None]);
    }
    let (center, lod) = if lanes.common[index] {
        (lanes.center(index), lanes.lod[index])
    } else {
        footprint::center_and_lod(quad, texture.level0, layout.max_level(), settings.width)?
    };
    // Texels `[i, i + n)` along each axis from `floor(xy)`, as `locate` reads.
    let rect = |level: u32, offset: f64, n: i64| {
        let s = layout.scale(level);
        let (i, j) = (
            Layout::texel_index(center[0] * s[0] - offset),
            Layout::texel_index(center[1] * s[1] - offset),
        );
        Some((
            level,
            TexelRect {
                x0: i,
                y0: j,
                x1: i.saturating_add(n),
                y1: j.saturating_add(n),
            },
        ))
    };
    Some(match KIND {
        POINT => [rect((lod + 0.5) as u32, 0.0, 1), None],
        BILINEAR => [rect((lod + 0.5) as u32, 0.5, 2), None],
        _ => {
            let (coarse, fine, weight) = footprint::level_pair(lod);
            let fine = if weight > 0.0 {
                rect(fine, 0.5, 2)
            } else {
                None
            };
            [rect(coarse, 0.5, 2), fine]
        }
    })
}

/// Whether `rect` lies inside its level (four comparisons: asked of each
/// lookup resolved ahead, [`Pyramid::texels_read`] cost that pass 6% more
/// instructions, and this 2%).
///
/// [`Pyramid::texels_read`]: crate::pyramid::Pyramid::texels_read
#[inline(always)]
fn inside_level(layout: &crate::pyramid::Pyramid, level: u32, rect: TexelRect) -> bool {
    let size = layout.level_size(level);
    let (w, h) = (size.width as i64, size.height as i64);
    (rect.x0 >= 0) & (rect.y0 >= 0) & (rect.x1 <= w) & (rect.y1 <= h)
}

/// What the hot tiles make of one lookup.
pub(super) enum Step {
    Value([f32; 4]),
    /// A corner is not finite: the value is (0, 0, 0, 0).
    NonFinite,
    /// Its texels are not in the hot tiles.
    Elsewhere,
}

/// Filters lookups from the start of `quads` while their texels lie in
/// `hot`; returns how many it did and how many of those had a non-finite
/// corner.
#[allow(clippy::too_many_arguments)]
pub(super) fn run<const KIND: u8>(
    hot: &Held<'_>,
    planned: &Planned<'_>,
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    out: &mut [[f32; 4]],
    lanes: &Lanes,
    from: usize,
) -> (usize, usize) {
    crate::wide::vectorized(
        #[inline(always)]
        || run_in::<KIND>(hot, planned, texture, settings, quads, out, lanes, from),
    )
}

/// [`run`]'s body, inlined into the build of it [`crate::wide`] picks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn run_in<const KIND: u8>(
    hot: &Held<'_>,
    planned: &Planned<'_>,
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    out: &mut [[f32; 4]],
    lanes: &Lanes,
    from: usize,
) -> (usize, usize) {
    let (quads, out) = (&quads[from..], &mut out[from..]);
    let mut nonfinite = 0;
    let mut record = |done: usize, step: Step, out: &mut [f32; 4]| match step {
        Step::Value(value) => {
            *out = value;
            None
        }
        Step::NonFinite => {
            nonfinite += 1;
            *out = [0.0; 4];
            None
        }
        Step::Elsewhere => Some(done),
    };
    if KIND == BOX {
        // Blocks side by side where they can be; else their lookups one by
        // one, until one's texels lie elsewhere.
        let isa = crate::wide::isa();
        let (boxes, common) = (&lanes.boxes[from..], &lanes.common[from..]);
        let blocks = (boxes.chunks(BOX_BLOCK).zip(common.chunks(BOX_BLOCK)))
            .zip(out.chunks_mut(BOX_BLOCK))
            .enumerate();
        for (b, ((fps, common), out)) in blocks {
            if let (Ok(fps), Ok(o)) = (<&[_; BOX_BLOCK]>::try_from(fps), out.try_into())
                && common.iter().all(|&c| c)
                && box_block(hot, planned, texture, settings, fps, isa, o)
            {
                continue;
            }
            let lookups = fps.iter().zip(common).zip(out.iter_mut()).enumerate();
            for (j, ((fp, &common), out)) in lookups {
                let fp = common.then_some(fp);
                let step = box_filter(hot, planned, texture, settings, fp, isa);
                if let Some(done) = record(b * BOX_BLOCK + j, step, out) {
                    return (done, nonfinite);
                }
            }
        }
        return (quads.len(), nonfinite);
    }
    if KIND == GAUSSIAN {
        // Blocks of small ellipses side by side where they can be; else
        // their lookups one by one, until one's texels lie elsewhere.
        let (ellipses, isa) = (&lanes.ellipses, crate::wide::isa());
        let scratch = &mut gaussian::LaneScratch::new();
        let mut done = 0;
        while done < quads.len() {
            // At the start of each block of the batch.
            if done % BLOCK == 0 {
                let block = out
                    .get_mut(done..)
                    .and_then(|o| o.first_chunk_mut::<BLOCK>());
                if let Some(o) = block
                    && gaussian_block(hot, isa, ellipses, from + done, settings.output, o, scratch)
                {
                    done += BLOCK;
                    continue;
                }
            }
            let e = ellipses.get(from + done);
            let step = gaussian(hot, texture, settings, &quads[done], e);
            if let Some(done) = record(done, step, &mut out[done]) {
                return (done, nonfinite);
            }
            done += 1;
        }
        return (quads.len(), nonfinite);
    }
    let (u, v, lod, common) = (
        &lanes.u[from..],
        &lanes.v[from..],
        &lanes.lod[from..],
        &lanes.common[from..],
    );
    let isa = crate::wide::isa();
    // Whole blocks side by side where they can be; else their lookups one
    // by one, until one's texels lie elsewhere. (As chunks: no length to
    // check per block.)
    let blocks = (u.as_chunks::<BLOCK>().0.iter())
        .zip(v.as_chunks::<BLOCK>().0)
        .zip(lod.as_chunks::<BLOCK>().0)
        .zip(common.as_chunks::<BLOCK>().0)
        .zip(out.as_chunks_mut::<BLOCK>().0);
    let mut done = 0;
    for ((((u, v), l), k), o) in blocks {
        let center = Centers { u, v };
        if !isotropic_block::<KIND>(hot, isa, settings.output, center, l, k, o) {
            for (j, out) in o.iter_mut().enumerate() {
                let lane = ([u[j], v[j]], l[j], k[j]);
                let step = isotropic::<KIND>(hot, texture, settings, &quads[done + j], lane);
                if let Some(done) = record(done + j, step, out) {
                    return (done, nonfinite);
                }
            }
        }
        done += BLOCK;
    }
    // The last lanes as a block too, ending at the last lookup: those it
    // shares with the block before get the same values again. (One by one
    // they read the tile's bytes: trilinear took 171.7 instructions a
    // lookup so against 166.9; point and bilinear about the same either way.)
    let tail = quads.len().checked_sub(BLOCK).filter(|&start| start < done);
    if let Some(start) = tail
        && done < quads.len()
    {
        let chunk = |a: &[f64]| a[start..].first_chunk::<BLOCK>().copied();
        let lanes = (chunk(u), chunk(v), chunk(lod));
        let common = common[start..].first_chunk::<BLOCK>();
        let o = out[start..].first_chunk_mut::<BLOCK>();
        if let ((Some(u), Some(v), Some(l)), Some(k), Some(o)) = (lanes, common, o) {
            let center = Centers { u: &u, v: &v };
            if isotropic_block::<KIND>(hot, isa, settings.output, center, &l, k, o) {
                done = quads.len();
            }
        }
    }
    for at in done..quads.len() {
        let lane = ([u[at], v[at]], lod[at], common[at]);
        let step = isotropic::<KIND>(hot, texture, settings, &quads[at], lane);
        if let Some(done) = record(at, step, &mut out[at]) {
            return (done, nonfinite);
        }
    }
    (quads.len(), nonfinite)
}

/// Lookups filtered side by side by [`isotropic_block`].
const BLOCK: usize = 8;

/// The centres of [`BLOCK`] lookups, axis by axis (as [`Lanes`] keeps them).
#[derive(Clone, Copy)]
struct Centers<'c> {
    u: &'c [f64; BLOCK],
    v: &'c [f64; BLOCK],
}

/// [`lookup`] and [`finish`] of [`BLOCK`] point, bilinear or trilinear lookups at
/// once, when every one is `common` and reads the same level (the same
/// pair), from hot tiles: each stage a loop over the lookups, which the
/// compiler turns into vector instructions. Returns whether it wrote `out`
/// (where not, what it may have written of it is to be written again).
#[inline(always)]
fn isotropic_block<const KIND: u8>(
    hot: &Held<'_>,
    isa: crate::wide::Isa,
    output: Output,
    center: Centers<'_>,
    lod: &[f64; BLOCK],
    common: &[bool; BLOCK],
    out: &mut [[f32; 4]; BLOCK],
) -> bool {
    // `(lod + 0.5) as u32` (bilinear) or `lod as u32` (trilinear's coarser
    // level) is `level` for every lane: lods of common lanes are finite and
    // not negative.
    let bias = if KIND == TRILINEAR { 0.0 } else { 0.5 };
    let Some(level) = crate::wide::one_level(isa, lod, common, bias) else {
        return false;
    };
    let low = level as f64;
    if output == Output::Linear && decoded_block::<KIND>(hot, isa, level, center, lod, out) {
        return true;
    }
    if KIND == POINT {
        return point_block(hot, isa, level, center, output, out);
    }
    if KIND == BILINEAR {
        let finished = blend_block(
            hot,
            isa,
            level,
            center,
            #[inline(always)]
            |blended| blended.finish(output, out),
        );
        return finished.is_some();
    }
    // The finer level's weights, as `footprint::level_pair` gives them.
    let weight: [f32; BLOCK] = std::array::from_fn(|k| (lod[k] - low) as f32);
    let reads_finer = weight.iter().any(|&w| w > 0.0);
    let finished = blend_block(
        hot,
        isa,
        level,
        center,
        #[inline(always)]
        |coarse| {
            if !reads_finer {
                coarse.finish(output, out);
                return Some(());
            }
            blend_block(
                hot,
                isa,
                level + 1,
                center,
                #[inline(always)]
                |fine| trilinear_finish(coarse, fine, &weight, output, out),
            )
        },
    );
    finished.flatten().is_some()
}

/// [`isotropic_block`] for linear output, from hot tiles whose texels are
/// decoded: four loads a lane and the channels as one vector, no table
/// look-up per channel. Whether it wrote `out` (not when a lane's texels are
/// in neither hot tile of their level, or in one not decoded: then what it
/// may have written of `out` is to be written again).
#[inline(always)]
fn decoded_block<const KIND: u8>(
    hot: &Held<'_>,
    isa: crate::wide::Isa,
    level: u32,
    center: Centers<'_>,
    lod: &[f64; BLOCK],
    out: &mut [[f32; 4]; BLOCK],
) -> bool {
    if KIND != TRILINEAR
        && let Some(first) = held(hot, level, 0)
        && let Some(texels) = first.decoded
    {
        // Every lane in the level's first hot tile: from the placing to the
        // store in one kernel.
        let (u, v, scale, origin) = (center.u, center.v, first.scale, first.origin);
        let (side, side_f64) = (first.side, first.side_f64);
        let done = match KIND {
            POINT => crate::wide::decoded_finished8::<1>(
                isa, u, v, scale, origin, side, side_f64, texels, out,
            ),
            _ => crate::wide::decoded_finished8::<2>(
                isa, u, v, scale, origin, side, side_f64, texels, out,
            ),
        };
        if done {
            return true;
        }
    }
    // Every hot tile of the levels read decoded, else none of the work.
    let decoded = |level: u32| {
        held(hot, level, 0).is_some()
            && (0..2).all(|k| held(hot, level, k).is_none_or(|t| t.decoded.is_some()))
    };
    if !decoded(level) || (KIND == TRILINEAR && !decoded(level + 1)) {
        return false;
    }
    let (offset, n) = if KIND == POINT {
        (0.0, 1.0)
    } else {
        (0.5, 2.0)
    };
    let read = |level: u32| {
        locate_block(
            hot,
            isa,
            level,
            center,
            (offset, n),
            #[inline(always)]
            |l| match KIND {
                POINT => decoded_values::<1>(l, isa),
                _ => decoded_values::<2>(l, isa),
            },
        )
    };
    let Some(coarse) = read(level) else {
        return false;
    };
    if KIND == TRILINEAR {
        // The finer level's weights, as `footprint::level_pair` gives them.
        let low = level as f64;
        let weight: [f32; BLOCK] = std::array::from_fn(|k| (lod[k] - low) as f32);
        if weight.iter().any(|&w| w > 0.0) {
            let Some(fine) = read(level + 1) else {
                return false;
            };
            finish_decoded(isa, &coarse, Some((&fine, &weight)), out);
            return true;
        }
    }
    finish_decoded(isa, &coarse, None, out);
    true
}

/// [`decoded_block`]'s values finished for linear output into `out`: each
/// lane's `coarse` value, or where `finer` gives a positive weight, its
/// [`filter::mix`] with the finer level's. (The same loop twice, so that
/// neither asks per lane which instructions it has.)
#[inline(always)]
fn finish_decoded(
    isa: crate::wide::Isa,
    coarse: &[[f32; 4]; BLOCK],
    finer: Option<(&[[f32; 4]; BLOCK], &[f32; BLOCK])>,
    out: &mut [[f32; 4]; BLOCK],
) {
    #[inline(always)]
    fn each(
        isa: crate::wide::Isa,
        coarse: &[[f32; 4]; BLOCK],
        finer: Option<(&[[f32; 4]; BLOCK], &[f32; BLOCK])>,
        out: &mut [[f32; 4]; BLOCK],
    ) {
        for (k, out) in out.iter_mut().enumerate() {
            let value = match finer {
                Some((fine, weight)) if weight[k] > 0.0 => {
                    crate::wide::mix(isa, coarse[k], fine[k], weight[k])
                }
                _ => coarse[k],
            };
            *out = crate::wide::finish_linear(isa, value);
        }
    }
    match (finer, isa.is_wide()) {
        (None, _) => *out = crate::wide::finish_linear8(isa, coarse),
        (Some(_), true) => each(isa, coarse, finer, out),
        (Some(_), false) => each(isa, coarse, finer, out),
    }
}

/// The values (before [`finish`]) of [`BLOCK`] lookups [`locate_block`]
/// found, from their tiles' decoded texels: the texel itself (`N` 1, point)
/// or [`bilinear::blend`] of the 2 x 2 from it (`N` 2), the same values as
/// from the tiles' bytes. `None` when a lane's tile is not decoded.
#[inline(always)]
fn decoded_values<const N: usize>(
    l: &Located<'_, '_>,
    isa: crate::wide::Isa,
) -> Option<[[f32; 4]; BLOCK]> {
    if N == 2 {
        // Two lanes a vector; from one tile, its table found once.
        if l.single {
            let (decoded, side) = (l.first.decoded?, l.first.side);
            return crate::wide::bilerp8(
                isa,
                #[inline(always)]
                |k| decoded_texels(l, k, decoded, side),
                &l.fx,
                &l.fy,
            );
        }
        return crate::wide::bilerp8(
            isa,
            #[inline(always)]
            |k| {
                let t = l.tile(k);
                decoded_texels(l, k, t.decoded?, t.side)
            },
            &l.fx,
            &l.fy,
        );
    }
    // Point: the texel itself.
    let mut values = [[0.0f32; 4]; BLOCK];
    if l.single {
        // One tile: its table found once.
        let decoded = l.first.decoded?;
        for (value, &at) in values.iter_mut().zip(&l.at) {
            *value = *decoded.get(at / 4)?;
        }
    } else {
        for (k, (value, &at)) in values.iter_mut().zip(&l.at).enumerate() {
            *value = *l.tile(k).decoded?.get(at / 4)?;
        }
    }
    Some(values)
}

/// Lane `k`'s 2 x 2 decoded texels, from `decoded` (a tile's, of `side`
/// pixels a side).
#[inline(always)]
fn decoded_texels<'d>(
    l: &Located<'_, '_>,
    k: usize,
    decoded: &'d [[f32; 4]],
    side: usize,
) -> Option<[&'d [f32; 4]; 4]> {
    crate::wide::decoded_rows(decoded, l.at[k] / 4, side)
}

/// [`filter::mix`] of the coarser and finer level's values by `weight` (the
/// coarser alone where it is not positive), finished for `output` into
/// `out`.
#[inline(always)]
fn trilinear_finish(
    coarse: &Blended<'_, '_, '_>,
    fine: &Blended<'_, '_, '_>,
    weight: &[f32; BLOCK],
    output: Output,
    out: &mut [[f32; 4]; BLOCK],
) {
    if output == Output::Linear && coarse.opaque() && fine.opaque() {
        // Channel by channel (alpha is 1 at both levels).
        let mut rgb = [[0.0f32; BLOCK]; 3];
        for (c, rgb) in rgb.iter_mut().enumerate() {
            let (a, b) = (&coarse.rgb[c], &fine.rgb[c]);
            for k in 0..BLOCK {
                rgb[k] = match weight[k] > 0.0 {
                    true => bilinear::lerp(a[k], b[k], weight[k]),
                    false => a[k],
                };
            }
        }
        return opaque_rgba(&rgb, out);
    }
    for (k, out) in out.iter_mut().enumerate() {
        let value = match weight[k] > 0.0 {
            true => filter::mix(coarse.value(k), fine.value(k), weight[k]),
            false => coarse.value(k),
        };
        *out = finish(value, output);
    }
}

/// Where [`BLOCK`] lookups read `n x n` texels (`n` 1 or 2) from
/// `floor(center · scale − offset)` at one level: for each lane the tile (the
/// level's first hot tile holding them, else its second, as [`read_point`]
/// and [`read_bilinear`] pick), the byte of its first texel there, and the
/// fractional parts.
struct Located<'h, 'a> {
    /// Whether every lane's tile is the first.
    single: bool,
    first: &'h HotTexels<'a>,
    /// The level's second hot tile, where a lane's is (else the first).
    second: &'h HotTexels<'a>,
    /// Whether lane `k`'s tile is `second`.
    in_second: [bool; BLOCK],
    at: [usize; BLOCK],
    fx: [f32; BLOCK],
    fy: [f32; BLOCK],
}

impl<'h, 'a> Located<'h, 'a> {
    /// Lane `k`'s tile.
    #[inline(always)]
    fn tile(&self, k: usize) -> &'h HotTexels<'a> {
        match self.in_second[k] {
            true => self.second,
            false => self.first,
        }
    }
}

/// [`HotTexels::locate`] of [`BLOCK`] lookups side by side, handed to
/// `read`; `None` when a lane's texels are in neither hot tile of `level`.
#[inline(always)]
fn locate_block<'h, 'a, R>(
    hot: &'h Held<'a>,
    isa: crate::wide::Isa,
    level: u32,
    center: Centers<'_>,
    (offset, n): (f64, f64),
    read: impl FnOnce(&Located<'h, 'a>) -> Option<R>,
) -> Option<R> {
    let first = held(hot, level, 0)?;
    let (u, v) = (center.u, center.v);
    let placed = crate::wide::place_block(
        isa,
        u,
        v,
        first.scale,
        offset,
        first.origin,
        first.side_f64,
        n,
    );
    if !placed.exact {
        return None;
    }
    let crate::wide::Placed {
        fx, fy, at, inside, ..
    } = placed;
    let single = inside;
    // (Only where a lane lies in the other tile.)
    let place = |t: &HotTexels<'_>, k: usize| {
        let (x, y) = (u[k] * t.scale[0] - offset, v[k] * t.scale[1] - offset);
        t.place([floor(x), floor(y)], n)
    };
    let mut located = Located {
        single,
        first,
        second: first,
        in_second: [false; BLOCK],
        at,
        fx,
        fy,
    };
    if !single {
        // Across a tile border: the lanes outside the first tile from the
        // second, as they would be one by one.
        let second = held(hot, level, 1)?;
        located.second = second;
        for k in 0..BLOCK {
            if !place(first, k).0 {
                let (inside, other) = place(second, k);
                if !inside {
                    return None;
                }
                (located.in_second[k], located.at[k]) = (true, other);
            }
        }
    }
    read(&located)
}

/// [`read_point`] of [`BLOCK`] centres at `level`, finished for `output`
/// into `out`; whether it did (not when a lane's texel is in neither hot
/// tile: then `out` is left alone).
#[inline(always)]
fn point_block(
    hot: &Held<'_>,
    isa: crate::wide::Isa,
    level: u32,
    center: Centers<'_>,
    output: Output,
    out: &mut [[f32; 4]; BLOCK],
) -> bool {
    let texels = locate_block(
        hot,
        isa,
        level,
        center,
        (0.0, 1.0),
        #[inline(always)]
        |l| {
            let mut texels = [[0u8; 4]; BLOCK];
            for (k, (texel, &at)) in texels.iter_mut().zip(&l.at).enumerate() {
                let t = l.tile(k);
                let p = t.texels.get(at..at + 4)?;
                *texel = [p[0], p[1], p[2], p[3]];
            }
            Some(texels)
        },
    );
    let Some(texels) = texels else {
        return false;
    };
    let every = texels.iter().fold(255, |all, p| all & p[3]);
    if output == Output::Linear && every == 255 {
        // `decode` of opaque texels, channel by channel.
        let mut rgb = [[0.0f32; BLOCK]; 3];
        for (k, p) in texels.iter().enumerate() {
            for c in 0..3 {
                rgb[c][k] = DECODE[p[c] as usize];
            }
        }
        opaque_rgba(&rgb, out);
        return true;
    }
    for (out, p) in out.iter_mut().zip(texels) {
        *out = finish(decode(p), output);
    }
    true
}

/// [`read_bilinear`] of [`BLOCK`] centres at one level, channel by channel.
struct Blended<'l, 'h, 'a> {
    /// The colour channels by lane, of the lanes whose four texels are
    /// opaque.
    rgb: [[f32; BLOCK]; 3],
    /// Per lane, the texels' alphas ANDed: 255 where they are opaque.
    alpha: [u8; BLOCK],
    /// Every lane's alphas ANDed.
    every: u8,
    located: &'l Located<'h, 'a>,
}

impl Blended<'_, '_, '_> {
    /// Whether every lane's texels are opaque.
    #[inline(always)]
    fn opaque(&self) -> bool {
        self.every == 255
    }

    /// Lane `k`'s value, as [`read_bilinear`] gives it.
    #[inline(always)]
    fn value(&self, k: usize) -> [f32; 4] {
        let l = self.located;
        match self.alpha[k] {
            255 => [self.rgb[0][k], self.rgb[1][k], self.rgb[2][k], 1.0],
            _ => translucent(l.tile(k), l.at[k], l.fx[k], l.fy[k]),
        }
    }

    /// The lanes' values finished for `output` into `out`.
    #[inline(always)]
    fn finish(&self, output: Output, out: &mut [[f32; 4]; BLOCK]) {
        if output == Output::Linear && self.opaque() {
            return opaque_rgba(&self.rgb, out);
        }
        for (k, out) in out.iter_mut().enumerate() {
            *out = finish(self.value(k), output);
        }
    }
}

/// [`read_bilinear`] of [`BLOCK`] centres at `level`, handed to `then`: the
/// same operations in the same order as it and [`bilinear::blend`], so the
/// same values; `None` when a lane's texels are in neither hot tile (then
/// `then` is not called).
#[inline(always)]
fn blend_block<'h, 'a, R>(
    hot: &'h Held<'a>,
    isa: crate::wide::Isa,
    level: u32,
    center: Centers<'_>,
    then: impl FnOnce(&Blended<'_, 'h, 'a>) -> R,
) -> Option<R> {
    locate_block(
        hot,
        isa,
        level,
        center,
        (0.5, 2.0),
        #[inline(always)]
        |l| {
            // Decoded colour channels by channel, corner and lane; alpha ANDed
            // over the corners.
            let mut decoded = [[[0.0f32; BLOCK]; 4]; 3];
            let (mut alpha, mut every) = ([0u8; BLOCK], 255u8);
            for k in 0..BLOCK {
                let (t, at) = (l.tile(k), l.at[k]);
                let row = t.side * 4;
                // Both rows in one slice: one bounds check.
                let rows = t.texels.get(at..at + row + 8)?;
                let (top, bottom) = (rows.first_chunk::<8>()?, rows.last_chunk::<8>()?);
                let corners = [&top[..4], &top[4..], &bottom[..4], &bottom[4..]];
                for (n, p) in corners.iter().enumerate() {
                    for c in 0..3 {
                        decoded[c][n][k] = DECODE[p[c] as usize];
                    }
                }
                alpha[k] = top[3] & top[7] & bottom[3] & bottom[7];
                every &= alpha[k];
            }
            let lerp = bilinear::lerp;
            let (fx, fy) = (&l.fx, &l.fy);
            let mut rgb = [[0.0f32; BLOCK]; 3];
            for (c, d) in decoded.iter().enumerate() {
                for k in 0..BLOCK {
                    rgb[c][k] = lerp(
                        lerp(d[0][k], d[1][k], fx[k]),
                        lerp(d[2][k], d[3][k], fx[k]),
                        fy[k],
                    );
                }
            }
            Some(then(&Blended {
                rgb,
                alpha,
                every,
                located: l,
            }))
        },
    )
}

/// [`bilinear::blend`] of the 2 x 2 texels from byte `at` of `t`, which
/// [`blend_block`] found there.
#[cold]
fn translucent(t: &HotTexels<'_>, at: usize, fx: f32, fy: f32) -> [f32; 4] {
    let row = t.side * 4;
    let px = |at: usize| match t.texels.get(at..at + 4) {
        Some(p) => [p[0], p[1], p[2], p[3]],
        None => [0; 4],
    };
    bilinear::blend([px(at), px(at + 4), px(at + row), px(at + row + 4)], fx, fy)
}

/// [`run`] for the one lookup at `index`.
#[inline]
pub(super) fn one<const KIND: u8>(
    hot: &Held<'_>,
    texture: &Texture,
    settings: &Settings,
    quad: &Quad,
    lanes: &Lanes,
    index: usize,
) -> Step {
    if KIND == GAUSSIAN {
        return gaussian(hot, texture, settings, quad, lanes.ellipses.get(index));
    }
    let lane = (lanes.center(index), lanes.lod[index], lanes.common[index]);
    isotropic::<KIND>(hot, texture, settings, quad, lane)
}

/// A point, bilinear or trilinear lookup, given its lane of
/// [`Lanes`] (centre, lod, and whether those hold); transparent black, with
/// no tile read, past a black edge (see [`Pyramid::transparent_beyond`]).
///
/// [`Pyramid::transparent_beyond`]: crate::pyramid::Pyramid::transparent_beyond
#[inline(always)]
fn isotropic<const KIND: u8>(
    hot: &Held<'_>,
    texture: &Texture,
    settings: &Settings,
    q: &Quad,
    (center, lod, common): ([f64; 2], f64, bool),
) -> Step {
    let (center, lod) = if common {
        (center, lod)
    } else if let Some(found) = footprint::center_and_lod(
        q,
        texture.level0,
        texture.pyramid.max_level(),
        settings.width,
    ) {
        found
    } else {
        return Step::NonFinite;
    };
    if transparent(texture, center, lod) {
        return Step::Value(finish([0.0; 4], settings.output));
    }
    match lookup::<KIND>(hot, center, lod) {
        Some(value) => Step::Value(finish(value, settings.output)),
        None => Step::Elsewhere,
    }
}

/// Whether a point, bilinear or trilinear lookup of `center` and `lod`
/// (finite, not negative) reads transparent black at every tap (see
/// [`Pyramid::transparent_beyond`]).
///
/// [`Pyramid::transparent_beyond`]: crate::pyramid::Pyramid::transparent_beyond
#[inline(always)]
pub(super) fn transparent(texture: &Texture, center: [f64; 2], lod: f64) -> bool {
    // The coarser level it reads.
    let [[u0, u1], [v0, v1]] = texture.pyramid.transparent_beyond(lod as u32);
    (center[0] < u0) | (center[0] > u1) | (center[1] < v0) | (center[1] > v1)
}

/// Whether every texel a gaussian lookup may read (those whose centres may
/// lie inside its ellipse, and the one under its centre) lies past a black
/// edge: then its value is (0, 0, 0, 0), with no tile read. (Asked where a
/// lookup leaves the hot tiles: asked of every lookup, it cost the hot path
/// 6% more instructions.)
#[inline(always)]
pub(super) fn ellipse_transparent(texture: &Texture, e: &gaussian::Ellipse) -> bool {
    let (level, rect) = e.reads();
    let size = texture.pyramid.level_size(level);
    let [wrap_u, wrap_v] = texture.pyramid.layout().wrap();
    let past = |black: bool, lo: i64, hi: i64, n: u64| {
        black & ((hi <= 0) | (lo >= i64::try_from(n).unwrap_or(i64::MAX)))
    };
    past(wrap_u == WrapMode::Black, rect.x0, rect.x1, size.width)
        | past(wrap_v == WrapMode::Black, rect.y0, rect.y1, size.height)
}

/// [`gaussian`] of [`BLOCK`] lookups side by side, when every one's ellipse
/// is small (see [`gaussian::Ellipses::small_lanes`]) or all are larger
/// ([`gaussian::Ellipses::span_lanes`]), and its texels lie in a hot tile,
/// an opaque one (the one [`gaussian`] would read them from). Returns
/// whether it wrote `out` (else it left it alone).
#[inline(always)]
fn gaussian_block(
    hot: &Held<'_>,
    isa: crate::wide::Isa,
    ellipses: &gaussian::Ellipses,
    at: usize,
    output: Output,
    out: &mut [[f32; 4]; BLOCK],
    scratch: &mut gaussian::LaneScratch<BLOCK>,
) -> bool {
    let (values, kind) = if ellipses.small_lanes(at, &mut scratch.small) {
        (weigh_opaque_lanes(hot, &scratch.small, &mut ()), 0)
    } else if ellipses.span_lanes(at, &mut scratch.spans) {
        (
            weigh_opaque_lanes(hot, &scratch.spans, &mut scratch.weights),
            1,
        )
    } else {
        return false;
    };
    let Some(values) = values else {
        return false;
    };
    #[cfg(test)]
    GAUSSIAN_BLOCKS.with(|b| b.borrow_mut()[kind] += 1);
    #[cfg(not(test))]
    let _ = kind;
    if output == Output::Linear {
        *out = crate::wide::finish_linear8(isa, &values);
    } else {
        for (out, value) in out.iter_mut().zip(values) {
            *out = finish(value, output);
        }
    }
    true
}

/// `lanes` weighed from each lane's tile, as [`gaussian`] picks it: the
/// first hot tile that holds its texels; `None` unless it is opaque. From
/// the tiles' decoded texels when every lane's tile has them (the same
/// values as its bytes through the table).
#[inline(always)]
fn weigh_opaque_lanes<L: gaussian::OpaqueLanes<BLOCK>>(
    hot: &Held<'_>,
    lanes: &L,
    room: &mut L::Room,
) -> Option<[[f32; 4]; BLOCK]> {
    let level = lanes.level();
    let first = (held(hot, level, 0), held(hot, level, 1));
    // Mostly the first tile holds the rectangle around every lane's, so
    // each lane's own (none empty, as `rects` says): one test for the block,
    // and rows read from one tile.
    let rects = lanes.rects();
    let around = rects.iter().fold(rects[0], |a, r| TexelRect {
        x0: a.x0.min(r.x0),
        y0: a.y0.min(r.y0),
        x1: a.x1.max(r.x1),
        y1: a.y1.max(r.y1),
    });
    if let Some(t) = first.0.filter(|t| t.holds(around) && t.opaque) {
        #[cfg(test)]
        GAUSSIAN_DECODED.with(|d| d.set(d.get() + usize::from(t.decoded.is_some())));
        return match t.decoded {
            Some(decoded) => lanes.weigh_opaque(|_, j, i0, i1| t.row(decoded, j, i0, i1), room),
            None => {
                let bytes = t.texels.as_chunks::<4>().0;
                lanes.weigh_opaque(|_, j, i0, i1| t.row(bytes, j, i0, i1), room)
            }
        };
    }
    let mut tiles = [first.0; BLOCK];
    let mut decoded = true;
    for (tile, &rect) in tiles.iter_mut().zip(rects) {
        let holds = |t: &&HotTexels<'_>| t.holds(rect);
        match first.0.filter(holds).or_else(|| first.1.filter(holds)) {
            Some(t) if t.opaque => {
                decoded &= t.decoded.is_some();
                *tile = Some(t);
            }
            _ => return None,
        }
    }
    #[cfg(test)]
    GAUSSIAN_DECODED.with(|d| d.set(d.get() + usize::from(decoded)));
    if decoded {
        lanes.weigh_opaque(lane_rows(&tiles, |t| t.decoded.unwrap_or(&[])), room)
    } else {
        lanes.weigh_opaque(lane_rows(&tiles, |t| t.texels.as_chunks::<4>().0), room)
    }
}

/// Lane `k`'s texels `i0..i1` of row `j`, from `texels` of its own tile.
#[inline(always)]
fn lane_rows<'t, T: 't>(
    tiles: &[Option<&HotTexels<'t>>; BLOCK],
    texels: impl Fn(&HotTexels<'t>) -> &'t [T],
) -> impl Fn(usize, i64, i64, i64) -> &'t [T] {
    move |k, j, i0, i1| match tiles[k] {
        Some(t) => t.row(texels(t), j, i0, i1),
        None => &[],
    }
}

#[cfg(test)]
thread_local! {
    /// Blocks [`gaussian_block`] weighed on this thread, of small ellipses
    /// and of larger ones, for tests to see which way lookups went.
    static GAUSSIAN_BLOCKS: std::cell::RefCell<[usize; 2]> = const { std::cell::RefCell::new([0; 2]) };
    /// Blocks of opaque lanes whose tiles all had their texels decoded.
    static GAUSSIAN_DECODED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// A gaussian lookup, given its ellipse when its footprint was common (see
/// [`Lanes`]).
#[inline(always)]
fn gaussian(
    hot: &Held<'_>,
    texture: &Texture,
    settings: &Settings,
    q: &Quad,
    common: Option<gaussian::Ellipse>,
) -> Step {
    let e = match common {
        Some(e) => e,
        None => match ellipse(texture, settings, q) {
            Some(e) => e,
            None => return Step::NonFinite,
        },
    };
    let (level, rect) = e.reads();
    let Some(t) = (0..2).find_map(|k| held(hot, level, k).filter(|t| t.holds(rect))) else {
        return gaussian_past_edge(hot, texture, settings, &e);
    };
    let row = |j: i64, i0: i64, i1: i64| {
        // Inside the tile: `holds` said so for the whole rectangle.
        let at = ((j - t.oy) as usize * t.side + (i0 - t.ox) as usize) * 4;
        let end = at + (i1 - i0) as usize * 4;
        let pixels = t.texels.get(at..end).unwrap_or(&[]);
        pixels.as_chunks::<4>().0.iter()
    };
    Step::Value(finish(e.weigh(row, |i, j| t.texel(i, j)), settings.output))
}

/// A box lookup, given its footprint when it was common (see [`Lanes`]),
/// from the hot tile of its level it is planned onto (as
/// [`Planner`](crate::source::Planner) plans); any other goes the general
/// way.
#[inline(always)]
fn box_filter(
    hot: &Held<'_>,
    planned: &Planned<'_>,
    texture: &Texture,
    settings: &Settings,
    fp: Option<&Footprint>,
    isa: crate::wide::Isa,
) -> Step {
    let layout = &texture.pyramid;
    let value = fp
        .and_then(|fp| area::InTile::new(fp, layout))
        .and_then(|quad| box_from_hot(hot, planned, settings, &quad, isa));
    match value {
        Some(value) => Step::Value(value),
        None => Step::Elsewhere,
    }
}

/// [`box_filter`] of [`BOX_BLOCK`] common footprints, their quads made side
/// by side ([`area::InTile::four`]); whether it wrote `out` (not when one's
/// quad is not made so, or its texels are not in a hot tile: then what it
/// may have written of `out` is to be written again).
#[inline(always)]
fn box_block(
    hot: &Held<'_>,
    planned: &Planned<'_>,
    texture: &Texture,
    settings: &Settings,
    fps: &[Footprint; BOX_BLOCK],
    isa: crate::wide::Isa,
    out: &mut [[f32; 4]; BOX_BLOCK],
) -> bool {
    let Some(quads) = area::InTile::four(fps, &texture.pyramid) else {
        return false;
    };
    // The four summed side by side where they are planned onto one tile
    // (and are rectangles aligned with its texels); else one by one. Each
    // alone takes the first slot that holds it, so where the first holds
    // all four, that is each one's: one test, of the four's range.
    let (level, range) = quads.reads();
    let first_holds_all = held(hot, level, 0)
        .zip(planned[slot(level)])
        .filter(|(_, (bounds, _))| bounds.holds_every(range));
    // (The lanes taken apart only where they are read one by one.)
    let lanes = || [quads.lane(0), quads.lane(1), quads.lane(2), quads.lane(3)];
    let one_tile = match first_holds_all {
        Some((t, (_, table))) => Some((t, table)),
        None => {
            let onto = lanes().map(|quad| {
                let (level, rect) = quad.reads();
                planned_onto(hot, planned, level, rect)
            });
            match onto {
                [Some(first), Some(b), Some(c), Some(d)]
                    if (first.0 == b.0) & (first.0 == c.0) & (first.0 == d.0) =>
                {
                    Some((first.1, first.2))
                }
                _ => None,
            }
        }
    };
    if let Some((t, table)) = one_tile {
        let origin = (t.ox, t.oy);
        match quads.means(table, origin, isa) {
            Some(means) => {
                for (out, mean) in out.iter_mut().zip(means) {
                    *out = finish(mean, settings.output);
                }
            }
            // (A loop, not a closure: one was left out of line, without AVX.)
            None => {
                for (out, quad) in out.iter_mut().zip(&lanes()) {
                    *out = finish(quad.mean(table, origin, isa), settings.output);
                }
            }
        }
        return true;
    }
    for (quad, out) in lanes().iter().zip(out) {
        match box_from_hot(hot, planned, settings, quad, isa) {
            Some(value) => *out = value,
            None => return false,
        }
    }
    true
}

/// The hot tile (its slot of the level's two, itself, and its row
/// integrals) that a box lookup reading `rect` of `level` is planned onto,
/// if one is.
#[inline(always)]
fn planned_onto<'h, 'a>(
    hot: &'h Held<'a>,
    planned: &Planned<'a>,
    level: u32,
    rect: TexelRect,
) -> Option<(usize, &'h HotTexels<'a>, &'a RowIntegrals)> {
    (0..2).find_map(|k| {
        let t = held(hot, level, k)?;
        let (bounds, table) = planned[(slot(level) + k) % SLOTS]?;
        bounds.holds(rect).then_some((k, t, table))
    })
}

/// Box lookups [`box_block`] takes at once.
const BOX_BLOCK: usize = 4;

/// A box lookup's quad at its level, from the hot tile of that level it is
/// planned onto; `None` when it is planned onto none.
#[inline(always)]
fn box_from_hot(
    hot: &Held<'_>,
    planned: &Planned<'_>,
    settings: &Settings,
    quad: &area::InTile,
    isa: crate::wide::Isa,
) -> Option<[f32; 4]> {
    let (level, rect) = quad.reads();
    let (_, t, table) = planned_onto(hot, planned, level, rect)?;
    Some(finish(quad.mean(table, (t.ox, t.oy), isa), settings.output))
}

/// A box lookup, its quad at its level, from the tile `at` it is planned
/// onto, found ahead (see `resolve_box_ahead`), and that tile's row
/// integrals: summed as [`box_filter`] sums it, in the build
/// [`crate::wide`] picks.
pub(super) fn box_in(
    settings: &Settings,
    quad: &area::InTile,
    table: &RowIntegrals,
    at: Hot,
) -> Step {
    crate::wide::vectorized(
        #[inline(always)]
        || {
            let mean = quad.mean(table, (at.ox, at.oy), crate::wide::isa());
            Step::Value(finish(mean, settings.output))
        },
    )
}

/// A gaussian lookup whose texels cross a clamped or black edge of their
/// level, beyond the tiles' gutters: it reads the edge texels past a clamped
/// edge and transparent black past a black one, as a [`Window`] does, in
/// the same order, from the hot tile holding the texels it reads. (Out of
/// line: the loop reads texel by texel.)
///
/// [`Window`]: crate::source::Window
#[cold]
#[inline(never)]
fn gaussian_past_edge(
    hot: &Held<'_>,
    texture: &Texture,
    settings: &Settings,
    e: &gaussian::Ellipse,
) -> Step {
    let (level, rect) = e.reads();
    let pyramid = &texture.pyramid;
    let Some(read) = pyramid
        .texels_read(level, rect)
        .filter(|&read| read != rect)
    else {
        return Step::Elsewhere;
    };
    let Some(t) = (0..2).find_map(|k| held(hot, level, k).filter(|t| t.holds(read))) else {
        return Step::Elsewhere;
    };
    let texel = |i: i64, j: i64| match (
        pyramid.edge_texel(level, 0, i),
        pyramid.edge_texel(level, 1, j),
    ) {
        (Some(i), Some(j)) => t.texel(i, j),
        _ => [0; 4],
    };
    let row = |j: i64, i0: i64, i1: i64| (i0..i1).map(move |i| texel(i, j));
    Step::Value(finish(e.weigh(row, texel), settings.output))
}

/// The ellipse of a gaussian lookup whose footprint was not common (see
/// [`Lanes`]); `None` for a quad with a non-finite corner.
#[inline(always)]
fn ellipse(texture: &Texture, settings: &Settings, q: &Quad) -> Option<gaussian::Ellipse> {
    let layout = &texture.pyramid;
    let fp = footprint::footprint_for(
        q,
        texture.level0,
        layout.max_level(),
        settings.max_anisotropy,
        settings.width,
        true,
    )?;
    Some(gaussian::ellipse(&fp, layout))
}

#[inline(always)]
fn finish(value: [f32; 4], output: Output) -> [f32; 4] {
    match output {
        Output::Linear => finish_linear(value),
        output => colour::finish(value, output),
    }
}

/// [`colour::finish`] for linear output, inlined into the loop.
#[inline(always)]
fn finish_linear(v: [f32; 4]) -> [f32; 4] {
    let a = colour::bound(v[3], 1.0);
    let c = |x: f32| colour::bound(x, a);
    [c(v[0]), c(v[1]), c(v[2]), a]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch;
    use crate::cache::{Tile, TileCache};
    use crate::filter::tests::{parallelogram, world};
    use crate::filter::{Filter, Scratch};
    use crate::source::TileSource;
    use crate::source::tests::{Synthetic, hashed_texel, mostly_opaque_texel, opaque_texel};
    use proptest::prelude::*;
    use std::sync::Arc;
    use vtex_proto::tiling::{Layout, TileKey, WrapMode};

    const WRAPS: [WrapMode; 3] = [WrapMode::Periodic, WrapMode::Clamp, WrapMode::Black];

    /// Textures of translucent texels, of opaque ones but for a few, and of
    /// opaque ones only.
    const TEXELS: [Texel; 3] = [hashed_texel, mostly_opaque_texel, opaque_texel];

    /// A texture's texel `(i, j)` of a level.
    type Texel = fn(u32, u64, u64) -> [u8; 4];

    /// A renderer's grid: `n x n` quads `size` across, rotated, with jitter
    /// (so lookups cross tiles, levels and, near the edges, seams).
    fn grid(
        origin: [f64; 2],
        size: f64,
        angle: f64,
        stretch: f64,
        n: usize,
        jitter: &[f64],
    ) -> Vec<Quad> {
        let (s, c) = angle.sin_cos();
        let a = [size * stretch * c, size * stretch * s];
        let b = [-size * s, size * c];
        (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f64, (k / n) as f64);
                let grow = 1.0 + jitter[k % jitter.len()];
                let centre = [
                    origin[0] + i * a[0] + j * b[0],
                    origin[1] + i * a[1] + j * b[1],
                ];
                parallelogram(centre, a.map(|x| x * grow), b)
            })
            .collect()
    }

    /// The tiles of `keys`, as a daemon would send them.
    fn tiles_of<F: Fn(u32, u64, u64) -> [u8; 4]>(
        source: &Synthetic<F>,
        keys: &[TileKey],
    ) -> Vec<Arc<Tile>> {
        keys.iter()
            .map(|k| {
                Arc::new(Tile::new(
                    *k,
                    source.layout.tile_side(),
                    bytes::Bytes::copy_from_slice(source.tile(k.level, k.x, k.y).unwrap()),
                ))
            })
            .collect()
    }

    /// Runs `quads` through the batch twice (the first fetches the tiles,
    /// the second finds them in the L1, as renderers' batches mostly do) and
    /// checks the second's values bit for bit against each lookup alone.
    fn same_as_alone(
        layout: Layout,
        settings: &Settings,
        quads: &[Quad],
    ) -> Result<(), TestCaseError> {
        same_as_alone_over(layout, settings, quads, hashed_texel)
    }

    /// [`same_as_alone`] over a texture of `texel`.
    fn same_as_alone_over(
        layout: Layout,
        settings: &Settings,
        quads: &[Quad],
        texel: Texel,
    ) -> Result<(), TestCaseError> {
        // With the tiles' row integrals, as the L1 has them (a box is summed
        // from them where a source has them).
        let source = Synthetic::integrated(layout, texel);
        let filter = settings.filter;
        let texture = Texture::new(3, "t", layout);
        let cache = TileCache::new(1 << 30);
        let mut out = vec![[f32::NAN; 4]; quads.len()];
        let fetched = std::cell::RefCell::new(Vec::new());
        let fetch = |keys: &[TileKey]| {
            let tiles = tiles_of(&source, keys);
            fetched.borrow_mut().extend(tiles.iter().cloned());
            Ok(tiles)
        };
        batch::run(&texture, settings, quads, &mut out, &cache, fetch).unwrap();
        let mut out = vec![[f32::NAN; 4]; quads.len()];
        let outcome = batch::run(&texture, settings, quads, &mut out, &cache, fetch).unwrap();
        prop_assert_eq!(outcome.fetched, 0);
        // Once more with every tile's texels decoded, as a tile read often
        // has them.
        for tile in fetched.borrow().iter() {
            cache.decode(tile);
        }
        let mut decoded = vec![[f32::NAN; 4]; quads.len()];
        batch::run(&texture, settings, quads, &mut decoded, &cache, fetch).unwrap();
        for (k, (a, b)) in out.iter().zip(&decoded).enumerate() {
            prop_assert_eq!(
                a.map(f32::to_bits),
                b.map(f32::to_bits),
                "{:?} {:?}",
                filter,
                quads[k]
            );
        }
        let mut nonfinite = 0;
        for (q, got) in quads.iter().zip(&out) {
            let fp = footprint::footprint_for(
                q,
                texture.level0,
                layout.max_level(),
                settings.max_anisotropy,
                settings.width,
                filter.covers_area(),
            );
            let want = match fp {
                Some(fp) => colour::finish(
                    filter.prepare(&fp, &texture.pyramid).eval(
                        &texture.pyramid,
                        &source,
                        &mut Scratch::default(),
                    ),
                    settings.output,
                ),
                None => {
                    nonfinite += 1;
                    [0.0; 4]
                }
            };
            prop_assert_eq!(
                got.map(f32::to_bits),
                want.map(f32::to_bits),
                "{:?} {:?}",
                filter,
                q
            );
        }
        prop_assert_eq!(outcome.nonfinite, nonfinite);
        Ok(())
    }

    /// A tile of another texture, to fill the L1 with.
    fn filler(layout: &Layout, x: u64) -> Arc<Tile> {
        Arc::new(Tile::new(
            TileKey {
                texture: 99,
                level: 0,
                x,
                y: 0,
            },
            layout.tile_side(),
            vec![0u8; layout.tile_bytes()].into(),
        ))
    }

    /// Runs `quads` again after `first`: it fetches nothing, reads the same
    /// tiles, and counts each as a hit (kept tiles, not L1 look-ups).
    fn again_from_kept_tiles(
        first: &batch::Outcome,
        cache: &TileCache,
        run: impl FnOnce() -> batch::Outcome,
    ) {
        let before = cache.stats();
        let again = run();
        let after = cache.stats();
        assert_eq!((again.fetched, again.tiles), (0, first.tiles));
        assert_eq!(
            after.hits - before.hits,
            again.tiles as u64,
            "each kept tile is a hit"
        );
        assert_eq!(after.misses, before.misses);
    }

    /// Evicts `key` from the (64-tile) L1; `next` is the thread's next batch,
    /// which lets go of what the thread kept, and the L1 stops counting it
    /// at its next insert.
    fn evicted_then_let_go(cache: &TileCache, layout: &Layout, key: &TileKey, next: impl FnOnce()) {
        let weak = Arc::downgrade(&cache.get(key).unwrap());
        for x in 0..200 {
            cache.insert(filler(layout, x));
        }
        assert!(cache.get(key).is_none(), "evicted from the L1");
        assert!(weak.upgrade().is_some(), "still held by the thread");
        next();
        cache.insert(filler(layout, 1000));
        assert!(weak.upgrade().is_none(), "let go");
    }

    /// A thread keeps the tiles of its last batch for the next on the same
    /// texture (hits, not L1 look-ups), and lets them go once the L1 has
    /// evicted anything.
    #[test]
    fn kept_tiles_are_hits_and_are_let_go_after_an_eviction() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let texture = Texture::new(3, "t", layout);
        let source = Synthetic::new(layout, hashed_texel);
        let cache = TileCache::new((layout.tile_bytes() * 64) as u64);
        let fetched = std::cell::RefCell::new(Vec::new());
        let fetch = |keys: &[TileKey]| {
            fetched.borrow_mut().extend_from_slice(keys);
            Ok(tiles_of(&source, keys))
        };
        let settings = Settings::new(Filter::Bilinear);
        let quads = grid([0.3, 0.4], 2e-3, 0.3, 1.0, 8, &[0.0]);
        let mut out = vec![[0.0f32; 4]; quads.len()];
        let first = batch::run(&texture, &settings, &quads, &mut out, &cache, fetch).unwrap();
        assert!(first.fetched > 0);
        again_from_kept_tiles(&first, &cache, || {
            batch::run(&texture, &settings, &quads, &mut out, &cache, fetch).unwrap()
        });
        let key = fetched.borrow()[0];
        let elsewhere = grid([0.7, 0.6], 2e-3, 0.0, 1.0, 2, &[0.0]);
        let mut out = vec![[0.0f32; 4]; elsewhere.len()];
        evicted_then_let_go(&cache, &layout, &key, || {
            batch::run(&texture, &settings, &elsewhere, &mut out, &cache, fetch).unwrap();
        });
    }

    /// Gaussian lookups over opaque tiles go side by side, a block at a
    /// time, across tile borders too, each with the value it has alone:
    /// small ellipses' blocks, and larger ellipses' (8:1, straight and
    /// turned); over tiles with a translucent texel, one by one.
    #[test]
    fn gaussian_lookups_go_side_by_side() {
        // Blocks of small ellipses and of larger ones, over `quads`.
        let blocks = |texel: Texel, quads: &[Quad], output| {
            let settings = Settings {
                output,
                ..Settings::new(Filter::Gaussian)
            };
            let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
            let before = GAUSSIAN_BLOCKS.with(|b| *b.borrow());
            let decoded_before = GAUSSIAN_DECODED.with(|d| d.get());
            same_as_alone_over(layout, &settings, quads, texel).unwrap();
            let after = GAUSSIAN_BLOCKS.with(|b| *b.borrow());
            let decoded = GAUSSIAN_DECODED.with(|d| d.get()) - decoded_before;
            [after[0] - before[0], after[1] - before[1], decoded]
        };
        // Across several 32-texel tiles: magnified (size 1e-4) or not.
        let round = |size| grid([0.3, 0.4], size, 0.3, 1.0, 16, &[0.0, 0.2]);
        // 8:1 ellipses (17 to 19 texels long), each block's 8 side by side
        // along their minor axes, the blocks one below the other (a grid's
        // rows of 8 would straddle more tiles than are hot).
        let thin = |angle: f64| {
            let (size, stretch) = (2e-3, 8.0);
            let (s, c) = angle.sin_cos();
            let (a, b) = (
                [size * stretch * c, size * stretch * s],
                [-size * s, size * c],
            );
            (0..256)
                .map(|k| {
                    let (i, j) = ((k % 8) as f64, (k / 8) as f64);
                    let centre = [0.302 + i * b[0], 0.4 + i * b[1] + j * 8.0 * size];
                    parallelogram(centre, a, b)
                })
                .collect::<Vec<_>>()
        };
        for output in [Output::Linear, Output::Encoded] {
            for size in [1e-4, 2e-3] {
                let [small, larger, decoded] = blocks(opaque_texel, &round(size), output);
                // Of the three runs' 96 blocks, 44 (magnified) and 60 here:
                // the others straddle more tiles than are hot. The third
                // run's (its tiles decoded) from the decoded texels.
                assert!(small >= 40 && larger == 0, "{size} {output:?}: {small}");
                assert!(
                    decoded >= small / 4,
                    "{size} {output:?}: {decoded} of {small}"
                );
                assert_eq!(blocks(mostly_opaque_texel, &round(size), output), [0, 0, 0]);
            }
            for angle in [0.0, 0.5] {
                let [small, larger, decoded] = blocks(opaque_texel, &thin(angle), output);
                // Of the three runs' 96 blocks, 48 straight and 48 turned.
                assert!(small == 0 && larger >= 40, "{angle} {output:?}: {larger}");
                assert!(
                    decoded >= larger / 4,
                    "{angle} {output:?}: {decoded} of {larger}"
                );
                assert_eq!(blocks(mostly_opaque_texel, &thin(angle), output), [0, 0, 0]);
            }
        }
    }

    /// A tile's texels are decoded once batches have read it
    /// `DECODE_AFTER_PER_PIXEL` lookups a pixel while it was hot, and not
    /// before; batches of point, bilinear and trilinear lookups for encoded
    /// output, and box lookups, decode nothing (gaussian lookups weigh in
    /// linear light for either output).
    #[test]
    fn tiles_read_often_are_decoded() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let source = Synthetic::new(layout, hashed_texel);
        let threshold = batch::DECODE_AFTER_PER_PIXEL as usize * layout.tile_bytes() / 4;
        let quads = grid([0.3, 0.4], 2e-3, 0.3, 1.0, 8, &[0.0]);
        let out = vec![[0.0f32; 4]; quads.len()];
        let run = |settings: &Settings, batches: usize| {
            let texture = Texture::new(3, "t", layout);
            let cache = TileCache::new(1 << 30);
            let fetched = std::cell::RefCell::new(Vec::new());
            let fetch = |keys: &[TileKey]| {
                let tiles = tiles_of(&source, keys);
                fetched.borrow_mut().extend(tiles.iter().cloned());
                Ok(tiles)
            };
            let mut out = out.clone();
            // Lookups run when each tile was first found decoded.
            let mut decoded_after = Vec::new();
            for k in 1..=batches {
                batch::run(&texture, settings, &quads, &mut out, &cache, fetch).unwrap();
                for (t, tile) in fetched.borrow().iter().enumerate() {
                    if tile.decoded().is_some() && decoded_after.len() <= t {
                        decoded_after.resize(t + 1, usize::MAX);
                    }
                    if tile.decoded().is_some() && decoded_after[t] == usize::MAX {
                        decoded_after[t] = k * quads.len();
                    }
                }
            }
            (fetched.borrow().len(), decoded_after)
        };
        let batches = 4 * threshold / quads.len();
        let gaussian_encoded = Settings {
            output: Output::Encoded,
            ..Settings::new(Filter::Gaussian)
        };
        let decoding = [
            Filter::Point,
            Filter::Bilinear,
            Filter::Trilinear,
            Filter::Gaussian,
        ]
        .map(Settings::new);
        for settings in decoding.iter().chain([&gaussian_encoded]) {
            let (tiles, decoded_after) = run(settings, batches);
            assert!(
                !decoded_after.is_empty(),
                "{settings:?}: {tiles} tiles, none decoded"
            );
            for &after in decoded_after.iter().filter(|&&a| a != usize::MAX) {
                assert!(
                    after >= threshold,
                    "{settings:?}: decoded after {after} lookups"
                );
            }
            // The tiles a lookup reads in the end are decoded.
            assert!(
                decoded_after.iter().any(|&a| a <= 2 * threshold),
                "{settings:?} {decoded_after:?}"
            );
        }
        let encoded = Settings {
            output: Output::Encoded,
            ..Settings::new(Filter::Bilinear)
        };
        for settings in [encoded, Settings::new(Filter::Box)] {
            let (tiles, decoded_after) = run(&settings, batches);
            assert!(tiles > 0);
            assert!(decoded_after.is_empty(), "{settings:?}: {decoded_after:?}");
        }
    }

    /// A thread alternating textures (a shader reading colour, then bump,
    /// grid by grid) keeps each texture's tiles: back on the first texture it
    /// still holds them and counts them as hits; after an eviction its next
    /// batch, on either texture, lets them go.
    #[test]
    fn a_thread_keeps_tiles_for_each_texture_it_reads() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let (colour, bump) = (Texture::new(3, "c", layout), Texture::new(4, "b", layout));
        let source = Synthetic::new(layout, hashed_texel);
        let cache = TileCache::new((layout.tile_bytes() * 64) as u64);
        let fetched = std::cell::RefCell::new(Vec::new());
        let fetch = |keys: &[TileKey]| {
            fetched.borrow_mut().extend_from_slice(keys);
            Ok(tiles_of(&source, keys))
        };
        let settings = Settings::new(Filter::Bilinear);
        let quads = grid([0.3, 0.4], 2e-3, 0.3, 1.0, 8, &[0.0]);
        let mut out = vec![[0.0f32; 4]; quads.len()];
        let first = batch::run(&colour, &settings, &quads, &mut out, &cache, fetch).unwrap();
        let key = fetched.borrow()[0];
        assert_eq!(key.texture, colour.id);
        batch::run(&bump, &settings, &quads, &mut out, &cache, fetch).unwrap();
        assert_eq!(
            Arc::strong_count(&cache.get(&key).unwrap()),
            3,
            "held by the L1, by the thread for the colour texture, and here"
        );
        again_from_kept_tiles(&first, &cache, || {
            batch::run(&colour, &settings, &quads, &mut out, &cache, fetch).unwrap()
        });
        // A batch on the other texture lets the colour's kept tiles go too.
        let elsewhere = grid([0.7, 0.6], 2e-3, 0.0, 1.0, 2, &[0.0]);
        let mut out = vec![[0.0f32; 4]; elsewhere.len()];
        evicted_then_let_go(&cache, &layout, &key, || {
            batch::run(&bump, &settings, &elsewhere, &mut out, &cache, fetch).unwrap();
        });
    }

    /// Box lookups a texel or less across at the deepest level, sliding over
    /// a tile border: their texels lie in both tiles' pixels (one's interior,
    /// the other's gutter) for a few texels, and each is read from the tile
    /// it is planned onto, whichever is hot (their row integrals differ in
    /// rounding, so the values show which).
    #[test]
    fn box_lookups_across_a_tile_border_read_the_planned_tile() {
        let layout = world([WrapMode::Clamp, WrapMode::Clamp]);
        let level = layout.max_level();
        let size = layout.level_size(level);
        let (w, h) = (size.width as f64, size.height as f64);
        let border = f64::from(layout.tile_size()) * 5.0;
        let slide = |forth: bool| -> Vec<Quad> {
            (0..64)
                .map(|k| {
                    let k = if forth { k } else { 63 - k };
                    let x = border - 6.0 + k as f64 * 0.1875;
                    let c = [x / w, (border + 10.3) / h];
                    parallelogram(c, [0.6 / w, 0.0], [0.0, 0.6 / h])
                })
                .collect()
        };
        for forth in [true, false] {
            same_as_alone(layout, &Settings::new(Filter::Box), &slide(forth)).unwrap();
        }
    }

    /// A case the proptest below found: trilinear lookups along the seam of
    /// a periodic v (at v = 0), whose texels lie in the gutter of the last
    /// row of tiles and in the first row's: the second run must find the
    /// tile the first fetched, whichever it was.
    #[test]
    fn along_a_periodic_seam_the_second_run_fetches_nothing() {
        let layout = world([WrapMode::Periodic, WrapMode::Periodic]);
        let mut jitter = vec![0.0; 20];
        jitter[6] = 0.5426491188555017;
        jitter[13] = -0.4467552116637344;
        let quads = grid(
            [0.9664276871001218, 0.0],
            10f64.powf(-4.521070189017392),
            0.0,
            2.4183257461098417f64.exp2(),
            20,
            &jitter,
        );
        same_as_alone(layout, &Settings::new(Filter::Trilinear), &quads).unwrap();
    }

    /// Lookups past a black edge are transparent black and read no tile,
    /// for each filter the batch reads hot tiles for; across the edge, only
    /// the tiles inside are fetched, and every value is the lookup's alone.
    #[test]
    fn past_a_black_edge_nothing_is_fetched() {
        let layout = world([WrapMode::Periodic, WrapMode::Black]);
        let texture = Texture::new(3, "t", layout);
        let source = Synthetic::new(layout, hashed_texel);
        for filter in [
            Filter::Point,
            Filter::Bilinear,
            Filter::Trilinear,
            Filter::Gaussian,
        ] {
            let settings = Settings::new(filter);
            let cache = TileCache::new(1 << 30);
            let fetched = std::cell::RefCell::new(Vec::new());
            let fetch = |keys: &[TileKey]| {
                fetched.borrow_mut().extend_from_slice(keys);
                Ok(tiles_of(&source, keys))
            };
            // Wholly above the top edge (v < 0), from one texel of level 6 out.
            let above = grid([0.3, -0.01], 1e-4, 0.0, 1.0, 16, &[0.0]);
            let mut out = vec![[f32::NAN; 4]; above.len()];
            let outcome = batch::run(&texture, &settings, &above, &mut out, &cache, fetch).unwrap();
            assert_eq!(
                (outcome.fetched, fetched.borrow().len()),
                (0, 0),
                "{filter:?}"
            );
            assert!(out.iter().all(|v| *v == [0.0; 4]), "{filter:?}: {out:?}");
            // Across it: half the grid inside.
            let across = grid([0.3, -0.0008], 1e-4, 0.0, 1.0, 16, &[0.0]);
            let mut out = vec![[f32::NAN; 4]; across.len()];
            batch::run(&texture, &settings, &across, &mut out, &cache, fetch).unwrap();
            let inside = fetched.borrow().iter().all(|k| k.y == 0);
            assert!(
                inside && !fetched.borrow().is_empty(),
                "{filter:?}: {:?}",
                fetched.borrow()
            );
            same_as_alone(layout, &settings, &across).unwrap();
        }
    }

    proptest! {
        /// Through the batch (hot tiles, blocks of footprints) every value is
        /// the one the filter gives for the lookup alone, bit for bit.
        #[test]
        fn batch_equals_lookups_alone(
            u in -0.1f64..1.1, v in -0.1f64..1.1, log_size in -5.0f64..-1.0,
            angle in 0.0f64..std::f64::consts::TAU, log_stretch in 0.0f64..3.0,
            jitter in prop::collection::vec(-0.6f64..0.6, 1..40),
            f in 0usize..5, wu in 0usize..3, wv in 0usize..3, encoded in prop::bool::ANY,
            holes in prop::collection::vec(0usize..400, 0..3), scatter in prop::bool::ANY,
            width in prop::sample::select(vec![1.0, 0.5, 3.0, -1.0, f64::NAN]),
            anisotropy in prop::sample::select(vec![32.0, 1.0, 4.5, 64.0]),
            baseline in prop::bool::ANY, texels in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let filter = [Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Gaussian, Filter::Box][f];
            let mut quads = grid([u, v], 10f64.powf(log_size), angle, log_stretch.exp2(), 20, &jitter);
            if scatter {
                // Out of order, as a ray tracer's batch: few lookups share a tile.
                quads = (0..quads.len()).map(|k| quads[k * 37 % quads.len()]).collect();
            }
            for h in holes {
                if let Some(q) = quads.get_mut(h) {
                    q[1][0] = f64::NAN;
                }
            }
            let mut settings = Settings::new(filter);
            if encoded {
                settings.output = Output::Encoded;
            }
            settings.width = width;
            settings.max_anisotropy = anisotropy;
            // The vector loops as built, too (a CPU without AVX2).
            crate::wide::BASELINE.set(baseline);
            let texel = TEXELS[texels];
            let same = same_as_alone_over(layout, &settings, &quads, texel);
            crate::wide::BASELINE.set(false);
            same?;
        }

        /// The same far from the texture, at the deepest level and across
        /// it: huge and tiny footprints, centres up to 1e6 texture widths away.
        #[test]
        fn batch_equals_lookups_alone_far_out(
            log_u in -12.0f64..6.0, negative in prop::bool::ANY, v in -2.0f64..3.0,
            log_size in -14.0f64..1.0, angle in 0.0f64..std::f64::consts::TAU,
            log_stretch in 0.0f64..6.0, f in 0usize..5, wu in 0usize..3, wv in 0usize..3,
            baseline in prop::bool::ANY, texels in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let filter = [Filter::Point, Filter::Bilinear, Filter::Trilinear, Filter::Gaussian, Filter::Box][f];
            let u = if negative { -1.0 } else { 1.0 } * 10f64.powf(log_u);
            let quads = grid([u, v], 10f64.powf(log_size), angle, log_stretch.exp2(), 8, &[0.0]);
            crate::wide::BASELINE.set(baseline);
            let same = same_as_alone_over(layout, &Settings::new(filter), &quads, TEXELS[texels]);
            crate::wide::BASELINE.set(false);
            same?;
        }

        #[test]
        fn linear_finish_is_finish(v in prop::array::uniform4(prop::num::f32::ANY)) {
            let (got, want) = (finish_linear(v), colour::finish(v, Output::Linear));
            prop_assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits));
        }
    }
}
