"""Check an HTML report in a real headless browser: does every image load and decode?

A report's figures are PNG files embedded as base64 data (:mod:`analysis.reports.document`); a
parser
can check that the data decodes, but only a browser says whether the page *shows* them.
:func:`check_in_browser` opens the page in headless Chromium and reports, for every ``<img>``,
whether it loaded and decoded (``complete`` and ``naturalWidth > 0``: data that is not an
image, or a file that cannot be fetched, has no natural size), with its natural and displayed
sizes, and counts the ``<figure>`` elements; it can also save a screenshot of the page. A PNG
whose header is intact but whose pixel data is truncated or damaged still counts as loaded:
Chromium shows what it can decode of it (even ``HTMLImageElement.decode()`` succeeds), so
checking the bytes themselves is the report's tests' job.

How: the page is copied to a temporary file with a small script appended (and a ``<base>``
pointing at the page's own directory, so that relative links resolve as they would from the
original); on the window's ``load`` event (when every image has loaded or failed) the script
writes its verdict, as JSON, into an element, which Chromium's ``--dump-dom`` prints. (The
script does it synchronously, in the event's handler: the DOM is dumped right after the
event, and an asynchronous check, ``decode()`` say, may come too late.) The screenshot is a
second launch, of the original page, with the window as wide as asked and as tall as the page
measured in the first (at most :data:`MAX_SCREENSHOT_HEIGHT` pixels). Every launch has a
fresh profile directory, no network services and a time limit: a browser that does not answer
in time is killed with all its processes and :class:`BrowserError` says so, so a check never
hangs.

The browser is ``$NATURE_GAME_CHROMIUM`` when set, else the first of ``chromium``,
``chromium-browser``, ``google-chrome`` on ``PATH`` (:func:`find_browser`); without one,
:class:`BrowserNotFound` says how to install it (``apt-get install chromium`` on Debian).

From the command line, ``python -m analysis.reports.browser REPORT.html [--screenshot PNG]`` prints
the verdict and exits with 0 when every image shows, 1 when an image is broken or the page has
none, and 2 when the page or the browser is missing or the browser fails.

Example:
    >>> check = check_in_browser("results/report.html", screenshot="report.png")  # doctest: +SKIP
    >>> check.ok, len(check.images), check.figures, check.broken  # doctest: +SKIP
    (True, 8, 8, [])
"""

from __future__ import annotations

import argparse
import contextlib
import html
import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

from nature_game.base.checks import is_integer, is_positive

__all__ = [
    "BROWSER_NAMES",
    "BROWSER_VARIABLE",
    "MAX_SCREENSHOT_HEIGHT",
    "BrowserCheck",
    "BrowserError",
    "BrowserNotFound",
    "ImageCheck",
    "check_in_browser",
    "find_browser",
    "main",
]

#: The environment variable that names the browser to use (a path or a command on ``PATH``).
BROWSER_VARIABLE = "NATURE_GAME_CHROMIUM"
#: The commands looked for on ``PATH``, in order, when :data:`BROWSER_VARIABLE` is not set.
BROWSER_NAMES = ("chromium", "chromium-browser", "google-chrome")
#: The tallest screenshot taken, in pixels; a taller page is cut at this height.
MAX_SCREENSHOT_HEIGHT = 16000
#: Chromium's flags for an unattended run on a closed network: without the background
#: networking ones, Chromium waits for services it cannot reach.
_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)
#: How long (virtual time, in milliseconds) the page may take to load before the DOM is dumped.
_VIRTUAL_TIME_BUDGET = 10000
#: The window height of the first launch, which measures the page.
_PROBE_HEIGHT = 1000
_PROBE = """
<script>
window.addEventListener("load", () => {
  const checks = Array.from(document.images, (image) => ({
    alt: image.alt, source: (image.getAttribute("src") || "").slice(0, 60),
    complete: image.complete, natural: [image.naturalWidth, image.naturalHeight],
    shown: [image.width, image.height],
  }));
  const root = document.documentElement;
  const verdict = {
    images: checks, figures: document.querySelectorAll("figure").length,
    width: root.clientWidth, height: Math.max(root.scrollHeight, document.body.scrollHeight),
  };
  const out = document.createElement("pre");
  out.id = "ID";
  out.textContent = JSON.stringify(verdict)
    .replace(/&/g, "\\\\u0026").replace(/</g, "\\\\u003c").replace(/>/g, "\\\\u003e");
  document.body.appendChild(out);
});
</script>
"""


