//! Hard cases: degenerate, huge, far, non-finite and exact-edge footprints
//! through every filter and wrap mode, through the batch path a renderer
//! calls; the optimised filters against naive references; continuity across
//! tile borders; and a million random quads.

use std::cell::{Cell, RefCell};
use std::collections::HashSet;
use std::sync::Arc;

use super::coverage::tests::clipped_area;
use super::tests::{level0, parallelogram, quads_within, world};
use super::*;
use crate::batch;
use crate::cache::{Tile, TileCache};
use crate::client::Texture;
use crate::colour::decode;
use crate::footprint::{self, Quad, quad_from_derivatives};
use crate::source::tests::{Synthetic, hashed_texel};
use proptest::prelude::*;
use vtex_proto::tiling::{Layout, TileKey, WrapMode};

const WRAPS: [WrapMode; 3] = [WrapMode::Periodic, WrapMode::Clamp, WrapMode::Black];
/// Filters a renderer uses per micropolygon (the reference is for measuring).
const FAST: [Filter; 5] = [
    Filter::Point,
    Filter::Bilinear,
    Filter::Trilinear,
    Filter::Box,
    Filter::Gaussian,
];

fn square(c: [f64; 2], side: f64) -> Quad {
    parallelogram(c, [side, 0.0], [0.0, side])
}

/// The checks every result must pass.
fn valid(v: [f32; 4]) -> bool {
    v.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)) && v[..3].iter().all(|&c| c <= v[3])
}

/// A source that counts its tile reads and the distinct tiles read.
struct Counting<'a, S> {
    inner: &'a S,
    reads: Cell<u64>,
    tiles: RefCell<HashSet<(u32, u64, u64)>>,
}

impl<'a, S> Counting<'a, S> {
    fn new(inner: &'a S) -> Self {
        Counting {
            inner,
            reads: Cell::new(0),
            tiles: RefCell::default(),
        }
    }
}

impl<S: TileSource> TileSource for Counting<'_, S> {
    fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> {
        self.reads.set(self.reads.get() + 1);
        self.tiles.borrow_mut().insert((level, x, y));
        self.inner.tile(level, x, y)
    }
}

/// Runs quads through `batch::run` (the path of `vtex_lookup_quads`), the
/// L1 filled from `source`; returns the results and the tiles fetched.
fn through_batch<F: Fn(u32, u64, u64) -> [u8; 4]>(
    source: &Synthetic<F>,
    settings: &Settings,
    quads: &[Quad],
) -> (Vec<[f32; 4]>, batch::Outcome) {
    let texture = Texture::new(7, "synthetic", source.layout);
    let cache = TileCache::new(1 << 30);
    let mut out = vec![[f32::NAN; 4]; quads.len()];
    let outcome = batch::run(&texture, settings, quads, &mut out, &cache, |keys| {
        Ok(keys
            .iter()
            .map(|k: &TileKey| {
                Arc::new(Tile::new(
                    *k,
                    source.layout.tile_side(),
                    bytes::Bytes::copy_from_slice(
                        source
                            .tile(k.level, k.x, k.y)
                            .expect("a tile of the layout"),
                    ),
                ))
            })
            .collect())
    })
    .expect("batch");
    (out, outcome)
}

/// Work limits of one lookup (the cap is at most 64) on 32-texel tiles:
/// the reference reads up to 2048 × 64 samples over at most ~1024 × 1024
/// texels (33² tiles); the others far less.
const MAX_TILES: usize = 34 * 34;
const MAX_READS: u64 = 2048 * 64 + 4;

/// One lookup directly: the result, the distinct tiles read and the reads.
fn measured(
    filter: Filter,
    layout: &Layout,
    quad: &Quad,
    max_anisotropy: f64,
    width: f64,
) -> Option<([f32; 4], usize, u64)> {
    let fp = footprint::footprint_scaled(
        quad,
        level0(layout),
        layout.max_level(),
        max_anisotropy,
        width,
    )?;
    let pyramid = Pyramid::new(*layout);
    let source = Synthetic::new(*layout, hashed_texel);
    let counting = Counting::new(&source);
    let prepared = filter.prepare(&fp, &pyramid);
    let mut levels = Vec::new();
    prepared.touch(&pyramid, &mut |l, _, _| levels.push(l));
    assert!(
        levels.iter().all(|&l| l <= layout.max_level()),
        "{filter:?} reads past the deepest level: {levels:?}"
    );
    let raw = prepared.eval(&pyramid, &counting, &mut Scratch::default());
    let tiles = counting.tiles.borrow().len();
    Some((
        colour::finish(raw, Output::Linear),
        tiles,
        counting.reads.get(),
    ))
}

