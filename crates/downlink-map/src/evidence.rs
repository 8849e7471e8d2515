//! The map as evidence about each image's state.
//!
//! For the states `x` of a model whose names include every unit of the map,
//!
//! ```text
//! p_t(x) = P(X_t = x | map, position_t, sigma_t) = P_map(unit x | t) + P_map(outside | t) / d,
//! ```
//!
//! the mass of unit `x`'s region under `N(position_t, sigma_t^2 I)` ([`unit_probabilities`])
//! plus an equal share of the mass off the map (an unmapped place says nothing about the
//! unit). A state that no unit names gets only its share of the mass off the map. The rows sum
//! to 1; [`downlink_core::hmm::mixed_factors`] mixes them with uniform by a trust weight before
//! they multiply the evidence.
//!
//! # Complexity
//! `O(n (log E + k))` for `n` images, as [`unit_probabilities`].

use crate::{unit_probabilities, MapError, Positions, ProjectedMap};
use downlink_core::eval::{estimate_crossings, CrossingEstimate, MappedCrossing};
use downlink_core::hmm::PosteriorChain;
use downlink_core::hmm::{fit_mixing_weight, mixed_factors, Evidence, HmmError, MixingFitParams};
use downlink_core::Matrix;
use serde::{Deserialize, Serialize};

/// The state probabilities `p_t(x)` of every image (rows) and state (columns, in the order of
/// `states`).
///
/// # Errors
/// [`MapError::Document`] naming the map's units that are not among `states` (every unit must
/// be a state of the model, so that the map's evidence means something); [`MapError::Parameter`]
/// for a non-finite position or a bad sigma.
///
/// ```
/// use downlink_map::{state_probabilities, MapParams, Positions, Projection, UnitMap};
/// let text = r#"{"type": "FeatureCollection", "features": [
///   {"type": "Feature", "properties": {"unit": "sand"}, "geometry": {"type": "Polygon",
///    "coordinates": [[[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]]}}]}"#;
/// let map = UnitMap::from_geojson_str(text, "units.geojson", &MapParams::default()).unwrap();
/// let map = map.project(&Projection::Identity).unwrap();
/// // Deep inside the sand polygon, and on its western edge (half of the mass off the map).
/// let at = Positions::new(vec![[50.0, 50.0], [0.0, 50.0]], vec![1.0, 1.0]).unwrap();
/// let states = ["bedrock".to_string(), "sand".to_string()];
/// let p = state_probabilities(&map, &at, &states).unwrap();
/// assert!((p.get(0, 1) - 1.0).abs() < 1e-12);
/// assert!((p.get(1, 1) - 0.75).abs() < 1e-9); // 0.5 + 0.5 / 2
/// assert!((p.get(1, 0) - 0.25).abs() < 1e-9);
/// ```
pub fn state_probabilities(
    map: &ProjectedMap,
    positions: &Positions,
    states: &[String],
) -> Result<Matrix, MapError> {
    let missing: Vec<&String> = map.units().iter().filter(|u| !states.contains(u)).collect();
    if !missing.is_empty() {
        let names: Vec<String> = missing.iter().map(|u| format!("{u:?}")).collect();
        return Err(MapError::Document {
            file: map.file().to_owned(),
            message: format!(
                "map unit(s) {} are not states of the model [{}]; name every unit as a state, \
                 or fit a model whose states include them",
                names.join(", "),
                states.join(", ")
            ),
        });
    }
    let d = states.len();
    let column: Vec<usize> =
        map.units().iter().map(|u| states.iter().position(|s| s == u).unwrap_or(0)).collect();
    let mut out = Matrix::zeros(positions.len(), d);
    for (t, (xy, &sigma)) in positions.xy().iter().zip(positions.sigma_m()).enumerate() {
        let p = unit_probabilities(map, xy[0], xy[1], sigma)?;
        let off = p[p.len() - 1] / d as f64;
        for x in 0..d {
            out.set(t, x, off);
        }
        for (u, &col) in column.iter().enumerate() {
            out.set(t, col, out.get(t, col) + p[u]);
        }
        // Rounding can leave the row a few ulps from 1; the states' rows must sum to 1.
        let sum: f64 = out.row(t).iter().sum();
        if sum > 0.0 {
            out.row_mut(t).iter_mut().for_each(|v| *v /= sum);
        }
    }
    Ok(out)
}

/// How much the map is trusted: the weight `W` of [`mixed_factors`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MapTrust {
    /// A fixed weight in `[0, 1]`.
    Fixed(f64),
    /// The weight the traverse supports ([`fit_mixing_weight`], at most 0.95).
    Auto,
}

/// The default trust: a fixed 0.25, the largest weight that in every measurement of
/// `docs/design/map.md` (simulated traverses and real images on a synthetic map, boundaries as
/// mapped and displaced) kept state estimation at least as good as without the map, or within
/// a point of it.
pub const DEFAULT_MAP_TRUST: MapTrust = MapTrust::Fixed(0.25);

impl std::str::FromStr for MapTrust {
    type Err = String;

