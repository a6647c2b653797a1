"""The command line takes its solver names from the backend registry."""

from __future__ import annotations

import argparse

import pytest

import handgrasp.solvers as solvers
from handgrasp.cli import _parser


def _solver_choices(parser: argparse.ArgumentParser, command: str) -> list[str]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    action = next(a for a in sub.choices[command]._actions if "--solver" in a.option_strings)
    return list(action.choices)


@pytest.mark.parametrize("command", ["analyze", "demo", "view"])
def test_solver_choices_follow_the_registry(monkeypatch, command):
    assert _solver_choices(_parser(), command) == list(solvers.BACKENDS)
    monkeypatch.setitem(solvers.BACKENDS, "extra", ("handgrasp.solvers.native", "NativeSolver", "numpy"))
    assert "extra" in _solver_choices(_parser(), command)
