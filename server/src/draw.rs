//! Draws the part of a [`Scene`] that touches a window of level texels.
//!
//! Geometry goes through [`Clipper`] in f64: clipped to the window, moved to
//! window-local coordinates and rounded to what f32 holds exactly, so tiny-skia
//! never receives a large coordinate and adjacent tiles agree. Strokes are
//! outlined by kurbo in f64 from the pieces of the path near the window (their
//! cut ends lie beyond the stroke's reach from it); dash phases come from the
//! exact length of the path up to each piece.

use kurbo::{BezPath, PathEl, Point};
use tiny_skia::{Paint, PixmapMut, Transform};

use crate::geom::{Clipper, Rect, clip_segment};
use crate::scene::{Affine, Drawing, PaintStyle, Scene, Seg, Shape, StrokeStyle, Subpath};

/// Curves are flattened to within this many texels.
const TOLERANCE: f64 = 1.0 / 32.0;
/// Polylines are thinned to points this many texels apart (at low levels a
/// texel holds many points of a detailed map).
const SIMPLIFY: f64 = 1.0 / 16.0;

fn distance_squared(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Level texels per canvas unit, on each axis.
#[derive(Clone, Copy, Debug)]
pub struct LevelScale {
    pub sx: f64,
    pub sy: f64,
    /// The whole level is drawn in this one window, so no other window has
    /// to agree with it texel for texel.
    pub single_window: bool,
}

impl LevelScale {
    fn uniform(&self) -> f64 {
        (self.sx * self.sy).sqrt()
    }
    /// A rectangle of level texels in canvas units.
    fn to_canvas(self, r: Rect) -> Rect {
        Rect {
            x0: r.x0 / self.sx,
            y0: r.y0 / self.sy,
            x1: r.x1 / self.sx,
            y1: r.y1 / self.sy,
        }
    }
    fn texel(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0] * self.sx, p[1] * self.sy]
    }
}

/// What drawing a window took, for the daemon's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DrawStats {
    pub items: usize,
    pub fallbacks: usize,
}

/// Draws everything of `scene` meeting `window` (level texels, sides on the
/// geometry grid) onto `pixmap`, whose pixel (0, 0) is the window's corner.
pub fn draw_window(
    scene: &Scene,
    scale: LevelScale,
    window: Rect,
    pixmap: &mut PixmapMut,
) -> DrawStats {
    let mut stats = DrawStats::default();
    let reach = scene.non_scaling_reach;
    let query = scale.to_canvas(window.expanded(reach));
    let hits = scene.query(query);
    let mut layers = LayerStack::default();
    let mut i = 0;
    while i < hits.len() {
        let item_index = hits[i].0;
        let mut j = i;
        while j < hits.len() && hits[j].0 == item_index {
            j += 1;
        }
        let item = &scene.items[item_index as usize];
        layers.enter(scene, item.layer, pixmap);
        let subs = &hits[i..j];
        match layers.open.last_mut() {
            Some((_, layer)) => draw_item(
                &item.drawing,
                subs,
                scale,
                window,
                &mut layer.as_mut(),
                &mut stats,
            ),
            None => draw_item(&item.drawing, subs, scale, window, pixmap, &mut stats),
        }
        stats.items += 1;
        i = j;
    }
    layers.enter(scene, None, pixmap);
    stats
}

fn draw_item(
    drawing: &Drawing,
    hits: &[(u32, u32)],
    scale: LevelScale,
    window: Rect,
    target: &mut PixmapMut,
    stats: &mut DrawStats,
) {
    match drawing {
        Drawing::Shape(shape) => {
            let subs: Vec<&Subpath> = hits
                .iter()
                .map(|&(_, s)| &shape.subpaths[s as usize])
                .collect();
            draw_shape(shape, &subs, scale, window, target);
        }
        Drawing::Fallback(f) => {
            stats.fallbacks += 1;
            // resvg offsets the node by its layer box; undo that here.
            let to_window = Affine::scale_translate(scale.sx, scale.sy, -window.x0, -window.y0);
            let transform = to_window
                .then_after(&f.parent)
                .then_after(&Affine::scale_translate(
                    1.0,
                    1.0,
                    f.layer_box.x0,
                    f.layer_box.y0,
                ));
            resvg::render_node(&f.node, transform.to_tiny_skia(), target);
        }
    }
}

