"""A sweep's files, and every write of them (kept in this one module, so that how files are
written is decided in one place).

Beside the rows file ``<stem>.csv`` (``--rows``, default ``<out>/<name>.csv``):

* ``<stem>.csv``: one row per finished run, appended a batch at a time (one ``write``, then
  flushed and ``fsync``-ed), so a kill (SIGKILL, a lost node) keeps every batch written
  before it and tears at most the last line; batches come in the order they finish (each
  in run order); when every run has its row the file is rewritten in run order.
* ``<stem>.sweep.json``: written before the first row: the sha256 of the sweep file and of
  the files it names (base scenario, model), the versions that make the rows, the sweep
  file's text. A resume checks the sweep against it.
* ``<stem>.parquet``: the rows in run order (pyarrow), with the same provenance in the
  file's key-value metadata; written when every run has its row (none while the sweep is
  incomplete, so a Parquet file always holds a whole sweep).

Rows are dicts of ``str``, ``int``, ``float`` and ``bool``; in the CSV a float is written
as its ``repr`` (exact: reading it back gives the same bits), ``""`` stands for "none"
(``first_crossing`` of a run that held its bound; null in Parquet).

Each line of the CSV ends with a ``digest`` cell (not a row's value: absent from the rows
and the Parquet file): BLAKE2b (16 bytes, hex) of every other cell with its column name,
keyed by the sweep's ``sweep_sha256`` (``row_key``). A resume verifies every line against
it, so a row edited by hand, cut short, with its cells moved or its header renamed, or one
copied from the rows of another sweep, is refused in one line naming the line and the run
(the digest guards against accidents and mix-ups, not against someone who recomputes it).
Rows files of format 1 (before the digests) are refused with that said: run such a sweep
afresh.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Optional

from ..errors import PpcError
from ..reading import read_bytes, read_text
from ..sinks.files import AppendFile, commit, remove, temporary_path, writing

__all__ = ["SweepPaths", "RowsJournal", "cell", "row_key", "DIGEST", "read_journal", "read_provenance", "write_provenance", "write_final",
           "PROVENANCE_FORMAT"]

#: What ``<stem>.sweep.json`` says it is (a later change of its layout changes this).
PROVENANCE_FORMAT = "ppc-mujoco sweep rows 2"
#: The formats of earlier versions, and what a resume says about them.
_OLD_FORMATS = {"ppc-mujoco sweep rows 1": "its rows carry no digests, so they cannot be verified"}
#: The CSV's last column: each line's digest (see the module's docstring).
DIGEST = "digest"


@dataclass(frozen=True)
class SweepPaths:
    """The files of one sweep's rows: ``csv`` (the journal), ``provenance`` (json), ``parquet``."""

    csv: Path
    provenance: Path
    parquet: Path

    @classmethod
    def of(cls, rows_path: str | Path) -> SweepPaths:
        p = Path(rows_path)
        stem = p.name.removesuffix(".csv")
        return cls(p, p.with_name(f"{stem}.sweep.json"), p.with_name(f"{stem}.parquet"))


def cell(value: Any) -> str:
    """How ``value`` is written in the CSV: a float as its ``repr`` (round-trips exactly)."""
    return repr(value) if isinstance(value, float) else str(value)


def row_key(provenance: dict[str, Any]) -> bytes:
    """The key of the rows' digests: the sweep's ``sweep_sha256`` (the digest of its files)."""
    return hashlib.sha256(f"ppc-mujoco rows {provenance['sweep_sha256']}".encode()).digest()


def _digest(key: bytes, columns: list[str], cells: list[str]) -> str:
    h = hashlib.blake2b(key=key, digest_size=16)
    for c, text in zip(columns, cells, strict=True):
        h.update(f"{len(c)}:{c}{len(text)}:{text}".encode(errors="surrogatepass"))
    return h.hexdigest()


def _csv_text(rows: Iterable[dict], columns: list[str], header: bool, key: bytes) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    if header:
        w.writerow([*columns, DIGEST])
    for row in rows:
        cells = [cell(row[c]) for c in columns]
        w.writerow([*cells, _digest(key, columns, cells)])
    return buf.getvalue()


