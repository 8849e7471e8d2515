//! The bar chart of residual entropies per method, as a [`Scene`].

use super::ReportData;
use crate::chart::palette::{Rgb, GRID, INK, MUTED};
use crate::chart::scene::{Anchor, Baseline, Font, Item, Scene};
use crate::chart::ticks::{nice_step, number};

/// Canvas width.
const W: f64 = 540.0;
/// Left margin (method names).
const L: f64 = 118.0;
/// Right margin (values).
const R: f64 = 70.0;
/// Height of one method's row.
const ROW: f64 = 34.0;
/// Top margin.
const TOP: f64 = 8.0;
/// Bars of the empty set and of the other methods.
const PRIOR: Rgb = Rgb(0xd0, 0xd7, 0xde);
/// Bars of the other methods.
const OTHER: Rgb = Rgb(0x8c, 0x95, 0x9f);

/// A text in the chart, vertically centred on `y`; bold in ink for the reported method.
fn text(x: f64, y: f64, s: String, size: f64, bold: bool, anchor: Anchor) -> Item {
    let font = Font { size, bold, fill: if bold { INK } else { MUTED } };
    Item::text(font, (x, y), &s, (anchor, Baseline::Middle))
}

/// A titled bar from `L` to `x1`.
fn bar(x1: f64, y: f64, h: f64, fill: Rgb, opacity: f64, title: String) -> Item {
    Item::Polygon {
        points: vec![(L, y), (x1, y), (x1, y + h), (L, y + h)],
        fill,
        opacity,
        title: Some(title),
    }
}

/// The residual entropy comparison as horizontal bars: the empty set, then every score's
/// expected value (solid) and, when known, its realised value (a thinner, lighter bar below).
pub(crate) fn er_bars(data: &ReportData) -> Scene {
    let any_realised = data.scores.iter().any(|s| s.realised_residual_entropy_bits.is_some());
    let mut rows = vec![("nothing returned", data.prior_residual_entropy_bits, None, PRIOR)];
    for s in &data.scores {
        let colour = if s.method == data.method { INK } else { OTHER };
        let (e, r) = (s.expected_residual_entropy_bits, s.realised_residual_entropy_bits);
        rows.push((s.method.as_str(), e, r, colour));
    }
    let max = rows.iter().flat_map(|r| [r.1, r.2.unwrap_or(0.0)]).fold(0.0f64, f64::max).max(1e-9);
    let step = nice_step(max, 5);
    let top_tick = (max / step).ceil() * step;
    let pw = W - L - R;
    let x = |v: f64| L + v / top_tick * pw;
    let axis_y = TOP + rows.len() as f64 * ROW + 4.0;
    let mut items = Vec::new();
    let mut tick = 0.0;
    while tick <= top_tick + step * 1e-9 {
        let from = (x(tick), TOP);
        let to = (x(tick), axis_y);
        items.push(Item::Line { from, to, stroke: GRID, width: 0.7, opacity: 1.0, dashed: true });
        items.push(text(x(tick), axis_y + 14.0, number(tick), 10.0, false, Anchor::Middle));
        tick += step;
    }
    for (k, (name, expected, realised, colour)) in rows.iter().enumerate() {
        let top = TOP + k as f64 * ROW;
        let bar_h = if any_realised { 15.0 } else { 20.0 };
        let me = *name == data.method;
        let y = top + bar_h / 2.0 + 2.0;
        items.push(text(L - 8.0, y, name.to_string(), 11.0, me, Anchor::End));
        let t = format!("{name}: expected residual entropy {expected:.3} bits");
        items.push(bar(x(*expected), top + 2.0, bar_h, *colour, 1.0, t));
        let value = format!("{expected:.2}");
        items.push(text(x(*expected) + 5.0, y, value, 11.5, me, Anchor::Start));
        if let Some(r) = realised {
            let t = format!("{name}: realised residual entropy {r:.3} bits");
            items.push(bar(x(*r).max(L + 0.5), top + 20.0, 8.0, *colour, 0.3, t));
            items.push(text(
                x(*r) + 5.0,
                top + 24.5,
                format!("{r:.2}"),
                10.0,
                false,
                Anchor::Start,
            ));
        }
    }
    let (from, to) = ((L, axis_y), (L + pw, axis_y));
    items.push(Item::Line { from, to, stroke: MUTED, width: 1.0, opacity: 1.0, dashed: false });
    let caption = "residual entropy (bits), lower is better".to_string();
    items.push(text(L + pw / 2.0, axis_y + 32.0, caption, 11.5, false, Anchor::Middle));
    Scene { width: W, height: axis_y + 40.0, label: "residual entropy per method".into(), items }
}
