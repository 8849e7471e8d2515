//! Inline SVG charts: the traverse (after Fig. 9 of the seed paper) and the comparison of
//! residual entropies. Everything is drawn in a `viewBox` and scales with the page.

use super::html::esc;
use super::palette::{self, INK, MUTED, RETURNED, UNKNOWN};
use super::validate::View;
use super::ReportData;
use std::fmt::Write;

/// Width of the traverse chart's `viewBox` (CSS pixels at full page width).
const WIDTH: f64 = 1140.0;
/// Left margin: row labels and tick labels.
const LEFT: f64 = 172.0;
/// Right margin.
const RIGHT: f64 = 12.0;
/// Height of one posterior (or entropy) track.
const TRACK_H: f64 = 46.0;
/// Gap between tracks.
const TRACK_GAP: f64 = 10.0;
/// Height of a band or mark row.
const ROW_H: f64 = 12.0;
/// Gap between rows.
const ROW_GAP: f64 = 6.0;
/// Top of the first track (above it: the returned-image markers).
const TRACKS_TOP: f64 = 46.0;
/// Hover areas with tool tips are drawn when there are at most this many columns.
const MAX_TOOLTIP_COLUMNS: usize = 1000;
/// At most this many other methods get a row of their picks.
const MAX_COMPARISON_ROWS: usize = 4;

/// Formats a coordinate with one decimal.
fn c(v: f64) -> String {
    format!("{v:.1}")
}

/// One drawn column of the chart: one image, or several neighbouring images binned together.
struct Column {
    /// Positions `lo..hi` in `data.images`.
    lo: usize,
    hi: usize,
    /// Bin number (consecutive bins touch).
    bin: usize,
    x0: f64,
    x1: f64,
    posterior: Vec<f64>,
    class_state: Option<usize>,
    viterbi: usize,
    truth: Option<usize>,
    mismatch: bool,
    h_before: f64,
    h_after: f64,
}

/// Most frequent value (ties to the smallest); `None` if there is none.
fn mode(values: impl Iterator<Item = usize>, d: usize) -> Option<usize> {
    let mut counts = vec![0usize; d];
    for v in values {
        counts[v] += 1;
    }
    let best = (0..d).max_by(|&a, &b| counts[a].cmp(&counts[b]).then(b.cmp(&a)))?;
    (counts[best] > 0).then_some(best)
}

/// The x geometry of the chart: image index to pixels.
struct Scale {
    first: usize,
    span: usize,
    plot_w: f64,
}

impl Scale {
    fn new(data: &ReportData) -> Scale {
        let first = data.images[0].index;
        let last = data.images[data.images.len() - 1].index;
        Scale { first, span: last - first + 1, plot_w: WIDTH - LEFT - RIGHT }
    }

    /// Width of one image index.
    fn cell(&self) -> f64 {
        self.plot_w / self.span as f64
    }

    /// Centre of image `index`.
    fn x(&self, index: usize) -> f64 {
        LEFT + ((index - self.first) as f64 + 0.5) * self.cell()
    }
}

/// Groups the images into at most one column per pixel.
fn columns(data: &ReportData, view: &View, scale: &Scale) -> Vec<Column> {
    let d = data.states.len();
    let n_bins = scale.span.min(scale.plot_w.floor() as usize).max(1);
    let bin_w = scale.plot_w / n_bins as f64;
    let bin_of = |index: usize| ((index - scale.first) * n_bins / scale.span).min(n_bins - 1);
    let mut out = Vec::new();
    let mut lo = 0;
    while lo < data.images.len() {
        let bin = bin_of(data.images[lo].index);
        let mut hi = lo + 1;
        while hi < data.images.len() && bin_of(data.images[hi].index) == bin {
            hi += 1;
        }
        let imgs = &data.images[lo..hi];
        let n = imgs.len() as f64;
        let posterior =
            (0..d).map(|s| imgs.iter().map(|i| i.posterior[s]).sum::<f64>() / n).collect();
        out.push(Column {
            lo,
            hi,
            bin,
            x0: LEFT + bin as f64 * bin_w,
            x1: LEFT + (bin + 1) as f64 * bin_w,
            posterior,
            class_state: mode(view.class_state[lo..hi].iter().flatten().copied(), d),
            viterbi: mode(imgs.iter().map(|i| i.viterbi), d).unwrap_or(0),
            truth: mode(imgs.iter().filter_map(|i| i.truth), d),
            mismatch: imgs.iter().any(|i| i.truth.is_some_and(|t| t != i.viterbi)),
            h_before: imgs.iter().map(|i| i.entropy_before_bits).sum::<f64>() / n,
            h_after: imgs.iter().map(|i| i.entropy_after_bits).sum::<f64>() / n,
        });
        lo = hi;
    }
    out
}

