//! Figures of a traverse and of parameter sweeps, as SVG text or PNG bytes (feature `plot`).
//!
//! Two figures, after the seed paper (Thompson, Smith and Wettergreen, ICRA 2008):
//!
//! * [`TraverseFigure`] (the paper's Fig. 3 content): along the traverse, the posterior
//!   marginals `P(X_t | all Y)` (one track per state), the onboard classifications, the true
//!   unit of each image (if known) and the images chosen for return, with an optional second
//!   selection (e.g. periodic sampling) to compare. It is the report's traverse chart under a
//!   title: both are the [`crate::chart::TraverseChart`] scene, so an image sits at the same x
//!   and a track at the same rectangle in the figure and in `report.html`.
//! * [`Heatmap`] (the paper's Fig. 5): a figure of merit over a grid of two parameters, e.g.
//!   transition and error probability, with a colour bar; sequential (viridis) or diverging
//!   (blue-white-red about a centre, for ratio maps).
//!
//! Layout of the module:
//!
//! | file | what |
//! | --- | --- |
//! | `mod.rs` | font registration, SVG/PNG canvases, painting a [`crate::chart::Scene`] with plotters |
//! | `traverse.rs` | [`TraverseFigure`] → [`crate::chart::TraverseChart`], title band |
//! | `heatmap.rs` | [`Heatmap`], drawn with plotters' chart builder |
//! | `map.rs` | the map panel ([`crate::chart::MapChart`]) as a figure: [`map_svg`], [`map_png`] |
//! | `text.rs` | text styles and measurement, the heat map's axis type |
//! | `error.rs` | [`PlotError`], wrapping [`crate::chart::ChartError`] |
//!
//! Colours, ticks, number labels, binning, escaping and input checks come from
//! [`crate::chart`], shared with the report.
//!
//! Nothing here reads files or the system: the caller gets a `String` (SVG) or `Vec<u8>` (PNG)
//! and decides where it goes (e.g. [`downlink_core::io::write_atomic`]). Text in PNGs is rasterised from
//! the DejaVu Sans font compiled into the library, so no system fonts are needed; SVGs name the
//! generic `sans-serif` family and leave the font to the viewer.
//!
//! Every input is checked first; bad input (empty data, NaN probabilities, lengths that do not
//! match, indices out of range) gives a [`PlotError`], never a panic.
//!
//! ```
//! use downlink_report::plot::{traverse_png, traverse_svg, TraverseFigure};
//! use downlink_core::Matrix;
//!
//! let p1 = [0.1, 0.2, 0.6, 0.9, 0.95];
//! let fig = TraverseFigure {
//!     title: "Five-image traverse".into(),
//!     state_names: vec!["basalt".into(), "sediment".into()],
//!     truth: Some(vec![0, 0, 1, 1, 1]),
//!     classification: vec![Some(0), Some(1), Some(1), Some(1), None],
//!     posterior: Matrix::from_rows(&p1.map(|p| [1.0 - p, p])).unwrap(),
//!     selected: vec![2],
//!     selected_label: "optimal".into(),
//!     comparison: Some(("periodic".into(), vec![0, 4])),
//! };
//! let svg = traverse_svg(&fig).unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("Five-image traverse"));
//! let png = traverse_png(&fig).unwrap();
//! assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
//!
//! // A selected image beyond the traverse is an error, not a panic.
//! let bad = TraverseFigure { selected: vec![5], ..fig };
//! assert!(traverse_svg(&bad).is_err());
//! ```
//!
//! # Global state
//! The bundled font is registered once per process with `plotters` under the family name
//! `sans-serif` (normal, bold and oblique), replacing any font registered there before.

mod error;
mod figures;
mod heatmap;
mod map;
mod text;
mod traverse;

pub use error::PlotError;
pub use figures::{draw_simulation, draw_sweep, pair, traverse_figure, Files};
pub use heatmap::{heatmap_png, heatmap_svg, Heatmap};
pub use map::{map_png, map_svg, MAP_FIGURE_WIDTH};
pub use traverse::{traverse_png, traverse_svg, TraverseFigure};

