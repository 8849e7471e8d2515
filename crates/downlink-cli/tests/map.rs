//! The unit map through the real binary: `label-from-map` on maps whose answers are known by
//! hand, and malformed maps and position files refused with one line naming the file, the
//! feature and the field, exit code 2, nothing written.

mod common;

use assert_cmd::Command;
use std::path::Path;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// Two units side by side, 0..100 and 100..200 in x, 0..100 in y; `hole` cuts a 10 x 10 hole
/// out of the first.
fn two_units(hole: bool) -> String {
    let inner = if hole { ", [[40, 40], [40, 50], [50, 50], [50, 40], [40, 40]]" } else { "" };
    format!(
        r#"{{"type": "FeatureCollection", "features": [
  {{"type": "Feature", "properties": {{"unit": "bedrock"}}, "geometry": {{"type": "Polygon",
   "coordinates": [[[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]{inner}]}}}},
  {{"type": "Feature", "properties": {{"unit": "sand"}}, "geometry": {{"type": "MultiPolygon",
   "coordinates": [[[[100, 0], [200, 0], [200, 100], [100, 100], [100, 0]]]]}}}}]}}"#
    )
}

/// Φ(x), the standard normal distribution function, by the Abramowitz-Stegun 7.1.26-free route
/// of a long series: erf(x / sqrt 2) summed until its terms vanish (|x| <= 4 here).
fn phi(x: f64) -> f64 {
    let z = x / std::f64::consts::SQRT_2;
    let (mut term, mut sum, mut n) = (z, z, 0.0);
    while term.abs() > 1e-17 {
        n += 1.0;
        term *= -z * z / n;
        sum += term / (2.0 * n + 1.0);
    }
    0.5 + sum / std::f64::consts::PI.sqrt()
}

fn read_rows(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(
        header,
        ["file", "x", "y", "site", "unit", "boundary_distance_m", "label_probability", "label"]
    );
    r.records().map(|rec| rec.unwrap().iter().map(str::to_owned).collect()).collect()
}

#[test]
fn labels_follow_the_margin_rule_and_the_gaussian_probability() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("units.geojson"), two_units(true)).unwrap();
    // Distances to the nearest edge are set by hand: x = 96 is 4 m from the shared edge
    // (and 4 m is exactly the margin 2 x sigma 2); x = 97 is 3 m; x = 150 is 50 m inside sand;
    // (45, 45) is in the hole, 5 m from its edges; (250, 50) is off the map, 50 m from it; the
    // shared edge itself at x = 100.
    let rows = "file,x,y,site\na.png,96,70,s1\nb.png,97,70,s1\nc.png,150,50,s1\nd.png,45,45,s2\n\
                e.png,250,50,s2\nf.png,100,70,s2\n";
    std::fs::write(dir.path().join("m.csv"), rows).unwrap();
    downlink()
        .current_dir(dir.path())
        .args(["label-from-map", "--map", "units.geojson", "--positions", "m.csv"])
        .args(["--position-sigma", "2", "--margin", "2", "--out", "labelled.csv"])
        .assert()
        .success();
    let out = read_rows(&dir.path().join("labelled.csv"));
    let unit: Vec<&str> = out.iter().map(|r| r[4].as_str()).collect();
    assert_eq!(unit, ["bedrock", "bedrock", "sand", "", "", "bedrock"]);
    let dist: Vec<f64> = out.iter().map(|r| r[5].parse().unwrap()).collect();
    for (d, want) in dist.iter().zip([4.0, 3.0, 50.0, 5.0, 50.0, 0.0]) {
        assert!((d - want).abs() < 1e-9, "{d} against {want}");
    }
    let label: Vec<&str> = out.iter().map(|r| r[7].as_str()).collect();
    assert_eq!(label, ["bedrock", "", "sand", "", "", ""]);
    // One straight edge within reach: Phi(d / sigma) for bedrock at 4 m and 3 m; half on the edge.
    let p: Vec<f64> = out.iter().map(|r| r[6].parse().unwrap()).collect();
    assert!((p[0] - phi(2.0)).abs() < 1e-9, "{}", p[0]);
    assert!((p[1] - phi(1.5)).abs() < 1e-9, "{}", p[1]);
    assert!((p[5] - 0.5).abs() < 1e-9, "{}", p[5]);
    // The input's columns and rows are kept as they were.
    assert_eq!(out[3][..4], ["d.png", "45", "45", "s2"]);
}

