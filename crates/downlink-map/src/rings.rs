//! A set of polygons as rings of edges in an R-tree: point location (closed polygons),
//! distance to the nearest edge, Gaussian masses, and segment intersections.
//!
//! Every query is one or two R-tree searches: the edges that meet the horizontal ray from
//! the point to the right (the winding number of each ring, by Sunday's rule with exact
//! orientation tests, and whether the point lies on the ring), and the edges within a
//! radius (the nearest edge, the edge terms of [`crate::gauss`]).

use crate::gauss::edge_term;
use geo::kernels::{Kernel, Orientation, RobustKernel};
use geo::{Coord, Polygon};
use rstar::{PointDistance, RTree, RTreeObject, AABB};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// Edges farther than this many sigmas from the point are left out of a Gaussian mass:
/// each would change it by less than `exp(-50) / 2 = 1e-22`.
pub(crate) const CUTOFF_SIGMAS: f64 = 10.0;

/// One directed edge of a ring.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Edge {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub ring: u32,
}

impl RTreeObject for Edge {
    type Envelope = AABB<[f64; 2]>;
    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners(self.a, self.b)
    }
}

impl PointDistance for Edge {
    fn distance_2(&self, p: &[f64; 2]) -> f64 {
        let d = segment_distance(*p, self.a, self.b);
        d * d
    }
}

/// A ring of a polygon: closed (last point = first), exteriors counter-clockwise and holes
/// clockwise.
#[derive(Debug, Clone)]
struct Ring {
    polygon: u32,
    points: Vec<[f64; 2]>,
}

/// A polygon: its owner (a feature or a unit) and its rings (exterior first).
#[derive(Debug, Clone)]
struct PolygonRings {
    owner: u32,
    rings: std::ops::Range<u32>,
}

/// How a point lies relative to one ring.
#[derive(Debug, Clone, Copy, Default)]
struct RingHit {
    winding: i32,
    on: bool,
}

/// Polygons with owners, indexed by their edges. Sums run in ring order, so every result is
/// the same from run to run.
#[derive(Debug, Clone)]
pub(crate) struct RingSet {
    rings: Vec<Ring>,
    polygons: Vec<PolygonRings>,
    tree: RTree<Edge>,
    max_x: f64,
}

