//! The heat map of a figure of merit over a two-parameter grid, with a colour bar.

use super::error::{draw_err, PlotError};
use super::text::{self, Axis, INK};
use super::{render_png, render_svg, rgb};
use crate::chart::palette::{self, ColourScale as Scale};
use crate::chart::ticks;
use crate::chart::ChartError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

/// Size of the heat map in pixels.
const SIZE: (u32, u32) = (800, 600);

/// A value over a grid of two parameters, after Fig. 5 of the seed paper.
///
/// Each cell `values[iy][ix]` is drawn as a rectangle centred on `(xs[ix], ys[iy])`, coloured by
/// its value: viridis (dark = low, bright = high) or, when `diverging_at` is given, blue below
/// that value, white at it and red above (symmetric about it, e.g. `Some(1.0)` for a ratio).
/// A colour bar on the right gives the scale. Cells with a `NaN` value have no data: they are
/// drawn grey with a cross, and a note under the map says how many there are.
///
/// Cells are drawn with equal widths (and equal heights) whatever the spacing of `xs` and `ys`,
/// and the tick labels give the cell centres, so an uneven (e.g. logarithmic) grid reads
/// correctly. When the cells are large enough, each one also shows its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    /// Title printed on top.
    pub title: String,
    /// Description of the x axis, with units, e.g. `"transition probability P(X_t != X_{t-1})"`.
    pub x_label: String,
    /// Description of the y axis, with units.
    pub y_label: String,
    /// Description of the colour bar, with units, e.g.
    /// `"variance of inter-sample distance (images^2)"`.
    pub colour_label: String,
    /// Column centres, finite and strictly ascending.
    pub xs: Vec<f64>,
    /// Row centres, finite and strictly ascending (drawn bottom to top).
    pub ys: Vec<f64>,
    /// `values[iy][ix]`, `ys.len()` rows of `xs.len()` entries; `NaN` = no data, never infinite.
    pub values: Vec<Vec<f64>>,
    /// Centre of a diverging colour scale (white there), or `None` for a sequential scale.
    pub diverging_at: Option<f64>,
}

/// Draws `map` as an SVG document of 800 x 600 pixels.
///
/// # Errors
/// [`PlotError::Chart`] with [`ChartError::Empty`] for no columns or rows,
/// [`ChartError::LengthMismatch`] when `values` is not `ys.len() x xs.len()`,
/// [`ChartError::NotAscending`] or [`ChartError::InvalidValue`] for bad grid coordinates,
/// [`ChartError::InvalidValue`] for an infinite value or centre, and [`ChartError::NoData`]
/// when every value is `NaN`.
///
/// ```
/// use downlink_report::chart::ChartError;
/// use downlink_report::plot::{heatmap_svg, Heatmap, PlotError};
/// let map = Heatmap {
///     title: "Ratio to periodic".into(),
///     x_label: "transition probability".into(),
///     y_label: "error probability".into(),
///     colour_label: "variance ratio".into(),
///     xs: vec![0.05, 0.1, 0.2],
///     ys: vec![0.1, 0.3],
///     values: vec![vec![0.5, 0.8, f64::NAN], vec![1.0, 1.2, 1.5]],
///     diverging_at: Some(1.0),
/// };
/// let svg = heatmap_svg(&map).unwrap();
/// assert!(svg.contains("Ratio to periodic") && svg.contains("no data"));
///
/// let empty = Heatmap { values: vec![vec![f64::NAN; 3]; 2], ..map };
/// assert!(matches!(heatmap_svg(&empty), Err(PlotError::Chart(ChartError::NoData { cells: 6, .. }))));
/// ```
pub fn heatmap_svg(map: &Heatmap) -> Result<String, PlotError> {
    let scale = validate(map)?;
    render_svg(SIZE, |root| draw(root, map, scale))
}

/// Draws `map` as a PNG image of 800 x 600 pixels, text included (bundled font).
///
/// # Errors
/// As [`heatmap_svg`], plus [`PlotError::Encode`] if PNG encoding fails.
pub fn heatmap_png(map: &Heatmap) -> Result<Vec<u8>, PlotError> {
    let scale = validate(map)?;
    render_png(SIZE, |root| draw(root, map, scale))
}

