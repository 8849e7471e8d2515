//! Overlapping features resolved into disjoint regions by the first-feature rule: the
//! region of feature `f` is its polygons minus the union of every earlier feature's.
//!
//! Only features whose interiors overlap an earlier feature's are cut (candidates from an
//! R-tree of feature boxes, overlap decided by geo's `Relate`); the others keep their
//! polygons exactly. A cut is geo's `BooleanOps` (`unary_union` of the earlier features,
//! then `difference`), which computes on an integer grid of about `extent * 2^-30`; each
//! vertex of the result is then put back exactly on the input: onto the nearest input
//! vertex, or onto the intersection of the two nearest input edges, within a few grid steps.

use crate::validity::interiors_meet;
use geo::orient::{Direction, Orient};
use geo::{unary_union, BooleanOps, BoundingRect, MultiPolygon, Polygon};
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{PointDistance, RTree, AABB};

/// A feature box with its index.
type FeatureBox = GeomWithData<Rectangle<[f64; 2]>, usize>;

/// The region of every feature (`None` when no feature overlaps an earlier one, so that
/// the regions are the features themselves), and the number of features that were cut.
///
/// # Complexity
/// `O(F log F)` for the box tree, one `Relate` (`O(n log n)` in the vertices of the two
/// features) per pair of features whose boxes overlap, and one union and difference per
/// feature that overlaps earlier ones.
pub(crate) fn resolve(features: &[Vec<Polygon<f64>>]) -> (Option<Vec<Vec<Polygon<f64>>>>, usize) {
    let boxes: Vec<Option<AABB<[f64; 2]>>> = features
        .iter()
        .map(|polys| {
            MultiPolygon(polys.clone())
                .bounding_rect()
                .map(|r| AABB::from_corners([r.min().x, r.min().y], [r.max().x, r.max().y]))
        })
        .collect();
    let tree: RTree<FeatureBox> = RTree::bulk_load(
        boxes
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.map(|b| GeomWithData::new(Rectangle::from(b), i)))
            .collect(),
    );
    let mut regions: Vec<Vec<Polygon<f64>>> = Vec::with_capacity(features.len());
    let mut cut = 0;
    for (f, polys) in features.iter().enumerate() {
        let Some(bbox) = boxes[f] else {
            regions.push(Vec::new());
            continue;
        };
        let mine = MultiPolygon(polys.clone());
        let mut earlier: Vec<usize> = tree
            .locate_in_envelope_intersecting(&bbox)
            .map(|g| g.data)
            .filter(|&g| g < f && boxes[g].is_some_and(|b| overlap_area(&b, &bbox)))
            .filter(|&g| interiors_meet(&mine, &MultiPolygon(features[g].clone())))
            .collect();
        if earlier.is_empty() {
            regions.push(polys.clone());
            continue;
        }
        earlier.sort_unstable();
        cut += 1;
        let others: Vec<Polygon<f64>> = earlier
            .iter()
            .flat_map(|&g| features[g].iter().map(|p| p.orient(Direction::Default)))
            .collect();
        let covered = unary_union(&others);
        let rest = mine.orient(Direction::Default).difference(&covered);
        let inputs: Vec<&Polygon<f64>> = polys.iter().chain(&others).collect();
        regions.push(snap(rest, &inputs).0);
    }
    if cut == 0 {
        (None, 0)
    } else {
        (Some(regions), cut)
    }
}

/// Whether two boxes share an area (not just an edge or a corner).
fn overlap_area(a: &AABB<[f64; 2]>, b: &AABB<[f64; 2]>) -> bool {
    let (al, au, bl, bu) = (a.lower(), a.upper(), b.lower(), b.upper());
    al[0] < bu[0] && bl[0] < au[0] && al[1] < bu[1] && bl[1] < au[1]
}

/// An input edge for snapping.
type InputEdge = GeomWithData<rstar::primitives::Line<[f64; 2]>, ()>;

