"""Open the campaign report in a real headless browser and check that every figure loads.

    python benchmarks/report_in_browser.py [docs/report.html]

Needs Chromium (Debian: ``apt-get install chromium``).  A checker page loads the report in a frame,
waits for it, and lists every image with its size; the script reads that list from the
browser's DOM and fails unless every image loaded as a non-empty bitmap.  It also saves a
screenshot of the report's first screen next to it (``report_screenshot.png``).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHECKER = """<!doctype html><html><body><iframe id="r" src="{src}" style="width:1200px;height:900px"></iframe>
<pre id="out">pending</pre><script>
document.getElementById('r').onload = function () {{
  // the frame's load event comes after every image has loaded or failed: a loaded one has its bitmap's size
  var doc = this.contentDocument, imgs = Array.from(doc.images);
  var rows = imgs.map(function (im) {{ return {{alt: im.alt, w: im.naturalWidth, h: im.naturalHeight, ok: im.complete && im.naturalWidth > 0}}; }});
  document.getElementById('out').textContent = 'RESULT' + JSON.stringify({{title: doc.title, images: rows}}) + 'END';
}};
</script></body></html>"""

FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--allow-file-access-from-files",
]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", nargs="?", default="docs/report.html")
    args = ap.parse_args()
    report = Path(args.report).resolve()
    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        print("no Chromium found: install it (Debian: apt-get install chromium)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        checker = report.parent / f".check-{Path(tmp).name}.html"
        checker.write_text(CHECKER.format(src=report.name))
        try:
            profile = ["--user-data-dir=" + str(Path(tmp) / "profile")]
            dom = subprocess.run(
                [browser, *FLAGS, *profile, "--virtual-time-budget=20000", "--dump-dom", checker.as_uri()],
                capture_output=True,
                text=True,
                timeout=180,
            ).stdout
            subprocess.run(
                [browser, *FLAGS, *profile, "--window-size=1280,1600", f"--screenshot={report.parent / 'report_screenshot.png'}", report.as_uri()],
                capture_output=True,
                timeout=180,
            )
        finally:
            checker.unlink(missing_ok=True)
    match = re.search(r'<pre id="out">RESULT(.*?)END</pre>', dom, re.S)  # the result, not the script's own text
    if match is None:
        print("the checker page did not report (the report did not load in the browser)", file=sys.stderr)
        return 1
    result = json.loads(match.group(1).replace("&quot;", '"'))
    images = result["images"]
    bad = [im for im in images if not (im["ok"] and im["w"] > 0 and im["h"] > 0)]
    print(f"{report}: title {result['title']!r}; {len(images)} images, {len(images) - len(bad)} loaded")
    for im in images:
        print(f"  {'ok ' if im in images and im not in bad else 'BAD'} {im['alt']}: {im['w']} x {im['h']}")
    return 0 if images and not bad else 1


if __name__ == "__main__":
    sys.exit(main())
