//! The batch's side-by-side loops (footprints, then blocks of lookups) run
//! compiled again for AVX2 and its kin (x86-64-v3, in x86-64 CPUs since
//! 2013) where the CPU has them, as found once at run time: twice the lanes
//! of the SSE2 every x86-64 has, which the library is built for. The code
//! is the same Rust, so the values are the same bit for bit (no fused
//! multiply-add is formed: Rust never contracts `a * b + c`); the tests
//! check both builds against each lookup alone. Some routines
//! ([`opaque_rgba`], [`unit_scaled`], and those that take an [`Isa`]) are
//! written in AVX2 instructions (pulp's safe wrappers) where the compiler's
//! version of their loops was poor; each loop is its routine's fallback and
//! a property test holds the two together.

use std::sync::LazyLock;

static ARCH: LazyLock<pulp::Arch> = LazyLock::new(pulp::Arch::new);

/// Runs `f`, and whatever it inlines, in the AVX2 build where the CPU has
/// it (else as built).
#[inline(always)]
pub(crate) fn vectorized<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(test)]
    if BASELINE.get() {
        return f();
    }
    ARCH.dispatch(f)
}

/// The AVX2 instructions, where [`vectorized`] runs its AVX2 build (`None`
/// where it runs the build as it is). Asked inside [`vectorized`] only, where
/// the instructions are inlined.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn v3() -> Option<pulp::x86::V3> {
    #[cfg(test)]
    if BASELINE.get() {
        return None;
    }
    match *ARCH {
        pulp::Arch::V3(simd) => Some(simd),
        _ => None,
    }
}

/// `out[k] = [bound(c[0][k]), bound(c[1][k]), bound(c[2][k]), 1]`, with
/// `bound` [`colour::bound`](crate::colour::bound)`(x, 1)`: eight opaque
/// lanes' colour channels, given channel by channel, as eight RGBA values
/// finished for linear output (what `colour::finish` gives a value whose
/// alpha is 1).
/// (Of the loop, the compiler makes scalar stores and shuffles it pulls
/// apart again; with AVX2 it is 2 instructions a channel for the bounds, 12
/// shuffles and 4 stores.) Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn opaque_rgba(c: &[[f32; 8]; 3], out: &mut [[f32; 4]; 8]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = v3() {
        use std::arch::x86_64::__m256;
        let avx = simd.avx;
        let (zero, one) = (avx._mm256_set1_ps(0.0), avx._mm256_set1_ps(1.0));
        // `x > 0 ? x : 0`, then `x < 1 ? x : 1`, as `bound` (NaN and −0 give
        // +0): the instructions' own rule for their second operand. (Written
        // out: as a closure it was left out of line, without AVX.)
        let [r, g, b]: [__m256; 3] = pulp::cast(*c);
        let (r, g, b) = (
            avx._mm256_min_ps(avx._mm256_max_ps(r, zero), one),
            avx._mm256_min_ps(avx._mm256_max_ps(g, zero), one),
            avx._mm256_min_ps(avx._mm256_max_ps(b, zero), one),
        );
        // r0 g0 r1 g1 | r4 g4 r5 g5, and so on.
        let (rg_low, rg_high) = (avx._mm256_unpacklo_ps(r, g), avx._mm256_unpackhi_ps(r, g));
        let (ba_low, ba_high) = (
            avx._mm256_unpacklo_ps(b, one),
            avx._mm256_unpackhi_ps(b, one),
        );
        // Lanes 0 | 4, 1 | 5, 2 | 6, 3 | 7.
        let l04 = avx._mm256_shuffle_ps::<0x44>(rg_low, ba_low);
        let l15 = avx._mm256_shuffle_ps::<0xee>(rg_low, ba_low);
        let l26 = avx._mm256_shuffle_ps::<0x44>(rg_high, ba_high);
        let l37 = avx._mm256_shuffle_ps::<0xee>(rg_high, ba_high);
        let lanes: [__m256; 4] = [
            avx._mm256_permute2f128_ps::<0x20>(l04, l15),
            avx._mm256_permute2f128_ps::<0x20>(l26, l37),
            avx._mm256_permute2f128_ps::<0x31>(l04, l15),
            avx._mm256_permute2f128_ps::<0x31>(l26, l37),
        ];
        *out = pulp::cast(lanes);
        return;
    }
    let bound = |x: f32| crate::colour::bound(x, 1.0);
    for (k, out) in out.iter_mut().enumerate() {
        *out = [bound(c[0][k]), bound(c[1][k]), bound(c[2][k]), 1.0];
    }
}

/// `sum[k] * scale` as `f32`, bounded by [`colour::bound`](crate::colour::bound)`(_, 1)`
/// (NaN and −0 give +0): a box's mean from its four channels' sums. With
/// AVX2, one multiply, two bounds and one conversion of all four (bounded
/// before the conversion, which then rounds into [0, 1]: the same values;
/// the compiler's version of the loop split the channels in two halves,
/// and the sums before it with them). Inside [`vectorized`]; the loop is
/// the reference, and what [`Isa::PLAIN`] runs: the way for a sum just
/// stored channel by channel (a vector load of it would wait for the
/// stores to leave for the cache, where each channel's load is served from
/// its own store).
#[inline(always)]
pub(crate) fn unit_scaled(isa: Isa, sum: [f64; 4], scale: f64) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let avx = simd.avx;
        let v = avx._mm256_mul_pd(pulp::cast(sum), avx._mm256_set1_pd(scale));
        // `x > 0 ? x : 0`, then `x < 1 ? x : 1`: the instructions' rule
        // for their second operand, as `bound`'s comparisons.
        let v = avx._mm256_max_pd(v, avx._mm256_setzero_pd());
        let v = avx._mm256_min_pd(v, avx._mm256_set1_pd(1.0));
        return pulp::cast(avx._mm256_cvtpd_ps(v));
    }
    let v = |k: usize| crate::colour::bound((sum[k] * scale) as f32, 1.0);
    [v(0), v(1), v(2), v(3)]
}

/// A tile's running sums (see [`RowIntegrals`]) at the corners of four
/// rectangles aligned with its texels, as [`RowIntegrals::rectangles`]
/// combines them: lane `k` from `(x[0][k], y[0][k])` to `(x[1][k],
/// y[1][k])` (the tile's pixel coordinates), its sign `sign[k]`. `table`
/// holds `stride` corners a row, `stride = side + 1`. With AVX2, the
/// corners' cells and indices for the four lanes at once and each corner's
/// four values read as vectors; `None` without it, where the caller's loop
/// is the reference. The same operations in the same order as that loop
/// (and, as it does, a texel whose corners leave the table reads zeros).
///
/// [`RowIntegrals`]: crate::filter::integral::RowIntegrals
/// [`RowIntegrals::rectangles`]: crate::filter::integral::RowIntegrals::rectangles
#[inline(always)]
pub(crate) fn rectangle_sums(
    isa: Isa,
    table: &[[f64; 4]],
    (side, stride): (f64, usize),
    x: &[[f64; 4]; 2],
    y: &[[f64; 4]; 2],
    sign: &[f64; 4],
) -> Option<[[f64; 4]; 4]> {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        return Some(rectangle_sums_avx2(simd, table, (side, stride), x, y, sign));
    }
    let _ = (isa, table, side, stride, x, y, sign);
    None
}

/// [`rectangle_sums`] with AVX2. (Its helpers are functions: closures
/// called more than once were left out of line, without AVX.)
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn rectangle_sums_avx2(
    simd: pulp::x86::V3,
    table: &[[f64; 4]],
    (side, stride): (f64, usize),
    x: &[[f64; 4]; 2],
    y: &[[f64; 4]; 2],
    sign: &[f64; 4],
) -> [[f64; 4]; 4] {
    use std::arch::x86_64::__m256d;
    let avx = simd.avx;
    let last = side - 1.0;
    let ((column0, across0), (column1, across1)) =
        (cell(simd, &x[0], last), cell(simd, &x[1], last));
    let ((row0, down0), (row1, down1)) = (cell(simd, &y[0], last), cell(simd, &y[1], last));
    // (As `u32`, so that the compiler knows an index plus the stride plus 2
    // does not overflow: the tests of `running_sum`'s reads then fold into
    // one. A tile's side is far below 2^32.)
    let stride = stride as u32;
    let corners = [
        corner_index(simd, column0, row0, stride),
        corner_index(simd, column1, row0, stride),
        corner_index(simd, column1, row1, stride),
        corner_index(simd, column0, row1, stride),
    ];
    let mut sums = [[0.0f64; 4]; 4];
    for (k, sum) in sums.iter_mut().enumerate() {
        let s00 = running_sum(simd, table, stride, corners[0][k], across0[k], down0[k]);
        let s10 = running_sum(simd, table, stride, corners[1][k], across1[k], down0[k]);
        let s11 = running_sum(simd, table, stride, corners[2][k], across1[k], down1[k]);
        let s01 = running_sum(simd, table, stride, corners[3][k], across0[k], down1[k]);
        let both: __m256d =
            avx._mm256_add_pd(avx._mm256_sub_pd(s00, s10), avx._mm256_sub_pd(s11, s01));
        *sum = pulp::cast(avx._mm256_mul_pd(avx._mm256_set1_pd(sign[k]), both));
    }
    sums
}