fn draw_shape(
    shape: &Shape,
    subs: &[&Subpath],
    scale: LevelScale,
    window: Rect,
    target: &mut PixmapMut,
) {
    let to_window = Affine::scale_translate(scale.sx, scale.sy, -window.x0, -window.y0);
    let paint_of = |style: &PaintStyle| {
        paint(
            style,
            &to_window.then_after(&shape.transform),
            shape.anti_alias,
        )
    };
    let fill = |target: &mut PixmapMut| {
        if let Some((style, rule)) = &shape.fill {
            let Some(paint) = paint_of(style) else { return };
            if let Some(path) = fill_outline(subs, scale, window) {
                target.fill_path(&path, &paint, *rule, Transform::identity(), None);
            }
        }
    };
    let stroke = |target: &mut PixmapMut| {
        if let Some(style) = &shape.stroke {
            let width = style.width * stroke_texels_per_unit(style, scale);
            // Where no neighbour must agree (a level in one window, such as
            // level 0 of a whole map), a thin stroke is tiny-skia's own
            // modulated hairline, as resvg draws it: far cheaper than outlines.
            if width < 1.0 && scale.single_window && shape.anti_alias && style.dash.is_none() {
                let Some(paint) = paint_of(&style.paint) else {
                    return;
                };
                if let Some(path) = hairline_path(subs, style, scale, window) {
                    let stroke = tiny_skia::Stroke {
                        width: width as f32,
                        ..tiny_skia::Stroke::default()
                    };
                    target.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
                }
                return;
            }
            // A stroke thinner than a texel is drawn one texel wide with its
            // opacity scaled by its width, as tiny-skia draws thin strokes.
            let coverage = (style.width * stroke_texels_per_unit(style, scale)).min(1.0) as f32;
            let faded = PaintStyle {
                paint: style.paint.paint.clone(),
                opacity: style.paint.opacity * coverage,
            };
            let Some(paint) = paint_of(&faded) else {
                return;
            };
            if let Some(path) = stroke_outline(subs, style, scale, window) {
                target.fill_path(
                    &path,
                    &paint,
                    tiny_skia::FillRule::Winding,
                    Transform::identity(),
                    None,
                );
            }
        }
    };
    if shape.stroke_first {
        stroke(target);
        fill(target);
    } else {
        fill(target);
        stroke(target);
    }
}

/// The rings of a fill, clipped to the window. Runs lying on one side
/// outside it are reduced to their last point.
fn fill_outline(subs: &[&Subpath], scale: LevelScale, window: Rect) -> Option<tiny_skia::Path> {
    let canvas_window = scale.to_canvas(window);
    let mut clipper = Clipper::new(window);
    let mut any = false;
    for sub in subs {
        // A ring whose box misses the window adds no winding inside it.
        if !sub.bbox.intersects(&canvas_window) {
            continue;
        }
        any = true;
        clipper.begin();
        clipper.line_to(scale.texel(sub.start));
        let mut from = 0usize;
        for run in &sub.runs {
            let end = run.end as usize;
            if outside_on_one_side(&run.bbox, &canvas_window) {
                clipper.skip_to(scale.texel(sub.segs[end - 1].end()));
            } else {
                // Points closer than SIMPLIFY to the last one kept are
                // dropped, except a run's last, so every window that draws
                // a run draws the same points of it.
                let mut last = scale.texel(if from == 0 {
                    sub.start
                } else {
                    sub.segs[from - 1].end()
                });
                for (k, seg) in sub.segs[from..end].iter().enumerate() {
                    match *seg {
                        Seg::Line(p) => {
                            let q = scale.texel(p);
                            if from + k + 1 == end
                                || distance_squared(q, last) >= SIMPLIFY * SIMPLIFY
                            {
                                clipper.line_to(q);
                                last = q;
                            }
                        }
                        Seg::Cubic(c1, c2, p) => {
                            last = scale.texel(p);
                            clipper.cubic_to(scale.texel(c1), scale.texel(c2), last, TOLERANCE)
                        }
                    }
                }
            }
            from = end;
        }
        clipper.line_to(scale.texel(sub.start));
        clipper.end();
    }
    if any { clipper.finish() } else { None }
}

fn outside_on_one_side(r: &Rect, w: &Rect) -> bool {
    r.x1 <= w.x0 || r.x0 >= w.x1 || r.y1 <= w.y0 || r.y0 >= w.y1
}

