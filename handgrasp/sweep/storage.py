"""A sweep's results folder: written chunk by chunk, atomically, so that a sweep killed at any
moment resumes where it stopped and ends with the same table.

Layout of ``DIR``::

    sweep.json                    the manifest: spec hash, the spec, sample and chunk counts, columns
    chunks/chunk-000012.parquet   one file per chunk (its rows; the spec hash in its metadata)
    results.parquet               the table: every chunk's rows in sample order (written last)
    results.csv                   the same table as CSV (with --csv)

Every file is written to a temporary name in its folder and renamed into place (``os.replace``
is atomic on one file system): a file that exists is complete. A chunk file is taken as done
when it reads back with the right spec hash and row count; anything else is computed again.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..core.exceptions import HandgraspError

MANIFEST = "sweep.json"
CHUNKS = "chunks"
TABLE = "results.parquet"
CSV = "results.csv"
META_HASH = b"handgrasp.spec_hash"
META_CHUNK = b"handgrasp.chunk"
META_TIMING = b"handgrasp.timing"


class SweepStorageError(HandgraspError):
    """The results folder holds another sweep, or cannot be written."""


def _pa() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise SweepStorageError('sweeps write Parquet tables: pip install "handgrasp[sweep]" (pyarrow)') from err
    return pyarrow


def arrow_type(kind: str) -> Any:
    pa = _pa()
    return {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}[kind]


def schema(columns: Sequence[tuple[str, str]]) -> Any:
    pa = _pa()
    return pa.schema([pa.field(name, arrow_type(kind)) for name, kind in columns])


def rows_to_table(rows: Any, columns: Sequence[tuple[str, str]], spec_hash: str, chunk: int, timing: Mapping) -> Any:
    """A chunk's :class:`~handgrasp.sweep.analyses.Rows` as a ``pyarrow.Table``."""
    pa = _pa()
    arrays = [pa.array(rows.data[name], type=arrow_type(kind)) for name, kind in columns]
    meta = {META_HASH: spec_hash.encode(), META_CHUNK: str(chunk).encode(), META_TIMING: json.dumps(timing).encode()}
    return pa.Table.from_arrays(arrays, schema=schema(columns).with_metadata(meta))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, write) -> None:
    """``write(tmp_path)`` then rename onto ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would hide the results from the group
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


class SweepStore:
    """The results folder of one sweep (identified by its spec hash)."""

    def __init__(self, directory: str | Path, spec_hash: str, n_samples: int, n_chunks: int, chunk_size: int) -> None:
        self.dir = Path(directory)
        self.spec_hash = spec_hash
        self.n_samples = n_samples
        self.n_chunks = n_chunks
        self.chunk_size = chunk_size

    @property
    def chunk_dir(self) -> Path:
        return self.dir / CHUNKS

    def chunk_path(self, chunk: int) -> Path:
        return self.chunk_dir / f"chunk-{chunk:06d}.parquet"

    def expected_rows(self, chunk: int) -> int:
        return min(self.chunk_size, self.n_samples - chunk * self.chunk_size)

    # -- the manifest -----------------------------------------------------------------------

    def open(self, manifest: Mapping[str, Any], overwrite: bool = False) -> None:
        """Create the folder, or check that it holds this sweep (``overwrite``: discard what it holds)."""
        path = self.dir / MANIFEST
        if self.dir.exists() and not self.dir.is_dir():
            raise SweepStorageError(f"{self.dir}: exists and is not a folder")
        if overwrite and self.dir.is_dir():
            self._clear()
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, ValueError) as err:
                raise SweepStorageError(f"{path}: unreadable manifest ({err}); remove it or use --overwrite") from err
            if old.get("spec_hash") != self.spec_hash:
                if not overwrite:
                    why = ""
                    if old.get("chunk_size") not in (None, self.chunk_size):
                        why = f" (it was run with chunk size {old.get('chunk_size')}, this run asks for "
                        why += f"{self.chunk_size})"
                    raise SweepStorageError(
                        f"{self.dir}: holds the results of another sweep spec{why}; "
                        "use another --out, or --overwrite to discard them"
                    )
                self._clear()
        elif self.dir.exists() and any(self.dir.iterdir()) and not overwrite:
            if not (self.dir / CHUNKS).is_dir():
                raise SweepStorageError(
                    f"{self.dir}: not empty and not a sweep folder (no {MANIFEST}); use another --out"
                )
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            self.chunk_dir.mkdir(exist_ok=True)
            if not path.exists():
                text = json.dumps(manifest, indent=1, sort_keys=True, default=str)
                _atomic_write(path, lambda tmp: Path(tmp).write_text(text))
        except OSError as err:
            raise SweepStorageError(f"{self.dir}: cannot write: {err}") from err
        for leftover in self.chunk_dir.glob(".*.tmp"):
            leftover.unlink(missing_ok=True)
        for leftover in self.dir.glob(".*.tmp"):
            leftover.unlink(missing_ok=True)

    def _clear(self) -> None:
        for p in list(self.chunk_dir.glob("*.parquet")) + [self.dir / TABLE, self.dir / CSV, self.dir / MANIFEST]:
            p.unlink(missing_ok=True)

    # -- chunks -----------------------------------------------------------------------------

    def done_chunks(self) -> set[int]:
        """Chunks whose file is complete and belongs to this sweep."""
        pq = _pa().parquet
        done = set()
        for path in self.chunk_dir.glob("chunk-*.parquet"):
            try:
                chunk = int(path.stem.split("-")[1])
                meta = pq.read_metadata(path)
                kv = meta.metadata or {}
                if (
                    kv.get(META_HASH) == self.spec_hash.encode()
                    and int(kv.get(META_CHUNK, b"-1")) == chunk
                    and 0 <= chunk < self.n_chunks
                    and meta.num_rows == self.expected_rows(chunk)
                ):
                    done.add(chunk)
                    continue
            except Exception:  # noqa: BLE001 - an unreadable chunk is computed again
                pass
            path.unlink(missing_ok=True)
        return done

    def write_chunk(self, chunk: int, table: Any) -> None:
        pq = _pa().parquet
        if table.num_rows != self.expected_rows(chunk):
            raise SweepStorageError(f"chunk {chunk}: {table.num_rows} rows, expected {self.expected_rows(chunk)}")
        _atomic_write(self.chunk_path(chunk), lambda tmp: pq.write_table(table, tmp))

    def read_chunks(self, chunks: Iterable[int] | None = None) -> Any:
        pa, pq = _pa(), _pa().parquet
        ids = range(self.n_chunks) if chunks is None else chunks
        tables = [pq.read_table(self.chunk_path(c)) for c in ids]
        table = pa.concat_tables([t.replace_schema_metadata(None) for t in tables])
        return table.replace_schema_metadata({META_HASH: self.spec_hash.encode()})

    def chunk_timings(self) -> list[dict[str, Any]]:
        pq = _pa().parquet
        out = []
        for c in range(self.n_chunks):
            kv = pq.read_metadata(self.chunk_path(c)).metadata or {}
            out.append(json.loads(kv.get(META_TIMING, b"{}")))
        return out

    # -- the table --------------------------------------------------------------------------

    def assemble(self, csv: bool = False) -> Path:
        """Write ``results.parquet`` (and ``results.csv``) from every chunk, in sample order."""
        pq = _pa().parquet
        table = self.read_chunks()
        path = self.dir / TABLE
        _atomic_write(path, lambda tmp: pq.write_table(table, tmp))
        if csv:
            import pyarrow.csv as pacsv

            _atomic_write(self.dir / CSV, lambda tmp: pacsv.write_csv(table, tmp))
        return path


def read_table(directory: str | Path) -> Any:
    """The table of a finished sweep folder (``results.parquet``), or of its chunks so far."""
    pa, pq = _pa(), _pa().parquet
    d = Path(directory)
    if (d / TABLE).is_file():
        return pq.read_table(d / TABLE)
    chunks = sorted((d / CHUNKS).glob("chunk-*.parquet"))
    if not chunks:
        raise SweepStorageError(f"{d}: no sweep results ({TABLE} or {CHUNKS}/) found")
    return pa.concat_tables([pq.read_table(c).replace_schema_metadata(None) for c in chunks])
