//! `label_from_map` against shapely/GEOS on the committed fixture.
//!
//! Golden data: `tests/data/fixture_shapely.csv`, written by `bench/map_shapely.py` (shapely
//! 2.2.0, GEOS 3.14.1, 2026-12-18) from `tests/data/fixture.geojson` and
//! `tests/data/fixture_points.csv` (both written by `examples/map_fixture.rs`): for each of
//! 1340 points on, near and away from the boundaries, the unit of the first feature that
//! covers it and the distance to the nearest polygon boundary.

mod common;

use common::{data, fixture_map, fixture_points, golden};
use downlink_core::io::parse_table;
use downlink_map::{
    label_from_map, tangential_scale, Crs, MapParams, PositionParams, Projection, Track, UnitMap,
};
use std::fmt::Write as _;

struct Golden {
    ids: Vec<String>,
    units: Vec<Option<String>>,
    distances: Vec<f64>,
}

fn load_golden() -> Golden {
    let g = golden();
    let unit = g.column("unit").unwrap();
    let dist = g.column("boundary_distance_m").unwrap();
    Golden {
        ids: g.values("id").unwrap().into_iter().map(str::to_owned).collect(),
        units: g.records.iter().map(|r| Some(r[unit].clone()).filter(|u| !u.is_empty())).collect(),
        distances: g.records.iter().map(|r| r[dist].parse().unwrap()).collect(),
    }
}

#[test]
fn planar_units_and_distances_equal_shapely() {
    let golden = load_golden();
    let map = fixture_map();
    let track = Track::from_table(&fixture_points(), Crs::Planar, &PositionParams::with_sigma(0.0))
        .unwrap();
    assert_eq!(track.len(), golden.ids.len());
    let (projected, positions) = map.place(&track).unwrap();
    let labels = label_from_map(&projected, &positions, 0.0).unwrap();
    let mut worst: f64 = 0.0;
    let mut on_boundary = 0;
    for (i, image) in labels.images.iter().enumerate() {
        assert_eq!(image.unit, golden.units[i], "point {}", golden.ids[i]);
        let (d, g) = (image.boundary_distance_m, golden.distances[i]);
        assert!((d - g).abs() <= 1e-9 * g.max(1.0), "point {}: {d} vs shapely {g}", golden.ids[i]);
        if g > 0.0 {
            worst = worst.max((d - g).abs() / g);
        } else {
            assert_eq!(d, 0.0, "point {}", golden.ids[i]);
            on_boundary += 1;
        }
    }
    // The fixture exercises every rule: points on boundaries, in holes, outside, overlaps.
    assert!(on_boundary > 100, "{on_boundary}");
    assert!(golden.units.iter().filter(|u| u.is_none()).count() > 100);
    eprintln!("planar: {} points, max relative distance error {worst:.2e}", golden.ids.len());
}

/// The fixture's layout as lon/lat around Jezero crater (77.45 E, 18.44 N) on Mars: every
/// planar coordinate through the inverse azimuthal equidistant projection at that centre.
fn lonlat_fixture(centre: &Projection) -> (String, String) {
    let text = std::fs::read_to_string(data("fixture.geojson")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    fn convert(v: &mut serde_json::Value, centre: &Projection) {
        match v {
            serde_json::Value::Array(items)
                if items.len() == 2 && items.iter().all(serde_json::Value::is_number) =>
            {
                let xy = [items[0].as_f64().unwrap(), items[1].as_f64().unwrap()];
                let ll = centre.inverse(xy);
                *v = serde_json::json!(ll);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(|i| convert(i, centre)),
            _ => {}
        }
    }
    for f in doc["features"].as_array_mut().unwrap() {
        convert(&mut f["geometry"]["coordinates"], centre);
    }
    let points = fixture_points();
    let (x, y) = (points.column("x").unwrap(), points.column("y").unwrap());
    let mut csv = String::from("id,lon,lat\n");
    for (i, r) in points.records.iter().enumerate() {
        let ll = centre.inverse([r[x].parse().unwrap(), r[y].parse().unwrap()]);
        let _ = writeln!(csv, "q{i},{},{}", ll[0], ll[1]);
    }
    (doc.to_string(), csv)
}

#[test]
fn lonlat_units_and_distances_equal_shapely_within_the_projection_error() {
    let radius = downlink_map::MARS_RADIUS_M;
    let centre = Projection::AzimuthalEquidistant {
        centre_lon_deg: 77.45,
        centre_lat_deg: 18.44,
        radius_m: radius,
    };
    let (geojson, csv) = lonlat_fixture(&centre);
    let params = MapParams { crs: Crs::LonLat, ..MapParams::default() };
    let map = UnitMap::from_geojson_str(&geojson, "fixture_lonlat.geojson", &params).unwrap();
    let table = parse_table(csv.as_bytes(), "fixture_lonlat.csv").unwrap();
    let track = Track::from_table(&table, Crs::LonLat, &PositionParams::with_sigma(0.0)).unwrap();
    // Projected around the track, not around the layout's own centre.
    let (projected, positions) = map.place(&track).unwrap();
    assert_ne!(*projected.projection(), centre);
    let labels = label_from_map(&projected, &positions, 0.0).unwrap();

    // Both projections stretch every length within rho_max of their centres by a factor in
    // [1, k(rho_max)], so distances of at most the layout's diameter D change by at most
    // 2 (k - 1) D; twice that is the tolerance.
    let bbox = projected.bbox();
    let diameter = (bbox.max[0] - bbox.min[0]).hypot(bbox.max[1] - bbox.min[1]);
    let k = tangential_scale(1.5 * diameter, radius);
    let tol = 4.0 * (k - 1.0) * diameter;
    assert!(tol < 2e-3, "{tol}");

    let golden = load_golden();
    let (mut worst_abs, mut worst_rel, mut compared): (f64, f64, usize) = (0.0, 0.0, 0);
    for (i, image) in labels.images.iter().enumerate() {
        let (d, g) = (image.boundary_distance_m, golden.distances[i]);
        assert!(
            (d - g).abs() <= tol,
            "point {}: {d} vs shapely {g} (tolerance {tol:.1e})",
            golden.ids[i]
        );
        worst_abs = worst_abs.max((d - g).abs());
        if g > 1.0 {
            worst_rel = worst_rel.max((d - g).abs() / g);
        }
        // Points within the tolerance of a boundary may fall on either side of it.
        if g > tol {
            assert_eq!(image.unit, golden.units[i], "point {}", golden.ids[i]);
            compared += 1;
        }
    }
    assert!(compared > 800, "{compared}");
    eprintln!(
        "lon/lat: {} points ({compared} units compared), max distance error {worst_abs:.2e} m \
         (tolerance {tol:.1e} m), max relative error {worst_rel:.2e} (distances > 1 m)",
        golden.ids.len()
    );
}