fn named_cases() -> Vec<(&'static str, Quad)> {
    let below_one = 1.0 - f64::EPSILON / 2.0;
    let mut cases = vec![
        ("zero area", [[0.3, 0.4]; 4]),
        (
            "collinear",
            [[0.1, 0.1], [0.2, 0.2], [0.3, 0.3], [0.4, 0.4]],
        ),
        ("bow-tie", [[0.2, 0.2], [0.3, 0.3], [0.3, 0.2], [0.2, 0.3]]),
        (
            "larger than the texture",
            [[-1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-1.0, 2.0]],
        ),
        (
            "u from -1e6 to 1e6",
            [[-1e6, 0.4], [1e6, 0.4], [1e6, 0.6], [-1e6, 0.6]],
        ),
        (
            "anisotropy 1e6",
            parallelogram([0.5, 0.5], [0.1, 0.0], [0.0, 1e-7]),
        ),
        (
            "anisotropy 1e6, diagonal",
            parallelogram([0.5, 0.5], [0.1, 0.1], [-1e-7, 1e-7]),
        ),
        ("2^-40 wide", square([0.37, 0.61], (-40f64).exp2())),
        ("past the deepest level", square([0.37, 0.61], 1e-300)),
        ("centred at 1e300", square([1e300, -1e300], 0.01)),
    ];
    for (name, u) in [("0", 0.0), ("-0", -0.0), ("1", 1.0), ("below 1", below_one)] {
        for side in [0.0, (-40f64).exp2(), 1.0 / 64.0] {
            cases.push((name, square([u, 0.5], side)));
            cases.push((name, square([0.5, u], side)));
            cases.push((name, square([u, u], side)));
        }
    }
    cases
}

#[test]
fn named_hard_cases_are_finite_premultiplied_and_bounded() {
    for (name, quad) in named_cases() {
        for wu in WRAPS {
            for wv in WRAPS {
                let layout = world([wu, wv]);
                for filter in Filter::ALL {
                    for (cap, width) in [
                        (32.0, 1.0),
                        (1.0, 1.0),
                        (1024.0, 1.0),
                        (32.0, 0.0),
                        (32.0, 8.0),
                    ] {
                        let (value, tiles, reads) = measured(filter, &layout, &quad, cap, width)
                            .unwrap_or_else(|| panic!("{name}: finite quad had no footprint"));
                        let what =
                            format!("{name} {filter:?} {wu:?}/{wv:?} cap {cap} width {width}");
                        assert!(valid(value), "{what}: {value:?}");
                        assert!(tiles <= MAX_TILES, "{what}: {tiles} tiles");
                        assert!(reads <= MAX_READS, "{what}: {reads} reads");
                    }
                }
            }
        }
    }
}

/// The C header's promise: a NaN or infinity anywhere gives (0,0,0,0) and
/// leaves the rest of the batch alone.
#[test]
fn non_finite_inputs_give_transparent_black() {
    let source = Synthetic::new(world([WrapMode::Periodic, WrapMode::Clamp]), |_, _, _| {
        [200, 100, 50, 255]
    });
    let good = square([0.3, 0.3], 0.01);
    let mut quads = vec![good];
    for corner in 0..4 {
        for axis in 0..2 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut q = good;
                q[corner][axis] = bad;
                quads.push(q);
            }
        }
    }
    // Points and derivatives with a non-finite part.
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    for k in 0..6 {
        for &b in &bad {
            let mut v = [0.5, 0.5, 0.01, 0.0, 0.0, 0.01];
            v[k] = b;
            quads.push(quad_from_derivatives(
                [v[0], v[1]],
                [v[2], v[3]],
                [v[4], v[5]],
            ));
        }
    }
    for filter in Filter::ALL {
        let (out, outcome) = through_batch(&source, &Settings::new(filter), &quads);
        assert_eq!(outcome.nonfinite, quads.len() - 1, "{filter:?}");
        assert!(
            valid(out[0]) && out[0][3] == 1.0,
            "{filter:?}: {:?}",
            out[0]
        );
        for (k, v) in out.iter().enumerate().skip(1) {
            assert_eq!(*v, [0.0; 4], "{filter:?}, quad {k}: {:?}", quads[k]);
        }
    }
}

