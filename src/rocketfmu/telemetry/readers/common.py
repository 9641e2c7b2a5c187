"""What every reader shares: decoding real exports, parsing rows, and the damaged-row policy.

Real exports carry byte-order marks, Windows line ends, bytes of other encodings, rows cut off
by a full card or a killed export, and the odd garbled line.  The policy, the same for every
format: damaged rows (or cells, where a format's essential columns survive) are dropped and
named in one warning; a file with more than MAX_DAMAGED_FRACTION of its rows damaged is not
the format it looked like, and fails with the first damage found.
"""

from __future__ import annotations

import math
import re

from ...core.errors import DataFileError

#: Above this fraction of damaged data rows a file fails instead of being repaired.
MAX_DAMAGED_FRACTION = 0.2
#: How many damaged lines a warning names.
NAMED_LINES = 5
BOM = "\ufeff"
REPLACEMENT = "\ufffd"


def decode(data: bytes) -> tuple[str, int]:
    """(text, count of undecodable bytes replaced by U+FFFD): UTF-8 with or without a byte-order
    mark, or UTF-16 with its mark (a spreadsheet's "Unicode text"); Windows and old Mac line
    ends made '\\n'."""
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        text = data.decode("utf-16", errors="replace")
        bad = text.count(REPLACEMENT)
        text = text.replace("\r\n", "\n").replace("\r", "\n")
        return text, bad
    try:
        text = data.decode("utf-8")
        bad = 0
    except UnicodeDecodeError:
        text = data.decode("utf-8", errors="replace")
        bad = text.count(REPLACEMENT)
    if text.startswith(BOM):
        text = text[1:]
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text, bad


def number(text: str) -> float:
    """A cell as a float; '' and 'nan' are missing (NaN); ValueError for anything else."""
    s = text.strip()
    if not s or s.lower() in ("nan", "-nan", "na", "n/a"):
        return math.nan
    return float(s)


def num(path, text, line, column) -> float:
    """number(), with a DataFileError naming the file, line and column."""
    try:
        return number(text)
    except ValueError:
        raise DataFileError(path, f"{text.strip()!r} is not a number", line, column) from None


def header_block(lines, start: int, marker: str, key_re: str):
    """('key: value' metadata, index of the first line starting with marker) of a header block;
    the index is None when no such line exists."""
    meta = {}
    for i in range(start, len(lines)):
        if lines[i].startswith(marker):
            return meta, i
        m = re.match(key_re, lines[i])
        if m:
            meta[m.group(1).strip()] = m.group(2).strip()
    return meta, None


class Damage:
    """Damaged rows and cells of one file, reported once (see the module docstring)."""

    def __init__(self, path):
        self.path = path
        self.rows: list[tuple[int, str]] = []  # (line, what)
        self.cells = 0
        self.cell_lines: list[int] = []
        self.total = 0

    def drop_row(self, line: int, what: str) -> None:
        self.rows.append((line, what))

    def drop_cells(self, line: int, n: int) -> None:
        self.cells += n
        self.cell_lines.append(line)

    def finish(self) -> list[str]:
        """Warnings to report; raises when too much of the file is damaged."""
        out = []
        if self.total and len(self.rows) > MAX_DAMAGED_FRACTION * self.total:
            line, what = self.rows[0]
            raise DataFileError(self.path, f"{what} ({len(self.rows)} of {self.total} rows damaged: not a readable "
                                           "file of this format)", line)
        if self.rows:
            named = ", ".join(f"{ln} ({what})" for ln, what in self.rows[:NAMED_LINES])
            more = f" and {len(self.rows) - NAMED_LINES} more" if len(self.rows) > NAMED_LINES else ""
            out.append(f"{self.path}: dropped {len(self.rows)} damaged row(s) of {self.total}: line {named}{more}")
        if self.cells:
            lines = self.cell_lines
            where = ", ".join(str(ln) for ln in lines[:NAMED_LINES]) + (" ..." if len(lines) > NAMED_LINES else "")
            out.append(f"{self.path}: {self.cells} unreadable cell(s) in {len(lines)} row(s) kept as missing values "
                       f"(lines {where})")
        return out