#[test]
fn the_labelled_file_feeds_fit_supervised() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("units.geojson"), two_units(false)).unwrap();
    // A traverse with its classifications (`obs`), 39 images 5 m apart across the boundary.
    let mut rows = String::from("file,x,y,obs\n");
    for t in 0..39 {
        let obs = if (t < 19) == (t % 7 != 3) { "bedrock" } else { "sand" };
        rows.push_str(&format!("i{t}.png,{},50,{obs}\n", 5 + 5 * t));
    }
    std::fs::write(dir.path().join("m.csv"), rows).unwrap();
    downlink()
        .current_dir(dir.path())
        .args(["label-from-map", "--map", "units.geojson", "--positions", "m.csv"])
        .args(["--position-sigma", "1", "--label-column", "unit_label", "--out", "l.csv"])
        .assert()
        .success();
    let text = std::fs::read_to_string(dir.path().join("l.csv")).unwrap();
    assert!(text.lines().next().unwrap().ends_with(",unit_label"));
    // Image 19 (x = 100) is on the boundary, unlabelled; every other one is labelled.
    assert_eq!(text.lines().filter(|l| l.ends_with(',')).count(), 1);
    downlink()
        .current_dir(dir.path())
        .args(["fit", "--supervised", "l.csv", "--label-column", "unit_label"])
        .args(["--pseudocount", "0", "--out", "model.toml"])
        .assert()
        .success();
    // The unlabelled image cuts the traverse into 0..19 (bedrock) and 20..39 (sand): no
    // transition between units is counted, so each state stays with probability 1.
    let model = std::fs::read_to_string(dir.path().join("model.toml")).unwrap();
    let hmm = downlink::io::parse_model(&model, "model.toml").unwrap();
    assert_eq!(hmm.states(), ["bedrock", "sand"]);
    assert!((hmm.transition().get(0, 0) - 1.0).abs() < 1e-12, "{model}");
    assert!((hmm.transition().get(1, 1) - 1.0).abs() < 1e-12, "{model}");
}