/// Checks the grid and returns the colour scale of its finite values.
fn validate(map: &Heatmap) -> Result<Scale, ChartError> {
    for (field, axis) in [("xs", &map.xs), ("ys", &map.ys)] {
        if axis.is_empty() {
            return Err(ChartError::Empty { field: field.into() });
        }
        for (i, &v) in axis.iter().enumerate() {
            if !v.is_finite() {
                return Err(ChartError::InvalidValue {
                    field: format!("{field}[{i}]"),
                    value: v,
                    expected: "a finite number".into(),
                });
            }
            if i > 0 && v <= axis[i - 1] {
                return Err(ChartError::NotAscending {
                    field: field.into(),
                    index: i,
                    previous: axis[i - 1],
                    value: v,
                });
            }
        }
    }
    if map.values.len() != map.ys.len() {
        return Err(ChartError::LengthMismatch {
            field: "values".into(),
            expected: map.ys.len(),
            got: map.values.len(),
            per: "row of ys",
        });
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (iy, row) in map.values.iter().enumerate() {
        if row.len() != map.xs.len() {
            return Err(ChartError::LengthMismatch {
                field: format!("values[{iy}]"),
                expected: map.xs.len(),
                got: row.len(),
                per: "column of xs",
            });
        }
        for (ix, &v) in row.iter().enumerate() {
            if v.is_infinite() {
                return Err(ChartError::InvalidValue {
                    field: format!("values[{iy}][{ix}]"),
                    value: v,
                    expected: "a finite number or NaN (no data)".into(),
                });
            }
            if !v.is_nan() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if lo > hi {
        return Err(ChartError::NoData {
            field: "values".into(),
            cells: map.xs.len() * map.ys.len(),
        });
    }
    Ok(match map.diverging_at {
        Some(centre) if !centre.is_finite() => {
            return Err(ChartError::InvalidValue {
                field: "diverging_at".into(),
                value: centre,
                expected: "a finite number".into(),
            })
        }
        Some(centre) => {
            let mut half = (lo - centre).abs().max((hi - centre).abs());
            if half.is_nan() || half <= 0.0 {
                half = if centre == 0.0 { 1.0 } else { centre.abs() * 0.1 };
            }
            Scale::Diverging { centre, half }
        }
        None if hi > lo => Scale::Sequential { lo, hi },
        None => {
            let pad = if lo == 0.0 { 0.5 } else { lo.abs() * 0.1 };
            Scale::Sequential { lo: lo - pad, hi: hi + pad }
        }
    })
}

/// Every `step`-th index of `0..n` (from 0), with `step` large enough for labels `label_px`
/// wide (or tall) to fit cells `cell_px` apart, and at most `max` labels.
fn label_indices(n: usize, cell_px: f64, label_px: f64, max: usize) -> Vec<usize> {
    let by_room = ((label_px + 12.0) / cell_px.max(1e-9)).ceil() as usize;
    let by_count = n.div_ceil(max.max(1));
    let step = by_room.max(by_count).max(1);
    (0..n).step_by(step).collect()
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &Heatmap,
    scale: Scale,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let (w, h) = root.dim_in_pixel();
    let (nx, ny) = (map.xs.len(), map.ys.len());
    let missing = map.values.iter().flatten().filter(|v| v.is_nan()).count();

    let title_style = text::title_style();
    let title = text::fit(&map.title, &title_style, w - 20)?;
    let title_h = if title.is_empty() { 14 } else { 44 };
    root.draw_text(&title, &title_style, (w as i32 / 2, 12)).map_err(draw_err)?;

    // Under the map: what grey cells and the diverging centre mean.
    let mut notes = Vec::new();
    if let Scale::Diverging { centre, .. } = scale {
        notes.push(format!("white = {} (blue below, red above)", ticks::number(centre)));
    }
    if missing > 0 {
        notes.push(format!("grey cells with a cross: no data ({missing} of {} cells)", nx * ny));
    }
    let note_style = text::style(text::NOTE, HPos::Left, VPos::Center);
    let note = text::fit(&notes.join("; "), &note_style, w - 30)?;
    let note_h = if note.is_empty() { 6 } else { 26 };

    // Colour bar ticks, to size its column.
    let (v_lo, v_hi) = scale.range();
    let ticks = ticks::nice_ticks(v_lo, v_hi, 6);
    let tick_labels = ticks::labels(&ticks);
    let tick_style = text::style(text::TICK, HPos::Left, VPos::Center);
    let mut tick_w = 0;
    for l in &tick_labels {
        tick_w = tick_w.max(text::width(l, &tick_style)?);
    }
    let bar_w = 22;
    let bar_col_w = 20 + bar_w + 6 + tick_w + 12 + 24 + 8;

    // Axis tick labels: cell centres, precision enough to tell them apart.
    let x_names = ticks::labels(&map.xs);
    let y_names = ticks::labels(&map.ys);
    let axis_tick_style = text::style(text::TICK, HPos::Center, VPos::Center);
    let (mut x_name_w, mut y_name_w) = (0, 0);
    for n in &x_names {
        x_name_w = x_name_w.max(text::width(n, &axis_tick_style)?);
    }
    for n in &y_names {
        y_name_w = y_name_w.max(text::width(n, &axis_tick_style)?);
    }
    let left_w = y_name_w + 16 + 30;
    let bottom_h = 58;

    let body = root.margin(title_h, note_h, 8, 8);
    let (bw, _) = body.dim_in_pixel();
    let (main, bar_area) = body.split_horizontally(bw - bar_col_w);
    let (mw, mh) = main.dim_in_pixel();
    let cell_w = f64::from(mw.saturating_sub(left_w + 10)) / nx as f64;
    let cell_h = f64::from(mh.saturating_sub(bottom_h + 8)) / ny as f64;
    let x_ticks = label_indices(nx, cell_w, f64::from(x_name_w), 12);
    let y_ticks = label_indices(ny, cell_h, 14.0, 14);

    let x_axis = Axis::new(-0.5, nx as f64 - 0.5, x_ticks.iter().map(|&i| i as f64).collect());
    let y_axis = Axis::new(-0.5, ny as f64 - 0.5, y_ticks.iter().map(|&i| i as f64).collect());
    let mut chart = ChartBuilder::on(&main)
        .margin_top(8)
        .margin_right(10)
        .x_label_area_size(bottom_h)
        .y_label_area_size(left_w)
        .build_cartesian_2d(x_axis, y_axis)
        .map_err(draw_err)?;
    let name_at = |names: &[String], v: f64| {
        let i = v.round();
        if i >= 0.0 && (i as usize) < names.len() {
            names[i as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .axis_style(INK)
        .x_desc(text::fit(&map.x_label, &axis_tick_style, mw - left_w)?)
        .y_desc(text::fit(&map.y_label, &axis_tick_style, mh - bottom_h)?)
        .x_label_formatter(&|v| name_at(&x_names, *v))
        .y_label_formatter(&|v| name_at(&y_names, *v))
        .label_style(axis_tick_style.clone())
        .axis_desc_style(text::style(text::AXIS, HPos::Center, VPos::Center))
        .draw()
        .map_err(draw_err)?;

    // Cells.
    let cell = |ix: usize, iy: usize| {
        [(ix as f64 - 0.5, iy as f64 - 0.5), (ix as f64 + 0.5, iy as f64 + 0.5)]
    };
    chart
        .draw_series(map.values.iter().enumerate().flat_map(|(iy, row)| {
            row.iter().enumerate().map(move |(ix, &v)| {
                let c = if v.is_nan() { rgb(palette::NO_DATA) } else { rgb(scale.colour(v)) };
                Rectangle::new(cell(ix, iy), c.filled())
            })
        }))
        .map_err(draw_err)?;
    let cross = rgb(palette::NO_DATA_MARK).stroke_width(1);
    for (iy, row) in map.values.iter().enumerate() {
        for (ix, v) in row.iter().enumerate() {
            if v.is_nan() {
                let [(x0, y0), (x1, y1)] = cell(ix, iy);
                let (x0, y0, x1, y1) = (x0 + 0.12, y0 + 0.12, x1 - 0.12, y1 - 0.12);
                chart
                    .draw_series([
                        PathElement::new(vec![(x0, y0), (x1, y1)], cross),
                        PathElement::new(vec![(x0, y1), (x1, y0)], cross),
                    ])
                    .map_err(draw_err)?;
            }
        }
    }
    // Values in the cells, when there is room for them.
    // Round values (1.5, 2.0, 2.5) with the decimals they need, others to 3 significant digits.
    let mut distinct: Vec<f64> =
        map.values.iter().flatten().copied().filter(|v| !v.is_nan()).collect();
    distinct.sort_unstable_by(f64::total_cmp);
    distinct.dedup();
    let cell_text = match ticks::decimals(&distinct) {
        Some(p) if p <= 3 => {
            Box::new(move |v: f64| ticks::fixed(v, p)) as Box<dyn Fn(f64) -> String>
        }
        _ => Box::new(ticks::short),
    };
    let value_names: Vec<Vec<String>> =
        map.values.iter().map(|row| row.iter().map(|&v| cell_text(v)).collect()).collect();
    let mut widest = 0;
    for n in value_names.iter().flatten() {
        widest = widest.max(text::width(n, &axis_tick_style)?);
    }
    if cell_w >= f64::from(widest) + 10.0 && cell_h >= 22.0 {
        for (iy, row) in map.values.iter().enumerate() {
            for (ix, &v) in row.iter().enumerate() {
                if v.is_nan() {
                    continue;
                }
                let fill = scale.colour(v);
                let ink = if fill.luminance() > 0.3 { INK } else { WHITE };
                let (cx, cy) = chart.backend_coord(&(ix as f64, iy as f64));
                let style = text::style(text::TICK, HPos::Center, VPos::Center).color(&ink);
                root.draw_text(&value_names[iy][ix], &style, (cx, cy)).map_err(draw_err)?;
            }
        }
    }

    // Colour bar, as tall as the map, with ticks and the colour label (rotated).
    let (_, py_range) = chart.plotting_area().get_pixel_range();
    let (bar_x0, _) = bar_area.get_base_pixel();
    let bx0 = bar_x0 + 20;
    let bx1 = bx0 + bar_w as i32;
    let (by0, by1) = (py_range.start, py_range.end - 1);
    let bar_h = (by1 - by0).max(1);
    let band = 2;
    let mut y = by0;
    while y < by1 {
        let y_end = (y + band).min(by1);
        let u = 1.0 - f64::from(y - by0 + (y_end - y) / 2) / f64::from(bar_h);
        let c = rgb(scale.colour(v_lo + u * (v_hi - v_lo)));
        root.draw(&Rectangle::new([(bx0, y), (bx1, y_end)], c.filled())).map_err(draw_err)?;
        y = y_end;
    }
    root.draw(&Rectangle::new([(bx0, by0), (bx1, by1)], INK.stroke_width(1))).map_err(draw_err)?;
    let to_px = |v: f64| by1 - ((v - v_lo) / (v_hi - v_lo) * f64::from(bar_h)).round() as i32;
    for (v, label) in ticks.iter().zip(&tick_labels) {
        let ty = to_px(*v);
        root.draw(&PathElement::new(vec![(bx1, ty), (bx1 + 5, ty)], INK.stroke_width(1)))
            .map_err(draw_err)?;
        root.draw_text(label, &tick_style, (bx1 + 8, ty)).map_err(draw_err)?;
    }
    let label_style =
        text::style(text::AXIS, HPos::Center, VPos::Center).transform(FontTransform::Rotate270);
    let colour_label = text::fit(&map.colour_label, &label_style, bar_h as u32)?;
    let lx = bx1 + 8 + tick_w as i32 + 12 + 10;
    root.draw_text(&colour_label, &label_style, (lx, (by0 + by1) / 2)).map_err(draw_err)?;

    if !note.is_empty() {
        root.draw_text(&note, &note_style, (14, h as i32 - note_h / 2 - 2)).map_err(draw_err)?;
    }
    Ok(())
}
