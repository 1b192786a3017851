"""Readers for the text files LIGGGHTS writes.

* ``dump custom`` / ``dump local`` text dumps: :func:`iter_snapshots` streams
  them one snapshot at a time (memory is bounded by one snapshot, so files
  larger than RAM can be read), :func:`last_snapshot` seeks from the end.
* ``dump local`` tables from ``compute pair/gran/local`` and
  ``compute wall/gran/local``: :func:`contact_table` names the anonymous
  ``c_ID[k]`` columns from the compute's keyword list.
* ``dump mesh/stl`` and ``dump mesh/vtk``: :func:`read_mesh`.
* Log files: :func:`read_log` returns every thermo block as a DataFrame.

The rows of each snapshot are parsed in place, in the reader's reused
block buffer, by the compiled row parser of :mod:`post.fastparse`, which
writes straight into the output columns; Python only touches the few
header lines of each snapshot.
"""
from __future__ import annotations

import io
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd


from .fastparse import DONE, NOT_A_ROW, Table, parse_lines

#: Per-atom columns that LIGGGHTS writes as integers.
INTEGER_COLUMNS = frozenset({"id", "type", "mol", "proc", "ix", "iy", "iz", "id1", "id2",
                             "periodic", "mesh_id", "tri_id", "particle_id"})

#: Read size of the dump readers (and initial size of their reused buffer).
_CHUNK_BYTES = 1 << 21
_ITEM = b"ITEM:"


@dataclass(frozen=True)
class Snapshot:
    """One timestep of a text dump.

    Attributes
    ----------
    timestep : int
        Value under ``ITEM: TIMESTEP``.
    bounds : numpy.ndarray, shape (3, 2)
        ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in the dump's length units.
        For a triclinic box these are LIGGGHTS' bounding-box values.
    boundary : str
        The boundary flags after ``BOX BOUNDS`` (e.g. ``"pp pp fm"``).
    data : pandas.DataFrame
        One row per atom (``ITEM: ATOMS``) or per entry (``ITEM: ENTRIES``),
        columns named as in that header.
    tilt : numpy.ndarray or None, shape (3,)
        ``xy xz yz`` of a triclinic box, else None.
    """

    timestep: int
    bounds: np.ndarray
    boundary: str
    data: pd.DataFrame
    tilt: np.ndarray | None = None

    @property
    def lengths(self) -> np.ndarray:
        """Box edge lengths, shape (3,)."""
        return self.bounds[:, 1] - self.bounds[:, 0]

    @property
    def periodic(self) -> np.ndarray:
        """Boolean per axis, shape (3,): True where the boundary is periodic."""
        flags = self.boundary.split()
        return np.array([len(flags) == 3 and flags[k].startswith("p") for k in range(3)])

    @property
    def period(self) -> np.ndarray:
        """Box length along periodic axes, 0 along the others, shape (3,)."""
        return np.where(self.periodic, self.lengths, 0.0)


