"""Independent checks of groundstation's geo outputs (the tests call this with the venv's
Python): WGS84 <-> ENU by pymap3d, GeoJSON by geojson-validator (RFC 7946), KML by fastkml,
GPX by gpxpy. Each command prints one JSON line."""

import json
import sys
import warnings

warnings.filterwarnings("ignore")


def enu(args):
    """geodetic2enu of every [lat, lon, alt] in the JSON file args[1] around origin args[0]."""
    import pymap3d

    lat0, lon0, alt0 = map(float, args[0].split(","))
    with open(args[1]) as f:
        points = json.load(f)
    out = [list(pymap3d.geodetic2enu(p[0], p[1], p[2], lat0, lon0, alt0)) for p in points]
    print(json.dumps(out))


def geojson(args):
    """Structure and geometry problems geojson-validator finds, and what the file holds."""
    import logging

    logging.disable(logging.CRITICAL)
    import geojson_validator

    with open(args[0]) as f:
        doc = json.load(f)
    structure = geojson_validator.validate_structure(doc)
    geometries = geojson_validator.validate_geometries(doc)
    kinds = [ft["geometry"]["type"] for ft in doc.get("features", [])]
    coords = [ft["geometry"]["coordinates"] for ft in doc.get("features", [])]
    print(json.dumps({
        "structure": {k: str(v) for k, v in structure.items()},
        "invalid": {k: str(v) for k, v in geometries.get("invalid", {}).items()},
        "problematic": sorted(geometries.get("problematic", {}).keys()),
        "types": kinds,
        "coordinates": coords,
    }))


def kml(args):
    """The placemarks fastkml reads: name and (lon, lat)."""
    from fastkml import kml as fk

    with open(args[0], "rb") as f:
        doc = fk.KML.from_string(f.read())
    marks = []

    def walk(node):
        for feature in getattr(node, "features", []) or []:
            geom = getattr(feature, "geometry", None)
            if geom is not None:
                marks.append({"name": feature.name, "lon": geom.x, "lat": geom.y})
            walk(feature)

    walk(doc)
    print(json.dumps({"placemarks": marks}))


def gpx(args):
    """The track points gpxpy reads: (lat, lon, ele, time)."""
    import gpxpy

    with open(args[0]) as f:
        doc = gpxpy.parse(f)
    points = [
        [p.latitude, p.longitude, p.elevation, p.time.isoformat() if p.time else None]
        for t in doc.tracks
        for s in t.segments
        for p in s.points
    ]
    print(json.dumps({"version": doc.version, "tracks": len(doc.tracks), "points": points}))


if __name__ == "__main__":
    {"enu": enu, "geojson": geojson, "kml": kml, "gpx": gpx}[sys.argv[1]](sys.argv[2:])
