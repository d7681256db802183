"""The optional dependencies: the extra of pyproject.toml that installs each, and the one-line
ImportError that names it.

Every optional module imports its optional dependencies through :func:`require`, so a user
without the extra reads which extra to install, never a bare ``ModuleNotFoundError``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

# Import name -> (distribution name on PyPI, the extra of pyproject.toml that installs it).
EXTRA_OF: dict[str, tuple[str, str]] = {
    "gymnasium": ("gymnasium", "envs"),
    "minigrid": ("minigrid", "envs"),
    "minatar": ("minatar", "envs"),
    "matplotlib": ("matplotlib", "analysis"),
    "tqdm": ("tqdm", "analysis"),
    "torch": ("torch", "torch"),
    "stable_baselines3": ("stable-baselines3", "sb3"),
    "ale_py": ("ale-py", "atari"),
    "ray": ("ray", "ray"),
    "rliable": ("rliable", "torch"),
}


def missing_message(module: str, user: str) -> str:
    """``"<user> needs <distribution>: pip install 'replaycore[<extra>]'"``."""
    distribution, extra = EXTRA_OF[module.split(".")[0]]
    return f"{user} needs {distribution}: pip install 'replaycore[{extra}]'"


def require(module: str, user: str) -> ModuleType:
    """Imports ``module`` for ``user`` (the name of what needs it, as the message shows it).

    An ImportError of the module itself becomes one naming the extra; an ImportError raised
    inside an installed module (a broken install) passes through unchanged.
    """
    try:
        return importlib.import_module(module)
    except ImportError as error:
        top = module.split(".")[0]
        if error.name is not None and error.name.split(".")[0] != top:
            raise
        raise ImportError(missing_message(module, user)) from error
