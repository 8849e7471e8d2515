//! The labelling rules (first feature wins, closed polygons, margin), positions from tables,
//! placing a track on a map, and the drawing geometry.

mod common;

use common::{fixture_map, fixture_projected, geojson, rect};
use downlink_core::io::parse_table;
use downlink_map::{
    label_from_map, unit_probabilities, Crs, MapDrawing, MapError, MapLabels, MapParams,
    PositionParams, Positions, Projection, Track, UnitMap,
};

fn table(text: &str) -> downlink_core::io::Table {
    parse_table(text.as_bytes(), "t.csv").unwrap()
}

#[test]
fn the_first_feature_that_holds_a_point_gives_its_unit() {
    let map = fixture_projected();
    let at = |x: f64, y: f64| map.unit_at([x, y]).map(|u| map.units()[u].as_str());
    assert_eq!(at(1150.0, 380.0), Some("dunes")); // crater over dunes: dunes came first
    assert_eq!(at(1150.0, 420.0), Some("crater"));
    assert_eq!(at(980.0, 450.0), Some("plains")); // ejecta over plains
    assert_eq!(at(1320.0, 450.0), Some("ejecta"));
    assert_eq!(at(1150.0, 450.0 + 128.0), None); // in ejecta's hole, outside the crater
    assert_eq!(at(300.0, 400.0), Some("outcrop")); // fills a hole of plains
    assert_eq!(at(750.0, 600.0), None); // the empty hole of plains
    assert_eq!(at(-150.0, 200.0), Some("plains")); // the second plains feature
    assert_eq!(at(1575.0, 720.0), Some("dunes")); // second part of the MultiPolygon
                                                  // On a boundary: inside (closed), the first feature that holds it.
    assert_eq!(at(1000.0, 200.0), Some("plains"));
    assert_eq!(at(1300.0, 0.0), Some("dunes"));
    assert_eq!(at(700.0, 600.0), Some("plains")); // on the pit's ring
    assert_eq!(map.feature_at([-150.0, 200.0]), Some(4));
}

#[test]
fn labels_follow_the_margin_and_boundaries_are_never_labelled() {
    let map = fixture_projected();
    let xy = vec![[500.0, 100.0], [1000.0, 200.0], [997.0, 200.0], [750.0, 600.0], [1150.0, 380.0]];
    let positions = Positions::new(xy.clone(), vec![1.0, 1.0, 2.0, 5.0, 1.0]).unwrap();
    let labels = label_from_map(&map, &positions, 2.0).unwrap();
    let units: Vec<Option<&str>> = labels.images.iter().map(|l| l.unit.as_deref()).collect();
    let label: Vec<Option<&str>> = labels.images.iter().map(|l| l.label.as_deref()).collect();
    assert_eq!(units, [Some("plains"), Some("plains"), Some("plains"), None, Some("dunes")]);
    // 3 m from the edge with sigma 2: 3 < 2 * 2, ambiguous.
    assert_eq!(label, [Some("plains"), None, None, None, Some("dunes")]);
    assert_eq!(labels.images[1].boundary_distance_m, 0.0);
    assert_eq!(labels.images[2].boundary_distance_m, 3.0);
    assert_eq!(labels.images[3].boundary_distance_m, 40.0);
    assert_eq!(
        (labels.summary.labelled, labels.summary.ambiguous, labels.summary.outside),
        (2, 2, 1)
    );
    // Each label probability is the unit's (or outside's) entry of unit_probabilities.
    for (i, image) in labels.images.iter().enumerate() {
        let p = unit_probabilities(&map, xy[i][0], xy[i][1], positions.sigma_m()[i]).unwrap();
        let k = image
            .unit
            .as_ref()
            .map_or(map.units().len(), |u| map.units().iter().position(|v| v == u).unwrap());
        assert_eq!(image.label_probability, p[k]);
    }
    let phi = downlink_map::gauss::normal_cdf;
    assert!((labels.images[1].label_probability - 0.5).abs() < 1e-12);
    assert!((labels.images[2].label_probability - phi(1.5)).abs() < 1e-12);
    // In the pit 40 m from every side with sigma 5: outside with probability ~1.
    assert!(labels.images[3].label_probability > 1.0 - 1e-12);

    // Sigma 0: every position inside a unit is labelled, with probability 1.
    let exact = Positions::new(xy, vec![0.0; 5]).unwrap();
    let labels = label_from_map(&map, &exact, 2.0).unwrap();
    assert!(labels.images.iter().all(|l| l.label_probability == 1.0));
    assert_eq!(labels.summary.labelled, 4);
    assert!(matches!(
        label_from_map(&map, &exact, -1.0),
        Err(MapError::Parameter { name: "margin", .. })
    ));
    assert!(label_from_map(&map, &exact, f64::NAN).is_err());
}

