//! Writes the fixture of the map tests: `tests/data/fixture.geojson`, a planar unit map in
//! metres (six features: a Polygon with two holes, one hole filled by another feature, a
//! MultiPolygon, features that overlap earlier ones, a second feature of the first unit,
//! a ring with a hole cut by earlier features), and `tests/data/fixture_points.csv`, points
//! on every vertex and edge, just off them, and at random (seeded).
//!
//! ```sh
//! cargo run --release -p downlink-map --example map_fixture
//! # then the oracle (see bench/map_shapely.py):
//! /tmp/mapvenv/bin/python bench/map_shapely.py crates/downlink-map/tests/data/fixture.geojson \
//!     crates/downlink-map/tests/data/fixture_points.csv > crates/downlink-map/tests/data/fixture_shapely.csv
//! ```

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;

/// A regular polygon, closed, counter-clockwise, coordinates rounded to millimetres.
fn ngon(cx: f64, cy: f64, r: f64, n: usize, phase: f64) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let t = phase + i as f64 / n as f64 * std::f64::consts::TAU;
            [mm(cx + r * t.cos()), mm(cy + r * t.sin())]
        })
        .collect();
    pts.push(pts[0]);
    pts
}

fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn feature(unit: &str, geometry: Value) -> Value {
    json!({"type": "Feature", "properties": {"unit": unit}, "geometry": geometry})
}

fn main() {
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let outcrop = ngon(300.0, 400.0, 80.0, 5, 0.3);
    let pit = vec![[700.0, 560.0], [800.0, 560.0], [800.0, 640.0], [700.0, 640.0], [700.0, 560.0]];
    let plains =
        vec![[0.0, 0.0], [1000.0, 0.0], [1000.0, 800.0], [420.0, 860.0], [0.0, 800.0], [0.0, 0.0]];
    let dunes_a =
        vec![[1000.0, 0.0], [1300.0, 0.0], [1300.0, 400.0], [1000.0, 400.0], [1000.0, 0.0]];
    let dunes_b = vec![[1500.0, 650.0], [1650.0, 700.0], [1520.0, 800.0], [1500.0, 650.0]];
    let crater = ngon(1150.0, 450.0, 120.0, 24, 0.0);
    let plains_west = vec![[-300.0, 0.0], [0.0, 0.0], [0.0, 400.0], [-300.0, 400.0], [-300.0, 0.0]];
    let ejecta_outer = ngon(1150.0, 450.0, 200.0, 16, 0.1);
    let mut ejecta_hole = ngon(1150.0, 450.0, 135.0, 16, 0.25);
    ejecta_hole.reverse();
    let polygon = |rings: Vec<Vec<[f64; 2]>>| json!({"type": "Polygon", "coordinates": rings});
    let features = vec![
        feature("plains", polygon(vec![plains, outcrop.clone(), pit])),
        feature("outcrop", polygon(vec![outcrop])),
        feature("dunes", json!({"type": "MultiPolygon", "coordinates": [[dunes_a], [dunes_b]]})),
        feature("crater", polygon(vec![crater])),
        feature("plains", polygon(vec![plains_west])),
        feature("ejecta", polygon(vec![ejecta_outer, ejecta_hole])),
    ];
    let map = json!({"type": "FeatureCollection", "features": features});
    let text = serde_json::to_string_pretty(&map).expect("JSON");
    std::fs::write(out.join("fixture.geojson"), text + "\n").expect("write the map");

    // Every ring of every feature.
    let mut rings: Vec<Vec<[f64; 2]>> = Vec::new();
    for f in map["features"].as_array().expect("features") {
        let g = &f["geometry"];
        let polys: Vec<&Value> = match g["type"].as_str() {
            Some("Polygon") => vec![&g["coordinates"]],
            _ => g["coordinates"].as_array().expect("parts").iter().collect(),
        };
        for p in polys {
            for r in p.as_array().expect("rings") {
                let ring: Vec<[f64; 2]> = r
                    .as_array()
                    .expect("ring")
                    .iter()
                    .map(|c| [c[0].as_f64().expect("x"), c[1].as_f64().expect("y")])
                    .collect();
                rings.push(ring);
            }
        }
    }
    let mut points: Vec<[f64; 2]> = Vec::new();
    for ring in &rings {
        for e in ring.windows(2) {
            let (a, b) = (e[0], e[1]);
            points.push(a);
            points.push([a[0] + 0.01, a[1] + 0.01]);
            points.push([a[0] - 0.02, a[1] + 0.005]);
            let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
            points.push(mid);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            let normal = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            for d in [1e-6, 1e-3, 0.5, 3.0] {
                for s in [-1.0, 1.0] {
                    points.push([mid[0] + s * d * normal[0], mid[1] + s * d * normal[1]]);
                }
            }
        }
    }
    points.extend([
        [750.0, 600.0],
        [300.0, 400.0],
        [2000.0, 2000.0],
        [1150.0, 380.0],
        [980.0, 450.0],
        [-150.0, 200.0],
        [1575.0, 720.0],
        [1150.0, 620.0],
    ]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20080519);
    for _ in 0..300 {
        points.push([rng.gen_range(-400.0..1800.0), rng.gen_range(-100.0..950.0)]);
    }
    let mut csv = String::from("id,x,y\n");
    for (i, p) in points.iter().enumerate() {
        let _ = writeln!(csv, "p{i},{},{}", p[0], p[1]);
    }
    std::fs::write(out.join("fixture_points.csv"), csv).expect("write the points");
    println!("{} features, {} rings, {} points", features_len(&map), rings.len(), points.len());
}

fn features_len(map: &Value) -> usize {
    map["features"].as_array().map_or(0, Vec::len)
}
