"""Outputs are checked before any work, and the committed analysis/results are written only on request."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import handgrasp.bench.runner as runner
from handgrasp.cli import main
from handgrasp.core.exceptions import InvalidInputError
from handgrasp.files.outputs import check_output_folder, checkout_results_folder, output_folder

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ["agreement", "stress", "paper_section5", "sweep_bench", "allegro_sphere_study", "api_speed"]


@pytest.fixture
def blocked(tmp_path) -> Path:
    """A folder that cannot be made, for root too: its parent is a file."""
    (tmp_path / "a_file").write_text("")
    return tmp_path / "a_file" / "results"


def _no_work(*args, **kwargs):
    raise AssertionError("the benchmark ran although its output folder cannot be written")


def test_bench_checks_its_folder_before_the_work(monkeypatch, capsys, blocked):
    monkeypatch.setattr(runner, "run_bench", _no_work)
    assert main(["bench", "--quick", "--out", str(blocked)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(blocked) in err and "internal error" not in err


def test_bench_writes_to_out_bench_by_default(monkeypatch, capsys, tmp_path):
    tiny = runner.BenchConfig(
        sets=((2, "pcwf", "none"),),
        problems=1,
        repeats=1,
        native_repeats=1,
        batch_sizes=(1,),
        margin_problems=1,
        plot=False,
    )
    real = runner.run_bench
    monkeypatch.setattr(runner, "run_bench", lambda quick, progress=None: real(config=tiny))
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--quick"]) == 0
    capsys.readouterr()
    assert (tmp_path / "out" / "bench" / "bench.md").is_file() and (tmp_path / "out" / "bench" / "bench.json").is_file()


def test_bench_update_results_and_out_exclude_each_other(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(runner, "run_bench", _no_work)
    assert main(["bench", "--update-results", "--out", str(tmp_path)]) == 2
    assert "--update-results" in capsys.readouterr().err


def test_output_folder_rules(tmp_path, blocked):
    assert output_folder(None, "stress") == Path("out") / "stress"
    assert output_folder(tmp_path / "new" / "deeper", "stress") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # checked, not created
    with pytest.raises(InvalidInputError) as err:
        check_output_folder(blocked)
    assert err.value.field == "--out"
    with pytest.raises(InvalidInputError):
        check_output_folder(tmp_path / "a_file")  # a file, not a folder
    assert checkout_results_folder() == ROOT / "analysis" / "results"
    results = ROOT / "analysis" / "results"
    assert output_folder(None, "x", update_results=True, results_subfolder="sub") == results / "sub"


@pytest.mark.parametrize("name", SCRIPTS)
def test_scripts_write_elsewhere_by_default(name):
    text = (ROOT / "analysis" / f"{name}.py").read_text()
    doc = text.split('"""')[1]
    assert "--update-results" in doc and f"out/{name}/" in doc
    assert 'ROOT / "analysis" / "results"' not in text and "RESULTS" not in text


@pytest.mark.parametrize("name", SCRIPTS)
def test_scripts_check_their_folder_first(name, blocked):
    option = "--report" if name == "sweep_bench" else "--out"
    done = subprocess.run(
        [sys.executable, str(ROOT / "analysis" / f"{name}.py"), option, str(blocked)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=blocked.parent.parent,
    )
    assert done.returncode == 2, done.stderr
    assert option in done.stderr and "Traceback" not in done.stderr
