//! The layout of the traverse chart, shared by every drawing of it (the report's inline SVG,
//! [`crate::plot::traverse_svg`] and [`crate::plot::traverse_png`]): canvas size, margins, one
//! track band per state, the rows under them, the x of image `t` and the pixel columns.
//!
//! ```text
//!  0 ┌──────────────────────────────────────────────┐
//!    │ returned by …          ▼ 12    ▼ 40          │  markers
//! 46 │ state 0     ┃▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇▇┃  one track per state, 46 px
//!    │ state 1     ┃                                ┃  (10 px apart)
//!    │ entropy     ┃                                ┃  entropy track (optional)
//!    │ novelty     ┃                                ┃  novelty track (optional)
//!    │ rows        ┃ classification, Viterbi, truth ┃  12 px rows, 6 px apart
//!    │             ┗━━┯━━━━━━━━━━┯━━━━━━━━━━┯━━━━━━━┛  image axis
//!    └──────────────────────────────────────────────┘
//!      ← 172 px →   ← plot width = width - 184 →  12
//! ```

use super::bin::Bins;

/// Width of the traverse chart in pixels, in the report and in the figures.
pub const WIDTH: f64 = 1140.0;
/// Left margin: track names, row labels, tick labels.
const LEFT: f64 = 172.0;
/// Right margin.
const RIGHT: f64 = 12.0;
/// Height of one posterior (or entropy) track.
const TRACK_H: f64 = 46.0;
/// Gap between posterior tracks.
const TRACK_GAP: f64 = 10.0;
/// Height of a band or mark row.
const ROW_H: f64 = 12.0;
/// Gap between rows.
const ROW_GAP: f64 = 6.0;
/// Gap between the groups (posterior, entropy, rows).
const GROUP_GAP: f64 = 14.0;
/// Top of the first track; above it are the returned-image markers.
const TRACKS_TOP: f64 = 46.0;
/// Room under the axis line for tick labels and the axis caption.
const AXIS_H: f64 = 44.0;

/// A horizontal band `top..top + height` of the chart, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Upper edge.
    pub top: f64,
    /// Height.
    pub height: f64,
}

impl Band {
    /// Lower edge.
    pub fn bottom(&self) -> f64 {
        self.top + self.height
    }

    /// Middle.
    pub fn mid(&self) -> f64 {
        self.top + self.height / 2.0
    }
}

/// What a traverse chart shows, which decides its height.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Parts {
    /// Number of states: one posterior track each.
    pub states: usize,
    /// Whether there is an entropy track (before and after the return).
    pub entropy: bool,
    /// Whether there is a novelty track (each image's novelty percentile).
    pub novelty: bool,
    /// Whether there is a row of Viterbi labels.
    pub viterbi: bool,
    /// Whether there are rows of true labels and of Viterbi errors (the latter with `viterbi`).
    pub truth: bool,
    /// Number of rows of other methods' picks.
    pub comparisons: usize,
}

/// A row under the tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Row {
    /// The onboard classification, one mark per column.
    Classification,
    /// The Viterbi labels as a band.
    Viterbi,
    /// The true labels as a band.
    Truth,
    /// Where the Viterbi label differs from the truth.
    Mismatch,
    /// The picks of the `k`-th other method.
    Comparison(usize),
}

