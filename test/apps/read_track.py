#!/usr/bin/env python3
"""Reads a `gannet log export` file back with independent readers (Debian's python3-geojson,
python3-gpxpy, the standard csv module) and prints what they found as one JSON object, for
test/apps/exchange_cli_test.cpp to compare with the run log. Exit 77 when a reader is missing."""
import csv
import json
import sys


def main():
    fmt, path = sys.argv[1], sys.argv[2]
    out = {}
    if fmt == "geojson":
        try:
            import geojson
        except ImportError:
            sys.exit(77)
        with open(path, encoding="utf-8") as f:
            text = f.read()
        checked = geojson.loads(text)
        out["valid"] = checked.is_valid
        out["errors"] = checked.errors()
        for feat in checked["features"]:
            if feat["geometry"] is not None and not feat["geometry"].is_valid:
                out["valid"] = False
        # python-geojson rounds coordinates to 6 decimals (~0.1 m) when it builds geometries:
        # it validates the file; the values compared are the file's own.
        doc = json.loads(text)
        out["type"] = doc["type"]
        out["gannet"] = doc.get("gannet")
        out["tracks"] = {}
        out["events"] = []
        out["step_boundaries"] = []
        for feat in doc["features"]:
            props = feat["properties"]
            geom = feat["geometry"]
            if props["feature"] in ("true_track", "estimated_track"):
                out["tracks"][props["feature"]] = list(geom["coordinates"])
            elif props["feature"] == "event":
                out["events"].append({"seq": props["seq"], "name": props["name"], "kind": props["kind"],
                                      "coordinates": None if geom is None else list(geom["coordinates"])})
            elif props["feature"] == "step_boundary":
                out["step_boundaries"].append({"step": props["step"], "t": props["t"],
                                               "coordinates": list(geom["coordinates"])})
    elif fmt == "gpx":
        try:
            import gpxpy
        except ImportError:
            sys.exit(77)
        with open(path, encoding="utf-8") as f:
            gpx = gpxpy.parse(f)
        out["version"] = gpx.version
        out["description"] = gpx.description
        out["tracks"] = {t.name: [[p.longitude, p.latitude] for s in t.segments for p in s.points] for t in gpx.tracks}
        out["times"] = [gpx.tracks[0].segments[0].points[0].time.isoformat()] if gpx.tracks else []
        out["waypoints"] = [{"name": w.name, "type": w.type, "lat": w.latitude, "lon": w.longitude} for w in gpx.waypoints]
    elif fmt == "csv":
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            out["columns"] = reader.fieldnames
        out["counts"] = {}
        for r in rows:
            out["counts"][r["record"]] = out["counts"].get(r["record"], 0) + 1
        out["track"] = [[float(r["est_n_m"]), float(r["est_e_m"]),
                         None if r["est_lat"] == "" else float(r["est_lat"]),
                         None if r["est_lon"] == "" else float(r["est_lon"])] for r in rows if r["record"] == "track"]
        out["events"] = [{"seq": int(r["seq"]), "name": r["name"], "detail": json.loads(r["detail"])}
                         for r in rows if r["record"] == "event"]
    else:
        sys.exit("unknown format " + fmt)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
