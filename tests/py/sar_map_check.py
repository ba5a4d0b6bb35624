"""Loads the SAR map page in Debian's Chromium (DevTools pipe, see dashboard_login.py) and
prints one JSON line with what it drew: find markers, drone paths, the find list, and the
detail panel of the first find after a click on its marker.

Usage: sar_map_check.py CHROMIUM URL EXPECTED_FINDS
"""
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from dashboard_login import Browser  # noqa: E402


def main():
    chromium, url, expected = sys.argv[1], sys.argv[2], int(sys.argv[3])
    with tempfile.TemporaryDirectory() as profile:
        b = Browser(chromium, profile)
        try:
            target = b.call("Target.createTarget", {"url": url}, session=False)["targetId"]
            b.session = b.call("Target.attachToTarget",
                               {"targetId": target, "flatten": True}, session=False)["sessionId"]
            seen = {}
            seen["markers_drawn"] = b.wait(
                f"document.querySelectorAll('path.find-marker').length === {expected}")
            seen["markers"] = b.eval("document.querySelectorAll('path.find-marker').length")
            seen["newest"] = b.eval("document.querySelectorAll('path.find-marker.newest').length")
            seen["tentative"] = b.eval(
                "document.querySelectorAll('path.find-marker.tentative').length")
            seen["tentative_listed"] = b.eval(
                "[...document.querySelectorAll('#find-list li')]"
                ".filter((li) => li.textContent.includes('(tentative)')).length")
            seen["paths_drawn"] = b.wait("document.querySelectorAll('path.drone-path').length > 0")
            seen["paths"] = b.eval("document.querySelectorAll('path.drone-path').length")
            seen["list"] = b.eval("document.querySelectorAll('#find-list li').length")
            seen["grid_note"] = b.eval("document.getElementById('grid-note').textContent")
            seen["leaflet_loaded"] = b.eval("typeof L === 'object' && typeof L.map === 'function'")
            first = b.eval("Math.min(...window.sar.markers.keys())")
            b.eval(f"(window.sar.markers.get({first}).fire('click'), true)")
            seen["detail_shown"] = b.wait(
                f"!document.getElementById('find-detail').hidden && "
                f"document.getElementById('fd-id').textContent === '{first}'")
            seen["coords"] = b.eval("document.getElementById('fd-coords').textContent")
            seen["crop_shown"] = b.wait(
                "(() => { const i = document.getElementById('fd-crop'); "
                "return !i.hidden && i.complete && i.naturalWidth > 0; })()")
            seen["first"] = first
            print(json.dumps(seen))
        finally:
            try:
                b.call("Browser.close", session=False)
            except SystemExit:
                pass
            b.proc.wait(timeout=10)


if __name__ == "__main__":
    main()
