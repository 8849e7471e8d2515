"""The unit map from Python: point labels against shapely (GEOS), probabilities, the map's
evidence in select / evaluate / posterior, and the same answers and messages as the CLI.

The map is crates/downlink-map/tests/data/fixture.geojson (six features over five units: a
Polygon with two holes, a MultiPolygon, a polygon with a hole, features that overlap earlier
ones, one unit in two features); its points fixture_points.csv lie on, near and away from the
edges and vertices. Tests that need shapely or the CLI binary are skipped, saying why, when
those are absent.
"""

import csv
import inspect
import json
import math
import subprocess

import numpy as np
import pytest
from conftest import ROOT, random_model

import downlink

DATA = ROOT / "crates" / "downlink-map" / "tests" / "data"
MAP = DATA / "fixture.geojson"
POINTS = DATA / "fixture_points.csv"
# Written by bench/map_shapely.py (shapely 2.2.0, GEOS 3.14.1) from MAP and POINTS: for each
# point the unit of the first feature that covers it and the distance to the nearest boundary.
GOLDEN = DATA / "fixture_shapely.csv"
UNITS = ["plains", "outcrop", "dunes", "crater", "ejecta"]


def read_points(path=POINTS):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [r["id"] for r in rows], np.array([[float(r["x"]), float(r["y"])] for r in rows])


