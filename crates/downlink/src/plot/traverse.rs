//! The traverse figure: true units, classifications, posterior and returned images by image.

use super::colour::{self, MAX_STATES};
use super::error::{draw_err, PlotError};
use super::text::{self, Axis, INK};
use super::{render_png, render_svg};
use crate::Matrix;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// Size of the traverse figure in pixels.
const SIZE: (u32, u32) = (1000, 500);
/// Posteriors may exceed `[0, 1]` by this much (rounding) and are clamped when drawn.
const PROBABILITY_SLACK: f64 = 1e-6;

/// A traverse drawn image by image, after Fig. 3 of the seed paper.
///
/// The figure has a posterior panel on top (y axis "posterior probability": for two states the
/// probability of `state_names[1]`, otherwise one line per state) and, below it on the same
/// image axis, one row per kind of mark: the true unit as a coloured band (if `truth` is given),
/// the classifications as dots (coloured by state, and placed higher for higher state indices),
/// the returned images as triangles, and the comparison set as diamonds. The returned images are
/// also marked by faint vertical lines across the posterior panel. The legend sits on the right.
///
/// Nothing is written per image, so `T` may be in the thousands; up to 8 states are drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct TraverseFigure {
    /// Title printed on top.
    pub title: String,
    /// Name of each of the `d` states (units), in state-index order.
    pub state_names: Vec<String>,
    /// True state of each image (known in simulation), if any; `T` entries below `d`.
    pub truth: Option<Vec<usize>>,
    /// Classified state of each image, `None` for an image given as soft evidence; `T` entries.
    pub classification: Vec<Option<usize>>,
    /// Posterior marginals `P(X_t | all Y)`, `T x d`, each a probability in `[0, 1]`.
    pub posterior: Matrix,
    /// The images chosen for return (0-based, below `T`; order and repeats do not matter).
    pub selected: Vec<usize>,
    /// Name of the method that chose `selected` (legend and row label), e.g. `"optimal"`;
    /// empty for the generic "returned".
    pub selected_label: String,
    /// A second selection to compare with, and its name, e.g. `("periodic", [...])`.
    pub comparison: Option<(String, Vec<usize>)>,
}

/// Draws `fig` as an SVG document of 1000 x 500 pixels.
///
/// # Errors
/// [`PlotError`] naming the field when the figure is inconsistent: no images or no states
/// ([`PlotError::Empty`]), lengths that differ from the posterior's `T x d`
/// ([`PlotError::LengthMismatch`]), a state or image index out of range
/// ([`PlotError::IndexOutOfRange`]), a posterior entry that is not a probability
/// ([`PlotError::InvalidValue`]) or more than 8 states ([`PlotError::TooManyStates`]).
pub fn traverse_svg(fig: &TraverseFigure) -> Result<String, PlotError> {
    validate(fig)?;
    render_svg(SIZE, |root| draw(root, fig, Lines::Polyline))
}

/// Draws `fig` as a PNG image of 1000 x 500 pixels, text included (bundled font).
///
/// # Errors
/// As [`traverse_svg`], plus [`PlotError::Encode`] if PNG encoding fails.
pub fn traverse_png(fig: &TraverseFigure) -> Result<Vec<u8>, PlotError> {
    validate(fig)?;
    render_png(SIZE, |root| draw(root, fig, Lines::Segments))
}

