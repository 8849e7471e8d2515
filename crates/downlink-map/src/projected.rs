//! [`ProjectedMap`]: a unit map in planar metres, indexed for point queries, and its
//! geometry for drawing ([`MapDrawing`]).

use crate::regions::resolve;
use crate::rings::RingSet;
use crate::{BoundingBox, Crs, Projection};
use geo::{Coord, LineString, Polygon};
use serde::{Deserialize, Serialize};

/// A unit map projected to planar metres ([`crate::UnitMap::project`] or
/// [`crate::UnitMap::place`]), ready for point queries.
///
/// It holds two R-trees of edges: one of every ring as given (point location by the
/// first-feature rule, distance to the nearest boundary, crossings), and one of the
/// disjoint per-unit regions (Gaussian probabilities). Unit `u`'s region is the union over
/// the features of unit `u` of the feature's polygons minus the polygons of every earlier
/// feature: the first feature in file order that holds a point gives its unit. When no
/// feature overlaps an earlier one, the regions are the features as given.
///
/// # Complexity
/// Building: `O(E log E)` for `E` edges, plus, for features whose boxes overlap, one
/// `Relate` per pair and a boolean union and difference per feature that overlaps earlier
/// ones. Queries: see [`ProjectedMap::unit_at`], [`ProjectedMap::boundary_distance`] and
/// [`crate::unit_probabilities`].
#[derive(Debug, Clone)]
pub struct ProjectedMap {
    file: String,
    projection: Projection,
    units: Vec<String>,
    feature_units: Vec<usize>,
    polygons: Vec<Vec<Polygon<f64>>>,
    bbox: BoundingBox,
    boundaries: RingSet,
    regions: RingSet,
    cut: usize,
}

impl ProjectedMap {
    /// The map of `file` with unit names `units` and its features in file order, each a unit
    /// index and its polygons in the map's coordinates, under `projection`.
    pub(crate) fn new<'a>(
        file: &str,
        units: &[String],
        features: impl IntoIterator<Item = (usize, &'a [Polygon<f64>])>,
        projection: Projection,
    ) -> ProjectedMap {
        let (feature_units, polygons): (Vec<usize>, Vec<Vec<Polygon<f64>>>) = features
            .into_iter()
            .map(|(u, ps)| (u, ps.iter().map(|p| project_polygon(p, &projection)).collect()))
            .unzip();
        let bbox = BoundingBox::of(
            polygons
                .iter()
                .flatten()
                .flat_map(|p| p.exterior().0.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>()),
        );
        let boundaries = RingSet::new(
            polygons.iter().enumerate().flat_map(|(f, ps)| ps.iter().map(move |p| (f as u32, p))),
        );
        let (resolved, cut) = resolve(&polygons);
        let region_polygons = resolved.as_ref().unwrap_or(&polygons);
        let regions = RingSet::new(
            region_polygons
                .iter()
                .zip(&feature_units)
                .flat_map(|(ps, &u)| ps.iter().map(move |p| (u as u32, p))),
        );
        ProjectedMap {
            file: file.to_owned(),
            projection,
            units: units.to_vec(),
            feature_units,
            polygons,
            bbox,
            boundaries,
            regions,
            cut,
        }
    }

    /// The map's file name.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The projection from the map's coordinates to these metres.
    pub fn projection(&self) -> &Projection {
        &self.projection
    }

    /// Unit names in order of first appearance in the file.
    pub fn units(&self) -> &[String] {
        &self.units
    }

    /// Number of features.
    pub fn feature_count(&self) -> usize {
        self.feature_units.len()
    }

    /// Number of features whose region was cut because they overlap earlier features.
    pub fn overlapping_features(&self) -> usize {
        self.cut
    }

    /// The bounding box of every projected vertex.
    pub fn bbox(&self) -> BoundingBox {
        self.bbox
    }

    /// The first feature (0-based, file order) whose polygons hold `xy` (a point on a ring
    /// is held), if any.
    ///
    /// # Complexity
    /// `O(log E + k)` for `k` edges that meet the horizontal ray from `xy` to the right.
    pub fn feature_at(&self, xy: [f64; 2]) -> Option<usize> {
        self.boundaries.first_owner_at(xy).map(|f| f as usize)
    }

    /// The unit at `xy` by the first-feature rule ([`ProjectedMap::feature_at`]), as an
    /// index into [`ProjectedMap::units`].
    pub fn unit_at(&self, xy: [f64; 2]) -> Option<usize> {
        self.feature_at(xy).map(|f| self.feature_units[f])
    }

    /// Distance in metres from `xy` to the nearest edge of any ring of any feature (outer
    /// rings and holes, overlapped or not): the distance to the union of the polygon
    /// boundaries as given in the file. Zero on a boundary.
    ///
    /// # Complexity
    /// `O(log E)` expected (nearest neighbour in the R-tree).
    pub fn boundary_distance(&self, xy: [f64; 2]) -> f64 {
        self.boundaries.distance(xy)
    }

    pub(crate) fn boundaries(&self) -> &RingSet {
        &self.boundaries
    }

    pub(crate) fn regions(&self) -> &RingSet {
        &self.regions
    }

    /// The geometry for drawing: the projection, the units, the box and every feature's
    /// unit and projected rings.
    pub fn drawing(&self) -> MapDrawing {
        let ring = |r: &LineString<f64>| r.0.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>();
        MapDrawing {
            file: self.file.clone(),
            crs: self.projection.crs(),
            projection: self.projection,
            units: self.units.clone(),
            bbox: self.bbox,
            features: self
                .polygons
                .iter()
                .zip(&self.feature_units)
                .map(|(ps, &u)| DrawnFeature {
                    unit: self.units[u].clone(),
                    unit_index: u,
                    polygons: ps
                        .iter()
                        .map(|p| {
                            std::iter::once(p.exterior()).chain(p.interiors()).map(ring).collect()
                        })
                        .collect(),
                })
                .collect(),
        }
    }
}

/// The map geometry in projected metres, for drawing and for embedding in `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapDrawing {
    /// The map's file name.
    pub file: String,
    /// The map's coordinate reference system.
    pub crs: Crs,
    /// The projection to these metres (centre lon/lat and radius for a lon/lat map).
    pub projection: Projection,
    /// Unit names in order of first appearance in the file.
    pub units: Vec<String>,
    /// The bounding box of every vertex.
    pub bbox: BoundingBox,
    /// Every feature in file order (later features overlapping earlier ones are drawn
    /// under them by the first-feature rule: draw in reverse order).
    pub features: Vec<DrawnFeature>,
}

/// One feature for drawing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawnFeature {
    /// The unit name.
    pub unit: String,
    /// The unit as an index into [`MapDrawing::units`].
    pub unit_index: usize,
    /// Polygons (one for a Polygon feature, several for a MultiPolygon), each a list of
    /// closed rings of projected `[x, y]`: the outer ring, then the holes.
    pub polygons: Vec<Vec<Vec<[f64; 2]>>>,
}

fn project_polygon(p: &Polygon<f64>, projection: &Projection) -> Polygon<f64> {
    let ring = |r: &LineString<f64>| {
        LineString(
            r.0.iter()
                .map(|c| {
                    let [x, y] = projection.forward([c.x, c.y]);
                    Coord { x, y }
                })
                .collect(),
        )
    };
    Polygon::new(ring(p.exterior()), p.interiors().iter().map(ring).collect())
}