class _Stream:
    """Binary file reader over one reused buffer: header lines, then the rows of a body.

    The file is read in blocks of ``_CHUNK_BYTES`` into a bytearray that is
    reused for the whole file (it only grows if a single line is longer),
    so memory stays bounded whatever the file size, and rows are parsed in
    place by the compiled kernel without copying the body.
    """

    def __init__(self, fh):
        self._fh = fh
        self._buf = bytearray(max(_CHUNK_BYTES, 16))
        self._pos = 0  # first unread byte
        self._end = 0  # end of the valid bytes
        self._eof = False

    def _fill(self) -> bool:
        """Move the unread bytes to the front and read more behind them; False at end of file."""
        if self._eof:
            return False
        unread = self._end - self._pos
        if unread == len(self._buf):  # one line fills the buffer: make room
            self._buf = self._buf[self._pos:self._end] + bytearray(len(self._buf))
        elif self._pos:
            self._buf[:unread] = self._buf[self._pos:self._end]
        with memoryview(self._buf) as view:
            got = self._fh.readinto(view[unread:])
        self._pos, self._end = 0, unread + got
        self._eof = got == 0
        return not self._eof

    def readline(self) -> bytes:
        end = self._buf.find(b"\n", self._pos, self._end)
        while end < 0:
            searched = self._end - self._pos
            if not self._fill():
                line = bytes(self._buf[self._pos:self._end])
                self._pos = self._end
                return line
            end = self._buf.find(b"\n", searched, self._end)
        line = bytes(self._buf[self._pos:end + 1])
        self._pos = end + 1
        return line

    def peek_item(self) -> bool:
        """True if the next line starts with ``ITEM:``, is blank, or the file has ended."""
        while self._end - self._pos < len(_ITEM) and self._buf.find(b"\n", self._pos, self._end) < 0:
            if not self._fill():
                break
        head = self._buf[self._pos:min(self._pos + len(_ITEM), self._end)]
        return head.startswith(_ITEM) or not head.split(b"\n", 1)[0].strip()

    def read_rows(self, table: Table) -> tuple[int, bool]:
        """Parse up to ``table.rows`` rows into ``table``.

        Returns the number of rows read and whether the next line is not a
        row (it has too few fields, or is an ``ITEM:`` line); fewer rows
        with False means the file ended first.
        """
        row = 0
        while True:
            limit = self._buf.rfind(b"\n", self._pos, self._end) + 1  # only whole lines
            if limit > self._pos:
                data = np.frombuffer(self._buf, dtype=np.uint8)
                row, self._pos, status = parse_lines(data, self._pos, limit, row, table)
                del data  # release the buffer so that it can be refilled
                if status == DONE or status == NOT_A_ROW:
                    return row, status == NOT_A_ROW
            if not self._fill():
                return row, False

    def bytes_left(self) -> int:
        """Bytes not yet consumed: the buffer's unread part and the rest of the file."""
        try:
            rest = os.fstat(self._fh.fileno()).st_size - self._fh.tell()
        except (OSError, AttributeError, io.UnsupportedOperation):
            return 1 << 62          # not a regular file: no bound known
        return max(rest, 0) + self._end - self._pos

    def rest_of_line(self) -> bytes:
        """The unread text up to the end of the current line (for error messages)."""
        end = self._buf.find(b"\n", self._pos, self._end)
        return bytes(self._buf[self._pos:end if end >= 0 else self._end])


def _read_snapshot(stream: _Stream) -> Snapshot | None:
    """Read one snapshot from ``stream``; None at a clean end of file."""
    line = stream.readline()
    while line and not line.strip():
        line = stream.readline()
    if not line:
        return None
    if not line.startswith(b"ITEM: TIMESTEP"):
        raise ValueError(f"expected 'ITEM: TIMESTEP', got {line[:60]!r}")
    timestep = _header_int(stream.readline(), "ITEM: TIMESTEP")
    header = stream.readline()
    if not header.startswith(b"ITEM: NUMBER OF"):
        raise ValueError(f"expected 'ITEM: NUMBER OF ...', got {header[:60]!r}")
    count = _header_int(stream.readline(), "ITEM: NUMBER OF ...")
    if count < 0:
        raise ValueError(f"snapshot at step {timestep}: the header says {count} rows")
    box_header = stream.readline().decode()
    if not box_header.startswith("ITEM: BOX BOUNDS"):
        raise ValueError(f"expected 'ITEM: BOX BOUNDS', got {box_header[:60]!r}")
    box_words = box_header.split()[3:]
    triclinic = box_words[:3] == ["xy", "xz", "yz"]
    boundary = " ".join(box_words[3:] if triclinic else box_words)
    rows = np.array([stream.readline().split() for _ in range(3)], dtype=np.float64)
    columns_line = stream.readline().decode()
    if not columns_line.startswith(("ITEM: ATOMS", "ITEM: ENTRIES")):
        raise ValueError(f"expected 'ITEM: ATOMS' or 'ITEM: ENTRIES', got {columns_line[:60]!r}")
    names = columns_line.split()[2:]
    if count * 2 * max(len(names), 1) > stream.bytes_left():
        # each value takes a digit and a separator: the file cannot hold that many rows
        raise EOFError(f"snapshot at step {timestep}: the header says {count} rows, more than the rest of the "
                       "file can hold")
    table = Table(names, count, INTEGER_COLUMNS)
    got, stopped = stream.read_rows(table) if count else (0, False)
    if got < count:
        if stopped and not stream.rest_of_line().lstrip().startswith(_ITEM):
            raise ValueError(f"snapshot at step {timestep}: row {got + 1} has fewer than "
                             f"{len(table.names)} values: {stream.rest_of_line()[:80]!r}")
        # The next snapshot starts early, or the file ends (a run still writing, or killed).
        raise EOFError(f"snapshot at step {timestep} has {got} rows, its header says {count}")
    if not stream.peek_item():
        raise ValueError(f"snapshot at step {timestep} has more rows than its header says ({count})")
    return Snapshot(timestep, rows[:, :2].copy(), boundary, table.frame(),
                    rows[:, 2].copy() if triclinic else None)


