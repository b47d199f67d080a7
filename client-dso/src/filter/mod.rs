//! Filters: from a footprint and a [`TileSource`] to one premultiplied RGBA
//! value. Each filter has two halves that must agree: `touch` lists the tiles
//! it will read (so a batch can fetch them in one request) and `eval` reads
//! them. Adding a filter is one variant here and one module beside this one.
//!
//! Texels are decoded to linear light as they are read (see [`crate::colour`])
//! and every filter averages linear values; [`Prepared::eval`] returns
//! premultiplied linear RGBA, which [`colour::finish`] bounds and converts.
//!
//! Isotropic filters (point, bilinear, trilinear) read the level at which the
//! quad's longer axis spans a texel ([`Footprint::lod`]); `gaussian` reads
//! the level at which its shorter axis, widened to `major / max_anisotropy`,
//! spans one to two texels ([`Footprint::level`]), and covers the major axis
//! with more texels; `box` reads three levels finer (8 to 16 texels across
//! the shorter axis: an area mean from texel means is only exact where the
//! texels are small against the quad); `reference` reads a level at which the
//! exact shorter axis spans 8 to 16 texels. None reads past the texture's
//! deepest level.

pub(crate) mod area;
pub(crate) mod bilinear;
mod coverage;
pub(crate) mod gaussian;
#[cfg(test)]
mod hard_cases;
pub mod integral;
mod point;
mod reference;
pub(crate) mod round;

use crate::colour::{self, Output};
use crate::error::Error;
use crate::footprint::Footprint;
use crate::pyramid::Pyramid;
use crate::source::{self, Plan, Planner, TileSource};
use vtex_proto::tiling::TexelRect;

/// A filter, chosen by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Filter {
    /// The texel under the quad's centre, at the nearest level.
    Point,
    /// Bilinear interpolation at the quad's centre, at the nearest level.
    Bilinear,
    /// Bilinear at the two levels around the footprint's, blended.
    Trilinear,
    /// The mean over the quad's area (texels as constant squares, weighted
    /// by the area covered), at a level where the widened minor axis spans
    /// 8 to 16 texels: from the tiles' row integrals where the L1 has made
    /// them, else over slices along the major axis.
    Box,
    /// An elliptical weighted average (EWA): Gaussian weights over the ellipse
    /// the quad's axes span, plus a quarter-texel reconstruction term.
    Gaussian,
    /// The ground truth: the mean over the exact quad (no anisotropy cap),
    /// supersampled at a level where the shorter axis spans 8 to 16 texels.
    /// Slow by design; for measuring the others.
    Reference,
}

impl Filter {
    pub const ALL: [Filter; 6] = [
        Filter::Point,
        Filter::Bilinear,
        Filter::Trilinear,
        Filter::Box,
        Filter::Gaussian,
        Filter::Reference,
    ];

    /// Parses a filter name (ASCII case ignored). RenderMan's names map onto
    /// the nearest filter here: `disk` (uniform weights) onto `box`,
    /// `radial-bspline` (smooth radial weights) onto `gaussian`. Unknown names
    /// are an error, never a silent default.
    pub fn parse(name: &str) -> Result<Filter, Error> {
        match name.trim().to_ascii_lowercase().as_str() {
            "point" | "closest" | "nearest" => Ok(Filter::Point),
            "bilinear" | "linear" => Ok(Filter::Bilinear),
            "trilinear" | "mipmap" => Ok(Filter::Trilinear),
            "box" | "disk" => Ok(Filter::Box),
            "gaussian" | "ewa" | "radial-bspline" => Ok(Filter::Gaussian),
            "reference" => Ok(Filter::Reference),
            _ => Err(Error::UnknownFilter(name.to_owned())),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Filter::Point => "point",
            Filter::Bilinear => "bilinear",
            Filter::Trilinear => "trilinear",
            Filter::Box => "box",
            Filter::Gaussian => "gaussian",
            Filter::Reference => "reference",
        }
    }

    /// Whether the filter covers the quad's area (and so needs the
    /// anisotropic level and probe count), rather than sampling at its centre.
    pub fn covers_area(self) -> bool {
        matches!(self, Filter::Box | Filter::Gaussian | Filter::Reference)
    }

