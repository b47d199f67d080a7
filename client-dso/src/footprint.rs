//! Footprint math: a micropolygon's quad in texture space → its two axes →
//! the pyramid level (the minor axis spans about one texel) → the number of
//! probes along the major axis (capped anisotropy). Pure functions over numbers.

use vtex_proto::tiling::WrapMode;

/// Four `(u, v)` corners, in order around the quad (either winding).
pub type Quad = [[f64; 2]; 4];

/// Default cap on the major/minor ratio (OpenImageIO's default too).
pub const DEFAULT_MAX_ANISOTROPY: f64 = 32.0;

/// What a filter needs to know about one lookup, in texture space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Centre of the quad.
    pub center: [f64; 2],
    /// The longer axis (a full edge-to-edge vector): probes are spread along it.
    pub major: [f64; 2],
    /// The other axis.
    pub minor: [f64; 2],
    /// Pyramid level to read.
    pub level: u32,
    /// Probes along the major axis, `1..=max_anisotropy`.
    pub probes: u32,
    /// Continuous level at which the major axis spans one texel, in
    /// `[0, max_level]`: the level of isotropic filters (point, bilinear,
    /// trilinear), which blur along the minor axis rather than alias along
    /// the major one. Piecewise linear in the axis length between powers of
    /// two (exact at them), as GPUs compute it.
    pub lod: f64,
    /// The cap on anisotropy this footprint was made with (in
    /// `[1, ANISOTROPY_LIMIT]`).
    pub max_anisotropy: f64,
}

impl Footprint {
    /// The footprint an isotropic filter (point, bilinear, trilinear) reads:
    /// its centre and `lod`, and the nearest level (no axes).
    #[inline]
    pub(crate) fn isotropic(center: [f64; 2], lod: f64) -> Footprint {
        Footprint {
            center,
            major: [0.0; 2],
            minor: [0.0; 2],
            level: (lod + 0.5) as u32,
            probes: 1,
            lod,
            max_anisotropy: DEFAULT_MAX_ANISOTROPY,
        }
    }

    /// The one level of a single-level isotropic filter: the nearest to `lod`.
    #[inline]
    pub fn nearest_level(&self) -> u32 {
        (self.lod + 0.5) as u32
    }

    /// The two levels a trilinear filter blends (coarser, finer) and the
    /// weight of the finer.
    #[inline]
    pub fn level_pair(&self) -> (u32, u32, f32) {
        level_pair(self.lod)
    }
}

/// [`Footprint::level_pair`] of a `lod`.
#[inline(always)]
pub(crate) fn level_pair(lod: f64) -> (u32, u32, f32) {
    let coarse = lod as u32;
    let weight = (lod - coarse as f64) as f32;
    if weight > 0.0 {
        (coarse, coarse + 1, weight)
    } else {
        (coarse, coarse, 0.0)
    }
}

/// The quad's centre and its two axes (means of opposite edges), or `None`
/// when a corner or a derived value is not finite.
#[inline]
pub fn axes(quad: &Quad) -> Option<([f64; 2], [f64; 2], [f64; 2])> {
    let [p0, p1, p2, p3] = *quad;
    let center = [
        0.25 * (p0[0] + p1[0] + p2[0] + p3[0]),
        0.25 * (p0[1] + p1[1] + p2[1] + p3[1]),
    ];
    let a = [
        0.5 * ((p1[0] - p0[0]) + (p2[0] - p3[0])),
        0.5 * ((p1[1] - p0[1]) + (p2[1] - p3[1])),
    ];
    let b = [
        0.5 * ((p3[0] - p0[0]) + (p2[0] - p1[0])),
        0.5 * ((p3[1] - p0[1]) + (p2[1] - p1[1])),
    ];
    all_finite([center[0], center[1], a[0], a[1], b[0], b[1]]).then_some((center, a, b))
}

/// Whether every value is finite: `x · 0` is ±0 for finite `x` and NaN
/// otherwise (one test instead of one branch per value).
#[inline(always)]
fn all_finite<const N: usize>(values: [f64; N]) -> bool {
    values.iter().fold(0.0, |sum, x| sum + x * 0.0) == 0.0
}