    /// `auto`, or a number in `[0, 1]`.
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "auto" {
            return Ok(MapTrust::Auto);
        }
        match s.parse::<f64>() {
            Ok(w) if (0.0..=1.0).contains(&w) => Ok(MapTrust::Fixed(w)),
            _ => Err(format!("expected a weight in [0, 1] or auto, got {s:?}")),
        }
    }
}

/// The map's evidence as it entered a traverse: the state probabilities and the trust used.
#[derive(Debug, Clone, PartialEq)]
pub struct MapEvidence {
    /// `p_t(x)` per image and state ([`state_probabilities`]).
    pub probabilities: Matrix,
    /// The weight used.
    pub trust: f64,
    /// Whether the weight was fitted to the traverse ([`MapTrust::Auto`]).
    pub fitted: bool,
}

/// Multiplies the map's evidence into `evidence`: `e_t(x) <- e_t(x) m_t(x)` with
/// `m_t(x) = W p_t(x) + (1 - W) / d` ([`mixed_factors`]), `W` as `trust` says. Returns what
/// was used.
///
/// # Errors
/// As [`state_probabilities`]; [`MapError::Evidence`] when the map rules out every state the
/// images allow at an image (possible only with a trust of 1).
///
/// # Complexity
/// [`state_probabilities`] plus `O(T d)`, and `O(G T d)` for [`MapTrust::Auto`].
pub fn apply_map_evidence(
    map: &ProjectedMap,
    positions: &Positions,
    evidence: &mut Evidence,
    states: &[String],
    trust: MapTrust,
) -> Result<MapEvidence, MapError> {
    let probabilities = state_probabilities(map, positions, states)?;
    let wrap = |e: HmmError| {
        let message = match e {
            HmmError::BadLikelihood { t } | HmmError::ImpossibleEvidence { t } => format!(
                "at image {t} the map rules out every state the image allows; lower --map-trust"
            ),
            e => e.to_string(),
        };
        MapError::Evidence { file: map.file().to_owned(), message }
    };
    let (trust, fitted) = match trust {
        MapTrust::Fixed(w) => (w, false),
        MapTrust::Auto => {
            let fit = fit_mixing_weight(evidence, &probabilities, &MixingFitParams::default());
            (fit.map_err(wrap)?.weight, true)
        }
    };
    let factors = mixed_factors(&probabilities, trust).map_err(wrap)?;
    evidence.multiply_rows(&factors).map_err(wrap)?;
    Ok(MapEvidence { probabilities, trust, fitted })
}

/// The mapped crossings as the core's [`MappedCrossing`]s, their units as indices of
/// `states` (`None` off the map, or for a unit that is no state), for
/// [`downlink_core::eval::estimate_crossings`].
///
/// ```
/// use downlink_map::{state_crossings, Crossing};
/// let c = Crossing { after_image: 4, from: Some("sand".into()), to: None, along_track_m: 9.0, x: 9.0, y: 0.0 };
/// let states = ["bedrock".to_string(), "sand".to_string()];
/// let m = &state_crossings(&[c], &states)[0];
/// assert_eq!((m.after_image, m.from, m.to), (4, Some(1), None));
/// ```
pub fn state_crossings(crossings: &[crate::Crossing], states: &[String]) -> Vec<MappedCrossing> {
    let index = |u: &Option<String>| u.as_ref().and_then(|u| states.iter().position(|s| s == u));
    crossings
        .iter()
        .map(|c| MappedCrossing {
            after_image: c.after_image,
            along_track_m: c.along_track_m,
            from: index(&c.from),
            to: index(&c.to),
        })
        .collect()
}

/// A mapped crossing with the posterior's estimate of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingReport {
    /// Where the track crosses the mapped boundary (unit names, projected point).
    pub mapped: crate::Crossing,
    /// Where the posterior places that change.
    pub estimate: CrossingEstimate,
}

/// Every mapped crossing of the track within one traverse (none between the last image of one
/// traverse and the first of the next, `segment_starts`), with where the posterior `chain`
/// places it ([`estimate_crossings`]); the chain's states are `states`.
///
/// # Errors
/// [`MapError::Evidence`] when the chain and the positions differ in length.
///
/// # Complexity
/// [`crate::mapped_crossings`] plus `O(T d^2)`.
pub fn crossing_reports(
    map: &ProjectedMap,
    positions: &Positions,
    chain: &PosteriorChain,
    segment_starts: &[usize],
    states: &[String],
) -> Result<Vec<CrossingReport>, MapError> {
    let crossings: Vec<crate::Crossing> = crate::mapped_crossings(map, positions)
        .into_iter()
        .filter(|c| segment_starts.binary_search(&(c.after_image + 1)).is_err())
        .collect();
    let along = crate::track_distances(positions);
    let mapped = state_crossings(&crossings, states);
    let estimates = estimate_crossings(chain, &along, segment_starts, &mapped)
        .map_err(|e| MapError::Evidence { file: map.file().to_owned(), message: e.to_string() })?;
    Ok(crossings
        .into_iter()
        .zip(estimates)
        .map(|(mapped, estimate)| CrossingReport { mapped, estimate })
        .collect())
}
