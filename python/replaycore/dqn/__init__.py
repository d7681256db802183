"""Double DQN for replaycore buffers (needs torch: ``pip install replaycore[torch]``).

``train(env, buffer, config, out_dir=...)`` runs one experiment; ``DQNAgent`` is the learner
alone, for use in your own loop. Names load lazily, so ``replaycore.dqn.config`` (and the
CLI's ``--help``) work without importing torch.
"""

from __future__ import annotations

import importlib
from typing import Any

from replaycore._extras import require

_EXPORTS = {
    "DQNAgent": "replaycore.dqn.agent",
    "UpdateResult": "replaycore.dqn.agent",
    "TrainConfig": "replaycore.dqn.config",
    "LinearSchedule": "replaycore.dqn.schedule",
    "MLP": "replaycore.dqn.networks",
    "MinAtarCNN": "replaycore.dqn.networks",
    "NatureCNN": "replaycore.dqn.networks",
    "make_network": "replaycore.dqn.networks",
    "RunResult": "replaycore.dqn.trainer",
    "train": "replaycore.dqn.trainer",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'replaycore.dqn' has no attribute {name!r}") from None
    if module != "replaycore.dqn.config":  # TrainConfig alone works without torch
        require("torch", f"replaycore.dqn.{name}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
