//! The traverse chart, after Fig. 9 of the seed paper: its input ([`TraverseChart`]), the
//! checks of that input, and the chart composed as a [`Scene`] on a [`TraverseLayout`].

use super::bin::{majority, mean, runs};
use super::geometry::{Band, Parts, Row, TraverseLayout};
use super::palette::{self, Rgb, BEFORE, GRID, INK, MUTED, NOVEL, RETURNED, TRACK, UNKNOWN};
use super::scene::{Anchor, Baseline, Font, Item, Scene};
use super::ticks::index_ticks;
use super::ChartError;
use std::fmt::Write;

/// Probabilities may sum to 1 within this (rounded inputs, e.g. three decimals, pass).
pub(crate) const SUM_TOLERANCE: f64 = 1e-3;
/// Single probabilities and entropies may leave their range by this much (rounding).
pub(crate) const SLACK: f64 = 1e-6;
/// Hover areas with tool tips are drawn when there are at most this many columns.
const MAX_HOVER_COLUMNS: usize = 1000;
/// Returned images get an index label above their marker when there are at most this many.
const MAX_MARKER_LABELS: usize = 60;
/// The novelty track's dashed line: images above this percentile of the out-of-fold training
/// images' novelty are drawn as novel.
pub const NOVEL_PERCENTILE: f64 = 95.0;

/// How error messages name the fields of a [`TraverseChart`]: in the terms of the caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FieldNames {
    /// One vector per field, as [`crate::plot::TraverseFigure`]: `state_names`, `posterior[4]`,
    /// `truth[2]`.
    #[default]
    Columns,
    /// One record per image, as [`crate::report::ReportData`]: `states`, `images`,
    /// `images[4].posterior`, `images[2].truth`.
    Records,
}

impl FieldNames {
    fn states(self) -> &'static str {
        match self {
            FieldNames::Columns => "state_names",
            FieldNames::Records => "states",
        }
    }

    fn images(self) -> &'static str {
        match self {
            FieldNames::Columns => "posterior",
            FieldNames::Records => "images",
        }
    }

    fn at(self, field: &str, image: usize) -> String {
        match self {
            FieldNames::Columns => format!("{field}[{image}]"),
            FieldNames::Records => format!("images[{image}].{field}"),
        }
    }
}

/// Everything the traverse chart shows, for `T` images of `d` states.
///
/// One track per state of the posterior `P(X_t = state | all classifications)`, optionally the
/// entropy of each image before and after the return, the classification as coloured marks,
/// the Viterbi labels and the truth as coloured bands (when given), the images where they
/// disagree, the picks of other methods, and a marker and line at every returned image. Once
/// there are more images than pixels, neighbouring images share a column (posterior and
/// entropy averaged, labels by majority, at most one marker per column).
///
/// ```
/// use downlink_report::chart::{TraverseChart, WIDTH};
/// let chart = TraverseChart {
///     states: vec!["bedrock".into(), "sand".into()],
///     index: vec![0, 1, 2],
///     posterior: vec![vec![0.9, 0.1], vec![0.4, 0.6], vec![0.2, 0.8]],
///     classification: vec![Some(0), Some(1), None],
///     selected: vec![1],
///     selected_label: "optimal".into(),
///     ..TraverseChart::default()
/// };
/// let scene = chart.scene(WIDTH).unwrap();
/// let svg = scene.inline_svg("chart");
/// assert!(svg.contains("bedrock") && svg.contains("returned by optimal (1)"));
/// // The returned image is at the centre of the middle third of the 956 px image axis.
/// assert!(svg.contains(r#"x1="650.0""#));
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TraverseChart {
    /// Name of each of the `d` states (1 to 8).
    pub states: Vec<String>,
    /// Traverse index of each image, strictly ascending (gaps are drawn as gaps).
    pub index: Vec<usize>,
    /// `P(X_t | all Y)` of each image: `d` probabilities summing to 1.
    pub posterior: Vec<Vec<f64>>,
    /// Classified state of each image, `None` for soft evidence or unknown.
    pub classification: Vec<Option<usize>>,
    /// Viterbi state of each image, if shown.
    pub viterbi: Option<Vec<usize>>,
    /// True state of each image (`None` where unknown), if shown.
    pub truth: Option<Vec<Option<usize>>>,
    /// `(before, after)` expected entropy of each image in bits, in `[0, log2 d]`, if shown.
    pub entropy: Option<Vec<(f64, f64)>>,
    /// Novelty percentile of each image in `[0, 100]` (its residual against the classifier's
    /// training features, calibrated on out-of-fold training images), if shown: a track with a
    /// dashed line at [`NOVEL_PERCENTILE`].
    pub novelty: Option<Vec<f64>>,
    /// Traverse indices of the returned images (any order, repeats ignored).
    pub selected: Vec<usize>,
    /// Name of the method that returns them (empty: "returned").
    pub selected_label: String,
    /// Other methods and the traverse indices they would return.
    pub comparisons: Vec<(String, Vec<usize>)>,
    /// Tool tip of each image; when given, columns get hover areas with tool tips.
    pub hover: Option<Vec<String>>,
    /// Whether a returned marker links to `#row-<index>` (a table row of the page).
    pub link_rows: bool,
    /// How error messages name the fields.
    pub names: FieldNames,
}