def _replace(path: Path, write: Callable[[IO[bytes]], object]) -> None:
    """Write ``path`` through a temporary file beside it (a name of its own, the mode a new
    file gets), renamed over it when complete (``sinks.files``)."""
    tmp = temporary_path(path)
    try:
        with writing(path), open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        commit(tmp, path)
    except BaseException:
        remove(tmp)
        raise


def write_provenance(paths: SweepPaths, provenance: dict[str, Any]) -> None:
    """Write ``<stem>.sweep.json`` (``provenance`` and the format tag)."""
    text = json.dumps({"format": PROVENANCE_FORMAT, **provenance}, indent=1) + "\n"
    _replace(paths.provenance, lambda f: f.write(text.encode()))


#: The provenance's keys a resume reads, and the type of each.
_PROVENANCE_TYPES = {"sweep_sha256": str, "sha256": dict, "runs": int, "ppc_mujoco": str, "compiled_sources": str,
                     "mujoco": str, "numpy": str}


def read_provenance(paths: SweepPaths) -> Optional[dict[str, Any]]:
    """The provenance beside the rows, or None if there is no such file; a file that is not
    one (or of an earlier format, or with a key of the wrong type) raises ``PpcError``."""
    where = paths.provenance
    try:
        doc = json.loads(read_text(where))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as exc:
        cause = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise PpcError(f"{where}: cannot read it ({cause}); resume needs the file the sweep wrote") from None
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if isinstance(fmt, str) and fmt in _OLD_FORMATS:
        raise PpcError(f"{where}: rows written by an earlier ppc-mujoco (format {fmt!r}): {_OLD_FORMATS[fmt]}; "
                       "run the sweep afresh (without --resume)")
    if not isinstance(doc, dict) or fmt != PROVENANCE_FORMAT:
        raise PpcError(f"{where}: not the provenance of a sweep's rows (expected format {PROVENANCE_FORMAT!r})")
    for k, kind in _PROVENANCE_TYPES.items():
        v = doc.get(k)
        if not isinstance(v, kind) or isinstance(v, bool):
            raise PpcError(f"{where}: {k}: expected {'an object' if kind is dict else 'a ' + kind.__name__}, got {v!r:.60}: "
                           "not the file a sweep wrote (run the sweep afresh without --resume)")
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in doc["sha256"].items()):
        raise PpcError(f"{where}: sha256: expected file digests (text), got {doc['sha256']!r:.60}: "
                       "not the file a sweep wrote (run the sweep afresh without --resume)")
    return doc


def read_journal(paths: SweepPaths, key: bytes) -> tuple[list[str], list[list[str]], int]:
    """``(columns, rows as lists of cells, bytes of complete lines)`` of the rows file, each
    line verified against its digest (``key``: ``row_key`` of the provenance) and returned
    without it; a last line without its line end (a write torn by a kill) is left out. No
    file: ``([], [], 0)``. A line that is not what the sweep wrote raises ``PpcError`` naming
    the line (and the run its first cell says)."""
    where = paths.csv
    try:
        data = read_bytes(where, limit=None)
    except FileNotFoundError:
        return [], [], 0
    except OSError as exc:
        raise PpcError(f"{where}: cannot read it: {exc.strerror or exc}") from None
    complete = data.rfind(b"\n") + 1
    refuse = "not rows this sweep wrote (run the sweep afresh without --resume)"
    try:
        text = data[:complete].decode()
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise PpcError(f"{where}: line {line}: not UTF-8 text (byte {data[exc.start]:#04x}): {refuse}") from None
    try:
        lines = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise PpcError(f"{where}: {exc}: {refuse}") from None
    if not lines:
        return [], [], 0
    header, rows = lines[0], lines[1:]
    if not header or header[-1] != DIGEST or len(header) != len(set(header)):
        raise PpcError(f"{where}: line 1: the header does not end with its {DIGEST!r} column (or names a column twice): "
                       f"{refuse}")
    columns = header[:-1]
    cells = []
    for k, row in enumerate(rows):
        run = f" (run {row[0]!r:.30})" if row else ""
        if len(row) != len(header):
            raise PpcError(f"{where}: line {k + 2}{run} has {len(row)} cells, the header {len(header)}: {refuse}")
        if row[-1] != _digest(key, columns, row[:-1]):
            raise PpcError(f"{where}: line {k + 2}{run}: its cells do not match its digest (edited, cut short, moved "
                           f"or from another sweep): {refuse}")
        cells.append(row[:-1])
    return columns, cells, complete


