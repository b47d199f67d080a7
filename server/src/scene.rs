//! A texture's drawn geometry in f64 canvas coordinates, with a spatial index,
//! built once per texture so that a tile visits only what touches it.
//!
//! Paths with solid or gradient paint, in groups that only transform or fade
//! them, are kept as geometry: every subpath (ring) in runs of
//! [`RUN_SEGMENTS`] segments with their bounding boxes, so even the single
//! land polygon of a world map costs a tile only the runs near it. Anything
//! else (clip paths, masks, filters, blend modes, patterns, images, a
//! stroke under a skewing transform) is kept as a usvg node and drawn by resvg
//! (see `draw`); those are exact at moderate levels only and are counted.

use rstar::{AABB, RTree, primitives::GeomWithData, primitives::Rectangle};

use crate::geom::Rect;
use crate::source::SourcePaths;

/// Segments per run of a subpath.
pub const RUN_SEGMENTS: usize = 16;

/// An affine map `x' = a·x + c·y + e, y' = b·x + d·y + f` in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub d: f64,
    pub e: f64,
    pub f: f64,
}

impl Affine {
    pub const IDENTITY: Affine = Affine {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: 1.0,
        e: 0.0,
        f: 0.0,
    };

    pub fn of(t: usvg::Transform) -> Affine {
        let f = |v: f32| v as f64;
        Affine {
            a: f(t.sx),
            b: f(t.ky),
            c: f(t.kx),
            d: f(t.sy),
            e: f(t.tx),
            f: f(t.ty),
        }
    }

    pub fn scale_translate(sx: f64, sy: f64, tx: f64, ty: f64) -> Affine {
        Affine {
            a: sx,
            b: 0.0,
            c: 0.0,
            d: sy,
            e: tx,
            f: ty,
        }
    }

    #[inline]
    pub fn apply(&self, x: f64, y: f64) -> [f64; 2] {
        [
            self.a * x + self.c * y + self.e,
            self.b * x + self.d * y + self.f,
        ]
    }

    /// `self ∘ other`: apply `other` first.
    pub fn then_after(&self, other: &Affine) -> Affine {
        Affine {
            a: self.a * other.a + self.c * other.b,
            b: self.b * other.a + self.d * other.b,
            c: self.a * other.c + self.c * other.d,
            d: self.b * other.c + self.d * other.d,
            e: self.a * other.e + self.c * other.f + self.e,
            f: self.b * other.e + self.d * other.f + self.f,
        }
    }

    pub fn to_tiny_skia(self) -> tiny_skia::Transform {
        let f = |v: f64| v as f32;
        tiny_skia::Transform::from_row(
            f(self.a),
            f(self.b),
            f(self.c),
            f(self.d),
            f(self.e),
            f(self.f),
        )
    }

    /// The uniform scale factor, if the map is a similarity (no skew, equal
    /// scales), within a relative `tolerance`.
    pub fn similarity_scale(&self, tolerance: f64) -> Option<f64> {
        let (ux, uy) = (self.a.hypot(self.b), self.c.hypot(self.d));
        let dot = self.a * self.c + self.b * self.d;
        let scale = (ux * uy).sqrt();
        ((ux - uy).abs() <= tolerance * scale && dot.abs() <= tolerance * ux * uy && scale > 0.0)
            .then_some(scale)
    }
}

/// One segment of a subpath, ending at its last point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seg {
    Line([f64; 2]),
    Cubic([f64; 2], [f64; 2], [f64; 2]),
}

impl Seg {
    pub fn end(&self) -> [f64; 2] {
        match *self {
            Seg::Line(p) | Seg::Cubic(_, _, p) => p,
        }
    }
}

/// A run of consecutive segments and the box around them (and their start).
#[derive(Clone, Copy, Debug)]
pub struct Run {
    /// One past the run's last segment.
    pub end: u32,
    pub bbox: Rect,
}

/// One contour, in canvas coordinates.
#[derive(Clone, Debug)]
pub struct Subpath {
    pub start: [f64; 2],
    pub segs: Vec<Seg>,
    pub closed: bool,
    pub runs: Vec<Run>,
    pub bbox: Rect,
    /// Canvas length from the start to the start of each segment, for dashes
    /// (empty unless the stroke is dashed).
    pub lengths: Vec<f64>,
}

