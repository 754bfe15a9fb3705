"""The output directory of a sweep: finished blocks as they complete, and the final table.

Layout of ``DIR``::

    manifest.json            spec hash, sizes, status ("running", "complete", "stopped",
                             "incomplete", or "failed" with a "reason" when the sweep or
                             the writing of its outputs stopped on an error), failed blocks
    blocks/block_000000.parquet ...   one file per finished block (written atomically, with
                             the spec hash and the block index in the Parquet metadata)
    runs.parquet, runs.csv   the table (see :func:`write_table`)

A directory that already holds a sweep is only reused with ``resume=True`` (the spec's hash
must match: finished blocks are kept and skipped) or ``overwrite=True`` (its sweep files are
deleted first), so old and new rows are never mixed silently.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any

import pandas as pd  # type: ignore[import-untyped, unused-ignore]
import pyarrow as pa  # type: ignore[import-untyped, unused-ignore]
import pyarrow.parquet as pq  # type: ignore[import-untyped, unused-ignore]

from fxtc._atomic import write_text, write_with
from fxtc.errors import ConfigError
from fxtc.montecarlo.blocks import block_schema, normalize_table
from fxtc.montecarlo.spec import MonteCarloSpec

__all__ = ["OUTPUT_FILES", "BlockStore", "read_table", "write_table"]

#: Files of a sweep directory besides ``blocks/``.
OUTPUT_FILES = (
    "manifest.json",
    "runs.parquet",
    "runs.csv",
    "summary.md",
    "settling_times.png",
    "starts.png",
    "margins.png",
)
_META_HASH = b"fxtc.spec_hash"
_META_BLOCK = b"fxtc.block"
_META_STATUS = b"fxtc.status"


def _atomic_parquet(table: pd.DataFrame, path: Path, meta: dict[bytes, bytes]) -> None:
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}), **meta})
    write_with(path, lambda tmp: pq.write_table(arrow, tmp))


def write_table(table: pd.DataFrame, out: Path, spec: MonteCarloSpec, status: str) -> list[Path]:
    """Write ``runs.parquet`` and ``runs.csv``.

    Parameters
    ----------
    table : pandas.DataFrame
        The runs, in run order.
    out : pathlib.Path
        The sweep directory.
    spec : MonteCarloSpec
        The sweep (its hash goes into the Parquet metadata).
    status : str
        ``"complete"``, ``"stopped"`` or ``"incomplete"`` (Parquet metadata
        ``fxtc.status``; the manifest and the summary say it too).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    meta = {_META_HASH: spec.hash.encode(), _META_STATUS: status.encode()}
    pq_path = out / "runs.parquet"
    _atomic_parquet(table, pq_path, meta)
    csv_path = out / "runs.csv"
    write_with(csv_path, lambda tmp: table.to_csv(tmp, index=False, float_format="%.17g"))
    return [pq_path, csv_path]


def read_table(path: str | Path) -> tuple[pd.DataFrame, dict[str, str]]:
    """Read a ``runs.parquet`` with its fxtc metadata.

    Parameters
    ----------
    path : str or pathlib.Path
        The Parquet file.

    Returns
    -------
    table : pandas.DataFrame
        The runs.
    meta : dict
        ``spec_hash`` and ``status``.
    """
    arrow = pq.read_table(path)
    raw = arrow.schema.metadata or {}
    meta = {
        "spec_hash": raw.get(_META_HASH, b"").decode(),
        "status": raw.get(_META_STATUS, b"").decode(),
    }
    return normalize_table(arrow.to_pandas()), meta


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return (text[0] if text else type(err).__name__)[:120]


def _kind(dtype: Any) -> str:
    """Return the kind of an Arrow column type, as :func:`block_schema` names them."""
    if pa.types.is_boolean(dtype):
        return "boolean"
    if pa.types.is_integer(dtype):
        return "integer"
    if pa.types.is_floating(dtype):
        return "float"
    if pa.types.is_string(dtype) or pa.types.is_large_string(dtype) or pa.types.is_null(dtype):
        return "text"
    return str(dtype)


def _check_schema(schema: Any, expected: dict[str, str], path: Path) -> None:
    """Refuse a block whose columns or their kinds differ from the sweep's."""
    have = {name: _kind(schema.field(name).type) for name in schema.names}
    missing = [c for c in expected if c not in have]
    extra = [c for c in have if c not in expected]
    problem = ""
    if missing:
        problem = f"missing column {missing[0]!r}" + (
            f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        )
    elif extra:
        problem = f"unexpected column {extra[0][:40]!r}" + (
            f" and {len(extra) - 1} more" if len(extra) > 1 else ""
        )
    else:
        for name, kind in expected.items():
            if have[name] != kind:
                problem = f"column {name!r} holds {have[name][:30]}, expected {kind}"
                break
    if problem:
        raise ConfigError(
            f"--resume: {path.name} does not have the columns of this sweep ({problem}); "
            "remove it or use --overwrite",
            field="out",
        )