impl TraverseChart {
    /// Checks the lengths, probabilities and indices. `O(T d + picks log T)`.
    ///
    /// # Errors
    /// [`ChartError::Empty`] for no states or images, [`ChartError::TooManyStates`] beyond
    /// 8, [`ChartError::LengthMismatch`] for a field of the wrong length,
    /// [`ChartError::NotInTraverseOrder`], [`ChartError::InvalidValue`] for a probability or
    /// entropy out of range (or NaN), [`ChartError::NotNormalised`] for a posterior not summing
    /// to 1, [`ChartError::IndexOutOfRange`] for a state index `>= d` and
    /// [`ChartError::UnknownImage`] for a pick that is not among `index`.
    pub fn check(&self) -> Result<(), ChartError> {
        let n = self.names;
        let d = self.states.len();
        if d == 0 {
            return Err(ChartError::Empty { field: n.states().into() });
        }
        if d > palette::MAX_STATES {
            return Err(ChartError::TooManyStates { states: d, max: palette::MAX_STATES });
        }
        let t = self.index.len();
        if t == 0 {
            return Err(ChartError::Empty { field: n.images().into() });
        }
        let same_length = |field: &str, got: usize| {
            if got == t {
                Ok(())
            } else {
                Err(ChartError::LengthMismatch {
                    field: field.into(),
                    expected: t,
                    got,
                    per: "image",
                })
            }
        };
        same_length("posterior", self.posterior.len())?;
        same_length("classification", self.classification.len())?;
        if let Some(v) = &self.viterbi {
            same_length("viterbi", v.len())?;
        }
        if let Some(v) = &self.truth {
            same_length("truth", v.len())?;
        }
        if let Some(v) = &self.entropy {
            same_length("entropy", v.len())?;
        }
        if let Some(v) = &self.hover {
            same_length("hover", v.len())?;
        }
        if let Some(v) = &self.novelty {
            same_length("novelty", v.len())?;
            if let Some(i) = v.iter().position(|p| !(0.0..=100.0).contains(p)) {
                return Err(ChartError::InvalidValue {
                    field: n.at("novelty", i),
                    value: v[i],
                    expected: "a percentile in [0, 100]".into(),
                });
            }
        }
        let max_entropy = (d as f64).log2();
        for i in 0..t {
            if i > 0 && self.index[i] <= self.index[i - 1] {
                return Err(ChartError::NotInTraverseOrder {
                    position: i,
                    index: self.index[i],
                    previous: self.index[i - 1],
                });
            }
            probabilities(&n.at("posterior", i), &self.posterior[i], d)?;
            let state = |field: &str, value: Option<usize>| match value {
                Some(value) if value >= d => Err(ChartError::IndexOutOfRange {
                    field: n.at(field, i),
                    position: i,
                    value,
                    limit: d,
                }),
                _ => Ok(()),
            };
            state("classification", self.classification[i])?;
            state("viterbi", self.viterbi.as_ref().map(|v| v[i]))?;
            state("truth", self.truth.as_ref().and_then(|v| v[i]))?;
            if let Some(e) = &self.entropy {
                for (field, v) in [("entropy_before_bits", e[i].0), ("entropy_after_bits", e[i].1)]
                {
                    if !(v.is_finite() && v >= -SLACK && v <= max_entropy + SLACK) {
                        return Err(ChartError::InvalidValue {
                            field: n.at(field, i),
                            value: v,
                            expected: format!("an entropy in [0, log2({d})] bits"),
                        });
                    }
                }
            }
        }
        among("selected", &self.selected, &self.index)?;
        for (_, picks) in &self.comparisons {
            among("comparison", picks, &self.index)?;
        }
        Ok(())
    }

