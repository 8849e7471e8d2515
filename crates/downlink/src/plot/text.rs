//! Text styles, tick positions and number formatting shared by the figures.

use super::error::{draw_err, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Font sizes in pixels (text height as plotters measures it).
pub(crate) const TITLE: f64 = 21.0;
/// Axis descriptions.
pub(crate) const AXIS: f64 = 16.0;
/// Tick labels.
pub(crate) const TICK: f64 = 14.0;
/// Legend entries and row names.
pub(crate) const LEGEND: f64 = 14.0;
/// Notes under a figure.
pub(crate) const NOTE: f64 = 13.0;

/// Dark grey used for all text, frames and ticks.
pub(crate) const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);

/// A sans-serif text style of `size` pixels anchored at `(h, v)`.
pub(crate) fn style(size: f64, h: HPos, v: VPos) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).color(&INK).pos(Pos::new(h, v))
}

/// The bold title style, centred horizontally, hanging from its anchor.
pub(crate) fn title_style() -> TextStyle<'static> {
    TextStyle::from(("sans-serif", TITLE, FontStyle::Bold).into_font())
        .color(&INK)
        .pos(Pos::new(HPos::Center, VPos::Top))
}

/// Width in pixels of `text` drawn in `style`.
pub(crate) fn width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle<'_>,
) -> Result<u32, PlotError> {
    if text.is_empty() {
        return Ok(0);
    }
    area.estimate_text_size(text, style).map(|(w, _)| w).map_err(draw_err)
}

/// `text`, shortened with an ellipsis so that it is at most `max` pixels wide.
pub(crate) fn fit<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle<'_>,
    max: u32,
) -> Result<String, PlotError> {
    // Control characters (line breaks) have no glyph and would break SVG lines; show spaces.
    let text: String = text.chars().map(|c| if c.is_control() { ' ' } else { c }).collect();
    if width(area, &text, style)? <= max {
        return Ok(text);
    }
    let chars: Vec<char> = text.chars().collect();
    // Binary search on the number of characters kept.
    let (mut lo, mut hi) = (0usize, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let cand: String = chars[..mid].iter().chain(std::iter::once(&'…')).collect();
        if width(area, &cand, style)? <= max {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    Ok(chars[..lo].iter().chain(std::iter::once(&'…')).collect())
}

/// "Nice" tick values (1, 2 or 5 times a power of ten apart) inside `[lo, hi]`, at most about
/// `max_ticks` of them; a single tick when the range is empty.
pub(crate) fn nice_ticks(lo: f64, hi: f64, max_ticks: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || span.is_infinite() {
        return vec![lo];
    }
    let raw = span / max_ticks.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= max_ticks as f64)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    // Snap values like 0.30000000000000004 back onto the step grid.
    (first..=last)
        .map(|i| i as f64 * step)
        .map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v })
        .collect()
}

/// Integer tick positions for image indices `0..n`, at most about `max_ticks`.
pub(crate) fn index_ticks(n: usize, max_ticks: usize) -> Vec<usize> {
    if n <= 1 {
        return vec![0];
    }
    let last = n - 1;
    let mut step = 1usize;
    'search: for mag in [1usize, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000] {
        for m in [1usize, 2, 5] {
            step = m * mag;
            if last / step < max_ticks {
                break 'search;
            }
        }
    }
    (0..=last).step_by(step).collect()
}

/// The fewest decimals (at most 6) that write every value of `values` exactly, to within a
/// billionth of its magnitude (so values that print alike differ by less than that); `None` if
/// 6 are not enough.
pub(crate) fn decimals(values: &[f64]) -> Option<usize> {
    (0..=6).find(|&p| {
        values.iter().all(|v| {
            let r = format!("{v:.p$}").parse::<f64>().unwrap_or(f64::NAN);
            (r - v).abs() <= 1e-9 * v.abs() || (r - v).abs() < 1e-12
        })
    })
}

/// Labels for `values`: all with the same decimals when at most 4 write them exactly (a grid
/// like 0.05, 0.10, 0.15), otherwise each with three significant digits (e.g. a geometric grid).
pub(crate) fn labels(values: &[f64]) -> Vec<String> {
    match decimals(values) {
        Some(p) if p <= 4 => values.iter().map(|&v| fixed(v, p)).collect(),
        _ => values.iter().map(|&v| short(v)).collect(),
    }
}

/// One number for a note: as few decimals as write it exactly (up to 4), else [`short`].
pub(crate) fn number(v: f64) -> String {
    labels(&[v]).remove(0)
}

/// `v` with `p` decimals, without a negative zero.
pub(crate) fn fixed(v: f64, p: usize) -> String {
    let s = format!("{v:.p$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_owned()
    } else {
        s
    }
}

/// A value for a cell label or a note, with three significant digits.
pub(crate) fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let p = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = fixed(v, p);
    // 9.9996 rounds up to 10.00: one decimal fewer keeps three significant digits.
    match s.parse::<f64>() {
        Ok(r) if p > 0 && r.abs() >= 10f64.powi(a.log10().floor() as i32 + 1) => fixed(v, p - 1),
        _ => s,
    }
}

/// A linear axis over `lo..hi` whose grid lines and labels sit exactly at `ticks`.
///
/// (plotters' own `with_key_points` wrapper cannot take a label formatter for `f64`.)
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Axis {
    /// An axis over `lo..hi` (`lo < hi`) with grid lines at `ticks`.
    pub(crate) fn new(lo: f64, hi: f64, ticks: Vec<f64>) -> Self {
        Self { lo, hi, ticks }
    }
}

impl Ranged for Axis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        // As plotters' `RangedCoordf64`.
        let u = (v - self.lo) / (self.hi - self.lo);
        let len = limit.1 - limit.0;
        if len == 0 {
            return limit.1;
        }
        limit.0 + (f64::from(len) * u + 1e-3).floor() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        // Only bold lines (ticks); no light grid.
        if hint.weight().allow_light_points() || hint.max_num_points() == 0 {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        assert_eq!(nice_ticks(3.0, 3.0, 5), vec![3.0]);
        assert_eq!(index_ticks(30, 10), vec![0, 5, 10, 15, 20, 25]);
        assert_eq!(index_ticks(1, 10), vec![0]);
        assert_eq!(index_ticks(3000, 10).len(), 6);
        assert_eq!(decimals(&[0.05, 0.1, 0.15]), Some(2));
        assert_eq!(decimals(&[1.0, 2.0]), Some(0));
        assert_eq!(decimals(&[0.2, 0.4, 0.6000000000000001]), Some(1));
        assert_eq!(decimals(&[0.1, 0.1 * 1.08]), Some(3));
        assert_eq!(decimals(&[1.0 / 3.0]), None);
        assert_eq!(decimals(&[0.4 + 2.0 * 0.15 + 1.5 * 0.05, 0.775, 1.0]), Some(3));
        assert_eq!(labels(&[0.01, 0.01 * 1.08f64.powi(7)]), vec!["0.0100", "0.0171"]);
        assert_eq!(labels(&[0.0, 0.5]), vec!["0.0", "0.5"]);
        assert_eq!(number(1.0), "1");
        assert_eq!(number(1.0 / 3.0), "0.333");
        assert_eq!(fixed(-0.0001, 2), "0.00");
        assert_eq!(short(1234.6), "1235");
        assert_eq!(short(0.012345), "0.0123");
        assert_eq!(short(2.5e-5), "2.50e-5");
        assert_eq!(short(9.99999), "10.0");
        assert_eq!(short(-0.99999), "-1.00");
    }
}