/// The geometry of a traverse chart of image indices `first..=last` at a given width.
///
/// ```
/// use downlink_report::chart::geometry::{Parts, Row, TraverseLayout, WIDTH};
/// let parts = Parts { states: 2, truth: true, ..Parts::default() };
/// let layout = TraverseLayout::new(WIDTH, 0, 99, &parts);
/// // 956 px for 100 images: 9.56 px per image, image t centred at 172 + (t + 0.5) * 9.56.
/// assert!((layout.x(0) - 176.78).abs() < 1e-9);
/// assert!((layout.x(99) - 1123.22).abs() < 1e-9);
/// assert_eq!(layout.bins.count(), 100); // one column per image
/// // Track of state 1: below the 46 px track of state 0 and a 10 px gap.
/// assert_eq!((layout.tracks[1].top, layout.tracks[1].height), (102.0, 46.0));
/// assert!(layout.row(Row::Truth).is_some() && layout.row(Row::Viterbi).is_none());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TraverseLayout {
    /// Canvas width.
    pub width: f64,
    /// Canvas height.
    pub height: f64,
    /// Left edge of the image axis.
    pub left: f64,
    /// Width of the image axis.
    pub plot_width: f64,
    /// First image index drawn (at the left edge).
    pub first: usize,
    /// Last image index drawn (at the right edge).
    pub last: usize,
    /// Pixel columns: at most one per whole pixel of `plot_width`.
    pub bins: Bins,
    /// The returned-image markers above the tracks.
    pub markers: Band,
    /// One posterior track per state, top to bottom.
    pub tracks: Vec<Band>,
    /// The entropy track, if any.
    pub entropy: Option<Band>,
    /// The novelty track, if any (under the entropy track).
    pub novelty: Option<Band>,
    /// The rows under the tracks, top to bottom.
    pub rows: Vec<(Row, Band)>,
    /// Lower edge of the last row.
    pub rows_bottom: f64,
    /// The image axis line.
    pub axis_y: f64,
}

impl TraverseLayout {
    /// The layout of `parts` for indices `first..=last` on a canvas `width` pixels wide (at
    /// least the margins plus one pixel; a non-finite width is [`WIDTH`]). `O(states + rows)`.
    pub fn new(width: f64, first: usize, last: usize, parts: &Parts) -> TraverseLayout {
        let width = if width.is_finite() { width.max(LEFT + RIGHT + 1.0) } else { WIDTH };
        let last = last.max(first);
        let plot_width = width - LEFT - RIGHT;
        let bins = Bins::new(first, last, plot_width.floor() as usize);
        let tracks: Vec<Band> = (0..parts.states)
            .map(|s| Band { top: TRACKS_TOP + s as f64 * (TRACK_H + TRACK_GAP), height: TRACK_H })
            .collect();
        let mut y = tracks.last().map_or(TRACKS_TOP, Band::bottom) + GROUP_GAP;
        let entropy = parts.entropy.then(|| {
            let band = Band { top: y, height: TRACK_H };
            y = band.bottom() + GROUP_GAP;
            band
        });
        let novelty = parts.novelty.then(|| {
            let band = Band { top: y, height: TRACK_H };
            y = band.bottom() + GROUP_GAP;
            band
        });
        let mut kinds = vec![Row::Classification];
        if parts.viterbi {
            kinds.push(Row::Viterbi);
        }
        if parts.truth {
            kinds.push(Row::Truth);
            if parts.viterbi {
                kinds.push(Row::Mismatch);
            }
        }
        kinds.extend((0..parts.comparisons).map(Row::Comparison));
        let rows: Vec<(Row, Band)> = kinds
            .into_iter()
            .map(|kind| {
                let band = Band { top: y, height: ROW_H };
                y += ROW_H + ROW_GAP;
                (kind, band)
            })
            .collect();
        let rows_bottom = y - ROW_GAP;
        let axis_y = rows_bottom + 8.0;
        TraverseLayout {
            width,
            height: axis_y + AXIS_H,
            left: LEFT,
            plot_width,
            first,
            last,
            bins,
            markers: Band { top: 24.0, height: 14.0 },
            tracks,
            entropy,
            novelty,
            rows,
            rows_bottom,
            axis_y,
        }
    }

    /// Right edge of the image axis.
    pub fn right(&self) -> f64 {
        self.left + self.plot_width
    }

    /// Width of one image index.
    pub fn cell(&self) -> f64 {
        self.plot_width / self.bins.span() as f64
    }

    /// Centre of image `index` (indices before `first` are drawn at `first`).
    pub fn x(&self, index: usize) -> f64 {
        self.left + (index.saturating_sub(self.first) as f64 + 0.5) * self.cell()
    }

    /// Left and right edge of pixel column `bin`.
    pub fn column(&self, bin: usize) -> (f64, f64) {
        let w = self.plot_width / self.bins.count() as f64;
        (self.left + bin as f64 * w, self.left + (bin + 1) as f64 * w)
    }

    /// The band of `row`, if the chart has it.
    pub fn row(&self, row: Row) -> Option<Band> {
        self.rows.iter().find(|(r, _)| *r == row).map(|(_, b)| *b)
    }
}