class BrowserError(RuntimeError):
    """The browser failed: it exited with an error, timed out, or the page gave no verdict."""


class BrowserNotFound(BrowserError):
    """No browser to check a page with; the message says how to install one."""


@dataclass(frozen=True)
class ImageCheck:
    """One ``<img>`` of a page, as the browser saw it.

    Attributes:
        alt: its alt text.
        source: the start of its ``src`` attribute (at most 60 characters).
        loaded: whether the browser loaded and decoded it: ``complete`` and a natural width
            above 0.
        natural: its size in the image file, ``(width, height)`` in pixels; ``(0, 0)`` when
            broken.
        shown: its size on the page, ``(width, height)`` in CSS pixels.
    """

    alt: str
    source: str
    loaded: bool
    natural: tuple[int, int]
    shown: tuple[int, int]


@dataclass(frozen=True)
class BrowserCheck:
    """What the browser found on a page.

    Attributes:
        page: the page checked.
        browser: the browser that checked it.
        images: every ``<img>`` of the page, in document order.
        figures: the number of ``<figure>`` elements.
        width: the page's layout width, in CSS pixels (the window's, less any scroll bar).
        height: the page's full height at that width, in CSS pixels.
        screenshot: the screenshot saved, or ``None``.
    """

    page: Path
    browser: str
    images: tuple[ImageCheck, ...]
    figures: int
    width: int
    height: int
    screenshot: Path | None = None

    @property
    def broken(self) -> list[str]:
        """The alt texts (or, without one, the sources) of the images that did not load."""
        return [image.alt or image.source for image in self.images if not image.loaded]

    @property
    def ok(self) -> bool:
        """Whether the page has at least one image and every image loaded."""
        return bool(self.images) and not self.broken

    def summary(self) -> str:
        """The verdict in a few lines: the counts, then one line per image."""
        loaded = sum(image.loaded for image in self.images)
        lines = [
            f"{self.page}: {len(self.images)} image(s), {loaded} loaded, "
            f"{len(self.images) - loaded} broken; {self.figures} <figure> element(s); "
            f"page {self.width} x {self.height} px",
        ]
        for image in self.images:
            state = "ok    " if image.loaded else "BROKEN"
            natural, shown = "x".join(map(str, image.natural)), "x".join(map(str, image.shown))
            lines.append(f"  {state} {image.alt or image.source!r}: {natural} (shown {shown})")
        if self.screenshot is not None:
            lines.append(f"screenshot: {self.screenshot}")
        if not self.images:
            lines.append("the page has no image")
        return "\n".join(lines)


def find_browser() -> str:
    """The browser to check pages with: ``$NATURE_GAME_CHROMIUM``, else one on ``PATH``.

    Returns:
        The browser's path.

    Raises:
        BrowserNotFound: when ``$NATURE_GAME_CHROMIUM`` names no executable, or it is not set
            and none of :data:`BROWSER_NAMES` is on ``PATH``.
    """
    named = os.environ.get(BROWSER_VARIABLE)
    if named:
        found = shutil.which(named)
        if found is None:
            raise BrowserNotFound(
                f"${BROWSER_VARIABLE} is {named!r}, which is not an executable file or a "
                "command on PATH"
            )
        return found
    for name in BROWSER_NAMES:
        found = shutil.which(name)
        if found is not None:
            return found
    raise BrowserNotFound(
        f"no browser to check the page with: none of {', '.join(BROWSER_NAMES)} is on PATH "
        f"and ${BROWSER_VARIABLE} is not set; install Debian's Chromium with "
        "`apt-get install chromium` (as root), or set "
        f"${BROWSER_VARIABLE} to a Chromium or Chrome executable"
    )