class BlockStore:
    """Finished blocks of one sweep in a directory.

    Parameters
    ----------
    out : str or pathlib.Path
        The sweep directory (created if missing).
    spec : MonteCarloSpec
        The sweep.
    resume : bool, optional
        Keep the blocks of a previous run of the same sweep.
    overwrite : bool, optional
        Delete the files of a previous sweep in ``out``.

    Raises
    ------
    fxtc.errors.ConfigError
        If ``out`` holds another sweep (or the same one without ``resume``/``overwrite``),
        or a block file that does not belong to this sweep.
    """

    def __init__(
        self,
        out: str | Path,
        spec: MonteCarloSpec,
        *,
        resume: bool = False,
        overwrite: bool = False,
    ) -> None:
        self.out = Path(out)
        self.spec = spec
        self.blocks_dir = self.out / "blocks"
        manifest = self.out / "manifest.json"
        old = self._read_manifest(manifest)
        leftovers = [p.name for p in (self.out / f for f in OUTPUT_FILES[1:3]) if p.exists()] + (
            [self.blocks_dir.name] if self.blocks_dir.exists() else []
        )
        if overwrite:
            self._clear()
        elif old is not None or leftovers:
            old_hash = None if old is None else old.get("spec_hash")
            if not resume:
                raise ConfigError(
                    f"--out {self.out}: holds a sweep already (spec hash {old_hash}, status "
                    f"{None if old is None else old.get('status')}); use --resume or --overwrite",
                    field="out",
                )
            if old_hash != spec.hash:
                raise ConfigError(
                    f"--resume: {self.out} holds another sweep (spec hash {old_hash}, this "
                    f"spec {spec.hash}); use another --out or --overwrite",
                    field="out",
                )
        self.blocks_dir.mkdir(parents=True, exist_ok=True)
        self.failed: dict[int, str] = {}
        self.write_manifest("running")

    @staticmethod
    def _read_manifest(path: Path) -> dict[str, Any] | None:
        if not path.exists():
            return None
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise ConfigError(f"{path}: unreadable manifest: {err}", field="out") from err
        return doc if isinstance(doc, dict) else None

    def _clear(self) -> None:
        for name in OUTPUT_FILES:
            with contextlib.suppress(FileNotFoundError):
                (self.out / name).unlink()
        if self.blocks_dir.exists():
            for p in self.blocks_dir.glob("block_*.parquet*"):
                p.unlink()

    def _path(self, block: int) -> Path:
        return self.blocks_dir / f"block_{block:06d}.parquet"

    def load(self) -> dict[int, pd.DataFrame]:
        """Read the finished blocks.

        Returns
        -------
        dict
            Block index -> table.

        Raises
        ------
        fxtc.errors.ConfigError
            If a block file belongs to another sweep or has the wrong runs.
        """
        out: dict[int, pd.DataFrame] = {}
        expected: dict[str, str] | None = None
        for b in range(self.spec.n_blocks):
            path = self._path(b)
            if not path.exists():
                continue
            if expected is None:
                expected = block_schema(self.spec)
            try:
                arrow = pq.read_table(path)
            except (OSError, ValueError, pa.ArrowException) as err:
                raise ConfigError(
                    f"--resume: {path} is not a readable block: {_first_line(err)}", field="out"
                ) from None
            meta = arrow.schema.metadata or {}
            start, stop = self.spec.block_range(b)
            table = arrow.to_pandas()
            runs = table["run"].tolist() if "run" in table.columns else []
            if meta.get(_META_HASH, b"").decode() != self.spec.hash or runs != list(
                range(start, stop)
            ):
                raise ConfigError(
                    f"--resume: {path} does not belong to this sweep (spec hash {self.spec.hash})",
                    field="out",
                )
            _check_schema(arrow.schema, expected, path)
            out[b] = normalize_table(table)
        return out

    def write_block(self, block: int, table: pd.DataFrame) -> None:
        """Write one finished block atomically.

        Parameters
        ----------
        block : int
            Block index.
        table : pandas.DataFrame
            Its runs.
        """
        meta = {_META_HASH: self.spec.hash.encode(), _META_BLOCK: str(block).encode()}
        _atomic_parquet(table, self._path(block), meta)

    def record_failure(self, block: int, message: str) -> None:
        """Note a failed block in the manifest.

        Parameters
        ----------
        block : int
            Block index.
        message : str
            Why it failed.
        """
        self.failed[block] = message
        self.write_manifest("running")

    def fail(self, err: BaseException) -> None:
        """Mark the sweep ``"failed"`` in the manifest, with the reason (best effort).

        Parameters
        ----------
        err : BaseException
            What stopped the sweep or the writing of its outputs.
        """
        text = " ".join(str(err).split())[:200]
        reason = f"{type(err).__name__}: {text}" if text else type(err).__name__
        with contextlib.suppress(OSError):
            self.write_manifest("failed", reason=reason)

    def write_manifest(self, status: str, **extra: Any) -> None:
        """Write ``manifest.json``.

        Parameters
        ----------
        status : str
            ``"running"``, ``"complete"``, ``"stopped"``, ``"incomplete"`` or ``"failed"``.
        **extra
            More JSON-serialisable entries.
        """
        spec = self.spec
        doc = {
            "spec_hash": spec.hash,
            "source": spec.source,
            "method": spec.method,
            "seed": spec.seed,
            "n_runs": spec.n_runs,
            "block_size": spec.block_size,
            "n_blocks": spec.n_blocks,
            "status": status,
            "failed": {str(k): v for k, v in sorted(self.failed.items())},
            **extra,
        }
        self.out.mkdir(parents=True, exist_ok=True)
        write_text(self.out / "manifest.json", json.dumps(doc, indent=2) + "\n")
