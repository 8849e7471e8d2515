//! Text styles, text measurement and the axis type of the heat map.

use super::error::PlotError;
use crate::chart::escape::one_line;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Font sizes in pixels (text height as plotters measures it).
pub(crate) const TITLE: f64 = 21.0;
/// Axis descriptions.
pub(crate) const AXIS: f64 = 16.0;
/// Tick labels.
pub(crate) const TICK: f64 = 14.0;
/// Notes under a figure.
pub(crate) const NOTE: f64 = 13.0;

/// Dark grey used for all text, frames and ticks.
pub(crate) const INK: RGBColor = super::rgb(crate::chart::palette::INK);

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

/// Width in pixels of `text` drawn in `style` (the bundled font must be registered).
pub(crate) fn width(text: &str, style: &TextStyle<'_>) -> Result<u32, PlotError> {
    if text.is_empty() {
        return Ok(0);
    }
    style
        .font
        .box_size(text)
        .map(|(w, _)| w)
        .map_err(|e| PlotError::Draw { message: e.to_string() })
}

/// `text`, shortened with an ellipsis so that it is at most `max` pixels wide.
pub(crate) fn fit(text: &str, style: &TextStyle<'_>, max: u32) -> Result<String, PlotError> {
    // Control characters (line breaks) have no glyph and would break SVG lines; show spaces.
    let text = one_line(text);
    if width(&text, style)? <= max {
        return Ok(text);
    }
    let chars: Vec<char> = text.chars().collect();
    // Binary search on the number of characters kept.
    let (mut lo, mut hi) = (0usize, chars.len());
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        let cand: String = chars[..mid].iter().chain(std::iter::once(&'…')).collect();
        if width(&cand, style)? <= max {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    Ok(chars[..lo].iter().chain(std::iter::once(&'…')).collect())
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