/// Checks every field against `T = posterior.rows()` and `d = state_names.len()`.
fn validate(fig: &TraverseFigure) -> Result<(), PlotError> {
    let d = fig.state_names.len();
    let t = fig.posterior.rows();
    if d == 0 {
        return Err(PlotError::Empty { field: "state_names".into() });
    }
    if d > MAX_STATES {
        return Err(PlotError::TooManyStates { states: d, max: MAX_STATES });
    }
    if t == 0 {
        return Err(PlotError::Empty { field: "posterior".into() });
    }
    if fig.posterior.cols() != d {
        return Err(PlotError::LengthMismatch {
            field: "posterior columns".into(),
            expected: d,
            got: fig.posterior.cols(),
        });
    }
    for i in 0..t {
        for (s, &p) in fig.posterior.row(i).iter().enumerate() {
            if !(-PROBABILITY_SLACK..=1.0 + PROBABILITY_SLACK).contains(&p) {
                return Err(PlotError::InvalidValue {
                    field: format!("posterior[{i}][{s}]"),
                    value: p,
                    expected: "a probability in [0, 1]",
                });
            }
        }
    }
    let check_len = |field: &str, got: usize| {
        if got == t {
            Ok(())
        } else {
            Err(PlotError::LengthMismatch { field: field.into(), expected: t, got })
        }
    };
    let check_below = |field: &str, values: &mut dyn Iterator<Item = (usize, usize)>, limit| {
        for (position, value) in values {
            if value >= limit {
                return Err(PlotError::IndexOutOfRange {
                    field: field.into(),
                    position,
                    value,
                    limit,
                });
            }
        }
        Ok(())
    };
    check_len("classification", fig.classification.len())?;
    let classified = fig.classification.iter().enumerate();
    check_below("classification", &mut classified.filter_map(|(i, c)| c.map(|c| (i, c))), d)?;
    if let Some(truth) = &fig.truth {
        check_len("truth", truth.len())?;
        check_below("truth", &mut truth.iter().copied().enumerate(), d)?;
    }
    check_below("selected", &mut fig.selected.iter().copied().enumerate(), t)?;
    if let Some((_, comparison)) = &fig.comparison {
        check_below("comparison", &mut comparison.iter().copied().enumerate(), t)?;
    }
    Ok(())
}

/// What a row of the lower panel shows.
#[derive(Clone, Copy, PartialEq)]
enum Row {
    Truth,
    Classified,
    Selected,
    Comparison,
}

/// One legend line.
enum Entry {
    Header(String),
    Patch(RGBColor, String),
    Line(RGBColor, String),
    Dot(RGBColor, bool, String),
    Triangle(RGBColor, String),
    Diamond(RGBColor, String),
}

/// How posterior lines are drawn.
#[derive(Clone, Copy, PartialEq)]
enum Lines {
    /// One polyline per state (SVG: the viewer joins segments properly).
    Polyline,
    /// Separate segments (bitmaps: plotters' wide polylines grow spikes at sharp turns).
    Segments,
}

/// The points `(i, value(i))` for `i < t`, reduced to the first, lowest, highest and last of
/// each of `buckets` runs when `t` is much larger, which draws the same picture at that width.
fn envelope(t: usize, buckets: usize, value: impl Fn(usize) -> f64) -> Vec<(f64, f64)> {
    let buckets = buckets.max(1);
    if t <= 4 * buckets {
        return (0..t).map(|i| (i as f64, value(i))).collect();
    }
    let mut out = Vec::with_capacity(4 * buckets);
    for b in 0..buckets {
        let lo = b * t / buckets;
        let hi = ((b + 1) * t / buckets).max(lo + 1);
        let by_value = |a: &usize, b: &usize| value(*a).total_cmp(&value(*b));
        let lowest = (lo..hi).min_by(by_value).unwrap_or(lo);
        let highest = (lo..hi).max_by(by_value).unwrap_or(lo);
        let mut idx = [lo, lowest, highest, hi - 1];
        idx.sort_unstable();
        let mut last = None;
        for i in idx {
            if last != Some(i) {
                out.push((i as f64, value(i)));
                last = Some(i);
            }
        }
    }
    out
}

/// The bucket (pixel column, roughly) of image `i` of `t` when there are `buckets` of them.
fn bucket(i: usize, t: usize, buckets: usize) -> usize {
    (i as u128 * buckets as u128 / t as u128) as usize
}

/// Sorted image indices, keeping one per bucket when there are more images than buckets
/// (markers closer than a pixel would be drawn over each other anyway).
fn thin(sorted: &[usize], t: usize, buckets: usize) -> Vec<usize> {
    if t <= buckets {
        return sorted.to_vec();
    }
    let mut out: Vec<usize> = Vec::new();
    for &i in sorted {
        if out.last().is_none_or(|&j| bucket(j, t, buckets) != bucket(i, t, buckets)) {
            out.push(i);
        }
    }
    out
}

