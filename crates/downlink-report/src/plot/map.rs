//! The map panel ([`crate::chart::MapChart`]) as a stand-alone figure.

use super::{ensure_fonts, paint, render_png, PlotError};
use crate::chart::MapChart;

/// Width of the map figure in pixels.
pub const MAP_FIGURE_WIDTH: f64 = 900.0;

/// Draws the map panel as an SVG document [`MAP_FIGURE_WIDTH`] pixels wide, the same scene as
/// the report's `<svg id="map">`. `O(V + T)` for `V` polygon corners and `T` images.
///
/// # Errors
/// [`PlotError::Chart`] naming the field when the chart is inconsistent
/// ([`MapChart::check`]).
pub fn map_svg(chart: &MapChart) -> Result<String, PlotError> {
    Ok(chart.scene(MAP_FIGURE_WIDTH)?.svg_document())
}

/// Draws the map panel as a PNG image of the size of [`map_svg`]'s (pop-up thumbnails left
/// out).
///
/// # Errors
/// As [`map_svg`], plus [`PlotError::Encode`] if PNG encoding fails.
pub fn map_png(chart: &MapChart) -> Result<Vec<u8>, PlotError> {
    ensure_fonts()?;
    let scene = chart.scene(MAP_FIGURE_WIDTH)?;
    let size = (scene.width.ceil() as u32, scene.height.ceil() as u32);
    render_png(size, |root| paint(root, &scene.items, 0.0))
}
