"""Where commands and analysis scripts write their results, checked before any work is done.

By default results go to ``out/<name>/`` under the current folder (``/out/`` is git-ignored in
a checkout), so a run never overwrites the results committed in ``analysis/results`` (the
README cites them). Those are regenerated only on request: ``--update-results`` (or
``--out analysis/results``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..core.exceptions import InvalidInputError

#: The top folder of default outputs, relative to the current folder.
DEFAULT_OUT = Path("out")


def default_output_folder(name: str) -> Path:
    """``out/<name>`` under the current folder."""
    return DEFAULT_OUT / name


def checkout_results_folder() -> Path | None:
    """``analysis/results`` of the source checkout handgrasp runs from; None from an installed wheel."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "analysis").is_dir():
        return root / "analysis" / "results"
    return None


def check_output_folder(folder: str | os.PathLike[str], option: str = "--out") -> Path:
    """``folder`` as a Path when it is, or can be made, a writable folder; else raise
    :class:`InvalidInputError` naming ``option``. Nothing is created here."""
    path = Path(folder)
    if path.exists():
        if not path.is_dir():
            raise InvalidInputError(option, str(path), "is not a folder")
        why = _cannot_write_in(path)
        if why:
            raise InvalidInputError(option, str(path), f"cannot write into this folder ({why})")
        return path
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InvalidInputError(option, str(path), f"cannot create it: {parent} is not a folder")
    why = _cannot_write_in(parent)
    if why:
        raise InvalidInputError(option, str(path), f"cannot create it in {parent} ({why})")
    return path


def _cannot_write_in(folder: Path) -> str:
    """Why no file can be created in ``folder`` ('' when one can): a probe, so that read-only
    file systems and permissions (also for root) are caught alike."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        return err.strerror or str(err)
    return ""


def check_output_file(file: str | os.PathLike[str], option: str) -> Path:
    """``file`` as a Path when it can be written (its folder checked as by :func:`check_output_folder`)."""
    path = Path(file)
    if path.is_dir():
        raise InvalidInputError(option, str(path), "is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise InvalidInputError(option, str(path), "cannot write this file (permission denied)")
    check_output_folder(path.parent if str(path.parent) else Path("."), option)
    return path


def output_folder(
    out: str | os.PathLike[str] | None, name: str, update_results: bool = False, results_subfolder: str = ""
) -> Path:
    """The checked folder of a run: ``out`` when given; ``analysis/results[/results_subfolder]``
    of the checkout with ``update_results``; else ``out/<name>``. Both ``out`` and
    ``update_results`` is an error."""
    if update_results:
        if out is not None:
            raise InvalidInputError("--update-results", str(out), "give --out or --update-results, not both")
        results = checkout_results_folder()
        if results is None:
            raise InvalidInputError(
                "--update-results", True, "needs a source checkout (analysis/results); give --out DIR instead"
            )
        return check_output_folder(results / results_subfolder if results_subfolder else results, "--update-results")
    return check_output_folder(default_output_folder(name) if out is None else out, "--out")


def add_output_arguments(parser: object, name: str, what: str = "results") -> None:
    """Add ``--out DIR`` and ``--update-results`` to an ``argparse`` parser (the analysis scripts)."""
    parser.add_argument(  # type: ignore[attr-defined]
        "--out", type=Path, default=None, metavar="DIR", help=f"folder for the {what} (default out/{name})"
    )
    parser.add_argument(  # type: ignore[attr-defined]
        "--update-results",
        action="store_true",
        help="write into analysis/results of the checkout (the committed results the README cites)",
    )


def shown(path: Path) -> str:
    """``path`` relative to the checkout when inside it, else as given."""
    root = Path(__file__).resolve().parents[2]
    try:
        return str(Path(path).resolve().relative_to(root))
    except ValueError:
        return str(path)


def parsed_output_folder(parser: object, args: object, name: str, results_subfolder: str = "") -> Path:
    """:func:`output_folder` of ``args.out`` and ``args.update_results``; a folder that cannot be
    written ends the script through ``parser.error`` (exit 2, the option named)."""
    try:
        return output_folder(args.out, name, args.update_results, results_subfolder)  # type: ignore[attr-defined]
    except InvalidInputError as err:
        parser.error(str(err))  # type: ignore[attr-defined]
        raise  # pragma: no cover (parser.error exits)