impl Subpath {
    fn new(start: [f64; 2], segs: Vec<Seg>, closed: bool, dashed: bool) -> Subpath {
        let mut runs = Vec::with_capacity(segs.len().div_ceil(RUN_SEGMENTS));
        let mut from = start;
        for (i, chunk) in segs.chunks(RUN_SEGMENTS).enumerate() {
            let mut bbox = Rect::EMPTY.including(from);
            for seg in chunk {
                bbox = match *seg {
                    Seg::Line(p) => bbox.including(p),
                    Seg::Cubic(c1, c2, p) => bbox.including(c1).including(c2).including(p),
                };
            }
            from = chunk[chunk.len() - 1].end();
            runs.push(Run {
                end: (i * RUN_SEGMENTS + chunk.len()) as u32,
                bbox,
            });
        }
        let bbox = runs
            .iter()
            .fold(Rect::EMPTY.including(start), |r, run| r.union(run.bbox));
        let lengths = if dashed {
            cumulative_lengths(start, &segs)
        } else {
            Vec::new()
        };
        Subpath {
            start,
            segs,
            closed,
            runs,
            bbox,
            lengths,
        }
    }
}

fn cumulative_lengths(start: [f64; 2], segs: &[Seg]) -> Vec<f64> {
    use kurbo::ParamCurveArclen;
    let mut out = Vec::with_capacity(segs.len() + 1);
    let (mut total, mut from) = (0.0, start);
    let pt = |p: [f64; 2]| kurbo::Point::new(p[0], p[1]);
    for seg in segs {
        out.push(total);
        total += match *seg {
            Seg::Line(p) => (p[0] - from[0]).hypot(p[1] - from[1]),
            Seg::Cubic(c1, c2, p) => {
                kurbo::CubicBez::new(pt(from), pt(c1), pt(c2), pt(p)).arclen(1e-6)
            }
        };
        from = seg.end();
    }
    out.push(total);
    out
}

/// How a shape is painted.
#[derive(Clone, Debug)]
pub struct PaintStyle {
    pub paint: usvg::Paint,
    pub opacity: f32,
}

#[derive(Clone, Debug)]
pub struct StrokeStyle {
    pub paint: PaintStyle,
    /// Canvas units; texels of the level for a non-scaling stroke.
    pub width: f64,
    pub non_scaling: bool,
    pub join: kurbo::Join,
    pub miter_limit: f64,
    pub cap: kurbo::Cap,
    /// Dash lengths and offset, in the same units as `width`.
    pub dash: Option<(Vec<f64>, f64)>,
}

impl StrokeStyle {
    /// How far the stroke reaches from its path, in its own units.
    pub fn reach(&self) -> f64 {
        let joins = if self.join == kurbo::Join::Miter {
            self.miter_limit.max(1.0)
        } else {
            1.0
        };
        self.width * 0.5 * joins.max(std::f64::consts::SQRT_2)
    }
}

#[derive(Clone, Debug)]
pub struct Shape {
    pub subpaths: Vec<Subpath>,
    pub fill: Option<(PaintStyle, tiny_skia::FillRule)>,
    pub stroke: Option<StrokeStyle>,
    pub stroke_first: bool,
    pub anti_alias: bool,
    /// Canvas ← the path's own coordinates (paint servers live there).
    pub transform: Affine,
}

/// A node drawn by resvg.
#[derive(Clone, Debug)]
pub struct Fallback {
    pub node: usvg::Node,
    /// Canvas ← the coordinates of the node's parent.
    pub parent: Affine,
    /// The node's layer box in canvas coordinates (what `resvg::render_node` offsets by).
    pub layer_box: Rect,
}

#[derive(Clone, Debug)]
pub enum Drawing {
    Shape(Shape),
    Fallback(Fallback),
}

/// A drawing, and the group-opacity layer it belongs to.
#[derive(Clone, Debug)]
pub struct Item {
    pub drawing: Drawing,
    pub layer: Option<u32>,
}

/// A group whose opacity applies to its children as a whole.
#[derive(Clone, Copy, Debug)]
pub struct Layer {
    pub opacity: f32,
    pub parent: Option<u32>,
}

type Entry = GeomWithData<Rectangle<[f64; 2]>, (u32, u32)>;

fn entry(b: Rect, data: (u32, u32)) -> Entry {
    Entry::new(Rectangle::from_corners([b.x0, b.y0], [b.x1, b.y1]), data)
}

#[derive(Debug)]
pub struct Scene {
    pub items: Vec<Item>,
    pub layers: Vec<Layer>,
    index: RTree<Entry>,
    /// Widest reach of any non-scaling stroke, in texels.
    pub non_scaling_reach: f64,
    pub fallbacks: usize,
    /// Paths drawn from the file's f64 numbers (the rest from usvg's f32).
    pub precise_paths: usize,
}

