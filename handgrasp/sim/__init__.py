"""Physics checks of hand grasps in MuJoCo (the optional ``sim`` extra).

A hand grasp document's hand, object and contacts become a MuJoCo scene
(:mod:`handgrasp.sim.scene`; contact models as MuJoCo parameters in
:mod:`handgrasp.sim.contact_model`); its joints are commanded the torques of a contact wrench
(:mod:`handgrasp.sim.commands`), the scene is simulated (:mod:`handgrasp.sim.simulate`), and a
:class:`~handgrasp.sim.result.SimulationResult` says whether the object stays. The command line
is ``handgrasp simulate FILE`` (:mod:`handgrasp.sim.command`). Importing this package costs
nothing: MuJoCo loads with the names below, on first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_LAZY = {
    "SceneOptions": "handgrasp.sim.scene",
    "Scene": "handgrasp.sim.scene",
    "build_scene": "handgrasp.sim.scene",
    "TorqueCommand": "handgrasp.sim.commands",
    "torque_command": "handgrasp.sim.commands",
    "ContactParameters": "handgrasp.sim.contact_model",
    "contact_parameters": "handgrasp.sim.contact_model",
    "simulate": "handgrasp.sim.simulate",
    "simulate_grasp": "handgrasp.sim.simulate",
    "SimulationResult": "handgrasp.sim.result",
    "ContactReading": "handgrasp.sim.result",
    "UnmodeledContact": "handgrasp.sim.result",
    "Trajectory": "handgrasp.sim.result",
    "format_simulation": "handgrasp.sim.result",
    "simulate_file": "handgrasp.sim.command",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'handgrasp.sim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
