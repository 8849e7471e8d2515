//! # downlink-map
//!
//! The map layer of `downlink`: rover image positions indexed against a geologists' unit
//! map, after D. R. Thompson, T. Smith and D. Wettergreen, "Information-optimal selective
//! data return for autonomous rover traverse science and survey", ICRA 2008 (the *seed
//! paper*). There the hidden label `X_t` of image `t` is the geologic unit under the rover;
//! a unit map turns each image's position into evidence about `X_t`:
//!
//! ```text
//! P(X_t = u | position) = integral over R_u of N(z; x_t, sigma_t^2 I) dz
//! ```
//!
//! for the image's projected position `x_t`, its localisation sigma `sigma_t` (metres) and
//! `R_u` the region of unit `u` on the map.
//!
//! ## Pipeline
//!
//! 1. [`UnitMap::read`] a GeoJSON FeatureCollection of Polygon / MultiPolygon features (holes
//!    allowed) whose string property ([`MapParams::unit_property`], default `unit`) names
//!    the unit; every polygon is checked (closed rings, validity, finite and in-range
//!    coordinates). Files over [`MAX_MAP_BYTES`] (256 MiB) are refused.
//! 2. [`Track::from_table`] reads the image positions from a [`downlink_core::io::Table`]
//!    (columns by [`PositionParams`]).
//! 3. [`UnitMap::place`] projects map and track to planar metres ([`Projection`]) and checks
//!    that they meet, giving a [`ProjectedMap`] and [`Positions`].
//! 4. [`label_from_map`] gives each image's unit, distance to the nearest boundary, label
//!    probability and label; [`unit_probabilities`] the probability of every unit at a
//!    point; [`state_probabilities`] the map's evidence about a model's states at every
//!    image; [`mapped_crossings`] where the track changes unit; [`ProjectedMap::drawing`]
//!    the geometry for a figure.
//!
//! ## Rules
//!
//! * **Overlaps: the first feature wins.** Where features overlap, the first feature in file
//!   order that holds a point gives its unit. The region `R_u` of unit `u` is therefore the
//!   union over the features `f` of unit `u` of `P_f` minus the union of `P_g` over all
//!   features `g` before `f`. Labels, probabilities and crossings all use this rule.
//! * **Polygons are closed.** A point on a ring (outer or hole) is held by the polygon
//!   (geo's `Intersects` / `Covers`, not `Contains`), with boundary distance 0; so it is
//!   never labelled when `margin * sigma > 0`. Point location uses exact orientation tests.
//! * **Boundary distance** is to the union of every ring of every feature as given in the
//!   file (overlapped parts included).
//! * **Unit order** is the order of first appearance in the file; probability vectors end
//!   with the probability of falling outside every polygon.
//! * **Indices** of features are 0-based (file order), in errors too; table lines are
//!   1-based file lines.
//!
//! ## Projection
//!
//! A [`Crs::Planar`] map (metres) is used as it is. A [`Crs::LonLat`] map (degrees;
//! longitudes in `[-360, 360]`, latitudes in `[-90, 90]`) on a sphere of radius `R`
//! ([`MapParams::body_radius_m`], Mars' 3396.19 km by default) is projected with the
//! azimuthal equidistant projection centred at the normalised mean of the track's unit
//! vectors ([`Projection::centred_on`]). Distances from the centre are exact; the tangential
//! scale factor is `k(rho) = (rho/R) / sin(rho/R) ~ 1 + rho^2 / (6 R^2)` and the radial one
//! is 1, so every projected length within `rho` of the centre is between 1 and `k(rho)`
//! times the great-circle length: at `rho = 10 km` on Mars the relative error is at most
//! `1.4e-6`, 1.4 cm over 10 km ([`tangential_scale`]; tested against the haversine distance
//! on random pairs within 10 km). Map edges are straight lines in the projection.
//!
//! ## Probabilities
//!
//! The regions `R_u` are resolved once per projection into disjoint polygons (only features
//! that overlap earlier ones are cut, with geo's boolean operations on their integer grid;
//! every vertex of a cut is then put back on the input: onto the input vertex it came from,
//! or onto the crossing point of the two input edges it lies on). The mass of a ring under `N(p, sigma^2 I)` is, by the
//! signed-triangle decomposition around `p`,
//!
//! ```text
//! mass = w(p) - sum over edges a->b within 10 sigma of p of
//!        1/(2 pi) * integral over the swept angle of exp(-r(theta)^2 / (2 sigma^2)) d theta
//! ```
//!
//! with `w(p)` the ring's winding number around `p` (or the angle it subtends over `2 pi`
//! when `p` lies on it) and `r(theta) = h / cos(theta - theta0)` the distance to the edge's
//! line along direction `theta`; each edge term is a difference of two values of Owen's
//! `T(h / sigma, s / h)` ([`gauss`]). Edges beyond `10 sigma` change the mass by less than
//! `1e-22` each and are never visited (R-tree search). Results agree with a fine 2-D
//! integration (to 2e-14 on the test map) and with Monte Carlo in the tests, and sum to 1.
//!
//! ## Complexity
//!
//! For `F` features, `E` edges and `n` images: reading `O(E)` plus validity (geo's
//! `Validation` for polygons up to 512 positions, the same tests by a sweep in
//! `O((E + m) log E)` above); projecting `O(E log E)` (two R-trees) plus one `Relate` per
//! pair of features whose boxes overlap and one union and difference per feature that
//! overlaps earlier ones; each image `O(log E + k)` for point location, nearest boundary and
//! probabilities, `k` the edges near the image or met by the horizontal ray from it.
//!
//! ## Example
//!
//! Two units side by side, a point 3 m inside the first with sigma 2 m: the unit is
//! `plains`, the boundary is 3 m away and the probability of `plains` is
//! `Phi(3 / 2) = Phi(1.5) = 0.9332` (the other edges are hundreds of sigmas away).
//!
//! ```
//! use downlink_map::{label_from_map, unit_probabilities, MapParams, Positions, Projection, UnitMap};
//!
//! let text = r#"{"type": "FeatureCollection", "features": [
//!   {"type": "Feature", "properties": {"unit": "plains"}, "geometry": {"type": "Polygon",
//!    "coordinates": [[[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]]}},
//!   {"type": "Feature", "properties": {"unit": "crater"}, "geometry": {"type": "Polygon",
//!    "coordinates": [[[1000, 0], [2000, 0], [2000, 1000], [1000, 1000], [1000, 0]]]}}]}"#;
//! let map = UnitMap::from_geojson_str(text, "units.geojson", &MapParams::default()).unwrap();
//! let map = map.project(&Projection::Identity).unwrap();
//! let positions = Positions::new(vec![[997.0, 500.0], [1000.0, 200.0]], vec![2.0, 2.0]).unwrap();
//! let labels = label_from_map(&map, &positions, 1.0).unwrap();
//!
//! let first = &labels.images[0];
//! assert_eq!(first.unit.as_deref(), Some("plains"));
//! assert_eq!(first.boundary_distance_m, 3.0);
//! assert!((first.label_probability - 0.9332).abs() < 5e-5);
//! assert_eq!(first.label.as_deref(), Some("plains")); // 3 m >= 1 * 2 m
//!
//! // On the shared edge: the first feature holds it, half of the mass on each side.
//! let second = &labels.images[1];
//! assert_eq!(second.unit.as_deref(), Some("plains"));
//! assert_eq!(second.boundary_distance_m, 0.0);
//! assert!((second.label_probability - 0.5).abs() < 1e-12);
//! assert_eq!(second.label, None);
//! assert_eq!((labels.summary.labelled, labels.summary.ambiguous), (1, 1));
//!
//! let p = unit_probabilities(&map, 997.0, 500.0, 2.0).unwrap(); // plains, crater, outside
//! assert!((p[0] - 0.933_192_798_731_142).abs() < 1e-12);
//! assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! ```
#![deny(missing_docs)]
#![warn(clippy::float_cmp)]

mod error;
mod evidence;
pub mod gauss;
mod label_table;
mod labels;
mod params;
mod positions;
mod projected;
mod projection;
mod regions;
mod rings;
mod track;
mod unit_map;
mod validity;

pub use error::MapError;
pub use evidence::{
    apply_map_evidence, crossing_reports, state_crossings, state_probabilities, CrossingReport,
    MapEvidence, MapTrust, DEFAULT_MAP_TRUST,
};
pub use label_table::{label_table, LabelTableParams, LabelledTable, ADDED_COLUMNS};
pub use labels::{
    label_from_map, unit_probabilities, ImageLabel, LabelSummary, MapLabels, DEFAULT_MARGIN,
};
pub use params::{Crs, MapParams, PositionParams, MARS_RADIUS_M, MAX_MAP_BYTES};
pub use positions::{Positions, Track};
pub use projected::{DrawnFeature, MapDrawing, ProjectedMap};
pub use projection::{haversine_m, tangential_scale, BoundingBox, Projection};
pub use track::{mapped_crossings, track_distances, Crossing};
pub use unit_map::UnitMap;