/// A step-shaped filled area over the columns, `value` mapped to `[top + h, top]` by
/// `value / max`; runs of touching columns form one closed sub-path each.
fn step_area(
    cols: &[Column],
    top: f64,
    h: f64,
    max: f64,
    value: impl Fn(&Column) -> f64,
) -> String {
    let base = top + h;
    let y = |v: f64| top + h - (v / max).clamp(0.0, 1.0) * h;
    let mut d = String::new();
    let mut i = 0;
    while i < cols.len() {
        let _ = write!(d, "M{} {}", c(cols[i].x0), c(base));
        let mut j = i;
        loop {
            let v = y(value(&cols[j]));
            let _ = write!(d, "L{} {}L{} {}", c(cols[j].x0), c(v), c(cols[j].x1), c(v));
            if j + 1 < cols.len() && cols[j + 1].bin == cols[j].bin + 1 {
                j += 1;
            } else {
                break;
            }
        }
        let _ = write!(d, "L{} {}Z", c(cols[j].x1), c(base));
        i = j + 1;
    }
    d
}

/// Rectangles of one colour per run of touching columns with the same `key`.
fn band(
    svg: &mut String,
    cols: &[Column],
    top: f64,
    h: f64,
    key: impl Fn(&Column) -> Option<usize>,
) {
    let mut i = 0;
    while i < cols.len() {
        let k = key(&cols[i]);
        let mut j = i;
        while j + 1 < cols.len() && cols[j + 1].bin == cols[j].bin + 1 && key(&cols[j + 1]) == k {
            j += 1;
        }
        let fill = k.map_or(UNKNOWN, palette::state);
        let _ = write!(
            svg,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}"/>"#,
            c(cols[i].x0),
            c(top),
            c(cols[j].x1 - cols[i].x0),
            c(h)
        );
        i = j + 1;
    }
}

/// A right-aligned row label in the left margin.
fn row_label(svg: &mut String, text: &str, y_mid: f64) {
    let _ = write!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="end" dominant-baseline="middle" class="lbl">{}</text>"#,
        c(LEFT - 8.0),
        c(y_mid),
        esc(text)
    );
}