def read_golden():
    with open(GOLDEN, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    rows = list(csv.DictReader(lines))
    return [r["unit"] or None for r in rows], np.array([float(r["boundary_distance_m"])
                                                       for r in rows])


def close(a, b, tol=1e-9):
    """|a - b| <= tol x max(1, |b|) elementwise: 1e-9 relative, or absolute below 1."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))


def phi(x):
    """The standard normal distribution function."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def num(v):
    """A number as CSV text that reads back to the same float64."""
    return repr(float(v))


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def run_json(cli, *args):
    """The CLI's JSON output of a command that must succeed."""
    out = subprocess.run([cli, *map(str, args), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def cli_error(cli, *args):
    """The CLI's one-line message (after `downlink: error: `) for a failing command."""
    out = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 2, out
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("downlink: error: "), out.stderr
    return lines[0].removeprefix("downlink: error: ")


def error_of(fn, *args, **kwargs):
    """The message of the DownlinkError `fn` raises: one line, not empty."""
    with pytest.raises(downlink.DownlinkError) as info:
        fn(*args, **kwargs)
    msg = str(info.value)
    assert msg and "\n" not in msg, repr(msg)
    return msg


@pytest.fixture(scope="module")
def unit_map():
    return downlink.UnitMap.load(MAP)


# ----------------------------------------------------------------------------------------------
# Reading

def test_a_map_reads_from_a_file_text_bytes_a_dict_and_a_geo_interface(unit_map):
    assert unit_map.units == UNITS
    assert unit_map.crs == "planar" and unit_map.unit_property == "unit"
    assert unit_map.body_radius_m == 3396190.0 and len(unit_map) == 6
    assert unit_map.file == str(MAP)
    text = MAP.read_text()
    doc = json.loads(text)

    class Layer:
        __geo_interface__ = doc

    for source in [text, text.encode(), bytearray(text.encode()), doc, Layer()]:
        other = downlink.UnitMap.from_geojson(source)
        assert other.units == UNITS and len(other) == 6 and other.file == "geojson"
    assert downlink.UnitMap.load(str(MAP)) == unit_map
    assert "features=6" in repr(unit_map)
    renamed = text.replace('"unit"', '"geology"')
    assert downlink.UnitMap.from_geojson(renamed, unit_property="geology").units == UNITS


# ----------------------------------------------------------------------------------------------
# Labels against shapely

def test_units_and_distances_equal_the_committed_shapely_output(unit_map):
    """Against GOLDEN (shapely's answers, committed), with or without shapely installed."""
    ids, xy = read_points()
    units, distances = read_golden()
    labels = downlink.label_from_map(unit_map, xy, 0.0, margin=0.0)
    assert len(labels) == len(ids) == len(units) == 1340
    assert labels.unit == units
    assert close(labels.boundary_distance_m, distances).all()
    # The fixture has points on boundaries (distance 0 exactly), off the map and in overlaps.
    on_boundary = distances == 0.0
    assert on_boundary.sum() > 100 and (labels.boundary_distance_m[on_boundary] == 0.0).all()
    assert labels.outside == sum(u is None for u in units) > 100
    # sigma 0: every position inside a unit is labelled, with probability 1.
    assert labels.label == units and (labels.label_probability == 1.0).all()


def points_near_every_edge_and_vertex(doc, rng):
    """Every vertex, every edge midpoint, and points off every edge's midpoint along its normal
    (1e-9 to 10 m either side), plus uniform points over the map's box; and the number of
    vertices (each on a boundary)."""
    pts, vertices = [], 0
    for feature in doc["features"]:
        geom = feature["geometry"]
        polygons = [geom["coordinates"]] if geom["type"] == "Polygon" else geom["coordinates"]
        for rings in polygons:
            for ring in rings:
                for (ax, ay), (bx, by) in zip(ring[:-1], ring[1:]):
                    pts.append((ax, ay))
                    vertices += 1
                    mx, my = (ax + bx) / 2, (ay + by) / 2
                    pts.append((mx, my))
                    length = math.hypot(bx - ax, by - ay)
                    nx, ny = -(by - ay) / length, (bx - ax) / length
                    for off in [1e-9, 1e-6, 1e-3, 0.5, 10.0]:
                        pts.append((mx + off * nx, my + off * ny))
                        pts.append((mx - off * nx, my - off * ny))
                    t = rng.random()
                    pts.append((ax + t * (bx - ax), ay + t * (by - ay)))
    all_xy = np.array(pts)
    lo, hi = all_xy.min(axis=0) - 50, all_xy.max(axis=0) + 50
    pts.extend(map(tuple, lo + rng.random((500, 2)) * (hi - lo)))
    return np.array(pts, dtype=float), vertices


def test_units_and_distances_equal_shapely(unit_map):
    """shapely computed here: the unit of the first feature that covers the point (closed
    polygons), and the least distance to any feature's boundary (holes included)."""
    try:
        import shapely
        from shapely.geometry import Point, shape
    except ImportError:
        pytest.skip("shapely is not installed (pip install shapely): the live comparison "
                    "with GEOS cannot run")
    doc = json.loads(MAP.read_text())
    features = [(f["properties"]["unit"], shape(f["geometry"])) for f in doc["features"]]
    kinds = {g.geom_type for _, g in features}
    assert kinds == {"Polygon", "MultiPolygon"}
    assert any(len(g.interiors) > 0 for _, g in features if g.geom_type == "Polygon")
    assert any(a.intersection(b).area > 0 for i, (u, a) in enumerate(features)
               for v, b in features[:i] if u != v), "no features of different units overlap"
    _, fixture_xy = read_points()
    near, vertices = points_near_every_edge_and_vertex(doc, np.random.default_rng(7))
    xy = np.vstack([fixture_xy, near])
    want_unit, want_dist = [], []
    for x, y in xy:
        p = Point(x, y)
        want_unit.append(next((u for u, g in features if g.covers(p)), None))
        want_dist.append(min(g.boundary.distance(p) for _, g in features))
    in_overlaps = sum(len({u for u, g in features if g.covers(Point(x, y))}) > 1 for x, y in xy)
    assert in_overlaps > 100, in_overlaps  # where the first-feature rule decides
    got = downlink.label_from_map(unit_map, xy, 0.0, margin=0.0)
    mismatched = [(i, xy[i].tolist(), got.unit[i], want_unit[i])
                  for i in range(len(xy)) if got.unit[i] != want_unit[i]]
    assert not mismatched, f"shapely {shapely.__version__}: {mismatched[:5]}"
    bad = ~close(got.boundary_distance_m, want_dist)
    assert not bad.any(), list(zip(xy[bad][:5].tolist(), got.boundary_distance_m[bad][:5],
                                   np.array(want_dist)[bad][:5]))
    assert vertices > 80 and sum(d == 0.0 for d in want_dist) >= vertices


# ----------------------------------------------------------------------------------------------
# Probabilities

TWO_UNITS = {
    "type": "FeatureCollection",
    "features": [
        {"type": "Feature", "properties": {"unit": "plains"}, "geometry": {
            "type": "Polygon",
            "coordinates": [[[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]]]}},
        {"type": "Feature", "properties": {"unit": "crater"}, "geometry": {
            "type": "Polygon",
            "coordinates": [[[1000, 0], [2000, 0], [2000, 1000], [1000, 1000], [1000, 0]]]}},
    ],
}


def test_probabilities_near_one_straight_edge_are_phi():
    """3 m inside plains with sigma 2 m, every other edge hundreds of sigmas away: P(plains) =
    Phi(3 / 2); on the shared edge, half each; 1 m outside the map's west edge, Phi(-1 / 2)
    in plains and the rest off the map."""
    m = downlink.UnitMap.from_geojson(TWO_UNITS)
    xy = np.array([[997.0, 500.0], [1000.0, 500.0], [-1.0, 500.0]])
    p = downlink.map_probabilities(m, xy, 2.0)
    assert p.shape == (3, 3) and p.dtype == np.float64
    assert abs(p[0, 0] - phi(1.5)) < 1e-12 and abs(p[0, 1] - (1 - phi(1.5))) < 1e-12
    assert abs(p[1, 0] - 0.5) < 1e-12 and abs(p[1, 1] - 0.5) < 1e-12
    assert abs(p[2, 0] - phi(-0.5)) < 1e-12 and abs(p[2, 2] - phi(0.5)) < 1e-12
    assert np.allclose(p.sum(axis=1), 1.0, atol=1e-12)
    labels = downlink.label_from_map(m, xy, 2.0, margin=1.0)
    assert labels.unit == ["plains", "plains", None]
    assert labels.label == ["plains", None, None]  # 3 m >= 1 x 2 m; on the edge; outside
    np.testing.assert_array_equal(labels.boundary_distance_m, [3.0, 0.0, 1.0])
    assert (labels.labelled, labels.ambiguous, labels.outside) == (1, 1, 1)
    np.testing.assert_array_equal(labels.label_probability, [p[0, 0], p[1, 0], p[2, 2]])


def test_probabilities_agree_with_labels_and_state_probabilities(unit_map, rng):
    _, xy = read_points()
    xy = xy[::7]
    sigma = rng.uniform(0.5, 20.0, size=len(xy))
    p = downlink.map_probabilities(unit_map, xy, sigma)
    assert p.shape == (len(xy), len(UNITS) + 1)
    assert ((p >= 0) & (p <= 1)).all() and np.allclose(p.sum(axis=1), 1.0, atol=1e-12)
    labels = downlink.label_from_map(unit_map, xy, sigma)
    cols = [UNITS.index(u) if u is not None else len(UNITS) for u in labels.unit]
    np.testing.assert_array_equal(labels.label_probability, p[np.arange(len(xy)), cols])
    # The states in another order, with one state that is no unit: p_t(x) = P(unit x) +
    # P(outside) / d.
    states = ["soil"] + sorted(UNITS)
    q = downlink.map_state_probabilities(unit_map, xy, sigma, states)
    want = np.repeat(p[:, -1:] / len(states), len(states), axis=1)
    for j, s in enumerate(states):
        if s in UNITS:
            want[:, j] += p[:, UNITS.index(s)]
    assert np.allclose(q, want, atol=1e-12, rtol=0)
    hmm = downlink.Hmm(np.full(6, 1 / 6), np.full((6, 6), 1 / 6), None, state_names=states)
    np.testing.assert_array_equal(downlink.map_state_probabilities(unit_map, xy, sigma, hmm), q)
    # One sigma for all equals the same sigma repeated; any numeric dtype and layout.
    one = downlink.map_probabilities(unit_map, xy, 5.0)
    np.testing.assert_array_equal(one, downlink.map_probabilities(unit_map, xy, np.full(len(xy),
                                                                                         5.0)))
    np.testing.assert_array_equal(one, downlink.map_probabilities(unit_map, np.asfortranarray(xy),
                                                                  np.float32(5.0)))


# ----------------------------------------------------------------------------------------------
# The map as evidence

def traverse(unit_map, rng, t_len=70):
    """Positions along a track across every unit of the fixture (with jitter), a sigma per
    image, and classifications drawn from the true unit with errors."""
    way = np.array([[-250, 100], [-60, 300], [300, 410], [640, 590], [760, 610], [990, 500],
                    [1120, 450], [1300, 300], [1600, 300]], dtype=float)
    seg = np.linspace(0, len(way) - 1, t_len)
    k = np.minimum(seg.astype(int), len(way) - 2)
    xy = way[k] + (seg - k)[:, None] * (way[k + 1] - way[k]) + rng.normal(0, 6, (t_len, 2))
    sigma = rng.uniform(1.0, 15.0, size=t_len)
    truth = downlink.label_from_map(unit_map, xy, 0.0).unit
    symbols = [f"y_{u}" for u in sorted(UNITS)]
    obs = []
    for u in truth:
        right = u is not None and rng.random() < 0.75
        obs.append(f"y_{u}" if right else symbols[rng.integers(len(symbols))])
    return xy, sigma, truth, obs, symbols


def model_for(rng, symbols):
    """A random model over the fixture's units (named in another order than the map's)."""
    d = len(UNITS)
    pi, a, b = random_model(rng, d, len(symbols))
    return downlink.Hmm(pi, a, b, state_names=sorted(UNITS), symbol_names=symbols)


def test_map_evidence_multiplies_the_mixed_map_probabilities(unit_map, rng):
    """e_t(x) <- e_t(x) (W p_t(x) + (1 - W) / d), p_t = map_state_probabilities: the posterior
    with the map equals the posterior of that soft evidence, and W = 0 ignores the map."""
    xy, sigma, _, obs, symbols = traverse(unit_map, rng)
    hmm = model_for(rng, symbols)
    p = downlink.map_state_probabilities(unit_map, xy, sigma, hmm)
    emission = hmm.emission[:, [symbols.index(o) for o in obs]].T
    d = hmm.n_states
    for w in [0.0, 0.3, 1.0]:
        post = hmm.posterior(obs=obs, map=unit_map, positions=xy, sigma=sigma, map_trust=w)
        soft = hmm.posterior(lik=emission * (w * p + (1 - w) / d))
        np.testing.assert_allclose(post.marginals, soft.marginals, rtol=0, atol=1e-12)
        assert post.map_trust == w
    plain = downlink.select(hmm, obs=obs, budget=6)
    ignored = downlink.select(hmm, obs=obs, budget=6, map=unit_map, positions=xy, sigma=sigma,
                              map_trust=0.0)
    assert plain.selected.tolist() == ignored.selected.tolist()
    assert plain.map_trust is None and ignored.map_trust == 0.0
    assert abs(plain.expected_residual_entropy_bits
               - ignored.expected_residual_entropy_bits) < 1e-12
    trusted = downlink.select(hmm, obs=obs, budget=6, map=unit_map, positions=xy, sigma=sigma,
                              map_trust=0.9)
    assert trusted.prior_residual_entropy_bits < plain.prior_residual_entropy_bits
    fitted = hmm.posterior(obs=obs, map=unit_map, positions=xy, sigma=sigma, map_trust="auto")
    assert 0.0 <= fitted.map_trust <= 0.95


def test_select_posterior_evaluate_with_a_map_equal_the_cli(cli, tmp_path, unit_map, rng):
    xy, sigma, truth, obs, symbols = traverse(unit_map, rng)
    hmm = model_for(rng, symbols)
    model = tmp_path / "MODEL.toml"
    hmm.save(model)
    t_len = len(obs)
    labels = downlink.label_from_map(unit_map, xy, sigma, margin=5.0)
    sure = [t for t in range(t_len) if labels.label[t] is not None]
    known = np.full(t_len, -1)
    known[sure[:2]] = [hmm.state_names.index(truth[t]) for t in sure[:2]]
    trav = tmp_path / "traverse.csv"
    write_csv(trav, ["id", "obs", "x", "y", "sigma", "known"],
              [[f"img{t}", obs[t], num(xy[t, 0]), num(xy[t, 1]), num(sigma[t]),
                hmm.state_names[known[t]] if known[t] >= 0 else ""] for t in range(t_len)])
    map_args = ["--map", MAP, "--sigma-column", "sigma"]
    for trust in [0.7, 1.0, "auto"]:
        ours_map = {"map": unit_map, "positions": xy, "sigma": sigma, "map_trust": trust}
        for method in ["optimal", "greedy"]:
            ours = downlink.select(hmm, obs=obs, budget=8, method=method, known=known,
                                   **ours_map)
            theirs = run_json(cli, "select", "--model", model, "--budget", 8, "--method", method,
                              *map_args, "--map-trust", trust, trav)
            assert ours.selected.tolist() == theirs["selected"], (trust, method)
            assert abs(ours.expected_residual_entropy_bits
                       - theirs["expected_residual_entropy_bits"]) <= 1e-12
            assert abs(ours.prior_residual_entropy_bits
                       - theirs["prior_residual_entropy_bits"]) <= 1e-12
            assert ours.map_trust == theirs["map"]["trust"]
            assert theirs["map"]["fitted"] == (trust == "auto")
        value = downlink.evaluate(hmm, [3, 20, 41], obs=obs, known=known, **ours_map)
        theirs = run_json(cli, "evaluate", "--model", model, "--subset", "3,20,41", *map_args,
                          "--map-trust", trust, trav)
        assert abs(value - theirs["expected_residual_entropy_bits"]) <= 1e-12
        assert theirs["map"]["trust"] == ours.map_trust
        post = hmm.posterior(obs=obs, known=known, **ours_map)
        theirs = run_json(cli, "posterior", "--model", model, *map_args, "--map-trust", trust,
                          trav)
        np.testing.assert_allclose(post.marginals, np.array(theirs["marginals"]), rtol=0,
                                   atol=1e-12)
        assert abs(post.log_likelihood - theirs["log_likelihood"]) <= 1e-12 * abs(
            theirs["log_likelihood"])
        assert [hmm.state_names[s] for s in post.viterbi] == theirs["viterbi"]
        assert post.map_trust == theirs["map"]["trust"]
    # One sigma for every image (--position-sigma), and the default trust: the CLI's default
    # of --map-trust is the one the signatures show, and the one used.
    shown = {name: inspect.signature(fn).parameters["map_trust"].default
             for name, fn in [("select", downlink.select), ("evaluate", downlink.evaluate),
                              ("posterior", downlink.Hmm.posterior)]}
    default = shown["select"]
    assert shown == {"select": default, "evaluate": default, "posterior": default}
    ours = downlink.select(hmm, obs=obs, budget=5, known=known, map=unit_map, positions=xy,
                           sigma=4.0)
    theirs = run_json(cli, "select", "--model", model, "--budget", 5, "--map", MAP,
                      "--position-sigma", 4, trav)
    assert ours.selected.tolist() == theirs["selected"]
    assert abs(ours.expected_residual_entropy_bits
               - theirs["expected_residual_entropy_bits"]) <= 1e-12
    assert ours.map_trust == theirs["map"]["trust"] == default
    written = downlink.select(hmm, obs=obs, budget=5, known=known, map=unit_map, positions=xy,
                              sigma=4.0, map_trust=default)
    assert written.selected.tolist() == ours.selected.tolist()
    assert written.expected_residual_entropy_bits == ours.expected_residual_entropy_bits


# ----------------------------------------------------------------------------------------------
# label-from-map through the CLI

def labelled_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return (
        [r["unit"] or None for r in rows],
        np.array([float(r["boundary_distance_m"]) for r in rows]),
        np.array([float(r["label_probability"]) for r in rows]),
        [r["label"] or None for r in rows],
    )


def assert_same_labels(ours, theirs_csv, summary):
    unit, dist, prob, label = labelled_columns(theirs_csv)
    assert ours.unit == unit and ours.label == label
    np.testing.assert_array_equal(ours.boundary_distance_m, dist)
    np.testing.assert_array_equal(ours.label_probability, prob)
    assert (ours.labelled, ours.ambiguous, ours.outside) == (
        summary["labelled"], summary["ambiguous"], summary["outside"])
    assert summary["images"] == len(ours)


def test_label_from_map_equals_the_cli(cli, tmp_path, unit_map, rng):
    ids, xy = read_points()
    out = tmp_path / "labelled.csv"
    summary = run_json(cli, "label-from-map", "--map", MAP, "--positions", POINTS,
                       "--position-sigma", 5, "--margin", 2, "--out", out)
    ours = downlink.label_from_map(unit_map, xy, 5.0, margin=2.0)
    assert_same_labels(ours, out, summary)
    assert summary["units"] == unit_map.units
    assert ours.labelled > 100 and ours.ambiguous > 100 and ours.outside > 100
    # A sigma per image, another margin.
    sigma = rng.uniform(0.0, 30.0, size=len(ids))
    with_sigma = tmp_path / "points_sigma.csv"
    write_csv(with_sigma, ["id", "x", "y", "sigma_m"],
              [[i, num(x), num(y), num(s)] for i, (x, y), s in zip(ids, xy, sigma)])
    summary = run_json(cli, "label-from-map", "--map", MAP, "--positions", with_sigma,
                       "--sigma-column", "sigma_m", "--margin", 1.5, "--out", out)
    assert_same_labels(downlink.label_from_map(unit_map, xy, sigma, margin=1.5), out, summary)


def test_lonlat_label_from_map_equals_the_cli(cli, tmp_path, rng):
    """The fixture carried to lon/lat degrees near Jezero crater (77.45 E, 18.44 N on Mars) by
    an equirectangular scaling; map and positions projected about the track on both sides."""
    radius, lon0, lat0 = 3396190.0, 77.45, 18.44
    scale_y = 180.0 / (math.pi * radius)
    scale_x = scale_y / math.cos(math.radians(lat0))

    def carry(v):
        if isinstance(v, list) and len(v) == 2 and all(isinstance(c, float) for c in v):
            return [lon0 + v[0] * scale_x, lat0 + v[1] * scale_y]
        if isinstance(v, list):
            return [carry(c) for c in v]
        if isinstance(v, dict):
            return {k: carry(c) for k, c in v.items()}
        return v

    doc = carry(json.loads(MAP.read_text()))
    lonlat_map = tmp_path / "lonlat.geojson"
    lonlat_map.write_text(json.dumps(doc))
    ids, xy = read_points()
    ll = np.column_stack([lon0 + xy[:, 0] * scale_x, lat0 + xy[:, 1] * scale_y])
    points = tmp_path / "lonlat_points.csv"
    write_csv(points, ["id", "lon", "lat"],
              [[i, num(a), num(b)] for i, (a, b) in zip(ids, ll)])
    out = tmp_path / "labelled.csv"
    summary = run_json(cli, "label-from-map", "--map", lonlat_map, "--crs", "lonlat",
                       "--positions", points, "--position-sigma", 3, "--out", out)
    m = downlink.UnitMap.load(lonlat_map, crs="lonlat")
    assert m.crs == "lonlat" and m.units == UNITS
    ours = downlink.label_from_map(m, ll, 3.0)
    assert_same_labels(ours, out, summary)
    # Metres in the projection about the track: the planar answers to well within a metre.
    planar = downlink.label_from_map(downlink.UnitMap.load(MAP), xy, 3.0)
    far = planar.boundary_distance_m > 1.0
    assert [u for u, f in zip(ours.unit, far) if f] == [u for u, f in zip(planar.unit, far) if f]
    assert np.abs(ours.boundary_distance_m - planar.boundary_distance_m).max() < 1.0


# ----------------------------------------------------------------------------------------------
# Errors

SQUARE = [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]


def feature(geometry, properties=None):
    return {"type": "Feature", "properties": {"unit": "a"} if properties is None else properties,
            "geometry": geometry}


def collection(*features):
    return json.dumps({"type": "FeatureCollection", "features": list(features)})


MALFORMED = {
    "invalid JSON": ('{"type": "FeatureCollection", "features": [', "planar"),
    "not a collection": (json.dumps({"type": "Feature"}), "planar"),
    "no features": (collection(), "planar"),
    "line string": (collection(feature({"type": "LineString", "coordinates": SQUARE})),
                    "planar"),
    "ring not closed": (collection(feature({"type": "Polygon",
                                            "coordinates": [SQUARE[:-1] + [[0, 1]]]})), "planar"),
    "short ring": (collection(feature({"type": "Polygon", "coordinates": [SQUARE[:3]]})),
                   "planar"),
    "self-intersecting": (collection(feature({"type": "Polygon", "coordinates": [
        [[0, 0], [10, 10], [10, 0], [0, 10], [0, 0]]]})), "planar"),
    "hole outside": (collection(feature({"type": "Polygon", "coordinates": [
        SQUARE, [[20, 20], [21, 20], [21, 21], [20, 20]]]})), "planar"),
    "no unit": (collection(feature({"type": "Polygon", "coordinates": [SQUARE]},
                                   {"name": "x"})), "planar"),
    "unit not a string": (collection(feature({"type": "Polygon", "coordinates": [SQUARE]},
                                             {"unit": 7})), "planar"),
    "latitude out of range": (collection(feature({"type": "Polygon", "coordinates": [
        [[0, 0], [10, 0], [10, 100], [0, 0]]]})), "lonlat"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_maps_raise_the_cli_message(cli, tmp_path, case):
    text, crs = MALFORMED[case]
    bad = tmp_path / "units.geojson"
    bad.write_text(text)
    points = tmp_path / "points.csv"
    write_csv(points, ["x", "y"], [[1, 2]])
    ours = error_of(downlink.UnitMap.load, str(bad), crs=crs)
    theirs = cli_error(cli, "label-from-map", "--map", bad, "--positions", points,
                       "--position-sigma", 1, "--crs", crs, "--out", tmp_path / "out.csv")
    assert ours == theirs
    assert ours.startswith(f"{bad}:")
    # GeoJSON text gives the same message, naming it "geojson".
    assert error_of(downlink.UnitMap.from_geojson, text, crs=crs) == "geojson" + theirs[len(
        str(bad)):]


def test_map_errors_in_planning_carry_the_cli_message(cli, tmp_path, unit_map):
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)  # states "0", "1": no unit of the map
    model = tmp_path / "MODEL.toml"
    hmm.save(model)
    trav = tmp_path / "traverse.csv"
    xy = np.array([[10.0, 10.0], [500.0, 100.0], [900.0, 200.0]])
    write_csv(trav, ["obs", "x", "y"], [["0", x, y] for x, y in xy])
    ours = error_of(downlink.select, hmm, obs=[0, 0, 0], budget=1, map=unit_map, positions=xy,
                    sigma=2.0)
    theirs = cli_error(cli, "select", "--model", model, "--budget", 1, "--map", MAP,
                       "--position-sigma", 2, trav)
    assert ours == theirs and "are not states of the model [0, 1]" in ours
    assert error_of(hmm.posterior, obs=[0, 0, 0], map=unit_map, positions=xy,
                    sigma=2.0) == theirs
    # Degrees given for a map in metres: the same message, naming "positions" for the file.
    far = tmp_path / "far.csv"
    lonlat = np.array([[137.4, -4.6], [137.5, -4.5], [137.6, -4.4]])  # Gale crater, degrees
    write_csv(far, ["obs", "x", "y"], [["0", x, y] for x, y in lonlat])
    ours = error_of(downlink.evaluate, hmm, [0], obs=[0, 0, 0], map=unit_map, positions=lonlat,
                    sigma=2.0)
    theirs = cli_error(cli, "evaluate", "--model", model, "--subset", "0", "--map", MAP,
                       "--position-sigma", 2, far)
    assert "do not meet" in ours
    assert ours == "positions" + theirs[len(str(far)):]
    assert error_of(downlink.label_from_map, unit_map, lonlat, 2.0) == ours


def test_bad_map_arguments_raise_downlink_error(tmp_path, unit_map):
    xy = np.array([[10.0, 10.0], [20.0, 20.0]])
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    cases = [
        (lambda: downlink.label_from_map(unit_map, xy[0], 1.0), "positions: expected an (n, 2)"),
        (lambda: downlink.label_from_map(unit_map, np.ones((2, 3)), 1.0), "shape (2, 3)"),
        (lambda: downlink.label_from_map(unit_map, [["a", "b"]], 1.0), "real numbers"),
        (lambda: downlink.label_from_map(unit_map, [[np.nan, 1.0]], 1.0),
         "positions: image 0: expected finite coordinates"),
        (lambda: downlink.label_from_map(unit_map, xy, -1.0), "sigma: image 0: expected a "
                                                              "finite number >= 0"),
        (lambda: downlink.label_from_map(unit_map, xy, [1.0, 2.0, 3.0]),
         "sigma: expected a number or one value per image (2), got 3"),
        (lambda: downlink.label_from_map(unit_map, xy, "5"), "sigma: expected a number"),
        (lambda: downlink.label_from_map(unit_map, xy, 1.0, margin=-1.0), "margin"),
        (lambda: downlink.label_from_map(unit_map, np.zeros((0, 2)), 1.0),
         "positions: no positions"),
        (lambda: downlink.label_from_map(str(MAP), xy, 1.0), "map: expected a downlink.UnitMap"),
        (lambda: downlink.map_state_probabilities(unit_map, xy, 1.0, "ab"), "list of str"),
        (lambda: downlink.UnitMap.load(MAP, crs="utm"),
         'crs: expected "planar" or "lonlat", got "utm"'),
        (lambda: downlink.UnitMap.load(MAP, body_radius_m=-1.0), "body_radius_m"),
        (lambda: downlink.UnitMap.load(MAP, unit_property=""), "unit_property"),
        (lambda: downlink.UnitMap.load(tmp_path / "absent.geojson"), "absent.geojson: cannot "
                                                                     "open"),
        (lambda: downlink.UnitMap.load(MAP, unit_property="name"),
         'feature 0: properties.name: missing unit property "name"'),
        (lambda: downlink.UnitMap.from_geojson(MAP), "got a path"),
        (lambda: downlink.UnitMap.from_geojson(str(MAP)), "read a file with UnitMap.load"),
        (lambda: downlink.UnitMap.from_geojson(42), "expected GeoJSON text"),
        (lambda: downlink.UnitMap.from_geojson({"type": "FeatureCollection",
                                                "features": [float("nan")]}),
         "geojson: cannot be written as JSON"),
        (lambda: downlink.select(hmm, obs=[0, 1], budget=1, map=unit_map),
         "map needs positions"),
        (lambda: downlink.select(hmm, obs=[0, 1], budget=1, positions=xy, sigma=1.0),
         "positions and sigma are used with map"),
        (lambda: downlink.select(hmm, obs=[0, 1, 1], budget=1, map=unit_map, positions=xy,
                                 sigma=1.0), "positions: expected 3 rows (one per image), got 2"),
        (lambda: downlink.select(hmm, obs=[0, 1], budget=1, map_trust=1.5),
         'map_trust: expected a weight in [0, 1] or "auto", got 1.5'),
        (lambda: downlink.evaluate(hmm, [0], obs=[0, 1], map_trust="sometimes"),
         'map_trust: expected a weight in [0, 1] or auto, got "sometimes"'),
        (lambda: hmm.posterior(obs=[0, 1], map_trust=[0.5]), "map_trust: expected a weight"),
    ]
    for call, match in cases:
        msg = error_of(call)
        assert match in msg, (match, msg)