/// The vertices of `result` moved back onto the input geometry (see the module docs).
fn snap(result: MultiPolygon<f64>, inputs: &[&Polygon<f64>]) -> MultiPolygon<f64> {
    let mut vertices = Vec::new();
    let mut edges = Vec::new();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for poly in inputs {
        for ring in std::iter::once(poly.exterior()).chain(poly.interiors()) {
            for w in ring.0.windows(2) {
                let (a, b) = ([w[0].x, w[0].y], [w[1].x, w[1].y]);
                vertices.push(a);
                edges.push(InputEdge::new(rstar::primitives::Line::new(a, b), ()));
                for k in 0..2 {
                    lo[k] = lo[k].min(a[k]);
                    hi[k] = hi[k].max(a[k]);
                }
            }
        }
    }
    let half_extent = 0.5 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    // Four grid steps of the overlay (the grid is at most half_extent * 2^-29).
    let tol = 4.0 * half_extent * (-29f64).exp2();
    let vertex_tree = RTree::bulk_load(vertices);
    let edge_tree = RTree::bulk_load(edges);
    let place = |c: geo::Coord<f64>| -> geo::Coord<f64> {
        let v = [c.x, c.y];
        if let Some(&u) = vertex_tree.nearest_neighbor(&v) {
            if u.distance_2(&v) <= tol * tol {
                return geo::Coord { x: u[0], y: u[1] };
            }
        }
        let near: Vec<&InputEdge> = edge_tree.locate_within_distance(v, tol * tol).collect();
        let mut best: Option<([f64; 2], f64)> = None;
        for (i, e) in near.iter().enumerate() {
            for f in &near[i + 1..] {
                if let Some(x) = line_intersection(e.geom(), f.geom()) {
                    let d = (x[0] - v[0]).hypot(x[1] - v[1]);
                    if d <= tol && best.is_none_or(|(_, bd)| d < bd) {
                        best = Some((x, d));
                    }
                }
            }
        }
        best.map_or(c, |(x, _)| geo::Coord { x: x[0], y: x[1] })
    };
    MultiPolygon(
        result
            .0
            .into_iter()
            .map(|p| {
                let (ext, holes) = p.into_inner();
                let fix =
                    |r: geo::LineString<f64>| geo::LineString(r.0.into_iter().map(place).collect());
                Polygon::new(fix(ext), holes.into_iter().map(fix).collect())
            })
            .collect(),
    )
}

/// The intersection point of the lines through two segments, when they are not parallel.
fn line_intersection(
    a: &rstar::primitives::Line<[f64; 2]>,
    b: &rstar::primitives::Line<[f64; 2]>,
) -> Option<[f64; 2]> {
    let (p, r) = (a.from, [a.to[0] - a.from[0], a.to[1] - a.from[1]]);
    let (q, s) = (b.from, [b.to[0] - b.from[0], b.to[1] - b.from[1]]);
    let den = r[0] * s[1] - r[1] * s[0];
    if den == 0.0 {
        return None;
    }
    let t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / den;
    Some([p[0] + t * r[0], p[1] + t * r[1]])
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use geo::{polygon, Area};

    #[test]
    fn an_overlapping_feature_loses_the_earlier_features_area_exactly() {
        let first =
            polygon![(x: 0.0, y: 0.0), (x: 10.0, y: 0.0), (x: 10.0, y: 10.0), (x: 0.0, y: 10.0)];
        let second =
            polygon![(x: 5.0, y: 5.0), (x: 15.0, y: 5.0), (x: 15.0, y: 15.0), (x: 5.0, y: 15.0)];
        let (regions, cut) = resolve(&[vec![first.clone()], vec![second]]);
        assert_eq!(cut, 1);
        let regions = regions.unwrap();
        assert_eq!(regions[0], vec![first]);
        let area: f64 = regions[1].iter().map(|p| p.unsigned_area()).sum();
        assert_eq!(area, 75.0);
        // Every vertex of the cut region is an input vertex or the exact crossing point.
        for c in regions[1][0].exterior().0.iter() {
            let on_grid = [5.0, 10.0, 15.0].contains(&c.x) && [5.0, 10.0, 15.0].contains(&c.y);
            assert!(on_grid, "{c:?}");
        }
    }

    #[test]
    fn adjacent_features_are_not_cut() {
        let a =
            polygon![(x: 0.0, y: 0.0), (x: 10.0, y: 0.0), (x: 10.0, y: 10.0), (x: 0.0, y: 10.0)];
        let b =
            polygon![(x: 10.0, y: 0.0), (x: 20.0, y: 3.0), (x: 20.0, y: 10.0), (x: 10.0, y: 10.0)];
        assert_eq!(resolve(&[vec![a], vec![b]]), (None, 0));
    }
}
