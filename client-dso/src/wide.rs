//! The batch's side-by-side loops (footprints, then blocks of lookups) run
//! compiled again for AVX2 and its kin (x86-64-v3, in x86-64 CPUs since
//! 2013) where the CPU has them, as found once at run time: twice the lanes
//! of the SSE2 every x86-64 has, which the library is built for. The code
//! is the same Rust, so the values are the same bit for bit (no fused
//! multiply-add is formed: Rust never contracts `a * b + c`); the tests
//! check both builds against each lookup alone. One routine,
//! [`opaque_rgba`], is written in AVX2 instructions (pulp's safe wrappers)
//! where the compiler's version of its loop was poor; the loop is its
//! fallback and a property test holds the two together.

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
        // +0): the instructions' own rule for their second operand.
        let bound = |x: [f32; 8]| {
            let x: __m256 = pulp::cast(x);
            avx._mm256_min_ps(avx._mm256_max_ps(x, zero), one)
        };
        let (r, g, b) = (bound(c[0]), bound(c[1]), bound(c[2]));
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

/// The instructions [`vectorized`] runs with, asked once for many lanes
/// (asked per lane, it costs five instructions each).
#[derive(Clone, Copy)]
pub(crate) struct Isa(#[cfg(target_arch = "x86_64")] Option<pulp::x86::V3>);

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
