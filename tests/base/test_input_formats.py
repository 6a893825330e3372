"""Users' files are read exactly as documented, or refused in one line that says where.

The formats: payoff files (``docs/tournaments.md``, "Payoff files"), road files
(``docs/game.md``, "Roads") and policy files (``nature_game.policies.tabular``); the shared rules
are ``nature_game.base.inputs``. Learner specs keep their hyperparameters literal-only.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ROOT

import scenarios
from analysis.tournaments.spec import parse_entrant
from nature_game.base.errors import NatureGameError, ParameterError, RoadFormatError
from nature_game.base.matrix_game import (
    MAX_PAYOFF,
    MatrixGame,
    PayoffFileError,
    parse_payoffs,
    read_payoffs,
)
from nature_game.cli import main
from nature_game.policies.tabular import PolicyFileError, StateSpace, TabularPolicy

BOM = b"\xef\xbb\xbf"


def written(directory: Path, name: str, data: bytes | str) -> Path:
    path = directory / name
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def refusal(path: Path, reader=read_payoffs, error=PayoffFileError) -> str:
    """The one line ``reader`` refuses ``path`` with; it names the file."""
    with pytest.raises(error) as caught:
        reader(path)
    message = str(caught.value)
    assert message.startswith(str(path)) and "\n" not in message
    return message


# --- payoff CSV: the defects of the old reader ------------------------------------------------


def test_a_bom_does_not_change_the_columns_of_a_payoff_file(tmp_path):
    text = "1,2,3\n4,5,6\n7,8,9\n"
    game = read_payoffs(written(tmp_path, "bom.csv", BOM + text.encode()))
    assert game.shape == (3, 3)
    assert game == read_payoffs(written(tmp_path, "plain.csv", text))
    named = read_payoffs(written(tmp_path, "named.csv", BOM + b"driver,a,b\nx,1,2\n"))
    assert named.col_names == ("a", "b") and named.row_names == ("x",)


@pytest.mark.parametrize(
    ("text", "where"),
    [
        pytest.param(
            "1,2,x\n3,4,5\n6,7,8\n",
            "line 1, column 3: 'x' is not a number",
            id="a word in a first line of numbers is not a header",
        ),
        pytest.param(
            "1,2,3\n,4,5\n6,7,8\n",
            "line 2, column 1: an empty cell is not a number",
            id="a blank first cell of a later line is not a row name",
        ),
        pytest.param(
            "1,2\nx,3\n", "line 2, column 1: 'x' is not a number", id="a word under numbers"
        ),
    ],
)
def test_a_cell_that_is_not_a_payoff_is_refused_not_taken_for_a_name(tmp_path, text, where):
    assert where in refusal(written(tmp_path, "g.csv", text))


def test_row_names_without_a_line_of_column_names_are_refused_with_the_rule(tmp_path):
    # the first line "x,1,2" is column names (its first cell is neither a number, empty
    # nor 'driver'), so "y" is where a payoff belongs
    message = refusal(written(tmp_path, "g.csv", "x,1,2\ny,3,4\n"))
    assert "line 2, column 1: 'y' is not a number" in message
    assert "needs the first line to begin with an empty cell or 'driver'" in message


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("driver,a,a\nx,1,2\n", "line 1, column 3: the column name 'a' is given twice"),
        (",a,b\nx,1,2\nx,3,4\n", "line 3, column 1: the row name 'x' is given twice"),
        ("driver,a,\nx,1,2\n", "line 1, column 3: an empty column name"),
        (",a\n,1\n", "line 2, column 1: an empty row name"),
        ("a,\n1,2\n", "line 1, column 2: an empty column name"),
    ],
)
def test_names_are_unique_and_not_empty(tmp_path, text, where):
    assert where in refusal(written(tmp_path, "g.csv", text))


@pytest.mark.parametrize("cell", ["1_000", "0x10", "1,5", "١", "1e", "--1", "+-1", "1.2.3"])
def test_only_decimal_numbers_are_payoffs(tmp_path, cell):
    # Python's float() reads "1_000" as 1000 and "١" (Arabic-Indic one) as 1
    path = written(tmp_path, "g.csv", f'0,"{cell}"\n')
    assert f"line 1, column 2: {cell!r} is not a number" in refusal(path)


def test_a_line_number_counts_the_lines_of_a_quoted_name(tmp_path):
    path = written(tmp_path, "g.csv", 'driver,"two\nlines"\nx,1\ny,z\n')
    assert "line 4, column 2: 'z' is not a number" in refusal(path)


def test_unbalanced_quotes_are_refused_with_their_line(tmp_path):
    path = written(tmp_path, "g.csv", 'driver,a\nx,1\n"y,2\n')
    assert "line 3: unexpected end of data" in refusal(path)
    path = written(tmp_path, "h.csv", 'driver,a\n"x" y,1\n')
    assert "line 2: ',' expected after '\"'" in refusal(path)


def test_a_non_utf8_payoff_file_is_refused_at_its_byte(tmp_path):
    path = written(tmp_path, "g.csv", b"driver,a\nx\xe9,1\n")
    assert "line 2, character 2: not UTF-8 text" in refusal(path)


# --- payoff CSV: the documented forms ---------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "rows", "cols"),
    [
        ("1,2\r\n3,4\r\n", ("row_0", "row_1"), ("col_0", "col_1")),
        ("1,2\r3,4\r", ("row_0", "row_1"), ("col_0", "col_1")),
        ("1.,2.0\n+3E+0,.4e1\n", ("row_0", "row_1"), ("col_0", "col_1")),
        ("a,b\n1,2\n3,4\n", ("row_0", "row_1"), ("a", "b")),
        ("driver,a,b\nx,1,2\ny,3,4\n", ("x", "y"), ("a", "b")),
        (",a,b\n\nx,1,2\n  \ny,3,4\n\n", ("x", "y"), ("a", "b")),
        (" driver , a ,b\t\nx , 1 , 2\ny,3,4", ("x", "y"), ("a", "b")),
        ('driver,"a, ""b""","c\nd"\n"x,y",1,2\n1,3,4\n', ("x,y", "1"), ('a, "b"', "c\nd")),
        ("driver,1,2e3\n3,1,2\n-4,3,4\n", ("3", "-4"), ("1", "2e3")),
    ],
)
def test_the_documented_forms_read_as_documented(text, rows, cols):
    game = parse_payoffs(text)
    np.testing.assert_array_equal(game.row_payoffs, [[1, 2], [3, 4]])
    assert game.row_names == rows and game.col_names == cols and game.is_zero_sum


