//! Where the plan's images were taken: the unit map, each image's position, and where the
//! posterior places every mapped boundary crossing ([`PlanMap`]), built from a projected map
//! and the images' positions ([`PlanMapInput`]) and drawn as the report's map panel.

use super::{Plan, PlanError, PlanImage};
use crate::chart::map::{MapChart, MapFeature, MapMark, MapPoint};
use downlink_core::hmm::PosteriorChain;
use downlink_map::{crossing_reports, track_distances, CrossingReport, Positions, ProjectedMap};
use downlink_map::{Crs, Projection};
use serde::{Deserialize, Serialize};

/// The map of a traverse being planned: the projected map, the images' positions in the same
/// projection, and the trust its evidence entered with.
#[derive(Debug, Clone, Copy)]
pub struct PlanMapInput<'a> {
    /// The map, projected with the track ([`downlink_map::UnitMap::place`]).
    pub map: &'a ProjectedMap,
    /// The images' positions, one per image.
    pub positions: &'a Positions,
    /// The trust weight the map's evidence entered with (0 if it did not).
    pub trust: f64,
    /// Whether the trust was fitted to the traverse.
    pub trust_fitted: bool,
}

/// The map part of `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanMap {
    /// The map's file.
    pub file: String,
    /// The coordinates of the map and the positions as given.
    pub crs: Crs,
    /// The projection to the planar metres of every coordinate here.
    pub projection: Projection,
    /// The trust weight of the map's evidence.
    pub trust: f64,
    /// Whether the trust was fitted to the traverse.
    pub trust_fitted: bool,
    /// The map's units, in order of first appearance in the file.
    pub units: Vec<String>,
    /// Every polygon, in drawing order (the first feature of the file drawn last, on top, as
    /// the first-feature rule wants), rings in projected metres.
    pub features: Vec<MapFeature>,
    /// Every crossing of a mapped boundary by the track, and where the posterior places it.
    pub crossings: Vec<CrossingReport>,
}

/// What [`build`] adds to each image.
#[derive(Clone)]
pub(super) struct ImageOnMap {
    pub position: [f64; 2],
    pub sigma_m: f64,
    pub along_track_m: f64,
    pub unit: Option<String>,
}

/// The plan's map and each image's place on it.
///
/// # Errors
/// [`PlanError::Invalid`] unless there is one position per image; the map's errors otherwise.
pub(super) fn build(
    input: &PlanMapInput<'_>,
    chain: &PosteriorChain,
    segment_starts: &[usize],
    states: &[String],
) -> Result<(PlanMap, Vec<ImageOnMap>), PlanError> {
    let n = chain.len();
    if input.positions.len() != n {
        return Err(PlanError::invalid(
            "map.positions",
            format!("expected {n} positions (one per image), got {}", input.positions.len()),
        ));
    }
    let map_err = |e: downlink_map::MapError| PlanError::invalid("map", e.to_string());
    let crossings = crossing_reports(input.map, input.positions, chain, segment_starts, states)
        .map_err(map_err)?;
    let drawing = input.map.drawing();
    let features = drawing
        .features
        .iter()
        .rev()
        .flat_map(|f| {
            f.polygons.iter().map(|rings| MapFeature { unit: f.unit.clone(), rings: rings.clone() })
        })
        .collect();
    let along = track_distances(input.positions);
    let images = (0..n)
        .map(|t| {
            let p = input.positions.xy()[t];
            ImageOnMap {
                position: p,
                sigma_m: input.positions.sigma_m()[t],
                along_track_m: along[t],
                unit: input.map.unit_at(p).map(|u| input.map.units()[u].clone()),
            }
        })
        .collect();
    let map = PlanMap {
        file: drawing.file,
        crs: drawing.crs,
        projection: drawing.projection,
        trust: input.trust,
        trust_fitted: input.trust_fitted,
        units: drawing.units,
        features,
        crossings,
    };
    Ok((map, images))
}

