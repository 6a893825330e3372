"""Fixtures of the report tests."""

from __future__ import annotations

import struct
import zlib

import pytest

from analysis.reports import document


def _placeholder_png() -> bytes:
    """A valid PNG of one grey pixel (the format's chunks written out: no drawing)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)  # 1 x 1, 8-bit greyscale
    pixels = zlib.compress(b"\x00\x80")  # the row's filter byte, then the pixel
    return (
        document.PNG_SIGNATURE
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", pixels)
        + chunk(b"IEND", b"")
    )


@pytest.fixture
def figures_not_drawn(monkeypatch) -> list[str]:
    """The reproduce report's figures left undrawn: a placeholder PNG in each one's place.

    For tests of the report's text, tables and figure count: drawing its eight figures is
    most of a report's time. The figures themselves are drawn, and checked, by the tests
    that do not use this. Yields the names of the figures the report would have drawn.
    """
    names: list[str] = []
    png = _placeholder_png()

    def placeholder(_: None, pending: document.PendingFigure) -> document.Figure:
        names.append(pending.name)
        return document.Figure(pending.name, png, pending.caption)

    monkeypatch.setattr(document, "_draw_one", placeholder)
    return names