impl RingSet {
    /// The rings of `polygons` (each with its owner), oriented exterior counter-clockwise,
    /// holes clockwise; consecutive repeated points dropped.
    ///
    /// # Complexity
    /// `O(E log E)` for `E` edges (bulk loading of the R-tree).
    pub fn new<'a>(polygons: impl IntoIterator<Item = (u32, &'a Polygon<f64>)>) -> RingSet {
        let mut rings = Vec::new();
        let mut polys = Vec::new();
        let mut edges = Vec::new();
        let mut max_x = f64::NEG_INFINITY;
        for (owner, polygon) in polygons {
            let first = rings.len() as u32;
            let id = polys.len() as u32;
            let all = std::iter::once(polygon.exterior()).chain(polygon.interiors());
            for (k, ring) in all.enumerate() {
                let mut pts: Vec<[f64; 2]> = Vec::with_capacity(ring.0.len());
                for c in &ring.0 {
                    if pts.last() != Some(&[c.x, c.y]) {
                        pts.push([c.x, c.y]);
                    }
                }
                if pts.len() < 2 {
                    if k == 0 {
                        break; // no exterior: the polygon holds nothing
                    }
                    continue;
                }
                if pts.first() != pts.last() {
                    pts.push(pts[0]);
                }
                let ccw = signed_area(&pts) > 0.0;
                if ccw == (k > 0) {
                    pts.reverse();
                }
                let r = rings.len() as u32;
                for e in pts.windows(2) {
                    edges.push(Edge { a: e[0], b: e[1], ring: r });
                    max_x = max_x.max(e[0][0]).max(e[1][0]);
                }
                rings.push(Ring { polygon: id, points: pts });
            }
            polys.push(PolygonRings { owner, rings: first..rings.len() as u32 });
        }
        RingSet { rings, polygons: polys, tree: RTree::bulk_load(edges), max_x }
    }

    /// The winding number of every ring the point is inside or on (rings not listed have
    /// winding 0 and do not hold the point).
    fn hits(&self, p: [f64; 2]) -> BTreeMap<u32, RingHit> {
        let mut hits: BTreeMap<u32, RingHit> = BTreeMap::new();
        if p[0].is_nan() || p[0] > self.max_x {
            return hits;
        }
        let ray = AABB::from_corners(p, [self.max_x, p[1]]);
        for e in self.tree.locate_in_envelope_intersecting(&ray) {
            let (a, b) = (e.a, e.b);
            let o = orient(a, b, p);
            let hit = hits.entry(e.ring).or_default();
            if o == Orientation::Collinear && within_box(p, a, b) {
                hit.on = true;
            } else if a[1] <= p[1] {
                if b[1] > p[1] && o == Orientation::CounterClockwise {
                    hit.winding += 1;
                }
            } else if b[1] <= p[1] && o == Orientation::Clockwise {
                hit.winding -= 1;
            }
        }
        hits.retain(|_, h| h.on || h.winding != 0);
        hits
    }

    /// The owners of the polygons that hold `p` (closed sets: a point on a ring is held),
    /// in no particular order.
    pub fn owners_at(&self, p: [f64; 2]) -> Vec<u32> {
        let hits = self.hits(p);
        let mut polygons: Vec<u32> = hits.keys().map(|&r| self.rings[r as usize].polygon).collect();
        polygons.sort_unstable();
        polygons.dedup();
        polygons
            .into_iter()
            .filter(|&id| {
                let poly = &self.polygons[id as usize];
                let mut rings = poly.rings.clone().map(|r| (r, hits.get(&r)));
                let Some((_, exterior)) = rings.next() else { return false };
                let holes: Vec<_> = rings.filter_map(|(_, h)| h).collect();
                let on = exterior.is_some_and(|h| h.on) || holes.iter().any(|h| h.on);
                let inside = exterior.is_some_and(|h| h.winding != 0)
                    && holes.iter().all(|h| h.winding == 0);
                on || inside
            })
            .map(|id| self.polygons[id as usize].owner)
            .collect()
    }

    /// The lowest owner whose polygon holds `p`.
    pub fn first_owner_at(&self, p: [f64; 2]) -> Option<u32> {
        self.owners_at(p).into_iter().min()
    }

    /// Distance from `p` to the nearest edge of any ring.
    ///
    /// # Complexity
    /// `O(log E)` expected (nearest-neighbour search of the R-tree).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.tree.nearest_neighbor(&p).map_or(f64::INFINITY, |e| segment_distance(p, e.a, e.b))
    }

    /// The Gaussian mass of each owner's polygons under `N(p, sigma^2 I)`, `sigma > 0`,
    /// added into `mass[owner]`: per ring, its winding number (or, when `p` lies on the ring,
    /// the angle it subtends over `2 pi`) minus the edge terms of its edges within
    /// [`CUTOFF_SIGMAS`] sigmas. The polygons of different owners must not overlap (each
    /// polygon's mass is counted once).
    ///
    /// # Complexity
    /// `O(log E + k + n_on)`: the R-tree searches, `k` edges met by the ray or near `p`
    /// (each near edge costs two quadratures of 20 to 240 nodes), and the length of any
    /// ring `p` lies on.
    pub fn add_masses(&self, p: [f64; 2], sigma: f64, mass: &mut [f64]) {
        let mut rings: BTreeMap<u32, f64> = BTreeMap::new();
        for (r, hit) in self.hits(p) {
            let w = if hit.on {
                self.subtended_angle(r, p) / (2.0 * PI)
            } else {
                f64::from(hit.winding)
            };
            rings.insert(r, w);
        }
        let reach = CUTOFF_SIGMAS * sigma;
        for e in self.tree.locate_within_distance(p, reach * reach) {
            if orient(e.a, e.b, p) == Orientation::Collinear && within_box(p, e.a, e.b) {
                continue;
            }
            *rings.entry(e.ring).or_insert(0.0) -= edge_term(p, e.a, e.b, sigma);
        }
        for (r, m) in rings {
            let owner = self.polygons[self.rings[r as usize].polygon as usize].owner as usize;
            if let Some(slot) = mass.get_mut(owner) {
                *slot += m;
            }
        }
    }

    /// The signed angle that ring `r` subtends at `p`, summed over the edges that do not
    /// hold `p`: for `p` on a simple ring, its interior angle there (pi on an edge).
    fn subtended_angle(&self, r: u32, p: [f64; 2]) -> f64 {
        let pts = &self.rings[r as usize].points;
        pts.windows(2)
            .filter(|e| {
                !(orient(e[0], e[1], p) == Orientation::Collinear && within_box(p, e[0], e[1]))
            })
            .map(|e| {
                let (u, v) = ([e[0][0] - p[0], e[0][1] - p[1]], [e[1][0] - p[0], e[1][1] - p[1]]);
                (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
            })
            .sum()
    }

    /// The smallest parameter `s` in `[0, 1]` at which the segment `p + s (q - p)` meets an
    /// edge, if it meets any.
    ///
    /// # Complexity
    /// `O(log E + k)` for `k` edges whose boxes meet the segment's.
    pub fn first_intersection(&self, p: [f64; 2], q: [f64; 2]) -> Option<f64> {
        let bbox = AABB::from_corners(p, q);
        self.tree
            .locate_in_envelope_intersecting(&bbox)
            .filter_map(|e| segment_parameter(p, q, e.a, e.b))
            .min_by(f64::total_cmp)
    }

    /// Every ring as a list of points (closed), with the owner of its polygon and whether it
    /// is a hole.
    #[cfg(test)]
    pub fn rings(&self) -> impl Iterator<Item = (u32, bool, &[[f64; 2]])> {
        self.rings.iter().enumerate().map(|(i, r)| {
            let poly = &self.polygons[r.polygon as usize];
            (poly.owner, i as u32 != poly.rings.start, r.points.as_slice())
        })
    }
}

