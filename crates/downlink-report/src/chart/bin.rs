//! Binning of a long traverse into pixel columns: neighbouring images share a column once there
//! are more images than pixels; continuous tracks are averaged ([`mean`]), labels take the
//! majority ([`majority`]), and touching columns with equal labels merge into runs ([`runs`]).

use std::ops::Range;

/// Image indices `first..=last` split into `count` equal bins (columns).
///
/// ```
/// use downlink_report::chart::bin::Bins;
/// // 10 images in 4 columns: 0-2, 3-4, 5-7, 8-9 (bin = offset * 4 / 10, rounded down).
/// let bins = Bins::new(0, 9, 4);
/// assert_eq!(bins.count(), 4);
/// assert_eq!((0..10).map(|i| bins.of(i)).collect::<Vec<_>>(), [0, 0, 0, 1, 1, 2, 2, 2, 3, 3]);
/// // Never more bins than images.
/// assert_eq!(Bins::new(5, 7, 100).count(), 3);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bins {
    first: usize,
    span: usize,
    count: usize,
}

impl Bins {
    /// Bins for indices `first..=last` (`last < first` counts as `last = first`), at most
    /// `max_bins` of them (at least one), one per index when there are few enough.
    pub fn new(first: usize, last: usize, max_bins: usize) -> Bins {
        let span = last.saturating_sub(first).saturating_add(1);
        Bins { first, span, count: span.min(max_bins).max(1) }
    }

    /// Number of bins.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Number of image indices covered, `last - first + 1`.
    pub fn span(&self) -> usize {
        self.span
    }

    /// The first index covered.
    pub fn first(&self) -> usize {
        self.first
    }

    /// The bin of image `index` (clamped into `first..=last`). `O(1)`.
    pub fn of(&self, index: usize) -> usize {
        let offset = index.saturating_sub(self.first).min(self.span - 1);
        (offset as u128 * self.count as u128 / self.span as u128) as usize
    }

    /// Groups ascending `indices` by bin: `(bin, positions in indices)`, one entry per bin that
    /// holds any index, in order. `O(len)`.
    ///
    /// ```
    /// use downlink_report::chart::bin::Bins;
    /// let bins = Bins::new(0, 9, 4);
    /// assert_eq!(bins.group(&[0, 2, 8]), vec![(0, 0..2), (3, 2..3)]);
    /// ```
    pub fn group(&self, indices: &[usize]) -> Vec<(usize, Range<usize>)> {
        let mut out: Vec<(usize, Range<usize>)> = Vec::new();
        for (pos, &i) in indices.iter().enumerate() {
            let bin = self.of(i);
            match out.last_mut() {
                Some((b, r)) if *b == bin => r.end = pos + 1,
                _ => out.push((bin, pos..pos + 1)),
            }
        }
        out
    }
}

/// Mean of `values`; 0 for none.
///
/// ```
/// assert_eq!(downlink_report::chart::bin::mean([1.0, 2.0, 6.0].into_iter()), 3.0);
/// ```
pub fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The most frequent of `values` below `d` (ties to the smallest; values `>= d` are ignored);
/// `None` when there is none. `O(len + d)`.
///
/// ```
/// use downlink_report::chart::bin::majority;
/// assert_eq!(majority([2, 1, 2, 1].into_iter(), 3), Some(1));
/// assert_eq!(majority([2, 2, 0].into_iter(), 3), Some(2));
/// assert_eq!(majority(std::iter::empty(), 3), None);
/// ```
pub fn majority(values: impl Iterator<Item = usize>, d: usize) -> Option<usize> {
    let mut counts = vec![0usize; d];
    for v in values.filter(|&v| v < d) {
        counts[v] += 1;
    }
    let best = (0..d).max_by(|&a, &b| counts[a].cmp(&counts[b]).then(b.cmp(&a)))?;
    (counts[best] > 0).then_some(best)
}

/// Runs of equal keys over touching bins: for `(bin, key)` in bin order, the position ranges
/// `start..end` (into the input) of maximal runs whose bins follow each other (`bin + 1`) and
/// whose keys are equal. `O(len)`.
///
/// ```
/// use downlink_report::chart::bin::runs;
/// let cols = [(0, 'a'), (1, 'a'), (2, 'b'), (4, 'b'), (5, 'b')];
/// // Bin 3 is empty, so the b's before and after it are two runs.
/// assert_eq!(runs(&cols), vec![(0..2, 'a'), (2..3, 'b'), (3..5, 'b')]);
/// ```
pub fn runs<K: PartialEq + Copy>(keyed: &[(usize, K)]) -> Vec<(Range<usize>, K)> {
    let mut out: Vec<(Range<usize>, K)> = Vec::new();
    for (pos, &(bin, key)) in keyed.iter().enumerate() {
        match out.last_mut() {
            Some((r, k)) if *k == key && keyed[r.end - 1].0 + 1 == bin => r.end = pos + 1,
            _ => out.push((pos..pos + 1, key)),
        }
    }
    out
}
