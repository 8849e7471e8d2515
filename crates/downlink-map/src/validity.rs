//! Validity of polygons as OGC simple features: rings that do not cross or touch
//! themselves, holes inside the exterior, rings that meet at most at single points.
//!
//! A polygon of up to [`GEO_VALIDATION_MAX_POSITIONS`] positions is checked by geo's
//! [`Validation`] as it is. Geo's ring test compares every pair of edges (`O(n^2)`), so a
//! larger polygon gets the same tests with geo's sweep ([`geo::Intersections`],
//! `O((n + m) log n)` for `m` pairs of edges whose x-ranges overlap) for the rings and geo's
//! `Relate` for hole pairs whose boxes meet; both routes give the same answers (tested).

use geo::algorithm::validation::{InvalidPolygon, RingRole, Validation};
use geo::coordinate_position::CoordPos;
use geo::dimensions::Dimensions;
use geo::{BoundingRect, Intersections, Line, LineString, Polygon, Relate};

/// Polygons with at most this many positions (all rings together) are checked by geo's
/// `Validation` directly.
pub(crate) const GEO_VALIDATION_MAX_POSITIONS: usize = 512;

/// The first problem of a polygon whose rings are closed with at least 4 finite positions
/// each: the 0-based ring at fault and what is wrong.
pub(crate) fn polygon_problem(poly: &Polygon<f64>) -> Option<(usize, String)> {
    let positions: usize =
        poly.exterior().0.len() + poly.interiors().iter().map(|r| r.0.len()).sum::<usize>();
    if positions <= GEO_VALIDATION_MAX_POSITIONS {
        poly.check_validation().err().map(|e| describe(&e))
    } else {
        large_polygon_problem(poly).map(|e| describe(&e))
    }
}

/// Ring index of a role: 0 for the exterior, `i + 1` for hole `i`.
fn ring_index(role: RingRole) -> usize {
    match role {
        RingRole::Exterior => 0,
        RingRole::Interior(i) => i + 1,
    }
}

/// The ring at fault and a message, for one of geo's findings.
fn describe(e: &InvalidPolygon) -> (usize, String) {
    use InvalidPolygon::*;
    match e {
        &TooFewPointsInRing(r) => {
            (ring_index(r), "expected a ring of at least 3 distinct positions".into())
        }
        &SelfIntersection(r) => (
            ring_index(r),
            "self-intersecting ring: expected a simple ring (edges meet only their neighbours, \
             at shared positions)"
                .into(),
        ),
        NonFiniteCoord(r, i) => {
            (ring_index(*r), format!("position {}: expected finite coordinates", i.0))
        }
        &InteriorRingNotContainedInExteriorRing(r) => (
            ring_index(r),
            "hole not inside the outer ring (coordinates[0]): expected every hole within it".into(),
        ),
        &IntersectingRingsOnALine(a, b) => (
            ring_index(b),
            format!(
                "rings {} and {} touch along a line: expected rings to meet at single points at most",
                ring_index(a),
                ring_index(b)
            ),
        ),
        &IntersectingRingsOnAnArea(a, b) => (
            ring_index(b),
            format!(
                "holes {} and {} overlap: expected holes with disjoint interiors",
                ring_index(a),
                ring_index(b)
            ),
        ),
    }
}

/// Geo's polygon tests in the order geo runs them, with the sweep for the rings.
fn large_polygon_problem(poly: &Polygon<f64>) -> Option<InvalidPolygon> {
    let rings: Vec<&LineString<f64>> =
        std::iter::once(poly.exterior()).chain(poly.interiors()).collect();
    for (k, ring) in rings.iter().enumerate() {
        let role = if k == 0 { RingRole::Exterior } else { RingRole::Interior(k - 1) };
        if distinct_consecutive(ring) < 4 {
            return Some(InvalidPolygon::TooFewPointsInRing(role));
        }
        if ring_self_intersects(ring) {
            return Some(InvalidPolygon::SelfIntersection(role));
        }
    }
    let exterior = Polygon::new(poly.exterior().clone(), vec![]);
    let holes: Vec<Polygon<f64>> =
        poly.interiors().iter().map(|r| Polygon::new(r.clone(), vec![])).collect();
    for (i, hole) in holes.iter().enumerate() {
        let m = exterior.relate(hole.exterior());
        if !m.is_contains() {
            return Some(InvalidPolygon::InteriorRingNotContainedInExteriorRing(
                RingRole::Interior(i),
            ));
        }
        if m.get(CoordPos::OnBoundary, CoordPos::Inside) == Dimensions::OneDimensional {
            return Some(InvalidPolygon::IntersectingRingsOnALine(
                RingRole::Exterior,
                RingRole::Interior(i),
            ));
        }
    }
    let boxes: Vec<_> = holes.iter().map(|h| h.bounding_rect()).collect();
    for i in 0..holes.len() {
        for j in i + 1..holes.len() {
            let (Some(a), Some(b)) = (boxes[i], boxes[j]) else { continue };
            let disjoint = a.max().x < b.min().x
                || b.max().x < a.min().x
                || a.max().y < b.min().y
                || b.max().y < a.min().y;
            if disjoint {
                continue;
            }
            let m = holes[i].relate(&holes[j]);
            if m.get(CoordPos::Inside, CoordPos::Inside) == Dimensions::TwoDimensional {
                return Some(InvalidPolygon::IntersectingRingsOnAnArea(
                    RingRole::Interior(i),
                    RingRole::Interior(j),
                ));
            }
            if m.get(CoordPos::OnBoundary, CoordPos::OnBoundary) == Dimensions::OneDimensional {
                return Some(InvalidPolygon::IntersectingRingsOnALine(
                    RingRole::Interior(i),
                    RingRole::Interior(j),
                ));
            }
        }
    }
    None
}

