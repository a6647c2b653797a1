"""Figures of a sweep's table (matplotlib, PNG): a heatmap of a result over two swept
parameters, or lines over one (one line per value of a third).

Rows may be chosen first (``where``: ``column=value``); the rows that share an ``x`` (and
``y``, ``by``) value are then aggregated (mean, min, max or median, NaN ignored), so a
heatmap over two of three parameters shows, say, the mean margin over the third. Boolean
columns are plotted as 0/1 (the mean is then the share of true). Cells without a value
(failed samples) are left grey. The figure and :class:`PlotReport` say how many of the chosen
samples are shown and how many failed, by status (a mean over the samples that survived the
IK is not a mean over the sweep).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError

_AGG = {"mean": np.nanmean, "min": np.nanmin, "max": np.nanmax, "median": np.nanmedian}


def _table(source: Any) -> tuple[Any, Path]:
    from .storage import read_table

    if hasattr(source, "column_names"):
        return source, Path(".")
    path = Path(source)
    if path.is_file():
        import pyarrow.parquet as pq

        return pq.read_table(path), path.parent
    return read_table(path), path


def _column(table: Any, name: str, what: str) -> list[Any]:
    if name not in table.column_names:
        params = [c for c in table.column_names if not _is_result(c)]
        raise InvalidInputError(
            what, name, f"no such column; parameters: {', '.join(params)}; results: see the table's columns"
        )
    return table.column(name).to_pylist()


def _is_result(name: str) -> bool:
    return name in ("sample", "status", "error") or name.split(".")[0] in (
        "ik",
        "q",
        "kinematics",
        "force_closure",
        "optimization",
        "existence",
        "capacity",
        "min_friction",
    )


def _numeric(values: Sequence[Any], name: str) -> np.ndarray:
    out = np.full(len(values), math.nan)
    for i, v in enumerate(values):
        if v is None:
            continue
        if isinstance(v, (bool, int, float)):
            out[i] = float(v)
        else:
            raise InvalidInputError("--value", name, "must be a numeric or boolean column")
    return out


def _parse_where(table: Any, clauses: Sequence[str]) -> np.ndarray:
    keep = np.ones(table.num_rows, dtype=bool)
    for clause in clauses:
        name, sep, text = clause.partition("=")
        if not sep:
            raise InvalidInputError("--where", clause, "must be COLUMN=VALUE")
        values = _column(table, name.strip(), "--where")
        text = text.strip()
        sample = next((v for v in values if v is not None), None)
        if isinstance(sample, bool):
            target: Any = text.lower() in ("1", "true", "yes")
            keep &= np.array([v == target for v in values])
        elif isinstance(sample, (int, float)):
            try:
                target = float(text)
            except ValueError:
                raise InvalidInputError("--where", clause, f"{name} is numeric") from None
            keep &= np.array([v is not None and math.isclose(v, target, rel_tol=1e-9, abs_tol=1e-12) for v in values])
        else:
            keep &= np.array([str(v) == text for v in values])
    return keep


def _levels(values: Sequence[Any]) -> list[Any]:
    seen = []
    for v in values:
        if v is not None and v not in seen:
            seen.append(v)
    try:
        return sorted(seen)
    except TypeError:
        return seen


def _label(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


#: How the counts name the statuses of failed samples (``handgrasp.sweep.runner``).
STATUS_TEXT = {
    "ik_failed": "IK failed (a finger could not reach the object)",
    "not_in_contact": "not in contact",
    "invalid": "invalid document",
    "error": "error",
}


@dataclass(frozen=True)
class PlotReport:
    """A plot and what it shows: path of the PNG; total: the samples chosen (``where``);
    shown: those with a value; failed: status -> count for the samples that failed (status
    other than ``ok``); without_value: samples that did not fail but have no value (e.g. an
    analysis that failed); created: the folders made for the PNG (outermost first); figure:
    the matplotlib ``Figure``."""

    path: Path
    total: int
    shown: int
    failed: Mapping[str, int]
    without_value: int
    created: tuple[Path, ...] = ()
    figure: Any = None

    @property
    def summary(self) -> str:
        """E.g. ``12 of 18 samples shown; 6 failed: 6 IK failed (a finger could not reach the object)``."""
        text = f"{self.shown} of {self.total} samples shown"
        k = sum(self.failed.values())
        if k:
            parts = [f"{n} {STATUS_TEXT.get(st, st)}" for st, n in self.failed.items()]
            text += f"; {k} failed: " + ", ".join(parts)
        if self.without_value:
            text += f"; {self.without_value} without a value"
        return text


def plot_sweep(
    source: Any,
    x: str,
    value: str,
    y: str | None = None,
    out: str | Path | None = None,
    where: Sequence[str] = (),
    by: str | None = None,
    agg: str = "mean",
    title: str | None = None,
    bins: int | None = None,
) -> Path:
    """Plot ``value`` over ``x`` (and ``y``: a heatmap) from a sweep folder, a results file or
    a ``pyarrow.Table``; returns the PNG's path (:func:`plot_sweep_report`: with the counts)."""
    return plot_sweep_report(source, x, value, y, out, where, by, agg, title, bins).path


