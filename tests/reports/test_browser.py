"""A report checked in a real headless browser (analysis.reports.browser).

The tests that need Chromium skip when there is none, unless ``NATURE_GAME_REQUIRE_BROWSER=1``
(as CI sets it once it has installed Chromium), when they fail instead. The tests of the
errors (no browser, a browser that hangs or fails) use small shell scripts as the browser.
"""

from __future__ import annotations

import io
import os
import re
import stat
import time
from pathlib import Path

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pytest
from test_report import write_tables
from test_tournament_report import FIGURE_KINDS as TOURNAMENT_FIGURES
from test_tournament_report import road_tournament

from analysis.reports.browser import (
    BROWSER_VARIABLE,
    BrowserCheck,
    BrowserError,
    BrowserNotFound,
    ImageCheck,
    check_in_browser,
    find_browser,
    main,
)
from analysis.reports.document import PNG_SIGNATURE
from analysis.reports.reproduce import write_report

WIDTH = 900
#: The figures of a full report from write_tables (see test_report.FIGURES).
FIGURES = 8


@pytest.fixture(scope="module")
def chromium() -> str:
    try:
        return find_browser()
    except BrowserNotFound as err:
        if os.environ.get("NATURE_GAME_REQUIRE_BROWSER") == "1":
            pytest.fail(f"NATURE_GAME_REQUIRE_BROWSER=1, but {err}")
        pytest.skip(str(err))


@pytest.fixture(scope="module")
def report_page(tmp_path_factory) -> Path:
    plt.close("all")
    return write_report(write_tables(tmp_path_factory.mktemp("run") / "results"))


@pytest.fixture(scope="module")
def checked(chromium, report_page, tmp_path_factory) -> BrowserCheck:
    shot = tmp_path_factory.mktemp("shot") / "report.png"
    return check_in_browser(report_page, screenshot=shot, width=WIDTH)


def broken_copy(page: Path, directory: Path, which: int) -> Path:
    """The page with the base64 data of its image number ``which`` (from 0) made invalid."""
    parts = page.read_text(encoding="utf-8").split("data:image/png;base64,")
    assert len(parts) > which + 1
    parts[which + 1] = "!!not-base64!!" + parts[which + 1]
    copy = directory / "broken.html"
    copy.write_text("data:image/png;base64,".join(parts), encoding="utf-8")
    return copy


def alts(page: Path) -> list[str]:
    return re.findall(r'<img [^>]*alt="([^"]*)"', page.read_text(encoding="utf-8"))


# --- in the browser ---------------------------------------------------------------------------


def assert_every_image_shows(checked: BrowserCheck, page: Path, figures: int) -> None:
    assert checked.page == page.resolve()
    assert len(checked.images) == checked.figures == figures
    assert checked.broken == [] and checked.ok
    assert [image.alt for image in checked.images] == alts(page)
    for image in checked.images:
        assert image.loaded and image.source.startswith("data:image/png;base64,")
        assert min(image.natural) >= 100, image
        # shown no wider than the page, and in the image's own proportions
        assert 0 < image.shown[0] <= WIDTH
        ratio = image.natural[0] / image.natural[1]
        assert image.shown[0] / image.shown[1] == pytest.approx(ratio, rel=0.02)
    assert checked.width == WIDTH


def test_every_figure_of_a_report_renders(checked, report_page):
    assert_every_image_shows(checked, report_page, FIGURES)
    assert checked.height > 3000  # eight figures and nine tables


@pytest.fixture(scope="module")
def tournament_page(tmp_path_factory) -> Path:
    plt.close("all")
    return write_report(road_tournament(tmp_path_factory.mktemp("tournament")))


def test_every_figure_of_a_tournament_report_renders(chromium, tournament_page):
    checked = check_in_browser(tournament_page, width=WIDTH)
    assert_every_image_shows(checked, tournament_page, 8)
    assert alts(tournament_page) == [f"{kind}_R3" for kind in ("leaderboard", *TOURNAMENT_FIGURES)]
    assert checked.height > 3000  # eight figures and four tables


def test_the_screenshot_is_a_png_of_the_page(checked):
    data = checked.screenshot.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    image = matplotlib.image.imread(io.BytesIO(data), format="png")
    assert image.shape[1] == WIDTH
    assert image.shape[0] == checked.height  # the whole page, as tall as measured
    colours = np.round(image[..., :3].reshape(-1, 3) * 255).astype(np.int64)
    assert len(np.unique(colours @ np.array([1, 256, 65536]))) > 50, "hardly any colours"


def test_a_broken_image_is_reported(chromium, report_page, tmp_path):
    page = broken_copy(report_page, tmp_path, which=1)
    check = check_in_browser(page)
    assert len(check.images) == check.figures == FIGURES
    assert check.broken == [alts(report_page)[1]] and not check.ok
    broken = check.images[1]
    assert not broken.loaded and broken.natural == (0, 0)
    assert all(image.loaded for k, image in enumerate(check.images) if k != 1)


def test_relative_images_load_from_the_pages_directory(chromium, report_page, tmp_path):
    figures = report_page.parent / "figures"
    png = next(iter(sorted(figures.glob("*.png"))))
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "one.png").write_bytes(png.read_bytes())
    page = tmp_path / "page.html"
    page.write_text(
        "<!DOCTYPE html><html><head><title>t</title></head><body>"
        '<figure><img src="figures/one.png" alt="one"></figure>'
        '<img src="figures/missing.png" alt="missing"></body></html>',
        encoding="utf-8",
    )
    check = check_in_browser(page)
    expected = matplotlib.image.imread(png).shape[:2][::-1]
    assert [(image.alt, image.loaded) for image in check.images] == [
        ("one", True),
        ("missing", False),
    ]
    assert check.images[0].natural == expected
    assert check.figures == 1 and check.broken == ["missing"]


