//! The traverse figure: the report's traverse chart ([`crate::chart::TraverseChart`]) under a
//! title, as an SVG document or a PNG image.

use super::error::PlotError;
use super::{paint, render_png, text};
use crate::chart::palette::INK;
use crate::chart::scene::{Anchor, Baseline, Font, Item, Scene};
use crate::chart::{FieldNames, TraverseChart, WIDTH};
use downlink_core::Matrix;
use plotters::style::{FontStyle, IntoFont, TextStyle};

/// Height of the title band above the chart.
const TITLE_H: f64 = 48.0;
/// Font size of the title.
const TITLE_SIZE: f64 = 18.0;

/// A traverse drawn image by image: the seed paper's Fig. 3 content in the layout of its
/// Fig. 9, the same chart as the report's ([`crate::chart`]).
///
/// Under the title: one track per state of the posterior `P(X_t = state | all Y)`, then rows
/// of the classifications (coloured marks, grey for soft evidence), the true unit (a coloured
/// band, if `truth` is given) and the comparison's picks (diamonds), over one image axis; the
/// returned images are marked by triangles on top and lines across the tracks. Track names,
/// with their colour, are on the left.
///
/// Nothing is written per image once there are more images than pixels (neighbouring images
/// share a column), so `T` may be in the hundreds of thousands; up to 8 states are drawn.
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
    /// Posterior marginals `P(X_t | all Y)`, `T x d`, each row probabilities summing to 1.
    pub posterior: Matrix,
    /// The images chosen for return (0-based, below `T`; order and repeats do not matter).
    pub selected: Vec<usize>,
    /// Name of the method that chose `selected` (row label), e.g. `"optimal"`; empty for the
    /// generic "returned".
    pub selected_label: String,
    /// A second selection to compare with, and its name, e.g. `("periodic", [...])`.
    pub comparison: Option<(String, Vec<usize>)>,
}

impl TraverseFigure {
    /// The chart of this figure (image `t` at traverse index `t`).
    pub fn chart(&self) -> TraverseChart {
        let rows = self.posterior.rows();
        TraverseChart {
            states: self.state_names.clone(),
            index: (0..rows).collect(),
            posterior: (0..rows).map(|i| self.posterior.row(i).to_vec()).collect(),
            classification: self.classification.clone(),
            viterbi: None,
            truth: self.truth.as_ref().map(|t| t.iter().copied().map(Some).collect()),
            entropy: None,
            novelty: None,
            selected: self.selected.clone(),
            selected_label: self.selected_label.clone(),
            comparisons: self.comparison.iter().cloned().collect(),
            hover: None,
            link_rows: false,
            names: FieldNames::Columns,
        }
    }

    /// The whole figure: the title, and the chart [`WIDTH`] pixels wide moved down under it.
    fn scene(&self) -> Result<Scene, PlotError> {
        super::ensure_fonts()?;
        let chart = self.chart().scene(WIDTH)?;
        let style = TextStyle::from(("sans-serif", TITLE_SIZE, FontStyle::Bold).into_font());
        let title = text::fit(&self.title, &style, (WIDTH - 20.0) as u32)?;
        let font = Font { size: TITLE_SIZE, bold: true, fill: INK };
        let title = Item::text(
            font,
            (WIDTH / 2.0, TITLE_H / 2.0),
            &title,
            (Anchor::Middle, Baseline::Middle),
        );
        Ok(Scene {
            width: chart.width,
            height: (chart.height + TITLE_H).ceil(),
            label: format!("{}: {}", self.title, chart.label),
            items: vec![title, Item::Shifted { dy: TITLE_H, items: chart.items }],
        })
    }
}

/// Draws `fig` as an SVG document, 1140 pixels wide (the height grows with the number of
/// states and rows). `O(T d)`.
///
/// # Errors
/// [`PlotError::Chart`] naming the field when the figure is inconsistent (see
/// [`TraverseChart::check`]): no images or no states, lengths that differ from the
/// posterior's `T x d`, a state or image index out of range, a posterior row that is not a
/// probability distribution, or more than 8 states.
pub fn traverse_svg(fig: &TraverseFigure) -> Result<String, PlotError> {
    Ok(fig.scene()?.svg_document())
}

/// Draws `fig` as a PNG image of the size of [`traverse_svg`]'s, text included (bundled font).
///
/// # Errors
/// As [`traverse_svg`], plus [`PlotError::Encode`] if PNG encoding fails.
pub fn traverse_png(fig: &TraverseFigure) -> Result<Vec<u8>, PlotError> {
    let scene = fig.scene()?;
    let size = (scene.width as u32, scene.height as u32);
    render_png(size, |root| paint(root, &scene.items, 0.0))
}