impl Scene {
    /// Builds the scene of a parsed tree, with the f64 points of its paths
    /// where `sources` has them.
    pub fn build(tree: &usvg::Tree, sources: &SourcePaths) -> Scene {
        let mut builder = Builder {
            items: Vec::new(),
            layers: Vec::new(),
            sources,
            precise_paths: 0,
        };
        builder.group(tree.root(), Affine::IDENTITY, None);
        let mut entries = Vec::new();
        let mut non_scaling_reach: f64 = 0.0;
        let mut fallbacks = 0;
        for (i, item) in builder.items.iter().enumerate() {
            match &item.drawing {
                Drawing::Shape(shape) => {
                    let reach = match &shape.stroke {
                        Some(s) if s.non_scaling => {
                            non_scaling_reach = non_scaling_reach.max(s.reach());
                            0.0
                        }
                        Some(s) => s.reach(),
                        None => 0.0,
                    };
                    for (j, sub) in shape.subpaths.iter().enumerate() {
                        entries.push(entry(sub.bbox.expanded(reach), (i as u32, j as u32)));
                    }
                }
                Drawing::Fallback(f) => {
                    fallbacks += 1;
                    entries.push(entry(f.layer_box, (i as u32, 0)));
                }
            }
        }
        Scene {
            items: builder.items,
            layers: builder.layers,
            index: RTree::bulk_load(entries),
            non_scaling_reach,
            fallbacks,
            precise_paths: builder.precise_paths,
        }
    }

    /// The (item, subpath) pairs whose boxes meet `rect` (canvas units), in
    /// painter's order.
    pub fn query(&self, rect: Rect) -> Vec<(u32, u32)> {
        let envelope = AABB::from_corners([rect.x0, rect.y0], [rect.x1, rect.y1]);
        let mut hits: Vec<(u32, u32)> = self
            .index
            .locate_in_envelope_intersecting(&envelope)
            .map(|e| e.data)
            .collect();
        hits.sort_unstable();
        hits
    }
}

struct Builder<'a> {
    items: Vec<Item>,
    layers: Vec<Layer>,
    sources: &'a SourcePaths,
    precise_paths: usize,
}

impl Builder<'_> {
    fn group(&mut self, group: &usvg::Group, parent: Affine, layer: Option<u32>) {
        for node in group.children() {
            match node {
                usvg::Node::Group(g) => {
                    let plain = g.clip_path().is_none()
                        && g.mask().is_none()
                        && g.filters().is_empty()
                        && g.blend_mode() == usvg::BlendMode::Normal
                        && !g.isolate();
                    let abs = Affine::of(g.abs_transform());
                    if !plain {
                        self.fallback(node, parent, layer);
                    } else if g.opacity().get() < 1.0 {
                        self.layers.push(Layer {
                            opacity: g.opacity().get(),
                            parent: layer,
                        });
                        let id = (self.layers.len() - 1) as u32;
                        self.group(g, abs, Some(id));
                    } else {
                        self.group(g, abs, layer);
                    }
                }
                usvg::Node::Path(p) => {
                    if !p.is_visible() {
                        continue;
                    }
                    match self.shape(p) {
                        Some(shape) => self.items.push(Item {
                            drawing: Drawing::Shape(shape),
                            layer,
                        }),
                        None => self.fallback(node, parent, layer),
                    }
                }
                // Text is already converted to paths (in the bundled font).
                usvg::Node::Text(text) => {
                    let flat = text.flattened();
                    self.group(flat, Affine::of(flat.abs_transform()), layer)
                }
                usvg::Node::Image(_) => self.fallback(node, parent, layer),
            }
        }
    }

    fn fallback(&mut self, node: &usvg::Node, parent: Affine, layer: Option<u32>) {
        let Some(b) = node.abs_layer_bounding_box() else {
            return;
        };
        let layer_box = Rect {
            x0: b.x() as f64,
            y0: b.y() as f64,
            x1: b.right() as f64,
            y1: b.bottom() as f64,
        };
        self.items.push(Item {
            drawing: Drawing::Fallback(Fallback {
                node: node.clone(),
                parent,
                layer_box,
            }),
            layer,
        });
    }

    /// The path as geometry, or `None` where it needs the fallback.
    fn shape(&mut self, path: &usvg::Path) -> Option<Shape> {
        let source = self.sources.find(path.data());
        let transform = Affine::of(path.abs_transform());
        let paint = |p: &usvg::Paint, opacity: usvg::Opacity| match p {
            usvg::Paint::Pattern(_) => None,
            _ => Some(PaintStyle {
                paint: p.clone(),
                opacity: opacity.get(),
            }),
        };
        // resvg skips fills of paths with an empty box.
        let bounds = path.data().bounds();
        let fill = match path.fill() {
            Some(_) if bounds.width() == 0.0 || bounds.height() == 0.0 => None,
            Some(f) => {
                let rule = match f.rule() {
                    usvg::FillRule::NonZero => tiny_skia::FillRule::Winding,
                    usvg::FillRule::EvenOdd => tiny_skia::FillRule::EvenOdd,
                };
                Some((paint(f.paint(), f.opacity())?, rule))
            }
            None => None,
        };
        let stroke = match path.stroke() {
            Some(s) => {
                let non_scaling = source.is_some_and(|s| s.non_scaling_stroke);
                // A scaling stroke is widened in canvas space: only under a similarity.
                let scale = if non_scaling {
                    1.0
                } else {
                    transform.similarity_scale(1e-4)?
                };
                let width = s.width().get() as f64 * scale;
                Some(StrokeStyle {
                    paint: paint(s.paint(), s.opacity())?,
                    width,
                    non_scaling,
                    join: match s.linejoin() {
                        usvg::LineJoin::Miter | usvg::LineJoin::MiterClip => kurbo::Join::Miter,
                        usvg::LineJoin::Round => kurbo::Join::Round,
                        usvg::LineJoin::Bevel => kurbo::Join::Bevel,
                    },
                    miter_limit: s.miterlimit().get() as f64,
                    cap: match s.linecap() {
                        usvg::LineCap::Butt => kurbo::Cap::Butt,
                        usvg::LineCap::Round => kurbo::Cap::Round,
                        usvg::LineCap::Square => kurbo::Cap::Square,
                    },
                    dash: s.dasharray().map(|d| {
                        (
                            d.iter().map(|&v| v as f64 * scale).collect(),
                            s.dashoffset() as f64 * scale,
                        )
                    }),
                })
            }
            None => None,
        };
        if fill.is_none() && stroke.is_none() {
            return None;
        }
        let dashed = stroke.as_ref().is_some_and(|s| s.dash.is_some());
        if source.is_some() {
            self.precise_paths += 1;
        }
        let subpaths = subpaths(
            path.data(),
            source.map(|s| s.points.as_slice()),
            &transform,
            dashed,
        );
        Some(Shape {
            subpaths,
            fill,
            stroke,
            stroke_first: path.paint_order() == usvg::PaintOrder::StrokeAndFill,
            anti_alias: path.rendering_mode().use_shape_antialiasing(),
            transform,
        })
    }
}