/// u or v exactly 0, -0, 1 and the largest float below 1, in every wrap
/// mode: the texel a zero-size point lookup reads is the naive one.
#[test]
fn exact_edge_coordinates_read_the_right_texel() {
    let below_one = 1.0 - f64::EPSILON / 2.0;
    for wu in WRAPS {
        for wv in WRAPS {
            let layout = world([wu, wv]);
            let source = Synthetic::new(layout, hashed_texel);
            let max = layout.max_level();
            let size = layout.level_size(max);
            for u in [0.0, -0.0, 1.0, below_one] {
                for v in [0.0, -0.0, 1.0, below_one, 0.5] {
                    let (out, _) =
                        through_batch(&source, &Settings::new(Filter::Point), &[[[u, v]; 4]]);
                    let i = Layout::texel_index(u * size.width as f64);
                    let j = Layout::texel_index(v * size.height as f64);
                    let want = decode(source.at(max, i, j));
                    assert_eq!(out[0], want, "u {u} v {v} {wu:?}/{wv:?}");
                }
            }
        }
    }
}

/// Naive point: the wrapped texel under the centre at the nearest level.
fn naive_point<F: Fn(u32, u64, u64) -> [u8; 4]>(
    s: &Synthetic<F>,
    level: u32,
    c: [f64; 2],
) -> [f32; 4] {
    let size = s.layout.level_size(level);
    let (x, y) = (c[0] * size.width as f64, c[1] * size.height as f64);
    decode(s.at(level, x.floor() as i64, y.floor() as i64))
}

/// Naive bilinear: four wrapped texels and their weights.
fn naive_bilinear<F: Fn(u32, u64, u64) -> [u8; 4]>(
    s: &Synthetic<F>,
    level: u32,
    c: [f64; 2],
) -> [f32; 4] {
    let size = s.layout.level_size(level);
    let (x, y) = (
        c[0] * size.width as f64 - 0.5,
        c[1] * size.height as f64 - 0.5,
    );
    let (i, j) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = ((x - i as f64) as f32, (y - j as f64) as f32);
    let t = |di: i64, dj: i64| decode(s.at(level, i + di, j + dj));
    std::array::from_fn(|k| {
        let top = t(0, 0)[k] * (1.0 - fx) + t(1, 0)[k] * fx;
        let bottom = t(0, 1)[k] * (1.0 - fx) + t(1, 1)[k] * fx;
        top * (1.0 - fy) + bottom * fy
    })
}

/// Naive box: every texel the parallelogram touches, weighted by the area of
/// its intersection with it.
fn naive_box<F: Fn(u32, u64, u64) -> [u8; 4]>(s: &Synthetic<F>, fp: &Footprint) -> [f32; 4] {
    let size = s.layout.level_size(fp.level);
    let (w, h) = (size.width as f64, size.height as f64);
    let q = parallelogram(fp.center, fp.major, fp.minor).map(|p| [p[0] * w, p[1] * h]);
    let (x0, x1) = (
        q.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
        q.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = (
        q.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
        q.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max),
    );
    let mut sum = [0.0f64; 4];
    let mut total = 0.0;
    for j in y0.floor() as i64..y1.ceil() as i64 {
        for i in x0.floor() as i64..x1.ceil() as i64 {
            let a = clipped_area(&q, i as f64, j as f64);
            let p = decode(s.at(fp.level, i, j));
            for k in 0..4 {
                sum[k] += a * p[k] as f64;
            }
            total += a;
        }
    }
    sum.map(|v| (v / total) as f32)
}