    /// Everything about one lookup that does not depend on the texels: made
    /// once per lookup, then used to list tiles and to filter.
    pub fn prepare(self, fp: &Footprint, layout: &Pyramid) -> Prepared {
        self.prepare_with(fp, layout, &mut Planner::default())
    }

    /// As [`Filter::prepare`], remembering the last tile planned (for a run
    /// of lookups; see [`Planner`]).
    #[inline]
    pub fn prepare_with(self, fp: &Footprint, layout: &Pyramid, planner: &mut Planner) -> Prepared {
        match self {
            Filter::Point => Prepared::Point(point::prepare(
                fp.center,
                fp.nearest_level(),
                layout,
                planner,
            )),
            Filter::Bilinear => Prepared::Bilinear(bilinear::prepare(
                fp.center,
                fp.nearest_level(),
                layout,
                planner,
            )),
            Filter::Trilinear => {
                let (coarse, fine, weight) = fp.level_pair();
                let coarse = bilinear::prepare(fp.center, coarse, layout, planner);
                let fine = bilinear::prepare(fp.center, fine, layout, planner);
                Prepared::Trilinear(coarse, fine, weight)
            }
            Filter::Box => Prepared::Box(area::Lookup::new(fp, layout, planner)),
            Filter::Gaussian => Prepared::Gaussian(gaussian::ellipse(fp, layout)),
            Filter::Reference => Prepared::Reference(Box::new(reference::Grid::new(fp, layout))),
        }
    }

    /// Calls `f(level, x, y)` for every tile `eval` will read (repeats possible).
    pub fn touch(self, fp: &Footprint, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        self.prepare(fp, layout).touch(layout, f);
    }

    /// The filtered value: premultiplied linear RGBA in `[0, 1]`.
    pub fn eval<S: TileSource + ?Sized>(
        self,
        fp: &Footprint,
        layout: &Pyramid,
        source: &S,
        scratch: &mut Scratch,
    ) -> [f32; 4] {
        colour::finish(
            self.prepare(fp, layout).eval(layout, source, scratch),
            Output::Linear,
        )
    }
}

/// How one lookup call filters: the filter and its per-call options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub filter: Filter,
    /// Multiplies the quad about its centre: above 1 blurs, below 1 sharpens.
    pub width: f64,
    /// Cap on the major/minor ratio; beyond it the minor axis is widened.
    pub max_anisotropy: f64,
    pub output: Output,
}

impl Settings {
    pub fn new(filter: Filter) -> Settings {
        Settings {
            filter,
            width: 1.0,
            max_anisotropy: crate::footprint::DEFAULT_MAX_ANISOTROPY,
            output: Output::Linear,
        }
    }
}

impl From<Filter> for Settings {
    fn from(filter: Filter) -> Settings {
        Settings::new(filter)
    }
}

/// A lookup ready to read (see [`Filter::prepare`]).
#[derive(Clone, Debug)]
pub enum Prepared {
    Point(Taps),
    Bilinear(Taps),
    Trilinear(Taps, Taps, f32),
    Box(area::Lookup),
    Gaussian(gaussian::Ellipse),
    Reference(Box<reference::Grid>),
}

/// Fixed taps on one texel rectangle: its origin, fractional weights and plan.
#[derive(Clone, Copy, Debug)]
pub struct Taps {
    level: u32,
    i: i64,
    j: i64,
    fx: f32,
    fy: f32,
    rect: TexelRect,
    plan: Plan,
}

impl Taps {
    /// The level read and how.
    #[inline]
    pub(crate) fn plan(&self) -> (u32, Plan) {
        (self.level, self.plan)
    }

    fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        match self.plan {
            Plan::One { x, y, .. } => f(self.level, x, y),
            Plan::Scattered => source::touch(layout, self.level, self.rect, f),
        }
    }
}