/// Number of positions once consecutive repeats are dropped (the closing one included).
fn distinct_consecutive(ring: &LineString<f64>) -> usize {
    1 + ring.0.windows(2).filter(|w| w[0] != w[1]).count()
}

/// Whether two edges of the ring meet other than an edge's end at the next edge's start:
/// geo's rule, over the pairs that geo's sweep finds.
fn ring_self_intersects(ring: &LineString<f64>) -> bool {
    Intersections::<Line<f64>>::from_iter(ring.lines())
        .any(|(a, b, _)| a.start != b.end && a.end != b.start)
}

/// The first pair of polygons of a MultiPolygon whose interiors overlap (pairs whose boxes
/// meet, checked with geo's `Relate`).
pub(crate) fn overlapping_parts(parts: &[Polygon<f64>]) -> Option<(usize, usize)> {
    let boxes: Vec<_> = parts.iter().map(|p| p.bounding_rect()).collect();
    for i in 0..parts.len() {
        for j in i + 1..parts.len() {
            let (Some(a), Some(b)) = (boxes[i], boxes[j]) else { continue };
            if a.max().x <= b.min().x
                || b.max().x <= a.min().x
                || a.max().y <= b.min().y
                || b.max().y <= a.min().y
            {
                continue;
            }
            if interiors_meet(&parts[i], &parts[j]) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether the interiors of two polygons share an area (geo's `Relate`).
pub(crate) fn interiors_meet<A: Relate<f64>, B: Relate<f64>>(a: &A, b: &B) -> bool {
    a.relate(b).get(CoordPos::Inside, CoordPos::Inside) == Dimensions::TwoDimensional
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use geo::Coord;

    /// A star ring with `n` points (valid), optionally with two points swapped (a bow tie).
    fn star(n: usize, swap: bool, scale: f64, centre: (f64, f64)) -> LineString<f64> {
        let mut pts: Vec<Coord<f64>> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                let r = scale * if i % 2 == 0 { 1.0 } else { 0.6 };
                Coord { x: centre.0 + r * t.cos(), y: centre.1 + r * t.sin() }
            })
            .collect();
        if swap {
            pts.swap(3, 7);
        }
        pts.push(pts[0]);
        LineString(pts)
    }

    fn both(poly: &Polygon<f64>) -> (Option<usize>, Option<usize>) {
        let geo = poly.check_validation().err().map(|e| describe(&e).0);
        let ours = large_polygon_problem(poly).map(|e| describe(&e).0);
        (geo, ours)
    }

    #[test]
    fn the_sweep_route_agrees_with_geo_validation() {
        let cases = [
            Polygon::new(star(40, false, 10.0, (0.0, 0.0)), vec![]),
            Polygon::new(star(40, true, 10.0, (0.0, 0.0)), vec![]),
            // A valid hole, a hole outside, a self-intersecting hole.
            Polygon::new(star(40, false, 10.0, (0.0, 0.0)), vec![star(20, false, 2.0, (0.0, 0.0))]),
            Polygon::new(
                star(40, false, 10.0, (0.0, 0.0)),
                vec![star(20, false, 2.0, (30.0, 0.0))],
            ),
            Polygon::new(star(40, false, 10.0, (0.0, 0.0)), vec![star(20, true, 2.0, (0.0, 0.0))]),
            // Two overlapping holes.
            Polygon::new(
                star(40, false, 10.0, (0.0, 0.0)),
                vec![star(20, false, 2.0, (-1.0, 0.0)), star(20, false, 2.0, (1.0, 0.0))],
            ),
        ];
        let want = [None, Some(0), None, Some(1), Some(1), Some(2)];
        for (poly, want) in cases.iter().zip(want) {
            let (geo, ours) = both(poly);
            assert_eq!(geo, ours);
            assert_eq!(ours, want);
        }
    }

    #[test]
    fn large_polygons_take_the_sweep_route() {
        let big = Polygon::new(star(2000, true, 10.0, (0.0, 0.0)), vec![]);
        let (ring, msg) = polygon_problem(&big).unwrap();
        assert_eq!(ring, 0);
        assert!(msg.starts_with("self-intersecting ring"), "{msg}");
        assert!(
            polygon_problem(&Polygon::new(star(2000, false, 10.0, (0.0, 0.0)), vec![])).is_none()
        );
    }
}