/// Naive EWA: the same ellipse, every texel of its bounding box weighed.
fn naive_gaussian<F: Fn(u32, u64, u64) -> [u8; 4]>(
    s: &Synthetic<F>,
    e: &gaussian::Ellipse,
) -> [f32; 4] {
    let (level, c, q, r) = e.parts();
    let mut sum = [0.0f64; 4];
    let mut total = 0.0;
    for j in r.y0..r.y1 {
        for i in r.x0..r.x1 {
            let (dx, dy) = (i as f64 + 0.5 - c[0], j as f64 + 0.5 - c[1]);
            let r2 = q[0] * dx * dx + q[1] * dx * dy + q[2] * dy * dy;
            if r2 < 1.0 {
                let w = (-2.0 * r2).exp() - (-2.0f64).exp();
                let p = decode(s.at(level, i, j));
                for k in 0..4 {
                    sum[k] += w * p[k] as f64;
                }
                total += w;
            }
        }
    }
    sum.map(|v| (v / total) as f32)
}

/// [`hashed_texel`] made opaque.
fn opaque_texel(level: u32, i: u64, j: u64) -> [u8; 4] {
    let [r, g, b, _] = hashed_texel(level, i, j);
    [r, g, b, 255]
}

/// [`opaque_texel`], but for about one texel in four, which is
/// [`hashed_texel`].
fn mostly_opaque_texel(level: u32, i: u64, j: u64) -> [u8; 4] {
    let p = hashed_texel(level, i, j);
    if p[0] & 3 == 0 {
        p
    } else {
        opaque_texel(level, i, j)
    }
}

fn moderate_quads() -> impl Strategy<Value = Quad> {
    quads_within(-4.5..-1.0, 0.0..4.0)
}

fn close(a: [f32; 4], b: [f32; 4], tolerance: f32) -> bool {
    (0..4).all(|k| (a[k] - b[k]).abs() <= tolerance)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Each optimised filter against its naive reference, on a texture of
    /// random texels (translucent, opaque, or opaque but for one in four:
    /// the filters take opaque texels a shorter way), in every wrap mode.
    #[test]
    fn filters_match_their_naive_references(
        quad in moderate_quads(),
        wu in 0usize..3,
        wv in 0usize..3,
        opacity in 0usize..3,
    ) {
        let layout = world([WRAPS[wu], WRAPS[wv]]);
        let pyramid = Pyramid::new(layout);
        let texel: fn(u32, u64, u64) -> [u8; 4] = [hashed_texel, opaque_texel, mostly_opaque_texel][opacity];
        let source = Synthetic::new(layout, texel);
        let fp = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
        let mut scratch = Scratch::default();
        let mut got = |f: Filter| f.prepare(&fp, &pyramid).eval(&pyramid, &source, &mut scratch);
        let point = got(Filter::Point);
        prop_assert_eq!(point, naive_point(&source, fp.nearest_level(), fp.center));
        let bilinear = got(Filter::Bilinear);
        let want = naive_bilinear(&source, fp.nearest_level(), fp.center);
        prop_assert!(close(bilinear, want, 1e-5), "bilinear {:?} vs {:?}", bilinear, want);
        let (coarse, fine, t) = fp.level_pair();
        let (a, b) = (naive_bilinear(&source, coarse, fp.center), naive_bilinear(&source, fine, fp.center));
        let want: [f32; 4] = std::array::from_fn(|k| a[k] + (b[k] - a[k]) * t);
        let trilinear = got(Filter::Trilinear);
        prop_assert!(close(trilinear, want, 1e-5), "trilinear {:?} vs {:?}", trilinear, want);
        let boxed = got(Filter::Box);
        let Prepared::Box(at_box_level) = Filter::Box.prepare(&fp, &pyramid) else { unreachable!() };
        let want = naive_box(&source, at_box_level.footprint());
        prop_assert!(close(boxed, want, 1e-4), "box {:?} vs {:?} ({:?})", boxed, want, fp);
        // The same from row integrals, where the quad is summed from them.
        let integrated = Synthetic::integrated(layout, texel);
        let boxed = Filter::Box.prepare(&fp, &pyramid).eval(&pyramid, &integrated, &mut Scratch::default());
        prop_assert!(close(boxed, want, 1e-4), "box from row integrals {:?} vs {:?} ({:?})", boxed, want, fp);
        let Prepared::Gaussian(e) = Filter::Gaussian.prepare(&fp, &pyramid) else { unreachable!() };
        let gaussian = got(Filter::Gaussian);
        let want = naive_gaussian(&source, &e);
        prop_assert!(close(gaussian, want, 1e-5), "gaussian {:?} vs {:?}", gaussian, want);
    }
}

