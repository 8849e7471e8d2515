//! The send order section: the prefix curve (`ER` of the first `j` images sent, beside the least
//! `ER` of any `j` images) as a [`Scene`], and the order as a table.

use super::{ReportData, ReportError};
use crate::chart::escape::xml as esc;
use crate::chart::palette::{Rgb, GRID, INK, MUTED};
use crate::chart::scene::{Anchor, Baseline, Font, Item, Scene};
use crate::chart::ticks::{index_ticks, labels, nice_step, nice_ticks};
use std::fmt::Write;

/// Canvas width.
const W: f64 = 640.0;
/// Canvas height.
const H: f64 = 300.0;
/// Left margin (bit labels and the vertical caption).
const L: f64 = 64.0;
/// Right margin.
const R: f64 = 18.0;
/// Top margin (the legend).
const TOP: f64 = 34.0;
/// Bottom margin (tick labels and the caption).
const BOTTOM: f64 = 48.0;
/// Above this many images sent, points have no markers or tool tips (the lines stay).
const MARKERS_MAX: usize = 200;
/// Up to this many images sent, each point is labelled with the image it adds.
const LABELS_MAX: usize = 40;
/// Two `ER` values closer than this (bits) count as equal.
const EQUAL: f64 = 1e-9;

/// A text, vertically centred on its anchor unless `baseline` says otherwise.
fn text(at: (f64, f64), s: &str, size: f64, fill: Rgb, align: (Anchor, Baseline)) -> Item {
    Item::text(Font { size, bold: false, fill }, at, s, align)
}

/// A square marker of side `side` centred on `(x, y)`, with a tool tip when given.
fn marker(x: f64, y: f64, side: f64, fill: Rgb, title: Option<String>) -> Item {
    let r = side / 2.0;
    let points = vec![(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)];
    Item::Polygon { points, fill, opacity: 1.0, title }
}

/// Checks the send order of `data` (see [`ReportData`]).
pub(crate) fn check(data: &ReportData) -> Result<(), ReportError> {
    let fail = |field: String, reason: &str| {
        Err(ReportError::SendOrder { field, reason: reason.to_owned() })
    };
    let k = data.images.iter().filter(|i| i.selected).count();
    let mut seen = vec![false; k];
    let mut ranked = 0;
    for (pos, img) in data.images.iter().enumerate() {
        let at = |f: &str| format!("images[{pos}].{f}");
        if let Some(p) = img.priority {
            if !img.selected {
                return fail(at("priority"), "set for an image not returned");
            }
            match p.checked_sub(1).and_then(|r| seen.get_mut(r)) {
                Some(s) if !*s => *s = true,
                Some(_) => return fail(at("priority"), "given to two images"),
                None => return fail(at("priority"), &format!("{p} is not in 1..={k}")),
            }
            ranked += 1;
        }
        match &img.reason {
            Some(_) if !img.selected => return fail(at("reason"), "set for an image not returned"),
            Some(r) if r.chars().any(char::is_control) => {
                return fail(at("reason"), "expected one line of text")
            }
            _ => {}
        }
    }
    if ranked != 0 && ranked != k {
        return fail("images".into(), "priorities given to some returned images only");
    }
    let points = &data.priority_curve;
    if points.is_empty() {
        return Ok(());
    }
    if points.len() != k + 1 {
        return fail(
            "priority_curve".into(),
            &format!("expected {} points (0 to {k} images)", k + 1),
        );
    }
    let bits = |v: f64| v.is_finite() && v >= 0.0;
    for (j, p) in points.iter().enumerate() {
        let at = |f: &str| format!("priority_curve[{j}].{f}");
        if p.images != j {
            return fail(at("images"), &format!("expected {j}, got {}", p.images));
        }
        if !bits(p.er_bits) || !p.optimal_er_bits.is_none_or(bits) {
            return fail(at("er_bits"), "expected finite numbers of bits >= 0");
        }
        if j > 0 && p.cost.zip(points[j - 1].cost).is_some_and(|(c, b)| c < b) {
            return fail(at("cost"), "falls: the cost sent never decreases");
        }
    }
    Ok(())
}

/// The image sent at each rank (`by_rank[j - 1]` for rank `j`), from the images' priorities.
pub(crate) fn by_rank(data: &ReportData) -> Vec<Option<usize>> {
    let k = data.images.iter().filter(|i| i.selected).count();
    let mut out = vec![None; k];
    for img in &data.images {
        if let Some(slot) = img.priority.and_then(|p| p.checked_sub(1)).and_then(|r| out.get_mut(r))
        {
            *slot = Some(img.index);
        }
    }
    out
}

