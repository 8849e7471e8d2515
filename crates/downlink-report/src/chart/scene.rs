//! A drawing as a list of shapes in pixel coordinates, written here as SVG and painted by
//! [`crate::plot`] as PNG, so that a chart is composed once for every output.

use super::escape::xml;
use super::palette::Rgb;
use std::fmt::Write;

/// Horizontal alignment of a text on its anchor point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The text starts at the point.
    Start,
    /// The text is centred on the point.
    Middle,
    /// The text ends at the point.
    End,
}

/// Vertical alignment of a text on its anchor point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    /// The point is on the baseline.
    Alphabetic,
    /// The point is in the middle of the text.
    Middle,
    /// The text hangs from the point.
    Hanging,
}

/// Size, weight and colour of a text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Font {
    /// Size in pixels.
    pub size: f64,
    /// Bold.
    pub bold: bool,
    /// Colour.
    pub fill: Rgb,
}

/// A text: position, font and alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Text {
    /// Anchor point, x.
    pub x: f64,
    /// Anchor point, y.
    pub y: f64,
    /// The text (escaped when written).
    pub text: String,
    /// Size, weight and colour.
    pub font: Font,
    /// Horizontal alignment.
    pub anchor: Anchor,
    /// Vertical alignment.
    pub baseline: Baseline,
    /// Rotated by -90 degrees about the anchor (reads bottom to top).
    pub vertical: bool,
}

/// One shape of a [`Scene`].
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// A filled rectangle.
    Rect {
        /// Left edge.
        x: f64,
        /// Upper edge.
        y: f64,
        /// Width.
        w: f64,
        /// Height.
        h: f64,
        /// Fill colour.
        fill: Rgb,
        /// Fill opacity in `[0, 1]`.
        opacity: f64,
    },
    /// A filled polygon, with an optional tool tip.
    Polygon {
        /// Corners in order.
        points: Vec<(f64, f64)>,
        /// Fill colour.
        fill: Rgb,
        /// Fill opacity in `[0, 1]`.
        opacity: f64,
        /// Tool tip (SVG `<title>`).
        title: Option<String>,
    },
    /// A straight line.
    Line {
        /// Start.
        from: (f64, f64),
        /// End.
        to: (f64, f64),
        /// Colour.
        stroke: Rgb,
        /// Width in pixels.
        width: f64,
        /// Opacity in `[0, 1]`.
        opacity: f64,
        /// Dashed (3 px on, 3 px off) in SVG; solid in bitmaps.
        dashed: bool,
    },
    /// A text.
    Text(Text),
    /// An invisible area with a tool tip that darkens under the pointer (SVG only, with the
    /// report's style sheet).
    Hover {
        /// Left edge.
        x: f64,
        /// Upper edge.
        y: f64,
        /// Width.
        w: f64,
        /// Height.
        h: f64,
        /// Tool tip.
        title: String,
    },
    /// Shapes that are a link to `href` (SVG only; bitmaps draw the shapes).
    Link {
        /// Link target, e.g. `#row-12`.
        href: String,
        /// The shapes.
        items: Vec<Item>,
    },
    /// A filled area bounded by several rings (an outer ring and its holes, or several parts),
    /// filled by the even-odd rule, with an optional outline and tool tip.
    Area {
        /// Rings of corners, each closed implicitly.
        rings: Vec<Vec<(f64, f64)>>,
        /// Fill colour.
        fill: Rgb,
        /// Fill opacity in `[0, 1]`.
        opacity: f64,
        /// Outline colour and width in pixels, if any.
        stroke: Option<(Rgb, f64)>,
        /// Tool tip (SVG `<title>`).
        title: Option<String>,
    },
    /// A filled circle, with an optional outline and tool tip.
    Circle {
        /// Centre, x.
        x: f64,
        /// Centre, y.
        y: f64,
        /// Radius in pixels.
        r: f64,
        /// Fill colour.
        fill: Rgb,
        /// Outline colour and width in pixels, if any.
        stroke: Option<(Rgb, f64)>,
        /// Tool tip (SVG `<title>`).
        title: Option<String>,
    },
    /// A raster image (e.g. a `data:` URI), drawn in SVG only.
    Image {
        /// Left edge.
        x: f64,
        /// Upper edge.
        y: f64,
        /// Width.
        w: f64,
        /// Height.
        h: f64,
        /// The image's address.
        href: String,
    },
    /// Shapes with a pop-up shown while the pointer is over them (SVG with the report's style
    /// sheet: class `reveal`, the pop-up class `pop`); bitmaps draw the shapes only.
    Reveal {
        /// The shapes always drawn.
        items: Vec<Item>,
        /// The shapes drawn on hover.
        popup: Vec<Item>,
    },
    /// Shapes cut by the edges of a rectangle.
    Clipped {
        /// Left edge.
        x: f64,
        /// Upper edge.
        y: f64,
        /// Width.
        w: f64,
        /// Height.
        h: f64,
        /// The shapes.
        items: Vec<Item>,
    },
    /// Shapes moved down by `dy` pixels.
    Shifted {
        /// Vertical offset.
        dy: f64,
        /// The shapes.
        items: Vec<Item>,
    },
}