#[test]
fn positions_come_from_the_default_columns() {
    let p = PositionParams::with_sigma(1.0);
    let t = table("easting,northing,x,y\n10,20,1,2\n");
    assert_eq!(Track::from_table(&t, Crs::Planar, &p).unwrap().coordinates(), [[10.0, 20.0]]);
    let t = table("x,y,lon,lat\n1,2,137,-4\n");
    assert_eq!(Track::from_table(&t, Crs::Planar, &p).unwrap().coordinates(), [[1.0, 2.0]]);
    assert_eq!(Track::from_table(&t, Crs::LonLat, &p).unwrap().coordinates(), [[137.0, -4.0]]);
    let t = table("id,lon,lat\na,137,-4\n");
    assert_eq!(Track::from_table(&t, Crs::Planar, &p).unwrap().coordinates(), [[137.0, -4.0]]);
    let explicit = PositionParams {
        position_columns: Some(("lat".into(), "lon".into())),
        ..PositionParams::with_sigma(0.5)
    };
    let track = Track::from_table(&t, Crs::Planar, &explicit).unwrap();
    assert_eq!(track.coordinates(), [[-4.0, 137.0]]);
    assert_eq!(track.sigma_m(), [0.5]);
    let e = Track::from_table(&table("a,b\n1,2\n"), Crs::Planar, &p).unwrap_err();
    assert_eq!(
        e.to_string(),
        r#"t.csv:1: no position columns: expected easting,northing or x,y or lon,lat (or name them); the header has "a", "b""#
    );
}