/// A "nice" tick step (1, 2, 2.5 or 5 times a power of ten) giving about `target` ticks.
pub(crate) fn nice_step(range: f64, target: f64) -> f64 {
    if range <= 0.0 || !range.is_finite() {
        return 1.0;
    }
    let raw = range / target;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm <= 1.0 {
        1.0
    } else if norm <= 2.0 {
        2.0
    } else if norm <= 2.5 {
        2.5
    } else if norm <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Tool tip of one column.
fn tooltip(data: &ReportData, view: &View, col: &Column) -> String {
    let imgs = &data.images[col.lo..col.hi];
    let post = |p: &[f64]| {
        data.states
            .iter()
            .zip(p)
            .map(|(s, v)| format!("{s} {v:.2}"))
            .collect::<Vec<_>>()
            .join(" · ")
    };
    if let [img] = imgs {
        let mut t =
            format!("image {} — {}\nclassified: {}", img.index, img.file, img.classification);
        if let Some(p) = view.class_prob[col.lo] {
            let _ = write!(t, " (p = {p:.2})");
        }
        let _ = write!(
            t,
            "\nposterior: {}\nViterbi: {}",
            post(&img.posterior),
            data.states[img.viterbi]
        );
        if let Some(tr) = img.truth {
            let _ = write!(t, " · truth: {}", data.states[tr]);
        }
        let _ = write!(
            t,
            "\nentropy: {:.3} → {:.3} bits",
            img.entropy_before_bits, img.entropy_after_bits
        );
        if img.selected {
            let _ = write!(t, "\nRETURNED by {}", data.method);
        }
        t
    } else {
        let first = imgs[0].index;
        let last = imgs[imgs.len() - 1].index;
        let mut t = format!(
            "images {first}–{last} ({} images in this column)\nmean posterior: {}\nmean entropy: \
             {:.3} → {:.3} bits",
            imgs.len(),
            post(&col.posterior),
            col.h_before,
            col.h_after
        );
        let returned: Vec<String> =
            imgs.iter().filter(|i| i.selected).map(|i| i.index.to_string()).collect();
        if !returned.is_empty() {
            let _ = write!(t, "\nRETURNED: {}", returned.join(", "));
        }
        t
    }
}

/// The traverse chart as an inline `<svg>` element.
pub(crate) fn traverse(data: &ReportData, view: &View) -> String {
    let d = data.states.len();
    let scale = Scale::new(data);
    let cols = columns(data, view, &scale);
    let comparisons: Vec<_> =
        data.scores.iter().filter(|s| s.method != data.method).take(MAX_COMPARISON_ROWS).collect();

    // Vertical layout.
    let post_top = TRACKS_TOP;
    let post_bottom = post_top + d as f64 * TRACK_H + (d as f64 - 1.0) * TRACK_GAP;
    let ent_top = post_bottom + 14.0;
    let ent_bottom = ent_top + TRACK_H;
    let mut y = ent_bottom + 14.0;
    let class_y = y;
    y += ROW_H + ROW_GAP;
    let viterbi_y = y;
    y += ROW_H + ROW_GAP;
    let truth_y = y;
    if view.has_truth {
        y += ROW_H + ROW_GAP;
    }
    let mismatch_y = y;
    if view.has_truth {
        y += ROW_H + ROW_GAP;
    }
    let comparison_y = y;
    y += comparisons.len() as f64 * (ROW_H + ROW_GAP);
    let rows_bottom = y - ROW_GAP;
    let axis_y = rows_bottom + 8.0;
    let height = axis_y + 44.0;

    let mut svg = String::with_capacity(64 * 1024);
    let _ = write!(
        svg,
        r#"<svg class="chart" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img" aria-label="{label}">"#,
        w = WIDTH,
        h = c(height),
        label = esc(&format!(
            "Traverse of {} images: posterior per state, entropy, classification, Viterbi labels{} \
             and the {} images returned by {}",
            data.images.len(),
            if view.has_truth { ", truth" } else { "" },
            view.selected.len(),
            data.method
        ))
    );

    // Returned images: a faint band behind everything.
    let sel_w = scale.cell().max(2.0);
    for &idx in &view.selected {
        let _ = write!(
            svg,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{RETURNED}" fill-opacity="0.07"/>"#,
            c(scale.x(idx) - sel_w / 2.0),
            c(post_top - 4.0),
            c(sel_w),
            c(rows_bottom - post_top + 4.0)
        );
    }

    // Posterior tracks.
    let _ = write!(
        svg,
        r#"<text transform="translate(14 {m}) rotate(-90)" text-anchor="middle" class="axt">P(state |</text><text transform="translate(28 {m}) rotate(-90)" text-anchor="middle" class="axt">all classifications)</text>"#,
        m = c((post_top + post_bottom) / 2.0)
    );
    for s in 0..d {
        let top = post_top + s as f64 * (TRACK_H + TRACK_GAP);
        let colour = palette::state(s);
        let _ = write!(
            svg,
            r##"<rect x="{l}" y="{t}" width="{w}" height="{h}" fill="#f6f8fa"/><line x1="{l}" x2="{r}" y1="{m}" y2="{m}" class="grid"/>"##,
            l = c(LEFT),
            t = c(top),
            w = c(scale.plot_w),
            h = c(TRACK_H),
            r = c(LEFT + scale.plot_w),
            m = c(top + TRACK_H / 2.0)
        );
        let _ = write!(
            svg,
            r#"<path d="{}" fill="{colour}" fill-opacity="0.85"/>"#,
            step_area(&cols, top, TRACK_H, 1.0, |col| col.posterior[s])
        );
        let _ = write!(
            svg,
            r#"<line x1="{l}" x2="{r}" y1="{b}" y2="{b}" stroke="{MUTED}" stroke-width="0.6"/>"#,
            l = c(LEFT),
            r = c(LEFT + scale.plot_w),
            b = c(top + TRACK_H)
        );
        // Name with a swatch, and the 0 / 1 ticks.
        let _ = write!(
            svg,
            r#"<rect x="{sx}" y="{sy}" width="10" height="10" fill="{colour}"/><text x="{tx}" y="{ty}" text-anchor="end" dominant-baseline="middle" class="trk">{name}</text><text x="{kx}" y="{k1}" text-anchor="end" dominant-baseline="hanging" class="tick">1</text><text x="{kx}" y="{k0}" text-anchor="end" class="tick">0</text>"#,
            sx = c(LEFT - 40.0),
            sy = c(top + TRACK_H / 2.0 - 5.0),
            tx = c(LEFT - 46.0),
            ty = c(top + TRACK_H / 2.0),
            name = esc(&data.states[s]),
            kx = c(LEFT - 5.0),
            k1 = c(top),
            k0 = c(top + TRACK_H)
        );
    }

    // Entropy track.
    let h_max = (d as f64).log2().max(f64::MIN_POSITIVE);
    let _ = write!(
        svg,
        r##"<rect x="{l}" y="{t}" width="{w}" height="{h}" fill="#f6f8fa"/><path d="{before}" fill="#c5ccd3"/><path d="{after}" fill="{MUTED}" fill-opacity="0.9"/><line x1="{l}" x2="{r}" y1="{b}" y2="{b}" stroke="{MUTED}" stroke-width="0.6"/>"##,
        l = c(LEFT),
        t = c(ent_top),
        w = c(scale.plot_w),
        h = c(TRACK_H),
        r = c(LEFT + scale.plot_w),
        b = c(ent_bottom),
        before = step_area(&cols, ent_top, TRACK_H, h_max, |col| col.h_before),
        after = step_area(&cols, ent_top, TRACK_H, h_max, |col| col.h_after),
    );
    let _ = write!(
        svg,
        r##"<text x="{tx}" y="{t1}" text-anchor="end" class="trk">entropy (bits)</text><rect x="{sx1}" y="{sy}" width="9" height="9" fill="#c5ccd3"/><text x="{tx1}" y="{t2}" text-anchor="end" class="lbl">before</text><rect x="{sx2}" y="{sy}" width="9" height="9" fill="{MUTED}"/><text x="{tx2}" y="{t2}" text-anchor="end" class="lbl">after</text><text x="{kx}" y="{k1}" text-anchor="end" dominant-baseline="hanging" class="tick">{hm:.2}</text><text x="{kx}" y="{k0}" text-anchor="end" class="tick">0</text>"##,
        tx = c(LEFT - 30.0),
        t1 = c(ent_top + 17.0),
        sx1 = c(LEFT - 136.0),
        tx1 = c(LEFT - 86.0),
        sx2 = c(LEFT - 78.0),
        tx2 = c(LEFT - 30.0),
        sy = c(ent_top + 26.0),
        t2 = c(ent_top + 34.0),
        kx = c(LEFT - 5.0),
        k1 = c(ent_top),
        k0 = c(ent_bottom),
        hm = h_max
    );

    // Classification marks: a narrower mark per column while columns are wide enough to show
    // gaps between them, a full column otherwise.
    row_label(&mut svg, "classification", class_y + ROW_H / 2.0);
    for col in &cols {
        let w = col.x1 - col.x0;
        let (x, mw) = if w >= 4.0 { (col.x0 + w * 0.15, w * 0.7) } else { (col.x0, w) };
        let fill = col.class_state.map_or(UNKNOWN, palette::state);
        let _ = write!(
            svg,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}"/>"#,
            c(x),
            c(class_y),
            c(mw),
            c(ROW_H)
        );
    }
    row_label(&mut svg, "Viterbi (most likely)", viterbi_y + ROW_H / 2.0);
    band(&mut svg, &cols, viterbi_y, ROW_H, |col| Some(col.viterbi));
    if view.has_truth {
        row_label(&mut svg, "truth", truth_y + ROW_H / 2.0);
        band(&mut svg, &cols, truth_y, ROW_H, |col| col.truth);
        row_label(&mut svg, "Viterbi ≠ truth", mismatch_y + ROW_H / 2.0);
        let _ = write!(
            svg,
            r#"<line x1="{l}" x2="{r}" y1="{m}" y2="{m}" stroke="{UNKNOWN}" stroke-width="1"/>"#,
            l = c(LEFT),
            r = c(LEFT + scale.plot_w),
            m = c(mismatch_y + ROW_H / 2.0)
        );
        for col in cols.iter().filter(|col| col.mismatch) {
            let w = (col.x1 - col.x0).max(1.5);
            let _ = write!(
                svg,
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{INK}"/>"#,
                c((col.x0 + col.x1) / 2.0 - w * 0.35),
                c(mismatch_y + 1.0),
                c(w * 0.7),
                c(ROW_H - 2.0)
            );
        }
    }
    for (k, score) in comparisons.iter().enumerate() {
        let top = comparison_y + k as f64 * (ROW_H + ROW_GAP);
        row_label(&mut svg, &format!("{} would return", score.method), top + ROW_H / 2.0);
        let _ = write!(
            svg,
            r#"<line x1="{l}" x2="{r}" y1="{m}" y2="{m}" stroke="{UNKNOWN}" stroke-width="1"/>"#,
            l = c(LEFT),
            r = c(LEFT + scale.plot_w),
            m = c(top + ROW_H / 2.0)
        );
        for &idx in &score.selected {
            let x = scale.x(idx);
            let _ = write!(
                svg,
                r#"<path d="M{} {}L{} {}L{} {}L{} {}Z" fill="{MUTED}"/>"#,
                c(x),
                c(top),
                c(x + 5.0),
                c(top + ROW_H / 2.0),
                c(x),
                c(top + ROW_H),
                c(x - 5.0),
                c(top + ROW_H / 2.0)
            );
        }
    }

    // X axis.
    let step = nice_step(scale.span as f64, 12.0).max(1.0).round() as usize;
    let last = scale.first + scale.span - 1;
    let _ = write!(
        svg,
        r#"<line x1="{l}" x2="{r}" y1="{a}" y2="{a}" stroke="{MUTED}"/>"#,
        l = c(LEFT),
        r = c(LEFT + scale.plot_w),
        a = c(axis_y)
    );
    let mut tick = scale.first.div_ceil(step) * step;
    while tick <= last {
        let x = scale.x(tick);
        let _ = write!(
            svg,
            r#"<line x1="{x}" x2="{x}" y1="{a}" y2="{b}" stroke="{MUTED}"/><text x="{x}" y="{t}" text-anchor="middle" class="tick">{tick}</text>"#,
            x = c(x),
            a = c(axis_y),
            b = c(axis_y + 4.0),
            t = c(axis_y + 15.0)
        );
        tick += step;
    }
    let _ = write!(
        svg,
        r#"<text x="{}" y="{}" text-anchor="middle" class="axt">image index along the traverse</text>"#,
        c(LEFT + scale.plot_w / 2.0),
        c(axis_y + 34.0)
    );

    // Hover areas (CSS darkens the column under the pointer; the title is the tool tip).
    if cols.len() <= MAX_TOOLTIP_COLUMNS {
        for col in &cols {
            let _ = write!(
                svg,
                r#"<rect class="hov" x="{}" y="{}" width="{}" height="{}"><title>{}</title></rect>"#,
                c(col.x0),
                c(post_top),
                c(col.x1 - col.x0),
                c(rows_bottom - post_top),
                esc(&tooltip(data, view, col))
            );
        }
    }

    // Returned images: a line across the tracks and a linked marker on top.
    row_label(&mut svg, &format!("returned by {}", data.method), 30.0);
    let label_every = view.selected.len() <= 60;
    // (centre, half width) of the last index label drawn; labels are about 6.2 px per digit.
    let mut last_label = (f64::NEG_INFINITY, 0.0);
    for &idx in &view.selected {
        let x = scale.x(idx);
        let _ = write!(
            svg,
            r#"<line x1="{x}" x2="{x}" y1="{t}" y2="{b}" stroke="{RETURNED}" stroke-width="1" stroke-opacity="0.6"/>"#,
            x = c(x),
            t = c(post_top - 4.0),
            b = c(rows_bottom)
        );
        let pos = data.images.iter().position(|i| i.index == idx).unwrap_or(0);
        let file = &data.images[pos].file;
        let _ = write!(
            svg,
            r##"<a href="#row-{idx}"><path d="M{} 24L{} 24L{} 38Z" fill="{RETURNED}"><title>returned: image {idx} — {}</title></path>"##,
            c(x - 6.0),
            c(x + 6.0),
            c(x),
            esc(file)
        );
        let half = 3.1 * idx.to_string().len() as f64 + 2.0;
        if label_every && x - last_label.0 >= last_label.1 + half {
            let _ = write!(
                svg,
                r#"<text x="{}" y="19" text-anchor="middle" class="mk">{idx}</text>"#,
                c(x)
            );
            last_label = (x, half);
        }
        svg.push_str("</a>");
    }
    svg.push_str("</svg>");
    svg
}

