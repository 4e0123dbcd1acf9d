"""Screenshots in headless Chromium: the dashboard's overview that the README and the
documentation's home page show (``docs/images/dashboard-overview.png``, from the report of
the committed baseline), and, with ``--site DIR``, pages of a built documentation site.

    python -m tests.screenshots [--site site --out OUTDIR]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
OVERVIEW = REPO / "docs" / "images" / "dashboard-overview.png"


def screenshot(page: Path, png: Path, width: int = 1280, height: int = 860) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("chromium is not installed")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                        "--hide-scrollbars", "--no-first-run", f"--user-data-dir={profile}",
                        "--virtual-time-budget=15000", f"--window-size={width},{height}",
                        f"--screenshot={png}", page.as_uri()], check=True, capture_output=True, timeout=180)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--site", type=Path, help="a built documentation site (mkdocs build)")
    parser.add_argument("--out", type=Path, default=Path("."), help="where the site's screenshots go")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report"
        subprocess.run([sys.executable, "-m", "ocsuite", "report", str(REPO / "results" / "baseline"), "--out", str(report)],
                       check=True, capture_output=True)
        screenshot(report / "report.html", OVERVIEW)
    print(OVERVIEW)
    if args.site:
        args.out.mkdir(parents=True, exist_ok=True)
        for name, page in (("site-home.png", "index.html"), ("site-paper.png", "papers/zhou-cable-robot/index.html")):
            screenshot((args.site / page).resolve(), args.out / name)
            print(args.out / name)


if __name__ == "__main__":
    main()