def test_the_docs_example_payoff_file_reads_as_the_docs_say():
    docs = (ROOT / "docs" / "tournaments.md").read_text(encoding="utf-8")
    (example,) = re.findall(r"```csv\n(.*?)```", docs, re.S)
    game = parse_payoffs(example)
    assert game.row_names == ("R1", "R2") and game.col_names == ("random_lane", "none")
    np.testing.assert_array_equal(game.row_payoffs, [[-0.5, 0], [0.25, -1]])


def test_payoffs_near_the_largest_float_are_refused_at_reading(tmp_path):
    assert "line 2, column 1: '1e308' is larger in size than 1e+100" in refusal(
        written(tmp_path, "g.csv", "1,2\n1e308,-1e308\n")
    )
    assert MAX_PAYOFF == 1e100 and parse_payoffs("1e100,-1e100\n").row_payoffs.max() == 1e100
    np.save(tmp_path / "g.npy", np.array([[1.0, -1.7e308]]))
    assert "entry [0, 1]: -1.7e+308 is larger in size" in refusal(tmp_path / "g.npy")
    with pytest.raises(ParameterError, match="at most 1e\\+100 in size"):
        MatrixGame.zero_sum([[1e300]])


# --- payoff files round trip --------------------------------------------------------------------

# Names a user may give: any text, including commas, quotes, line breaks, "nan" and numbers.
NAMES = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=8
).filter(lambda name: name == name.strip(" \t"))
NUMBER_LIKE = st.sampled_from(["1", "-2.5", "1e3", "nan", "inf", "driver", "", " "])
PAYOFFS = st.floats(-MAX_PAYOFF, MAX_PAYOFF, allow_nan=False, allow_infinity=False)


@st.composite
def games(draw, *, general: bool = False):
    m, n = draw(st.integers(1, 4)), draw(st.integers(1, 4))
    names = NAMES | NUMBER_LIKE.filter(lambda name: name.strip())
    rows = draw(st.lists(names, min_size=m, max_size=m, unique=True))
    cols = draw(st.lists(names, min_size=n, max_size=n, unique=True))
    a = np.array(draw(st.lists(PAYOFFS, min_size=m * n, max_size=m * n))).reshape(m, n)
    b = -a
    if general:
        b = np.array(draw(st.lists(PAYOFFS, min_size=m * n, max_size=m * n))).reshape(m, n)
    se = np.abs(np.array(draw(st.lists(PAYOFFS, min_size=m * n, max_size=m * n)))).reshape(m, n)
    return MatrixGame(np.stack([a, b]), rows, cols, se)