/// The path near the window, window-local, for tiny-skia's hairlines.
fn hairline_path(
    subs: &[&Subpath],
    style: &StrokeStyle,
    scale: LevelScale,
    window: Rect,
) -> Option<tiny_skia::Path> {
    let near = window.expanded(style.reach() * stroke_texels_per_unit(style, scale) + 2.0);
    let near_canvas = scale.to_canvas(near);
    let mut path = tiny_skia::PathBuilder::new();
    let local = |p: Point| ((p.x - window.x0) as f32, (p.y - window.y0) as f32);
    for sub in subs.iter().filter(|s| s.bbox.intersects(&near_canvas)) {
        for piece in pieces(sub, scale, &near, &near_canvas, false) {
            for el in piece.path.elements() {
                match *el {
                    PathEl::MoveTo(p) => {
                        let (x, y) = local(p);
                        path.move_to(x, y)
                    }
                    PathEl::LineTo(p) => {
                        let (x, y) = local(p);
                        path.line_to(x, y)
                    }
                    PathEl::QuadTo(c, p) => {
                        let ((cx, cy), (x, y)) = (local(c), local(p));
                        path.quad_to(cx, cy, x, y)
                    }
                    PathEl::CurveTo(c1, c2, p) => {
                        let ((ax, ay), (bx, by), (x, y)) = (local(c1), local(c2), local(p));
                        path.cubic_to(ax, ay, bx, by, x, y)
                    }
                    PathEl::ClosePath => path.close(),
                }
            }
        }
    }
    path.finish()
}

/// Texels per unit of a stroke's width and dashes at this level.
fn stroke_texels_per_unit(style: &StrokeStyle, scale: LevelScale) -> f64 {
    if style.non_scaling {
        1.0
    } else {
        scale.uniform()
    }
}

/// The outline of a stroke near the window, clipped to it (at least one texel wide).
fn stroke_outline(
    subs: &[&Subpath],
    style: &StrokeStyle,
    scale: LevelScale,
    window: Rect,
) -> Option<tiny_skia::Path> {
    let texels_per_unit = stroke_texels_per_unit(style, scale);
    let width = (style.width * texels_per_unit).max(1.0);
    if style.width <= 0.0 {
        return None;
    }
    // Pieces of the path within `near` of the window; their cut ends lie
    // farther than the stroke reaches, so caps there cannot show.
    let reach = style.reach() * texels_per_unit + 1.0;
    let near = window.expanded(reach);
    let near_canvas = scale.to_canvas(near);
    // A band drawn for a stroke under a texel: its joins and caps are below
    // what a faded texel-wide band can show, and round ones cost curves.
    let thin = style.width * texels_per_unit < 1.0;
    let mut stroke = kurbo::Stroke::new(width)
        .with_join(if thin { kurbo::Join::Bevel } else { style.join })
        .with_miter_limit(style.miter_limit)
        .with_caps(if thin { kurbo::Cap::Butt } else { style.cap });
    let mut clipper = Clipper::new(window);
    let mut any = false;
    for sub in subs {
        if !sub.bbox.intersects(&near_canvas) {
            continue;
        }
        for piece in pieces(sub, scale, &near, &near_canvas, style.dash.is_some()) {
            if let Some((dashes, offset)) = &style.dash {
                let phase = offset * texels_per_unit + piece.length_before;
                let dashes: Vec<f64> = dashes.iter().map(|d| d * texels_per_unit).collect();
                let period: f64 = dashes.iter().sum();
                if period <= 0.0 {
                    continue;
                }
                stroke = stroke.with_dashes(phase.rem_euclid(period), dashes);
            }
            let outline = kurbo::stroke(
                piece.path.iter(),
                &stroke,
                &kurbo::StrokeOpts::default(),
                TOLERANCE,
            );
            any |= add_outline(&mut clipper, &outline);
        }
    }
    if any { clipper.finish() } else { None }
}

/// A piece of a subpath near the window, in level texels.
struct Piece {
    path: BezPath,
    /// Length along the subpath before the piece starts, in texels.
    length_before: f64,
    /// The piece's last point so far.
    last: Point,
    /// It begins at the subpath's start.
    from_start: bool,
}

