"""The built-in roads against docs/game.md's drawings, and reading user road files."""

from __future__ import annotations

import pytest

import scenarios
from nature_game import ParameterError, Road, RoadFormatError, UnknownNameError

# docs/game.md's drawings ("The roads of the paper"), copied as the oracle: top line = farthest row, last line = row 0.
DRAWN_TEMPLATES = """
R1 broad      R2 full       R3 split      R4 left       R5 right      R6 narrow     R7 n.left     R8 n.right
.###.         #####         .#.#.         ###..         ..###         ..#..         #....         ....#
.###.         #####         .#.#.         ###..         ..###         ..#..         .#...         ...#.
.###.         #####         .#.#.         .###.         .###.         ..#..         ..#..         ..#..
.###.         #####         .#.#.         ..###         ###..         ..#..         ...#.         .#...
.###.         #####         .#.#.         ..###         ###..         ..#..         ....#         #....

NARROW        WIDEN         CORNERS       LEFT2         RIGHT2        OFFSPLIT      MEANDER_L     MEANDER_R
..#..         #####         .###.         ##...         ...##         #.#..         ##...         ...##
.###.         #####         #####         ##...         ...##         #.#..         .##..         ..##.
.###.         .###.         #####         ##...         ...##         #.#..         ..##.         .##..
#####         .###.         #####         ##...         ...##         #.#..         ...##         ##...
#####         ..#..         .###.         ##...         ...##         #.#..         ...##         ##...
"""

DRAWN_COMPOSITES = {
    "fig4": ["NARROW", "CORNERS", "NARROW"],
    "fig5": ["MEANDER_L", "MEANDER_R", "MEANDER_L", "MEANDER_R"],
    "a": ["R1", "NARROW"],
    "b": ["R3", "R2"],
    "c": ["WIDEN", "CORNERS"],
    "d": ["R4", "R5"],
    "e": ["LEFT2", "R7"],
    "f": ["CORNERS", "R3", "NARROW"],
    "g": ["R5", "R6", "R4"],
    "h": ["WIDEN", "OFFSPLIT", "R8"],
    "i": ["R2", "MEANDER_L", "R1"],
    "j": ["R4", "R5", "NARROW", "WIDEN", "R3", "CORNERS"],
    "k": ["R1", "R7", "RIGHT2", "R5", "R4", "NARROW", "R6", "WIDEN", "R3"],
}


def _spec_templates() -> dict[str, str]:
    blocks = [b for b in DRAWN_TEMPLATES.strip().split("\n\n")]
    drawings: dict[str, str] = {}
    for block in blocks:
        header, *rows = block.splitlines()
        names = [header[14 * k : 14 * k + 14].split()[0] for k in range(8)]
        for k, name in enumerate(names):
            drawings[name] = "\n".join(row[14 * k : 14 * k + 5] for row in rows) + "\n"
    return drawings


TEMPLATES = _spec_templates()


def test_names_cover_spec_section_5_in_order():
    assert scenarios.names() == list(TEMPLATES) + list(DRAWN_COMPOSITES)
    assert tuple(f"R{k}" for k in range(1, 9)) == scenarios.BASIS
    assert set(scenarios.BROAD) == {"R1", "R2", "R4", "R5"}
    assert set(scenarios.NARROW) == {"R3", "R6", "R7", "R8"}
    assert tuple("abcdefghijk") == scenarios.ASSESSMENT


@pytest.mark.parametrize("name", list(TEMPLATES))
def test_templates_are_drawn_as_spec_says(name):
    road = scenarios.get(name)
    assert road == Road.from_text(TEMPLATES[name])
    assert road.name == name and road.n_regions == 1 and road.lanes == 5
    assert scenarios.composition(name) == (name,)


@pytest.mark.parametrize("name", list(DRAWN_COMPOSITES))
def test_composites_are_their_templates_region_0_first(name):
    parts = [Road.from_text(TEMPLATES[p]) for p in DRAWN_COMPOSITES[name]]
    assert scenarios.get(name) == Road.concatenate(parts)
    assert scenarios.composition(name) == tuple(DRAWN_COMPOSITES[name])


def test_region_0_is_the_bottom_of_the_drawing():
    fig4 = scenarios.get("fig4")
    # NARROW's row 0 is "#####", its farthest row "..#.."
    assert fig4.paved[0].all()
    assert fig4.paved[4].tolist() == [False, False, True, False, False]
    assert fig4.region(1) == scenarios.get("CORNERS")


def test_assessment_roads_have_the_lengths_of_figure_6():
    # Rosman & Ramamoorthy, figure 6: (a)-(e) 10 rows, (f)-(i) 15, (j) 30, (k) 45
    lengths = {name: scenarios.get(name).length for name in scenarios.ASSESSMENT}
    assert lengths == dict(a=10, b=10, c=10, d=10, e=10, f=15, g=15, h=15, i=15, j=30, k=45)
    assert sorted(scenarios.ASSESSMENT, key=lengths.get) == list(scenarios.ASSESSMENT)


def test_a_road_file_by_path(tmp_path):
    path = tmp_path / "two.road"
    path.write_text(TEMPLATES["R3"] + TEMPLATES["R2"])
    road = scenarios.get(path)
    assert road.n_regions == 2 and road.region(0) == scenarios.get("R2")
    assert scenarios.get(str(path)) == road


def test_region_length_for_a_user_road(tmp_path):
    path = tmp_path / "short.road"
    path.write_text("###\n" * 3)
    assert scenarios.get(path, region_length=1).n_regions == 3
    with pytest.raises(
        RoadFormatError, match=r"short\.road, line 1, column 1: the road has 3 rows"
    ):
        scenarios.get(path)


def test_unknown_names_list_the_known_ones():
    with pytest.raises(UnknownNameError) as caught:
        scenarios.get("R9")
    message = str(caught.value)
    assert "unknown road (or road file) 'R9'" in message
    assert "R1, R2" in message and "fig4" in message and message.endswith("k")


def test_a_directory_is_not_a_road(tmp_path):
    with pytest.raises(ParameterError, match="not a road file"):
        scenarios.get(tmp_path)


def test_resolve_passes_roads_through():
    road = scenarios.get("R5")
    assert scenarios.resolve(road) is road
    assert scenarios.resolve("R5") == road