@settings(max_examples=150, deadline=None)
@given(game=games())
def test_a_written_payoff_file_reads_back_to_the_same_game(tmp_path_factory, game):
    path = tmp_path_factory.mktemp("g") / "g.csv"
    assert game.write(path) == [path, path.with_name("g.se.csv")]
    again = read_payoffs(path)
    assert again == game and again.is_zero_sum
    np.testing.assert_array_equal(again.payoffs, game.payoffs)  # bit for bit
    errors = read_payoffs(path.with_name("g.se.csv"))
    np.testing.assert_array_equal(errors.row_payoffs, game.standard_errors)
    assert (errors.row_names, errors.col_names) == (game.row_names, game.col_names)


@settings(max_examples=60, deadline=None)
@given(game=games(general=True))
def test_a_general_sum_game_written_to_npz_reads_back_the_same(tmp_path_factory, game):
    path = tmp_path_factory.mktemp("g") / "g.npz"
    if any("\0" in name for name in (*game.row_names, *game.col_names)):
        with pytest.raises(ParameterError, match="NUL"):
            game.write(path)
        return
    game.write(path)
    again = read_payoffs(path)
    assert again == game
    np.testing.assert_array_equal(again.payoffs, game.payoffs)


@settings(max_examples=40, deadline=None)
@given(
    values=st.lists(st.lists(PAYOFFS, min_size=3, max_size=3), min_size=1, max_size=4),
)
def test_a_bare_matrix_written_by_numpy_savetxt_reads_back_exactly(tmp_path_factory, values):
    # the tests' and the docs' payoff files are written so (np.savetxt's "%.18e")
    path = tmp_path_factory.mktemp("g") / "g.csv"
    np.savetxt(path, np.array(values), delimiter=",")
    np.testing.assert_array_equal(read_payoffs(path).row_payoffs, np.array(values))