/// `RowIntegrals::cell` of four coordinates: the texel holding each inside
/// the tile (whose last is `last`), and the coordinate across it. (`within`'s
/// comparisons are the instructions' rule for their second operand; `floor`
/// is exact there.)
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn cell(simd: pulp::x86::V3, v: &[f64; 4], last: f64) -> (std::arch::x86_64::__m256d, [f64; 4]) {
    let avx = simd.avx;
    let v = pulp::cast(*v);
    let bounded = avx._mm256_min_pd(
        avx._mm256_max_pd(v, avx._mm256_setzero_pd()),
        avx._mm256_set1_pd(last),
    );
    let whole = avx._mm256_floor_pd(bounded);
    (whole, pulp::cast(avx._mm256_sub_pd(v, whole)))
}

/// The index `row · stride + column` of four texel corners (whole numbers,
/// below 2^32 in any tile: the low bits of themselves plus 2^52).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn corner_index(
    simd: pulp::x86::V3,
    column: std::arch::x86_64::__m256d,
    row: std::arch::x86_64::__m256d,
    stride: u32,
) -> [u32; 4] {
    let avx = simd.avx;
    let two_52 = avx._mm256_set1_pd(TWO_52);
    let at = avx._mm256_add_pd(
        avx._mm256_mul_pd(row, avx._mm256_set1_pd(stride as f64)),
        column,
    );
    let bits = avx._mm256_castpd_si256(avx._mm256_add_pd(at, two_52));
    let at: [u64; 4] = pulp::cast(
        simd.avx2
            ._mm256_sub_epi64(bits, avx._mm256_castpd_si256(two_52)),
    );
    at.map(|at| at as u32)
}

/// `RowIntegrals::running_sum_in` at the texel whose first corner is at
/// `at`: its four corners, bilinear within it.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn running_sum(
    simd: pulp::x86::V3,
    table: &[[f64; 4]],
    stride: u32,
    at: u32,
    across: f64,
    down: f64,
) -> std::arch::x86_64::__m256d {
    // The texel's corners in its row of corners and the next (one test of
    // the bounds for all four).
    let (at, stride) = (at as usize, stride as usize);
    let Some(corners) = table.get(at..at + stride + 2) else {
        return simd.avx._mm256_setzero_pd();
    };
    let load = |k: usize| pulp::cast(corners[k]);
    let upper = along(simd, load(0), load(1), across);
    let lower = along(simd, load(stride), load(stride + 1), across);
    along(simd, upper, lower, down)
}

/// `f0 + t · (f1 − f0)`, the four channels at once.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn along(
    simd: pulp::x86::V3,
    f0: std::arch::x86_64::__m256d,
    f1: std::arch::x86_64::__m256d,
    t: f64,
) -> std::arch::x86_64::__m256d {
    let avx = simd.avx;
    avx._mm256_add_pd(
        f0,
        avx._mm256_mul_pd(avx._mm256_set1_pd(t), avx._mm256_sub_pd(f1, f0)),
    )
}

/// The instructions [`vectorized`] runs with, asked once for many lanes
/// (asked per lane, it costs five instructions each).
#[derive(Clone, Copy)]
pub(crate) struct Isa(#[cfg(target_arch = "x86_64")] Option<pulp::x86::V3>);

impl Isa {
    /// The build's own instructions (the routines' loops), wherever it runs.
    pub(crate) const PLAIN: Isa = Isa(
        #[cfg(target_arch = "x86_64")]
        None,
    );

    /// Whether these are the AVX2 instructions. (A loop under `if
    /// isa.is_wide()` is compiled knowing which they are: it asks no more.)
    #[inline(always)]
    pub(crate) fn is_wide(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        return self.0.is_some();
        #[cfg(not(target_arch = "x86_64"))]
        false
    }
}

/// [`Isa`], inside [`vectorized`].
#[inline(always)]
pub(crate) fn isa() -> Isa {
    Isa(
        #[cfg(target_arch = "x86_64")]
        v3(),
    )
}

/// One decoded RGBA value, as a vector where the build has them.
#[cfg(target_arch = "x86_64")]
type Rgba = std::arch::x86_64::__m128;

/// `lerp(lerp(p, q, fx), lerp(r, t, fx), fy)` of four decoded texels
/// `[p, q, r, t]`, channel by channel, with `lerp` the
/// [`bilinear::lerp`](crate::filter::bilinear::lerp) every bilinear read
/// uses: one lane's bilinear value, all four channels in one vector.
/// Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn bilerp(isa: Isa, [p, q, r, t]: [&[f32; 4]; 4], fx: f32, fy: f32) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let sse = simd.sse;
        let v = |x: &[f32; 4]| -> Rgba { pulp::cast(*x) };
        let (wx, wy) = (sse._mm_set1_ps(fx), sse._mm_set1_ps(fy));
        let lerp =
            |x: Rgba, y: Rgba, w: Rgba| sse._mm_add_ps(x, sse._mm_mul_ps(sse._mm_sub_ps(y, x), w));
        return pulp::cast(lerp(lerp(v(p), v(q), wx), lerp(v(r), v(t), wx), wy));
    }
    use crate::filter::bilinear::lerp;
    std::array::from_fn(|c| lerp(lerp(p[c], q[c], fx), lerp(r[c], t[c], fx), fy))
}

/// [`filter::mix`](crate::filter::mix)`(a, b, w)`, the four channels in one
/// vector. Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn mix(isa: Isa, a: [f32; 4], b: [f32; 4], w: f32) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let sse = simd.sse;
        let (a, b): (Rgba, Rgba) = (pulp::cast(a), pulp::cast(b));
        let w = sse._mm_set1_ps(w);
        return pulp::cast(sse._mm_add_ps(a, sse._mm_mul_ps(sse._mm_sub_ps(b, a), w)));
    }
    crate::filter::mix(a, b, w)
}

/// [`colour::finish`](crate::colour::finish) for linear output: each channel
/// `bound(x, a)`, alpha `a = bound(alpha, 1)`, in one vector. (The
/// compiler makes each channel's bounds scalar: 30 instructions, here 4.)
/// Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn finish_linear(isa: Isa, v: [f32; 4]) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let sse = simd.sse;
        // `x > 0 ? x : 0` (NaN and −0 give +0, as in `opaque_rgba`), then
        // `x < a ? x : a` with `a` alpha's bound (its own bound is `a`).
        let x = sse._mm_max_ps(pulp::cast(v), sse._mm_setzero_ps());
        let alpha = sse._mm_min_ps(simd.avx._mm_permute_ps::<0xff>(x), sse._mm_set1_ps(1.0));
        return pulp::cast(sse._mm_min_ps(x, alpha));
    }
    let a = crate::colour::bound(v[3], 1.0);
    let c = |x: f32| crate::colour::bound(x, a);
    [c(v[0]), c(v[1]), c(v[2]), a]
}

/// [`bilerp`] of eight lanes, lane `k`'s four texels `texels(k)` (`None`
/// where it has none: then the result is `None`): with AVX2, two lanes a
/// vector (one lane a vector, the arithmetic was 9 instructions a lane,
/// here 4.5). Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn bilerp8<'t>(
    isa: Isa,
    texels: impl Fn(usize) -> Option<[&'t [f32; 4]; 4]>,
    fx: &[f32; 8],
    fy: &[f32; 8],
) -> Option<[[f32; 4]; 8]> {
    let mut values = [[0.0f32; 4]; 8];
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        // Lane `k` in the low half, `l` in the high. (A function, not a
        // closure: closures here were left out of line.)
        #[inline(always)]
        fn pair(
            simd: pulp::x86::V3,
            (a, b): ([&[f32; 4]; 4], [&[f32; 4]; 4]),
            (wx, wy): ([f32; 2], [f32; 2]),
        ) -> [[f32; 4]; 2] {
            use std::arch::x86_64::__m256;
            let (sse, avx) = (simd.sse, simd.avx);
            let both = |n: usize| avx._mm256_set_m128(pulp::cast(*b[n]), pulp::cast(*a[n]));
            let weight =
                |w: [f32; 2]| avx._mm256_set_m128(sse._mm_set1_ps(w[1]), sse._mm_set1_ps(w[0]));
            let (wx, wy) = (weight(wx), weight(wy));
            let lerp = |x: __m256, y: __m256, w: __m256| {
                avx._mm256_add_ps(x, avx._mm256_mul_ps(avx._mm256_sub_ps(y, x), w))
            };
            pulp::cast(lerp(
                lerp(both(0), both(1), wx),
                lerp(both(2), both(3), wx),
                wy,
            ))
        }
        for p in 0..4 {
            let (k, l) = (2 * p, 2 * p + 1);
            let texels = (texels(k)?, texels(l)?);
            [values[k], values[l]] = pair(simd, texels, ([fx[k], fx[l]], [fy[k], fy[l]]));
        }
        return Some(values);
    }
    for (k, value) in values.iter_mut().enumerate() {
        *value = bilerp(isa, texels(k)?, fx[k], fy[k]);
    }
    Some(values)
}

