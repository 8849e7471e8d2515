use crate::chart::ChartError;
use thiserror::Error;

/// Errors of drawing a figure.
///
/// [`PlotError::Chart`] is about the data handed in (checked before anything is drawn, so a
/// bad input never panics and never yields a half-drawn figure); fields are named as in
/// [`TraverseFigure`] and [`Heatmap`], indices are 0-based. The other variants are run-time
/// failures of the drawing or encoding itself.
///
/// ```
/// use downlink_report::chart::ChartError;
/// use downlink_report::plot::PlotError;
/// let e = PlotError::from(ChartError::Empty { field: "xs".into() });
/// assert_eq!(e.to_string(), "xs: empty, nothing to draw");
/// ```
///
/// [`TraverseFigure`]: super::TraverseFigure
/// [`Heatmap`]: super::Heatmap
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The figure's data is inconsistent; see [`ChartError`].
    #[error(transparent)]
    Chart(#[from] ChartError),
    /// The bundled font could not be loaded (a build problem, not an input problem).
    #[error("the bundled DejaVu font could not be loaded")]
    Font,
    /// The drawing backend failed.
    #[error("drawing failed: {message}")]
    Draw {
        /// The backend's message.
        message: String,
    },
    /// PNG encoding failed.
    #[error("PNG encoding failed: {message}")]
    Encode {
        /// The encoder's message.
        message: String,
    },
}

/// Converts a plotters drawing error.
pub(crate) fn draw_err<E: std::error::Error + Send + Sync>(
    e: plotters::drawing::DrawingAreaErrorKind<E>,
) -> PlotError {
    PlotError::Draw { message: e.to_string() }
}