    /// What the chart shows, which decides its layout.
    pub fn parts(&self) -> Parts {
        Parts {
            states: self.states.len(),
            entropy: self.entropy.is_some(),
            novelty: self.novelty.is_some(),
            viterbi: self.viterbi.is_some(),
            truth: self.truth.as_ref().is_some_and(|v| v.iter().any(Option::is_some)),
            comparisons: self.comparisons.len(),
        }
    }

    /// The layout of the chart on a canvas `width` pixels wide (see [`TraverseLayout::new`]);
    /// meaningful for checked input.
    pub fn layout(&self, width: f64) -> TraverseLayout {
        let first = self.index.first().copied().unwrap_or(0);
        let last = self.index.last().copied().unwrap_or(first);
        TraverseLayout::new(width, first, last, &self.parts())
    }

    /// Checks the input ([`TraverseChart::check`]) and composes the chart on a canvas `width`
    /// pixels wide. `O(T d)` time; `O(min(T, width) d)` shapes.
    ///
    /// # Errors
    /// As [`TraverseChart::check`].
    pub fn scene(&self, width: f64) -> Result<Scene, ChartError> {
        self.check()?;
        let layout = self.layout(width);
        Ok(compose(self, &layout))
    }
}

/// `p` has `d` entries in `[0, 1]` summing to 1.
pub(crate) fn probabilities(field: &str, p: &[f64], d: usize) -> Result<(), ChartError> {
    if p.len() != d {
        return Err(ChartError::LengthMismatch {
            field: field.into(),
            expected: d,
            got: p.len(),
            per: "state",
        });
    }
    for (s, &v) in p.iter().enumerate() {
        if !(v.is_finite() && (-SLACK..=1.0 + SLACK).contains(&v)) {
            return Err(ChartError::InvalidValue {
                field: format!("{field}[{s}]"),
                value: v,
                expected: "a probability in [0, 1]".into(),
            });
        }
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        return Err(ChartError::NotNormalised {
            field: field.into(),
            sum,
            tolerance: SUM_TOLERANCE,
        });
    }
    Ok(())
}

/// Every pick is one of the ascending `index`.
pub(crate) fn among(field: &str, picks: &[usize], index: &[usize]) -> Result<(), ChartError> {
    match picks.iter().position(|p| index.binary_search(p).is_err()) {
        Some(position) => {
            Err(ChartError::UnknownImage { field: field.into(), position, index: picks[position] })
        }
        None => Ok(()),
    }
}

/// One drawn column: one image, or neighbouring images binned together.
struct Column {
    /// Positions `lo..hi` of its images.
    lo: usize,
    hi: usize,
    bin: usize,
    x0: f64,
    x1: f64,
    posterior: Vec<f64>,
    class_state: Option<usize>,
    viterbi: Option<usize>,
    truth: Option<usize>,
    mismatch: bool,
    entropy: (f64, f64),
    /// The largest novelty percentile of its images (a single novel image stays visible).
    novelty: f64,
}