/// Exact orientation of `p` relative to the directed line `a -> b`.
pub(crate) fn orient(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> Orientation {
    let c = |v: [f64; 2]| Coord { x: v[0], y: v[1] };
    RobustKernel::orient2d(c(a), c(b), c(p))
}

/// Whether `p` lies in the bounding box of `a` and `b` (with `orient == Collinear`: whether
/// `p` lies on the closed segment).
fn within_box(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0].min(b[0])..=a[0].max(b[0])).contains(&p[0])
        && (a[1].min(b[1])..=a[1].max(b[1])).contains(&p[1])
}

/// Twice the signed area of a closed ring (positive counter-clockwise).
fn signed_area(pts: &[[f64; 2]]) -> f64 {
    let o = pts[0];
    pts.windows(2)
        .map(|e| (e[0][0] - o[0]) * (e[1][1] - o[1]) - (e[1][0] - o[0]) * (e[0][1] - o[1]))
        .sum()
}

/// Euclidean distance from `p` to the closed segment `a b`: to the nearer end when the foot
/// of the perpendicular falls outside, else `|cross| / |b - a|`.
pub(crate) fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let point = |u: [f64; 2]| ((p[0] - u[0]).powi(2) + (p[1] - u[1]).powi(2)).sqrt();
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 {
        return point(a);
    }
    let r = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
    if r <= 0.0 {
        return point(a);
    }
    if r >= 1.0 {
        return point(b);
    }
    let s = ((a[1] - p[1]) * dx - (a[0] - p[0]) * dy) / len2;
    s.abs() * len2.sqrt()
}

