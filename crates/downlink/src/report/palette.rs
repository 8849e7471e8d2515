//! Colours of the report, the same as the figures' (`plot/colour.rs`) so that a state has one
//! colour in every picture.

/// Okabe-Ito colour-blind-safe palette, ordered so that the first two contrast most; the order
/// and values of `plot::colour::STATES`.
///
/// Source: M. Okabe and K. Ito, "Color Universal Design", 2008.
pub(crate) const STATES: [&str; 8] = [
    "#0072b2", // blue
    "#e69f00", // orange
    "#009e73", // bluish green
    "#cc79a7", // reddish purple
    "#56b4e9", // sky blue
    "#d55e00", // vermillion
    "#999999", // grey
    "#f0e442", // yellow (last: weakest on white)
];

/// The most states the report has distinct colours for.
pub(crate) const MAX_STATES: usize = STATES.len();

/// Colour of state `s`.
pub(crate) fn state(s: usize) -> &'static str {
    STATES[s % STATES.len()]
}

/// A mark whose state is not known (soft classification without probabilities, missing truth).
pub(crate) const UNKNOWN: &str = "#d9d9d9";
/// Text and strong lines.
pub(crate) const INK: &str = "#1f2328";
/// Secondary text, axes.
pub(crate) const MUTED: &str = "#57606a";
/// Highlight of returned images (frames, markers): near-black, outside the state palette.
pub(crate) const RETURNED: &str = "#111111";
