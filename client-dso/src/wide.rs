//! The batch's side-by-side loops (footprints, then blocks of lookups) run
//! compiled again for AVX2 and its kin (x86-64-v3, in x86-64 CPUs since
//! 2013) where the CPU has them, as found once at run time: twice the lanes
//! of the SSE2 every x86-64 has, which the library is built for. The code
//! is the same Rust, so the values are the same bit for bit (no fused
//! multiply-add is formed: Rust never contracts `a * b + c`); the tests
//! check both builds against each lookup alone.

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

#[cfg(test)]
thread_local! {
    /// Whether this thread runs [`vectorized`] code as built (SSE2), as a
    /// CPU without AVX2 does.
    pub(crate) static BASELINE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
mod tests {
    use super::*;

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