impl Item {
    /// A text item: `s` in `font` at `(x, y)`, aligned by `(anchor, baseline)`, horizontal.
    pub fn text(font: Font, (x, y): (f64, f64), s: &str, align: (Anchor, Baseline)) -> Item {
        let (anchor, baseline) = align;
        Item::Text(Text { x, y, text: s.into(), font, anchor, baseline, vertical: false })
    }

    /// As [`Item::text`], rotated by -90 degrees about `(x, y)` (reads bottom to top).
    pub fn vertical_text(
        font: Font,
        (x, y): (f64, f64),
        s: &str,
        align: (Anchor, Baseline),
    ) -> Item {
        let (anchor, baseline) = align;
        Item::Text(Text { x, y, text: s.into(), font, anchor, baseline, vertical: true })
    }
}

/// A drawing of `width x height` pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Canvas width.
    pub width: f64,
    /// Canvas height.
    pub height: f64,
    /// What the drawing shows, for screen readers (`aria-label`).
    pub label: String,
    /// The shapes, painted in order.
    pub items: Vec<Item>,
}

/// A coordinate with one decimal.
fn c(v: f64) -> String {
    format!("{v:.1}")
}

impl Scene {
    /// The scene as an `<svg>` element to put inline in HTML (no XML namespace, no
    /// background), with CSS class `class`. `O(items)`.
    pub fn inline_svg(&self, class: &str) -> String {
        self.svg(&format!(r#"class="{}""#, xml(class)), "", "")
    }

    /// The scene as a stand-alone SVG document on white, text in the viewer's `sans-serif`.
    /// `O(items)`.
    pub fn svg_document(&self) -> String {
        let (w, h) = (c(self.width), c(self.height));
        let background = format!(r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
        let attributes = r#"xmlns="http://www.w3.org/2000/svg""#;
        self.svg(attributes, r#" font-family="sans-serif""#, &background) + "\n"
    }

    /// `<svg {first} viewBox width height{more} role aria-label>{background}items</svg>`.
    fn svg(&self, first: &str, more: &str, background: &str) -> String {
        let (w, h) = (c(self.width), c(self.height));
        let mut out = format!(
            r#"<svg {first} viewBox="0 0 {w} {h}" width="{w}" height="{h}"{more} role="img" aria-label="{}">{background}"#,
            xml(&self.label),
        );
        write_items(&mut out, &self.items);
        out.push_str("</svg>");
        out
    }
}

/// Writes `items` as SVG elements.
fn write_items(out: &mut String, items: &[Item]) {
    for item in items {
        match item {
            Item::Rect { x, y, w, h, fill, opacity } => {
                let _ = write!(
                    out,
                    r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}"{}/>"#,
                    c(*x),
                    c(*y),
                    c(*w),
                    c(*h),
                    opacity_attr("fill-opacity", *opacity)
                );
            }
            Item::Polygon { points, fill, opacity, title } => {
                let mut d = String::new();
                for (k, (x, y)) in points.iter().enumerate() {
                    let _ = write!(d, "{}{} {}", if k == 0 { 'M' } else { 'L' }, c(*x), c(*y));
                }
                d.push('Z');
                let _ = write!(
                    out,
                    r#"<path d="{d}" fill="{fill}"{}"#,
                    opacity_attr("fill-opacity", *opacity)
                );
                close_with_title(out, "path", title.as_deref());
            }
            Item::Line { from, to, stroke, width, opacity, dashed } => {
                let _ = write!(
                    out,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="{width}"{}{}/>"#,
                    c(from.0),
                    c(from.1),
                    c(to.0),
                    c(to.1),
                    opacity_attr("stroke-opacity", *opacity),
                    if *dashed { r#" stroke-dasharray="3 3""# } else { "" }
                );
            }
            Item::Text(t) => write_text(out, t),
            Item::Hover { x, y, w, h, title } => {
                let _ = write!(
                    out,
                    r#"<rect class="hov" x="{}" y="{}" width="{}" height="{}" fill-opacity="0"><title>{}</title></rect>"#,
                    c(*x),
                    c(*y),
                    c(*w),
                    c(*h),
                    xml(title)
                );
            }
            Item::Link { href, items } => {
                let _ = write!(out, r#"<a href="{}">"#, xml(href));
                write_items(out, items);
                out.push_str("</a>");
            }
            Item::Area { rings, fill, opacity, stroke, title } => {
                let mut d = String::new();
                for ring in rings.iter().filter(|r| !r.is_empty()) {
                    for (k, (x, y)) in ring.iter().enumerate() {
                        let _ = write!(d, "{}{} {}", if k == 0 { 'M' } else { 'L' }, c(*x), c(*y));
                    }
                    d.push('Z');
                }
                let _ = write!(
                    out,
                    r#"<path d="{d}" fill="{fill}" fill-rule="evenodd"{}{}"#,
                    opacity_attr("fill-opacity", *opacity),
                    stroke_attr(*stroke)
                );
                close_with_title(out, "path", title.as_deref());
            }
            Item::Circle { x, y, r, fill, stroke, title } => {
                let _ = write!(
                    out,
                    r#"<circle cx="{}" cy="{}" r="{}" fill="{fill}"{}"#,
                    c(*x),
                    c(*y),
                    c(*r),
                    stroke_attr(*stroke)
                );
                close_with_title(out, "circle", title.as_deref());
            }
            Item::Image { x, y, w, h, href } => {
                let _ = write!(
                    out,
                    r#"<image x="{}" y="{}" width="{}" height="{}" href="{}"/>"#,
                    c(*x),
                    c(*y),
                    c(*w),
                    c(*h),
                    xml(href)
                );
            }
            Item::Reveal { items, popup } => {
                out.push_str(r#"<g class="reveal">"#);
                write_items(out, items);
                out.push_str(r#"<g class="pop">"#);
                write_items(out, popup);
                out.push_str("</g></g>");
            }
            Item::Clipped { x, y, w, h, items } => {
                // A nested viewport clips its content; its view box keeps the coordinates.
                let (x, y, w, h) = (c(*x), c(*y), c(*w), c(*h));
                let _ = write!(
                    out,
                    r#"<svg x="{x}" y="{y}" width="{w}" height="{h}" viewBox="{x} {y} {w} {h}">"#
                );
                write_items(out, items);
                out.push_str("</svg>");
            }
            Item::Shifted { dy, items } => {
                let _ = write!(out, r#"<g transform="translate(0 {})">"#, c(*dy));
                write_items(out, items);
                out.push_str("</g>");
            }
        }
    }
}

/// ` stroke="..." stroke-width="..."`, or nothing.
fn stroke_attr(stroke: Option<(Rgb, f64)>) -> String {
    stroke.map_or(String::new(), |(colour, width)| {
        format!(r#" stroke="{colour}" stroke-width="{}""#, c(width))
    })
}

/// Ends an element opened without its `>`: with a `<title>` child, or self-closed.
fn close_with_title(out: &mut String, element: &str, title: Option<&str>) {
    match title {
        Some(t) => {
            let _ = write!(out, "><title>{}</title></{element}>", xml(t));
        }
        None => out.push_str("/>"),
    }
}

/// ` name="opacity"`, or nothing for an opaque shape.
fn opacity_attr(name: &str, opacity: f64) -> String {
    if opacity >= 1.0 {
        String::new()
    } else {
        format!(r#" {name}="{}""#, opacity.max(0.0))
    }
}

/// Writes one `<text>`.
fn write_text(out: &mut String, t: &Text) {
    let anchor = match t.anchor {
        Anchor::Start => "",
        Anchor::Middle => r#" text-anchor="middle""#,
        Anchor::End => r#" text-anchor="end""#,
    };
    let baseline = match t.baseline {
        Baseline::Alphabetic => "",
        Baseline::Middle => r#" dominant-baseline="middle""#,
        Baseline::Hanging => r#" dominant-baseline="hanging""#,
    };
    let position = if t.vertical {
        format!(r#"transform="translate({} {}) rotate(-90)""#, c(t.x), c(t.y))
    } else {
        format!(r#"x="{}" y="{}""#, c(t.x), c(t.y))
    };
    let _ = write!(
        out,
        r#"<text {position}{anchor}{baseline} font-size="{}"{} fill="{}">{}</text>"#,
        t.font.size,
        if t.font.bold { r#" font-weight="bold""# } else { "" },
        t.font.fill,
        xml(&t.text)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_of_each_item() {
        let font = Font { size: 10.0, bold: true, fill: Rgb(0, 0, 0) };
        let text = Item::text(font, (1.0, 2.0), "a<b", (Anchor::End, Baseline::Middle));
        let scene = Scene {
            width: 10.0,
            height: 20.0,
            label: "x & y".into(),
            items: vec![
                Item::Rect { x: 0.0, y: 1.0, w: 2.0, h: 3.0, fill: Rgb(1, 2, 3), opacity: 0.5 },
                Item::Shifted {
                    dy: 4.0,
                    items: vec![Item::Link {
                        href: "#row-1".into(),
                        items: vec![Item::Polygon {
                            points: vec![(0.0, 0.0), (1.0, 0.0), (0.5, 1.0)],
                            fill: Rgb(0, 0, 0),
                            opacity: 1.0,
                            title: Some("t".into()),
                        }],
                    }],
                },
                text,
            ],
        };
        // Written by hand from the SVG 1.1 elements each item stands for.
        assert_eq!(
            scene.inline_svg("chart"),
            concat!(
                r#"<svg class="chart" viewBox="0 0 10.0 20.0" width="10.0" height="20.0" role="img" aria-label="x &amp; y">"#,
                r##"<rect x="0.0" y="1.0" width="2.0" height="3.0" fill="#010203" fill-opacity="0.5"/>"##,
                r##"<g transform="translate(0 4.0)"><a href="#row-1"><path d="M0.0 0.0L1.0 0.0L0.5 1.0Z" fill="#000000"><title>t</title></path></a></g>"##,
                r##"<text x="1.0" y="2.0" text-anchor="end" dominant-baseline="middle" font-size="10" font-weight="bold" fill="#000000">a&lt;b</text>"##,
                "</svg>"
            )
        );
        assert!(scene.svg_document().starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg""#));
    }
}