/// The contours of a path in canvas coordinates (curves as cubics), from the
/// f64 `precise` points where given (one per point of `data`), else from `data`.
fn subpaths(
    data: &tiny_skia::Path,
    precise: Option<&[[f64; 2]]>,
    transform: &Affine,
    dashed: bool,
) -> Vec<Subpath> {
    use usvg::tiny_skia_path::PathVerb;
    let points: Vec<[f64; 2]> = match precise {
        Some(points) => points.iter().map(|p| transform.apply(p[0], p[1])).collect(),
        None => data
            .points()
            .iter()
            .map(|p| transform.apply(p.x as f64, p.y as f64))
            .collect(),
    };
    let mut out = Vec::new();
    let mut start = [0.0; 2];
    let mut last = [0.0; 2];
    let mut segs: Vec<Seg> = Vec::new();
    let flush = |start: [f64; 2], segs: &mut Vec<Seg>, closed: bool, out: &mut Vec<Subpath>| {
        if !segs.is_empty() {
            out.push(Subpath::new(start, std::mem::take(segs), closed, dashed));
        }
    };
    let mut next = points.iter().copied();
    // tiny-skia keeps exactly the points its verbs need, and `precise` has as many.
    let mut take = || next.next().unwrap_or_default();
    for verb in data.verbs() {
        match verb {
            PathVerb::Move => {
                flush(start, &mut segs, false, &mut out);
                start = take();
                last = start;
            }
            PathVerb::Line => {
                last = take();
                segs.push(Seg::Line(last));
            }
            PathVerb::Quad => {
                let (c, p) = (take(), take());
                let two_thirds = |a: [f64; 2], b: [f64; 2]| {
                    [
                        a[0] + (b[0] - a[0]) * 2.0 / 3.0,
                        a[1] + (b[1] - a[1]) * 2.0 / 3.0,
                    ]
                };
                segs.push(Seg::Cubic(two_thirds(last, c), two_thirds(p, c), p));
                last = p;
            }
            PathVerb::Cubic => {
                let (c1, c2, p) = (take(), take(), take());
                segs.push(Seg::Cubic(c1, c2, p));
                last = p;
            }
            PathVerb::Close => {
                if last != start {
                    segs.push(Seg::Line(start));
                }
                flush(start, &mut segs, true, &mut out);
                last = start;
            }
        }
    }
    flush(start, &mut segs, false, &mut out);
    out
}
