//! Properties over random maps: probabilities are a distribution that agrees with the
//! first-feature rule, distances vanish exactly on boundaries, point location equals geo's
//! `Intersects`, and everything is invariant under translation.

mod common;

use common::{fixture_projected, geojson, rect};
use downlink_map::{
    label_from_map, unit_probabilities, MapParams, Positions, ProjectedMap, Projection, UnitMap,
};
use geo::{Intersects, Point, Polygon};
use proptest::prelude::*;

/// A star-shaped (hence simple) ring: `n` vertices at sorted angles around `(cx, cy)`,
/// coordinates rounded to 1/8 m.
fn star(cx: f64, cy: f64, radii: &[f64], phase: f64) -> Vec<[f64; 2]> {
    let n = radii.len();
    let mut ring: Vec<[f64; 2]> = radii
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = phase + i as f64 / n as f64 * std::f64::consts::TAU;
            [((cx + r * t.cos()) * 8.0).round() / 8.0, ((cy + r * t.sin()) * 8.0).round() / 8.0]
        })
        .collect();
    ring.dedup();
    ring.push(ring[0]);
    ring
}

fn feature_strategy() -> impl Strategy<Value = (usize, Vec<[f64; 2]>)> {
    (
        0usize..3,
        0.0..400.0f64,
        0.0..400.0f64,
        prop::collection::vec(40.0..150.0f64, 5..12),
        0.0..6.3f64,
    )
        .prop_map(|(u, cx, cy, radii, phase)| (u, star(cx, cy, &radii, phase)))
}

fn build(features: &[(usize, Vec<[f64; 2]>)]) -> Option<(ProjectedMap, Vec<Polygon<f64>>)> {
    let names = ["a", "b", "c"];
    let list: Vec<(&str, Vec<Vec<[f64; 2]>>)> =
        features.iter().map(|(u, ring)| (names[*u], vec![ring.clone()])).collect();
    // Rounding can fold a ring onto itself: such maps are rejected, and skipped here.
    let map =
        UnitMap::from_geojson_str(&geojson(&list), "random.geojson", &MapParams::default()).ok()?;
    let polys = features
        .iter()
        .map(|(_, ring)| {
            Polygon::new(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>().into(), vec![])
        })
        .collect();
    Some((map.project(&Projection::Identity).unwrap(), polys))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn probabilities_are_a_distribution_that_agrees_with_the_rule(
        features in prop::collection::vec(feature_strategy(), 1..6),
        points in prop::collection::vec((-100.0..500.0f64, -100.0..500.0f64, 0.05..80.0f64), 1..12),
    ) {
        let Some((map, _)) = build(&features) else { return Ok(()) };
        for &(x, y, sigma) in &points {
            let p = unit_probabilities(&map, x, y, sigma).unwrap();
            prop_assert_eq!(p.len(), map.units().len() + 1);
            prop_assert!(p.iter().all(|v| (0.0..=1.0).contains(v)), "{:?}", p);
            prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{:?}", p);
            // Ten sigmas from every boundary, the unit of the rule holds all of the mass.
            let d = map.boundary_distance([x, y]);
            if d > 0.0 {
                let k = map.unit_at([x, y]).unwrap_or(map.units().len());
                let q = unit_probabilities(&map, x, y, d / 10.0).unwrap();
                prop_assert!(q[k] > 1.0 - 1e-12, "{} at distance {}: {:?}", k, d, q);
            }
        }
    }

    #[test]
    fn point_location_equals_geo_intersects_by_the_first_feature_rule(
        features in prop::collection::vec(feature_strategy(), 1..6),
        grid in prop::collection::vec((-400i32..4000, -400i32..4000), 50),
    ) {
        let Some((map, polys)) = build(&features) else { return Ok(()) };
        // Points on the 1/8 m grid of the vertices: many fall exactly on edges and vertices.
        let vertices = features.iter().flat_map(|(_, r)| r.iter().copied());
        let grid = grid.iter().map(|&(i, j)| [f64::from(i) / 8.0, f64::from(j) / 8.0]);
        for q in vertices.chain(grid) {
            let want = polys.iter().position(|p| p.intersects(&Point::new(q[0], q[1])));
            prop_assert_eq!(map.feature_at(q), want, "{:?}", q);
        }
    }

    #[test]
    fn distance_is_zero_exactly_on_vertices_and_axis_aligned_edges(
        rects in prop::collection::vec((-1000i32..1000, -1000i32..1000, 1i32..500, 1i32..500), 1..5),
        t in 0.0..1.0f64,
    ) {
        let list: Vec<(&str, Vec<Vec<[f64; 2]>>)> = rects
            .iter()
            .map(|&(x, y, w, h)| {
                let (x, y) = (f64::from(x), f64::from(y));
                ("r", vec![rect(x, y, x + f64::from(w), y + f64::from(h))])
            })
            .collect();
        let map = UnitMap::from_geojson_str(&geojson(&list), "r", &MapParams::default()).unwrap();
        let map = map.project(&Projection::Identity).unwrap();
        for &(x, y, w, h) in &rects {
            let (x, y, w, h) = (f64::from(x), f64::from(y), f64::from(w), f64::from(h));
            for q in [[x, y], [x + w, y + h], [x + t * w, y], [x + w, y + t * h], [x, y + t * h], [x + t * w, y + h]] {
                prop_assert_eq!(map.boundary_distance(q), 0.0, "{:?}", q);
                prop_assert!(map.unit_at(q).is_some());
            }
        }
    }

    #[test]
    fn labels_are_invariant_under_translation(dx in -1e5..1e5f64, dy in -1e5..1e5f64) {
        let map = fixture_projected();
        let points: Vec<[f64; 2]> = (0..60)
            .map(|i| [-300.0 + 31.7 * i as f64, 20.0 + 13.3 * i as f64 % 840.0])
            .collect();
        let sigmas: Vec<f64> = (0..60).map(|i| 0.5 + (i % 7) as f64 * 3.0).collect();
        let labels = label_from_map(&map, &Positions::new(points.clone(), sigmas.clone()).unwrap(), 2.0).unwrap();

        let text = std::fs::read_to_string(common::data("fixture.geojson")).unwrap();
        let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        fn shift(v: &mut serde_json::Value, d: [f64; 2]) {
            if let Some(items) = v.as_array_mut() {
                if items.len() == 2 && items.iter().all(serde_json::Value::is_number) {
                    let p = [items[0].as_f64().unwrap() + d[0], items[1].as_f64().unwrap() + d[1]];
                    *v = serde_json::json!(p);
                } else {
                    items.iter_mut().for_each(|i| shift(i, d));
                }
            }
        }
        for f in doc["features"].as_array_mut().unwrap() {
            shift(&mut f["geometry"]["coordinates"], [dx, dy]);
        }
        let moved = UnitMap::from_geojson_str(&doc.to_string(), "moved", &MapParams::default()).unwrap();
        let moved = moved.project(&Projection::Identity).unwrap();
        let shifted: Vec<[f64; 2]> = points.iter().map(|p| [p[0] + dx, p[1] + dy]).collect();
        let other = label_from_map(&moved, &Positions::new(shifted, sigmas).unwrap(), 2.0).unwrap();
        for (a, b) in labels.images.iter().zip(&other.images) {
            prop_assert!((a.boundary_distance_m - b.boundary_distance_m).abs() < 1e-9);
            prop_assert!((a.label_probability - b.label_probability).abs() < 1e-9);
            if a.boundary_distance_m > 1e-6 {
                prop_assert_eq!(&a.unit, &b.unit);
                prop_assert_eq!(&a.label, &b.label);
            }
        }
    }
}
