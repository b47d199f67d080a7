//! `floor` and `ceil` for the per-texel paths, without a libm call: baseline
//! x86-64 has no rounding instruction, and `f64::floor` there is a call of
//! some twenty instructions. Adding 1.5 · 2^52 rounds to the nearest integer;
//! a comparison corrects it to the floor or the ceiling.

/// Magnitudes below which [`floor`] and [`ceil`] are exact (elsewhere they
/// may be wrong or NaN: callers check, or their numbers are small).
pub(crate) const EXACT_BELOW: f64 = (1u64 << 51) as f64;

const ROUND: f64 = 6_755_399_441_055_744.0;

/// `x.floor()` for `|x| < EXACT_BELOW`.
#[inline(always)]
pub(crate) fn floor(x: f64) -> f64 {
    let r = (x + ROUND) - ROUND;
    if r > x { r - 1.0 } else { r }
}

/// `x.ceil()` for `|x| < EXACT_BELOW`.
#[inline(always)]
pub(crate) fn ceil(x: f64) -> f64 {
    let r = (x + ROUND) - ROUND;
    if r < x { r + 1.0 } else { r }
}

/// A whole number `w` with `|w| < EXACT_BELOW` as an integer: the low bits
/// of `w + ROUND`, whose unit there is 1 (where `as i64` also tests for NaN
/// and saturates).
#[inline(always)]
pub(crate) fn small_whole(w: f64) -> i64 {
    ((w + ROUND).to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64)
}

/// `x` rounded to the nearest whole number (ties to even), as a float and
/// as an integer, for `-0.5 ≤ x < 2^32` (a whole number's low bits of
/// `x + ROUND` are the number below 2^32: cheaper than a floor, where
/// either of two neighbours will do).
#[inline(always)]
pub(crate) fn nearest_small(x: f64) -> (f64, u32) {
    let rounded = x + ROUND;
    (rounded - ROUND, rounded.to_bits() as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn floor_and_ceil_are_the_library_s(x in -EXACT_BELOW..EXACT_BELOW, small in -1e3f64..1e3) {
            for v in [x, small, small.trunc(), small.trunc() + 0.5, -small.trunc() - 0.5] {
                prop_assert_eq!(floor(v), v.floor(), "floor {}", v);
                prop_assert_eq!(ceil(v), v.ceil(), "ceil {}", v);
                prop_assert_eq!(small_whole(floor(v)), v.floor() as i64, "whole {}", v);
                prop_assert_eq!(small_whole(ceil(v)), v.ceil() as i64, "whole {}", v);
            }
        }
    }

    proptest! {
        #[test]
        fn nearest_small_is_the_library_s(x in -0.5f64..4_294_967_295.0, small in -0.5f64..300.0) {
            for v in [x, small, small.trunc(), small.trunc() + 0.5] {
                let (whole, index) = nearest_small(v);
                prop_assert_eq!(whole, v.round_ties_even(), "{}", v);
                prop_assert_eq!(index, v.round_ties_even() as u32, "{}", v);
            }
        }
    }

    #[test]
    fn edges_of_the_range() {
        for v in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0 - f64::EPSILON / 2.0,
            EXACT_BELOW - 0.5,
            -EXACT_BELOW + 0.5,
        ] {
            assert_eq!(floor(v), v.floor(), "floor {v}");
            assert_eq!(ceil(v), v.ceil(), "ceil {v}");
            assert_eq!(small_whole(floor(v)), v.floor() as i64, "whole {v}");
        }
    }
}