impl Prepared {
    /// The levels and plans of a lookup's reads, for those that read fixed
    /// rectangles (point, bilinear, trilinear, gaussian).
    #[inline]
    pub(crate) fn reads(&self, layout: &Pyramid) -> [Option<(u32, Plan)>; 2] {
        match self {
            Prepared::Point(t) | Prepared::Bilinear(t) => [Some(t.plan()), None],
            Prepared::Trilinear(coarse, fine, _) => [Some(coarse.plan()), Some(fine.plan())],
            Prepared::Gaussian(e) => {
                // The texels it reads: past a clamped edge, the edge's.
                let (level, rect) = e.reads();
                let rect = layout.texels_read(level, rect).unwrap_or(rect);
                [Some((level, source::plan(layout, level, rect))), None]
            }
            Prepared::Box(b) => [b.reads(), None],
            Prepared::Reference(_) => [None, None],
        }
    }

    /// Calls `f(level, x, y)` for every tile `eval` will read (repeats possible).
    pub fn touch(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        match self {
            Prepared::Point(t) | Prepared::Bilinear(t) => t.touch(layout, f),
            Prepared::Trilinear(coarse, fine, weight) => {
                coarse.touch(layout, f);
                if *weight > 0.0 {
                    fine.touch(layout, f);
                }
            }
            Prepared::Box(b) => b.touch(layout, f),
            Prepared::Gaussian(e) => e.touch(layout, f),
            Prepared::Reference(g) => g.touch(layout, f),
        }
    }

    /// As [`Prepared::touch`], for a reader that makes the row integrals of
    /// the tiles [`Prepared::integrated_tiles`] lists before it calls `eval`
    /// (as the batch does): a box lookup summed from them reads nothing else.
    #[inline]
    pub fn touch_integrating(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        match self {
            Prepared::Box(b) => b.touch_integrating(layout, f),
            _ => self.touch(layout, f),
        }
    }

    /// Calls `f(level, x, y)` for every tile whose row integrals `eval`
    /// would use (box lookups; see [`integral`]), so that a batch can make
    /// them first.
    #[inline]
    pub fn integrated_tiles(&self, layout: &Pyramid, f: &mut impl FnMut(u32, u64, u64)) {
        if let Prepared::Box(b) = self {
            b.integrated_tiles(layout, f);
        }
    }

    /// The filtered value: premultiplied linear RGBA, to be bounded and
    /// converted by [`colour::finish`].
    pub fn eval<S: TileSource + ?Sized>(
        &self,
        layout: &Pyramid,
        source: &S,
        scratch: &mut Scratch,
    ) -> [f32; 4] {
        match self {
            Prepared::Point(t) => point::eval(t, layout, source),
            Prepared::Bilinear(t) => bilinear::eval(t, layout, source),
            Prepared::Trilinear(coarse, fine, weight) => {
                let a = bilinear::eval(coarse, layout, source);
                if *weight <= 0.0 {
                    return a;
                }
                mix(a, bilinear::eval(fine, layout, source), *weight)
            }
            Prepared::Box(b) => b.eval(layout, source, scratch),
            Prepared::Gaussian(e) => e.eval(layout, source),
            Prepared::Reference(g) => g.eval(layout, source),
        }
    }
}

/// Trilinear's blend of its coarse and fine values.
#[inline(always)]
pub(crate) fn mix(a: [f32; 4], b: [f32; 4], weight: f32) -> [f32; 4] {
    std::array::from_fn(|k| a[k] + (b[k] - a[k]) * weight)
}

/// Working memory a filter may reuse between lookups (one per thread).
#[derive(Debug, Default)]
pub struct Scratch {
    coverage: Vec<f64>,
}