/// The prefix curve: the first `j` images sent (solid, each point a link to its image's row)
/// and the best `j` images (dashed), against the number of images sent or, under a cost
/// budget, their total cost.
pub(crate) fn curve(data: &ReportData) -> Scene {
    let points = &data.priority_curve;
    let ranks = by_rank(data);
    let xv = |j: usize| match (&data.cost_unit, points[j].cost) {
        (Some(_), Some(c)) => c as f64,
        _ => j as f64,
    };
    let last = points.len().saturating_sub(1);
    let x_max = xv(last).max(1.0);
    let y_max = points
        .iter()
        .flat_map(|p| [p.er_bits, p.optimal_er_bits.unwrap_or(0.0)])
        .fold(data.prior_residual_entropy_bits, f64::max)
        .max(1e-9);
    let step = nice_step(y_max, 5);
    let y_top = (y_max / step - 1e-9).ceil().max(1.0) * step;
    let (pw, ph) = (W - L - R, H - TOP - BOTTOM);
    let x = |v: f64| L + v / x_max * pw;
    let y = |v: f64| TOP + ph - v / y_top * ph;
    let mut items = Vec::new();
    // Grid and bit labels.
    let y_ticks = nice_ticks(0.0, y_top, 5);
    for (v, label) in y_ticks.iter().zip(labels(&y_ticks)) {
        let (from, to) = ((L, y(*v)), (L + pw, y(*v)));
        items.push(Item::Line { from, to, stroke: GRID, width: 0.7, opacity: 1.0, dashed: true });
        items.push(text((L - 6.0, y(*v)), &label, 10.0, MUTED, (Anchor::End, Baseline::Middle)));
    }
    // The horizontal axis and its ticks.
    let axis = TOP + ph;
    let x_ticks: Vec<f64> = match &data.cost_unit {
        Some(_) => nice_ticks(0.0, x_max, 6),
        None => index_ticks(0, last, 10).into_iter().map(|j| j as f64).collect(),
    };
    for (v, label) in x_ticks.iter().zip(labels(&x_ticks)) {
        let (from, to) = ((x(*v), axis), (x(*v), axis + 4.0));
        items.push(Item::Line { from, to, stroke: MUTED, width: 1.0, opacity: 1.0, dashed: false });
        let at = (x(*v), axis + 8.0);
        items.push(text(at, &label, 10.0, MUTED, (Anchor::Middle, Baseline::Hanging)));
    }
    let (from, to) = ((L, axis), (L + pw, axis));
    items.push(Item::Line { from, to, stroke: MUTED, width: 1.0, opacity: 1.0, dashed: false });
    let caption = match &data.cost_unit {
        Some(unit) => format!("{unit} sent, in the send order"),
        None => "images sent, in the send order".to_owned(),
    };
    let at = (L + pw / 2.0, H - 12.0);
    items.push(text(at, &caption, 11.5, MUTED, (Anchor::Middle, Baseline::Alphabetic)));
    let at = (16.0, TOP + ph / 2.0);
    let font = Font { size: 11.5, bold: false, fill: MUTED };
    let align = (Anchor::Middle, Baseline::Middle);
    items.push(Item::vertical_text(font, at, "residual entropy ER (bits)", align));
    // Lines: the order (solid), then the best j images (dashed, on top where they agree);
    // points closer than half a pixel to the last one drawn are skipped.
    let best: Vec<(f64, f64)> = (0..points.len())
        .filter_map(|j| points[j].optimal_er_bits.map(|o| (x(xv(j)), y(o))))
        .collect();
    let sent: Vec<(f64, f64)> =
        (0..points.len()).map(|j| (x(xv(j)), y(points[j].er_bits))).collect();
    for (line, stroke, width, dashed) in [(&sent, INK, 2.0, false), (&best, MUTED, 1.4, true)] {
        let mut prev: Option<(f64, f64)> = None;
        for (k, &p) in line.iter().enumerate() {
            let end = k + 1 == line.len();
            match prev {
                None => prev = Some(p),
                Some(q) if end || (p.0 - q.0).abs() >= 0.5 || (p.1 - q.1).abs() >= 0.5 => {
                    items.push(Item::Line { from: q, to: p, stroke, width, opacity: 1.0, dashed });
                    prev = Some(p);
                }
                Some(_) => {}
            }
        }
    }
    // Markers with tool tips, each sent point a link to the row of the image it adds.
    if last <= MARKERS_MAX {
        for (j, p) in points.iter().enumerate() {
            let (px, py) = (x(xv(j)), y(p.er_bits));
            if let Some(o) = p.optimal_er_bits {
                items.push(marker(px, y(o), 4.0, MUTED, None));
            }
            let image = j.checked_sub(1).and_then(|r| ranks.get(r).copied().flatten());
            let mut title = match image {
                Some(t) => format!("first {j} sent (the last: image {t})"),
                None => format!("first {j} sent"),
            };
            let _ = write!(title, "\nER {:.3} bits", p.er_bits);
            if let Some(o) = p.optimal_er_bits {
                let _ = write!(title, "\nbest {j} images: {o:.3} bits");
            }
            if let (Some(unit), Some(c)) = (&data.cost_unit, p.cost) {
                let _ = write!(title, "\n{c} {unit}");
            }
            if let (Some(t), true) = (image, last <= LABELS_MAX) {
                let at = (px, py - 7.0);
                let label = t.to_string();
                items.push(text(at, &label, 9.5, INK, (Anchor::Middle, Baseline::Alphabetic)));
            }
            let dot = marker(px, py, 7.0, INK, Some(title));
            match image {
                Some(t) => items.push(Item::Link { href: format!("#row-{t}"), items: vec![dot] }),
                None => items.push(dot),
            }
        }
    }
    // Legend.
    let mut lx = L;
    let legend = [(INK, 2.0, false, "first j images sent"), (MUTED, 1.4, true, "best j images")];
    for (stroke, width, dashed, label) in legend.iter().take(if best.is_empty() { 1 } else { 2 }) {
        let (from, to) = ((lx, 14.0), (lx + 22.0, 14.0));
        items.push(Item::Line {
            from,
            to,
            stroke: *stroke,
            width: *width,
            opacity: 1.0,
            dashed: *dashed,
        });
        items.push(text((lx + 28.0, 14.0), label, 11.0, INK, (Anchor::Start, Baseline::Middle)));
        lx += 190.0;
    }
    Scene {
        width: W,
        height: H,
        label: "residual entropy of each prefix of the send order".into(),
        items,
    }
}