/// Groups the images into columns (at most one per pixel).
fn columns(chart: &TraverseChart, layout: &TraverseLayout) -> Vec<Column> {
    let d = chart.states.len();
    layout
        .bins
        .group(&chart.index)
        .into_iter()
        .map(|(bin, r)| {
            let (x0, x1) = layout.column(bin);
            let viterbi = chart.viterbi.as_ref().map(|v| &v[r.clone()]);
            let truth = chart.truth.as_ref().map(|v| &v[r.clone()]);
            let entropy = chart.entropy.as_ref().map(|v| &v[r.clone()]);
            Column {
                bin,
                x0,
                x1,
                posterior: (0..d)
                    .map(|s| mean(chart.posterior[r.clone()].iter().map(|p| p[s])))
                    .collect(),
                class_state: majority(chart.classification[r.clone()].iter().flatten().copied(), d),
                viterbi: viterbi.and_then(|v| majority(v.iter().copied(), d)),
                truth: truth.and_then(|v| majority(v.iter().flatten().copied(), d)),
                mismatch: match (viterbi, truth) {
                    (Some(v), Some(t)) => v.iter().zip(t).any(|(v, t)| t.is_some_and(|t| t != *v)),
                    _ => false,
                },
                entropy: entropy.map_or((0.0, 0.0), |e| {
                    (mean(e.iter().map(|e| e.0)), mean(e.iter().map(|e| e.1)))
                }),
                novelty: chart
                    .novelty
                    .as_ref()
                    .map_or(0.0, |v| v[r.clone()].iter().copied().fold(0.0, f64::max)),
                lo: r.start,
                hi: r.end,
            }
        })
        .collect()
}

/// Sorted, deduplicated picks, one per column (markers closer than a pixel would overlap).
fn thin(picks: &[usize], layout: &TraverseLayout) -> Vec<usize> {
    let mut v = picks.to_vec();
    v.sort_unstable();
    v.dedup();
    v.dedup_by_key(|i| layout.bins.of(*i));
    v
}

/// Track and row names on the left.
const LABEL: Font = Font { size: 11.0, bold: false, fill: MUTED };
/// Tick labels.
const TICK: Font = Font { size: 10.0, bold: false, fill: MUTED };
/// Axis captions.
const CAPTION: Font = Font { size: 11.5, bold: false, fill: MUTED };
/// Track names.
const NAME: Font = Font { size: 12.0, bold: true, fill: INK };
/// Index labels of returned images.
const MARK: Font = Font { size: 10.0, bold: true, fill: INK };
/// Right-aligned, vertically centred.
const END_MIDDLE: (Anchor, Baseline) = (Anchor::End, Baseline::Middle);
/// Right-aligned, on the baseline.
const END: (Anchor, Baseline) = (Anchor::End, Baseline::Alphabetic);
/// Centred, on the baseline.
const MIDDLE: (Anchor, Baseline) = (Anchor::Middle, Baseline::Alphabetic);

/// The top and bottom tick labels of a track.
fn track_ticks(layout: &TraverseLayout, b: Band, top: &str) -> [Item; 2] {
    let x = layout.left - 5.0;
    [
        Item::text(TICK, (x, b.top), top, (Anchor::End, Baseline::Hanging)),
        Item::text(TICK, (x, b.bottom()), "0", END),
    ]
}

/// A rectangle item.
fn rect(x: f64, y: f64, w: f64, h: f64, fill: Rgb, opacity: f64) -> Item {
    Item::Rect { x, y, w, h, fill, opacity }
}

/// A solid line item.
fn line(from: (f64, f64), to: (f64, f64), stroke: Rgb, width: f64, opacity: f64) -> Item {
    Item::Line { from, to, stroke, width, opacity, dashed: false }
}

/// A right-aligned row label in the left margin.
fn row_label(layout: &TraverseLayout, s: &str, y_mid: f64) -> Item {
    Item::text(LABEL, (layout.left - 8.0, y_mid), s, END_MIDDLE)
}

/// Step-shaped areas over the columns, `value / max` of the band's height; one polygon per run
/// of touching columns.
fn step_areas(
    cols: &[Column],
    band: Band,
    max: f64,
    fill: Rgb,
    opacity: f64,
    value: impl Fn(&Column) -> f64,
) -> Vec<Item> {
    let base = band.bottom();
    let y = |v: f64| base - (v / max).clamp(0.0, 1.0) * band.height;
    let keyed: Vec<(usize, ())> = cols.iter().map(|c| (c.bin, ())).collect();
    runs(&keyed)
        .into_iter()
        .map(|(r, ())| {
            let mut points = vec![(cols[r.start].x0, base)];
            for col in &cols[r.clone()] {
                let v = y(value(col));
                points.extend([(col.x0, v), (col.x1, v)]);
            }
            points.push((cols[r.end - 1].x1, base));
            Item::Polygon { points, fill, opacity, title: None }
        })
        .collect()
}

