"""Reading users' files exactly: UTF-8 text, and numpy's ``.npy`` and ``.npz`` arrays.

The readers of road files (:mod:`nature_game.game.road`), payoff files
(:mod:`nature_game.policies.metagame`) and policy files (:mod:`nature_game.policies.tabular`) share
these
rules, so that a file is either read as what it says it is or refused in one line:

* **Text** is UTF-8. A byte-order mark at the start (``EF BB BF``, which some editors
  write) is not part of the text; a byte that is not UTF-8 is refused with its line and
  column (:func:`decode_text`). A line ends with LF, CRLF or a lone CR, and with nothing
  else (:func:`split_lines`): Python's ``str.splitlines`` would also split at a form feed
  or U+2028, which a user cannot see.
* **Numpy files** are recognised by their contents, not only their names: an ``.npy``
  file starts with numpy's magic string, an ``.npz`` file is a zip archive
  (:func:`load_arrays`); a file that is not (a CSV file named ``.npy``, say), a
  truncated or damaged one (every member of an archive is checked against its CRC-32;
  an ``.npy`` file has no checksum, so only a damaged header is seen there), or one that
  holds Python objects, is refused by name.
  Pickles are never loaded (``allow_pickle=False``: loading a pickle runs code).
  :func:`real_array` refuses an array that does not hold real numbers (strings, objects,
  booleans, complex numbers, dates) and one whose numbers would change on becoming
  float64 (integers beyond 2**53, ``longdouble`` values), naming the file and the array.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np

__all__ = [
    "BOM",
    "NotUTF8Error",
    "decode_text",
    "load_arrays",
    "numpy_kind",
    "real_array",
    "split_lines",
    "without_bom",
]

#: The byte-order mark, as a character: not part of a file's text when it starts it.
BOM = "\ufeff"
_LINE_END = re.compile(r"\r\n|\r|\n")
_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a zip archive's first entry, or an empty one
_KIND_WORDS = {".npy": "an .npy file", ".npz": "an .npz file (a zip archive)"}
#: Every integer up to this size is exactly a float64 (beyond it, not every one is).
_EXACT_INTEGER = 2**53


class NotUTF8Error(ValueError):
    """Bytes that are not UTF-8 text: where the first bad byte is, and why.

    Attributes:
        line: its 1-based line.
        column: its 1-based column (in characters of the line's text before it).
        reason: the decoder's reason, e.g. ``"invalid start byte"``.
    """

    def __init__(self, line: int, column: int, reason: str) -> None:
        self.line, self.column, self.reason = line, column, reason
        super().__init__(f"line {line}, column {column}: not UTF-8 text ({reason})")


def without_bom(text: str) -> str:
    """``text`` without a byte-order mark at its start (one elsewhere is left, to be refused)."""
    return text.removeprefix(BOM)


def decode_text(data: bytes) -> str:
    """The UTF-8 text of a file's bytes, without a byte-order mark at its start.

    Line ends are kept as they are (see :func:`split_lines`).

    Raises:
        NotUTF8Error: at the first byte that is not UTF-8, with its line and column.
    """
    try:
        return without_bom(data.decode("utf-8"))
    except UnicodeDecodeError as err:
        start = max(data.rfind(b"\n", 0, err.start), data.rfind(b"\r", 0, err.start)) + 1
        line = len(_LINE_END.findall(data[: err.start].decode("utf-8", "replace"))) + 1
        column = len(data[start : err.start].decode("utf-8", "replace")) + 1
        if line == 1 and data.startswith(BOM.encode("utf-8")):
            column -= 1
        raise NotUTF8Error(line, column, err.reason) from None


def split_lines(text: str) -> list[str]:
    """The lines of ``text``, split at LF, CRLF and a lone CR only, without their ends.

    A text that ends with a line end has no empty last line, as with ``str.splitlines``.
    """
    lines = _LINE_END.split(text)
    return lines[:-1] if lines and lines[-1] == "" else lines


def numpy_kind(start: bytes) -> str | None:
    """``".npy"`` or ``".npz"`` when a file's first bytes are those of that kind, else ``None``."""
    if start.startswith(_NPY_MAGIC):
        return ".npy"
    return ".npz" if start[:4] in _ZIP_MAGIC else None


def load_arrays(path: Path, error: type[Exception], what: str) -> dict[str, np.ndarray]:
    """Every array of an ``.npy`` file (as ``{"": array}``) or an ``.npz`` file, by name.

    The file's kind is its extension (``.npy`` or ``.npz``, in any case), and its contents
    must be of that kind. Every array is read here, so that a damaged archive is refused
    now and not when an array is first used.

    Args:
        path: the file.
        error: the exception to raise (a :class:`nature_game.base.errors.NatureGameError`).
        what: what the file should be, for the message (e.g. ``"a payoff file"``).

    Raises:
        error: naming the file, for a file that is not of its kind, is truncated or
            damaged, or holds Python objects.
    """
    kind = path.suffix.lower()
    if kind not in (".npy", ".npz"):
        raise ValueError(f"{path}: not an .npy or .npz file name")
    with open(path, "rb") as handle:
        start = handle.read(len(_NPY_MAGIC))
    found = numpy_kind(start)
    if found != kind:
        raise error(
            f"{path}: not {what} (not {_KIND_WORDS[kind]}: "
            + (f"it is {_KIND_WORDS[found]})" if found else f"it starts with {start!r})")
        )
    try:
        with open(path, "rb") as handle:  # np.load leaves a path it fails on open
            if kind == ".npy":
                return {"": np.load(handle, allow_pickle=False)}
            with zipfile.ZipFile(handle) as archive:
                damaged = archive.testzip()  # every member's CRC: numpy reads only a part
            if damaged is None:
                handle.seek(0)
                with np.load(handle, allow_pickle=False) as loaded:
                    return {name: loaded[name] for name in loaded.files}
    except ValueError as err:
        if "allow_pickle" in str(err) or "Object arrays" in str(err):
            raise error(
                f"{path}: holds Python objects, which nature-game never loads (loading them "
                "could run code); save numbers only"
            ) from None
        raise error(f"{path}: a damaged or truncated numpy file ({err})") from None
    except Exception as err:
        # numpy's and zipfile's parsers of a damaged file raise many kinds (BadZipFile,
        # zlib.error, struct.error, NotImplementedError, tokenize.TokenError, EOFError,
        # MemoryError for a shape in a damaged header ...): each means the same thing
        raise error(f"{path}: a damaged or truncated numpy file ({err})") from None
    raise error(f"{path}: a damaged numpy file ({damaged} does not match its checksum)")


def real_array(array: np.ndarray, where: str, error: type[Exception]) -> np.ndarray:
    """``array`` as float64, when it holds real numbers that float64 holds exactly.

    Args:
        array: an array read from a file.
        where: the file and the array, for the message (e.g. ``"g.npz, array 'A'"``).
        error: the exception to raise.

    Raises:
        error: for strings, objects, booleans, complex numbers, dates or records; for an
            integer beyond 2**53 or a ``longdouble`` that float64 would round.
    """
    dtype = array.dtype
    if dtype.kind not in "iuf":
        what = {
            "b": "booleans",
            "c": "complex numbers (an imaginary part is never dropped)",
            "U": "text",
            "S": "bytes",
            "O": "Python objects",
            "M": "dates",
            "m": "time spans",
            "V": "records",
        }.get(dtype.kind, f"values of type {dtype}")
        raise error(f"{where}: holds {what} ({dtype}); it must hold real numbers")
    converted = array.astype(np.float64)
    if dtype.kind == "u":
        exact = array <= _EXACT_INTEGER
    elif dtype.kind == "i":
        exact = (array >= -_EXACT_INTEGER) & (array <= _EXACT_INTEGER)
    elif dtype.itemsize > 8:
        with np.errstate(over="ignore"):
            exact = converted.astype(dtype) == array
    else:
        return converted
    if not np.all(exact):
        index = tuple(int(i) for i in np.argwhere(~np.asarray(exact))[0])
        raise error(
            f"{where}, entry {list(index)}: {array[index]} is not exactly a float64 "
            "(nature-game computes in float64 and never rounds a value it reads)"
        )
    return converted
