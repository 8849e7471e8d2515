//! The committed fixture (written by `examples/map_fixture.rs`) and functions shared by the
//! tests.
#![allow(dead_code)]

use downlink_core::io::{parse_table, Table};
use downlink_map::{MapParams, ProjectedMap, Projection, UnitMap};
use std::path::PathBuf;

pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// The planar fixture map.
pub fn fixture_map() -> UnitMap {
    UnitMap::read(&data("fixture.geojson"), &MapParams::default()).unwrap()
}

pub fn fixture_projected() -> ProjectedMap {
    fixture_map().project(&Projection::Identity).unwrap()
}

pub fn fixture_points() -> Table {
    downlink_core::io::read_table(&data("fixture_points.csv")).unwrap()
}

/// The shapely output (`bench/map_shapely.py`), without its version comment line.
pub fn golden() -> Table {
    let text = std::fs::read_to_string(data("fixture_shapely.csv")).unwrap();
    let body: String =
        text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    parse_table(body.as_bytes(), "fixture_shapely.csv").unwrap()
}

/// Every ring of every feature of a projected map, as closed point lists.
pub fn rings(map: &ProjectedMap) -> Vec<Vec<[f64; 2]>> {
    map.drawing().features.into_iter().flat_map(|f| f.polygons.into_iter().flatten()).collect()
}

/// A map from `(unit, rings)` features with planar coordinates.
pub fn geojson(features: &[(&str, Vec<Vec<[f64; 2]>>)]) -> String {
    let feats: Vec<serde_json::Value> = features
        .iter()
        .map(|(u, rings)| {
            serde_json::json!({"type": "Feature", "properties": {"unit": u},
                "geometry": {"type": "Polygon", "coordinates": rings}})
        })
        .collect();
    serde_json::json!({"type": "FeatureCollection", "features": feats}).to_string()
}

/// A closed axis-aligned rectangle ring.
pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}
