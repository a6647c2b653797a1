"""What an installed wheel holds: the three-finger hand's URDF and the example grasps.

``test_wheel_installs_and_runs`` builds a wheel of the tree, installs it without dependencies
into a fresh venv that sees the system's packages (numpy, Pinocchio, ...), and from another
folder runs ``handgrasp analyze`` on a ``three_finger_hand`` document and ``handgrasp demo``.
It needs ``wheel`` (in the ``test`` extra) unless setuptools has ``bdist_wheel`` itself.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_packaged_example_grasps_are_the_checkout_ones():
    from handgrasp.files.examples import EXAMPLE_GRASPS, example_grasp_names

    checkout = sorted((ROOT / "examples" / "grasps").glob("*.json"))
    assert [p.stem for p in checkout] == list(example_grasp_names())
    for path in checkout:
        assert (EXAMPLE_GRASPS / path.name).read_bytes() == path.read_bytes(), (
            f"handgrasp/data/grasps/{path.name} differs from examples/grasps/{path.name}: copy it over"
        )


def test_package_data_patterns_cover_the_data():
    text = (ROOT / "pyproject.toml").read_text()
    assert '"hand/urdf/*.urdf"' in text and '"data/grasps/*.json"' in text


DOCUMENT = """\
hand: three_finger_hand
posture: [0, 0, 0, 0, 0, 0, 0, 0, 0]
object: {type: sphere, radius: 0.03, position: [0, 0, 0.12], mass: 0.1}
contacts: [{finger: f0, mu: 0.5}, {finger: f1, mu: 0.5}, {finger: f2, mu: 0.5}]
"""


@pytest.mark.slow
def test_wheel_installs_and_runs(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["NUMBA_DISABLE_JIT"] = "1"  # a fresh install would compile the kernels first (~20 s): not the point here
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"

    def run(*command, cwd=tmp_path, timeout=120):
        done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        assert done.returncode == 0, f"{' '.join(map(str, command))}\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
        return done.stdout

    # build from a copy of the package sources (no stale build/ of the checkout)
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "handgrasp", src / "handgrasp", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    dist = tmp_path / "dist"
    run(sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist), str(src))
    (wheel,) = dist.glob("handgrasp-*.whl")

    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", "--system-site-packages", str(venv))
    python = venv / "bin" / "python"
    run(str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel))

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = run(str(python), "-c", "import handgrasp; print(handgrasp.__file__)", cwd=elsewhere)
    assert Path(where.strip()).is_relative_to(venv), where  # the wheel's copy, not the checkout's

    (elsewhere / "three.yaml").write_text(DOCUMENT)
    out = run(str(venv / "bin" / "handgrasp"), "analyze", "three.yaml", cwd=elsewhere)
    assert "force closure : yes" in out and "f0_j1" in out
    out = run(str(venv / "bin" / "handgrasp"), "demo", cwd=elsewhere)
    assert out.count("(solver:") == 6 and str(venv) in out  # the packaged example grasps