/// The smallest `s` in `[0, 1]` with `p + s (q - p)` on the closed segment `a b`, when the
/// two closed segments meet (decided with exact orientation tests).
pub(crate) fn segment_parameter(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    use Orientation::Collinear;
    let (o1, o2) = (orient(p, q, a), orient(p, q, b));
    let (o3, o4) = (orient(a, b, p), orient(a, b, q));
    let d = [q[0] - p[0], q[1] - p[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let along = |u: [f64; 2]| {
        if len2 == 0.0 {
            0.0
        } else {
            ((u[0] - p[0]) * d[0] + (u[1] - p[1]) * d[1]) / len2
        }
    };
    if o1 == Collinear && o2 == Collinear {
        // Collinear: the overlap, if any, starts at the first point of either segment that
        // lies on the other.
        let mut best: Option<f64> = None;
        let mut keep = |s: f64| best = Some(best.map_or(s, |b: f64| b.min(s)));
        if within_box(p, a, b) {
            keep(0.0);
        }
        for u in [a, b] {
            if within_box(u, p, q) {
                keep(along(u).clamp(0.0, 1.0));
            }
        }
        return best;
    }
    let proper = o1 != o2 && o3 != o4;
    let touches = (o1 == Collinear && within_box(a, p, q))
        || (o2 == Collinear && within_box(b, p, q))
        || (o3 == Collinear && within_box(p, a, b))
        || (o4 == Collinear && within_box(q, a, b));
    if !(proper || touches) {
        return None;
    }
    if o3 == Collinear && within_box(p, a, b) {
        return Some(0.0);
    }
    if o1 == Collinear && within_box(a, p, q) && !(o2 == Collinear && within_box(b, p, q)) {
        return Some(along(a).clamp(0.0, 1.0));
    }
    if o2 == Collinear && within_box(b, p, q) && !(o1 == Collinear && within_box(a, p, q)) {
        return Some(along(b).clamp(0.0, 1.0));
    }
    // Proper crossing (or q on the edge): the line intersection.
    let e = [b[0] - a[0], b[1] - a[1]];
    let den = d[0] * e[1] - d[1] * e[0];
    if den == 0.0 {
        return Some(1.0);
    }
    let s = ((a[0] - p[0]) * e[1] - (a[1] - p[1]) * e[0]) / den;
    Some(s.clamp(0.0, 1.0))
}

#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use geo::{polygon, Intersects, Point};

    fn square_with_hole() -> Polygon<f64> {
        // Clockwise exterior on purpose: the ring set orients it.
        polygon!(
            exterior: [(x: 0.0, y: 0.0), (x: 0.0, y: 10.0), (x: 10.0, y: 10.0), (x: 10.0, y: 0.0)],
            interiors: [[(x: 4.0, y: 4.0), (x: 6.0, y: 4.0), (x: 6.0, y: 6.0), (x: 4.0, y: 6.0)]],
        )
    }

    #[test]
    fn rings_are_oriented_exterior_ccw_holes_cw() {
        let poly = square_with_hole();
        let set = RingSet::new([(0, &poly)]);
        for (_, hole, pts) in set.rings() {
            assert_eq!(signed_area(pts) > 0.0, !hole);
        }
    }

    #[test]
    fn point_location_matches_geo_intersects_on_a_grid() {
        let poly = square_with_hole();
        let set = RingSet::new([(7, &poly)]);
        for i in -2..=24 {
            for j in -2..=24 {
                let p = [i as f64 * 0.5, j as f64 * 0.5];
                let ours = set.first_owner_at(p) == Some(7);
                let geo = poly.intersects(&Point::new(p[0], p[1]));
                assert_eq!(ours, geo, "{p:?}");
            }
        }
    }

    #[test]
    fn a_point_on_an_edge_or_vertex_sees_the_interior_angle() {
        let poly = square_with_hole();
        let set = RingSet::new([(0, &poly)]);
        // On the exterior edge: half the plane; at a corner: a quarter (sigma tiny).
        for (p, want) in
            [([5.0, 0.0], 0.5), ([0.0, 0.0], 0.25), ([4.0, 5.0], 0.5), ([4.0, 4.0], 0.75)]
        {
            let mut m = [0.0];
            set.add_masses(p, 1e-3, &mut m);
            assert!((m[0] - want).abs() < 1e-12, "{p:?}: {}", m[0]);
        }
    }

    #[test]
    fn segment_parameters() {
        let (a, b) = ([1.0, -1.0], [1.0, 1.0]);
        assert_eq!(segment_parameter([0.0, 0.0], [4.0, 0.0], a, b), Some(0.25));
        assert_eq!(segment_parameter([0.0, 2.0], [4.0, 2.0], a, b), None);
        // Touching at an end point of the edge.
        assert_eq!(segment_parameter([0.0, 1.0], [2.0, 1.0], a, b), Some(0.5));
        // Collinear overlap starting inside.
        assert_eq!(segment_parameter([1.0, -3.0], [1.0, 5.0], a, b), Some(0.25));
        // Starting on the edge.
        assert_eq!(segment_parameter([1.0, 0.5], [3.0, 0.5], a, b), Some(0.0));
    }

    #[test]
    fn distance_is_zero_on_axis_aligned_edges_and_vertices() {
        assert_eq!(segment_distance([3.0, 0.0], [0.0, 0.0], [10.0, 0.0]), 0.0);
        assert_eq!(segment_distance([0.0, 0.0], [0.0, 0.0], [10.0, 0.0]), 0.0);
        assert_eq!(segment_distance([2.0, 7.5], [2.0, 10.0], [2.0, 0.0]), 0.0);
        assert_eq!(segment_distance([13.0, 4.0], [0.0, 0.0], [10.0, 0.0]), 5.0);
    }
}