/// A texture periodic in 16 texels at every level (a smooth ripple): the
/// same slide of a lookup across a tile border and inside a tile, at
/// positions that look alike at the level read, sees the same texels, so a
/// seam shows as a larger step across the border. Lookups are a texel of
/// level 5 across (point, bilinear, trilinear and gaussian read level 5; box
/// and reference read level 8), and longer for the anisotropic filters. Also across
/// the periodic u seam (x = 0, a border at every level).
#[test]
fn lookups_slide_across_tile_borders_without_a_step() {
    let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
    let pyramid = Pyramid::new(layout);
    let ripple = |_: u32, i: u64, j: u64| {
        let t = (i % 16) as f64 / 16.0 * std::f64::consts::TAU;
        let s = (j % 16) as f64 / 16.0 * std::f64::consts::TAU;
        let v = (128.0 + 100.0 * t.sin() * (0.6 + 0.4 * s.cos())) as u8;
        [v, 255 - v, 128, 255]
    };
    let source = Synthetic::new(layout, ripple);
    let size = layout.level_size(5);
    let (w, h) = (size.width as f64, size.height as f64);
    let cases = [
        (Filter::Point, 1.0, 48.0),
        (Filter::Bilinear, 1.0, 48.0),
        (Filter::Trilinear, 1.0, 48.0),
        // The box reads level 8 as well.
        (Filter::Box, 1.0, 50.0),
        // Five texels long: 2.5 periods of the ripple at level 8 (a whole
        // number of periods would average to a constant).
        (Filter::Box, 5.0, 50.0),
        (Filter::Gaussian, 1.0, 48.0),
        (Filter::Gaussian, 6.0, 48.0),
        // Level 8: x = 50 at level 5 is texel 400 there, inside a tile.
        (Filter::Reference, 1.0, 50.0),
    ];
    for (filter, stretch, inside_at) in cases {
        let max_step = |x_mid: f64| {
            let mut previous: Option<[f32; 4]> = None;
            let mut step = 0.0f32;
            for k in -64..=64 {
                let x = x_mid + k as f64 / 16.0;
                let c = [x / w, 40.0 / h];
                let quad = parallelogram(c, [stretch / w, 0.0], [0.0, 1.0 / h]);
                let fp =
                    footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
                let v = filter.eval(&fp, &pyramid, &source, &mut Scratch::default());
                if let Some(p) = previous {
                    step = step.max((0..4).map(|k| (v[k] - p[k]).abs()).fold(0.0, f32::max));
                }
                previous = Some(v);
            }
            step
        };
        let inside = max_step(inside_at);
        assert!(inside > 0.0, "{filter:?}: the slide must change the value");
        for border in [64.0, 0.0] {
            let across = max_step(border);
            assert!(
                across <= inside + 1e-5,
                "{filter:?} x{stretch}: step {across} across x = {border} vs {inside} inside a tile"
            );
        }
    }
}

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A coordinate from a mix meant to hit edges: ordinary values, exact
    /// edges, tiny offsets, huge magnitudes and non-finite values.
    fn coordinate(&mut self, near: f64) -> f64 {
        match self.next() % 64 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3..=6 => [0.0, -0.0, 1.0, 1.0 - f64::EPSILON / 2.0][(self.next() % 4) as usize],
            7..=10 => (self.unit() - 0.5) * 10f64.powf(self.unit() * 600.0 - 300.0),
            11..=14 => near + (self.unit() - 0.5) * (-40f64).exp2(),
            15 => f64::from_bits(self.next()),
            _ => near + (self.unit() - 0.5) * 10f64.powf(-6.0 * self.unit()),
        }
    }
}