/// The send order section: the curve (`<svg id="priority">`) and the order as a table. Nothing
/// when the data has no curve of at least one image.
pub(crate) fn section(h: &mut String, data: &ReportData) {
    let points = &data.priority_curve;
    if points.len() < 2 {
        return;
    }
    let k = points.len() - 1;
    let ranks = by_rank(data);
    let gaps: Vec<(usize, f64)> = points
        .iter()
        .enumerate()
        .filter_map(|(j, p)| p.optimal_er_bits.map(|o| (j, p.er_bits - o)))
        .collect();
    let behind: Vec<&(usize, f64)> = gaps.iter().filter(|g| g.1 > EQUAL).collect();
    let optima_note = match behind.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        _ if gaps.is_empty() => String::new(),
        None => " Every prefix is the best subset of its size.".to_owned(),
        Some((j, gap)) => format!(
            " At {} of the sizes a prefix leaves more than the best subset of that size (at most {gap:.3} bits more, at {j} images): the best subsets of different sizes are not always nested, so no one order can match them all.",
            behind.len()
        ),
    };
    let scene = curve(data);
    let svg = scene.inline_svg("curve").replacen("<svg ", r#"<svg id="priority" "#, 1);
    let cost_head = match &data.cost_unit {
        Some(unit) => format!(r#"<th class="n">{} sent</th>"#, esc(unit)),
        None => String::new(),
    };
    let best_head =
        if gaps.is_empty() { "" } else { r#"<th class="n">best of this size (bits)</th>"# };
    let _ = write!(
        h,
        r#"<section id="send-order"><h2>Send order: what is left unknown if the pass is cut short</h2>
<p class="note">The {k} returned images in the order to send them, each chosen for the largest drop in expected residual entropy{per_unit} given those before it; images that must be returned come first. The line is ER of the first j images sent{dashed}.{optima_note} Click a point to jump to its image's row below.</p>
<div class="cmp"><div>{svg}</div><div class="tablebox"><table><thead><tr><th class="n">send</th><th class="n">index</th><th>file</th><th class="n">ER after (bits)</th>{best_head}{cost_head}</tr></thead><tbody>"#,
        per_unit = if data.cost_unit.is_some() { " per unit of size" } else { "" },
        dashed = if gaps.is_empty() {
            ""
        } else {
            "; the dashed line the least ER that any j images could leave"
        },
    );
    for (j, p) in points.iter().enumerate().skip(1) {
        let Some(t) = ranks.get(j - 1).copied().flatten() else { continue };
        let file = data.images.iter().find(|i| i.index == t).map_or("", |i| i.file.as_str());
        let best = match (gaps.is_empty(), p.optimal_er_bits) {
            (true, _) => String::new(),
            (false, Some(o)) => format!(r#"<td class="n">{o:.3}</td>"#),
            (false, None) => r#"<td class="n">—</td>"#.to_owned(),
        };
        let cost = match (&data.cost_unit, p.cost) {
            (Some(_), Some(c)) => format!(r#"<td class="n">{c}</td>"#),
            (Some(_), None) => r#"<td class="n">—</td>"#.to_owned(),
            (None, _) => String::new(),
        };
        let _ = write!(
            h,
            r##"<tr><td class="n">{j}</td><td class="n"><a href="#row-{t}">{t}</a></td><td class="file">{}</td><td class="n">{:.3}</td>{best}{cost}</tr>"##,
            esc(file),
            p.er_bits
        );
    }
    h.push_str("</tbody></table></div></div></section>\n");
}
