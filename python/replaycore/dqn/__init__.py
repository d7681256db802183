"""Double DQN for replaycore buffers (needs torch: ``pip install replaycore[torch]``).

``train(env, buffer, config, out_dir=...)`` runs one experiment; ``DQNAgent`` is the learner
alone, for use in your own loop.
"""

from replaycore.dqn.agent import DQNAgent, UpdateResult
from replaycore.dqn.config import TrainConfig
from replaycore.dqn.networks import MLP, MinAtarCNN, NatureCNN, make_network
from replaycore.dqn.schedule import LinearSchedule
from replaycore.dqn.trainer import RunResult, train

__all__ = ["DQNAgent", "LinearSchedule", "MLP", "MinAtarCNN", "NatureCNN", "RunResult", "TrainConfig",
           "UpdateResult", "make_network", "train"]
