"""Screenshot a report.html in headless Chromium and check that it renders (run on demand).

    python benchmarks/screenshot_report.py out/report/report.html            # -> report.png
    python benchmarks/screenshot_report.py REPORT.html --png shot.png --height 6000

Needs Debian's ``chromium`` (``apt-get install -y chromium``) or ``$CHROMIUM`` pointing at a
Chromium/Chrome binary. The browser runs with networking features off and a throw-away
profile, so the page must be self-contained to render. Prints the screenshot's size, its pixel
standard deviation (a blank page has ~0) and the checks of every ``<img>`` (a non-empty data URI
decoding as PNG or SVG); exits 1 if any check fails.
"""

from __future__ import annotations

import argparse
import base64
import os
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars")  # fmt: skip


def find_chromium() -> str | None:
    """``$CHROMIUM`` if set, else the first Chromium-like binary on PATH (None: none)."""
    env = os.environ.get("CHROMIUM")
    if env:
        return shutil.which(env) or (env if Path(env).is_file() else None)
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    html: Path,
    png: Path,
    *,
    width: int = 1280,
    height: int = 4000,
    chromium: str | None = None,
    timeout: float = 120.0,
) -> Path:
    """Render ``html`` to ``png`` with headless Chromium; returns ``png``."""
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium: expected a Chromium binary on PATH, got none")
    with tempfile.TemporaryDirectory(prefix="fodesign-chromium-") as profile:
        cmd = [
            exe,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={width},{height}",
            Path(html).resolve().as_uri(),
        ]
        subprocess.run(cmd, check=True, capture_output=True, timeout=timeout)
    if not png.is_file():
        raise RuntimeError(f"chromium: expected a screenshot at {png}, got none")
    return png


#: Script added to a copy of the page by :func:`element_boxes`: the bounding boxes of every
#: element matching each selector, written into the DOM that ``--dump-dom`` prints.
_BOXES_JS = """<script>
window.addEventListener('load', () => {
  const sel = %s, out = {};
  for (const s of sel) {
    out[s] = Array.from(document.querySelectorAll(s)).map(e => {
      const r = e.getBoundingClientRect();
      return {top: r.top + window.scrollY, bottom: r.bottom + window.scrollY,
              left: r.left, right: r.right, height: r.height,
              text: (e.innerText || '').slice(0, 80)};
    });
  }
  const pre = document.createElement('pre');
  pre.id = 'fodesign-boxes';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def element_boxes(
    html: Path,
    selectors: list[str],
    *,
    width: int = 1400,
    height: int = 900,
    chromium: str | None = None,
    timeout: float = 120.0,
) -> dict[str, list[dict]]:
    """Page coordinates (CSS px) of the elements matching each CSS selector, laid out by
    headless Chromium in a ``width`` x ``height`` window: ``{selector: [{top, bottom, left,
    right, height, text}, ...]}``. The page is copied with a small script appended (the
    report itself has none) and read back with ``--dump-dom``."""
    import json
    import re

    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium: expected a Chromium binary on PATH, got none")
    text = Path(html).read_text(encoding="utf-8")
    script = _BOXES_JS % json.dumps(selectors)
    with tempfile.TemporaryDirectory(prefix="fodesign-chromium-") as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(text.replace("</body>", script + "</body>", 1), encoding="utf-8")
        cmd = [exe, *FLAGS, f"--user-data-dir={tmp}/profile", f"--window-size={width},{height}",
               "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]  # fmt: skip
        proc = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=timeout)
    m = re.search(r'<pre id="fodesign-boxes">(.*?)</pre>', proc.stdout, re.S)
    if m is None:
        raise RuntimeError("chromium: expected the element boxes in the dumped DOM, got none")
    import html as _html

    return json.loads(_html.unescape(m.group(1)))


def pixel_std(png: Path) -> float:
    """Standard deviation of the screenshot's pixel values (0 for a blank image)."""
    import matplotlib.image as mpimg
    import numpy as np

    return float(np.asarray(mpimg.imread(png), dtype=float)[..., :3].std())


class _Images(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.srcs: list[str] = []
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.srcs.append(a.get("src") or "")
        for key in ("src", "href"):
            if a.get(key) and tag != "img":
                self.links.append(a[key])


def image_problems(html_text: str) -> tuple[int, list[str]]:
    """(number of <img>, problems): each must be a non-empty PNG or SVG data URI."""
    p = _Images()
    p.feed(html_text)
    problems = []
    for k, src in enumerate(p.srcs):
        head, _, data = src.partition(",")
        if not head.startswith("data:image/") or not data:
            problems.append(f"img {k}: expected a data URI, got {src[:40]!r}")
            continue
        raw = base64.b64decode(data) if head.endswith(";base64") else data.encode()
        if head.startswith("data:image/png"):
            if not raw.startswith(b"\x89PNG\r\n\x1a\n"):
                problems.append(f"img {k}: data does not decode as PNG")
        elif head.startswith("data:image/svg+xml"):
            if b"<svg" not in raw[:2000]:
                problems.append(f"img {k}: data does not decode as SVG")
        else:
            problems.append(f"img {k}: expected PNG or SVG, got {head}")
    for link in p.links:
        if link.startswith(("http:", "https:", "//")):
            problems.append(f"external link {link!r}")
    return len(p.srcs), problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html", type=Path)
    ap.add_argument("--png", type=Path, help="screenshot path (default: beside the HTML)")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=4000)
    args = ap.parse_args(argv)
    png = args.png or args.html.with_name(args.html.stem + ".png")
    screenshot(args.html, png, width=args.width, height=args.height)
    std = pixel_std(png)
    n, problems = image_problems(args.html.read_text(encoding="utf-8"))
    print(f"screenshot {png}: {png.stat().st_size} bytes, pixel std {std:.4f}")
    print(f"{n} images; " + ("all decode" if not problems else f"{len(problems)} problems"))
    for p in problems:
        print("  " + p)
    return 0 if std > 0.01 and n > 0 and not problems else 1


if __name__ == "__main__":
    sys.exit(main())
