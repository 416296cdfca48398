"""PNG screenshots of a standalone scene page in headless Chromium (docs figures, tests).

Chromium runs with a fresh profile and without any network service of its own
(``--disable-background-networking`` etc.); the page is a local file with everything inlined.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from cdpr_pin.exceptions import CdprError

WIDTH, HEIGHT = 1024, 768  # the size camera.fit assumes (4:3)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
)


class ChromiumNotFound(CdprError):
    """No ``chromium`` (or ``chromium-browser``) on PATH (Debian: apt-get install chromium)."""


def chromium_path() -> str | None:
    """Path of the Chromium executable, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(
    html_path: str | Path, png_path: str | Path, width: int = WIDTH, height: int = HEIGHT
) -> Path:
    """Render ``html_path`` at ``width`` x ``height`` pixels into ``png_path``."""
    chromium = chromium_path()
    if chromium is None:
        raise ChromiumNotFound("chromium not found on PATH (apt-get install chromium)")
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    with tempfile.TemporaryDirectory(prefix="cdpr-chromium-") as profile:
        cmd = [
            chromium,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--screenshot={png_path}",
            f"--window-size={width},{height}",
            "--virtual-time-budget=5000",
            html_path.as_uri(),
        ]
        done = subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    if done.returncode != 0 or not png_path.is_file():
        tail = done.stderr.decode("utf-8", "replace").strip().splitlines()[-3:]
        raise CdprError(f"chromium failed on {html_path}: {' / '.join(tail)}")
    return png_path
