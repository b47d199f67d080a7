//! The file's own numbers, in f64.
//!
//! usvg keeps path coordinates in f32, which holds about 7 digits: a 0.01-unit
//! detail at x = 10^6 is lost. This module reads every `<path d="…">` again
//! with the parser usvg uses, in f64, and keys it by the f32 points usvg would
//! have made of it; a usvg path whose points match exactly gets the f64 ones.
//! A path the key does not find (one usvg built from a shape element, or
//! changed while building) keeps usvg's f32 points.
//!
//! A path far from the origin and small beside its distance from it (a 0.01
//! unit detail at x = 10^6) would collapse in f32 before usvg even keeps it:
//! [`recentre`] first rewrites such a path relative to an anchor that f32
//! holds exactly, moved by a `translate` on the element.
//!
//! The same pass reads `vector-effect="non-scaling-stroke"` (as an attribute).

use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// One `<path>` element's points in f64, in the order tiny-skia stores them.
#[derive(Debug)]
pub struct SourcePath {
    pub points: Vec<[f64; 2]>,
    pub non_scaling_stroke: bool,
}

/// Every path element of a document, by the f32 image of its points.
#[derive(Debug, Default)]
pub struct SourcePaths {
    by_key: HashMap<u64, Vec<SourcePath>>,
}

impl SourcePaths {
    pub fn read(doc: &roxmltree::Document) -> SourcePaths {
        let mut by_key: HashMap<u64, Vec<SourcePath>> = HashMap::new();
        for node in doc
            .descendants()
            .filter(|n| n.has_tag_name(("http://www.w3.org/2000/svg", "path")))
        {
            let Some(d) = node.attribute("d") else {
                continue;
            };
            let Some(points) = parse_points(d) else {
                continue;
            };
            let key = key_of(points.iter().map(|p| [p[0] as f32, p[1] as f32]));
            let non_scaling_stroke = node.attribute("vector-effect") == Some("non-scaling-stroke");
            by_key.entry(key).or_default().push(SourcePath {
                points,
                non_scaling_stroke,
            });
        }
        SourcePaths { by_key }
    }

    /// The source of a usvg path: the one whose f32 image equals its points.
    pub fn find(&self, data: &tiny_skia::Path) -> Option<&SourcePath> {
        let points = data.points();
        let key = key_of(points.iter().map(|p| [p.x, p.y]));
        self.by_key.get(&key)?.iter().find(|s| {
            s.points.len() == points.len()
                && s.points
                    .iter()
                    .zip(points)
                    .all(|(a, b)| a[0] as f32 == b.x && a[1] as f32 == b.y)
        })
    }

    pub fn len(&self) -> usize {
        self.by_key.values().map(Vec::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.by_key.is_empty()
    }
}

/// Rewrites, in the document's text, every path whose numbers f32 cannot
/// hold relative to its size, as described above; `None` when none needs it.
/// Paths that paint with a paint server, clip, mask or filter are left alone
/// (their user space would move with the added translation).
pub fn recentre(text: &str, doc: &roxmltree::Document) -> Option<String> {
    let mut edits: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    for node in doc
        .descendants()
        .filter(|n| n.has_tag_name(("http://www.w3.org/2000/svg", "path")))
    {
        let Some(d) = node.attributes().find(|a| a.name() == "d") else {
            continue;
        };
        let Some(points) = parse_points(d.value()) else {
            continue;
        };
        let Some(&[x0, y0]) = points.first() else {
            continue;
        };
        let bounds = points.iter().fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |b, p| (b.0.min(p[0]), b.1.max(p[0]), b.2.min(p[1]), b.3.max(p[1])),
        );
        let extent = (bounds.1 - bounds.0).max(bounds.3 - bounds.2);
        let magnitude = x0.abs().max(y0.abs());
        if magnitude < 65536.0 || extent * 256.0 >= magnitude || uses_its_user_space(node) {
            continue;
        }
        let (ax, ay) = (x0 as f32 as f64, y0 as f32 as f64);
        let mut relative = String::with_capacity(d.value().len());
        use std::fmt::Write;
        for segment in svgtypes::SimplifyingPathParser::from(d.value()).flatten() {
            use svgtypes::SimplePathSegment as S;
            let _ = match segment {
                S::MoveTo { x, y } => write!(relative, "M{} {}", x - ax, y - ay),
                S::LineTo { x, y } => write!(relative, "L{} {}", x - ax, y - ay),
                S::Quadratic { x1, y1, x, y } => {
                    write!(relative, "Q{} {} {} {}", x1 - ax, y1 - ay, x - ax, y - ay)
                }
                S::CurveTo {
                    x1,
                    y1,
                    x2,
                    y2,
                    x,
                    y,
                } => {
                    write!(
                        relative,
                        "C{} {} {} {} {} {}",
                        x1 - ax,
                        y1 - ay,
                        x2 - ax,
                        y2 - ay,
                        x - ax,
                        y - ay
                    )
                }
                S::ClosePath => write!(relative, "Z"),
            };
        }
        let shift = format!("translate({ax} {ay})");
        match node.attributes().find(|a| a.name() == "transform") {
            Some(t) => {
                edits.push((d.range_value(), relative));
                edits.push((t.range_value(), format!("{} {shift}", t.value())));
            }
            None => edits.push((d.range(), format!("d=\"{relative}\" transform=\"{shift}\""))),
        }
    }
    if edits.is_empty() {
        return None;
    }
    edits.sort_by_key(|(range, _)| std::cmp::Reverse(range.start));
    let mut out = text.to_owned();
    for (range, replacement) in edits {
        out.replace_range(range, &replacement);
    }
    Some(out)
}