/// Maximal runs of segments near the window, long lines cut to it; the
/// pieces of a closed ring that meet at its start are joined there (so the
/// start gets its join), unless dashed (a dash pattern starts at the start).
fn pieces(
    sub: &Subpath,
    scale: LevelScale,
    near: &Rect,
    near_canvas: &Rect,
    dashed: bool,
) -> Vec<Piece> {
    let texels = scale.uniform();
    let mut out: Vec<Piece> = Vec::new();
    let mut current: Option<Piece> = None;
    let mut from = sub.start;
    let mut seg_index = 0usize;
    let start_piece = |at: Point, length_before: f64, seg_index: usize, t0: f64| {
        let mut path = BezPath::new();
        path.move_to(at);
        Piece {
            path,
            length_before,
            last: at,
            from_start: seg_index == 0 && t0 == 0.0,
        }
    };
    for run in &sub.runs {
        let end = run.end as usize;
        if !run.bbox.intersects(near_canvas) {
            out.extend(current.take());
            from = sub.segs[end - 1].end();
            seg_index = end;
            continue;
        }
        // Thinning restarts at every run and ignores the window, so every
        // window keeps the same points; dashes keep all (their phase is exact).
        let thin = if dashed { 0.0 } else { SIMPLIFY * SIMPLIFY };
        let mut kept = scale.texel(from);
        for seg in &sub.segs[seg_index..end] {
            let before = if dashed {
                sub.lengths[seg_index] * texels
            } else {
                0.0
            };
            match *seg {
                Seg::Line(p) => {
                    let b = scale.texel(p);
                    if seg_index + 1 == end || distance_squared(b, kept) >= thin {
                        let a = std::mem::replace(&mut kept, b);
                        match clip_segment(a, b, near) {
                            None => out.extend(current.take()),
                            Some((t0, t1)) => {
                                let lerp = |t: f64| {
                                    Point::new(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
                                };
                                if t0 > 0.0 {
                                    out.extend(current.take());
                                }
                                let seg_len = (b[0] - a[0]).hypot(b[1] - a[1]);
                                let piece = current.get_or_insert_with(|| {
                                    start_piece(lerp(t0), before + seg_len * t0, seg_index, t0)
                                });
                                piece.path.line_to(lerp(t1));
                                piece.last = lerp(t1);
                                if t1 < 1.0 {
                                    out.extend(current.take());
                                }
                            }
                        }
                    }
                }
                Seg::Cubic(c1, c2, p) => {
                    let (a, c1, c2, b) = (kept, scale.texel(c1), scale.texel(c2), scale.texel(p));
                    kept = b;
                    if Rect::of_points(&[a, c1, c2, b]).intersects(near) {
                        let pt = |q: [f64; 2]| Point::new(q[0], q[1]);
                        let piece = current
                            .get_or_insert_with(|| start_piece(pt(a), before, seg_index, 0.0));
                        piece.path.curve_to(pt(c1), pt(c2), pt(b));
                        piece.last = pt(b);
                    } else {
                        out.extend(current.take());
                    }
                }
            }
            from = seg.end();
            seg_index += 1;
        }
    }
    // `current` is still open only if it reaches the ring's end.
    if let Some(mut last) = current.take() {
        if sub.closed && !dashed {
            if last.from_start {
                last.path.close_path();
            } else if out.first().is_some_and(|p| p.from_start) {
                let first = out.remove(0);
                last.path.extend(first.path.iter().skip(1));
                last.last = first.last;
            }
        }
        out.push(last);
    }
    out
}

/// Feeds a stroke outline (level texels) to the clipper; true if it had any.
fn add_outline(clipper: &mut Clipper, outline: &BezPath) -> bool {
    let mut any = false;
    let mut start = [0.0; 2];
    let mut last = [0.0; 2];
    let arr = |p: Point| [p.x, p.y];
    for el in outline.elements() {
        match *el {
            PathEl::MoveTo(p) => {
                clipper.begin();
                start = arr(p);
                last = start;
                clipper.line_to(start);
                any = true;
            }
            PathEl::LineTo(p) => {
                last = arr(p);
                clipper.line_to(last);
            }
            PathEl::QuadTo(c, p) => {
                let (c, p) = (arr(c), arr(p));
                let lerp = |a: [f64; 2], b: [f64; 2]| {
                    [
                        a[0] + (b[0] - a[0]) * 2.0 / 3.0,
                        a[1] + (b[1] - a[1]) * 2.0 / 3.0,
                    ]
                };
                clipper.cubic_to(lerp(last, c), lerp(p, c), p, TOLERANCE);
                last = p;
            }
            PathEl::CurveTo(c1, c2, p) => {
                last = arr(p);
                clipper.cubic_to(arr(c1), arr(c2), last, TOLERANCE);
            }
            PathEl::ClosePath => {
                clipper.line_to(start);
                clipper.end();
                last = start;
            }
        }
    }
    clipper.end();
    any
}

/// A tiny-skia paint for a style; paint servers mapped by `to_window ∘ path`.
fn paint(style: &PaintStyle, to_window: &Affine, anti_alias: bool) -> Option<Paint<'static>> {
    let mut paint = Paint {
        anti_alias,
        ..Paint::default()
    };
    match &style.paint {
        usvg::Paint::Color(c) => {
            paint.set_color_rgba8(
                c.red,
                c.green,
                c.blue,
                (style.opacity * 255.0).round() as u8,
            );
        }
        usvg::Paint::LinearGradient(g) => {
            let t = to_window
                .then_after(&Affine::of(g.transform()))
                .to_tiny_skia();
            let (mode, stops) = gradient_stops(g, style.opacity);
            paint.shader = tiny_skia::LinearGradient::new(
                (g.x1(), g.y1()).into(),
                (g.x2(), g.y2()).into(),
                stops,
                mode,
                t,
            )?;
        }
        usvg::Paint::RadialGradient(g) => {
            let t = to_window
                .then_after(&Affine::of(g.transform()))
                .to_tiny_skia();
            let (mode, stops) = gradient_stops(g, style.opacity);
            paint.shader = tiny_skia::RadialGradient::new(
                (g.fx(), g.fy()).into(),
                g.fr().get(),
                (g.cx(), g.cy()).into(),
                g.r().get(),
                stops,
                mode,
                t,
            )?;
        }
        usvg::Paint::Pattern(_) => return None,
    }
    Some(paint)
}

