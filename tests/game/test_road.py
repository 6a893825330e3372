"""Roads: the text format of docs/game.md, its errors, regions and navigability."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import roads

from nature_game import ParameterError, Road, RoadFormatError

R4_TEXT = """\
###..
###..
.###.
..###
..###
"""


def test_last_line_is_row_zero_and_symbols_decode():
    road = Road.from_text(R4_TEXT)
    assert (road.length, road.lanes, road.n_regions) == (5, 5, 1)
    # row 0 is the last line, "..###": lanes 2-4 paved
    np.testing.assert_array_equal(road.navigability[0], [0, 0, 1, 1, 1])
    np.testing.assert_array_equal(road.navigability[4], [1, 1, 1, 0, 0])
    assert road.paved.dtype == bool
    np.testing.assert_array_equal(road.paved[2], [False, True, True, True, False])


def test_digits_are_ninths_and_paved_from_one_half():
    road = Road.from_text("0459\n", region_length=1)
    np.testing.assert_allclose(road.navigability[0], [0, 4 / 9, 5 / 9, 1])
    # 4/9 < 0.5 <= 5/9
    np.testing.assert_array_equal(road.paved[0], [False, False, True, True])


def test_blank_lines_and_comments_are_ignored():
    text = "; a comment\n\n###..\n   \n; another\n" + R4_TEXT.split("\n", 1)[1]
    assert Road.from_text(text) == Road.from_text(R4_TEXT)


def test_to_text_round_trip_of_the_drawing():
    assert Road.from_text(R4_TEXT).to_text() == R4_TEXT


@given(roads())
def test_property_round_trip(road):
    again = Road.from_text(road.to_text(), road.region_length)
    assert again == road
    assert hash(again) == hash(road)
    np.testing.assert_array_equal(again.navigability, road.navigability)


def test_navigability_is_read_only():
    road = Road.from_text(R4_TEXT)
    with pytest.raises(ValueError, match="read-only"):
        road.navigability[0, 0] = 1.0


def test_equality_ignores_the_name_but_not_cells_or_regions():
    a = Road.from_text(R4_TEXT, name="R4")
    assert a == Road.from_text(R4_TEXT)
    assert a != Road.from_text(R4_TEXT.replace("###..", "####.", 1))
    assert a != Road.from_text(R4_TEXT, region_length=1)


def test_regions():
    road = Road.from_text("#####\n" * 5 + ".....\n" * 5)  # region 1 (top) paved
    assert road.n_regions == 2
    assert road.region_of(0) == 0 and road.region_of(4) == 0 and road.region_of(5) == 1
    assert not road.region(0).paved.any()
    assert road.region(1).paved.all()
    assert Road.concatenate(road.regions()) == road
    with pytest.raises(IndexError, match="region 2"):
        road.region(2)
    with pytest.raises(IndexError, match="row 10"):
        road.region_of(10)


def test_concatenate_needs_matching_lanes():
    with pytest.raises(ParameterError, match="share lanes"):
        Road.concatenate([Road.from_text("#####\n" * 5), Road.from_text("###\n" * 5)])


def test_pickle_round_trip():
    road = Road.from_text(R4_TEXT, name="R4")
    again = pickle.loads(pickle.dumps(road))
    assert again == road and again.name == "R4"


@pytest.mark.parametrize(
    ("text", "region_length", "line", "column", "words"),
    [
        # an unknown character, a space, a tab
        ("#####\n##x##\n", 1, 2, 3, "unexpected character 'x'"),
        ("#####\n## ##\n", 1, 2, 3, "a space"),
        ("#####\n\t####\n", 1, 2, 1, "a tab"),
        # ragged lines: the shorter or the longer line is named
        ("#####\n####\n", 1, 2, 5, "has 4 lanes but line 1 has 5"),
        ("; c\n###\n#####\n", 1, 3, 4, "has 5 lanes but line 2 has 3"),
        # an empty road
        ("", 5, 1, 1, "no rows"),
        ("; only a comment\n\n", 5, 1, 1, "no rows"),
        # a length that is not a multiple of region_length: the short farthest region
        ("#####\n" * 7, 5, 1, 1, "7 rows, not a multiple of region_length 5"),
        ("; head\n" + "#####\n" * 6, 5, 2, 1, "farthest region has only 1 of 5 rows (lines 2-2)"),
    ],
)
def test_malformed_roads_are_refused_with_line_and_column(text, region_length, line, column, words):
    with pytest.raises(RoadFormatError) as caught:
        Road.from_text(text, region_length, source="bad.road")
    err = caught.value
    assert (err.line, err.column) == (line, column)
    assert words in str(err)
    assert str(err).startswith(f"bad.road, line {line}, column {column}: ")


def test_file_errors_name_the_file(tmp_path):
    path = tmp_path / "broken.road"
    path.write_text("#####\n##?##\n#####\n#####\n#####\n")
    with pytest.raises(
        RoadFormatError, match=r"broken\.road, line 2, column 3: unexpected character '\?'"
    ):
        Road.from_file(path)


def test_a_file_that_is_not_text_is_refused(tmp_path):
    path = tmp_path / "binary.road"
    path.write_bytes(b"#####\n\xff\xfe###\n")
    with pytest.raises(
        RoadFormatError, match=r"binary\.road, line 2, column 1: the file is not UTF-8"
    ):
        Road.from_file(path)


def test_road_from_file_is_named_after_it(tmp_path):
    path = tmp_path / "mine.road"
    path.write_text(R4_TEXT)
    road = Road.from_file(path)
    assert road.name == "mine" and road == Road.from_text(R4_TEXT)


@pytest.mark.parametrize(
    ("grid", "region_length", "words"),
    [
        ([[0.5, 1.5]], 1, r"lie in \[0, 1\]"),
        ([[np.nan, 1.0]], 1, r"lie in \[0, 1\]"),
        ([], 1, "non-empty 2-D"),
        ([1.0, 0.0], 1, "non-empty 2-D"),
        ([[1.0]] * 3, 2, "cannot be cut into regions of 2"),
        ([[1.0]], 0, "at least 1"),
        ([[1.0]], 1.5, "must be an integer"),
    ],
)
def test_bad_grids_are_refused(grid, region_length, words):
    with pytest.raises(ParameterError, match=words):
        Road(grid, region_length)


def test_to_text_refuses_values_it_cannot_write():
    road = Road([[0.3, 1.0]], 1)
    with pytest.raises(ParameterError, match=r"cell \(row 0, lane 0\) has navigability 0.3"):
        road.to_text()


@given(st.integers(1, 6), st.integers(1, 4))
def test_property_region_of_every_row(region_length, regions):
    road = Road(np.ones((region_length * regions, 3)), region_length)
    for row in range(road.length):
        assert road.region_of(row) == row // region_length
        start = road.region_of(row) * region_length
        assert start <= row < start + region_length
