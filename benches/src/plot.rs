//! A dependency-free SVG writer of log-log scatter plots.

use std::fmt::Write as _;

/// One point of a series, with a short label drawn beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// A named set of points drawn in one colour and marker shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    /// Any CSS colour.
    pub colour: String,
    pub points: Vec<Point>,
}

const WIDTH: f64 = 900.0;
const HEIGHT: f64 = 600.0;
const PLOT_LEFT: f64 = 80.0;
const PLOT_RIGHT: f64 = 700.0;
const PLOT_TOP: f64 = 50.0;
const PLOT_BOTTOM: f64 = 530.0;
const LEGEND_LEFT: f64 = 720.0;
const MARKER_SIZE: f64 = 4.0;
const FONT: &str = "DejaVu Sans, sans-serif";
/// Room left around the data, in decades, before rounding out to whole decades.
const MARGIN_DECADES: f64 = 0.1;

/// Writes a 900×600 scatter plot with logarithmic axes.
///
/// Points whose coordinates are not finite and positive are left out.
pub fn scatter_svg(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> String {
    let valid = |p: &&Point| p.x.is_finite() && p.y.is_finite() && p.x > 0.0 && p.y > 0.0;
    let all = || series.iter().flat_map(|s| s.points.iter().filter(valid));
    let x_axis = Axis::fit(all().map(|p| p.x), PLOT_LEFT, PLOT_RIGHT);
    let y_axis = Axis::fit(all().map(|p| p.y), PLOT_BOTTOM, PLOT_TOP);

    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="{FONT}">"#
    );
    svg.push('\n');
    let _ = writeln!(
        svg,
        r##"<rect x="0" y="0" width="{WIDTH}" height="{HEIGHT}" fill="#fff"/>"##
    );
    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="30" font-size="18" text-anchor="middle">{}</text>"#,
        (PLOT_LEFT + PLOT_RIGHT) / 2.0,
        escape(title)
    );

    grid(&mut svg, &x_axis, &y_axis);

    let _ = writeln!(
        svg,
        r#"<text x="{:.2}" y="{:.2}" font-size="14" text-anchor="middle">{}</text>"#,
        (PLOT_LEFT + PLOT_RIGHT) / 2.0,
        PLOT_BOTTOM + 45.0,
        escape(x_label)
    );
    let (yx, yy) = (PLOT_LEFT - 60.0, (PLOT_TOP + PLOT_BOTTOM) / 2.0);
    let _ = writeln!(
        svg,
        r#"<text x="{yx:.2}" y="{yy:.2}" font-size="14" text-anchor="middle" transform="rotate(-90 {yx:.2} {yy:.2})">{}</text>"#,
        escape(y_label)
    );

    for (index, s) in series.iter().enumerate() {
        let colour = escape(&s.colour);
        let _ = writeln!(
            svg,
            r#"<g class="series" fill="{colour}" stroke="{colour}">"#
        );
        for p in s.points.iter().filter(valid) {
            let (px, py) = (x_axis.place(p.x), y_axis.place(p.y));
            let _ = writeln!(
                svg,
                r#"<g class="point" transform="translate({px:.2} {py:.2})">{}<text x="{:.2}" y="-3" font-size="9" stroke="none">{}</text></g>"#,
                marker(index),
                MARKER_SIZE + 2.0,
                escape(&p.label)
            );
        }
        svg.push_str("</g>\n");
    }

    legend(&mut svg, series);
    svg.push_str("</svg>\n");
    svg
}

/// A logarithmic axis spanning whole decades `lo..hi` over screen coordinates `from..to`.
struct Axis {
    lo: i32,
    hi: i32,
    from: f64,
    to: f64,
}

impl Axis {
    fn fit(values: impl Iterator<Item = f64>, from: f64, to: f64) -> Axis {
        let (min, max) = values
            .map(f64::log10)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if min.is_finite() {
            (
                (min - MARGIN_DECADES).floor() as i32,
                (max + MARGIN_DECADES).ceil() as i32,
            )
        } else {
            (0, 1)
        };
        Axis {
            lo,
            hi: hi.max(lo + 1),
            from,
            to,
        }
    }

    fn place(&self, v: f64) -> f64 {
        let t = (v.log10() - f64::from(self.lo)) / f64::from(self.hi - self.lo);
        self.from + t * (self.to - self.from)
    }

    fn decade(&self, k: i32) -> f64 {
        self.place(10f64.powi(k))
    }
}