/// The residual entropy comparison as horizontal bars: the empty set, then every score's
/// expected value (solid) and, when known, its realised value (a thinner bar below).
pub(crate) fn er_bars(data: &ReportData) -> String {
    const W: f64 = 540.0;
    const L: f64 = 118.0;
    const R: f64 = 70.0;
    const ROW: f64 = 34.0;
    const TOP: f64 = 8.0;
    let any_realised = data.scores.iter().any(|s| s.realised_residual_entropy_bits.is_some());
    let mut rows: Vec<(String, f64, Option<f64>, &str)> =
        vec![("nothing returned".into(), data.prior_residual_entropy_bits, None, "#d0d7de")];
    for s in &data.scores {
        let colour = if s.method == data.method { INK } else { "#8c959f" };
        rows.push((
            s.method.clone(),
            s.expected_residual_entropy_bits,
            s.realised_residual_entropy_bits,
            colour,
        ));
    }
    let max = rows.iter().flat_map(|r| [r.1, r.2.unwrap_or(0.0)]).fold(0.0f64, f64::max).max(1e-9);
    let step = nice_step(max, 5.0);
    let top_tick = (max / step).ceil() * step;
    let pw = W - L - R;
    let x = |v: f64| L + v / top_tick * pw;
    let axis_y = TOP + rows.len() as f64 * ROW + 4.0;
    let height = axis_y + 40.0;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r#"<svg class="bars" viewBox="0 0 {W} {h}" width="{W}" height="{h}" role="img" aria-label="residual entropy per method">"#,
        h = c(height)
    );
    let mut tick = 0.0;
    while tick <= top_tick + step * 1e-9 {
        let _ = write!(
            svg,
            r#"<line x1="{x}" x2="{x}" y1="{t}" y2="{a}" class="grid"/><text x="{x}" y="{ty}" text-anchor="middle" class="tick">{v}</text>"#,
            x = c(x(tick)),
            t = c(TOP),
            a = c(axis_y),
            ty = c(axis_y + 14.0),
            v = trim_number(tick)
        );
        tick += step;
    }
    for (k, (name, expected, realised, colour)) in rows.iter().enumerate() {
        let top = TOP + k as f64 * ROW;
        let bar_h = if any_realised { 15.0 } else { 20.0 };
        let bold = if *name == data.method { " bold" } else { "" };
        let _ = write!(
            svg,
            r#"<text x="{lx}" y="{ly}" text-anchor="end" dominant-baseline="middle" class="lbl{bold}">{n}</text><rect x="{L}" y="{t}" width="{w}" height="{bar_h}" fill="{colour}"><title>{n}: expected residual entropy {e:.3} bits</title></rect><text x="{vx}" y="{ly}" dominant-baseline="middle" class="val{bold}">{e:.2}</text>"#,
            lx = c(L - 8.0),
            ly = c(top + bar_h / 2.0 + 2.0),
            n = esc(name),
            t = c(top + 2.0),
            w = c(x(*expected) - L),
            vx = c(x(*expected) + 5.0),
            e = expected
        );
        if let Some(r) = realised {
            let _ = write!(
                svg,
                r#"<rect x="{L}" y="{t}" width="{w}" height="8" fill="{colour}" fill-opacity="0.3" stroke="{colour}" stroke-width="1"><title>{n}: realised residual entropy {r:.3} bits</title></rect><text x="{vx}" y="{ty}" dominant-baseline="middle" class="val small">{r:.2}</text>"#,
                t = c(top + 20.0),
                w = c((x(*r) - L).max(0.5)),
                n = esc(name),
                vx = c(x(*r) + 5.0),
                ty = c(top + 24.5)
            );
        }
    }
    let _ = write!(
        svg,
        r#"<line x1="{L}" x2="{r}" y1="{a}" y2="{a}" stroke="{MUTED}"/><text x="{m}" y="{t}" text-anchor="middle" class="axt">residual entropy (bits), lower is better</text></svg>"#,
        r = c(L + pw),
        a = c(axis_y),
        m = c(L + pw / 2.0),
        t = c(axis_y + 32.0)
    );
    svg
}

/// A tick value without trailing zeros (`2.5`, `10`).
fn trim_number(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        approx::assert_abs_diff_eq!(nice_step(60.0, 12.0), 5.0, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(nice_step(1000.0, 12.0), 100.0, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(nice_step(30.0, 5.0), 10.0, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(nice_step(12.0, 5.0), 2.5, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(nice_step(0.0, 5.0), 1.0, epsilon = 1e-12);
        assert_eq!(trim_number(2.5), "2.5");
        assert_eq!(trim_number(10.0), "10");
    }

    #[test]
    fn mode_ties_go_to_the_smallest_state() {
        assert_eq!(mode([2, 1, 2, 1].into_iter(), 3), Some(1));
        assert_eq!(mode([2, 2, 0].into_iter(), 3), Some(2));
        assert_eq!(mode(std::iter::empty(), 3), None);
    }
}
