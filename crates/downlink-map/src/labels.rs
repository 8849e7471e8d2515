//! Unit labels of images from the map ([`label_from_map`]) and the Gaussian probability of
//! each unit at a position ([`unit_probabilities`]).

use crate::{MapError, Positions, ProjectedMap};
use serde::{Deserialize, Serialize};

/// A margin of 2 sigmas: an image is labelled when its position is at least two sigmas from
/// every boundary (at a straight boundary, a label probability of at least
/// `Phi(2) = 0.977`).
pub const DEFAULT_MARGIN: f64 = 2.0;

/// The map's answer for one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageLabel {
    /// The unit at the image's position by the first-feature rule; `None` outside every
    /// polygon. A position on a boundary is inside (polygons are closed).
    pub unit: Option<String>,
    /// Distance in metres to the nearest polygon edge of any unit (outer rings and holes).
    pub boundary_distance_m: f64,
    /// Probability that `unit` is right under `N(position, sigma^2 I)`: the Gaussian mass of
    /// `unit`'s region, or, outside every polygon, the mass outside every polygon. 1 when
    /// sigma is 0.
    pub label_probability: f64,
    /// `unit` when `boundary_distance_m >= margin * sigma`, else `None`.
    pub label: Option<String>,
}

/// Counts over the images.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct LabelSummary {
    /// Images with a label.
    pub labelled: usize,
    /// Images inside a unit but closer than `margin * sigma` to a boundary.
    pub ambiguous: usize,
    /// Images outside every polygon.
    pub outside: usize,
}

/// The map's labels for a sequence of images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapLabels {
    /// The margin in sigmas the labels were made with.
    pub margin: f64,
    /// One entry per image, in image order.
    pub images: Vec<ImageLabel>,
    /// Counts of labelled, ambiguous and outside images.
    pub summary: LabelSummary,
}

/// The Gaussian probability of each unit at `(x, y)` (projected metres) under
/// `N((x, y), sigma^2 I)`: one entry per unit in [`ProjectedMap::units`] order (first
/// appearance in the file), then one for falling outside every polygon. Unit regions follow
/// the first-feature rule (see [`ProjectedMap`]). With `sigma = 0`, the indicator of the
/// unit at the point ([`ProjectedMap::unit_at`]), or of outside.
///
/// Each entry is the exact integral over the unit's region up to about `1e-15` per edge
/// within `10 sigma` of the point (edge decomposition with Owen's T, see
/// [`crate::gauss`]); edges farther away change it by less than `1e-22` each and are not
/// visited. The entries are in `[0, 1]` and sum to 1 (the outside entry is 1 minus the
/// units').
///
/// # Errors
/// [`MapError::Parameter`] when `x` or `y` is not finite or `sigma` is not a finite number
/// `>= 0`.
///
/// # Complexity
/// `O(log E + k)`: two R-tree searches and `k` edges near the point or met by the
/// horizontal ray from it, each near edge costing two quadratures of 20 to 240 nodes; plus
/// the length of any ring the point lies exactly on.
pub fn unit_probabilities(
    map: &ProjectedMap,
    x: f64,
    y: f64,
    sigma: f64,
) -> Result<Vec<f64>, MapError> {
    if !(x.is_finite() && y.is_finite()) {
        return Err(MapError::parameter("position", format!("expected finite x, y, got {x}, {y}")));
    }
    check_sigma(sigma)?;
    let n = map.units().len();
    let mut p = vec![0.0; n + 1];
    if sigma == 0.0 {
        p[map.unit_at([x, y]).unwrap_or(n)] = 1.0;
        return Ok(p);
    }
    map.regions().add_masses([x, y], sigma, &mut p[..n]);
    for v in &mut p[..n] {
        *v = v.clamp(0.0, 1.0);
    }
    p[n] = (1.0 - p[..n].iter().sum::<f64>()).clamp(0.0, 1.0);
    Ok(p)
}

fn check_sigma(sigma: f64) -> Result<(), MapError> {
    if sigma.is_finite() && sigma >= 0.0 {
        Ok(())
    } else {
        Err(MapError::parameter(
            "sigma",
            format!("expected a finite number >= 0 (metres), got {sigma}"),
        ))
    }
}

/// Labels every image from the map: its unit, its distance to the nearest boundary, the
/// probability that the unit is right, and the unit as a label when the position is at
/// least `margin` sigmas from every boundary.
///
/// A position exactly on a boundary is inside the first feature that holds it, at distance
/// 0, so it is never labelled when `margin * sigma > 0`; with sigma 0 every position inside
/// a unit is labelled.
///
/// # Errors
/// [`MapError::Parameter`] when `margin` is not a finite number `>= 0`.
///
/// # Complexity
/// `O(n (log E + k))` for `n` images (see [`unit_probabilities`]).
pub fn label_from_map(
    map: &ProjectedMap,
    positions: &Positions,
    margin: f64,
) -> Result<MapLabels, MapError> {
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(MapError::parameter(
            "margin",
            format!("expected a finite number >= 0 (sigmas), got {margin}"),
        ));
    }
    let n = map.units().len();
    let mut summary = LabelSummary::default();
    let mut images = Vec::with_capacity(positions.len());
    for (&xy, &sigma) in positions.xy().iter().zip(positions.sigma_m()) {
        let unit = map.unit_at(xy);
        let distance = map.boundary_distance(xy);
        let probs = unit_probabilities(map, xy[0], xy[1], sigma)?;
        let name = unit.map(|u| map.units()[u].clone());
        let label = name.clone().filter(|_| distance >= margin * sigma);
        match (&name, &label) {
            (None, _) => summary.outside += 1,
            (Some(_), Some(_)) => summary.labelled += 1,
            (Some(_), None) => summary.ambiguous += 1,
        }
        images.push(ImageLabel {
            unit: name,
            boundary_distance_m: distance,
            label_probability: probs[unit.unwrap_or(n)],
            label,
        });
    }
    Ok(MapLabels { margin, images, summary })
}