/// The point `along_m` metres along the track through `points` (clamped to its ends).
fn point_along(points: &[(f64, f64, f64)], along_m: f64) -> (f64, f64) {
    let k = points.partition_point(|p| p.2 < along_m);
    match (k.checked_sub(1).map(|j| points[j]), points.get(k)) {
        (Some(a), Some(b)) if b.2 > a.2 => {
            let f = (along_m - a.2) / (b.2 - a.2);
            (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
        }
        (_, Some(b)) => (b.0, b.1),
        (Some(a), None) => (a.0, a.1),
        (None, None) => (0.0, 0.0),
    }
}

impl Plan {
    /// The map panel's input, when the plan has a map: every image at its position, coloured
    /// by its most probable state and paled by its entropy after the return; the returned
    /// images numbered in the send order; the mapped crossings and the posterior's.
    pub fn map_chart(&self) -> Option<MapChart> {
        let map = self.map.as_ref()?;
        let mut track = Vec::with_capacity(self.images.len());
        let points = self
            .images
            .iter()
            .map(|im| {
                let [x, y] = im.position.unwrap_or([0.0, 0.0]);
                track.push((x, y, im.along_track_m.unwrap_or(0.0)));
                let p = &im.posterior;
                let state = (0..p.len()).fold(0, |b, s| if p[s] > p[b] { s } else { b });
                MapPoint {
                    x,
                    y,
                    state,
                    entropy_bits: im.entropy_after_bits,
                    priority: im.selected.then(|| im.priority.unwrap_or(0)),
                    title: point_title(self, im, state),
                    thumbnail: im.thumbnail.as_ref().filter(|_| im.selected).map(|t| t.data_url()),
                }
            })
            .collect();
        let mut marks = Vec::new();
        for c in &map.crossings {
            let name = |u: &Option<String>| u.clone().unwrap_or_else(|| "off the map".into());
            let units = format!("{} -> {}", name(&c.mapped.from), name(&c.mapped.to));
            marks.push(MapMark {
                x: c.mapped.x,
                y: c.mapped.y,
                posterior: false,
                title: format!(
                    "mapped boundary {units}: between images {} and {}, {:.1} m along the track",
                    c.mapped.after_image,
                    c.mapped.after_image + 1,
                    c.mapped.along_track_m
                ),
            });
            if let (Some(m), Some(off)) = (c.estimate.expected_along_track_m, c.estimate.offset_m) {
                let (x, y) = point_along(&track, m);
                marks.push(MapMark {
                    x,
                    y,
                    posterior: true,
                    title: format!(
                        "posterior's {units}: {m:.1} m along the track ({off:+.1} m from the map), \
                         expected changes {:.2}",
                        c.estimate.change_probability
                    ),
                });
            }
        }
        let segment_starts = (1..self.images.len())
            .filter(|&t| self.images[t].segment != self.images[t - 1].segment)
            .collect();
        Some(MapChart {
            states: self.states.clone(),
            features: map.features.clone(),
            points,
            marks,
            segment_starts,
        })
    }

    /// Checks the map part: one finite position, sigma and along-track distance per image
    /// when the plan has a map (none without), finite polygon corners, crossings between two
    /// images of the plan, and a trust in `[0, 1]`.
    pub(super) fn check_map(&self) -> Result<(), PlanError> {
        let bad = |field: String, reason: &str| Err(PlanError::invalid(field, reason.to_owned()));
        let Some(map) = &self.map else {
            if let Some(t) = self.images.iter().position(|im| im.position.is_some()) {
                return bad(format!("images[{t}].position"), "a position without a map");
            }
            return Ok(());
        };
        if !(0.0..=1.0).contains(&map.trust) {
            return bad("map.trust".into(), "expected a weight in [0, 1]");
        }
        for (t, im) in self.images.iter().enumerate() {
            let finite = im.position.is_some_and(|p| p[0].is_finite() && p[1].is_finite());
            if !finite {
                return bad(format!("images[{t}].position"), "expected finite [x, y] metres");
            }
            if !im.position_sigma_m.is_some_and(|s| s.is_finite() && s >= 0.0) {
                return bad(
                    format!("images[{t}].position_sigma_m"),
                    "expected a finite sigma >= 0",
                );
            }
            if !im.along_track_m.is_some_and(f64::is_finite) {
                return bad(format!("images[{t}].along_track_m"), "expected finite metres");
            }
        }
        for (f, feature) in map.features.iter().enumerate() {
            if feature.rings.iter().flatten().any(|q| !(q[0].is_finite() && q[1].is_finite())) {
                return bad(format!("map.features[{f}].rings"), "expected finite corners");
            }
        }
        let n = self.images.len();
        for (c, r) in map.crossings.iter().enumerate() {
            if r.mapped.after_image + 1 >= n || !(r.mapped.x.is_finite() && r.mapped.y.is_finite())
            {
                return bad(
                    format!("map.crossings[{c}]"),
                    "expected a crossing between two images of the plan",
                );
            }
        }
        Ok(())
    }
}

/// The tool tip of an image on the map: file, its most probable state `best`, entropies, and
/// for a returned image its place in the send order and why.
fn point_title(plan: &Plan, im: &PlanImage, best: usize) -> String {
    let mut t = format!(
        "image {} {}: {} {:.2}, entropy {:.2} -> {:.2} bits",
        im.index,
        im.file,
        plan.states[best],
        im.posterior[best],
        im.entropy_before_bits,
        im.entropy_after_bits
    );
    if let Some(u) = &im.map_unit {
        t.push_str(&format!("; map unit {u}"));
    }
    if let (true, Some(k)) = (im.selected, im.priority) {
        t.push_str(&format!("; returned, sent {k}"));
    }
    if let Some(r) = &im.reason {
        t.push_str(&format!(": {r}"));
    }
    t
}