/// Whether the element or an ancestor refers to something laid out in its
/// user space (a paint server, clip path, mask or filter), or styles it.
fn uses_its_user_space(node: roxmltree::Node) -> bool {
    let refers = |n: &roxmltree::Node| {
        n.attributes().any(|a| {
            matches!(a.name(), "clip-path" | "mask" | "filter") && n == &node
                || matches!(a.name(), "fill" | "stroke" | "style") && a.value().contains("url(")
                || a.name() == "style" && a.value().contains("transform")
        })
    };
    node.ancestors().any(|n| n.is_element() && refers(&n))
}

/// The points of path data as usvg's converter pushes them into tiny-skia's
/// builder (one per move and line, two per quadratic, three per cubic).
fn parse_points(d: &str) -> Option<Vec<[f64; 2]>> {
    use svgtypes::SimplePathSegment as S;
    let mut points = Vec::new();
    for segment in svgtypes::SimplifyingPathParser::from(d) {
        match segment.ok()? {
            S::MoveTo { x, y } | S::LineTo { x, y } => points.push([x, y]),
            S::Quadratic { x1, y1, x, y } => points.extend([[x1, y1], [x, y]]),
            S::CurveTo {
                x1,
                y1,
                x2,
                y2,
                x,
                y,
            } => points.extend([[x1, y1], [x2, y2], [x, y]]),
            S::ClosePath => {}
        }
    }
    Some(points)
}

fn key_of(points: impl Iterator<Item = [f32; 2]>) -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    for [x, y] in points {
        x.to_bits().hash(&mut hasher);
        y.to_bits().hash(&mut hasher);
    }
    hasher.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_small_paths_are_recentred() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><path d="M1000000.003 5 l0.01 0 l0 0.01 z"/><path transform="scale(2)" d="M1000000.003 5 h0.01 v0.01 z"/><path fill="url(#g)" d="M1000000.003 5 h0.01 v0.01 z"/><path d="M1 1 L2 2"/></svg>"#;
        let doc = roxmltree::Document::parse(svg).unwrap();
        let out = recentre(svg, &doc).unwrap();
        let doc = roxmltree::Document::parse(&out).unwrap();
        let paths: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("path"))
            .collect();
        assert_eq!(
            paths[0].attribute("transform"),
            Some("translate(1000000 5)")
        );
        assert!(
            paths[0].attribute("d").unwrap().starts_with("M0.003"),
            "{out}"
        );
        assert_eq!(
            paths[1].attribute("transform"),
            Some("scale(2) translate(1000000 5)")
        );
        assert_eq!(
            paths[2].attribute("transform"),
            None,
            "paint servers keep their user space"
        );
        assert_eq!(paths[3].attribute("d"), Some("M1 1 L2 2"));
        assert!(
            recentre(
                "<svg xmlns=\"http://www.w3.org/2000/svg\"/>",
                &roxmltree::Document::parse("<svg xmlns=\"http://www.w3.org/2000/svg\"/>").unwrap()
            )
            .is_none()
        );
    }

    #[test]
    fn finds_the_f64_points_of_a_path() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10">
            <path d="M1000000.003 5 l0.01 0 l0 0.01 z" vector-effect="non-scaling-stroke"/>
            <rect width="1" height="1"/></svg>"#;
        let doc = roxmltree::Document::parse(svg).unwrap();
        let sources = SourcePaths::read(&doc);
        assert_eq!(sources.len(), 1);
        let tree = usvg::Tree::from_xmltree(&doc, &usvg::Options::default()).unwrap();
        let mut found = 0;
        for node in tree.root().children() {
            if let usvg::Node::Path(p) = node
                && let Some(source) = sources.find(p.data())
            {
                found += 1;
                assert!(source.non_scaling_stroke);
                assert_eq!(source.points[1], [1000000.013, 5.0]);
                // f32 could not tell these apart.
                assert_eq!(source.points[0][0] as f32, source.points[1][0] as f32);
            }
        }
        assert_eq!(found, 1, "the path matched, the rect did not");
    }
}
