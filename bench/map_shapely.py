#!/usr/bin/env python3
"""Oracle for downlink-map's point labels: shapely (GEOS) on a planar GeoJSON unit map.

For every point of a CSV (columns id, x, y) this prints, as CSV on stdout,

    id,x,y,unit,boundary_distance_m

where `unit` is the unit property of the FIRST feature in file order whose geometry
covers the point (closed polygons: a point on a ring is covered; empty when no feature
covers it) and `boundary_distance_m` is the minimum over all features of
`geometry.boundary.distance(point)` (outer rings and holes of every polygon, overlapped
or not). Floats are printed with repr(), which reads back to the same double.

downlink-map's `label_from_map` follows the same rules; its test
crates/downlink-map/tests/oracle.rs compares the two on the committed fixture.

Setup and use (shapely in a virtual environment, never the system site-packages):

    python3 -m venv /tmp/mapvenv && /tmp/mapvenv/bin/pip install shapely numpy
    /tmp/mapvenv/bin/python bench/map_shapely.py MAP.geojson POINTS.csv [--unit-property unit] > OUT.csv

The first line of the output is a comment with the shapely and GEOS versions.
"""

import argparse
import csv
import json
import sys

import shapely
from shapely.geometry import Point, shape


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("map", help="GeoJSON FeatureCollection of Polygon/MultiPolygon features")
    ap.add_argument("points", help="CSV with columns id, x, y")
    ap.add_argument("--unit-property", default="unit")
    args = ap.parse_args()

    with open(args.map, encoding="utf-8") as f:
        collection = json.load(f)
    features = []
    for feature in collection["features"]:
        geom = shape(feature["geometry"])
        features.append((feature["properties"][args.unit_property], geom, geom.boundary))

    out = csv.writer(sys.stdout, lineterminator="\n")
    print(f"# shapely {shapely.__version__}, GEOS {shapely.geos_version_string}")
    out.writerow(["id", "x", "y", "unit", "boundary_distance_m"])
    with open(args.points, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            x, y = float(row["x"]), float(row["y"])
            p = Point(x, y)
            unit = next((u for u, g, _ in features if g.covers(p)), "")
            dist = min(b.distance(p) for _, _, b in features)
            out.writerow([row["id"], repr(x), repr(y), unit, repr(dist)])


if __name__ == "__main__":
    main()