def _header_int(line: bytes, item: str) -> int:
    try:
        return int(line)
    except ValueError:
        raise ValueError(f"{item} is followed by {line.strip()[:40]!r}, not an integer") from None


def iter_snapshots(path: str | Path) -> Iterator[Snapshot]:
    """Yield the snapshots of a ``dump custom``/``dump atom``/``dump local`` text file.

    Parameters
    ----------
    path : str or Path
        Text dump written by LIGGGHTS (one file, any number of snapshots).

    Yields
    ------
    Snapshot
        In file order. Only one snapshot is held in memory at a time.
    """
    with open(path, "rb") as fh:
        stream = _Stream(fh)
        while (snap := _read_snapshot(stream)) is not None:
            yield snap


def last_snapshot(path: str | Path) -> Snapshot:
    """Return the last complete snapshot of a text dump without parsing the rest.

    The file is scanned backwards in blocks for ``ITEM: TIMESTEP`` at the
    start of a line; if the last snapshot is truncated (a run still
    writing, or killed), the one before it is returned.
    """
    marker = b"ITEM: TIMESTEP"
    reason = None          # why the last snapshot could not be read, for the error message
    with open(path, "rb") as fh:
        end = fh.seek(0, os.SEEK_END)
        while end > 0:
            start = max(0, end - _CHUNK_BYTES)
            fh.seek(start)
            # The overlap lets a marker that straddles ``end`` be found here.
            block = fh.read(end - start + len(marker))
            hit = block.rfind(marker, 0, end - start - 1 + len(marker))
            while hit >= 0:
                if start + hit == 0 or block[hit - 1:hit] == b"\n":
                    fh.seek(start + hit)
                    try:
                        snap = _read_snapshot(_Stream(fh))
                    except (EOFError, ValueError) as exc:
                        snap = None
                        reason = reason or str(exc)
                    if snap is not None:
                        return snap
                hit = block.rfind(marker, 0, hit)
            end = start
    raise ValueError(f"{path}: no complete snapshot found" + (f" (the last one: {reason})" if reason else ""))


# --------------------------------------------------------------------------
# dump local from compute pair/gran/local and wall/gran/local

#: Keywords in the order LIGGGHTS writes them, whatever order the compute lists them in.
LOCAL_KEYWORD_ORDER = ("pos", "vel", "id", "force", "force_normal", "force_tangential", "torque",
                       "torque_normal", "torque_tangential", "history", "contactArea", "delta",
                       "contactPoint", "ms_id", "heatFlux")

_PAIR_NAMES = {
    "pos": ("x1", "y1", "z1", "x2", "y2", "z2"),
    "vel": ("vx1", "vy1", "vz1", "vx2", "vy2", "vz2"),
    "id": ("id1", "id2", "periodic"),
    "force": ("fx", "fy", "fz"),
    "force_normal": ("fnx", "fny", "fnz"),
    "force_tangential": ("ftx", "fty", "ftz"),
    "torque": ("tx", "ty", "tz"),
    "torque_normal": ("tnx", "tny", "tnz"),
    "torque_tangential": ("ttx", "tty", "ttz"),
    "contactArea": ("contact_area",),
    "delta": ("delta",),
    "contactPoint": ("cpx", "cpy", "cpz"),
    "ms_id": ("ms_id1", "ms_id2"),
    "heatFlux": ("heat_flux",),
}

# wall/gran/local writes the contact point where pair/gran/local writes the
# first particle, and mesh/triangle/particle ids in the id slots.
_WALL_NAMES = dict(_PAIR_NAMES, pos=("cpx", "cpy", "cpz", "x", "y", "z"),
                   vel=("wvx", "wvy", "wvz", "vx", "vy", "vz"),
                   id=("mesh_id", "tri_id", "particle_id"),
                   contactPoint=("cpx_unused", "cpy_unused", "cpz_unused"))