/// [`finish_linear`] of eight values, two a vector with AVX2. Inside
/// [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn finish_linear8(isa: Isa, values: &[[f32; 4]; 8]) -> [[f32; 4]; 8] {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        use std::arch::x86_64::__m256;
        let avx = simd.avx;
        let mut out = [[0.0f32; 4]; 8];
        for pair in 0..4 {
            let (k, l) = (2 * pair, 2 * pair + 1);
            let v: __m256 = pulp::cast([values[k], values[l]]);
            // As `finish_linear`, each half.
            let x = avx._mm256_max_ps(v, avx._mm256_setzero_ps());
            let alpha =
                avx._mm256_min_ps(avx._mm256_permute_ps::<0xff>(x), avx._mm256_set1_ps(1.0));
            [out[k], out[l]] = pulp::cast(avx._mm256_min_ps(x, alpha));
        }
        return out;
    }
    values.map(|v| finish_linear(isa, v))
}

/// The level `(lod + bias) as u32` of eight lanes where every lane is
/// `common` and gives the same (each `lod[k] + bias` in `[level, level +
/// 1)`), else `None`. With AVX2, four lanes a comparison (the compiler's
/// vectors of the loop packed each comparison into bytes: 36 instructions
/// a block, here 14). Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn one_level(isa: Isa, lod: &[f64; 8], common: &[bool; 8], bias: f64) -> Option<u32> {
    let level = (lod[0] + bias) as u32;
    let (low, high) = (level as f64, level as f64 + 1.0);
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let all_common = u64::from_ne_bytes(common.map(u8::from)) == 0x0101_0101_0101_0101;
        let every = avx2::lods_within(simd, lod, bias, low, high);
        return (all_common & every).then_some(level);
    }
    let mut same = true;
    for k in 0..8 {
        let l = lod[k] + bias;
        same &= common[k] & (l >= low) & (l < high);
    }
    same.then_some(level)
}

/// Eight point (`N` 1) or bilinear (`N` 2) lookups of one level whose texels
/// all lie in one tile, read from its decoded texels (`side` pixels a side,
/// the first texel `origin`, `scale` texels a unit) and finished for linear
/// output straight into `out`: lane `k`'s [`finish_linear`] of the texel
/// at `floor(x)` (point) or of [`bilerp`] of the 2 x 2 from
/// `floor(x − 0.5)` (bilinear), as [`place_block`], [`bilerp8`] and
/// [`finish_linear8`] give it. Whether it did; where not (a lane outside
/// the tile, or where `floor` is not exact), `out` may hold some lanes and
/// is to be written again. With AVX2, the lanes' texel indices and weights
/// stay in registers from the placing to the store (through
/// [`place_block`]'s arrays and [`bilerp8`]'s values, the same work took
/// twice the instructions). Inside [`vectorized`]; the composition is the
/// reference.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn decoded_finished8<const N: usize>(
    isa: Isa,
    u: &[f64; 8],
    v: &[f64; 8],
    scale: [f64; 2],
    origin: [f64; 2],
    side: usize,
    side_f64: f64,
    decoded: &[[f32; 4]],
    out: &mut [[f32; 4]; 8],
) -> bool {
    let (offset, n) = if N == 1 { (0.0, 1.0) } else { (0.5, 2.0) };
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        let tile = avx2::DecodedTile {
            scale,
            offset,
            origin,
            side,
            side_f64,
            decoded,
        };
        return avx2::decoded_finished8::<N>(simd, u, v, &tile, out);
    }
    let placed = place_block(isa, u, v, scale, offset, origin, side_f64, n);
    if !(placed.exact && placed.inside) {
        return false;
    }
    let mut values = [[0.0f32; 4]; 8];
    if N == 1 {
        for (value, &at) in values.iter_mut().zip(&placed.at) {
            match decoded.get(at / 4) {
                Some(texel) => *value = *texel,
                None => return false,
            }
        }
    } else {
        let rows = |k: usize| decoded_rows(decoded, placed.at[k] / 4, side);
        match bilerp8(isa, rows, &placed.fx, &placed.fy) {
            Some(blended) => values = blended,
            None => return false,
        }
    }
    *out = finish_linear8(isa, &values);
    true
}

/// The 2 x 2 decoded texels from texel `at` of a tile's `decoded` texels
/// (`side` pixels a side, under 2^14): both rows in one slice of `side + 2`
/// texels, one bounds check, which cannot overflow.
#[inline(always)]
pub(crate) fn decoded_rows(decoded: &[[f32; 4]], at: usize, side: usize) -> Option<[&[f32; 4]; 4]> {
    let at = at as u32 as usize;
    let rows = decoded.get(at..at + (side as u32 as usize + 2))?;
    let (top, bottom) = (rows.first_chunk::<2>()?, rows.last_chunk::<2>()?);
    Some([&top[0], &top[1], &bottom[0], &bottom[1]])
}

/// Where eight lanes read `n x n` texels (`n` 1 or 2) of one tile, from
/// texel coordinates `x = u · scale[0] − offset`, `y = v · scale[1] −
/// offset` of its level (see [`place_block`]).
pub(crate) struct Placed {
    /// `x − floor(x)` and `y − floor(y)`, per lane.
    pub fx: [f32; 8],
    pub fy: [f32; 8],
    /// The byte offset in the tile of texel `(floor(x), floor(y))` (RGBA8,
    /// rows of `side` pixels), per lane; meaningless where not `inside`.
    pub at: [usize; 8],
    /// Whether `floor` is exact in every lane (`|x|` and `|y|` below
    /// [`round::EXACT_BELOW`](crate::filter::round::EXACT_BELOW)): else the
    /// other fields mean nothing.
    pub exact: bool,
    /// Whether every lane's texels lie in the tile, whose first pixel is
    /// texel `origin` (integers).
    pub inside: bool,
}

/// [`Placed`] of eight lanes whose centres are `u` and `v` (texture units),
/// for a tile of `side` pixels a side at a level of `scale` texels per unit.
/// With AVX2, four lanes an instruction (the compiler's own vectors of this
/// loop paired each lane's two axes, and shuffled: 21 instructions a lane,
/// here 13). Inside [`vectorized`]; the loop is the reference.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn place_block(
    isa: Isa,
    u: &[f64; 8],
    v: &[f64; 8],
    scale: [f64; 2],
    offset: f64,
    origin: [f64; 2],
    side: f64,
    n: f64,
) -> Placed {
    use crate::filter::round::{EXACT_BELOW, floor};
    let limit = side - (n - 1.0);
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        use std::arch::x86_64::{__m128, __m256d, __m256i, _CMP_GE_OQ, _CMP_LT_OQ};
        let (avx, avx2) = (simd.avx, simd.avx2);
        let set = |x: f64| avx._mm256_set1_pd(x);
        let (off, below, zero, two_52) = (set(offset), set(EXACT_BELOW), set(0.0), set(TWO_52));
        let (lim, width) = (set(limit), set(side));
        let abs = |x: __m256d| avx._mm256_andnot_pd(set(-0.0), x);
        let lt = |a: __m256d, b: __m256d| avx._mm256_cmp_pd::<_CMP_LT_OQ>(a, b);
        let ge = |a: __m256d, b: __m256d| avx._mm256_cmp_pd::<_CMP_GE_OQ>(a, b);
        let and = |a: __m256d, b: __m256d| avx._mm256_and_pd(a, b);
        let (mut fx, mut fy) = ([0.0f32; 8], [0.0f32; 8]);
        let mut at = [0usize; 8];
        let (mut exact, mut inside) = (0xf, 0xf);
        for h in 0..2 {
            let half = |a: &[f64; 8]| -> __m256d {
                pulp::cast([a[4 * h], a[4 * h + 1], a[4 * h + 2], a[4 * h + 3]])
            };
            let x = avx._mm256_sub_pd(avx._mm256_mul_pd(half(u), set(scale[0])), off);
            let y = avx._mm256_sub_pd(avx._mm256_mul_pd(half(v), set(scale[1])), off);
            let (i, j) = (avx._mm256_floor_pd(x), avx._mm256_floor_pd(y));
            exact &= avx._mm256_movemask_pd(and(lt(abs(x), below), lt(abs(y), below)));
            let fx4: __m128 = avx._mm256_cvtpd_ps(avx._mm256_sub_pd(x, i));
            let fy4: __m128 = avx._mm256_cvtpd_ps(avx._mm256_sub_pd(y, j));
            let du = avx._mm256_sub_pd(i, set(origin[0]));
            let dv = avx._mm256_sub_pd(j, set(origin[1]));
            let held = and(
                and(ge(du, zero), lt(du, lim)),
                and(ge(dv, zero), lt(dv, lim)),
            );
            inside &= avx._mm256_movemask_pd(held);
            // `texel_offset`, four at once.
            let texel =
                avx._mm256_add_pd(avx._mm256_add_pd(avx._mm256_mul_pd(dv, width), du), two_52);
            let bits: __m256i = avx._mm256_castpd_si256(texel);
            let low = avx2._mm256_sub_epi64(bits, avx._mm256_set1_epi64x(TWO_52.to_bits() as i64));
            let four: [u64; 4] = pulp::cast(avx2._mm256_slli_epi64::<2>(low));
            let (f, g): ([f32; 4], [f32; 4]) = (pulp::cast(fx4), pulp::cast(fy4));
            for k in 0..4 {
                (fx[4 * h + k], fy[4 * h + k], at[4 * h + k]) = (f[k], g[k], four[k] as usize);
            }
        }
        return Placed {
            fx,
            fy,
            at,
            exact: exact == 0xf,
            inside: inside == 0xf,
        };
    }
    let mut placed = Placed {
        fx: [0.0; 8],
        fy: [0.0; 8],
        at: [0; 8],
        exact: true,
        inside: true,
    };
    for k in 0..8 {
        let (x, y) = (u[k] * scale[0] - offset, v[k] * scale[1] - offset);
        let (i, j) = (floor(x), floor(y));
        placed.exact &= (x.abs() < EXACT_BELOW) & (y.abs() < EXACT_BELOW);
        placed.fx[k] = (x - i) as f32;
        placed.fy[k] = (y - j) as f32;
        let (du, dv) = (i - origin[0], j - origin[1]);
        placed.inside &= (du >= 0.0) & (du < limit) & (dv >= 0.0) & (dv < limit);
        placed.at[k] = texel_offset(dv * side + du);
    }
    placed
}