fn gradient_stops(
    g: &usvg::BaseGradient,
    opacity: f32,
) -> (tiny_skia::SpreadMode, Vec<tiny_skia::GradientStop>) {
    let mode = match g.spread_method() {
        usvg::SpreadMethod::Pad => tiny_skia::SpreadMode::Pad,
        usvg::SpreadMethod::Reflect => tiny_skia::SpreadMode::Reflect,
        usvg::SpreadMethod::Repeat => tiny_skia::SpreadMode::Repeat,
    };
    let stops = g
        .stops()
        .iter()
        .map(|s| {
            let alpha = (s.opacity().get() * opacity * 255.0).round() as u8;
            let c = s.color();
            tiny_skia::GradientStop::new(
                s.offset().get(),
                tiny_skia::Color::from_rgba8(c.red, c.green, c.blue, alpha),
            )
        })
        .collect();
    (mode, stops)
}

/// Open group-opacity layers, innermost last.
#[derive(Default)]
struct LayerStack {
    open: Vec<(u32, tiny_skia::Pixmap)>,
}

impl LayerStack {
    /// Opens and closes layers so that exactly `layer`'s chain is open.
    fn enter(&mut self, scene: &Scene, layer: Option<u32>, base: &mut PixmapMut) {
        let mut chain = Vec::new();
        let mut l = layer;
        while let Some(id) = l {
            chain.push(id);
            l = scene.layers[id as usize].parent;
        }
        chain.reverse();
        let keep = self
            .open
            .iter()
            .zip(&chain)
            .take_while(|((open, _), want)| open == *want)
            .count();
        while self.open.len() > keep {
            let (id, pixmap) = self.open.pop().expect("open layer");
            let paint = tiny_skia::PixmapPaint {
                opacity: scene.layers[id as usize].opacity,
                ..Default::default()
            };
            match self.open.last_mut() {
                Some((_, p)) => {
                    p.draw_pixmap(0, 0, pixmap.as_ref(), &paint, Transform::identity(), None)
                }
                None => {
                    base.draw_pixmap(0, 0, pixmap.as_ref(), &paint, Transform::identity(), None)
                }
            }
        }
        for &id in &chain[keep..] {
            let layer = tiny_skia::Pixmap::new(base.width(), base.height())
                .expect("layer of the window's size");
            self.open.push((id, layer));
        }
    }
}