#: Keyword sets assumed when the caller gives none, keyed by column count.
#: 22 is srmgen's own set (see the templates); 25 is LIGGGHTS' default output
#: (no keywords) with a 3-value tangential history.
KEYWORDS_BY_COLUMN_COUNT = {
    22: ("pos", "id", "force", "force_normal", "force_tangential", "delta", "contactPoint"),
    25: ("pos", "vel", "id", "force", "torque", "history", "contactArea"),
    12: ("pos", "id", "force"),
    18: ("pos", "id", "force", "force_normal", "force_tangential"),
    19: ("pos", "id", "force", "force_normal", "force_tangential", "delta"),
}


def local_column_names(keywords: Sequence[str], wall: bool = False, history_values: int = 3) -> list[str]:
    """Meaningful column names for a ``compute pair/gran/local`` (or wall) keyword list.

    Parameters
    ----------
    keywords : sequence of str
        The keywords given to the compute, in any order.
    wall : bool
        True for ``compute wall/gran/local``.
    history_values : int
        Number of history values of the contact model (3 for
        ``tangential history``), used only if ``history`` is listed.
    """
    unknown = set(keywords) - set(LOCAL_KEYWORD_ORDER)
    if unknown:
        raise ValueError(f"unknown pair/gran/local keywords: {sorted(unknown)}")
    table = _WALL_NAMES if wall else _PAIR_NAMES
    names: list[str] = []
    for key in LOCAL_KEYWORD_ORDER:
        if key in keywords:
            names.extend(table[key] if key != "history"
                         else tuple(f"history{k + 1}" for k in range(history_values)))
    return names


def contact_table(snapshot: Snapshot, keywords: Sequence[str] | None = None, wall: bool = False,
                  history_values: int = 3) -> pd.DataFrame:
    """Rename the ``c_ID[k]`` columns of a ``dump local`` snapshot to their meaning.

    Parameters
    ----------
    snapshot : Snapshot
        A snapshot from :func:`iter_snapshots` of a ``dump local`` that
        dumps all columns of one ``compute pair/gran/local`` or
        ``wall/gran/local`` in order (``c_ID[1] c_ID[2] ...``).
    keywords : sequence of str, optional
        Keywords of the compute. Inferred from the column count when
        omitted (see :data:`KEYWORDS_BY_COLUMN_COUNT`).
    wall : bool
        True if the compute is ``wall/gran/local``.

    Returns
    -------
    pandas.DataFrame
        Same rows; columns such as ``x1 y1 z1 x2 y2 z2 id1 id2 periodic fx
        fy fz fnx ... delta cpx cpy cpz`` (pair) or ``cpx cpy cpz x y z
        mesh_id tri_id particle_id fx ...`` (wall; the contact point is
        the ``pos`` block, force acts on the particle).
    """
    frame = snapshot.data
    ncols = frame.shape[1]
    if keywords is None:
        if ncols not in KEYWORDS_BY_COLUMN_COUNT:
            raise ValueError(f"cannot infer the compute keywords of a {ncols}-column dump local; "
                             "pass keywords=")
        keywords = KEYWORDS_BY_COLUMN_COUNT[ncols]
    names = local_column_names(keywords, wall=wall, history_values=history_values)
    if len(names) != ncols:
        raise ValueError(f"keywords {list(keywords)} give {len(names)} columns, the dump has {ncols}")
    out = frame.copy()
    out.columns = names
    for name in names:
        if name in INTEGER_COLUMNS:
            out[name] = out[name].to_numpy().astype(np.int64)
    return out.drop(columns=[n for n in names if n.endswith("_unused")])


# --------------------------------------------------------------------------
# meshes and logs