/// [`footprint::center_lane`](crate::footprint::center_lane) of four
/// quads: their centres moved into `bounds`, the larger squared axis lengths
/// in texels of level 0, and whether each is common. The quads' corners are
/// turned into a vector per corner and axis (8 loads and 16 shuffles, where
/// the compiler's vectors of the loop gathered them value by value), and
/// the lanes' arithmetic is the loop's, in the same order: the same values,
/// bit for bit. Inside [`vectorized`]; the loop is the reference.
#[inline(always)]
pub(crate) fn center_lanes(
    isa: Isa,
    quads: &[crate::footprint::Quad; 4],
    level0_texels: (f64, f64),
    width: f64,
    bounds: [[f64; 2]; 2],
) -> ([f64; 4], [f64; 4], [f64; 4], [bool; 4]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        return avx2::center_lanes(simd, quads, level0_texels, width, bounds);
    }
    let mut out = ([0.0; 4], [0.0; 4], [0.0; 4], [false; 4]);
    for (k, q) in quads.iter().enumerate() {
        (out.0[k], out.1[k], out.2[k], out.3[k]) =
            crate::footprint::center_lane(q, level0_texels, width, bounds);
    }
    out
}

/// [`footprint::area_footprint_lane`](crate::footprint::area_footprint_lane)
/// of four quads: each one's footprint, which holds where it is common (the
/// second value). Their corners turned into vectors as [`center_lanes`]
/// does, and the lanes' arithmetic the loop's, in the same order: the same
/// footprints, bit for bit, where common. Inside [`vectorized`]; the loop is
/// the reference. `max_anisotropy` is an
/// [`anisotropy_cap`](crate::footprint::anisotropy_cap).
#[inline(always)]
pub(crate) fn area_footprint_lanes(
    isa: Isa,
    quads: &[crate::footprint::Quad; 4],
    level0_texels: (f64, f64),
    max_level: u32,
    max_anisotropy: f64,
    width: f64,
) -> ([crate::footprint::Footprint; 4], [bool; 4]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = isa.0 {
        return avx2::area_footprint_lanes(
            simd,
            quads,
            level0_texels,
            max_level,
            max_anisotropy,
            width,
        );
    }
    let lanes = quads.map(|q| {
        crate::footprint::area_footprint_lane(&q, level0_texels, max_level, max_anisotropy, width)
    });
    (lanes.map(|lane| lane.0), lanes.map(|lane| lane.1))
}