/// Runs `(first, end, state)` of equal true state; when there are many more runs than buckets,
/// runs of the most frequent state of each bucket instead (what a pixel column can show).
fn truth_runs(truth: &[usize], d: usize, buckets: usize) -> Vec<(usize, usize, usize)> {
    let runs = |states: &mut dyn Iterator<Item = (usize, usize, usize)>| {
        let mut out: Vec<(usize, usize, usize)> = Vec::new();
        for (a, b, s) in states {
            match out.last_mut() {
                Some(last) if last.2 == s && last.1 == a => last.1 = b,
                _ => out.push((a, b, s)),
            }
        }
        out
    };
    let exact = runs(&mut truth.iter().enumerate().map(|(i, &s)| (i, i + 1, s)));
    let t = truth.len();
    if exact.len() <= 2 * buckets {
        return exact;
    }
    let mut counts = vec![0usize; d];
    let mut per_bucket = Vec::with_capacity(buckets);
    let mut start = 0;
    while start < t {
        let b = bucket(start, t, buckets);
        let mut end = start;
        counts.iter_mut().for_each(|c| *c = 0);
        while end < t && bucket(end, t, buckets) == b {
            counts[truth[end]] += 1;
            end += 1;
        }
        let top = (0..d).max_by_key(|&s| (counts[s], std::cmp::Reverse(s))).unwrap_or(0);
        per_bucket.push((start, end, top));
        start = end;
    }
    runs(&mut per_bucket.into_iter())
}

/// Classification marks `(first, end, state)`, `None` for soft evidence: one per image, or
/// when there are more images than buckets, runs of the buckets in which a state (or soft
/// evidence) occurs at least once, drawn as bars so that no pixel column is left out.
fn classification_marks(c: &[Option<usize>], buckets: usize) -> Vec<(usize, usize, Option<usize>)> {
    let t = c.len();
    if t <= buckets {
        return c.iter().enumerate().map(|(i, &s)| (i, i + 1, s)).collect();
    }
    const SOFT: usize = 31; // bit s: state s (< 8); bit 31: soft evidence
    let key = |bit: usize| if bit == SOFT { None } else { Some(bit) };
    let mut open: [Option<(usize, usize)>; 32] = [None; 32];
    let mut out = Vec::new();
    let mut start = 0;
    while start < t {
        let b = bucket(start, t, buckets);
        let mut end = start;
        let mut seen = 0u32;
        while end < t && bucket(end, t, buckets) == b {
            seen |= 1 << c[end].unwrap_or(SOFT);
            end += 1;
        }
        for (bit, run) in open.iter_mut().enumerate() {
            if seen & (1 << bit) == 0 {
                if let Some((a, z)) = run.take() {
                    out.push((a, z, key(bit)));
                }
            } else {
                *run = Some(match *run {
                    Some((a, _)) => (a, end),
                    None => (start, end),
                });
            }
        }
        start = end;
    }
    for (bit, run) in open.iter().enumerate() {
        if let Some((a, z)) = *run {
            out.push((a, z, key(bit)));
        }
    }
    out
}

/// Marker colour of the comparison set.
const COMPARISON: RGBColor = RGBColor(0x6a, 0x3d, 0x9a);

/// Sorted, deduplicated image indices.
fn unique(v: &[usize]) -> Vec<usize> {
    let mut v = v.to_vec();
    v.sort_unstable();
    v.dedup();
    v
}