@dataclass(frozen=True)
class TriangleMesh:
    """Triangles of a mesh dump.

    Attributes
    ----------
    points : numpy.ndarray, shape (n, 3)
        Vertex coordinates in the dump's length units.
    triangles : numpy.ndarray, shape (m, 3), int
        Vertex indices of each triangle.
    cell_data : dict of str to numpy.ndarray
        Per-triangle fields of ``dump mesh/vtk`` (``area``, ``meshid``,
        ``normal_stress_average`` ...), each of length m; empty for STL.
    """

    points: np.ndarray
    triangles: np.ndarray
    cell_data: dict

    @property
    def areas(self) -> np.ndarray:
        """Triangle areas, shape (m,), in length units squared."""
        a, b, c = (self.points[self.triangles[:, k]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def read_mesh(path: str | Path) -> TriangleMesh:
    """Read a ``dump mesh/stl`` (ASCII STL) or ``dump mesh/vtk`` (legacy VTK polydata) file."""
    path = Path(path)
    if path.suffix.lower() == ".stl":
        import trimesh          # here: a second of import that the dump readers do not need

        mesh = trimesh.load_mesh(path, file_type="stl", process=False)
        return TriangleMesh(np.asarray(mesh.vertices, dtype=float),
                            np.asarray(mesh.faces, dtype=np.int64), {})
    return _read_legacy_polydata(path)


def _read_legacy_polydata(path: Path) -> TriangleMesh:
    """The ASCII legacy VTK POLYDATA that ``dump mesh/vtk`` writes (meshio cannot read POLYDATA).

    Reads the points, the triangles (VTK 5.1 ``OFFSETS``/``CONNECTIVITY`` or the older
    ``n i j k`` rows) and the ``CELL_DATA`` fields or scalars, by token.
    """
    words = path.read_text().split()
    at = {word: k for k, word in enumerate(words) if word in ("POINTS", "POLYGONS", "CELL_DATA")}
    if "POINTS" not in at or "POLYGONS" not in at:
        raise ValueError(f"{path}: not a legacy VTK POLYDATA file")

    def numbers(start: int, count: int, dtype) -> np.ndarray:
        return np.array(words[start:start + count], dtype=float).astype(dtype)

    k = at["POINTS"]
    points = numbers(k + 3, 3 * int(words[k + 1]), float).reshape(-1, 3)
    k = at["POLYGONS"]
    rows, size = int(words[k + 1]), int(words[k + 2])
    if words[k + 3] == "OFFSETS":
        offsets = numbers(k + 5, rows, np.int64)
        k += 5 + rows
        connectivity = numbers(k + 2, size, np.int64)
        counts = np.diff(offsets)
    else:
        flat = numbers(k + 3, size, np.int64).reshape(rows, -1)
        counts, connectivity = flat[:, 0], flat[:, 1:].ravel()
    if not np.all(counts == 3):
        raise ValueError(f"{path}: only triangle meshes are supported")
    triangles = connectivity.reshape(-1, 3)
    cells: dict[str, np.ndarray] = {}
    if "CELL_DATA" in at:
        k, n = at["CELL_DATA"] + 2, int(words[at["CELL_DATA"] + 1])
        while k < len(words):
            if words[k] == "FIELD":
                k += 3
            elif words[k] == "SCALARS":
                cells[words[k + 1]] = numbers(k + 5, n, float)
                k += 5 + n
            else:               # a FIELD array: name, components, tuples, type, values
                width = int(words[k + 1]) * int(words[k + 2])
                cells[words[k]] = numbers(k + 4, width, float)
                k += 4 + width
    return TriangleMesh(points, triangles, cells)


_THERMO_BLOCK_RE = re.compile(rb"^[ \t]*(Step[ \t][^\n]*)\n(.*?)^Loop time", re.M | re.S)
_NUMERIC_ROW_RE = re.compile(rb"^[ \t]*-?\d+(?:[ \t]+[-+0-9.eEnaifINF]+)*[ \t]*\n", re.M)


def read_log(path: str | Path) -> list[pd.DataFrame]:
    """Every thermo block of a LIGGGHTS log file.

    A block runs from a header line starting with ``Step`` to the
    ``Loop time`` line of that run; lines inside it that are not numeric
    rows (INFO and WARNING messages) are skipped. A run still in progress
    (no ``Loop time`` yet) is returned too.

    Returns
    -------
    list of pandas.DataFrame
        One per ``run``, columns named from the header as LIGGGHTS prints
        it (``Step``, ``KinEng``, ``top[3]`` for ``f_top[3]`` ...).
    """
    text = Path(path).read_bytes()
    matches = list(_THERMO_BLOCK_RE.finditer(text))
    blocks = [(m.group(1), m.group(2)) for m in matches]
    last_end = matches[-1].end() if matches else 0
    unfinished = re.search(rb"^[ \t]*(Step[ \t][^\n]*)\n(.*)\Z", text[last_end:], re.M | re.S)
    if unfinished:
        blocks.append((unfinished.group(1), unfinished.group(2)))
    frames = []
    for header, body in blocks:
        columns = header.decode().split()
        rows = b"".join(_NUMERIC_ROW_RE.findall(body))
        frame = pd.read_csv(io.BytesIO(rows), sep=r"\s+", header=None, names=columns,
                            engine="c") if rows else pd.DataFrame(columns=columns)
        frames.append(frame)
    return frames
