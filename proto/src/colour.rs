//! Colour encoding. Tiles hold premultiplied RGBA8 whose colour is
//! sRGB-encoded (premultiplied in the encoded values, as tiny-skia draws
//! them). Filters average in linear light: an average of encoded values is
//! darker than the light it stands for, which shows as dark fringes along
//! every edge of a minified texture. Texels are decoded as they are read; a
//! result is returned linear, or encoded again on request.

/// What a lookup returns. Both are premultiplied by alpha.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Output {
    /// Linear-light colour (what a renderer shades with). The default.
    #[default]
    Linear,
    /// sRGB-encoded colour, as a display or an 8-bit file holds it.
    Encoded,
}

/// The linear value of each 8-bit sRGB code, built at compile time.
pub static DECODE: [f32; 256] = decode_table();

/// Steps of [`DECODE_FINE`] over `[0, 1]`.
const FINE_STEPS: usize = 4096;
/// sRGB → linear at `k / FINE_STEPS`, for unpremultiplied colour (whose
/// ratios fall between the 8-bit codes); read with linear interpolation.
static DECODE_FINE: [f32; FINE_STEPS + 1] = decode_fine_table();

/// sRGB → linear (IEC 61966-2-1), for `e` in `[0, 1]`.
pub fn srgb_to_linear(e: f64) -> f64 {
    if e <= 0.04045 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// linear → sRGB, for `l` in `[0, 1]`.
pub fn linear_to_srgb(l: f64) -> f64 {
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// The nearest 8-bit sRGB code of a linear value (clamped to `[0, 1]`),
/// through a 64 Ki-entry table (one linear step is a twentieth of the
/// darkest code's).
#[inline]
pub fn encode_u8(linear: f32) -> u8 {
    static TABLE: std::sync::OnceLock<Box<[u8]>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        (0..=u16::MAX)
            .map(|k| (linear_to_srgb(k as f64 / u16::MAX as f64) * 255.0).round() as u8)
            .collect()
    });
    let index = (linear.clamp(0.0, 1.0) * u16::MAX as f32 + 0.5) as usize;
    table[index.min(table.len() - 1)]
}

/// A texel as premultiplied linear RGBA in `[0, 1]`.
#[inline]
pub fn decode(p: [u8; 4]) -> [f32; 4] {
    if p[3] == 255 {
        [
            DECODE[p[0] as usize],
            DECODE[p[1] as usize],
            DECODE[p[2] as usize],
            1.0,
        ]
    } else {
        decode_translucent(p)
    }
}

/// Translucent texels (rare in a map; edges of shapes over nothing): the
/// colour is divided by alpha before decoding and multiplied after.
#[cold]
fn decode_translucent(p: [u8; 4]) -> [f32; 4] {
    if p[3] == 0 {
        return [0.0; 4];
    }
    let a = p[3] as f32 / 255.0;
    let scale = FINE_STEPS as f32 / p[3] as f32;
    let c = |v: u8| {
        let x = (v as f32 * scale).min(FINE_STEPS as f32);
        let k = (x as usize).min(FINE_STEPS - 1);
        let t = x - k as f32;
        (DECODE_FINE[k] + (DECODE_FINE[k + 1] - DECODE_FINE[k]) * t) * a
    };
    [c(p[0]), c(p[1]), c(p[2]), a]
}

/// Converts a filtered premultiplied linear value to the requested output;
/// the result is finite, in `[0, 1]`, and no channel exceeds alpha.
#[inline]
pub fn finish(v: [f32; 4], output: Output) -> [f32; 4] {
    let a = bound(v[3], 1.0);
    let mut out = [0.0, 0.0, 0.0, a];
    for k in 0..3 {
        let c = bound(v[k], a);
        out[k] = match output {
            Output::Linear => c,
            Output::Encoded if a > 0.0 => {
                ((linear_to_srgb((c / a) as f64) * a as f64) as f32).clamp(0.0, a)
            }
            Output::Encoded => 0.0,
        };
    }
    out
}

/// `x` in `[0, hi]` (`hi ≥ 0`), with NaN and −0 as +0: two comparisons,
/// which compile to one `max` and one `min` each (no NaN fix-ups: the
/// comparison's outcome for NaN is the answer wanted).
#[inline(always)]
pub fn bound(x: f32, hi: f32) -> f32 {
    let x = if x > 0.0 { x } else { 0.0 };
    if x < hi { x } else { hi }
}