/// The quad of a point and its screen-space derivatives, as OSL and OIIO pass
/// them: the parallelogram centred on `(u, v)` spanned by `(du/dx, dv/dx)` and
/// `(du/dy, dv/dy)`.
pub fn quad_from_derivatives(uv: [f64; 2], dx: [f64; 2], dy: [f64; 2]) -> Quad {
    let corner = |sx: f64, sy: f64| {
        [
            uv[0] + 0.5 * (sx * dx[0] + sy * dy[0]),
            uv[1] + 0.5 * (sx * dx[1] + sy * dy[1]),
        ]
    };
    [
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ]
}

/// Level and probe count for axes measured in texels of level 0 (the level
/// scales exactly by two per level on the long side, and to within a rounded
/// texel on the short one).
///
/// The minor extent is the parallelogram's width across the major axis
/// (area / major length), so a sheared quad is not mistaken for a wide one.
/// It is widened to `major / max_anisotropy` first, which bounds the probe
/// count; the level is then the finest one at which it spans at least one
/// texel, clamped to `[0, max_level]`. A quad of zero size reads `max_level`.
pub fn level_and_probes(
    a_texels0: [f64; 2],
    b_texels0: [f64; 2],
    max_level: u32,
    max_anisotropy: f64,
) -> (u32, u32) {
    let (sa, sb) = (squared(a_texels0), squared(b_texels0));
    level_and_probes_from(a_texels0, b_texels0, sa, sb, max_level, max_anisotropy)
}

/// [`level_and_probes`] given the axes' squared lengths.
#[inline(always)]
fn level_and_probes_from(
    a_texels0: [f64; 2],
    b_texels0: [f64; 2],
    sa: f64,
    sb: f64,
    max_level: u32,
    max_anisotropy: f64,
) -> (u32, u32) {
    let max_anisotropy = anisotropy_cap(max_anisotropy);
    let (la, lb) = (length_from(a_texels0, sa), length_from(b_texels0, sb));
    let major = la.max(lb);
    // Not in (0, ∞), NaN included; comparisons, not `is_finite`, which
    // compiles to a longer integer test.
    if !(major > 0.0 && major < f64::INFINITY) {
        return (max_level, 1);
    }
    let width = cross(a_texels0, b_texels0).abs() / major;
    let minor = width.max(major / max_anisotropy);
    let level = finest_level_spanning_one_texel(minor).clamp(0, max_level as i64) as u32;
    (level, probes(major, minor, level, max_anisotropy))
}

/// The probes of a footprint whose axes are `major` and (widened) `minor`
/// long in texels of level 0, read at `level`: about one minor axis apart,
/// and at least a texel. `max_anisotropy` is an [`anisotropy_cap`].
#[inline(always)]
fn probes(major: f64, minor: f64, level: u32, max_anisotropy: f64) -> u32 {
    // 2^−level from its bits (levels are below 1023): no conversion from an
    // integer, which has no vector instruction.
    let texel = f64::from_bits(u64::from(1023 - level.min(1022)) << 52);
    let spacing = minor.max(texel);
    let ratio = (major / spacing).min(ceiling_of_cap(max_anisotropy));
    // A ceiling that forgives rounding: a square must not get two probes.
    let whole = ratio as u32;
    let probes = if (whole as f64) < ratio - 1e-9 * ratio {
        whole + 1
    } else {
        whole
    };
    probes.max(1)
}

/// The ceiling of an [`anisotropy_cap`] (in `[1, 64]`), without a libm call.
#[inline(always)]
pub(crate) fn ceiling_of_cap(max_anisotropy: f64) -> f64 {
    let whole = max_anisotropy as u32 as f64;
    if whole < max_anisotropy {
        whole + 1.0
    } else {
        whole
    }
}

/// The largest cap a caller may ask for: it bounds a lookup's probes.
pub const ANISOTROPY_LIMIT: f64 = 64.0;

/// A usable cap: in `[1, ANISOTROPY_LIMIT]`, the default when not finite.
#[inline]
pub fn anisotropy_cap(max_anisotropy: f64) -> f64 {
    if max_anisotropy.is_finite() {
        max_anisotropy.clamp(1.0, ANISOTROPY_LIMIT)
    } else {
        DEFAULT_MAX_ANISOTROPY
    }
}