use crate::chart::escape::one_line;
use crate::chart::palette::Rgb;
use crate::chart::scene::{Anchor, Baseline, Item};
use error::draw_err;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::sync::OnceLock;

/// A palette colour for plotters.
const fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Paints the shapes of a [`crate::chart::Scene`] on `area`, moved down by `dy` pixels.
/// Hover areas are left out and links are painted as their shapes; lines are solid.
fn paint<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[Item],
    dy: f64,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let p = |(x, y): (f64, f64)| (x.round() as i32, (y + dy).round() as i32);
    for item in items {
        match item {
            Item::Rect { x, y, w, h, fill, opacity } => area.draw(&Rectangle::new(
                [p((*x, *y)), p((x + w, y + h))],
                rgb(*fill).mix(*opacity).filled(),
            )),
            Item::Polygon { points, fill, opacity, .. } => area.draw(&Polygon::new(
                points.iter().map(|&q| p(q)).collect::<Vec<_>>(),
                rgb(*fill).mix(*opacity).filled(),
            )),
            Item::Line { from, to, stroke, width, opacity, .. } => area.draw(&PathElement::new(
                vec![p(*from), p(*to)],
                rgb(*stroke).mix(*opacity).stroke_width(width.round().max(1.0) as u32),
            )),
            Item::Text(t) => {
                let weight = if t.font.bold { FontStyle::Bold } else { FontStyle::Normal };
                let h = match t.anchor {
                    Anchor::Start => HPos::Left,
                    Anchor::Middle => HPos::Center,
                    Anchor::End => HPos::Right,
                };
                let v = match t.baseline {
                    Baseline::Alphabetic => VPos::Bottom,
                    Baseline::Middle => VPos::Center,
                    Baseline::Hanging => VPos::Top,
                };
                let colour = rgb(t.font.fill);
                let mut style = TextStyle::from(("sans-serif", t.font.size, weight).into_font())
                    .color(&colour)
                    .pos(Pos::new(h, v));
                if t.vertical {
                    style = style.transform(FontTransform::Rotate270);
                }
                area.draw_text(&one_line(&t.text), &style, p((t.x, t.y)))
            }
            Item::Area { rings, fill, opacity, stroke, .. } => {
                let shifted: Vec<Vec<(f64, f64)>> =
                    rings.iter().map(|r| r.iter().map(|&(x, y)| (x, y + dy)).collect()).collect();
                for (y, x0, x1) in even_odd_spans(&shifted) {
                    area.draw(&Rectangle::new(
                        [(x0, y), (x1, y + 1)],
                        rgb(*fill).mix(*opacity).filled(),
                    ))
                    .map_err(draw_err)?;
                }
                if let Some((colour, width)) = stroke {
                    for ring in rings.iter().filter(|r| !r.is_empty()) {
                        let mut pts: Vec<_> = ring.iter().map(|&q| p(q)).collect();
                        pts.push(pts[0]);
                        area.draw(&PathElement::new(
                            pts,
                            rgb(*colour).stroke_width(width.round().max(1.0) as u32),
                        ))
                        .map_err(draw_err)?;
                    }
                }
                Ok(())
            }
            Item::Circle { x, y, r, fill, stroke, .. } => {
                let centre = p((*x, *y));
                let radius = r.round().max(1.0) as i32;
                area.draw(&Circle::new(centre, radius, rgb(*fill).filled())).map_err(draw_err)?;
                match stroke {
                    Some((colour, width)) => area.draw(&Circle::new(
                        centre,
                        radius,
                        rgb(*colour).stroke_width(width.round().max(1.0) as u32),
                    )),
                    None => Ok(()),
                }
            }
            Item::Hover { .. } | Item::Image { .. } => Ok(()),
            Item::Reveal { items, .. } => {
                paint(area, items, dy)?;
                Ok(())
            }
            Item::Clipped { x, y, w, h, items } => {
                // Bitmaps paint the shapes, then white over what lies outside the rectangle
                // (scenes put a clipped group on a white canvas before anything near it).
                paint(area, items, dy)?;
                let (width, height) = area.dim_in_pixel();
                let (width, height) = (f64::from(width), f64::from(height));
                let white = rgb(crate::chart::palette::WHITE).filled();
                let bands = [
                    ((0.0, 0.0), (width, *y)),
                    ((0.0, y + h), (width, height)),
                    ((0.0, *y), (*x, y + h)),
                    ((x + w, *y), (width, y + h)),
                ];
                for (a, b) in bands {
                    area.draw(&Rectangle::new([p(a), p(b)], white)).map_err(draw_err)?;
                }
                Ok(())
            }
            Item::Link { items, .. } => {
                paint(area, items, dy)?;
                Ok(())
            }
            Item::Shifted { dy: more, items } => {
                paint(area, items, dy + more)?;
                Ok(())
            }
        }
        .map_err(draw_err)?;
    }
    Ok(())
}

