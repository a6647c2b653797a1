"""Every ```python block of README.md and docs/*.md runs, and prints what its comments promise.

The blocks of one page run in order in one namespace (a page reads as one session). A line
``print(...)  # -> VALUE`` must print exactly VALUE (surrounding spaces ignored). Blocks marked
```python no-run are shown, not run.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

_FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```", re.DOTALL | re.MULTILINE)
_EXPECT = re.compile(r"^(\s*)(print\(.*\))\s*# -> (.*)$")


def python_blocks(text: str) -> list[tuple[int, str]]:
    """``(line number, code)`` of every runnable python block."""
    out = []
    for m in _FENCE.finditer(text):
        if "no-run" in m.group(1):
            continue
        out.append((text[: m.start()].count("\n") + 2, m.group(2)))
    return out


def instrument(code: str) -> str:
    """Turn ``print(X)  # -> V`` into a print whose output is compared with ``V``."""
    lines = []
    for line in code.splitlines():
        m = _EXPECT.match(line)
        if m:
            indent, call, expected = m.groups()
            lines.append(f"{indent}with __capture() as __out: {call}")
            lines.append(f"{indent}__expect(__out.getvalue(), {expected.strip()!r})")
        else:
            lines.append(line)
    return "\n".join(lines) + "\n"


def _capture():
    buffer = io.StringIO()

    @contextlib.contextmanager
    def manager():
        with contextlib.redirect_stdout(buffer):
            yield buffer

    return manager()


def _expect(printed: str, expected: str) -> None:
    assert printed.strip() == expected.strip(), f"printed {printed.strip()!r}, the page says {expected.strip()!r}"


def test_instrument_compares_printed_values() -> None:
    namespace = {"__capture": _capture, "__expect": _expect}
    exec(instrument("print(1 + 1)  # -> 2\n"), namespace)
    with pytest.raises(AssertionError):
        exec(instrument("print(1 + 1)  # -> 3\n"), namespace)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_page_blocks_run(page: Path) -> None:
    blocks = python_blocks(page.read_text(encoding="utf-8"))
    namespace: dict = {"__capture": _capture, "__expect": _expect, "__name__": "__docs__"}
    for line, code in blocks:
        compiled = compile(instrument(code), f"{page.name}:{line}", "exec")
        with contextlib.redirect_stdout(io.StringIO()):
            exec(compiled, namespace)  # noqa: S102 - the documentation's own examples


def test_docs_do_not_point_outside_the_repository() -> None:
    for page in [*PAGES, ROOT / "handgrasp" / "__init__.py"]:
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"\.\./shared|DESIGN\.md", text), page
