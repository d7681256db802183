"""Drop-in replaycore replay buffers for stable-baselines3 and CleanRL-style scripts.

Needs stable-baselines3, the ``sb3`` extra (its install, CPU-only torch first where there is no
GPU, is in the integrations guide)::

    from replaycore.sb3 import DQN, UniformStateReplayBuffer

    model = DQN("MlpPolicy", env, replay_buffer_class=UniformStateReplayBuffer,
                replay_buffer_kwargs=dict(encoder=replaycore.ExactHash()))

In a CleanRL-style script, replace ``stable_baselines3.common.buffers.ReplayBuffer`` with any
of the buffer classes; the constructor and ``add``/``sample`` calls stay as they are.
"""

from replaycore._extras import require

require("stable_baselines3", "replaycore.sb3")

from replaycore.sb3.base import ReplaycoreReplayBuffer  # noqa: E402
from replaycore.sb3.buffers import SB3_BUFFERS  # noqa: E402

# BEGIN GENERATED: imports (scripts/generate.py, one class per row of replaycore.SAMPLERS)
from replaycore.sb3.buffers import (  # noqa: E402
    UniformReplayBuffer,
    PrioritizedReplayBuffer,
    TopologicalReplayBuffer,
    UniformStateReplayBuffer,
    UniformStateActionReplayBuffer,
    PrioritizedStateReplayBuffer,
)

# END GENERATED
from replaycore.sb3.dqn import DQN  # noqa: E402
from replaycore.sb3.her import HerReplayBuffer  # noqa: E402
from replaycore.sb3.samples import WeightedDictReplayBufferSamples, WeightedReplayBufferSamples  # noqa: E402

__all__ = [
    "DQN",
    "HerReplayBuffer",
    "SB3_BUFFERS",
    "ReplaycoreReplayBuffer",
    "WeightedDictReplayBufferSamples",
    "WeightedReplayBufferSamples",
    # BEGIN GENERATED: names (scripts/generate.py)
    "UniformReplayBuffer",
    "PrioritizedReplayBuffer",
    "TopologicalReplayBuffer",
    "UniformStateReplayBuffer",
    "UniformStateActionReplayBuffer",
    "PrioritizedStateReplayBuffer",
    # END GENERATED
]
