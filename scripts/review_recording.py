"""Opens a recording in Rerun's web viewer in headless Chromium, as a reviewer would, and saves
screenshots: the whole layout, and crops of the world model view and of the effort signal.

Needs Debian's chromium and the ``review`` extra (Playwright drives the system's chromium;
its own browser download cannot work here)::

    apt-get install chromium
    .venv/bin/pip install -c constraints.txt -e '.[review]'
    .venv/bin/python scripts/review_recording.py out/episode/episode.rrd --out docs/images

Everything stays on 127.0.0.1: the viewer's requests to other hosts (fonts, telemetry) are
refused. Loading takes a minute on these machines (software WebGL).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                  "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  '--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1']


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_viewer(rrd: Path) -> tuple[subprocess.Popen[str], str]:
    """Rerun's web viewer serving ``rrd`` on 127.0.0.1; the process and the viewer's URL."""
    grpc, web = free_port(), free_port()
    env = {**os.environ, "BROWSER": "true", "RERUN_TELEMETRY_ENABLED": "false"}
    proc = subprocess.Popen([str(ROOT / ".venv/bin/rerun"), "--web-viewer", "--bind", "127.0.0.1", "--port",
                             str(grpc), "--web-viewer-port", str(web), str(rrd)], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    assert proc.stdout is not None
    deadline = time.monotonic() + 60
    for line in proc.stdout:  # the viewer prints its URL once it serves
        m = re.search(r"connect at (http://127\.0\.0\.1:\d+\S*)", re.sub(r"\x1b\[[0-9;]*m", "", line))
        if m:  # the gRPC address inside it as 127.0.0.1 too: nothing else is let through
            return proc, m.group(1).replace("localhost", "127.0.0.1") + "&renderer=webgl"
        if time.monotonic() > deadline:
            break
    stop_viewer(proc)
    raise SystemExit("error: the Rerun web viewer printed no URL within 60 s")


def stop_viewer(proc: subprocess.Popen[str]) -> None:
    # the rerun CLI wraps a binary: stop the whole process group, or it keeps pipes open
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rrd", type=Path, help="the recording (.rrd)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs/images", help="where the PNGs go (default docs/images)")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds for the viewer to settle (default 180)")
    ap.add_argument("--size", default="1920x1080", help="the browser's viewport (default 1920x1080)")
    args = ap.parse_args()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("error: Playwright is not installed: .venv/bin/pip install -c constraints.txt -e '.[review]'",
              file=sys.stderr)
        return 2
    if not Path("/usr/bin/chromium").exists():
        print("error: no /usr/bin/chromium: apt-get install chromium", file=sys.stderr)
        return 2
    if not args.rrd.is_file():
        print(f"error: {args.rrd} is not a recording file", file=sys.stderr)
        return 2
    width, height = (int(v) for v in args.size.split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    viewer, url = start_viewer(args.rrd)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.route(re.compile(r"^(?!https?://127\.0\.0\.1[:/]).*"), lambda route: route.abort())
            page.goto(url)
            # settled: two screenshots 5 s apart are the same (the viewer has loaded and drawn)
            deadline, last = time.monotonic() + args.timeout, b""
            while time.monotonic() < deadline:
                page.wait_for_timeout(5000)
                shot = page.screenshot()
                if shot == last:
                    break
                last = shot
            else:
                print(f"warning: the viewer was still changing after {args.timeout:g} s", file=sys.stderr)
            full = args.out / "recording.png"
            full.write_bytes(last)
            browser.close()
    finally:
        stop_viewer(viewer)
    crop(full, args.out)
    print(f"screenshots in {args.out}")
    return 0


def crop(full: Path, out: Path) -> None:
    """The world model view and the effort signal, cut out of the whole layout (the blueprint's
    columns: camera over effort, world model over legend, 3D scene over log and plan)."""
    from PIL import Image

    img = Image.open(full)
    w, h = img.size
    # where the views are in the viewer's default layout (its panels left, right and below), as
    # fractions of the page: measured on a 1920x1080 screenshot
    img.crop((int(0.351 * w), int(0.037 * h), int(0.597 * w), int(0.767 * h))).save(out / "world_model.png")
    img.crop((int(0.104 * w), int(0.405 * h), int(0.351 * w), int(0.767 * h))).save(out / "effort.png")


if __name__ == "__main__":
    raise SystemExit(main())