const fn decode_table() -> [f32; 256] {
    let mut table = [0.0f32; 256];
    let mut i = 0;
    while i < 256 {
        table[i] = decode_const(i as f64 / 255.0) as f32;
        i += 1;
    }
    table
}

const fn decode_fine_table() -> [f32; FINE_STEPS + 1] {
    let mut table = [0.0f32; FINE_STEPS + 1];
    let mut i = 0;
    while i <= FINE_STEPS {
        table[i] = decode_const(i as f64 / FINE_STEPS as f64) as f32;
        i += 1;
    }
    table
}

const fn decode_const(e: f64) -> f64 {
    if e <= 0.04045 {
        e / 12.92
    } else {
        pow_2_4((e + 0.055) / 1.055)
    }
}

/// `x^2.4 = x^2 · (x^2)^(1/5)` for `x` in `(0, 1]`; the fifth root by
/// Newton's method from above (monotone for a convex function).
const fn pow_2_4(x: f64) -> f64 {
    let t = x * x;
    let mut y = 1.0f64;
    let mut k = 0;
    // From 1 down to the root of t ≥ 0.0016 (e > 0.04045): under 40 steps.
    while k < 60 {
        let y4 = y * y * y * y;
        y -= (y4 * y - t) / (5.0 * y4);
        k += 1;
    }
    t * y
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn table_matches_the_formula() {
        for (i, &got) in DECODE.iter().enumerate() {
            let want = srgb_to_linear(i as f64 / 255.0);
            assert!((got as f64 - want).abs() <= 1e-7, "{i}: {got} vs {want}");
        }
        assert_eq!((DECODE[0], DECODE[255]), (0.0, 1.0));
    }

    #[test]
    fn translucent_texels_decode_their_unpremultiplied_colour() {
        for a in 1..=255u16 {
            for c in 0..=a {
                let got = decode([c as u8, 0, 0, a as u8]);
                let alpha = a as f64 / 255.0;
                let want = srgb_to_linear(c as f64 / a as f64) * alpha;
                assert!(
                    (got[0] as f64 - want).abs() < 2e-6,
                    "{c}/{a}: {} vs {want}",
                    got[0]
                );
                assert!((got[3] as f64 - alpha).abs() < 1e-7);
            }
        }
    }

    #[test]
    fn every_code_encodes_back_to_itself() {
        for (code, &linear) in DECODE.iter().enumerate() {
            assert_eq!(encode_u8(linear) as usize, code);
        }
        assert_eq!(
            (encode_u8(-1.0), encode_u8(f32::NAN), encode_u8(2.0)),
            (0, 0, 255)
        );
    }

    #[test]
    fn mid_grey_is_dark_in_linear_light() {
        // The reason to decode: code 128 is about a fifth of the light of 255.
        assert!((DECODE[128] - 0.2158).abs() < 1e-3);
    }

    proptest! {
        #[test]
        fn decode_then_encode_returns_the_texel(r in 0u8..=255, g in 0u8..=255, b in 0u8..=255, a in 1u8..=255) {
            let p = [r.min(a), g.min(a), b.min(a), a];
            let lin = decode(p);
            for k in 0..3 {
                prop_assert!(lin[k] >= 0.0 && lin[k] <= lin[3]);
            }
            let back = finish(lin, Output::Encoded);
            for k in 0..4 {
                prop_assert!((back[k] * 255.0 - p[k] as f32).abs() < 0.01, "{:?} -> {:?} -> {:?}", p, lin, back);
            }
        }

        #[test]
        fn bound_is_the_clamp(x in prop::num::f32::ANY, hi in 0.0f32..=1.0) {
            let want = if x.is_nan() { 0.0 } else { x.clamp(0.0, hi) };
            // The same value, and +0 where the clamp keeps −0.
            prop_assert_eq!(bound(x, hi), want);
            prop_assert!(bound(x, hi).is_sign_positive());
        }

        #[test]
        fn finish_bounds_anything(v in prop::array::uniform4(prop::num::f32::ANY), encoded in prop::bool::ANY) {
            let out = finish(v, if encoded { Output::Encoded } else { Output::Linear });
            prop_assert!(out.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)));
            prop_assert!(out[..3].iter().all(|&c| c <= out[3]));
        }
    }
}
