"""dhkin: kinematics of serial manipulators in the Denavit–Hartenberg convention.

Forward kinematics (seed chapter 3), inverse kinematics in closed form and
numerically (chapter 4), symbolic derivations, DH frame assignment, URDF import
and pictures. Angles are radians; a DH row is ``(a, alpha, d, theta)``.

>>> import dhkin
>>> robot = dhkin.models.planar_elbow(a1=1.0, a2=1.0)
>>> robot.fk([0.0, 0.0])[:3, 3].round(12)
array([2., 0., 0.])
"""

from __future__ import annotations

import importlib
from typing import Any

from dhkin.errors import (
    DHKinError,
    DHKinWarning,
    InvalidPoseError,
    NoClosedFormError,
    NotDHError,
    RobotDefinitionError,
    UnitWarning,
)
from dhkin.joints import Convention, Prismatic, Revolute
from dhkin.robot import Robot

__version__ = "0.1.0"

__all__ = [
    "Convention",
    "DHKinError",
    "DHKinWarning",
    "InvalidPoseError",
    "NoClosedFormError",
    "NotDHError",
    "PathResult",
    "Prismatic",
    "Revolute",
    "Robot",
    "RobotDefinitionError",
    "UnitWarning",
    "__version__",
    "batch",
    "compilation",
    "compile",
    "dask",
    "frames",
    "from_urdf",
    "ik",
    "load",
    "models",
    "path",
    "playground",
    "plot",
    "plot_path",
    "plot_reachability",
    "plot_solutions",
    "plot_workspace",
    "save",
    "symbolic",
    "transforms",
    "viewer",
]

# Submodules and functions reached lazily, so that `import dhkin` stays light
# (no SymPy, matplotlib or URDF parser until they are used). The figures live in
# `dhkin.plotting`, so that the function `dhkin.plot` is never shadowed by a module.
_SUBMODULES = {
    "batch", "compilation", "dask", "files", "frames", "ik", "models", "path", "playground",
    "symbolic", "transforms", "urdf", "viewer",
}
_FUNCTIONS = {
    "compile": ("dhkin.compilation", "compile"),
    "PathResult": ("dhkin.ik.path", "PathResult"),
    "load": ("dhkin.files", "load"),
    "save": ("dhkin.files", "save"),
    "from_urdf": ("dhkin.urdf", "from_urdf"),
    "plot": ("dhkin.plotting", "plot"),
    "plot_workspace": ("dhkin.plotting", "plot_workspace"),
    "plot_solutions": ("dhkin.plotting", "plot_solutions"),
    "plot_path": ("dhkin.plotting", "plot_path"),
    "plot_reachability": ("dhkin.plotting", "plot_reachability"),
}


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"dhkin.{name}")
    if name in _FUNCTIONS:
        module, attribute = _FUNCTIONS[name]
        return getattr(importlib.import_module(module), attribute)
    raise AttributeError(f"module 'dhkin' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
