//! Distances along the track and the mapped unit crossings between consecutive images.

mod common;

use common::{fixture_projected, geojson, rect};
use downlink_map::{mapped_crossings, track_distances, MapParams, Positions, Projection, UnitMap};

/// Units a (0..1000), b (1000..2000) and c (2000..3000) side by side over y 0..1000, with an
/// island of b inside a at 400..600.
fn strip() -> downlink_map::ProjectedMap {
    let text = geojson(&[
        ("b", vec![rect(400.0, 400.0, 600.0, 600.0)]),
        ("a", vec![rect(0.0, 0.0, 1000.0, 1000.0)]),
        ("b", vec![rect(1000.0, 0.0, 2000.0, 1000.0)]),
        ("c", vec![rect(2000.0, 0.0, 3000.0, 1000.0)]),
    ]);
    let map = UnitMap::from_geojson_str(&text, "strip.geojson", &MapParams::default()).unwrap();
    map.project(&Projection::Identity).unwrap()
}

fn positions(xy: &[[f64; 2]]) -> Positions {
    Positions::new(xy.to_vec(), vec![1.0; xy.len()]).unwrap()
}

#[test]
fn a_crossing_is_placed_at_the_boundary_along_the_track() {
    let map = strip();
    let p = positions(&[[100.0, 100.0], [700.0, 100.0], [1300.0, 100.0], [1300.0, 1200.0]]);
    assert_eq!(track_distances(&p), vec![0.0, 600.0, 1200.0, 2300.0]);
    let c = mapped_crossings(&map, &p);
    assert_eq!(c.len(), 2);
    assert_eq!(
        (c[0].after_image, c[0].from.as_deref(), c[0].to.as_deref()),
        (1, Some("a"), Some("b"))
    );
    assert_eq!((c[0].along_track_m, c[0].x, c[0].y), (900.0, 1000.0, 100.0));
    // Into "outside" at the top edge.
    assert_eq!((c[1].after_image, c[1].from.as_deref(), c[1].to.as_deref()), (2, Some("b"), None));
    assert_eq!((c[1].along_track_m, c[1].x, c[1].y), (2100.0, 1300.0, 1000.0));
}

#[test]
fn leaving_and_coming_back_is_no_crossing_and_several_boundaries_give_the_first() {
    let map = strip();
    // Through the island of b and back into a: both ends in a.
    let p = positions(&[[100.0, 500.0], [900.0, 500.0]]);
    assert!(mapped_crossings(&map, &p).is_empty());
    // From the island (b) across a into b again: also no change of unit.
    let p = positions(&[[500.0, 500.0], [1500.0, 500.0]]);
    assert!(mapped_crossings(&map, &p).is_empty());
    // From a through b into c in one segment: one crossing, a -> c, at the first boundary.
    let p = positions(&[[900.0, 100.0], [2100.0, 100.0]]);
    let c = mapped_crossings(&map, &p);
    assert_eq!(c.len(), 1);
    assert_eq!((c[0].from.as_deref(), c[0].to.as_deref()), (Some("a"), Some("c")));
    assert_eq!(c[0].along_track_m, 100.0);
    // From a into the island: the first boundary is the island's edge at x = 400.
    let p = positions(&[[100.0, 450.0], [500.0, 450.0]]);
    let c = mapped_crossings(&map, &p);
    assert_eq!((c[0].from.as_deref(), c[0].to.as_deref(), c[0].x), (Some("a"), Some("b"), 400.0));
}

#[test]
fn images_on_boundaries_and_standing_still() {
    let map = strip();
    // Image 1 sits on the a/b edge (it is in a, the first feature holding it).
    let p = positions(&[[500.0, 100.0], [1000.0, 100.0], [1000.0, 100.0], [1200.0, 100.0]]);
    let c = mapped_crossings(&map, &p);
    assert_eq!(c.len(), 1);
    assert_eq!(
        (c[0].after_image, c[0].from.as_deref(), c[0].to.as_deref()),
        (2, Some("a"), Some("b"))
    );
    // The segment starts on the boundary: the crossing is at its start.
    assert_eq!((c[0].along_track_m, c[0].x), (500.0, 1000.0));
    // From outside into a across a corner.
    let p = positions(&[[-100.0, -100.0], [100.0, 100.0]]);
    let c = mapped_crossings(&map, &p);
    assert_eq!(
        (c[0].from.as_deref(), c[0].to.as_deref(), c[0].x, c[0].y),
        (None, Some("a"), 0.0, 0.0)
    );
    assert!((c[0].along_track_m - 100.0 * 2f64.sqrt()).abs() < 1e-9);
    assert!(track_distances(&positions(&[])).is_empty());
}

#[test]
fn every_crossing_of_a_random_walk_lies_on_a_boundary_within_its_segment() {
    use rand::{Rng, SeedableRng};
    let map = fixture_projected();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut xy: Vec<[f64; 2]> = vec![[-350.0, 300.0]];
    for _ in 0..2000 {
        let last = xy[xy.len() - 1];
        let step: [f64; 2] = [rng.gen_range(-40.0..60.0), rng.gen_range(-30.0..30.0)];
        xy.push([
            (last[0] + step[0]).clamp(-400.0, 1800.0),
            (last[1] + step[1]).clamp(-100.0, 950.0),
        ]);
    }
    let p = positions(&xy);
    let along = track_distances(&p);
    let crossings = mapped_crossings(&map, &p);
    let units: Vec<Option<usize>> = xy.iter().map(|&q| map.unit_at(q)).collect();
    let changes = units.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(crossings.len(), changes);
    assert!(changes > 20, "{changes}");
    for c in &crossings {
        let t = c.after_image;
        assert_ne!(units[t], units[t + 1]);
        assert!(map.boundary_distance([c.x, c.y]) < 1e-9, "{c:?}");
        assert!(along[t] <= c.along_track_m && c.along_track_m <= along[t + 1], "{c:?}");
        // No boundary between the segment's start and the crossing.
        let (a, b) = (xy[t], [c.x, c.y]);
        for k in 1..20 {
            let s = k as f64 / 20.0;
            let q = [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
            assert_eq!(map.unit_at(q), units[t], "{c:?} at {s}");
        }
    }
}