/// The AVX2 bodies of kernels above. Functions, not closures: closures
/// here are compiled without the instructions and left out of line.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::TWO_52;
    use crate::footprint::{CENTER_LIMIT, Footprint, MAX_EXTENT, Quad};
    use pulp::x86::V3;
    use std::arch::x86_64::{
        __m128, __m256, __m256d, __m256i, _CMP_EQ_OQ, _CMP_GE_OQ, _CMP_LE_OQ, _CMP_LT_OQ,
        _MM_FROUND_NO_EXC, _MM_FROUND_TO_ZERO,
    };

    /// Corners `2h` and `2h + 1` of the four quads, each axis a vector of
    /// the four lanes: `[u, v]` of the first, then of the second.
    #[inline(always)]
    fn corners(simd: V3, quads: &[Quad; 4], h: usize) -> [[__m256d; 2]; 2] {
        let avx = simd.avx;
        let row = |k: usize| -> __m256d {
            let (p, q) = (quads[k][2 * h], quads[k][2 * h + 1]);
            pulp::cast([p[0], p[1], q[0], q[1]])
        };
        // (u, v of corner 2h, u, v of 2h + 1) of lanes 0 and 2 → corner 2h
        // of both, corner 2h + 1 of both; so of lanes 1 and 3; then their u
        // and v apart. (Halves first: the compiler makes them loads into a
        // half, where of the other order it gathered values one by one.)
        let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
        let first02 = avx._mm256_permute2f128_pd::<0x20>(r0, r2);
        let first13 = avx._mm256_permute2f128_pd::<0x20>(r1, r3);
        let second02 = avx._mm256_permute2f128_pd::<0x31>(r0, r2);
        let second13 = avx._mm256_permute2f128_pd::<0x31>(r1, r3);
        [
            [
                avx._mm256_unpacklo_pd(first02, first13),
                avx._mm256_unpackhi_pd(first02, first13),
            ],
            [
                avx._mm256_unpacklo_pd(second02, second13),
                avx._mm256_unpackhi_pd(second02, second13),
            ],
        ]
    }

    /// `x * x + y * y`.
    #[inline(always)]
    fn squared(simd: V3, x: __m256d, y: __m256d) -> __m256d {
        let avx = simd.avx;
        avx._mm256_add_pd(avx._mm256_mul_pd(x, x), avx._mm256_mul_pd(y, y))
    }

    /// `x.clamp(low, high)` as `footprint::clamp` has it: `x < low ? low :
    /// x`, then `x > high ? high : x`, as the instructions' second operand
    /// where the first is not greater (less), so NaN stays NaN and −0 −0.
    #[inline(always)]
    fn clamp(simd: V3, x: __m256d, [low, high]: [f64; 2]) -> __m256d {
        let avx = simd.avx;
        avx._mm256_min_pd(
            avx._mm256_set1_pd(high),
            avx._mm256_max_pd(avx._mm256_set1_pd(low), x),
        )
    }

    /// What `footprint::lane_axes` computes of four quads, per axis `d` a
    /// vector of the lanes, in the same order: the centre, the two axes in
    /// texture space and in texels of level 0 with their squared lengths,
    /// and where the corners are finite and the axes bounded (as a mask).
    struct Axes {
        center: [__m256d; 2],
        a: [__m256d; 2],
        b: [__m256d; 2],
        at: [__m256d; 2],
        bt: [__m256d; 2],
        la: __m256d,
        lb: __m256d,
        bounded: __m256d,
    }

    #[inline(always)]
    fn lane_axes(
        simd: V3,
        quads: &[Quad; 4],
        (texels_u, texels_v): (f64, f64),
        width: f64,
    ) -> Axes {
        let avx = simd.avx;
        let ([p0, p1], [p2, p3]) = (corners(simd, quads, 0), corners(simd, quads, 1));
        let quarter = avx._mm256_set1_pd(0.25);
        let half_width = avx._mm256_set1_pd(0.5 * width);
        let (mut c, mut a, mut b) = ([quarter; 2], [quarter; 2], [quarter; 2]);
        for d in 0..2 {
            let sum = avx._mm256_add_pd(avx._mm256_add_pd(p0[d], p1[d]), p2[d]);
            c[d] = avx._mm256_mul_pd(quarter, avx._mm256_add_pd(sum, p3[d]));
            let along_a = avx._mm256_add_pd(
                avx._mm256_sub_pd(p1[d], p0[d]),
                avx._mm256_sub_pd(p2[d], p3[d]),
            );
            a[d] = avx._mm256_mul_pd(along_a, half_width);
            let along_b = avx._mm256_add_pd(
                avx._mm256_sub_pd(p3[d], p0[d]),
                avx._mm256_sub_pd(p2[d], p1[d]),
            );
            b[d] = avx._mm256_mul_pd(along_b, half_width);
        }
        let texels = [avx._mm256_set1_pd(texels_u), avx._mm256_set1_pd(texels_v)];
        let at = [
            avx._mm256_mul_pd(a[0], texels[0]),
            avx._mm256_mul_pd(a[1], texels[1]),
        ];
        let bt = [
            avx._mm256_mul_pd(b[0], texels[0]),
            avx._mm256_mul_pd(b[1], texels[1]),
        ];
        let zero = avx._mm256_setzero_pd();
        // `c₀·0 + c₁·0 == 0`: false where a coordinate is NaN or ±∞.
        let finite = avx._mm256_cmp_pd::<_CMP_EQ_OQ>(
            avx._mm256_add_pd(avx._mm256_mul_pd(c[0], zero), avx._mm256_mul_pd(c[1], zero)),
            zero,
        );
        let limit = avx._mm256_set1_pd(MAX_EXTENT * MAX_EXTENT);
        let bounded = avx._mm256_and_pd(
            avx._mm256_cmp_pd::<_CMP_LE_OQ>(squared(simd, a[0], a[1]), limit),
            avx._mm256_cmp_pd::<_CMP_LE_OQ>(squared(simd, b[0], b[1]), limit),
        );
        Axes {
            center: c,
            a,
            b,
            at,
            bt,
            la: squared(simd, at[0], at[1]),
            lb: squared(simd, bt[0], bt[1]),
            bounded: avx._mm256_and_pd(finite, bounded),
        }
    }

    /// Where `x` is in `[f64::MIN_POSITIVE, f64::MAX]` (a mask).
    #[inline(always)]
    fn normal(simd: V3, x: __m256d) -> __m256d {
        let avx = simd.avx;
        avx._mm256_and_pd(
            avx._mm256_cmp_pd::<_CMP_GE_OQ>(x, avx._mm256_set1_pd(f64::MIN_POSITIVE)),
            avx._mm256_cmp_pd::<_CMP_LE_OQ>(x, avx._mm256_set1_pd(f64::MAX)),
        )
    }

    /// Lane by lane, `[u, v]` of vectors of the lanes' `u` and `v` (two
    /// shuffles, where lane by lane takes an extraction a value).
    #[inline(always)]
    fn pairs(simd: V3, [u, v]: [__m256d; 2]) -> [[f64; 2]; 4] {
        let avx = simd.avx;
        // u0 v0 | u2 v2 and u1 v1 | u3 v3.
        let even: [[f64; 2]; 2] = pulp::cast(avx._mm256_unpacklo_pd(u, v));
        let odd: [[f64; 2]; 2] = pulp::cast(avx._mm256_unpackhi_pd(u, v));
        [even[0], odd[0], even[1], odd[1]]
    }

    /// A mask's lanes as bools.
    #[inline(always)]
    fn bools(simd: V3, mask: __m256d) -> [bool; 4] {
        let bits = simd.avx._mm256_movemask_pd(mask) as u32;
        // Bit k of the mask to byte k (shifted by 7k), its lowest bit.
        (bits.wrapping_mul(0x0020_4081) & 0x0101_0101)
            .to_le_bytes()
            .map(|byte| byte != 0)
    }

    #[inline(always)]
    pub(super) fn center_lanes(
        simd: V3,
        quads: &[Quad; 4],
        level0_texels: (f64, f64),
        width: f64,
        bounds: [[f64; 2]; 2],
    ) -> ([f64; 4], [f64; 4], [f64; 4], [bool; 4]) {
        let avx = simd.avx;
        let axes = lane_axes(simd, quads, level0_texels, width);
        // `la >= lb ? la : lb`: the instruction gives its second operand
        // where the first is not greater, NaN included (and the squares are
        // never −0, so equal ones are the same bits).
        let major = avx._mm256_max_pd(axes.la, axes.lb);
        let common = avx._mm256_and_pd(axes.bounded, normal(simd, major));
        (
            pulp::cast(clamp(simd, axes.center[0], bounds[0])),
            pulp::cast(clamp(simd, axes.center[1], bounds[1])),
            pulp::cast(major),
            bools(simd, common),
        )
    }

    /// Whether every `lod[k] + bias` is in `[low, high)` (see
    /// `super::one_level`).
    #[inline(always)]
    pub(super) fn lods_within(simd: V3, lod: &[f64; 8], bias: f64, low: f64, high: f64) -> bool {
        let avx = simd.avx;
        let lod: [__m256d; 2] = pulp::cast(*lod);
        let (low, high, bias) = (
            avx._mm256_set1_pd(low),
            avx._mm256_set1_pd(high),
            avx._mm256_set1_pd(bias),
        );
        let (l0, l1) = (
            avx._mm256_add_pd(lod[0], bias),
            avx._mm256_add_pd(lod[1], bias),
        );
        let (low0, low1) = (
            avx._mm256_cmp_pd::<_CMP_GE_OQ>(l0, low),
            avx._mm256_cmp_pd::<_CMP_GE_OQ>(l1, low),
        );
        let (high0, high1) = (
            avx._mm256_cmp_pd::<_CMP_LT_OQ>(l0, high),
            avx._mm256_cmp_pd::<_CMP_LT_OQ>(l1, high),
        );
        let held = avx._mm256_and_pd(
            avx._mm256_and_pd(low0, high0),
            avx._mm256_and_pd(low1, high1),
        );
        avx._mm256_movemask_pd(held) == 0xf
    }

    /// A tile's decoded texels and where they lie (see
    /// `super::decoded_finished8`).
    pub(super) struct DecodedTile<'d> {
        pub scale: [f64; 2],
        pub offset: f64,
        pub origin: [f64; 2],
        pub side: usize,
        pub side_f64: f64,
        pub decoded: &'d [[f32; 4]],
    }

    /// Four lanes of `super::decoded_finished8` placed, as `place_block`
    /// places them: whether each is held (a mask's bits), their texel
    /// indices (meaningless where not held) and, for `N` 2, the fractions.
    /// (Functions, not closures, here: the closures were left out of line,
    /// without AVX.)
    #[inline(always)]
    fn place_half<const N: usize>(
        simd: V3,
        u: __m256d,
        v: __m256d,
        tile: &DecodedTile<'_>,
        last: Option<f64>,
    ) -> (i32, [u32; 4], [__m128; 2]) {
        use crate::filter::round::EXACT_BELOW;
        let avx = simd.avx;
        let limit = tile.side_f64 - (N as f64 - 1.0);
        let off = avx._mm256_set1_pd(tile.offset);
        let (zero, lim) = (avx._mm256_setzero_pd(), avx._mm256_set1_pd(limit));
        let (below, sign) = (avx._mm256_set1_pd(EXACT_BELOW), avx._mm256_set1_pd(-0.0));
        let x = avx._mm256_sub_pd(avx._mm256_mul_pd(u, avx._mm256_set1_pd(tile.scale[0])), off);
        let y = avx._mm256_sub_pd(avx._mm256_mul_pd(v, avx._mm256_set1_pd(tile.scale[1])), off);
        let (i, j) = (avx._mm256_floor_pd(x), avx._mm256_floor_pd(y));
        let du = avx._mm256_sub_pd(i, avx._mm256_set1_pd(tile.origin[0]));
        let dv = avx._mm256_sub_pd(j, avx._mm256_set1_pd(tile.origin[1]));
        let within = |d: __m256d| {
            avx._mm256_and_pd(
                avx._mm256_cmp_pd::<_CMP_GE_OQ>(d, zero),
                avx._mm256_cmp_pd::<_CMP_LT_OQ>(d, lim),
            )
        };
        let exact = avx._mm256_and_pd(
            avx._mm256_cmp_pd::<_CMP_LT_OQ>(avx._mm256_andnot_pd(sign, x), below),
            avx._mm256_cmp_pd::<_CMP_LT_OQ>(avx._mm256_andnot_pd(sign, y), below),
        );
        // Held, `dv * side + du` is an integer below 2^28, and its texels
        // lie in the decoded ones.
        let width = avx._mm256_set1_pd(tile.side_f64);
        let texel = avx._mm256_add_pd(avx._mm256_mul_pd(dv, width), du);
        let held = avx._mm256_and_pd(avx._mm256_and_pd(within(du), within(dv)), exact);
        let held = match last {
            Some(last) => {
                let read = avx._mm256_cmp_pd::<_CMP_LE_OQ>(texel, avx._mm256_set1_pd(last));
                avx._mm256_and_pd(held, read)
            }
            None => held,
        };
        let index: [u32; 4] = pulp::cast(avx._mm256_cvttpd_epi32(texel));
        let fractions = match N {
            1 => [avx._mm256_castps256_ps128(avx._mm256_setzero_ps()); 2],
            _ => [
                avx._mm256_cvtpd_ps(avx._mm256_sub_pd(x, i)),
                avx._mm256_cvtpd_ps(avx._mm256_sub_pd(y, j)),
            ],
        };
        (avx._mm256_movemask_pd(held), index, fractions)
    }

    /// `finish_linear8`'s arithmetic of two lanes.
    #[inline(always)]
    fn finish_pair(simd: V3, x: __m256) -> __m256 {
        let avx = simd.avx;
        let x = avx._mm256_max_ps(x, avx._mm256_setzero_ps());
        let alpha = avx._mm256_min_ps(avx._mm256_permute_ps::<0xff>(x), avx._mm256_set1_ps(1.0));
        avx._mm256_min_ps(x, alpha)
    }

    /// `bilerp8`'s arithmetic of two lanes, lane `k`'s texels `a` and
    /// fractions the low half of `wx` and `wy`, lane `k + 1`'s `b` and the
    /// high half.
    #[inline(always)]
    fn bilerp_pair(
        simd: V3,
        a: [&[f32; 4]; 4],
        b: [&[f32; 4]; 4],
        wx: __m256,
        wy: __m256,
    ) -> __m256 {
        let avx = simd.avx;
        let both =
            |n: usize| -> __m256 { avx._mm256_set_m128(pulp::cast(*b[n]), pulp::cast(*a[n])) };
        let (p, q, r, t) = (both(0), both(1), both(2), both(3));
        let top = avx._mm256_add_ps(p, avx._mm256_mul_ps(avx._mm256_sub_ps(q, p), wx));
        let bottom = avx._mm256_add_ps(r, avx._mm256_mul_ps(avx._mm256_sub_ps(t, r), wx));
        avx._mm256_add_ps(top, avx._mm256_mul_ps(avx._mm256_sub_ps(bottom, top), wy))
    }

    /// The two rows of two texels from texel `index` of `decoded`, in the
    /// slice of `reach` from it, `index` being at most `last` (= the length
    /// less `reach`).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn held_rows(
        decoded: &[[f32; 4]],
        index: u32,
        last: usize,
        reach: usize,
    ) -> Option<(&[[f32; 4]; 2], &[[f32; 4]; 2])> {
        let at = (index as usize).min(last);
        let texels = &decoded[at..at + reach];
        texels.first_chunk::<2>().zip(texels.last_chunk::<2>())
    }

    /// `super::decoded_finished8`: `place_block`'s arithmetic four lanes a
    /// vector, the texel indices converted in the vector, each pair of
    /// lanes' weights a permutation of the fractions' vector, and
    /// `bilerp8`'s and `finish_linear8`'s arithmetic, in their order.
    #[inline(always)]
    pub(super) fn decoded_finished8<const N: usize>(
        simd: V3,
        u: &[f64; 8],
        v: &[f64; 8],
        tile: &DecodedTile<'_>,
        out: &mut [[f32; 4]; 8],
    ) -> bool {
        let (avx, avx2) = (simd.avx, simd.avx2);
        let (u, v): ([__m256d; 2], [__m256d; 2]) = (pulp::cast(*u), pulp::cast(*v));
        // Bilinear, the texels a lane reads from its index: two rows' 2 in
        // one slice of `side + 2`, and the last index that has them, which
        // the placing holds every lane to.
        let reach = tile.side as u32 as usize + 2;
        let (last, held_to) = if N == 1 {
            (0, None)
        } else {
            let Some(last) = tile.decoded.len().checked_sub(reach) else {
                return false;
            };
            // (As `i64`, one instruction: a slice's length is below 2^63.)
            (last, Some(last as i64 as f64))
        };
        let (good0, index0, f0) = place_half::<N>(simd, u[0], v[0], tile, held_to);
        let (good1, index1, f1) = place_half::<N>(simd, u[1], v[1], tile, held_to);
        if (good0 & good1) != 0xf {
            return false;
        }
        // `min` says so to the compiler: two instructions, where the test of
        // the slice's bounds took four (a point's `get`, two).
        let decoded = tile.decoded;
        let (index, fractions) = ([index0, index1], [f0, f1]);
        let (pairs, _) = out.as_chunks_mut::<2>();
        for (p, pair) in pairs.iter_mut().enumerate() {
            let (h, k) = (p / 2, 2 * (p % 2));
            let (a, b) = (index[h][k], index[h][k + 1]);
            let value = if N == 1 {
                let (Some(a), Some(b)) = (decoded.get(a as usize), decoded.get(b as usize)) else {
                    return false;
                };
                avx._mm256_set_m128(pulp::cast(*b), pulp::cast(*a))
            } else {
                let (Some(([p, q], [r, t])), Some(([p1, q1], [r1, t1]))) = (
                    held_rows(decoded, a, last, reach),
                    held_rows(decoded, b, last, reach),
                ) else {
                    return false;
                };
                // Lane `k`'s weight in the low half, `k + 1`'s in the high.
                let lanes = [k, k, k, k, k + 1, k + 1, k + 1, k + 1].map(|x| x as u32);
                let spread: __m256i = pulp::cast(lanes);
                let [fx, fy] = fractions[h];
                let wx = avx2._mm256_permutevar8x32_ps(avx._mm256_castps128_ps256(fx), spread);
                let wy = avx2._mm256_permutevar8x32_ps(avx._mm256_castps128_ps256(fy), spread);
                bilerp_pair(simd, [p, q, r, t], [p1, q1, r1, t1], wx, wy)
            };
            *pair = pulp::cast(finish_pair(simd, value));
        }
        true
    }

    /// `footprint::area_footprint_lane` of four quads, where each is common
    /// (else of no meaning): the same operations in the same order.
    #[inline(always)]
    pub(super) fn area_footprint_lanes(
        simd: V3,
        quads: &[Quad; 4],
        level0_texels: (f64, f64),
        max_level: u32,
        max_anisotropy: f64,
        width: f64,
    ) -> ([Footprint; 4], [bool; 4]) {
        let (avx, avx2) = (simd.avx, simd.avx2);
        let axes = lane_axes(simd, quads, level0_texels, width);
        let (la, lb) = (axes.la, axes.lb);
        let common = avx._mm256_and_pd(
            axes.bounded,
            avx._mm256_and_pd(normal(simd, la), normal(simd, lb)),
        );
        // `if la >= lb { (a, b) } else { (b, a) }`, NaN taking the second.
        let a_major = avx._mm256_cmp_pd::<_CMP_GE_OQ>(la, lb);
        let pick = |x: __m256d, y: __m256d| avx._mm256_blendv_pd(y, x, a_major);
        let major = [pick(axes.a[0], axes.b[0]), pick(axes.a[1], axes.b[1])];
        let minor = [pick(axes.b[0], axes.a[0]), pick(axes.b[1], axes.a[1])];
        // Where the lanes are common both are normal: `max` is `f64::max`.
        let squared_length = avx._mm256_max_pd(la, lb);
        let length = avx._mm256_sqrt_pd(squared_length);
        let cross = avx._mm256_sub_pd(
            avx._mm256_mul_pd(axes.at[0], axes.bt[1]),
            avx._mm256_mul_pd(axes.at[1], axes.bt[0]),
        );
        let abs = avx._mm256_andnot_pd(avx._mm256_set1_pd(-0.0), cross);
        let extent = avx._mm256_max_pd(
            avx._mm256_div_pd(abs, length),
            avx._mm256_div_pd(length, avx._mm256_set1_pd(max_anisotropy)),
        );
        // The level from the extent's exponent (a positive number's bits
        // shifted), in the low half of each 64-bit lane, the high half 0.
        let biased = avx2._mm256_srli_epi64::<52>(avx._mm256_castpd_si256(extent));
        let level = avx2._mm256_sub_epi32(avx._mm256_set1_epi64x(1023), biased);
        let level = avx2._mm256_min_epi32(
            avx2._mm256_max_epi32(level, avx._mm256_setzero_si256()),
            avx._mm256_set1_epi64x(i64::from(max_level)),
        );
        // `footprint::probes`.
        let texel = avx2._mm256_slli_epi64::<52>(avx2._mm256_sub_epi32(
            avx._mm256_set1_epi64x(1023),
            avx2._mm256_min_epi32(level, avx._mm256_set1_epi64x(1022)),
        ));
        let spacing = avx._mm256_max_pd(extent, avx._mm256_castsi256_pd(texel));
        let cap_ceil = crate::footprint::ceiling_of_cap(max_anisotropy);
        let ratio = avx._mm256_min_pd(
            avx._mm256_div_pd(length, spacing),
            avx._mm256_set1_pd(cap_ceil),
        );
        // The ratio is in (0, 64]: its truncation is `as u32`'s.
        let whole = avx._mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(ratio);
        let below = avx._mm256_cmp_pd::<_CMP_LT_OQ>(
            whole,
            avx._mm256_sub_pd(ratio, avx._mm256_mul_pd(avx._mm256_set1_pd(1e-9), ratio)),
        );
        let one = avx._mm256_set1_pd(1.0);
        let probes =
            avx._mm256_max_pd(avx._mm256_add_pd(whole, avx._mm256_and_pd(below, one)), one);
        // `footprint::lod_of_squared`, whose root is `length`.
        let bits = avx._mm256_castpd_si256(length);
        let exponent = avx._mm256_sub_pd(
            avx._mm256_castsi256_pd(avx2._mm256_or_si256(
                avx2._mm256_srli_epi64::<52>(bits),
                avx._mm256_set1_epi64x(0x4330_0000_0000_0000),
            )),
            avx._mm256_set1_pd(TWO_52),
        );
        let mantissa = avx._mm256_castsi256_pd(avx2._mm256_or_si256(
            avx2._mm256_and_si256(bits, avx._mm256_set1_epi64x((1i64 << 52) - 1)),
            avx._mm256_set1_epi64x(1023 << 52),
        ));
        let log2 = avx._mm256_add_pd(
            avx._mm256_sub_pd(exponent, avx._mm256_set1_pd(1023.0)),
            avx._mm256_sub_pd(mantissa, one),
        );
        let negated = avx._mm256_xor_pd(log2, avx._mm256_set1_pd(-0.0));
        let lod: [f64; 4] = pulp::cast(clamp(simd, negated, [0.0, max_level as f64]));
        let limit = [-CENTER_LIMIT, CENTER_LIMIT];
        // (Written out: through `map`'s closure, out of line, without AVX.)
        let [cu, cv] = axes.center;
        let center = pairs(simd, [clamp(simd, cu, limit), clamp(simd, cv, limit)]);
        let (major, minor) = (pairs(simd, major), pairs(simd, minor));
        let level: [u64; 4] = pulp::cast(level);
        let probes: [i32; 4] = pulp::cast(avx._mm256_cvttpd_epi32(probes));
        let footprints = std::array::from_fn(|k| Footprint {
            center: center[k],
            major: major[k],
            minor: minor[k],
            level: level[k] as u32,
            probes: probes[k] as u32,
            lod: lod[k],
            max_anisotropy,
        });
        (footprints, bools(simd, common))
    }
}

