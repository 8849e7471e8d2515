//! The track through the image positions: distance along it ([`track_distances`]) and
//! where it crosses from one mapped unit to another ([`mapped_crossings`]).

use crate::{Positions, ProjectedMap};
use serde::{Deserialize, Serialize};

/// Cumulative distance in metres along the polyline through the image positions, in image
/// order: 0 at the first image.
///
/// ```
/// let p = downlink_map::Positions::new(vec![[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]], vec![1.0; 3]).unwrap();
/// assert_eq!(downlink_map::track_distances(&p), vec![0.0, 5.0, 11.0]);
/// ```
///
/// # Complexity
/// `O(n)`.
pub fn track_distances(positions: &Positions) -> Vec<f64> {
    let mut total = 0.0;
    let mut out = Vec::with_capacity(positions.len());
    let xy = positions.xy();
    for (t, p) in xy.iter().enumerate() {
        if t > 0 {
            total += (p[0] - xy[t - 1][0]).hypot(p[1] - xy[t - 1][1]);
        }
        out.push(total);
    }
    out
}

/// Where the track changes mapped unit between two consecutive images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// The crossing lies between image `after_image` and image `after_image + 1`.
    pub after_image: usize,
    /// The unit at image `after_image` (`None`: outside every polygon).
    pub from: Option<String>,
    /// The unit at image `after_image + 1` (`None`: outside every polygon).
    pub to: Option<String>,
    /// Along-track position in metres ([`track_distances`]) of the first point of the segment
    /// from image `after_image` to the next that lies on a polygon boundary.
    pub along_track_m: f64,
    /// Projected x of that point, metres.
    pub x: f64,
    /// Projected y of that point, metres.
    pub y: f64,
}

/// The unit changes along the track: one [`Crossing`] per pair of consecutive images whose
/// units (by the first-feature rule, outside included) differ, located at the first
/// intersection of the segment between them with any polygon boundary. A segment that
/// leaves a unit and comes back to it is no crossing; a segment across several boundaries
/// gives one crossing at the first.
///
/// # Complexity
/// `O(n (log E + k))` for `n` images: a point location per image, and for each unit change
/// an R-tree search of the edges whose boxes meet the segment's (`k` of them).
pub fn mapped_crossings(map: &ProjectedMap, positions: &Positions) -> Vec<Crossing> {
    let xy = positions.xy();
    let along = track_distances(positions);
    let units: Vec<Option<usize>> = xy.iter().map(|&p| map.unit_at(p)).collect();
    let name = |u: Option<usize>| u.map(|u| map.units()[u].clone());
    let mut out = Vec::new();
    for t in 1..xy.len() {
        if units[t] == units[t - 1] {
            continue;
        }
        let (p, q) = (xy[t - 1], xy[t]);
        // Units differ, so the closed segment meets a boundary; s = 1 only if rounding hid it.
        let s = map.boundaries().first_intersection(p, q).unwrap_or(1.0);
        out.push(Crossing {
            after_image: t - 1,
            from: name(units[t - 1]),
            to: name(units[t]),
            along_track_m: along[t - 1] + s * (along[t] - along[t - 1]),
            x: p[0] + s * (q[0] - p[0]),
            y: p[1] + s * (q[1] - p[1]),
        });
    }
    out
}