def parse_rows(path, numbered_lines, names, *, delimiter=",", essential=None, text=(), short="drop",
               clean=None, damage: Damage):
    """Columns {name: list} of the data rows (numbered_lines: (line number, text) pairs).

    essential: columns whose cell must be a number for the row to count (None: all numeric
    ones; () none); a bad cell elsewhere becomes NaN (counted as a dropped cell).  text: text columns
    (kept as stripped strings).  short: 'drop' drops a row of the wrong field count, 'pad'
    keeps it when its essential cells are there (missing cells NaN / '').  clean: optional
    {name: function(str) -> str} applied to a cell before conversion (e.g. '58.7F' -> '58.7').
    """
    n = len(names)
    text = set(text)
    essential = set(essential) if essential is not None else {c for c in names if c not in text}
    clean = clean or {}
    cols = {c: [] for c in names}
    order = [(c, c in text, c in essential, clean.get(c)) for c in names]
    for ln, line in numbered_lines:
        if not line.strip():
            continue
        damage.total += 1
        cells = line.split(delimiter) if '"' not in line else _csv_split(line, delimiter)
        if len(cells) != n and short == "drop":
            damage.drop_row(ln, f"{len(cells)} fields where the header has {n}")
            continue
        row = []
        bad_cells = 0
        ok = True
        for k, (c, is_text, must, fn) in enumerate(order):
            cell = cells[k] if k < len(cells) else None
            if is_text:
                row.append("" if cell is None else cell.strip())
                continue
            try:
                if cell is None:
                    raise ValueError
                v = number(fn(cell) if fn else cell)
            except ValueError:
                if must:
                    ok = False
                    damage.drop_row(ln, f"{c} {('missing' if cell is None else repr(cell.strip()))} is not a number")
                    break
                v = math.nan
                bad_cells += 1
            row.append(v)
        if not ok:
            continue
        if bad_cells:
            damage.drop_cells(ln, bad_cells)
        for (c, *_), v in zip(order, row):
            cols[c].append(v)
    return cols


def _csv_split(line: str, delimiter: str = ",") -> list[str]:
    import csv

    return next(csv.reader([line], delimiter=delimiter))


def numbered(lines, start: int = 0, skip_comments: bool = False):
    """(1-based line number, line) from index start on."""
    for i in range(start, len(lines)):
        if skip_comments and lines[i].startswith("#"):
            continue
        yield i + 1, lines[i]


class Source:
    """A log file as readers see it: the first lines for detection, the whole text, or the
    lines one at a time (for files too large to hold: the AltosUI reader streams them).

    Decoding is decode()'s: a byte-order mark is dropped, undecodable bytes become U+FFFD
    (counted in ``undecodable``), line ends are normalized.
    """

    HEAD_LINES = 60

    def __init__(self, path, data: bytes | None = None):
        from pathlib import Path

        self.path = Path(path)
        self._data = data
        self.undecodable = 0
        try:
            with open(self.path, "rb") as fh:
                head = fh.read(64 * 1024) if data is None else data[:64 * 1024]
        except OSError as exc:
            raise DataFileError(self.path, f"cannot read: {exc.strerror}") from None
        if head[:2] in (b"\xff\xfe", b"\xfe\xff"):  # UTF-16: held decoded, as UTF-8 for every reader
            text, self.undecodable = decode(self.path.read_bytes())
            self._data = text.encode("utf-8")
            head = self._data[:64 * 1024]
        text, _ = decode(head)
        self.head = text.split("\n", self.HEAD_LINES)[:self.HEAD_LINES]
        self._text = None

    @property
    def text(self) -> str:
        if self._text is None:
            data = self._data if self._data is not None else self.path.read_bytes()
            self._text, self.undecodable = decode(data)
        return self._text

    def binary(self):
        """The content as a binary file object (UTF-8): the file itself, or the re-encoded copy."""
        import io

        return io.BytesIO(self._data) if self._data is not None else open(self.path, "rb")

    def lines(self):
        """The lines (without line ends), streamed from the file."""
        if self._data is not None or self._text is not None:
            yield from self.text.split("\n")
            return
        count = 0
        with open(self.path, "r", encoding="utf-8-sig", errors="replace", newline=None) as fh:
            for line in fh:
                if REPLACEMENT in line:
                    count += line.count(REPLACEMENT)
                yield line.rstrip("\n")
        self.undecodable = count