/// The smallest `L` with `extent · 2^L >= 1`, i.e. `ceil(−log2(extent))`: for
/// `extent = m · 2^e` with `m ∈ [1, 2)` that is exactly `−e`, read from the
/// float's exponent (no logarithm on the per-lookup path).
#[inline]
pub(crate) fn finest_level_spanning_one_texel(extent: f64) -> i64 {
    if extent.is_nan() || extent <= 0.0 {
        return i64::MAX;
    }
    if extent.is_infinite() {
        return i64::MIN;
    }
    let biased = ((extent.to_bits() >> 52) & 0x7ff) as i64;
    if biased == 0 {
        // Subnormal: finer than any level.
        return i64::MAX;
    }
    1023 - biased
}

/// The continuous level at which `extent` (texels of level 0) spans one
/// texel, `−log2(extent)` with the logarithm linear between powers of two,
/// clamped to `[0, max_level]`; a zero extent reads `max_level`.
#[inline]
pub fn lod(extent: f64, max_level: u32) -> f64 {
    if extent.is_nan() || extent <= 0.0 {
        return max_level as f64;
    }
    let bits = extent.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    if biased == 0 {
        return max_level as f64;
    }
    let mantissa = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let log2 = (biased - 1023) as f64 + (mantissa - 1.0);
    (-log2).clamp(0.0, max_level as f64)
}

/// Widest footprint, in texture sizes: one wider is shrunk to it, since an
/// average over many whole textures barely changes, and any wider would let
/// texel arithmetic overflow (a finite quad of 1e17 texture widths).
pub const MAX_EXTENT: f64 = 4.0;
/// A footprint centred farther out than this (in texture sizes) is moved to it.
pub const CENTER_LIMIT: f64 = (1u64 << 20) as f64;

/// Keeps the arithmetic of every later step finite and its work bounded.
#[inline]
fn bounded(center: [f64; 2], a: [f64; 2], b: [f64; 2]) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let limit = MAX_EXTENT * MAX_EXTENT;
    let center = center.map(|c| c.clamp(-CENTER_LIMIT, CENTER_LIMIT));
    // Squares first (no root on the common path); NaN or overflow falls through.
    if squared(a) <= limit && squared(b) <= limit {
        return (center, a, b);
    }
    let shrink = MAX_EXTENT / length(a).max(length(b));
    (center, a.map(|x| x * shrink), b.map(|x| x * shrink))
}

/// The footprint of a quad on a texture whose level 0 is `level0_texels`
/// `(width, height)` texels, or `None` for a quad with a non-finite corner.
pub fn footprint(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
) -> Option<Footprint> {
    footprint_scaled(quad, level0_texels, max_level, max_anisotropy, 1.0)
}