fn grid(svg: &mut String, x: &Axis, y: &Axis) {
    svg.push_str(r##"<g class="grid" fill="none" stroke="#eee" stroke-width="1">"##);
    svg.push('\n');
    for k in x.lo..x.hi {
        for m in 2..10 {
            let px = x.place(f64::from(m) * 10f64.powi(k));
            let _ = writeln!(
                svg,
                r#"<line x1="{px:.2}" y1="{PLOT_TOP}" x2="{px:.2}" y2="{PLOT_BOTTOM}"/>"#
            );
        }
    }
    for k in y.lo..y.hi {
        for m in 2..10 {
            let py = y.place(f64::from(m) * 10f64.powi(k));
            let _ = writeln!(
                svg,
                r#"<line x1="{PLOT_LEFT}" y1="{py:.2}" x2="{PLOT_RIGHT}" y2="{py:.2}"/>"#
            );
        }
    }
    svg.push_str("</g>\n");

    svg.push_str(r##"<g class="decades" fill="none" stroke="#bbb" stroke-width="1">"##);
    svg.push('\n');
    for k in x.lo..=x.hi {
        let px = x.decade(k);
        let _ = writeln!(
            svg,
            r#"<line x1="{px:.2}" y1="{PLOT_TOP}" x2="{px:.2}" y2="{PLOT_BOTTOM}"/>"#
        );
    }
    for k in y.lo..=y.hi {
        let py = y.decade(k);
        let _ = writeln!(
            svg,
            r#"<line x1="{PLOT_LEFT}" y1="{py:.2}" x2="{PLOT_RIGHT}" y2="{py:.2}"/>"#
        );
    }
    svg.push_str("</g>\n");

    let _ = writeln!(
        svg,
        r##"<rect x="{PLOT_LEFT}" y="{PLOT_TOP}" width="{}" height="{}" fill="none" stroke="#000"/>"##,
        PLOT_RIGHT - PLOT_LEFT,
        PLOT_BOTTOM - PLOT_TOP
    );

    svg.push_str(r##"<g class="ticks" font-size="12" fill="#000">"##);
    svg.push('\n');
    for k in x.lo..=x.hi {
        let _ = writeln!(
            svg,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
            x.decade(k),
            PLOT_BOTTOM + 18.0,
            decade_label(k)
        );
    }
    for k in y.lo..=y.hi {
        let _ = writeln!(
            svg,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"#,
            PLOT_LEFT - 6.0,
            y.decade(k) + 4.0,
            decade_label(k)
        );
    }
    svg.push_str("</g>\n");
}

fn legend(svg: &mut String, series: &[Series]) {
    svg.push_str(r#"<g class="legend" font-size="12">"#);
    svg.push('\n');
    for (index, s) in series.iter().enumerate() {
        let colour = escape(&s.colour);
        let y = PLOT_TOP + 10.0 + 20.0 * index as f64;
        let _ = writeln!(
            svg,
            r##"<g transform="translate({:.2} {y:.2})"><g fill="{colour}" stroke="{colour}">{}</g><text x="12" y="4" fill="#000">{}</text></g>"##,
            LEGEND_LEFT + MARKER_SIZE,
            marker(index),
            escape(&s.name)
        );
    }
    svg.push_str("</g>\n");
}

/// The marker of the series `index` centred on the origin: circle, square, triangle or diamond.
fn marker(index: usize) -> String {
    let r = MARKER_SIZE;
    match index % 4 {
        0 => format!(r#"<circle class="marker" r="{r}"/>"#),
        1 => format!(
            r#"<rect class="marker" x="{}" y="{}" width="{}" height="{}"/>"#,
            -r * 0.9,
            -r * 0.9,
            r * 1.8,
            r * 1.8
        ),
        2 => format!(
            r#"<path class="marker" d="M0 {:.2}L{:.2} {:.2}L{:.2} {:.2}Z"/>"#,
            -r * 1.1,
            r,
            r * 0.7,
            -r,
            r * 0.7
        ),
        _ => format!(
            r#"<path class="marker" d="M0 {:.2}L{:.2} 0L0 {:.2}L{:.2} 0Z"/>"#,
            -r * 1.2,
            r * 1.2,
            r * 1.2,
            -r * 1.2
        ),
    }
}

/// `10^k` written out in full for moderate `k`, else as `1e{k}`.
fn decade_label(k: i32) -> String {
    match k {
        0..=6 => format!("1{}", "0".repeat(k as usize)),
        -6..=-1 => format!("0.{}1", "0".repeat((-k - 1) as usize)),
        _ => format!("1e{k}"),
    }
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, y: f64, label: &str) -> Point {
        Point {
            x,
            y,
            label: label.to_owned(),
        }
    }

    fn series(name: &str, points: Vec<Point>) -> Series {
        Series {
            name: name.to_owned(),
            colour: "#c00".to_owned(),
            points,
        }
    }

    /// (label, x, y) of every plotted point, read from the parsed SVG.
    fn placed(svg: &str) -> Vec<(String, f64, f64)> {
        let doc = roxmltree::Document::parse(svg).expect("plot is well-formed XML");
        doc.descendants()
            .filter(|n| n.attribute("class") == Some("point"))
            .map(|n| {
                let transform = n.attribute("transform").expect("point transform");
                let inner = transform
                    .strip_prefix("translate(")
                    .and_then(|t| t.strip_suffix(')'))
                    .expect("translate(x y)");
                let (x, y) = inner.split_once(' ').expect("two coordinates");
                let label = n
                    .children()
                    .find(|c| c.has_tag_name("text"))
                    .and_then(|t| t.text())
                    .unwrap_or_default()
                    .to_owned();
                (
                    label,
                    x.parse().expect("x number"),
                    y.parse().expect("y number"),
                )
            })
            .collect()
    }

    #[test]
    fn output_parses_as_svg() {
        let svg = scatter_svg(
            "Error vs time",
            "time (µs)",
            "error",
            &[
                series("a", vec![point(10.0, 0.01, "p1"), point(2000.0, 0.5, "p2")]),
                series("b", vec![point(50.0, 0.002, "q")]),
                series("c", vec![point(3.0, 1.0, "r")]),
                series("d", vec![point(7.0, 0.1, "s")]),
            ],
        );
        let doc = roxmltree::Document::parse(&svg).expect("plot is well-formed XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(root.attribute("width"), Some("900"));
        assert_eq!(root.attribute("height"), Some("600"));
        let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).collect();
        for tick in ["1", "10", "100", "1000", "10000", "0.001", "0.01", "0.1"] {
            assert!(texts.contains(&tick), "tick label {tick} in {texts:?}");
        }
        assert_eq!(placed(&svg).len(), 5);
        for shape in ["circle", "rect", "path"] {
            assert!(
                doc.descendants()
                    .any(|n| n.has_tag_name(shape) && n.attribute("class") == Some("marker"))
            );
        }
    }

    #[test]
    fn larger_x_is_right_and_larger_y_is_up() {
        let svg = scatter_svg(
            "t",
            "x",
            "y",
            &[series(
                "s",
                vec![
                    point(10.0, 0.5, "small-x"),
                    point(100.0, 0.5, "large-x"),
                    point(30.0, 0.01, "small-y"),
                    point(30.0, 0.2, "large-y"),
                ],
            )],
        );
        let points = placed(&svg);
        let at = |label: &str| {
            points
                .iter()
                .find(|p| p.0 == label)
                .map(|p| (p.1, p.2))
                .expect("point plotted")
        };
        assert!(at("small-x").0 < at("large-x").0);
        assert!(at("large-y").1 < at("small-y").1);
        for (_, x, y) in &points {
            assert!((PLOT_LEFT..=PLOT_RIGHT).contains(x));
            assert!((PLOT_TOP..=PLOT_BOTTOM).contains(y));
        }
    }

    #[test]
    fn unplottable_points_are_skipped() {
        let svg = scatter_svg(
            "t",
            "x",
            "y",
            &[series(
                "s",
                vec![
                    point(f64::NAN, 1.0, "nan"),
                    point(1.0, f64::INFINITY, "inf"),
                    point(f64::NEG_INFINITY, 1.0, "-inf"),
                    point(0.0, 1.0, "zero"),
                    point(1.0, -2.0, "negative"),
                    point(5.0, 0.5, "kept"),
                ],
            )],
        );
        let labels: Vec<String> = placed(&svg).into_iter().map(|p| p.0).collect();
        assert_eq!(labels, ["kept"]);
        assert!(!svg.contains("NaN") && !svg.contains("inf"));

        let empty = scatter_svg("t", "x", "y", &[series("s", vec![point(-1.0, 0.0, "no")])]);
        assert!(placed(&empty).is_empty());
        assert!(!empty.contains("NaN") && !empty.contains("inf"));
    }

    #[test]
    fn text_is_escaped() {
        let svg = scatter_svg(
            "a < b & c",
            "x <",
            "y &",
            &[series("s&t", vec![point(1.0, 1.0, "<p&q>")])],
        );
        assert!(svg.contains("a &lt; b &amp; c"));
        assert!(svg.contains("&lt;p&amp;q&gt;"));
        assert!(svg.contains("s&amp;t"));
        assert!(!svg.contains("<p&q>"));
        let points = placed(&svg);
        assert_eq!(points[0].0, "<p&q>");
    }

    #[test]
    fn decade_labels() {
        assert_eq!(decade_label(0), "1");
        assert_eq!(decade_label(3), "1000");
        assert_eq!(decade_label(-1), "0.1");
        assert_eq!(decade_label(-3), "0.001");
        assert_eq!(decade_label(9), "1e9");
        assert_eq!(decade_label(-8), "1e-8");
    }
}
