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