/// As [`footprint`], with the quad scaled by `width` about its centre (a
/// filter width multiplier: above 1 blurs, below 1 sharpens; a width that is
/// negative or not finite counts as 1).
pub fn footprint_scaled(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> Option<Footprint> {
    footprint_for(quad, level0_texels, max_level, max_anisotropy, width, true)
}

/// As [`footprint_scaled`]; with `area` false (isotropic filters, which read
/// only `lod`) `level` is the nearest level and `probes` 1, skipping the
/// anisotropic level's arithmetic.
#[inline]
pub fn footprint_for(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
    area: bool,
) -> Option<Footprint> {
    let s = scaled(quad, level0_texels, width)?;
    let (major, minor) = if s.la >= s.lb { (s.a, s.b) } else { (s.b, s.a) };
    let lod = major_lod(&s, max_level);
    let (level, probes) = if area {
        level_and_probes_from(s.at, s.bt, s.la, s.lb, max_level, max_anisotropy)
    } else {
        ((lod + 0.5) as u32, 1)
    };
    Some(Footprint {
        center: s.center,
        major,
        minor,
        level,
        probes,
        lod,
        max_anisotropy: anisotropy_cap(max_anisotropy),
    })
}

/// The centre and [`Footprint::lod`] of [`footprint_for`], all an isotropic
/// filter reads (the same arithmetic, so the same values).
#[inline]
pub(crate) fn center_and_lod(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    width: f64,
) -> Option<([f64; 2], f64)> {
    let s = scaled(quad, level0_texels, width)?;
    Some((s.center, major_lod(&s, max_level)))
}

/// The [`lod`] of the longer axis.
#[inline(always)]
fn major_lod(s: &Scaled, max_level: u32) -> f64 {
    let (v, squared) = if s.la >= s.lb {
        (s.at, s.la)
    } else {
        (s.bt, s.lb)
    };
    lod(length_from(v, squared), max_level)
}

/// What [`scaled`] computes of a quad, without a branch (its centre not yet
/// clamped), and whether its corners are finite and its axes no longer than
/// [`MAX_EXTENT`], so that [`bounded`] leaves them as they are. `width` is a
/// [`usable_width`].
#[inline(always)]
fn lane_axes(quad: &Quad, (w, h): (f64, f64), width: f64) -> (Scaled, bool) {
    let limit = MAX_EXTENT * MAX_EXTENT;
    let [p0, p1, p2, p3] = *quad;
    let c = [
        0.25 * (p0[0] + p1[0] + p2[0] + p3[0]),
        0.25 * (p0[1] + p1[1] + p2[1] + p3[1]),
    ];
    // `scaled` halves the sums, then multiplies by a width of 1 or not at
    // all: the same numbers, by one product (halving is exact but where
    // the sum or its product is subnormal, and then the lane's axes, whose
    // squares in texels are 0, make it not common).
    let half_width = 0.5 * width;
    let a = [
        ((p1[0] - p0[0]) + (p2[0] - p3[0])) * half_width,
        ((p1[1] - p0[1]) + (p2[1] - p3[1])) * half_width,
    ];
    let b = [
        ((p3[0] - p0[0]) + (p2[0] - p1[0])) * half_width,
        ((p3[1] - p0[1]) + (p2[1] - p1[1])) * half_width,
    ];
    // The axes' bounds below hold only for finite axes (NaN and ∞ fail
    // them, as do overflowing squares), so the centre is the one to test
    // (as `all_finite` does, from its first product).
    let finite = c[0] * 0.0 + c[1] * 0.0 == 0.0;
    let at = [a[0] * w, a[1] * h];
    let bt = [b[0] * w, b[1] * h];
    let scaled = Scaled {
        center: c,
        a,
        b,
        at,
        bt,
        la: squared(at),
        lb: squared(bt),
    };
    (
        scaled,
        finite & (squared(a) <= limit) & (squared(b) <= limit),
    )
}

/// The filter width multiplier to use: `width` when it is finite and not
/// negative, else 1.
#[inline(always)]
fn usable_width(width: f64) -> f64 {
    if width.is_finite() && width >= 0.0 {
        width
    } else {
        1.0
    }
}

/// [`center_and_lod`] of each quad, for the common case only: quads whose
/// arithmetic would leave it (a corner not finite, an axis longer than
/// [`MAX_EXTENT`], a zero or subnormal axis) are marked not `common`, and
/// their centre and lod are left for [`center_and_lod`]. The same operations
/// in the same order, so the same values; without a branch, so that the
/// lookups of a block are computed side by side.
///
/// Each centre is moved into `bounds` (per axis, `[low, high]` in texture
/// units; [`center_bounds`] gives them).
#[inline(always)]
pub(crate) fn centers_and_lods(
    quads: &[Quad],
    level0_texels: (f64, f64),
    max_level: u32,
    width: f64,
    bounds: [[f64; 2]; 2],
    out: (&mut [f64], &mut [f64], &mut [f64], &mut [bool]),
) {
    let width = usable_width(width);
    let max_level = max_level as f64;
    let (us, vs, lods, commons) = out;
    // Indexed, over slices of one length: no bounds check in the loop, which
    // the compiler then makes vector instructions (a zip of five it left
    // scalar).
    let n = quads.len().min(us.len()).min(vs.len());
    let n = n.min(lods.len()).min(commons.len());
    let (quads, us, vs) = (&quads[..n], &mut us[..n], &mut vs[..n]);
    let (lods, commons) = (&mut lods[..n], &mut commons[..n]);
    // Four lanes at a time in AVX2 where the build has it (the compiler's
    // vectors of the loop gathered each corner value by value), the rest
    // by the loop, which is the reference.
    let isa = crate::wide::isa();
    let done = if isa.is_wide() {
        let (blocks, _) = quads.as_chunks::<4>();
        let outs = us
            .as_chunks_mut::<4>()
            .0
            .iter_mut()
            .zip(vs.as_chunks_mut::<4>().0);
        let outs = outs.zip(
            lods.as_chunks_mut::<4>()
                .0
                .iter_mut()
                .zip(commons.as_chunks_mut::<4>().0),
        );
        for (q, ((u, v), (lod, common))) in blocks.iter().zip(outs) {
            (*u, *v, *lod, *common) =
                crate::wide::center_lanes(isa, q, level0_texels, width, bounds);
        }
        blocks.len() * 4
    } else {
        0
    };
    for k in done..n {
        (us[k], vs[k], lods[k], commons[k]) = center_lane(&quads[k], level0_texels, width, bounds);
    }
    // `lods` holds squared lengths so far; their lods are taken in a loop
    // of their own, where each square root's latency overlaps the next
    // lanes' (in the loop above, whose lanes take more instructions than
    // the processor looks ahead, it did not).
    for lod in lods.iter_mut() {
        *lod = lod_of_squared(*lod, max_level);
    }
}

/// One lane of [`centers_and_lods`] before its lod: the centre moved into
/// `bounds`, the larger squared axis length in texels of level 0 (for the
/// lod), and whether the quad is common. `width` is a [`usable_width`].
#[inline(always)]
pub(crate) fn center_lane(
    q: &Quad,
    level0_texels: (f64, f64),
    width: f64,
    bounds: [[f64; 2]; 2],
) -> (f64, f64, f64, bool) {
    let (
        Scaled {
            center: c, la, lb, ..
        },
        bounded,
    ) = lane_axes(q, level0_texels, width);
    let major = if la >= lb { la } else { lb };
    let common = bounded & (f64::MIN_POSITIVE..=f64::MAX).contains(&major);
    (
        clamp(c[0], bounds[0]),
        clamp(c[1], bounds[1]),
        major,
        common,
    )
}

/// `x.clamp(low, high)`, without its check that `low <= high` (which,
/// between one lane's two stores, keeps the compiler from making vectors of
/// [`centers_and_lods`]); for bounds out of order, `high`.
#[inline(always)]
fn clamp(x: f64, [low, high]: [f64; 2]) -> f64 {
    let x = if x < low { low } else { x };
    if x > high { high } else { x }
}

/// [`lod`] of the root of `squared` (a positive normal number), whose
/// exponent and mantissa are read from its bits: the same value, without a
/// branch.
#[inline(always)]
fn lod_of_squared(squared: f64, max_level: f64) -> f64 {
    let bits = squared.sqrt().to_bits();
    let exponent =
        f64::from_bits(0x4330_0000_0000_0000 | ((bits >> 52) & 0x7ff)) - 4503599627370496.0;
    let mantissa = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let log2 = (exponent - 1023.0) + (mantissa - 1.0);
    (-log2).clamp(0.0, max_level)
}

/// Where [`centers_and_lods`] keeps the centres of point, bilinear and
/// trilinear lookups: within [`CENTER_LIMIT`], and on a clamped axis within
/// the texture. A tap past a clamped edge reads the edge texel, so a lookup
/// centred past it reads the edge texel at every tap, as one centred on the
/// edge does (its taps there are the edge texel and its copy in the tile's
/// gutter): the same value, bit for bit, from texels in the edge tile, which
/// a batch reads straight.
pub(crate) fn center_bounds(wrap: [WrapMode; 2]) -> [[f64; 2]; 2] {
    wrap.map(|w| match w {
        WrapMode::Clamp => [0.0, 1.0],
        WrapMode::Periodic | WrapMode::Black => [-CENTER_LIMIT, CENTER_LIMIT],
    })
}

/// What [`footprint_for`] with `area` gives an anisotropic filter of one
/// quad (centre, major and minor axes, level), for the common case only, as
/// [`centers_and_lods`] for the isotropic ones: a quad whose arithmetic would
/// leave it (a corner not finite, an axis longer than [`MAX_EXTENT`], an axis
/// of zero or subnormal length in texels) is not `common` (the last value),
/// and its footprint is left for [`footprint_for`]. The same operations in
/// the same order, so the same values; without a branch, so that lookups are
/// computed side by side. `max_anisotropy` is an [`anisotropy_cap`].
#[inline(always)]
pub(crate) fn area_lane(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> AreaLane {
    area_lane_measured(quad, level0_texels, max_level, max_anisotropy, width).0
}

/// What [`area_lane`] gives: centre, major and minor axes, level, common.
pub(crate) type AreaLane = ([f64; 2], [f64; 2], [f64; 2], u32, bool);

/// [`area_lane`], with the major axis's squared length and length in texels
/// of level 0 and the minor extent it found the level from, which
/// [`area_footprint_lane`] takes again for the probes and the lod.
#[inline(always)]
fn area_lane_measured(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> (AreaLane, [f64; 3]) {
    let (
        Scaled {
            center: c,
            a,
            b,
            at,
            bt,
            la,
            lb,
        },
        bounded,
    ) = lane_axes(quad, level0_texels, usable_width(width));
    let normal = |x: f64| (f64::MIN_POSITIVE..=f64::MAX).contains(&x);
    let common = bounded & normal(la) & normal(lb);
    let (major, minor) = if la >= lb { (a, b) } else { (b, a) };
    // `level_and_probes_from` where both lengths are roots and the widened
    // minor extent is a positive normal number (at least the major's / 64).
    // One root: the larger of two correctly rounded roots is the root of
    // the larger, bit for bit.
    let squared_length = la.max(lb);
    let length = squared_length.sqrt();
    let extent = (cross(at, bt).abs() / length).max(length / max_anisotropy);
    let level = (1023 - ((extent.to_bits() >> 52) & 0x7ff) as i64).clamp(0, max_level as i64);
    let center = [
        c[0].clamp(-CENTER_LIMIT, CENTER_LIMIT),
        c[1].clamp(-CENTER_LIMIT, CENTER_LIMIT),
    ];
    let lane = (center, major, minor, level as u32, common);
    (lane, [squared_length, length, extent])
}

/// [`footprint_for`] with `area` of a quad whose footprint is common (see
/// [`area_lane`]), from the same arithmetic: the same footprint; `None` for
/// any other quad (whose footprint is left for [`footprint_for`]).
/// `max_anisotropy` is an [`anisotropy_cap`].
#[cfg(test)]
pub(crate) fn area_footprint(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> Option<Footprint> {
    let (fp, common) = area_footprint_lane(quad, level0_texels, max_level, max_anisotropy, width);
    common.then_some(fp)
}

/// [`area_footprint`] without a branch, so that a batch's lookups are
/// computed side by side: the footprint (of no meaning when not common) and
/// whether the quad is common.
#[inline(always)]
pub(crate) fn area_footprint_lane(
    quad: &Quad,
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> (Footprint, bool) {
    // The lengths are those `level_and_probes_from` takes from the axes in
    // texels of level 0, bit for bit where the lane is common: the major's
    // squared length is the larger of the two, and the cross product of
    // the axes swapped is the same product negated.
    let ((center, major, minor, level, common), [squared_length, length, extent]) =
        area_lane_measured(quad, level0_texels, max_level, max_anisotropy, width);
    let fp = Footprint {
        center,
        major,
        minor,
        level,
        probes: probes(length, extent, level, max_anisotropy),
        lod: lod_of_squared(squared_length, max_level as f64),
        max_anisotropy,
    };
    (fp, common)
}

/// A quad's centre and axes after the width multiplier and [`bounded`], in
/// texture space and in texels of level 0 (with their squared lengths).
struct Scaled {
    center: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    at: [f64; 2],
    bt: [f64; 2],
    la: f64,
    lb: f64,
}

#[inline(always)]
fn scaled(quad: &Quad, level0_texels: (f64, f64), width: f64) -> Option<Scaled> {
    let (center, a, b) = axes(quad)?;
    let width = usable_width(width);
    let (center, a, b) = if width == 1.0 {
        bounded(center, a, b)
    } else {
        bounded(center, a.map(|x| x * width), b.map(|x| x * width))
    };
    let (w, h) = level0_texels;
    let at = [a[0] * w, a[1] * h];
    let bt = [b[0] * w, b[1] * h];
    if !all_finite([at[0], at[1], bt[0], bt[1]]) {
        return None;
    }
    let (la, lb) = (squared(at), squared(bt));
    Some(Scaled {
        center,
        a,
        b,
        at,
        bt,
        la,
        lb,
    })
}

#[inline(always)]
fn squared(v: [f64; 2]) -> f64 {
    v[0] * v[0] + v[1] * v[1]
}

/// [`length`] of `v` given `squared(v)`.
#[inline(always)]
fn length_from(v: [f64; 2], squared: f64) -> f64 {
    if (f64::MIN_POSITIVE..=f64::MAX).contains(&squared) {
        squared.sqrt()
    } else {
        // Overflow or underflow of the squares.
        v[0].hypot(v[1])
    }
}

#[inline]
pub fn length(v: [f64; 2]) -> f64 {
    length_from(v, squared(v))
}

#[inline]
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A square in texels of a 2:1 texture: `side` in u, twice that in v.
    fn square(center: [f64; 2], side: f64) -> Quad {
        let (h, k) = (side / 2.0, side);
        [
            [center[0] - h, center[1] - k],
            [center[0] + h, center[1] - k],
            [center[0] + h, center[1] + k],
            [center[0] - h, center[1] + k],
        ]
    }

    #[test]
    fn one_texel_square_reads_its_own_level() {
        // On a 256 x 128 level 0, a square of 1/(256·2^L) in u is one texel at L.
        for level in 0..=20u32 {
            let side = 1.0 / (256.0 * (level as f64).exp2());
            let fp = footprint(&square([0.3, 0.6], side), (256.0, 128.0), 24, 32.0).unwrap();
            assert_eq!((fp.level, fp.probes), (level, 1), "level {level}");
        }
    }

    #[test]
    fn level_is_clamped() {
        let huge = footprint(&square([0.5, 0.5], 50.0), (256.0, 128.0), 24, 32.0).unwrap();
        assert_eq!(huge.level, 0);
        let tiny = footprint(&square([0.5, 0.5], 1e-15), (256.0, 128.0), 12, 32.0).unwrap();
        assert_eq!(tiny.level, 12);
        let point = footprint(&square([0.5, 0.5], 0.0), (256.0, 128.0), 12, 32.0).unwrap();
        assert_eq!((point.level, point.probes), (12, 1));
    }

    #[test]
    fn anisotropy_is_capped() {
        // Anisotropy 10^6: the minor axis is widened to major/32, so 32
        // probes at a level where the widened axis spans a texel or two.
        let (level, probes) = level_and_probes([1.0, 0.0], [0.0, 1e-6], 30, 32.0);
        assert_eq!((level, probes), (5, 32));
        let minor = 1.0 / 32.0 * (level as f64).exp2();
        assert!((1.0..2.0).contains(&minor), "minor {minor} texels");
        // Collinear corners are a zero-width quad: still capped and finite.
        assert_eq!(level_and_probes([8.0, 8.0], [4.0, 4.0], 30, 32.0).1, 32);
        // 4:1 gets 4 probes.
        let (level, probes) = level_and_probes([4.0, 0.0], [0.0, 1.0], 30, 32.0);
        assert_eq!((level, probes), (0, 4));
    }

    #[test]
    fn shear_does_not_widen_the_minor_axis() {
        // A parallelogram 8 texels long and 1 texel across, sheared by 7 texels.
        let (level, probes) = level_and_probes([8.0, 0.0], [7.0, 1.0], 30, 32.0);
        assert_eq!((level, probes), (0, 8));
    }

    #[test]
    fn non_finite_quads_have_no_footprint() {
        let mut q = square([0.5, 0.5], 0.01);
        q[2][1] = f64::NAN;
        assert_eq!(footprint(&q, (256.0, 128.0), 24, 32.0), None);
        q[2][1] = f64::INFINITY;
        assert_eq!(footprint(&q, (256.0, 128.0), 24, 32.0), None);
        let far = [[1e308, 0.0], [-1e308, 0.0], [1e308, 0.0], [-1e308, 0.0]];
        assert_eq!(footprint(&far, (256.0, 128.0), 24, 32.0), None);
    }

    #[test]
    fn derivatives_make_the_same_parallelogram() {
        let q = quad_from_derivatives([0.5, 0.25], [0.01, 0.0], [0.0, 0.02]);
        let (c, a, b) = axes(&q).unwrap();
        assert_eq!(c, [0.5, 0.25]);
        assert!((a[0] - 0.01).abs() < 1e-15 && a[1].abs() < 1e-15);
        assert!(b[0].abs() < 1e-15 && (b[1] - 0.02).abs() < 1e-15);
    }

    proptest! {
        #[test]
        fn exponent_level_is_the_ceiling_of_the_logarithm(extent in 1e-12f64..1e12) {
            prop_assert_eq!(finest_level_spanning_one_texel(extent), (-extent.log2()).ceil() as i64);
        }

        /// The batch's footprint of a common quad is `footprint_for`'s, bit for
        /// bit (and the quads it leaves are few: ordinary ones are common).
        #[test]
        fn area_footprint_is_footprint_for(
            corners in prop::array::uniform4(prop::array::uniform2(-2.0f64..3.0)),
            center in prop::array::uniform2(-1e3f64..1e3), log_size in -14.0f64..2.0,
            max_level in 0u32..40, aniso in prop::sample::select(vec![1.0, 4.5, 32.0, 64.0]),
            width in prop::sample::select(vec![1.0, 0.5, 3.0, -1.0, f64::NAN]),
            zero in 0usize..5,
        ) {
            let size = 10f64.powf(log_size);
            let mut quad = corners.map(|p| [center[0] + size * p[0], center[1] + size * p[1]]);
            // Degenerate quads: a corner on another, or all on one point.
            if zero < 4 {
                quad[zero] = quad[(zero + 1) % 4];
            }
            let level0 = (256.0 * 64.0, 128.0 * 64.0);
            let cap = anisotropy_cap(aniso);
            let want = footprint_for(&quad, level0, max_level, aniso, width, true);
            if let Some(got) = area_footprint(&quad, level0, max_level, cap, width) {
                let want = want.expect("a common quad has a footprint");
                let bits = |f: &Footprint| (
                    f.center.map(f64::to_bits), f.major.map(f64::to_bits),
                    f.minor.map(f64::to_bits), f.level, f.probes, f.lod.to_bits(),
                    f.max_anisotropy.to_bits(),
                );
                prop_assert_eq!(bits(&got), bits(&want), "{:?} vs {:?}", got, want);
            } else {
                // Left out: degenerate, tiny (subnormal in texels) or huge quads.
                prop_assert!(zero < 4 || !(-12.0..-1.0).contains(&log_size), "{:?} left out", quad);
            }
        }

        #[test]
        fn level_and_probes_are_in_range(
            ax in -1e7f64..1e7, ay in -1e7f64..1e7, bx in -1e7f64..1e7, by in -1e7f64..1e7,
            max_level in 0u32..32, aniso in 1.0f64..64.0,
        ) {
            let (level, probes) = level_and_probes([ax, ay], [bx, by], max_level, aniso);
            prop_assert!(level <= max_level);
            prop_assert!(probes >= 1 && probes as f64 <= aniso.ceil());
            // Away from the clamps the widened minor axis spans [1, 2) texels.
            let major = length([ax, ay]).max(length([bx, by]));
            let minor = (cross([ax, ay], [bx, by]).abs() / major).max(major / aniso);
            let at_level = minor * (level as f64).exp2();
            if level > 0 && level < max_level {
                prop_assert!((1.0..2.0 + 1e-9).contains(&at_level), "{at_level}");
            }
        }
    }
}