/// Texel coordinates at `level` of a texture-space point (or vector).
#[inline]
fn texels(layout: &Pyramid, level: u32, uv: [f64; 2]) -> [f64; 2] {
    let (x, y) = layout.uv_to_texel(level, uv[0], uv[1]);
    [x, y]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::footprint::{self, Quad};
    use crate::pyramid::Pyramid;
    use crate::source::tests::{Synthetic, hashed_texel};
    use proptest::prelude::*;
    use vtex_proto::tiling::{Layout, WrapMode};

    /// A 2:1 texture, 32-texel tiles, 12 levels.
    pub(crate) fn world(wrap: [WrapMode; 2]) -> Layout {
        Layout::new(4096.0, 2048.0, 32, 4, 12, wrap).unwrap()
    }

    pub(crate) fn level0(layout: &Layout) -> (f64, f64) {
        let s = layout.level_size(0);
        (s.width as f64, s.height as f64)
    }

    /// A parallelogram from its centre and two axes.
    pub(crate) fn parallelogram(c: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Quad {
        let p = |s: f64, t: f64| {
            [
                c[0] + 0.5 * (s * a[0] + t * b[0]),
                c[1] + 0.5 * (s * a[1] + t * b[1]),
            ]
        };
        [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)]
    }

    #[test]
    fn names_parse_and_unknown_names_are_errors() {
        for f in Filter::ALL {
            assert_eq!(Filter::parse(f.name()).unwrap(), f);
            assert_eq!(Filter::parse(&f.name().to_uppercase()).unwrap(), f);
        }
        for bad in ["", "gauss", "bilinear2", "b o x"] {
            let err = Filter::parse(bad).unwrap_err();
            assert!(
                matches!(err, Error::UnknownFilter(ref n) if n == bad),
                "{bad}: {err}"
            );
        }
    }

    /// Everything `eval` reads is listed by `touch`: a source holding only
    /// those tiles gives the same answer as one holding every tile.
    fn touch_covers_eval(filter: Filter, layout: Layout, quad: Quad) -> Result<(), TestCaseError> {
        let full = Synthetic::integrated(layout, hashed_texel);
        let Some(fp) = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0)
        else {
            return Ok(());
        };
        let mut keys = std::collections::HashMap::new();
        filter.touch(&fp, &Pyramid::new(layout), &mut |l, x, y| {
            keys.insert((l, x, y), (full.tile(l, x, y), full.integrals(l, x, y)));
        });
        type Held<'a> = (Option<&'a [u8]>, Option<&'a integral::RowIntegrals>);
        struct Only<'a>(std::collections::HashMap<(u32, u64, u64), Held<'a>>);
        impl TileSource for Only<'_> {
            fn tile(&self, level: u32, x: u64, y: u64) -> Option<&[u8]> {
                self.0.get(&(level, x, y)).and_then(|t| t.0)
            }
            fn integrals(&self, level: u32, x: u64, y: u64) -> Option<&integral::RowIntegrals> {
                self.0.get(&(level, x, y)).and_then(|t| t.1)
            }
        }
        let mut scratch = Scratch::default();
        let a = filter.eval(&fp, &Pyramid::new(layout), &full, &mut scratch);
        let b = filter.eval(&fp, &Pyramid::new(layout), &Only(keys), &mut scratch);
        prop_assert_eq!(a, b, "{:?} {:?}", filter, fp);
        prop_assert!(a.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)));
        Ok(())
    }

    fn quads() -> impl Strategy<Value = Quad> {
        quads_within(-9.0..-0.5, 0.0..6.0)
    }

    /// Parallelograms centred in [-0.2, 1.2]², `10^log_size` across the
    /// minor axis and `2^log_aniso` times that along the major, sheared.
    pub(crate) fn quads_within(
        log_size: std::ops::Range<f64>,
        log_aniso: std::ops::Range<f64>,
    ) -> impl Strategy<Value = Quad> {
        (
            -0.2f64..1.2,
            -0.2f64..1.2,
            log_size,
            0.0f64..std::f64::consts::TAU,
            log_aniso,
            -0.9f64..0.9,
        )
            .prop_map(|(u, v, log_size, angle, log_aniso, shear)| {
                let size = 10f64.powf(log_size);
                let major = size * log_aniso.exp2();
                let a = [major * angle.cos(), major * angle.sin()];
                let (s, c) = (angle + std::f64::consts::FRAC_PI_2 + shear).sin_cos();
                parallelogram([u, v], a, [size * c, size * s])
            })
    }

    pub(crate) const WRAPS: [WrapMode; 3] = [WrapMode::Periodic, WrapMode::Clamp, WrapMode::Black];

    /// Finite quads of any size and place: 1e-300 to 1e300 wide, centred up
    /// to 1e300 away, up to 1e6 anisotropic.
    fn extreme_quads() -> impl Strategy<Value = Quad> {
        (
            -300.0f64..300.0,
            -300.0f64..300.0,
            prop::bool::ANY,
            -300.0f64..300.0,
            0.0f64..6.0,
            0.0f64..std::f64::consts::TAU,
        )
            .prop_map(|(log_u, log_v, negative, log_size, log_aniso, angle)| {
                let sign = if negative { -1.0 } else { 1.0 };
                let centre = [sign * 10f64.powf(log_u), 10f64.powf(log_v)];
                let size = 10f64.powf(log_size);
                let major = size * 10f64.powf(log_aniso);
                let a = [major * angle.cos(), major * angle.sin()];
                parallelogram(centre, a, [-size * angle.sin(), size * angle.cos()])
            })
    }

    proptest! {
        #[test]
        fn every_filter_reads_only_what_it_touches(
            quad in quads(), f in 0usize..6, wu in 0usize..3, wv in 0usize..3,
        ) {
            touch_covers_eval(Filter::ALL[f], world([WRAPS[wu], WRAPS[wv]]), quad)?;
        }

        /// Any finite quad gives a finite, premultiplied result in [0,1] and
        /// reads only the tiles it lists.
        #[test]
        fn extreme_quads_stay_finite_and_bounded(
            quad in extreme_quads(), f in 0usize..6, wu in 0usize..3, wv in 0usize..3,
        ) {
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let source = Synthetic::integrated(layout, hashed_texel);
            let fp = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
            let got = Filter::ALL[f].eval(&fp, &Pyramid::new(layout), &source, &mut Scratch::default());
            for c in 0..4 {
                prop_assert!(got[c].is_finite() && (0.0..=1.0).contains(&got[c]), "{:?} {quad:?}: {got:?}", Filter::ALL[f]);
            }
            for c in 0..3 {
                prop_assert!(got[c] <= got[3] + 1e-6, "premultiplied: {got:?}");
            }
            touch_covers_eval(Filter::ALL[f], layout, quad)?;
        }

        /// On a texture of one colour every filter returns that colour, at
        /// every level, over seams and edges (wrap modes that do not bring in
        /// black).
        #[test]
        fn constant_colour_is_returned_exactly(
            quad in quads(), f in 0usize..6, wu in 0usize..2, wv in 0usize..2,
            r in 0u8..=255, g in 0u8..=255, b in 0u8..=255, a in 0u8..=255,
        ) {
            let colour = [r.min(a), g.min(a), b.min(a), a];
            let layout = world([WRAPS[wu], WRAPS[wv]]);
            let source = Synthetic::new(layout, move |_, _, _| colour);
            let fp = footprint::footprint(&quad, level0(&layout), layout.max_level(), 32.0).unwrap();
            let got = Filter::ALL[f].eval(&fp, &Pyramid::new(layout), &source, &mut Scratch::default());
            let want = crate::colour::decode(colour);
            for c in 0..4 {
                prop_assert!((got[c] - want[c]).abs() <= 1e-5, "{:?}: {:?} vs {:?}", Filter::ALL[f], got, want);
            }
        }
    }

    #[test]
    fn point_and_bilinear_read_texel_centres() {
        let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
        let source = Synthetic::new(layout, hashed_texel);
        let mut scratch = Scratch::default();
        let level = 5;
        let size = layout.level_size(level);
        let (side, side_v) = (1.0 / size.width as f64, 1.0 / size.height as f64);
        for (i, j) in [
            (0i64, 0i64),
            (17, 9),
            (size.width as i64 - 1, size.height as i64 - 1),
        ] {
            let c = [
                (i as f64 + 0.5) / size.width as f64,
                (j as f64 + 0.5) / size.height as f64,
            ];
            let quad = parallelogram(c, [side, 0.0], [0.0, side_v]);
            let fp = footprint::footprint(&quad, level0(&layout), 12, 32.0).unwrap();
            assert_eq!(fp.level, level);
            let want = crate::colour::decode(source.at(level, i, j));
            assert_eq!(
                Filter::Point.eval(&fp, &Pyramid::new(layout), &source, &mut scratch),
                want
            );
            let got = Filter::Bilinear.eval(&fp, &Pyramid::new(layout), &source, &mut scratch);
            for k in 0..4 {
                assert!((got[k] - want[k]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn bilinear_interpolates_between_texels() {
        // Level 2 of a 1-D ramp: texel i has value 10·i in red.
        let layout = world([WrapMode::Clamp, WrapMode::Clamp]);
        let source = Synthetic::new(layout, |_, i, _| [(10 * i).min(255) as u8, 0, 0, 255]);
        let size = layout.level_size(2);
        let (side, side_v) = (1.0 / size.width as f64, 1.0 / size.height as f64);
        // A quarter of the way from texel 3's centre to texel 4's: 32.5.
        let u = (3.5 + 0.25) / size.width as f64;
        let quad = parallelogram([u, 0.5], [side, 0.0], [0.0, side_v]);
        let fp = footprint::footprint(&quad, level0(&layout), 12, 32.0).unwrap();
        assert_eq!(fp.level, 2);
        let got =
            Filter::Bilinear.eval(&fp, &Pyramid::new(layout), &source, &mut Scratch::default());
        // Interpolated in linear light.
        let (lo, hi) = (crate::colour::DECODE[30], crate::colour::DECODE[40]);
        assert!((got[0] - (lo + 0.25 * (hi - lo))).abs() < 1e-6, "{got:?}");
    }

    /// Area of the parallelogram's part with `x >= edge` (in texels), by
    /// clipping it against the half-plane.
    fn area_right_of(poly: &[[f64; 2]], edge: f64) -> f64 {
        let mut clipped = Vec::new();
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (pin, qin) = (p[0] >= edge, q[0] >= edge);
            if pin {
                clipped.push(p);
            }
            if pin != qin {
                let t = (edge - p[0]) / (q[0] - p[0]);
                clipped.push([edge, p[1] + t * (q[1] - p[1])]);
            }
        }
        shoelace(&clipped)
    }

    fn shoelace(poly: &[[f64; 2]]) -> f64 {
        let n = poly.len();
        (0..n)
            .map(|k| footprint::cross(poly[k], poly[(k + 1) % n]))
            .sum::<f64>()
            .abs()
            * 0.5
    }

    proptest! {
        /// A vertical edge at u = 1/2 (a texel boundary at every level): the
        /// box filter returns the fraction of the quad's area on the white
        /// side, within 1/255, for any shape and orientation — including
        /// anisotropy beyond the cap, which only changes the level.
        #[test]
        fn box_returns_the_covered_fraction_of_an_edge(
            du in -1.0f64..1.0, v in 0.3f64..0.7, log_size in -5.0f64..-1.2,
            angle in 0.0f64..std::f64::consts::TAU, log_aniso in 0.0f64..8.0, shear in -1.4f64..1.4,
        ) {
            let layout = world([WrapMode::Periodic, WrapMode::Clamp]);
            let half = layout.level_size(0).width / 2;
            let source = Synthetic::new(layout, move |level, i, _| {
                if i >= half << level { [255; 4] } else { [0, 0, 0, 255] }
            });
            // Quads up to 0.4 of the texture across, so only this edge counts.
            let size = 10f64.powf(log_size);
            let major = (size * log_aniso.exp2()).min(0.4);
            let a = [major * angle.cos(), major * angle.sin()];
            let (s, c) = (angle + std::f64::consts::FRAC_PI_2 + shear).sin_cos();
            let b = [size * c, size * s];
            // Centre within the quad's reach of the edge.
            let reach = 0.5 * (a[0].abs() + b[0].abs());
            let quad = parallelogram([0.5 + du * reach, v], a, b);
            let (w, h) = level0(&layout);
            let in_texels: Vec<[f64; 2]> = quad.iter().map(|p| [p[0] * w, p[1] * h]).collect();
            let want = area_right_of(&in_texels, 0.5 * w) / shoelace(&in_texels);
            let fp = footprint::footprint(&quad, (w, h), layout.max_level(), 32.0).unwrap();
            let got = Filter::Box.eval(&fp, &Pyramid::new(layout), &source, &mut Scratch::default());
            prop_assert!((got[0] as f64 - want).abs() <= 1.0 / 255.0, "got {} want {} ({:?})", got[0], want, fp);
            prop_assert!((got[3] - 1.0).abs() < 1e-5);
        }
    }
}
