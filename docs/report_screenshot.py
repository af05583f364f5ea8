"""Regenerate ``docs/report.png``: the report page of a five-hub aggressive comparison, as a
headless browser draws it on a wide screen.

    python docs/report_screenshot.py [--output docs/report.png] [--width 1600 --height 2600]

Runs ``compare --profile aggressive --hubs 890,844,832,830,860`` (every built-in controller)
and ``report`` into a temporary folder, then asks Chromium's headless shell for a screenshot.
Needs a Chromium on PATH (``chromium-headless-shell``, ``chromium`` or ``google-chrome``; on
Debian ``apt-get install chromium-headless-shell``); without one it says so and exits 2.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome")
HERE = Path(__file__).resolve().parent


def find_browser() -> str | None:
    """The first Chromium on PATH, or ``None``."""
    return next((path for name in BROWSERS if (path := shutil.which(name))), None)


def screenshot(page: Path, target: Path, width: int, height: int, browser: str) -> None:
    """Draw ``page`` at ``width`` x ``height`` CSS pixels into the PNG ``target``."""
    with tempfile.TemporaryDirectory() as profile:
        command = [
            browser,
            "--headless",
            "--no-sandbox",  # runs as root in containers
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--screenshot={target}",
            page.as_uri(),
        ]
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    if done.returncode != 0 or not target.is_file():
        raise SystemExit(f"report_screenshot: {browser} failed: {done.stderr.strip()[-500:]}")
    from PIL import Image  # matplotlib's dependency: 256 colours keep the file small

    with Image.open(target) as image:
        small = image.convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT)
    small.save(target, optimize=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=HERE / "report.png")
    parser.add_argument("--width", type=int, default=1600)
    parser.add_argument("--height", type=int, default=2600)
    args = parser.parse_args(argv)
    browser = find_browser()
    if browser is None:
        print(f"report_screenshot: error: no headless browser ({', '.join(BROWSERS)})"
              " on PATH", file=sys.stderr)  # fmt: skip
        return 2
    from v2gctl.comparison import run_comparison, save_comparison
    from v2gctl.hubs import PAPER_FIVE_HUBS
    from v2gctl.report import build_report
    from v2gctl.simulation import Scenario

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "five-aggr"
        scenario = Scenario(profile="aggressive", hubs=PAPER_FIVE_HUBS)
        save_comparison(run_comparison(scenario, None), folder)
        report = build_report(folder)
        args.output.parent.mkdir(parents=True, exist_ok=True)
        screenshot(report.html, args.output.resolve(), args.width, args.height, browser)
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