#[test]
fn bad_position_tables_name_the_file_line_and_column() {
    let p = PositionParams::with_sigma(1.0);
    let cases = [
        ("x,y\n1,2\nabc,3\n", Crs::Planar, &p, r#"t.csv:3: field 'x': expected a finite number (metres), got "abc""#),
        ("x,y\n1,NaN\n", Crs::Planar, &p, r#"t.csv:2: field 'y': expected a finite number (metres), got "NaN""#),
        ("x,y\n1,inf\n", Crs::Planar, &p, r#"t.csv:2: field 'y': expected a finite number (metres), got "inf""#),
        (
            "lon,lat\n500,2\n",
            Crs::LonLat,
            &p,
            "t.csv:2: field 'lon': longitude 500: expected degrees in [-360, 360] (are the positions planar metres?)",
        ),
        (
            "lon,lat\n5,-91\n",
            Crs::LonLat,
            &p,
            "t.csv:2: field 'lat': latitude -91: expected degrees in [-90, 90] (are the positions planar metres?)",
        ),
    ];
    for (text, crs, params, want) in cases {
        assert_eq!(Track::from_table(&table(text), crs, params).unwrap_err().to_string(), want);
    }
    let with_column =
        PositionParams { sigma_column: Some("sigma_m".into()), ..PositionParams::default() };
    let cases = [
        (
            "x,y,sigma_m\n1,2,0.5\n1,2,-1\n",
            r#"t.csv:3: field 'sigma_m': expected a finite number >= 0 (metres), got "-1""#,
        ),
        (
            "x,y,sigma_m\n1,2,nan\n",
            r#"t.csv:2: field 'sigma_m': expected a finite number >= 0 (metres), got "nan""#,
        ),
        (
            "x,y,sigma_m\n1,2,\n",
            r#"t.csv:2: field 'sigma_m': expected a finite number >= 0 (metres), got """#,
        ),
        ("x,y\n1,2\n", r#"t.csv:1: field 'sigma_m': missing column; the header has "x", "y""#),
    ];
    for (text, want) in cases {
        assert_eq!(
            Track::from_table(&table(text), Crs::Planar, &with_column).unwrap_err().to_string(),
            want
        );
    }
    let sigmas =
        Track::from_table(&table("x,y,sigma_m\n1,2,0.5\n3,4,0\n"), Crs::Planar, &with_column)
            .unwrap();
    assert_eq!(sigmas.sigma_m(), [0.5, 0.0]);
    let missing = PositionParams { position_columns: Some(("e".into(), "n".into())), ..p.clone() };
    assert_eq!(
        Track::from_table(&table("x,y\n1,2\n"), Crs::Planar, &missing).unwrap_err().to_string(),
        r#"t.csv:1: field 'e': missing column; the header has "x", "y""#
    );
    for bad in [
        PositionParams::default(),
        PositionParams {
            sigma_column: Some("s".into()),
            position_sigma_m: Some(1.0),
            ..Default::default()
        },
        PositionParams::with_sigma(-1.0),
        PositionParams::with_sigma(f64::NAN),
        PositionParams { position_columns: Some(("x".into(), "x".into())), ..p.clone() },
    ] {
        let e = Track::from_table(&table("x,y\n1,2\n"), Crs::Planar, &bad).unwrap_err();
        assert!(matches!(e, MapError::Parameter { .. }), "{e:?}");
    }
}

#[test]
fn a_track_that_misses_the_map_is_an_error_that_suggests_a_crs_mix_up() {
    let text = geojson(&[("sand", vec![rect(500_000.0, 4_000_000.0, 501_000.0, 4_001_000.0)])]);
    let map = UnitMap::from_geojson_str(&text, "utm.geojson", &MapParams::default()).unwrap();
    let t = table("lon,lat\n137.4,-4.6\n137.41,-4.61\n");
    let track = Track::from_table(&t, Crs::Planar, &PositionParams::with_sigma(1.0)).unwrap();
    let e = map.place(&track).unwrap_err().to_string();
    assert_eq!(
        e,
        "t.csv: the track (x 137.4..137.41, y -4.61..-4.6) and the map utm.geojson (x 500000..501000, \
         y 4000000..4001000) do not meet (projected metres): are the positions and the map in the same \
         planar coordinates (not lon/lat degrees read as metres, nor another projection or zone)?"
    );
    let lonlat = Track::from_table(&t, Crs::LonLat, &PositionParams::with_sigma(1.0)).unwrap();
    let e = map.place(&lonlat).unwrap_err().to_string();
    assert_eq!(
        e,
        "t.csv: the positions are lon/lat (degrees) but the map utm.geojson is planar (metres)"
    );
    let e = map.project(&Projection::centred_on(&[[0.0, 0.0]], 1.0)).unwrap_err().to_string();
    assert_eq!(e, "utm.geojson: the map is planar (metres) but the projection reads lon/lat (degrees) coordinates");
    // A track inside the map is placed.
    let inside =
        Track::new("t.csv", Crs::Planar, vec![[500_500.0, 4_000_500.0]], vec![2.0]).unwrap();
    let (projected, positions) = map.place(&inside).unwrap();
    assert_eq!(positions.xy(), [[500_500.0, 4_000_500.0]]);
    assert_eq!(projected.unit_at(positions.xy()[0]), Some(0));
}

#[test]
fn the_drawing_carries_every_ring_and_serialises() {
    let map = fixture_projected();
    let drawing = map.drawing();
    assert_eq!(drawing.features.len(), 6);
    assert_eq!(drawing.units, ["plains", "outcrop", "dunes", "crater", "ejecta"]);
    assert_eq!(drawing.crs, Crs::Planar);
    assert_eq!(drawing.projection, Projection::Identity);
    assert_eq!(drawing.features[0].polygons[0].len(), 3); // outer ring and two holes
    assert_eq!(drawing.features[2].polygons.len(), 2); // the MultiPolygon
    assert_eq!(drawing.features[4].unit, "plains");
    assert_eq!(drawing.bbox.min, [-300.0, 0.0]);
    assert_eq!(drawing.bbox.max, [1650.0, 860.0]);
    for ring in drawing.features.iter().flat_map(|f| f.polygons.iter().flatten()) {
        assert_eq!(ring.first(), ring.last());
    }
    let json = serde_json::to_string(&drawing).unwrap();
    assert!(json.contains(r#""projection":{"kind":"identity"}"#), "{}", &json[..200]);
    let back: MapDrawing = serde_json::from_str(&json).unwrap();
    assert_eq!(back, drawing);

    // A lon/lat map names its projection centre and radius.
    let params = MapParams { crs: Crs::LonLat, ..MapParams::default() };
    let text = geojson(&[("sand", vec![rect(77.40, 18.40, 77.50, 18.50)])]);
    let map = UnitMap::from_geojson_str(&text, "ll.geojson", &params).unwrap();
    let track = Track::new("t", Crs::LonLat, vec![[77.45, 18.45]], vec![1.0]).unwrap();
    let (projected, positions) = map.place(&track).unwrap();
    let json = serde_json::to_value(projected.drawing()).unwrap();
    assert_eq!(json["crs"], "lonlat");
    assert_eq!(json["projection"]["kind"], "azimuthal_equidistant");
    assert!((json["projection"]["centre_lon_deg"].as_f64().unwrap() - 77.45).abs() < 1e-9);
    assert_eq!(json["projection"]["radius_m"], 3_396_190.0);
    assert!(positions.xy()[0][0].abs() < 1e-6 && positions.xy()[0][1].abs() < 1e-6);

    let labels = label_from_map(&projected, &positions, 2.0).unwrap();
    let back: MapLabels = serde_json::from_str(&serde_json::to_string(&labels).unwrap()).unwrap();
    assert_eq!(back, labels);
    assert_eq!(fixture_map().crs(), Crs::Planar);
}

#[test]
fn an_empty_track_cannot_be_placed() {
    let track = Track::new("t.csv", Crs::Planar, vec![], vec![]).unwrap();
    let e = fixture_map().place(&track).unwrap_err();
    assert_eq!(e.to_string(), "t.csv: no positions: expected one per image");
    assert!(Track::new("t.csv", Crs::Planar, vec![[0.0, 0.0]], vec![]).is_err());
    assert!(Positions::new(vec![[f64::NAN, 0.0]], vec![1.0]).is_err());
}