const TWO_52: f64 = (1u64 << 52) as f64;

/// The byte offset of texel `texel` (an integer, of a tile's RGBA8 pixels;
/// below 2^52 where it means anything). An integer below 2^52 is the low
/// bits of itself plus 2^52: no saturating conversion.
#[inline(always)]
pub(crate) fn texel_offset(texel: f64) -> usize {
    ((texel + TWO_52).to_bits().wrapping_sub(TWO_52.to_bits()) as usize).wrapping_mul(4)
}

#[cfg(test)]
thread_local! {
    /// Whether this thread runs [`vectorized`] code as built (SSE2), as a
    /// CPU without AVX2 does.
    pub(crate) static BASELINE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The AVX2 build of `opaque_rgba` is the loop's, bit for bit, for
        /// any floats (NaN, −0 and the infinities among them).
        #[test]
        fn opaque_rgba_is_the_loop(
            c in prop::array::uniform3(prop::array::uniform8(prop::num::f32::ANY)),
            special in prop::collection::vec((0usize..3, 0usize..8, 0usize..6), 0..8),
            baseline in prop::bool::ANY,
        ) {
            let mut c = c;
            for (i, k, s) in special {
                c[i][k] = [f32::NAN, -0.0, 0.0, 1.0, f32::INFINITY, f32::NEG_INFINITY][s];
            }
            let bound = |x: f32| crate::colour::bound(x, 1.0);
            let mut want = [[0.0f32; 4]; 8];
            for (k, want) in want.iter_mut().enumerate() {
                *want = [bound(c[0][k]), bound(c[1][k]), bound(c[2][k]), 1.0];
            }
            BASELINE.set(baseline);
            let mut got = [[f32::NAN; 4]; 8];
            vectorized(|| opaque_rgba(&c, &mut got));
            BASELINE.set(false);
            prop_assert_eq!(got.map(|v| v.map(f32::to_bits)), want.map(|v| v.map(f32::to_bits)));
        }
    }

    proptest! {
        /// The AVX2 build of `unit_scaled` is the loop's, bit for bit, for
        /// any sums and scales (NaN, −0, the infinities, and values that
        /// round to 1 or past it among them).
        #[test]
        fn unit_scaled_is_the_loop(
            sum in prop::array::uniform4(prop::num::f64::ANY),
            special in prop::collection::vec((0usize..4, 0usize..8), 0..4),
            scale in prop_oneof![Just(1.0), prop::num::f64::ANY, 1e-3f64..1e3],
            baseline in prop::bool::ANY,
        ) {
            let mut sum = sum;
            let near_one = [1.0 - f64::EPSILON, 1.0 + f64::EPSILON, 1.0 - 1e-9];
            for (k, s) in special {
                sum[k] = [f64::NAN, -0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY, near_one[0], near_one[1], near_one[2]][s];
            }
            let want = sum.map(|s| crate::colour::bound((s * scale) as f32, 1.0));
            BASELINE.set(baseline);
            let got = vectorized(|| unit_scaled(isa(), sum, scale));
            BASELINE.set(false);
            prop_assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits));
        }
    }

    /// Floats with NaN, −0, 0, 1 and the infinities mixed in.
    fn floats<const N: usize>() -> impl Strategy<Value = [f32; N]> {
        let special = [f32::NAN, -0.0, 0.0, 1.0, f32::INFINITY, f32::NEG_INFINITY];
        let one = prop_oneof![
            prop::num::f32::ANY,
            prop::sample::select(special.to_vec()),
            0.0f32..=1.0,
        ];
        prop::collection::vec(one, N).prop_map(|v| std::array::from_fn(|k| v[k]))
    }

    /// Runs `f` in the AVX2 build and in the loop's; returns both.
    fn both<R>(f: impl Fn(Isa) -> R) -> (R, R) {
        let wide = vectorized(|| f(isa()));
        BASELINE.set(true);
        let plain = vectorized(|| f(isa()));
        BASELINE.set(false);
        (wide, plain)
    }

    proptest! {
        /// `bilerp`, `mix` and `finish_linear` in the AVX2 build are the
        /// loops', bit for bit, for any floats (NaN for NaN).
        #[test]
        fn lane_vectors_are_the_loops(
            texels in floats::<16>(),
            w in floats::<3>(),
        ) {
            let t = |k: usize| -> [f32; 4] { std::array::from_fn(|c| texels[4 * k + c]) };
            let (p, q, r, s) = (t(0), t(1), t(2), t(3));
            // Bits, any NaN as one (which of two NaN operands an instruction
            // returns follows the compiler's operand order, in both builds).
            let bits = |v: [f32; 4]| v.map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() });
            let (a, b) = both(|isa| bits(bilerp(isa, [&p, &q, &r, &s], w[0], w[1])));
            prop_assert_eq!(a, b);
            let (a, b) = both(|isa| bits(mix(isa, p, q, w[2])));
            prop_assert_eq!(a, b);
            let (a, b) = both(|isa| bits(finish_linear(isa, p)));
            prop_assert_eq!(a, b);
            // And the loops are the filters' own arithmetic.
            BASELINE.set(true);
            let lerp = crate::filter::bilinear::lerp;
            let want: [f32; 4] = std::array::from_fn(|c| lerp(lerp(p[c], q[c], w[0]), lerp(r[c], s[c], w[0]), w[1]));
            prop_assert_eq!(bits(vectorized(|| bilerp(isa(), [&p, &q, &r, &s], w[0], w[1]))), bits(want));
            prop_assert_eq!(bits(vectorized(|| finish_linear(isa(), p))), bits(crate::colour::finish(p, crate::colour::Output::Linear)));
            BASELINE.set(false);
        }
    }

    proptest! {
        /// `bilerp8` and `finish_linear8` in the AVX2 build are the loops',
        /// bit for bit (NaN for NaN), lane by lane; `bilerp8` is `None`
        /// when a lane has no texels.
        #[test]
        fn eight_lanes_are_the_loops(
            texels in prop::collection::vec(floats::<16>(), 8),
            fx in floats::<8>(),
            fy in floats::<8>(),
            missing in prop::option::of(0usize..8),
        ) {
            let bits = |v: [[f32; 4]; 8]| v.map(|v| v.map(|x| if x.is_nan() { u32::MAX } else { x.to_bits() }));
            let lane = |k: usize| -> [[f32; 4]; 4] {
                std::array::from_fn(|n| std::array::from_fn(|c| texels[k][4 * n + c]))
            };
            let lanes: Vec<[[f32; 4]; 4]> = (0..8).map(lane).collect();
            let read = |k: usize| (Some(k) != missing).then(|| {
                let [p, q, r, t] = &lanes[k];
                [p, q, r, t]
            });
            let (wide, plain) = both(|isa| bilerp8(isa, read, &fx, &fy).map(bits));
            prop_assert_eq!(wide, plain);
            prop_assert_eq!(wide.is_none(), missing.is_some());
            let values: [[f32; 4]; 8] = std::array::from_fn(|k| lanes[k][k % 4]);
            let (wide, plain) = both(|isa| bits(finish_linear8(isa, &values)));
            prop_assert_eq!(wide, plain);
        }
    }

    /// Values a lane's input may take that are odd to arithmetic: NaN, the
    /// infinities, the zeros, huge, past 2^52, subnormal.
    const SPECIAL: [f64; 11] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -0.0,
        0.0,
        1.0,
        1e300,
        -1e300,
        -3e15,
        5e-324,
        1e-310,
    ];

    /// Texture coordinates of eight lanes for a tile of `side` pixels whose
    /// first is `origin`, read `n x n` texels at a time: all inside it, or
    /// all but one, which lies on either side of one of its borders, or is
    /// NaN, infinite, −0, huge or any float.
    fn coordinates(
        origin: f64,
        side: f64,
        n: f64,
        (scale, offset): (f64, f64),
    ) -> impl Strategy<Value = [f64; 8]> {
        let limit = side - (n - 1.0);
        let to_u = move |texel: f64| (texel + offset) / scale;
        let inside = (origin..origin + limit).prop_map(to_u);
        let edges = vec![-1.0, 0.0, limit - 1.0, limit];
        let border =
            (prop::sample::select(edges), 0.0f64..1.0).prop_map(move |(k, f)| to_u(origin + k + f));
        let odd = prop_oneof![
            4 => border,
            1 => prop::sample::select(SPECIAL.to_vec()),
            1 => prop::num::f64::ANY,
        ];
        (
            prop::array::uniform8(inside),
            0usize..8,
            odd,
            prop::bool::ANY,
        )
            .prop_map(|(mut lanes, k, odd, replace)| {
                if replace {
                    lanes[k] = odd;
                }
                lanes
            })
    }

    type Placement = ([f64; 8], [f64; 8], [f64; 2], f64, [f64; 2], f64, f64);

    fn placements() -> impl Strategy<Value = Placement> {
        let tile = (2u32..300, -700i64..700, -700i64..700);
        (tile, 0.5f64..5000.0, 0.5f64..5000.0, prop::bool::ANY).prop_flat_map(
            |((side, ou, ov), su, sv, bilinear)| {
                let (side, origin) = (side as f64, [ou as f64, ov as f64]);
                let (offset, n) = if bilinear { (0.5, 2.0) } else { (0.0, 1.0) };
                (
                    coordinates(origin[0], side, n, (su, offset)),
                    coordinates(origin[1], side, n, (sv, offset)),
                )
                    .prop_map(move |(u, v)| (u, v, [su, sv], offset, origin, side, n))
            },
        )
    }

    proptest! {
        /// `place_block` in the AVX2 build is the loop's: the same flags;
        /// where `exact`, the same fractions (as numbers: its `floor` may
        /// give −0 where the loop's gives +0, and the bilinear weights are
        /// the same either way); where also `inside`, the same offsets.
        #[test]
        fn place_block_is_the_loop((u, v, scale, offset, origin, side, n) in placements()) {
            let (wide, plain) = both(|isa| place_block(isa, &u, &v, scale, offset, origin, side, n));
            prop_assert_eq!(wide.exact, plain.exact);
            if plain.exact {
                prop_assert_eq!(wide.fx, plain.fx);
                prop_assert_eq!(wide.fy, plain.fy);
                prop_assert_eq!(wide.inside, plain.inside);
                if plain.inside {
                    prop_assert_eq!(wide.at, plain.at);
                }
            }
        }
    }

    /// A tile's decoded texels, made from a seed: each channel in `[0, 1]`,
    /// as `colour::decode` gives them.
    fn decoded_tile(side: usize, seed: u64) -> Vec<[f32; 4]> {
        (0..side * side)
            .map(|k| {
                let mut x = (k as u64 ^ seed).wrapping_mul(0x9e37_79b9_7f4a_7c15);
                std::array::from_fn(|_| {
                    x ^= x >> 29;
                    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
                    (x >> 40) as f32 / (1u64 << 24) as f32
                })
            })
            .collect()
    }

    proptest! {
        /// `decoded_finished8` in the AVX2 build is the composition of
        /// `place_block`, the texels or `bilerp8`, and `finish_linear8` it
        /// is in the loops' build: whether it wrote `out` and, where it did,
        /// the same values, bit for bit, for point and bilinear lookups in
        /// the tile, across its borders and of odd coordinates, also where
        /// fewer texels are given than the tile has.
        #[test]
        fn decoded_finished8_is_the_composition(
            (u, v, scale, _offset, origin, side, n) in placements(),
            seed in prop::num::u64::ANY,
            short_by in prop_oneof![3 => Just(0usize), 1 => 1usize..40],
        ) {
            let decoded = decoded_tile(side as usize, seed);
            // Fewer texels than the tile has: lanes reading past them fail.
            let decoded = &decoded[..decoded.len().saturating_sub(short_by)];
            let run = |isa: Isa| {
                let mut out = [[f32::NAN; 4]; 8];
                let args = (&u, &v, scale, origin, side as usize, side, decoded);
                let done = match n {
                    1.0 => decoded_finished8::<1>(isa, args.0, args.1, args.2, args.3, args.4, args.5, args.6, &mut out),
                    _ => decoded_finished8::<2>(isa, args.0, args.1, args.2, args.3, args.4, args.5, args.6, &mut out),
                };
                (done, out.map(|v| v.map(f32::to_bits)))
            };
            let (wide, plain) = both(run);
            prop_assert_eq!(wide.0, plain.0);
            if plain.0 {
                prop_assert_eq!(wide.1, plain.1);
            }
            // Where it wrote, it wrote what the lanes alone give.
            let placed = place_block(Isa(None), &u, &v, scale, if n == 1.0 { 0.0 } else { 0.5 }, origin, side, n);
            let placed = placed.exact && placed.inside;
            if short_by == 0 {
                prop_assert_eq!(plain.0, placed);
            } else {
                prop_assert!(placed || !plain.0);
            }
        }

        /// `one_level` in the AVX2 build is the loop's, on lods at and
        /// about whole levels, odd values and lanes not common.
        #[test]
        fn one_level_is_the_loop(
            base in 0u32..30,
            offsets in prop::array::uniform8(prop_oneof![
                4 => Just(0.0),
                4 => -0.6f64..1.6,
                1 => prop::sample::select(SPECIAL.to_vec()),
            ]),
            uncommon in prop::option::of(0usize..8),
            bilinear in prop::bool::ANY,
        ) {
            let lod = offsets.map(|o| base as f64 + o);
            let common = std::array::from_fn(|k| Some(k) != uncommon);
            let bias = if bilinear { 0.5 } else { 0.0 };
            let (wide, plain) = both(|isa| one_level(isa, &lod, &common, bias));
            prop_assert_eq!(wide, plain);
            if let Some(level) = plain {
                prop_assert!(uncommon.is_none());
                prop_assert!(lod.iter().all(|&l| (l + bias).floor() == level as f64));
            }
        }
    }

    /// Four quads: parallelograms of any size up to past `MAX_EXTENT`, some
    /// of no area, some with a corner value NaN, infinite, −0, huge or tiny.
    fn quads() -> impl Strategy<Value = [crate::footprint::Quad; 4]> {
        let quad = (
            prop::array::uniform2(-2.0f64..3.0),
            prop::array::uniform4(-1.0f64..1.0),
            prop_oneof![Just(0.0), -12.0f64..3.0],
            (0usize..8, prop::sample::select(SPECIAL.to_vec()), 0u8..4),
        )
            .prop_map(|(c, axes, size, (at, odd, kind))| {
                let s = size.exp2();
                let p = |x: f64, y: f64| {
                    [
                        c[0] + 0.5 * s * (x * axes[0] + y * axes[2]),
                        c[1] + 0.5 * s * (x * axes[1] + y * axes[3]),
                    ]
                };
                let mut q = [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)];
                if kind == 0 {
                    q[at / 2][at % 2] = odd;
                }
                q
            });
        prop::array::uniform4(quad)
    }

    proptest! {
        /// `center_lanes` in the AVX2 build is the loop's, bit for bit (NaN
        /// for NaN), on either bounds and any width and level 0.
        #[test]
        fn center_lanes_are_the_loop(
            quads in quads(),
            texels in prop::array::uniform2(1.0f64..1e7),
            width in prop_oneof![Just(1.0), 0.0f64..4.0],
            clamped in prop::array::uniform2(prop::bool::ANY),
        ) {
            let bounds = clamped.map(|c| if c { [0.0, 1.0] } else { [-1e9, 1e9] });
            let level0 = (texels[0], texels[1]);
            let (wide, plain) = both(|isa| center_lanes(isa, &quads, level0, width, bounds));
            let same = |a: [f64; 4], b: [f64; 4]| {
                (0..4).all(|k| a[k].to_bits() == b[k].to_bits() || (a[k].is_nan() && b[k].is_nan()))
            };
            prop_assert!(same(wide.0, plain.0), "u {:?} vs {:?}", wide.0, plain.0);
            prop_assert!(same(wide.1, plain.1), "v {:?} vs {:?}", wide.1, plain.1);
            prop_assert!(same(wide.2, plain.2), "major {:?} vs {:?}", wide.2, plain.2);
            prop_assert_eq!(wide.3, plain.3);
        }
    }

    proptest! {
        /// `area_footprint_lanes` in the AVX2 build is the loop's: the same
        /// lanes common, and where common the same footprints, bit for bit,
        /// on any level count, cap and width.
        #[test]
        fn area_footprint_lanes_are_the_loop(
            quads in quads(),
            texels in prop::array::uniform2(1.0f64..1e7),
            max_level in 0u32..30,
            cap in prop_oneof![Just(32.0), Just(1.0), 1.0f64..64.0],
            width in prop_oneof![Just(1.0), 0.0f64..4.0],
        ) {
            let level0 = (texels[0], texels[1]);
            let (wide, plain) =
                both(|isa| area_footprint_lanes(isa, &quads, level0, max_level, cap, width));
            prop_assert_eq!(wide.1, plain.1);
            let bits = |f: &crate::footprint::Footprint| {
                let pairs = [f.center, f.major, f.minor].map(|v| v.map(f64::to_bits));
                (pairs, f.level, f.probes, f.lod.to_bits(), f.max_anisotropy.to_bits())
            };
            for k in (0..4).filter(|&k| plain.1[k]) {
                prop_assert_eq!(bits(&wide.0[k]), bits(&plain.0[k]), "lane {}", k);
            }
        }
    }

    /// The reference's flags and offsets, for one lane inside a tile and
    /// one past its last column.
    #[test]
    fn place_block_finds_texels_and_borders() {
        // Level 0 of 1024 texels a unit; a tile of 10 pixels whose first is
        // texel (20, 30); bilinear lookups (offset 0.5, 2 x 2 texels).
        let (scale, origin, side) = ([1024.0; 2], [20.0, 30.0], 10.0);
        let at = |texel: f64| (texel + 0.5 + 0.25) / 1024.0;
        let mut u = [at(20.0); 8];
        let v = [at(31.0); 8];
        u[3] = at(28.0);
        BASELINE.set(true);
        let inside = vectorized(|| place_block(isa(), &u, &v, scale, 0.5, origin, side, 2.0));
        assert!(inside.exact && inside.inside);
        // Row 1 of the tile (10 pixels a side), columns 0 and 8.
        assert_eq!(inside.at[0], 10 * 4);
        assert_eq!(inside.at[3], (10 + 8) * 4);
        assert_eq!(inside.fx[0], 0.25);
        // Texels 29 and 30: the second is past the tile's last column.
        u[3] = at(29.0);
        let past = vectorized(|| place_block(isa(), &u, &v, scale, 0.5, origin, side, 2.0));
        BASELINE.set(false);
        assert!(past.exact && !past.inside);
    }

    /// The wide build is the one taken where the CPU has its instructions
    /// (so the tests that run batches check it there).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_is_used_where_the_cpu_has_it() {
        let v3 = is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
            && is_x86_feature_detected!("bmi1")
            && is_x86_feature_detected!("bmi2")
            && is_x86_feature_detected!("lzcnt");
        assert_eq!(matches!(*ARCH, pulp::Arch::V3(_)), v3);
    }
}