/// The corners of a diamond centred on `(x, y)` with half-diagonals `rx` and `ry`.
fn diamond<T>(x: T, y: T, rx: T, ry: T) -> Vec<(T, T)>
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Sub<Output = T>,
{
    vec![(x, y - ry), (x + rx, y), (x, y + ry), (x - rx, y)]
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &TraverseFigure,
    lines: Lines,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let t = fig.posterior.rows();
    let d = fig.state_names.len();
    let (w, _) = root.dim_in_pixel();
    let selected = unique(&fig.selected);
    let comparison = fig.comparison.as_ref().map(|(name, v)| (name.as_str(), unique(v)));

    // Title.
    let title_style = text::title_style();
    let title = text::fit(root, &fig.title, &title_style, w - 20)?;
    let title_h = if title.is_empty() { 12 } else { 42 };
    root.draw_text(&title, &title_style, (w as i32 / 2, 12)).map_err(draw_err)?;

    // Legend entries, to size the legend column.
    let states_drawn: Vec<usize> = if d == 2 { vec![1] } else { (0..d).collect() };
    let mut entries = vec![Entry::Header("unit".into())];
    for (s, name) in fig.state_names.iter().enumerate() {
        entries.push(Entry::Patch(colour::state(s), name.clone()));
    }
    entries.push(Entry::Header("posterior".into()));
    for &s in &states_drawn {
        entries.push(Entry::Line(colour::state(s), format!("P({} | all Y)", fig.state_names[s])));
    }
    entries.push(Entry::Header("images".into()));
    if fig.classification.iter().any(Option::is_some) {
        entries.push(Entry::Dot(INK, true, "classified (colour = unit)".into()));
    }
    if fig.classification.iter().any(Option::is_none) {
        entries.push(Entry::Dot(RGBColor(0x88, 0x88, 0x88), false, "soft evidence".into()));
    }
    let sel_name = if fig.selected_label.is_empty() { "returned" } else { &fig.selected_label };
    entries.push(Entry::Triangle(INK, format!("{sel_name} ({})", selected.len())));
    if let Some((name, v)) = &comparison {
        entries.push(Entry::Diamond(COMPARISON, format!("{name} ({})", v.len())));
    }
    let legend_style = text::style(text::LEGEND, HPos::Left, VPos::Center);
    let header_style = TextStyle::from(("sans-serif", text::LEGEND, FontStyle::Bold).into_font())
        .color(&INK)
        .pos(plotters::style::text_anchor::Pos::new(HPos::Left, VPos::Center));
    let mut legend_text_w = 0;
    for e in &mut entries {
        let (label, style) = match e {
            Entry::Header(l) => (l, &header_style),
            Entry::Patch(_, l)
            | Entry::Line(_, l)
            | Entry::Dot(_, _, l)
            | Entry::Triangle(_, l)
            | Entry::Diamond(_, l) => (l, &legend_style),
        };
        *label = text::fit(root, label, style, 220)?;
        legend_text_w = legend_text_w.max(text::width(root, label, style)?);
    }
    let swatch_w = 30;
    let legend_w = (legend_text_w + swatch_w + 30).max(140);

    // Rows of the lower panel, top to bottom, with their heights in row units.
    let mut rows: Vec<(Row, String, f64)> = Vec::new();
    if fig.truth.is_some() {
        rows.push((Row::Truth, "true unit".into(), 1.0));
    }
    rows.push((Row::Classified, "classified".into(), (0.35 * d as f64).max(1.0)));
    rows.push((Row::Selected, sel_name.to_owned(), 1.0));
    if let Some((name, _)) = &comparison {
        rows.push((Row::Comparison, (*name).to_owned(), 1.0));
    }
    let row_style = text::style(text::LEGEND, HPos::Right, VPos::Center);
    let mut row_label_w = 0;
    for (_, label, _) in &mut rows {
        *label = text::fit(root, label, &row_style, 160)?;
        row_label_w = row_label_w.max(text::width(root, label, &row_style)?);
    }
    // Same left label area in both panels, so that their image axes line up.
    let left_w = (row_label_w + 14).max(72);
    let units: f64 = rows.iter().map(|r| r.2).sum();
    let unit_px = 24.0;
    let x_axis_h = 50u32;
    let lower_h = (units * unit_px) as u32 + x_axis_h + 4;

    let body = root.margin(title_h, 6, 6, 6);
    let (bw, bh) = body.dim_in_pixel();
    let (plots, legend) = body.split_horizontally(bw - legend_w);
    let upper_h = bh.saturating_sub(lower_h).max(120);
    let (upper, lower) = plots.split_vertically(upper_h);

    let x_range = || {
        let ticks = text::index_ticks(t, 10).into_iter().map(|i| i as f64).collect();
        Axis::new(-0.5, t as f64 - 0.5, ticks)
    };
    let grid = RGBColor(0xdd, 0xdd, 0xdd);
    let tick_style = text::style(text::TICK, HPos::Center, VPos::Center);
    let axis_style = text::style(text::AXIS, HPos::Center, VPos::Center);

    // Upper panel: posterior probabilities.
    let y_lo = -0.03;
    let y_hi = 1.03;
    let mut top = ChartBuilder::on(&upper)
        .margin_top(4)
        .margin_bottom(8)
        .margin_right(14)
        .y_label_area_size(left_w)
        .build_cartesian_2d(x_range(), Axis::new(y_lo, y_hi, vec![0.0, 0.25, 0.5, 0.75, 1.0]))
        .map_err(draw_err)?;
    top.configure_mesh()
        .bold_line_style(grid)
        .axis_style(INK)
        .y_desc("posterior probability")
        .y_label_formatter(&|v| text::fixed(*v, 2))
        .label_style(tick_style.clone())
        .axis_desc_style(axis_style.clone())
        .draw()
        .map_err(draw_err)?;
    let plot_w = top.plotting_area().dim_in_pixel().0.max(1) as f64;
    let px_per_image = plot_w / t as f64;
    // Marks are thinned to about one per pixel column, so that the output stays small for long
    // traverses without changing the picture.
    let buckets = plot_w as usize;
    let selected = thin(&selected, t, buckets);
    let comparison = comparison.map(|(name, v)| (name, thin(&v, t, buckets)));
    let faint = INK.mix(0.28).stroke_width(1);
    top.draw_series(
        selected.iter().map(|&i| PathElement::new(vec![(i as f64, y_lo), (i as f64, y_hi)], faint)),
    )
    .map_err(draw_err)?;
    let line_w = if px_per_image >= 3.0 { 2 } else { 1 };
    for &s in &states_drawn {
        let c = colour::state(s);
        let points = envelope(t, plot_w as usize, |i| fig.posterior.get(i, s).clamp(0.0, 1.0));
        let style = c.stroke_width(line_w);
        match lines {
            Lines::Polyline => top.draw_series(LineSeries::new(points.iter().copied(), style)),
            Lines::Segments => top
                .draw_series(points.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style))),
        }
        .map_err(draw_err)?;
        if px_per_image >= 8.0 {
            top.draw_series(points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(draw_err)?;
        }
    }

    // Lower panel: one row per kind of mark.
    let mut bottom = ChartBuilder::on(&lower)
        .margin_right(14)
        .y_label_area_size(left_w)
        .x_label_area_size(x_axis_h)
        .build_cartesian_2d(x_range(), Axis::new(0.0, units, Vec::new()))
        .map_err(draw_err)?;
    bottom
        .configure_mesh()
        .bold_line_style(grid)
        .axis_style(INK)
        .disable_y_mesh()
        .y_labels(0)
        .x_desc("image index along the traverse")
        .x_label_formatter(&|v| format!("{}", v.round() as i64))
        .label_style(tick_style)
        .axis_desc_style(axis_style)
        .draw()
        .map_err(draw_err)?;
    let r_dot = (px_per_image * 0.4).clamp(1.5, 4.0) as i32;
    let (px0, py0) = bottom.backend_coord(&(-0.5, 0.0));
    let (px1, py1) = bottom.backend_coord(&(t as f64 - 0.5, units));
    let images_per_px = t as f64 / f64::from((px1 - px0).max(1));
    let units_per_px = units / f64::from((py0 - py1).max(1));
    let r_mark = (px_per_image * 0.5).clamp(3.0, 6.0) as i32;
    let mut top_y = units;
    for (i, (row, label, height)) in rows.iter().enumerate() {
        let centre = top_y - height / 2.0;
        if i > 0 {
            bottom
                .draw_series(std::iter::once(PathElement::new(
                    vec![(-0.5, top_y), (t as f64 - 0.5, top_y)],
                    grid,
                )))
                .map_err(draw_err)?;
        }
        let (lx, ly) = bottom.backend_coord(&(-0.5, centre));
        root.draw_text(label, &row_style, (lx - 8, ly)).map_err(draw_err)?;
        match row {
            Row::Truth => {
                let truth = fig.truth.as_deref().unwrap_or(&[]);
                bottom
                    .draw_series(truth_runs(truth, d, buckets).into_iter().map(|(a, b, s)| {
                        Rectangle::new(
                            [(a as f64 - 0.5, centre - 0.3), (b as f64 - 0.5, centre + 0.3)],
                            colour::state(s).filled(),
                        )
                    }))
                    .map_err(draw_err)?;
            }
            Row::Classified => {
                let lane = |s: usize| {
                    if d == 1 {
                        centre
                    } else {
                        let span = height - 0.45;
                        centre - span / 2.0 + span * s as f64 / (d - 1) as f64
                    }
                };
                let soft = RGBColor(0x88, 0x88, 0x88);
                let marks = classification_marks(&fig.classification, buckets);
                if t <= buckets {
                    bottom
                        .draw_series(marks.into_iter().map(|(i, _, c)| match c {
                            Some(s) => {
                                Circle::new((i as f64, lane(s)), r_dot, colour::state(s).filled())
                            }
                            None => Circle::new((i as f64, centre), r_dot, soft.stroke_width(1)),
                        }))
                        .map_err(draw_err)?;
                } else {
                    // Bars as tall as a dot, in data units from the panel's pixel scale.
                    let half = f64::from(r_dot) * units_per_px;
                    bottom
                        .draw_series(marks.into_iter().map(|(a, z, c)| {
                            let (y, colour) = match c {
                                Some(s) => (lane(s), colour::state(s)),
                                None => (centre, soft),
                            };
                            Rectangle::new(
                                [(a as f64 - 0.5, y - half), (z as f64 - 0.5, y + half)],
                                colour.filled(),
                            )
                        }))
                        .map_err(draw_err)?;
                }
            }
            Row::Selected => {
                bottom
                    .draw_series(selected.iter().map(|&i| {
                        TriangleMarker::new((i as f64, centre), r_mark + 1, INK.filled())
                    }))
                    .map_err(draw_err)?;
            }
            Row::Comparison => {
                let v = comparison.as_ref().map(|c| c.1.as_slice()).unwrap_or(&[]);
                // Marker half-diagonals in data units, from the panel's pixel scale.
                let rx = f64::from(r_mark) * images_per_px;
                let ry = f64::from(r_mark) * units_per_px;
                bottom
                    .draw_series(v.iter().map(|&i| {
                        Polygon::new(diamond(i as f64, centre, rx, ry), COMPARISON.filled())
                    }))
                    .map_err(draw_err)?;
            }
        }
        top_y -= height;
    }

    // Legend, top-aligned with the posterior panel.
    let line_h = 20;
    let pad = 8;
    let legend_h = entries.len() as i32 * line_h + 2 * pad;
    let (x0, y0) = (10, 4);
    legend
        .draw(&Rectangle::new(
            [(x0, y0), (legend_w as i32 - 4, y0 + legend_h)],
            INK.mix(0.5).stroke_width(1),
        ))
        .map_err(draw_err)?;
    let sx = x0 + pad;
    for (k, e) in entries.iter().enumerate() {
        let y = y0 + pad + k as i32 * line_h + line_h / 2;
        let tx = sx + swatch_w as i32;
        match e {
            Entry::Header(l) => {
                legend.draw_text(l, &header_style, (sx, y)).map_err(draw_err)?;
                continue;
            }
            Entry::Patch(c, _) => {
                legend.draw(&Rectangle::new([(sx + 4, y - 6), (sx + 20, y + 6)], c.filled()))
            }
            Entry::Line(c, _) => {
                legend.draw(&PathElement::new(vec![(sx, y), (sx + 24, y)], c.stroke_width(2)))
            }
            Entry::Dot(c, true, _) => legend.draw(&Circle::new((sx + 12, y), 4, c.filled())),
            Entry::Dot(c, false, _) => {
                legend.draw(&Circle::new((sx + 12, y), 4, c.stroke_width(1)))
            }
            Entry::Triangle(c, _) => legend.draw(&TriangleMarker::new((sx + 12, y), 6, c.filled())),
            Entry::Diamond(c, _) => {
                legend.draw(&Polygon::new(diamond(sx + 12, y, 6, 6), c.filled()))
            }
        }
        .map_err(draw_err)?;
        let label = match e {
            Entry::Header(l)
            | Entry::Patch(_, l)
            | Entry::Line(_, l)
            | Entry::Dot(_, _, l)
            | Entry::Triangle(_, l)
            | Entry::Diamond(_, l) => l,
        };
        legend.draw_text(label, &legend_style, (tx, y)).map_err(draw_err)?;
    }
    Ok(())
}