/// One rectangle per run of touching columns with the same (known or unknown) state.
fn band(cols: &[Column], b: Band, key: impl Fn(&Column) -> Option<usize>) -> Vec<Item> {
    let keyed: Vec<(usize, Option<usize>)> = cols.iter().map(|c| (c.bin, key(c))).collect();
    runs(&keyed)
        .into_iter()
        .map(|(r, k)| {
            let (x0, x1) = (cols[r.start].x0, cols[r.end - 1].x1);
            rect(x0, b.top, x1 - x0, b.height, k.map_or(UNKNOWN, palette::state), 1.0)
        })
        .collect()
}

/// A diamond (other methods' picks) centred on `(x, y)`.
fn diamond(x: f64, y: f64, r: f64, fill: Rgb) -> Item {
    Item::Polygon {
        points: vec![(x, y - r), (x + r, y), (x, y + r), (x - r, y)],
        fill,
        opacity: 1.0,
        title: None,
    }
}

/// Tool tip of a column: the image's own, or a summary of the images binned into it
/// (`selected`: the returned images, ascending).
fn column_title(
    chart: &TraverseChart,
    hover: &[String],
    selected: &[usize],
    col: &Column,
) -> String {
    if col.hi - col.lo == 1 {
        return hover[col.lo].clone();
    }
    let (first, last) = (chart.index[col.lo], chart.index[col.hi - 1]);
    let posterior: Vec<String> =
        chart.states.iter().zip(&col.posterior).map(|(s, v)| format!("{s} {v:.2}")).collect();
    let mut t = format!(
        "images {first}–{last} ({} images in this column)\nmean posterior: {}",
        col.hi - col.lo,
        posterior.join(" · ")
    );
    if chart.entropy.is_some() {
        let _ = write!(t, "\nmean entropy: {:.3} → {:.3} bits", col.entropy.0, col.entropy.1);
    }
    if chart.novelty.is_some() {
        let _ = write!(t, "\nlargest novelty percentile: {:.1}", col.novelty);
    }
    let from = selected.partition_point(|&i| i < first);
    let to = selected.partition_point(|&i| i <= last);
    let returned: Vec<String> = selected[from..to].iter().map(|i| i.to_string()).collect();
    if !returned.is_empty() {
        let _ = write!(t, "\nRETURNED: {}", returned.join(", "));
    }
    t
}

/// The novelty track: each column's percentile, the columns above [`NOVEL_PERCENTILE`] in the
/// accent colour, and a dashed line at that level.
fn novelty_track(cols: &[Column], layout: &TraverseLayout, b: Band) -> Vec<Item> {
    let (left, right) = (layout.left, layout.right());
    let mut items = vec![rect(left, b.top, layout.plot_width, b.height, TRACK, 1.0)];
    items.extend(step_areas(cols, b, 100.0, BEFORE, 1.0, |c| c.novelty));
    let novel: Vec<&Column> = cols.iter().filter(|c| c.novelty > NOVEL_PERCENTILE).collect();
    for c in novel {
        let h = c.novelty / 100.0 * b.height;
        items.push(rect(c.x0, b.bottom() - h, c.x1 - c.x0, h, NOVEL, 1.0));
    }
    let y = b.bottom() - NOVEL_PERCENTILE / 100.0 * b.height;
    items.push(Item::Line {
        from: (left, y),
        to: (right, y),
        stroke: NOVEL,
        width: 0.8,
        opacity: 1.0,
        dashed: true,
    });
    items.push(line((left, b.bottom()), (right, b.bottom()), MUTED, 0.6, 1.0));
    items.push(Item::text(NAME, (left - 30.0, b.top + 17.0), "novelty", END));
    let note = format!("percentile (> {NOVEL_PERCENTILE:.0}: novel)");
    items.push(Item::text(LABEL, (left - 30.0, b.top + 34.0), &note, END));
    items.extend(track_ticks(layout, b, "100"));
    items
}