/// Every malformed input: one line naming the file (and feature and field where there is one),
/// exit code 2, no output written.
#[test]
fn malformed_maps_and_positions_are_refused_in_one_line() {
    let square = r#"[[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]"#;
    let feature = |props: &str, geometry: &str| {
        format!(
            r#"{{"type": "FeatureCollection", "features": [{{"type": "Feature", "properties": {props}, "geometry": {geometry}}}]}}"#
        )
    };
    let poly = |rings: &str| format!(r#"{{"type": "Polygon", "coordinates": {rings}}}"#);
    let ok_props = r#"{"unit": "sand"}"#;
    let points = "file,x,y\na.png,50,50\n";
    // (name, map text, positions text, extra flags, words the message must hold)
    type Case<'a> = (&'a str, String, &'a str, Vec<&'a str>, Vec<&'a str>);
    let cases: Vec<Case> = vec![
        ("not json", "{oops".into(), points, vec![], vec!["units.geojson", "invalid JSON"]),
        ("not a collection", poly(&format!("[{square}]")), points, vec![], vec!["units.geojson"]),
        (
            "empty collection",
            r#"{"type": "FeatureCollection", "features": []}"#.into(),
            points,
            vec![],
            vec!["units.geojson"],
        ),
        (
            "a line",
            feature(ok_props, r#"{"type": "LineString", "coordinates": [[0, 0], [1, 1]]}"#),
            points,
            vec![],
            vec!["feature 0", "geometry", "LineString"],
        ),
        (
            "a point",
            feature(ok_props, r#"{"type": "Point", "coordinates": [0, 0]}"#),
            points,
            vec![],
            vec!["feature 0", "geometry"],
        ),
        ("no geometry", feature(ok_props, "null"), points, vec![], vec!["feature 0", "geometry"]),
        (
            "no unit",
            feature(r#"{"name": "x"}"#, &poly(&format!("[{square}]"))),
            points,
            vec![],
            vec!["feature 0", "unit"],
        ),
        (
            "unit not a string",
            feature(r#"{"unit": 7}"#, &poly(&format!("[{square}]"))),
            points,
            vec![],
            vec!["feature 0", "properties.unit"],
        ),
        (
            "unclosed ring",
            feature(ok_props, &poly("[[[0, 0], [100, 0], [100, 100], [0, 100]]]")),
            points,
            vec![],
            vec!["feature 0", "coordinates"],
        ),
        (
            "too few positions",
            feature(ok_props, &poly("[[[0, 0], [100, 0], [0, 0]]]")),
            points,
            vec![],
            vec!["feature 0", "coordinates"],
        ),
        (
            "self-intersecting",
            feature(ok_props, &poly("[[[0, 0], [100, 100], [100, 0], [0, 100], [0, 0]]]")),
            points,
            vec![],
            vec!["feature 0", "geometry"],
        ),
        (
            "huge coordinate",
            feature(ok_props, &poly("[[[0, 0], [1e999, 0], [100, 100], [0, 0]]]")),
            points,
            vec![],
            vec!["units.geojson"],
        ),
        (
            "longitude out of range",
            feature(ok_props, &poly("[[[0, 0], [400, 0], [10, 10], [0, 0]]]")),
            "file,lon,lat\na.png,1,1\n",
            vec!["--crs", "lonlat"],
            vec!["feature 0", "coordinates"],
        ),
        (
            "latitude out of range",
            feature(ok_props, &poly("[[[0, 0], [1, 95], [2, 0], [0, 0]]]")),
            "file,lon,lat\na.png,1,1\n",
            vec!["--crs", "lonlat"],
            vec!["feature 0", "coordinates"],
        ),
        (
            "negative sigma column",
            feature(ok_props, &poly(&format!("[{square}]"))),
            "file,x,y,s\na.png,50,50,-1\n",
            vec!["--sigma-column", "s"],
            vec!["m.csv:2", "s"],
        ),
        (
            "negative sigma",
            feature(ok_props, &poly(&format!("[{square}]"))),
            points,
            vec!["--position-sigma", "-2"],
            vec!["position"],
        ),
        (
            "no sigma",
            feature(ok_props, &poly(&format!("[{square}]"))),
            points,
            vec!["--no-sigma"],
            vec!["--position-sigma"],
        ),
        (
            "missing position column",
            feature(ok_props, &poly(&format!("[{square}]"))),
            "file,x\na.png,50\n",
            vec![],
            vec!["m.csv"],
        ),
        (
            "non-numeric position",
            feature(ok_props, &poly(&format!("[{square}]"))),
            "file,x,y\na.png,50,north\n",
            vec![],
            vec!["m.csv:2", "y"],
        ),
        (
            "track off the map",
            feature(ok_props, &poly(&format!("[{square}]"))),
            "file,x,y\na.png,5000000,5000000\n",
            vec![],
            vec!["do not meet"],
        ),
        (
            "planar map read as lon/lat",
            feature(ok_props, &poly("[[[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]]")),
            "file,lon,lat\na.png,1,1\n",
            vec!["--crs", "lonlat"],
            vec!["feature 0"],
        ),
    ];
    assert!(cases.len() >= 20);
    for (name, map, positions, extra, words) in cases {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("units.geojson"), &map).unwrap();
        std::fs::write(dir.path().join("m.csv"), positions).unwrap();
        let mut args = vec!["label-from-map", "--map", "units.geojson", "--positions", "m.csv"];
        args.extend(["--out", "out.csv"]);
        let no_sigma = extra.contains(&"--no-sigma");
        if !no_sigma && !extra.contains(&"--sigma-column") && !extra.contains(&"--position-sigma") {
            args.extend(["--position-sigma", "1"]);
        }
        args.extend(extra.iter().filter(|e| **e != "--no-sigma"));
        let out = downlink().current_dir(dir.path()).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{name}: not one line: {stderr}");
        assert!(lines[0].starts_with("downlink: error: "), "{name}: {stderr}");
        for w in words {
            assert!(lines[0].contains(w), "{name}: {w:?} not in {stderr}");
        }
        assert!(!dir.path().join("out.csv").exists(), "{name}: an output was written");
    }
}

#[test]
fn an_output_equal_to_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("units.geojson"), two_units(false)).unwrap();
    std::fs::write(dir.path().join("m.csv"), "file,x,y\na.png,50,50\n").unwrap();
    let out = downlink()
        .current_dir(dir.path())
        .args(["label-from-map", "--map", "units.geojson", "--positions", "m.csv"])
        .args(["--position-sigma", "1", "--out", "./m.csv"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("m.csv")).unwrap(),
        "file,x,y\na.png,50,50\n"
    );
}

/// `n` small grey images ([`common::image_folder`]) in `dir/images`, with a manifest `m.csv`
/// laying them 4 m apart eastward at y = 50, and a three-unit map `units.geojson`.
fn traverse_on_a_map(dir: &Path, n: usize) {
    common::image_folder(&dir.join("images"), n);
    let mut manifest = String::from("file,easting,northing\n");
    for i in 0..n {
        manifest.push_str(&format!("img_{i:03}.png,{},50\n", 2 + 4 * i));
    }
    std::fs::write(dir.join("m.csv"), manifest).unwrap();
    // The built-in model's states: bedrock, sand, soil; a boundary at x = 40 and x = 60.
    let unit = |u: &str, a: f64, b: f64| {
        format!(
            r#"{{"type": "Feature", "properties": {{"unit": "{u}"}}, "geometry": {{"type": "Polygon", "coordinates": [[[{a}, 0], [{b}, 0], [{b}, 100], [{a}, 100], [{a}, 0]]]}}}}"#
        )
    };
    let map = format!(
        r#"{{"type": "FeatureCollection", "features": [{}, {}, {}]}}"#,
        unit("bedrock", -100.0, 40.0),
        unit("sand", 40.0, 60.0),
        unit("soil", 60.0, 300.0)
    );
    std::fs::write(dir.join("units.geojson"), map).unwrap();
}

#[test]
fn run_with_a_map_draws_it_and_plot_redraws_the_report_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    traverse_on_a_map(dir.path(), 24);
    let run = |extra: &[&str], out: &str| {
        downlink()
            .current_dir(dir.path())
            .args(["run", "--images", "images", "--manifest", "m.csv", "--budget", "4"])
            .args(extra)
            .args(["--out", out, "--json"])
            .output()
            .unwrap()
    };
    let with = run(&["--map", "units.geojson", "--position-sigma", "3"], "with");
    assert!(with.status.success(), "{}", String::from_utf8_lossy(&with.stderr));
    let without = run(&[], "without");
    assert!(without.status.success());
    let html = std::fs::read_to_string(dir.path().join("with/report.html")).unwrap();
    assert!(html.contains(r#"<svg id="map" class="map""#), "no map panel");
    assert!(html.contains("First and last returned images"));
    let plain = std::fs::read_to_string(dir.path().join("without/report.html")).unwrap();
    assert!(!plain.contains(r#"<svg id="map""#), "a map panel without a map");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("with/plan.json")).unwrap())
            .unwrap();
    // Two mapped crossings: image 9 (x = 38) to 10 (x = 42), and 14 (x = 58) to 15 (x = 62).
    let crossings = plan["map"]["crossings"].as_array().unwrap();
    let after: Vec<u64> =
        crossings.iter().map(|c| c["mapped"]["after_image"].as_u64().unwrap()).collect();
    assert_eq!(after, [9, 14]);
    assert!((crossings[0]["mapped"]["along_track_m"].as_f64().unwrap() - 38.0).abs() < 1e-9);
    assert_eq!(plan["images"][12]["map_unit"], "sand");
    assert_eq!(plan["map"]["trust"], 0.25);
    // The map's evidence changes the posterior.
    let plain_plan: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("without/plan.json")).unwrap(),
    )
    .unwrap();
    assert_ne!(plan["images"][12]["posterior"], plain_plan["images"][12]["posterior"]);
    assert!(plain_plan.get("map").is_none());
    downlink()
        .current_dir(dir.path())
        .args(["plot", "with/plan.json", "--out", "again"])
        .assert()
        .success();
    let again = std::fs::read_to_string(dir.path().join("again/report.html")).unwrap();
    assert!(again == html, "plot did not redraw the report byte for byte");
    for f in ["map.svg", "map.png"] {
        assert!(dir.path().join("again").join(f).is_file(), "{f} not written");
    }
    let svg = std::fs::read_to_string(dir.path().join("again/map.svg")).unwrap();
    assert!(svg.starts_with("<svg xmlns") && svg.contains("fill-rule=\"evenodd\""));
}

#[test]
fn a_map_unit_that_is_no_state_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    traverse_on_a_map(dir.path(), 8);
    let map = std::fs::read_to_string(dir.path().join("units.geojson")).unwrap();
    std::fs::write(dir.path().join("units.geojson"), map.replace("\"sand\"", "\"dunes\"")).unwrap();
    let out = downlink()
        .current_dir(dir.path())
        .args(["run", "--images", "images", "--manifest", "m.csv", "--budget", "2"])
        .args(["--map", "units.geojson", "--position-sigma", "3", "--out", "o"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("\"dunes\"") && stderr.contains("units.geojson"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1);
    assert!(!dir.path().join("o").exists());
}

#[test]
fn evaluate_traverses_with_a_map_reports_crossings_and_metres() {
    let dir = tempfile::tempdir().unwrap();
    traverse_on_a_map(dir.path(), 24);
    // The true labels: the map's units, with image 5 an inclusion of sand.
    let manifest = std::fs::read_to_string(dir.path().join("m.csv")).unwrap();
    let mut rows: Vec<String> = Vec::new();
    for (i, line) in manifest.lines().enumerate() {
        let label = match i {
            0 => "label,site".to_owned(),
            _ if i - 1 == 5 || (10..15).contains(&(i - 1)) => "sand,a".to_owned(),
            _ if i - 1 < 10 => "bedrock,a".to_owned(),
            _ => "soil,a".to_owned(),
        };
        rows.push(format!("{line},{label}"));
    }
    std::fs::write(dir.path().join("m.csv"), rows.join("\n") + "\n").unwrap();
    let out = downlink()
        .current_dir(dir.path())
        .args(["evaluate-traverses", "--images", "images", "--manifest", "m.csv"])
        .args(["--window", "12", "--budget", "3", "--methods", "optimal,periodic"])
        .args(["--map", "units.geojson", "--position-sigma", "2", "--out", "eval", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["map"]["trust"], 0.25);
    let crossings = s["crossings"].as_array().unwrap();
    assert_eq!(crossings.len(), 2, "{s}");
    assert_eq!(crossings[1]["mapped"]["to"], "soil");
    for m in ["optimal", "periodic"] {
        let bm = s["methods"][m]["boundary_distance_m"].as_f64().unwrap();
        let bi = s["methods"][m]["boundary_distance"].as_f64().unwrap();
        // Images are 4 m apart along this straight track.
        assert!((bm - 4.0 * bi).abs() < 1e-9, "{m}: {bm} m against {bi} images");
    }
    let csv = std::fs::read_to_string(dir.path().join("eval/windows.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",boundary_distance_m"));
}

#[test]
fn select_with_a_map_moves_the_choice_toward_the_mapped_boundary() {
    let dir = tempfile::tempdir().unwrap();
    traverse_on_a_map(dir.path(), 8);
    // Twenty images 4 m apart whose classifications say nothing (each state equally likely):
    // only the map can say where the boundaries are.
    let mut t = String::from("id,obs,easting,northing\n");
    for i in 0..20 {
        t.push_str(&format!("i{i},{},{},50\n", i % 2, 2 + 4 * i));
    }
    std::fs::write(dir.path().join("t.csv"), t).unwrap();
    let select = |extra: &[&str]| {
        let out = downlink()
            .current_dir(dir.path())
            .args(["select", "--states", "3", "--stay", "0.9", "--accuracy", "0.34"])
            .args(["--budget", "2", "--json", "t.csv"])
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    // The symmetric model names its states 0, 1, 2: a map of units 0 | 1 | 2.
    let map = std::fs::read_to_string(dir.path().join("units.geojson")).unwrap();
    let map = map
        .replace("\"bedrock\"", "\"0\"")
        .replace("\"sand\"", "\"1\"")
        .replace("\"soil\"", "\"2\"");
    std::fs::write(dir.path().join("units.geojson"), map).unwrap();
    let plain = select(&[]);
    let mapped = select(&["--map", "units.geojson", "--position-sigma", "2", "--map-trust", "0.9"]);
    assert_eq!(mapped["map"]["trust"], 0.9);
    assert!(plain.get("map").is_none());
    let er = |v: &serde_json::Value| v["expected_residual_entropy_bits"].as_f64().unwrap();
    assert!(er(&mapped) < er(&plain), "the map's evidence lowers ER");
    // The returned images flank the mapped boundaries (images 9/10 at x = 40, 14/15 at x = 60).
    let sel: Vec<u64> =
        mapped["selected"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert!(sel.iter().all(|&s| (8..=16).contains(&s)), "{sel:?}");
}
