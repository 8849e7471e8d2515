//! Every way a map file can be wrong gives one line naming the file, the 0-based feature,
//! the field and what was expected.

mod common;

use common::{geojson, rect};
use downlink_map::{Crs, MapError, MapParams, UnitMap, MAX_MAP_BYTES};
use std::io::Write as _;

fn read(text: &str) -> MapError {
    UnitMap::from_geojson_str(text, "units.geojson", &MapParams::default()).unwrap_err()
}

fn read_lonlat(text: &str) -> MapError {
    let params = MapParams { crs: Crs::LonLat, ..MapParams::default() };
    UnitMap::from_geojson_str(text, "units.geojson", &params).unwrap_err()
}

fn one(geometry: &str) -> String {
    format!(
        r#"{{"type": "FeatureCollection", "features": [{{"type": "Feature", "properties": {{"unit": "sand"}}, "geometry": {geometry}}}]}}"#
    )
}

fn polygon(rings: &str) -> String {
    one(&format!(r#"{{"type": "Polygon", "coordinates": {rings}}}"#))
}

#[track_caller]
fn says(e: MapError, want: &str) {
    let msg = e.to_string();
    assert_eq!(msg, want);
    assert!(!msg.contains('\n'));
}

#[test]
fn documents_that_are_not_feature_collections() {
    let e = read(r#"{"type": "FeatureCollection", "features": [}"#);
    assert!(matches!(e, MapError::Json { line: 1, column: 44, .. }), "{e:?}");
    says(e, "units.geojson:1:44: invalid JSON: expected value");
    says(
        read("[1, 2]"),
        "units.geojson: expected a GeoJSON FeatureCollection object, got an array",
    );
    says(
        read(r#"{"type": "Feature", "features": []}"#),
        r#"units.geojson: type: expected "FeatureCollection", got "Feature""#,
    );
    says(
        read(r#"{"features": []}"#),
        r#"units.geojson: type: expected "FeatureCollection", got nothing"#,
    );
    says(
        read(r#"{"type": "FeatureCollection", "features": {}}"#),
        "units.geojson: features: expected an array of features, got an object",
    );
    says(
        read(r#"{"type": "FeatureCollection", "features": []}"#),
        "units.geojson: features: empty collection: expected at least one Polygon or MultiPolygon feature",
    );
    // Numbers beyond f64 are not coordinates.
    let e = read(&polygon("[[[0, 0], [1e999, 0], [1, 1], [0, 0]]]"));
    assert!(e.to_string().starts_with("units.geojson:1:"), "{e}");
    assert!(e.to_string().contains("number out of range"), "{e}");
    // A byte-order mark is no part of the JSON.
    let text = format!("\u{feff}{}", geojson(&[("sand", vec![rect(0.0, 0.0, 1.0, 1.0)])]));
    assert!(UnitMap::from_geojson_str(&text, "bom.geojson", &MapParams::default()).is_ok());
}

#[test]
fn features_without_a_unit() {
    says(
        read(
            r#"{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "x"}, "geometry": null}]}"#,
        ),
        r#"units.geojson: feature 0: properties.unit: missing unit property "unit"; the feature's properties are "name""#,
    );
    says(
        read(
            r#"{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": null, "geometry": null}]}"#,
        ),
        r#"units.geojson: feature 0: properties.unit: missing unit property "unit": the feature has no properties"#,
    );
    says(
        read(
            r#"{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"unit": 7}, "geometry": null}]}"#,
        ),
        "units.geojson: feature 0: properties.unit: expected a string, got 7",
    );
    says(
        read(
            r#"{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"unit": ""}, "geometry": null}]}"#,
        ),
        r#"units.geojson: feature 0: properties.unit: expected a unit name, got """#,
    );
    says(
        read(r#"{"type": "FeatureCollection", "features": [{"type": "Point"}]}"#),
        r#"units.geojson: feature 0: type: expected "Feature", got "Point""#,
    );
    says(
        read(r#"{"type": "FeatureCollection", "features": [3]}"#),
        "units.geojson: feature 0: type: expected a Feature object, got 3",
    );
    // The unit property is configurable, and named in the message.
    let params = MapParams { unit_property: "geo_unit".into(), ..MapParams::default() };
    let text = geojson(&[("sand", vec![rect(0.0, 0.0, 1.0, 1.0)])]);
    let e = UnitMap::from_geojson_str(&text, "u.geojson", &params).unwrap_err();
    says(
        e,
        r#"u.geojson: feature 0: properties.geo_unit: missing unit property "geo_unit"; the feature's properties are "unit""#,
    );
}

#[test]
fn geometries_that_are_not_unit_polygons() {
    says(
        read(&one(r#"{"type": "LineString", "coordinates": [[0, 0], [1, 1]]}"#)),
        "units.geojson: feature 0: geometry: expected Polygon or MultiPolygon, got LineString",
    );
    says(
        read(&one("null")),
        "units.geojson: feature 0: geometry: expected Polygon or MultiPolygon, got null",
    );
    let e = read(&one(r#"{"type": "Polygon", "coordinates": [[0, 0]]}"#));
    assert!(
        e.to_string().starts_with("units.geojson: feature 0: geometry: invalid GeoJSON geometry: "),
        "{e}"
    );
    says(
        read(&polygon("[[[0, 0], [10, 0], [10, 5], [0, 5]]]")),
        "units.geojson: feature 0: geometry.coordinates[0]: ring is not closed: first position [0, 0] differs from last [0, 5]",
    );
    says(
        read(&polygon("[[[0, 0], [10, 0], [0, 0]]]")),
        "units.geojson: feature 0: geometry.coordinates[0]: expected a ring of at least 4 positions (the last repeating the first), got 3",
    );
    says(
        read(&polygon("[[[0, 0], [10, 10], [10, 0], [0, 10], [0, 0]]]")),
        "units.geojson: feature 0: geometry.coordinates[0]: self-intersecting ring: expected a simple ring (edges meet only their neighbours, at shared positions)",
    );
    says(
        read(&polygon("[[[0, 0], [1, 0], [1, 0], [0, 0]]]")),
        "units.geojson: feature 0: geometry.coordinates[0]: expected a ring of at least 3 distinct positions",
    );
    says(
        read(&polygon("[[[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]], [[20, 1], [21, 1], [21, 2], [20, 1]]]")),
        "units.geojson: feature 0: geometry.coordinates[1]: hole not inside the outer ring (coordinates[0]): expected every hole within it",
    );
    // Rings of a MultiPolygon are named by polygon and ring.
    let multi = r#"{"type": "MultiPolygon", "coordinates": [[[[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]]], [[[5, 5], [6, 5], [6, 6], [5, 6]]]]}"#;
    let e = read(&one(multi));
    assert_eq!(e.field(), Some("geometry.coordinates[1][0]"));
    assert!(e.to_string().contains("ring is not closed"), "{e}");
    let overlap = r#"{"type": "MultiPolygon", "coordinates": [[[[0, 0], [2, 0], [2, 2], [0, 2], [0, 0]]], [[[1, 1], [3, 1], [3, 3], [1, 3], [1, 1]]]]}"#;
    says(
        read(&one(overlap)),
        "units.geojson: feature 0: geometry.coordinates: polygons 0 and 1 of the MultiPolygon overlap: expected disjoint interiors",
    );
}

#[test]
fn the_feature_index_is_zero_based() {
    let mut features = vec![("sand", vec![rect(0.0, 0.0, 1.0, 1.0)]); 3];
    features.push(("rock", vec![vec![[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]]));
    let e = read(&geojson(&features));
    assert_eq!(e.feature(), Some(3));
    assert_eq!(e.file(), Some("units.geojson"));
    assert!(
        e.to_string().starts_with("units.geojson: feature 3: geometry.coordinates[0]: "),
        "{e}"
    );
}

#[test]
fn lonlat_coordinates_out_of_range() {
    says(
        read_lonlat(&polygon("[[[0, 0], [10, 0], [400, 5], [0, 0]]]")),
        "units.geojson: feature 0: geometry.coordinates[0][2]: longitude 400: expected degrees in [-360, 360] (is the map planar?)",
    );
    says(
        read_lonlat(&polygon("[[[0, 0], [10, 0], [10, 95], [0, 0]]]")),
        "units.geojson: feature 0: geometry.coordinates[0][2]: latitude 95: expected degrees in [-90, 90] (is the map planar?)",
    );
    // Both longitude conventions read.
    let params = MapParams { crs: Crs::LonLat, ..MapParams::default() };
    for ring in
        ["[[[350, 0], [355, 0], [355, 5], [350, 0]]]", "[[[-10, 0], [-5, 0], [-5, 5], [-10, 0]]]"]
    {
        assert!(UnitMap::from_geojson_str(&polygon(ring), "u", &params).is_ok());
    }
}

#[test]
fn values_from_the_file_never_break_the_line_or_flood_it() {
    let long = "u".repeat(10_000);
    let text = format!(
        r#"{{"type": "FeatureCollection", "features": [{{"type": "Feature", "properties": {{"unit": "a\nb", "{long}": 1}}, "geometry": {{"type": "Point", "coordinates": [0, 0]}}}}]}}"#
    );
    let params = MapParams { unit_property: long.clone(), ..MapParams::default() };
    let e = UnitMap::from_geojson_str(&text, "multi\nline.geojson", &params).unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert!(msg.len() < 400, "{} characters", msg.len());
    assert!(msg.starts_with("multi\\nline.geojson: feature 0: properties."), "{msg}");
}

#[test]
fn size_is_capped_before_and_while_reading() {
    let text = geojson(&[("sand", vec![rect(0.0, 0.0, 1.0, 1.0)])]);
    let e = UnitMap::from_reader(text.as_bytes(), "small.geojson", &MapParams::default(), 50)
        .unwrap_err();
    says(e, "small.geojson: larger than 50 bytes, the most a map may have");
    let ok = UnitMap::from_reader(
        text.as_bytes(),
        "small.geojson",
        &MapParams::default(),
        text.len() as u64,
    );
    assert!(ok.is_ok());
    // A file over the limit is refused from its size alone (a sparse file: nothing is read).
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(b"{").unwrap();
    f.as_file().set_len(MAX_MAP_BYTES + 1).unwrap();
    let e = UnitMap::read(f.path(), &MapParams::default()).unwrap_err();
    assert!(matches!(e, MapError::TooLarge { limit: MAX_MAP_BYTES, .. }), "{e:?}");
    // A device without a size ends after the limit.
    if std::path::Path::new("/dev/zero").exists() {
        let e =
            UnitMap::read(std::path::Path::new("/dev/zero"), &MapParams::default()).unwrap_err();
        says(e, &format!("/dev/zero: larger than {MAX_MAP_BYTES} bytes, the most a map may have"));
    }
    let e = UnitMap::read(std::path::Path::new("/no/such/map.geojson"), &MapParams::default())
        .unwrap_err();
    assert!(e.to_string().starts_with("/no/such/map.geojson: cannot open: "), "{e}");
}

#[test]
fn parameters_are_checked_first() {
    let text = geojson(&[("sand", vec![rect(0.0, 0.0, 1.0, 1.0)])]);
    for params in [
        MapParams { body_radius_m: f64::NAN, ..MapParams::default() },
        MapParams { body_radius_m: 0.0, ..MapParams::default() },
        MapParams { unit_property: String::new(), ..MapParams::default() },
    ] {
        let e = UnitMap::from_geojson_str(&text, "u", &params).unwrap_err();
        assert!(matches!(e, MapError::Parameter { .. }), "{e:?}");
    }
}

#[test]
fn units_are_numbered_in_order_of_first_appearance() {
    let text = geojson(&[
        ("b", vec![rect(0.0, 0.0, 1.0, 1.0)]),
        ("a", vec![rect(1.0, 0.0, 2.0, 1.0)]),
        ("b", vec![rect(2.0, 0.0, 3.0, 1.0)]),
        ("c", vec![rect(3.0, 0.0, 4.0, 1.0)]),
    ]);
    let map = UnitMap::from_geojson_str(&text, "u", &MapParams::default()).unwrap();
    assert_eq!(map.units(), ["b", "a", "c"]);
    assert_eq!((0..4).map(|i| map.feature_unit(i).unwrap()).collect::<Vec<_>>(), vec![0, 1, 0, 2]);
    assert_eq!(map.len(), 4);
}