/// The whole chart.
fn compose(chart: &TraverseChart, layout: &TraverseLayout) -> Scene {
    let d = chart.states.len();
    let cols = columns(chart, layout);
    let mut returned = chart.selected.clone();
    returned.sort_unstable();
    returned.dedup();
    let selected = thin(&returned, layout);
    let (left, right) = (layout.left, layout.right());
    let top = layout.tracks[0].top;
    let method = if chart.selected_label.is_empty() { "returned" } else { &chart.selected_label };
    let mut items = Vec::with_capacity(16 * cols.len());

    // Returned images: a faint band behind everything.
    let sel_w = layout.cell().max(2.0);
    for &i in &selected {
        let h = layout.rows_bottom - top + 4.0;
        items.push(rect(layout.x(i) - sel_w / 2.0, top - 4.0, sel_w, h, RETURNED, 0.07));
    }

    // Posterior tracks.
    let post_mid = (top + layout.tracks[d - 1].bottom()) / 2.0;
    for (dx, caption) in [(14.0, "P(state |"), (28.0, "all classifications)")] {
        items.push(Item::vertical_text(CAPTION, (dx, post_mid), caption, MIDDLE));
    }
    for (s, b) in layout.tracks.iter().enumerate() {
        let colour = palette::state(s);
        items.push(rect(left, b.top, layout.plot_width, b.height, TRACK, 1.0));
        items.push(Item::Line {
            from: (left, b.mid()),
            to: (right, b.mid()),
            stroke: GRID,
            width: 0.7,
            opacity: 1.0,
            dashed: true,
        });
        items.extend(step_areas(&cols, *b, 1.0, colour, 0.85, |c| c.posterior[s]));
        items.push(line((left, b.bottom()), (right, b.bottom()), MUTED, 0.6, 1.0));
        items.push(rect(left - 40.0, b.mid() - 5.0, 10.0, 10.0, colour, 1.0));
        items.push(Item::text(NAME, (left - 46.0, b.mid()), &chart.states[s], END_MIDDLE));
        items.extend(track_ticks(layout, *b, "1"));
    }

    // Entropy track.
    if let Some(b) = layout.entropy {
        let h_max = (d as f64).log2().max(f64::MIN_POSITIVE);
        items.push(rect(left, b.top, layout.plot_width, b.height, TRACK, 1.0));
        items.extend(step_areas(&cols, b, h_max, BEFORE, 1.0, |c| c.entropy.0));
        items.extend(step_areas(&cols, b, h_max, MUTED, 0.9, |c| c.entropy.1));
        items.push(line((left, b.bottom()), (right, b.bottom()), MUTED, 0.6, 1.0));
        let (lx, ly) = (left - 30.0, b.top + 34.0);
        items.push(Item::text(NAME, (lx, b.top + 17.0), "entropy (bits)", END));
        items.push(rect(left - 136.0, b.top + 26.0, 9.0, 9.0, BEFORE, 1.0));
        items.push(Item::text(LABEL, (left - 86.0, ly), "before", END));
        items.push(rect(left - 78.0, b.top + 26.0, 9.0, 9.0, MUTED, 1.0));
        items.push(Item::text(LABEL, (lx, ly), "after", END));
        items.extend(track_ticks(layout, b, &format!("{h_max:.2}")));
    }
    if let Some(b) = layout.novelty {
        items.extend(novelty_track(&cols, layout, b));
    }

    // Rows.
    for &(row, b) in &layout.rows {
        match row {
            Row::Classification => {
                items.push(row_label(layout, "classification", b.mid()));
                // Narrower marks while columns are wide enough to show gaps between them.
                for col in &cols {
                    let w = col.x1 - col.x0;
                    let (x, mw) = if w >= 4.0 { (col.x0 + w * 0.15, w * 0.7) } else { (col.x0, w) };
                    let fill = col.class_state.map_or(UNKNOWN, palette::state);
                    items.push(rect(x, b.top, mw, b.height, fill, 1.0));
                }
            }
            Row::Viterbi => {
                items.push(row_label(layout, "Viterbi (most likely)", b.mid()));
                items.extend(band(&cols, b, |c| c.viterbi));
            }
            Row::Truth => {
                items.push(row_label(layout, "truth", b.mid()));
                items.extend(band(&cols, b, |c| c.truth));
            }
            Row::Mismatch => {
                items.push(row_label(layout, "Viterbi ≠ truth", b.mid()));
                items.push(line((left, b.mid()), (right, b.mid()), UNKNOWN, 1.0, 1.0));
                for col in cols.iter().filter(|c| c.mismatch) {
                    let w = (col.x1 - col.x0).max(1.5);
                    let x = (col.x0 + col.x1) / 2.0 - w * 0.35;
                    items.push(rect(x, b.top + 1.0, w * 0.7, b.height - 2.0, INK, 1.0));
                }
            }
            Row::Comparison(k) => {
                let (name, picks) = &chart.comparisons[k];
                let picks = thin(picks, layout);
                let label = format!("{name} would return ({})", picks.len());
                items.push(row_label(layout, &label, b.mid()));
                items.push(line((left, b.mid()), (right, b.mid()), UNKNOWN, 1.0, 1.0));
                for i in picks {
                    items.push(diamond(layout.x(i), b.mid(), 5.0, MUTED));
                }
            }
        }
    }

    // Image axis.
    let axis_y = layout.axis_y;
    items.push(line((left, axis_y), (right, axis_y), MUTED, 1.0, 1.0));
    for tick in index_ticks(layout.first, layout.last, 12) {
        let x = layout.x(tick);
        items.push(line((x, axis_y), (x, axis_y + 4.0), MUTED, 1.0, 1.0));
        items.push(Item::text(TICK, (x, axis_y + 15.0), &tick.to_string(), MIDDLE));
    }
    let caption = "image index along the traverse";
    let mid = left + layout.plot_width / 2.0;
    items.push(Item::text(CAPTION, (mid, axis_y + 34.0), caption, MIDDLE));

    // Hover areas: the tool tip of each column.
    if let Some(hover) = chart.hover.as_deref().filter(|_| cols.len() <= MAX_HOVER_COLUMNS) {
        for col in &cols {
            items.push(Item::Hover {
                x: col.x0,
                y: top,
                w: col.x1 - col.x0,
                h: layout.rows_bottom - top,
                title: column_title(chart, hover, &returned, col),
            });
        }
    }

    // Returned images: a line across the tracks and a marker on top.
    let m = layout.markers;
    let label = format!("returned by {method} ({})", selected.len());
    items.push(row_label(layout, &label, m.top + 6.0));
    let label_every = selected.len() <= MAX_MARKER_LABELS;
    // (centre, half width) of the last index label drawn; labels are about 6.2 px per digit.
    let mut last_label = (f64::NEG_INFINITY, 0.0);
    for &i in &selected {
        let x = layout.x(i);
        items.push(line((x, top - 4.0), (x, layout.rows_bottom), RETURNED, 1.0, 0.6));
        let pos = chart.index.binary_search(&i).unwrap_or(0);
        let name = chart
            .hover
            .as_ref()
            .and_then(|h| h[pos].lines().next().map(str::to_owned))
            .unwrap_or_else(|| format!("image {i}"));
        let mut marker = vec![Item::Polygon {
            points: vec![(x - 6.0, m.top), (x + 6.0, m.top), (x, m.bottom())],
            fill: RETURNED,
            opacity: 1.0,
            title: Some(format!("returned: {name}")),
        }];
        let half = 3.1 * i.to_string().len() as f64 + 2.0;
        if label_every && x - last_label.0 >= last_label.1 + half {
            marker.push(Item::text(MARK, (x, m.top - 5.0), &i.to_string(), MIDDLE));
            last_label = (x, half);
        }
        if chart.link_rows {
            items.push(Item::Link { href: format!("#row-{i}"), items: marker });
        } else {
            items.extend(marker);
        }
    }

    let truth = if layout.row(Row::Truth).is_some() { ", truth" } else { "" };
    Scene {
        width: layout.width,
        height: layout.height,
        label: format!(
            "Traverse of {} images: posterior per state, classification{truth} and the {} images \
             returned by {method}",
            chart.index.len(),
            selected.len()
        ),
        items,
    }
}