def test_an_estimated_metagame_written_by_the_command_reads_back_the_same(tmp_path, capsys):
    out = tmp_path / "m.csv"
    command = ["metagame", "R3", "--drivers", "random,expert", "--natures", "none,mixture"]
    assert main([*command, "--games", "8", "--steps", "20", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    game = read_payoffs(out)
    assert game.row_names == ("random", "expert") and game.col_names == ("none", "mixture")
    assert f"{game.row_payoffs[0, 1]:.4f}" in printed  # the estimate it printed


@pytest.mark.parametrize(
    ("names", "words"),
    [
        ((" a", "b"), "' a' cannot be written"),
        (("", "b"), "'' cannot be written"),
        (("a", "a"), "'a' is given twice"),
    ],
)
def test_a_game_a_csv_file_cannot_hold_is_refused_when_writing(tmp_path, names, words):
    with pytest.raises(ParameterError, match=words):
        MatrixGame.zero_sum([[1, 2]], ["r"], names).write(tmp_path / "g.csv")
    with pytest.raises(ParameterError, match="holds a zero-sum game"):
        MatrixGame(np.ones((2, 1, 1)), None, None).write(tmp_path / "g.csv")
    assert not (tmp_path / "g.csv").exists()


# --- numpy payoff files -------------------------------------------------------------------------


def saved(path: Path, **arrays) -> Path:
    """``arrays`` in ``path`` whatever its extension (np.save would append .npy)."""
    with open(path, "wb") as handle:
        if set(arrays) == {""}:
            np.save(handle, arrays[""], allow_pickle=True)
        else:
            np.savez(handle, **arrays)
    return path


@pytest.mark.parametrize(
    ("array", "words"),
    [
        (np.array([["1", "2"]]), "holds text (<U1)"),
        (np.array([[1, "a"]], dtype=object), "holds Python objects"),
        (np.array([[1 + 2j, 3]]), "holds complex numbers"),
        (np.eye(2, dtype=bool), "holds booleans"),
        (np.array([[1]], dtype="datetime64[s]"), "holds dates"),
        (np.zeros((1, 1), dtype=[("a", "f8")]), "holds records"),
        (np.array([[2**53 + 1, 0]]), "entry [0, 0]: 9007199254740993 is not exactly a float64"),
        (np.array([[np.longdouble(1) / 3]]), "is not exactly a float64"),
    ],
)
def test_a_numpy_payoff_file_of_anything_but_real_numbers_is_refused(tmp_path, array, words):
    if array.dtype == np.longdouble and np.finfo(np.longdouble).eps == np.finfo(float).eps:
        pytest.skip("this platform's longdouble is float64")
    assert words in refusal(saved(tmp_path / "g.npy", **{"": array}))
    message = refusal(saved(tmp_path / "h.npz", A=np.zeros(array.shape), B=array))
    assert words in message
    assert "h.npz, array 'B'" in message or "holds Python objects" in message


def test_an_object_array_in_an_npz_is_refused_in_one_line(tmp_path):
    message = refusal(saved(tmp_path / "g.npz", A=np.array([[1, None]], dtype=object)))
    assert "holds Python objects" in message and "allow_pickle" not in message


def test_a_numpy_file_is_read_only_as_what_its_extension_says(tmp_path):
    npz = saved(tmp_path / "g.npz", A=np.eye(2))
    npy = saved(tmp_path / "g.npy", **{"": np.eye(2)})
    assert "not an .npy file: it is an .npz file" in refusal(
        written(tmp_path, "a.npy", npz.read_bytes())
    )
    assert "not an .npz file (a zip archive): it is an .npy file" in refusal(
        written(tmp_path, "a.npz", npy.read_bytes())
    )
    message = refusal(written(tmp_path, "c.npy", "1,2\n3,4\n"))
    assert "not an .npy file: it starts with b'1,2" in message and "allow_pickle" not in message
    assert "a numpy file, not CSV text; name it .npy" in refusal(
        written(tmp_path, "n.csv", npy.read_bytes())
    )
    assert read_payoffs(written(tmp_path, "UPPER.NPY", npy.read_bytes())).shape == (2, 2)


@pytest.mark.parametrize("cut", [1, 10, 40])
def test_a_truncated_numpy_payoff_file_is_refused_by_name(tmp_path, cut):
    for name, arrays in (("g.npy", {"": np.eye(3)}), ("g.npz", {"A": np.eye(3)})):
        whole = saved(tmp_path / name, **arrays).read_bytes()
        path = written(tmp_path, "cut-" + name, whole[:-cut])
        assert "damaged or truncated" in refusal(path) or "not an" in refusal(path)


def test_an_npz_with_an_array_it_should_not_have_is_refused(tmp_path):
    # a "b" for "B" would otherwise be a zero-sum game, read silently
    message = refusal(saved(tmp_path / "g.npz", A=np.eye(2), b=np.eye(2)))
    assert "holds the arrays 'A', 'b'" in message


@pytest.mark.parametrize(
    ("arrays", "words"),
    [
        ({"B": np.eye(2)}, "holds the arrays 'B'"),
        ({"A": np.eye(3), "B": np.eye(2)}, "array 'B': has shape (2, 2), not A's (3, 3)"),
        ({"A": np.ones(3)}, "array 'A': has shape (3,); the payoffs are a matrix"),
        ({"A": np.ones((0, 3))}, "has shape (0, 3)"),
        ({"A": np.array([[1.0, np.nan]])}, "array 'A', entry [0, 1]: nan is not a finite"),
        ({"A": np.eye(2), "row_names": np.array(["a"])}, "array 'row_names': (1,) <U1"),
        ({"A": np.eye(2), "col_names": np.array([1, 2])}, "array 'col_names': (2,) int64"),
        ({"A": np.eye(2), "col_names": np.array(["a", "a"])}, "the name 'a' is given twice"),
    ],
)
def test_an_npz_missing_an_array_or_of_the_wrong_shape_names_the_array(tmp_path, arrays, words):
    assert words in refusal(saved(tmp_path / "g.npz", **arrays))


def test_a_payoff_file_of_text_is_refused_in_one_line_by_the_command_line(tmp_path, capsys):
    path = saved(tmp_path / "g.npy", **{"": np.array([["1", "2"]])})
    assert main(["equilibrium", "--payoffs", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("nature-game: error: ") and err.count("\n") == 1
    assert "holds text" in err


# --- road files ----------------------------------------------------------------------------------


def test_a_road_file_with_a_bom_is_the_same_road(tmp_path):
    text = scenarios.get("fig4").to_text()
    road = scenarios.get(written(tmp_path, "r.road", BOM + text.encode()))
    assert road == scenarios.get("fig4") and road.name == "r"


@pytest.mark.parametrize("end", ["\r\n", "\r"])
def test_a_road_file_with_windows_or_old_mac_line_ends_is_the_same_road(tmp_path, end):
    text = "; a comment\n" + scenarios.get("fig4").to_text() + "\n"
    road = scenarios.get(written(tmp_path, "r.road", text.replace("\n", end)))
    assert road == scenarios.get("fig4")


@pytest.mark.parametrize("char", ["\x0c", "\x0b", "\x1c", "\x85", "\u2028"])
def test_a_road_file_splits_lines_only_at_line_ends(tmp_path, char):
    # str.splitlines would read "##?##" as two rows of "##": a different road, silently
    path = written(tmp_path, "r.road", f"##{char}##\n" * 5)
    with pytest.raises(RoadFormatError) as caught:
        scenarios.get(path)
    assert f"r.road, line 1, column 3: unexpected character {char!r}" in str(caught.value)


def test_a_bad_byte_in_a_road_file_is_located_by_line_and_column(tmp_path):
    path = written(tmp_path, "r.road", BOM + ".#.#.\n.#\xc3\xa9\xff#\n".encode("latin-1"))
    with pytest.raises(RoadFormatError, match=r"r.road, line 2, column 4: the file is not UTF-8"):
        scenarios.get(path)
    road = written(tmp_path, "s.road", BOM + b"..#\xff.\n")
    with pytest.raises(RoadFormatError, match=r"s.road, line 1, column 4: the file is not UTF-8"):
        scenarios.get(road)


def test_a_bom_elsewhere_than_the_start_is_refused_where_it_is(tmp_path):
    path = written(tmp_path, "r.road", ".#.#.\n" * 2 + "\ufeff#.#.\n" + ".#.#.\n" * 2)
    with pytest.raises(RoadFormatError, match=r"line 3, column 1: unexpected character '\\ufeff'"):
        scenarios.get(path)


# --- policy files ---------------------------------------------------------------------------------

SPACE = StateSpace(2, 1, 1)
FORMAT = {"format": "nature-game tabular policy", "version": 1}
HEADER = {**FORMAT, "space": dataclasses.asdict(SPACE), "metadata": {}}


def policy_file(path: Path, table=None, header=HEADER, **extra) -> Path:
    table = np.full((SPACE.n_states, 3), 1 / 3) if table is None else table
    header = np.array(json.dumps(header)) if isinstance(header, dict) else header
    return saved(path, table=table, header=header, **extra)


def test_a_policy_file_round_trips(tmp_path):
    policy = TabularPolicy.load(policy_file(tmp_path / "p.npz"))
    assert policy.space == SPACE and policy.table.shape == (SPACE.n_states, 3)


@pytest.mark.parametrize(
    ("table", "words"),
    [
        (np.full((SPACE.n_states, 3), "0.3333333333333333"), "array 'table': holds text"),
        (np.full((SPACE.n_states, 3), "x"), "array 'table': holds text"),
        (np.full((SPACE.n_states, 3), 1 / 3 + 0j), "array 'table': holds complex numbers"),
        (np.full((SPACE.n_states, 3), None, dtype=object), "holds Python objects"),
        (np.full((SPACE.n_states, 2), 0.5), "array 'table': the table must have shape (8, 3)"),
    ],
)
def test_a_policy_table_of_anything_but_probabilities_is_refused(tmp_path, table, words):
    message = refusal(policy_file(tmp_path / "p.npz", table), TabularPolicy.load, PolicyFileError)
    assert words in message and "allow_pickle" not in message


@pytest.mark.parametrize(
    ("header", "words"),
    [
        (np.array("[1]"), "not a nature-game policy file"),
        (np.array(5), "array 'header': not a policy file's header"),
        (np.array("{"), "array 'header': not a policy file's header"),
        ({**HEADER, "space": [2, 1, 1]}, "its space must give lanes, region_length, horizon"),
        ({**HEADER, "space": {"lanes": 2.0, "region_length": 1, "horizon": 1}}, "its space"),
        ({**HEADER, "metadata": [1]}, "its metadata is not a JSON object"),
    ],
)
def test_a_policy_header_that_is_not_one_is_refused_in_one_line(tmp_path, header, words):
    path = policy_file(tmp_path / "p.npz", header=header)
    assert words in refusal(path, TabularPolicy.load, PolicyFileError)


def test_a_damaged_policy_file_is_refused_by_name(tmp_path):
    whole = policy_file(tmp_path / "p.npz").read_bytes()
    cut = written(tmp_path, "cut.npz", whole[: len(whole) // 2])
    assert "damaged or truncated" in refusal(cut, TabularPolicy.load, PolicyFileError)
    text = written(tmp_path, "csv.npz", "1,2\n")
    assert "not an .npz file" in refusal(text, TabularPolicy.load, PolicyFileError)
    missing = saved(tmp_path / "m.npz", header=np.array(json.dumps(HEADER)))
    assert "no array 'table'" in refusal(missing, TabularPolicy.load, PolicyFileError)


def policy_bytes(directory: Path) -> bytes:
    return TabularPolicy(np.full((SPACE.n_states, 3), 1 / 3), SPACE).save(directory / "p.npz")


@pytest.mark.parametrize(
    ("name", "write", "read"),
    [
        ("p.npz", lambda path: policy_file(path), TabularPolicy.load),
        ("s.npz", lambda path: TabularPolicy.uniform(SPACE).save(path), TabularPolicy.load),
        ("g.npy", lambda path: saved(path, **{"": np.arange(6.0).reshape(2, 3)}), read_payoffs),
        (
            "g.npz",
            lambda path: MatrixGame(np.ones((2, 2, 3)), None, ("a", "b", "c")).write(path)[0],
            read_payoffs,
        ),
    ],
)
def test_a_flipped_byte_is_refused_or_changes_nothing(tmp_path, name, write, read):
    """Every third byte of a small file flipped in turn: one line naming the file, or the
    same contents (a byte of the archive's metadata, a time stamp say), never other values.

    An .npz archive checks every member against its CRC-32; an .npy file has no checksum,
    so there only its header's bytes are flipped (a flipped payoff is a payoff).
    """
    path = write(tmp_path / name)
    whole, first = path.read_bytes(), read(path)
    end = len(whole) - 6 * 8 if name.endswith(".npy") else len(whole)
    refused = 0
    for at in range(0, end, 3):
        flipped = bytearray(whole)
        flipped[at] ^= 0xFF
        path.write_bytes(bytes(flipped))
        try:
            again = read(path)
        except NatureGameError as err:
            assert str(err).startswith(str(path)) and "\n" not in str(err)
            refused += 1
            continue
        if isinstance(first, MatrixGame):
            assert again == first and np.array_equal(again.payoffs, first.payoffs)
        else:
            np.testing.assert_array_equal(again.table, first.table)
            assert (again.space, again.metadata) == (first.space, first.metadata)
    assert refused > 0.5 * len(range(0, end, 3))


# --- learner specs: hyperparameters are literals, never code -------------------------------------


@pytest.mark.parametrize(
    "spec",
    [
        "hedge(eta=__import__('os').system('touch {flag}'))",
        "hedge(eta=open('{flag}', 'w'))",
        "hedge(eta=(lambda: 1)())",
        "hedge(eta=[x for x in (1,)])",
        "hedge(eta=(e := 1))",
        "hedge(eta=f'{{1}}')",
        "hedge(eta=0.1 if True else 0.2)",
        "hedge(eta=().__class__)",
    ],
)
def test_a_learner_spec_never_evaluates_code(tmp_path, spec):
    flag = tmp_path / "flag"
    text = spec.format(flag=flag)
    with pytest.raises(ParameterError, match="must be a Python literal") as caught:
        parse_entrant(text)
    assert "\n" not in str(caught.value)
    out = tmp_path / "run"
    payoffs = written(tmp_path, "g.csv", "1,0\n0,1\n")
    command = ["tournament", "--out", str(out), "--payoffs", str(payoffs), "--drivers", text]
    assert main([*command, "--natures", "hedge", "--iterations", "5"]) == 2
    assert not flag.exists() and not out.exists()


def test_an_unhashable_literal_in_a_learner_spec_is_refused_in_one_line():
    with pytest.raises(ParameterError, match="eta must be a Python literal"):
        parse_entrant("hedge(eta={[1]: 2})")
    with pytest.raises(ParameterError, match="eta must be a Python literal"):
        parse_entrant("hedge(eta={1, [2]})")


def test_a_hyperparameter_given_twice_is_refused():
    with pytest.raises(ParameterError, match="eta is given twice"):
        parse_entrant("hedge(eta=0.1, eta=0.2)")
    assert parse_entrant("hedge(eta=0.1, gamma=-1e-3)").params == {"eta": 0.1, "gamma": -0.001}