def test_the_command_line_passes_a_good_report(chromium, report_page, tmp_path, capsys):
    shot = tmp_path / "top.png"
    arguments = [str(report_page), "--screenshot", str(shot), "--width", "640", "--height", "480"]
    assert main(arguments) == 0
    out = capsys.readouterr().out
    assert f"{FIGURES} image(s), {FIGURES} loaded, 0 broken; {FIGURES} <figure>" in out
    assert f"screenshot: {shot}" in out
    image = matplotlib.image.imread(shot)
    assert image.shape[:2] == (480, 640)


def test_the_command_line_fails_a_broken_report(chromium, report_page, tmp_path, capsys):
    assert main([str(broken_copy(report_page, tmp_path, which=0))]) == 1
    out = capsys.readouterr().out
    assert "1 broken" in out and f"BROKEN '{alts(report_page)[0]}'" in out


def test_the_command_line_fails_a_page_without_images(chromium, tmp_path, capsys):
    page = tmp_path / "empty.html"
    page.write_text("<!DOCTYPE html><title>t</title><p>no figures</p>", encoding="utf-8")
    assert main([str(page)]) == 1
    assert "the page has no image" in capsys.readouterr().out


# --- the errors, without a browser --------------------------------------------------------------


def fake_browser(directory: Path, script: str) -> Path:
    path = directory / "fake-chromium"
    path.write_text("#!/bin/sh\n" + script, encoding="utf-8")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


@pytest.fixture
def page(tmp_path) -> Path:
    path = tmp_path / "page.html"
    path.write_text("<!DOCTYPE html><title>t</title><img src='x.png' alt='x'>", encoding="utf-8")
    return path


def test_no_browser_is_a_clear_error(page, tmp_path, monkeypatch):
    monkeypatch.delenv(BROWSER_VARIABLE, raising=False)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(BrowserNotFound, match=r"none of chromium, .*`apt-get install chromium`"):
        find_browser()
    with pytest.raises(BrowserNotFound):
        check_in_browser(page)


def test_a_named_browser_that_does_not_exist(page, tmp_path, monkeypatch):
    monkeypatch.setenv(BROWSER_VARIABLE, str(tmp_path / "no-such-chromium"))
    with pytest.raises(BrowserNotFound, match=rf"\${BROWSER_VARIABLE} is .*no-such-chromium"):
        check_in_browser(page)


def test_a_browser_that_hangs_is_stopped_with_its_processes(page, tmp_path, monkeypatch):
    child = tmp_path / "child.pid"
    browser = fake_browser(tmp_path, f"sleep 60 &\necho $! > {child}\nwait\n")
    monkeypatch.setenv(BROWSER_VARIABLE, str(browser))
    start = time.monotonic()
    with pytest.raises(BrowserError, match=r"did not finish checking .*page\.html within 1 s"):
        check_in_browser(page, timeout=1)
    assert time.monotonic() - start < 10
    pid = int(child.read_text())
    for _ in range(50):  # the orphaned child is killed, then reaped by init
        status = Path(f"/proc/{pid}/stat")
        if not status.exists() or status.read_text().split(")")[-1].split()[0] == "Z":
            break
        time.sleep(0.1)
    else:
        pytest.fail(f"the browser's child process {pid} is still running")


def test_a_browser_that_fails_shows_its_messages(page, tmp_path, monkeypatch):
    browser = fake_browser(tmp_path, "echo 'no display: giving up' >&2\nexit 3\n")
    monkeypatch.setenv(BROWSER_VARIABLE, str(browser))
    with pytest.raises(BrowserError, match=r"exit status 3\)[^\n]*\nno display: giving up"):
        check_in_browser(page)


def test_a_page_that_gives_no_verdict(page, tmp_path, monkeypatch):
    browser = fake_browser(tmp_path, "echo '<html><body></body></html>'\n")
    monkeypatch.setenv(BROWSER_VARIABLE, str(browser))
    with pytest.raises(BrowserError, match=r"page\.html: the browser gave no verdict"):
        check_in_browser(page)


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ({"width": 0}, ValueError, "width should be a positive number of pixels, not 0"),
        ({"height": -5}, ValueError, "height should be a positive number of pixels"),
        ({"width": 12.5}, ValueError, "width should be a whole number of pixels"),
        ({"timeout": 0}, ValueError, "timeout should be a positive number of seconds"),
        ({"screenshot": "/no/such/dir/shot.png"}, ValueError, r"/no/such/dir does not exist"),
    ],
)
def test_bad_arguments_are_refused_before_the_browser_starts(page, options, error, message):
    with pytest.raises(error, match=message):
        check_in_browser(page, **options)


def test_a_missing_page(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match=r"nowhere\.html: no such page to check"):
        check_in_browser(tmp_path / "nowhere.html")
    assert main([str(tmp_path / "nowhere.html")]) == 2
    assert "no such page to check" in capsys.readouterr().err


def test_the_verdict_needs_an_image_and_none_broken():
    def image(alt, loaded):
        return ImageCheck(alt, "data:", loaded, (10, 10) if loaded else (0, 0), (10, 10))

    def verdict(*images):
        return BrowserCheck(Path("p.html"), "chromium", images, len(images), 800, 600)

    assert not verdict().ok and verdict().broken == []
    assert verdict(image("a", True)).ok
    both = verdict(image("a", True), image("", False))
    assert not both.ok and both.broken == ["data:"]  # no alt text: its source
    assert "1 broken" in both.summary() and "BROKEN 'data:'" in both.summary()