class RowsJournal:
    """The rows file, open for appending whole batches of rows.

    ``start`` begins a new sweep (provenance written, any rows file and Parquet file of an
    earlier sweep at that place replaced); ``reopen`` continues one after its ``complete``
    bytes (a torn last line is cut off first). One sweep at a time writes a rows file
    (``sinks.files.AppendFile``: a second is refused in one line), and a write the system
    refuses leaves the whole rows written before (a ``WriteError`` says so)."""

    def __init__(self, paths: SweepPaths, f: AppendFile, columns: Optional[list[str]], key: bytes):
        self.paths = paths
        self._file = f
        self.columns = columns
        self.key = key

    @classmethod
    def start(cls, paths: SweepPaths, provenance: dict[str, Any]) -> RowsJournal:
        f = AppendFile(paths.csv)
        with writing(paths.parquet):
            paths.parquet.unlink(missing_ok=True)
        write_provenance(paths, provenance)
        return cls(paths, f, None, row_key(provenance))

    @classmethod
    def reopen(cls, paths: SweepPaths, columns: list[str], complete: int, key: bytes) -> RowsJournal:
        f = AppendFile(paths.csv, keep=complete)
        with writing(paths.parquet):
            paths.parquet.unlink(missing_ok=True)
        return cls(paths, f, columns or None, key)

    def append(self, rows: list[dict]) -> None:
        """Append ``rows`` (the header first, the first time) in one write; flush and fsync."""
        if not rows:
            return
        header = self.columns is None
        if self.columns is None:
            self.columns = list(rows[0])
        for row in rows:
            if list(row) != self.columns:
                raise PpcError(f"{self.paths.csv}: run {row.get('run')} has columns {list(row)}, the file {self.columns}")
        self._file.write(_csv_text(rows, self.columns, header, self.key).encode())

    def close(self) -> None:
        self._file.close()

    def discard(self) -> None:
        """Close, and remove the rows file and the provenance ``start`` made (a sweep refused
        before its first row leaves no files)."""
        self.close()
        remove(self.paths.csv)
        remove(self.paths.provenance)


def write_final(paths: SweepPaths, rows: list[dict], provenance: dict[str, Any], *, rewrite_csv: bool) -> None:
    """The finished sweep: the CSV in run order (``rewrite_csv``: only where it is not in run
    order already) and the Parquet file, with ``provenance`` in its metadata."""
    if not rows:
        return
    columns = list(rows[0])
    if rewrite_csv:
        _replace(paths.csv, lambda f: f.write(_csv_text(rows, columns, True, row_key(provenance)).encode()))
    import pyarrow as pa  # noqa: PLC0415 (pyarrow's import costs 0.1 s: only where a sweep ends)
    import pyarrow.parquet as pq  # noqa: PLC0415

    arrays = {c: pa.array([r[c] for r in rows]) for c in columns if c != "first_crossing"}
    if "first_crossing" in columns:  # [s], null where the bound held (a float column even if every run held)
        arrays["first_crossing"] = pa.array([None if r["first_crossing"] == "" else r["first_crossing"] for r in rows],
                                            type=pa.float64())
    table = pa.table({c: arrays[c] for c in columns})
    meta = {k: (v if isinstance(v, str) else json.dumps(v)) for k, v in provenance.items()}
    table = table.replace_schema_metadata({**meta, "format": PROVENANCE_FORMAT})
    _replace(paths.parquet, lambda f: pq.write_table(table, f))