/// The pixel spans `(row, first column, end column)` inside `rings` by the even-odd rule,
/// sampled at pixel centres: per row, the crossings of every ring edge with the row's centre
/// line, sorted, taken in pairs. `O(E H + C log C)` for `E` edges, `H` rows and `C` crossings.
fn even_odd_spans(rings: &[Vec<(f64, f64)>]) -> Vec<(i32, i32, i32)> {
    let ys = rings.iter().flatten().map(|q| q.1).filter(|v| v.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    // Bitmaps are at most a few thousand pixels high; rows far outside are not painted.
    let (first, last) = (lo.floor().max(-1.0) as i32, hi.ceil().min(1.0e5) as i32);
    let mut spans = Vec::new();
    let mut xs = Vec::new();
    for row in first..=last {
        let yc = f64::from(row) + 0.5;
        xs.clear();
        for ring in rings.iter().filter(|r| r.len() >= 3) {
            for k in 0..ring.len() {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                if (a.1 <= yc) != (b.1 <= yc) {
                    xs.push(a.0 + (yc - a.1) / (b.1 - a.1) * (b.0 - a.0));
                }
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let (x0, x1) = ((pair[0] - 0.5).ceil(), (pair[1] - 0.5).ceil());
            if x1 > x0 {
                spans.push((row, x0.max(-1.0) as i32, x1.min(1.0e5) as i32));
            }
        }
    }
    spans
}

/// Registers DejaVu Sans as `sans-serif` once; every figure calls this before drawing.
fn ensure_fonts() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        use plotters::style::{register_font, FontStyle};
        let fonts: [(FontStyle, &'static [u8]); 4] = [
            (FontStyle::Normal, dejavu::sans::regular()),
            (FontStyle::Bold, dejavu::sans::bold()),
            (FontStyle::Italic, dejavu::sans::oblique()),
            (FontStyle::Oblique, dejavu::sans::oblique()),
        ];
        fonts.into_iter().all(|(style, bytes)| register_font("sans-serif", style, bytes).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Draws with `draw` on a white SVG canvas of `size` pixels and returns the document.
fn render_svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    ensure_fonts()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    Ok(out)
}

/// Draws with `draw` on a white RGB bitmap of `size` pixels and returns it PNG-encoded.
fn render_png(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), PlotError>,
) -> Result<Vec<u8>, PlotError> {
    use image::ImageEncoder as _;
    ensure_fonts()?;
    let (w, h) = size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ColorType::Rgb8)
        .map_err(|e| PlotError::Encode { message: e.to_string() })?;
    Ok(png)
}

#[cfg(test)]
mod tests {
    use super::even_odd_spans;

    /// A 10 x 10 square with a 4 x 4 hole: 100 - 16 pixel centres inside, counted by hand.
    #[test]
    fn even_odd_spans_leave_holes_out() {
        let outer = vec![(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)];
        let hole = vec![(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)];
        let spans = even_odd_spans(&[outer.clone(), hole]);
        let area: i32 = spans.iter().map(|(_, a, b)| b - a).sum();
        assert_eq!(area, 84);
        assert_eq!(spans.iter().filter(|s| s.0 == 5).count(), 2, "row 5 is split by the hole");
        let area: i32 = even_odd_spans(&[outer]).iter().map(|(_, a, b)| b - a).sum();
        assert_eq!(area, 100);
        assert!(even_odd_spans(&[vec![(f64::NAN, 0.0)]]).is_empty());
    }
}