def _run(browser: str, arguments: Sequence[str], timeout: float, what: str) -> str:
    """Run the browser once, with a fresh profile; its standard output, or BrowserError."""
    with tempfile.TemporaryDirectory(
        prefix="nature-game-browser-", ignore_cleanup_errors=True
    ) as profile:
        command = [browser, *_FLAGS, f"--user-data-dir={profile}", *arguments]
        process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,  # its own process group: a timeout ends all of it
        )
        try:
            out, err = process.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            _end(process)
            raise BrowserError(
                f"{browser} did not finish {what} within {timeout:g} s; it was stopped"
            ) from None
        except BaseException:
            _end(process)
            raise
    if process.returncode != 0:
        tail = "\n".join(err.decode("utf-8", "replace").strip().splitlines()[-5:])
        raise BrowserError(
            f"{browser} failed {what} (exit status {process.returncode}); its last messages:\n"
            f"{tail}"
        )
    return out.decode("utf-8", "replace")


def _end(process: subprocess.Popen[bytes]) -> None:
    """Kill the browser's process group (the browser and every process it started)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    process.communicate()


def _probe_copy(page: Path, directory: Path, marker: str) -> Path:
    """A copy of the page that reports its images into ``<pre id=marker>`` once loaded.

    The page is copied as bytes, whatever its encoding; a ``<base>`` (unless it has one) makes
    its relative links point where they point from the original.
    """
    data = page.read_bytes()
    if not re.search(rb"<base[\s>]", data, re.IGNORECASE):
        base = f'<base href="{html.escape(page.parent.as_uri() + "/", quote=True)}">'
        at = 0  # after <head>, else <html>, else the doctype: a <base> first would end it
        for tag in (rb"<head(?:\s[^>]*)?>", rb"<html(?:\s[^>]*)?>", rb"<!doctype[^>]*>"):
            found = re.search(tag, data, re.IGNORECASE)
            if found:
                at = found.end()
                break
        data = data[:at] + base.encode("ascii") + data[at:]
    copy = directory / page.name
    copy.write_bytes(data + _PROBE.replace('"ID"', f'"{marker}"').encode("ascii"))
    return copy


def _verdict(dom: str, marker: str, page: Path) -> dict:
    found = re.search(rf'<pre id="{marker}">([^<]*)</pre>', dom)
    if found is None:
        raise BrowserError(
            f"{page}: the browser gave no verdict: the page did not finish loading within "
            f"{_VIRTUAL_TIME_BUDGET / 1000:g} s of virtual time, or a policy of the page "
            "stopped the check's script"
        )
    try:
        return json.loads(html.unescape(found.group(1)))
    except json.JSONDecodeError as err:
        raise BrowserError(f"{page}: the check's verdict is not valid JSON ({err})") from err


def _image(entry: dict) -> ImageCheck:
    natural = (int(entry["natural"][0]), int(entry["natural"][1]))
    return ImageCheck(
        alt=str(entry["alt"]),
        source=str(entry["source"])[:60],
        loaded=bool(entry["complete"]) and natural[0] > 0,
        natural=natural,
        shown=(int(entry["shown"][0]), int(entry["shown"][1])),
    )


def check_in_browser(
    html_path: str | PathLike[str],
    *,
    screenshot: str | PathLike[str] | None = None,
    width: int = 1200,
    height: int | None = None,
    timeout: float = 60,
) -> BrowserCheck:
    """Open a page in headless Chromium and report whether each of its images shows.

    Args:
        html_path: the page (a local HTML file).
        screenshot: where to save a PNG screenshot of the page, or ``None`` for none.
        width: the browser window's width, in pixels: the page's layout width and the
            screenshot's width.
        height: the screenshot's height in pixels; ``None`` for the whole page (at most
            :data:`MAX_SCREENSHOT_HEIGHT`).
        timeout: the longest each browser launch may take, in seconds (one launch for the
            check, a second for the screenshot).

    Returns:
        What the browser found (see :class:`BrowserCheck`); ``ok`` says whether the page has
        images and every one loaded.

    Raises:
        FileNotFoundError: when the page does not exist.
        ValueError: for a width, height or timeout that is not positive, or a screenshot path
            in a directory that does not exist.
        BrowserNotFound: when there is no browser (see :func:`find_browser`).
        BrowserError: when the browser fails or times out, or the page gives no verdict.
    """
    page = Path(html_path).resolve()
    if not page.is_file():
        raise FileNotFoundError(f"{html_path}: no such page to check")
    for name, value in (("width", width), ("height", height)):
        if value is not None and not is_integer(value):
            raise ValueError(f"{name} should be a whole number of pixels, not {value!r}")
        if value is not None and value <= 0:
            raise ValueError(f"{name} should be a positive number of pixels, not {value}")
    if not is_positive(timeout):
        raise ValueError(f"timeout should be a positive number of seconds, not {timeout!r}")
    target = None if screenshot is None else Path(screenshot).resolve()
    if target is not None and not target.parent.is_dir():
        raise ValueError(f"screenshot {screenshot}: the directory {target.parent} does not exist")
    browser = find_browser()
    marker = f"nature-game-verdict-{secrets.token_hex(8)}"
    with tempfile.TemporaryDirectory(prefix="nature-game-page-") as directory:
        probe = _probe_copy(page, Path(directory), marker)
        dom = _run(
            browser,
            [
                f"--window-size={width},{_PROBE_HEIGHT}",
                f"--virtual-time-budget={_VIRTUAL_TIME_BUDGET}",
                "--dump-dom",
                probe.as_uri(),
            ],
            timeout,
            f"checking {page}",
        )
    verdict = _verdict(dom, marker, page)
    page_height = max(1, int(verdict["height"]))
    if target is not None:
        shot = min(height or page_height, MAX_SCREENSHOT_HEIGHT)
        target.unlink(missing_ok=True)
        _run(
            browser,
            [
                f"--window-size={width},{shot}",
                f"--virtual-time-budget={_VIRTUAL_TIME_BUDGET}",
                f"--screenshot={target}",
                page.as_uri(),
            ],
            timeout,
            f"taking a screenshot of {page}",
        )
        if not target.is_file():
            raise BrowserError(f"{browser} wrote no screenshot to {target}")
    return BrowserCheck(
        page=page,
        browser=browser,
        images=tuple(_image(entry) for entry in verdict["images"]),
        figures=int(verdict["figures"]),
        width=int(verdict["width"]),
        height=page_height,
        screenshot=target,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m analysis.reports.browser REPORT.html [--screenshot PNG]``: check a page.

    Args:
        argv: the arguments (without the program's name); ``None`` for ``sys.argv[1:]``.

    Returns:
        0 when every image of the page shows, 1 when one is broken or there is none, 2 when
        the page or the browser is missing or the browser fails.
    """
    parser = argparse.ArgumentParser(
        prog="python -m analysis.reports.browser",
        description="Open an HTML report in headless Chromium and check that every image "
        "loads and decodes.",
    )
    parser.add_argument("page", type=Path, help="the HTML page to check")
    parser.add_argument("--screenshot", type=Path, help="save a PNG screenshot of the page here")
    parser.add_argument("--width", type=int, default=1200, help="window width, px (1200)")
    parser.add_argument(
        "--height", type=int, help="screenshot height, px (default: the whole page)"
    )
    parser.add_argument("--timeout", type=float, default=60, help="seconds per browser launch (60)")
    options = parser.parse_args(argv)
    try:
        check = check_in_browser(
            options.page,
            screenshot=options.screenshot,
            width=options.width,
            height=options.height,
            timeout=options.timeout,
        )
    except (OSError, ValueError, BrowserError) as err:
        print(f"python -m analysis.reports.browser: {err}", file=sys.stderr)
        return 2
    print(check.summary())
    return 0 if check.ok else 1


if __name__ == "__main__":
    sys.exit(main())