def plot_sweep_report(
    source: Any,
    x: str,
    value: str,
    y: str | None = None,
    out: str | Path | None = None,
    where: Sequence[str] = (),
    by: str | None = None,
    agg: str = "mean",
    title: str | None = None,
    bins: int | None = None,
) -> PlotReport:
    """Plot ``value`` over ``x`` (and ``y``: a heatmap) from a sweep folder, a results file or
    a ``pyarrow.Table``; returns the PNG's path and the counts of samples shown and failed
    (also written under the figure). ``bins``: group numeric ``x`` and ``y`` into that many
    equal bins (random samples), each shown at its centre. A missing folder for ``out`` is
    created and reported (``created``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if agg not in _AGG:
        raise InvalidInputError("--agg", agg, f"must be one of {', '.join(_AGG)}")
    table, folder = _table(source)
    keep = _parse_where(table, where)
    xs = _binned(_column(table, x, "--x"), bins)
    vs = _numeric(_column(table, value, "--value"), value)
    ys = _binned(_column(table, y, "--y"), bins) if y else None
    bs = _column(table, by, "--by") if by else None
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        raise InvalidInputError("--where", list(where), "no row matches")
    fold: Any = _AGG[agg]
    statuses = table.column("status").to_pylist() if "status" in table.column_names else [None] * table.num_rows
    failed: dict[str, int] = {}
    for i in rows:
        st = statuses[i]
        if st is not None and st != "ok":
            failed[str(st)] = failed.get(str(st), 0) + 1
    shown = int(np.sum(~np.isnan(vs[rows])))
    without_value = int(rows.size - shown - sum(failed.values()))

    def reduce(sel: np.ndarray) -> float:
        v = vs[sel]
        v = v[~np.isnan(v)]
        return float(fold(v)) if v.size else math.nan

    fixed = [c for c in table.column_names if not _is_result(c) and c not in (x, y, by)]
    varying = [c for c in fixed if len({str(v) for v in np.array(table.column(c).to_pylist(), dtype=object)[rows]}) > 1]
    fig = Figure(figsize=(6.4, 4.8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    x_levels = _levels([xs[i] for i in rows])
    if ys is not None:
        y_levels = _levels([ys[i] for i in rows])
        grid = np.full((len(y_levels), len(x_levels)), math.nan)
        for a, yv in enumerate(y_levels):
            for b, xv in enumerate(x_levels):
                sel = rows[[xs[i] == xv and ys[i] == yv for i in rows]]
                if sel.size:
                    grid[a, b] = reduce(sel)
        import matplotlib

        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#cccccc")
        image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
        fig.colorbar(image, ax=ax, label=value)
        ax.set_xticks(range(len(x_levels)), [_label(v) for v in x_levels], rotation=45 if len(x_levels) > 8 else 0)
        ax.set_yticks(range(len(y_levels)), [_label(v) for v in y_levels])
        ax.set_ylabel(str(y))
        if grid.size <= 150:
            finite = grid[np.isfinite(grid)]
            mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
            for a in range(grid.shape[0]):
                for b in range(grid.shape[1]):
                    if np.isfinite(grid[a, b]):
                        ax.text(
                            b,
                            a,
                            f"{grid[a, b]:.3g}",
                            ha="center",
                            va="center",
                            fontsize=7,
                            color="white" if grid[a, b] < mid else "black",
                        )
    else:
        groups = _levels([bs[i] for i in rows]) if bs is not None else [None]
        numeric_x = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x_levels)
        positions = x_levels if numeric_x else list(range(len(x_levels)))
        for g in groups:
            line = []
            for xv in x_levels:
                sel = rows[[xs[i] == xv and (bs is None or bs[i] == g) for i in rows]]
                line.append(reduce(sel) if sel.size else math.nan)
            ax.plot(positions, line, marker="o", label=None if g is None else f"{by} = {_label(g)}")
        if not numeric_x:
            ax.set_xticks(positions, [_label(v) for v in x_levels])
        if bs is not None:
            ax.legend(fontsize=8)
        ax.set_ylabel(value)
        ax.grid(True, alpha=0.3)
    ax.set_xlabel(x)
    note = f"{agg} over {', '.join(varying)}" if varying else ""
    ax.set_title(title or (value + (f"\n({note})" if note else "")), fontsize=10)
    report = PlotReport(Path("."), int(rows.size), shown, dict(sorted(failed.items())), max(without_value, 0))
    fig.text(0.01, 0.005, report.summary, fontsize=7, ha="left", va="bottom", wrap=True, gid="sample-counts")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    if out is None:
        stem = "-".join(_slug(s) for s in ([value, x] + ([y] if y else []) + ([by] if by else [])))
        out = folder / f"plot-{stem}.png"
    out = Path(out)
    created = []
    parent = out.parent
    while not parent.exists():
        created.append(parent)
        parent = parent.parent
    if parent.is_file() or (out.exists() and out.is_dir()):
        raise InvalidInputError("--out", str(out), f"{parent if parent.is_file() else out} is not a folder for a PNG")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return PlotReport(
        out, report.total, report.shown, report.failed, report.without_value, tuple(reversed(created)), fig
    )


def _binned(values: list[Any], bins: int | None) -> list[Any]:
    """Numeric values replaced by the centre of their bin (``bins`` equal bins over their range)."""
    if not bins:
        return values
    if bins < 1:
        raise InvalidInputError("--bins", bins, "must be >= 1")
    numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not numbers:
        return values
    lo, hi = min(numbers), max(numbers)
    width = (hi - lo) / bins or 1.0
    out = []
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            k = min(int((v - lo) / width), bins - 1)
            v = float(f"{lo + (k + 0.5) * width:.6g}")
        out.append(v)
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.]+", "_", text).strip("_")