/// A million random quads (about a third with a non-finite coordinate) through the
/// batch path, every filter a renderer uses, every wrap mode: no panic, no
/// non-finite or out-of-range output, premultiplied; NaN/Inf give zeros.
/// The reference filter runs on every hundredth quad.
#[test]
fn a_million_random_quads_stay_finite() {
    const BATCHES: usize = 1_000_000 / 250;
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let counts: Vec<(usize, usize)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| scope.spawn(move || random_batches((t..BATCHES).step_by(threads))))
            .collect();
        workers
            .into_iter()
            .map(|w| w.join().expect("worker"))
            .collect()
    });
    let checked: usize = counts.iter().map(|c| c.0).sum();
    let nonfinite: usize = counts.iter().map(|c| c.1).sum();
    assert_eq!(checked, 1_000_000);
    // About 1 - (61/64)^8 = 32% have a non-finite coordinate, and each is
    // counted (a check that they occur, not an exact figure).
    assert!(nonfinite > 250_000 && nonfinite < 400_000, "{nonfinite}");
}

/// Batches of 250 random quads; returns (quads checked, non-finite counted).
fn random_batches(batches: impl Iterator<Item = usize>) -> (usize, usize) {
    let mut checked = 0usize;
    let mut nonfinite = 0usize;
    for batch_index in batches {
        let mut rng =
            Rng(0x9E37_79B9_7F4A_7C15 ^ (batch_index as u64).wrapping_mul(0xA24B_AED4_963E_E407));
        let wrap = [WRAPS[batch_index % 3], WRAPS[(batch_index / 3) % 3]];
        let source = Synthetic::new(world(wrap), hashed_texel);
        let quads: Vec<Quad> = (0..250)
            .map(|_| {
                let c = [rng.unit() * 1.4 - 0.2, rng.unit() * 1.4 - 0.2];
                std::array::from_fn(|_| [rng.coordinate(c[0]), rng.coordinate(c[1])])
            })
            .collect();
        let filter = FAST[batch_index % FAST.len()];
        let settings = Settings {
            max_anisotropy: [1.0, 8.0, 32.0, 1e6, f64::NAN][batch_index % 5],
            width: [1.0, 0.0, 3.0, f64::NAN][batch_index % 4],
            output: if batch_index % 2 == 0 {
                Output::Linear
            } else {
                Output::Encoded
            },
            ..Settings::new(filter)
        };
        let (out, outcome) = through_batch(&source, &settings, &quads);
        for (q, v) in quads.iter().zip(&out) {
            let finite = q.iter().flatten().all(|x| x.is_finite());
            assert!(valid(*v), "{filter:?} {q:?}: {v:?}");
            if !finite {
                assert_eq!(*v, [0.0; 4], "{q:?}");
            }
        }
        nonfinite += outcome.nonfinite;
        checked += quads.len();
        assert_eq!(
            outcome.fetched, outcome.tiles,
            "a fresh L1 fetches every tile once"
        );
        if batch_index % 100 == 0 {
            let sample = &quads[..3];
            let (out, _) = through_batch(&source, &Settings::new(Filter::Reference), sample);
            assert!(
                out.iter().all(|v| valid(*v)),
                "reference {sample:?}: {out:?}"
            );
        }
    }
    (checked, nonfinite)
}

/// A lookup's value does not depend on the batch it is in.
#[test]
fn a_lookup_gives_the_same_value_alone_and_in_a_batch() {
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let source = Synthetic::new(world([WrapMode::Periodic, WrapMode::Clamp]), hashed_texel);
    let quads: Vec<Quad> = (0..300)
        .map(|_| {
            let c = [rng.unit(), rng.unit()];
            let size = 10f64.powf(-1.0 - 4.0 * rng.unit());
            let stretch = 10f64.powf(2.0 * rng.unit());
            let angle = rng.unit() * std::f64::consts::TAU;
            let (s, co) = angle.sin_cos();
            parallelogram(
                c,
                [size * stretch * co, size * stretch * s],
                [-size * s, size * co],
            )
        })
        .chain([[[0.2, 0.2], [0.4, 0.4], [0.6, 0.6], [0.8, 0.8]]])
        .collect();
    for filter in Filter::ALL {
        let settings = Settings::new(filter);
        let (together, _) = through_batch(&source, &settings, &quads);
        for (q, v) in quads.iter().zip(&together) {
            let (alone, _) = through_batch(&source, &settings, &[*q]);
            assert_eq!(alone[0], *v, "{filter:?} {q:?}");
        }
    }
}
