"""Double DQN (van Hasselt et al., 2016) on any replaycore buffer.

One update: ``a* = argmax_a Q_online(s', a)``, target ``y = r + discount (1 - terminated)
Q_target(s', a*)``, where ``discount`` is the batch's (``gamma**m`` for an ``m``-step return
``r`` with bootstrap ``s' = s_{t+m}``; ``gamma`` for one-step rows and for a batch without
one), loss ``mean_i w_i * huber(Q_online(s_i, a_i) - y_i)`` where ``w`` is the
batch's importance weights (all 1 for buffers without a correction). The returned TD errors
go back to the buffer as priorities; the target network is a hard copy made by
:meth:`sync_target`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Optional, Union

import numpy as np
import torch
from torch import nn

from replaycore.batch import Batch
from replaycore.study.dqn.environment import input_offset, input_scale
from replaycore.study.dqn.online_target import OnlineTargetNetworks
from replaycore.study.dqn.networks import make_network

if TYPE_CHECKING:
    from replaycore.torch_output import TorchBatch

# numpy batches, or torch ones from ``buffer.sample(B, device=...)``: both are accepted.
AnyBatch = Union[Batch, "TorchBatch"]
# obs, action, reward, next_obs, terminated, weight and discount (None: one-step rows) on the device.
BatchTensors = tuple[
    torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, Optional[torch.Tensor]
]


class UpdateResult(NamedTuple):
    loss: float
    td_error: np.ndarray  # float64 (B,), Q(s, a) - y, for update_priorities


class DQNAgent(OnlineTargetNetworks):
    """Holds the online and target networks and the optimiser.

    Parameters
    ----------
    network:
        Maps a batch of observations (as the buffer stores them) to Q-values (B, n_actions).
    n_actions:
        Size of the discrete action space.
    optimizer:
        ``"adam"`` or ``"rmsprop"``; ``optimizer_options`` go to its constructor.
    """

    def __init__(
        self,
        network: nn.Module,
        n_actions: int,
        *,
        lr: float,
        gamma: float,
        optimizer: str = "adam",
        optimizer_options: dict[str, Any] | None = None,
        huber_delta: float = 1.0,
        max_grad_norm: float | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        super().__init__(
            network,
            lr=lr,
            optimizer=optimizer,
            optimizer_options=optimizer_options,
            max_grad_norm=max_grad_norm,
            device=device,
        )
        self.n_actions = int(n_actions)
        self.gamma = float(gamma)
        self.huber_delta = float(huber_delta)

    # -- acting ---------------------------------------------------------------------------
    def greedy_action(self, obs: np.ndarray) -> int:
        with torch.inference_mode():
            q = self.online(torch.as_tensor(obs, device=self.device).unsqueeze(0))
        return int(q.argmax(dim=1).item())

    def act(self, obs: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
        """Epsilon-greedy. Draws exactly one uniform number (and a random action only when
        exploring), so a seeded ``rng`` gives the same sequence whatever the network says."""
        if rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        return self.greedy_action(obs)

    # -- learning -------------------------------------------------------------------------
    def _tensors(self, batch: AnyBatch) -> BatchTensors:
        device = self.device
        return (
            torch.as_tensor(batch.obs, device=device),
            torch.as_tensor(batch.action, device=device),
            torch.as_tensor(batch.reward, device=device),
            torch.as_tensor(batch.next_obs, device=device),
            torch.as_tensor(batch.terminated, device=device),
            torch.as_tensor(batch.weight, device=device),
            None if batch.discount is None else torch.as_tensor(batch.discount, device=device),
        )

    def loss(self, batch: AnyBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """The importance-weighted Huber loss of ``batch`` and its TD errors (no step taken)."""
        obs, action, reward, next_obs, terminated, weight, discount = self._tensors(batch)
        q = self.online(obs).gather(1, action.view(-1, 1)).squeeze(1)
        with torch.no_grad():
            best_next = self.online(next_obs).argmax(dim=1, keepdim=True)
            next_q = self.target(next_obs).gather(1, best_next).squeeze(1)
            # float32 discount rows equal self.gamma as torch rounds it for a float32 product.
            factor = self.gamma if discount is None else discount
            target = reward + factor * (~terminated).to(torch.float32) * next_q
        td_error = q - target
        elementwise = nn.functional.huber_loss(q, target, reduction="none", delta=self.huber_delta)
        return (weight * elementwise).mean(), td_error.detach()

    def update(self, batch: AnyBatch) -> UpdateResult:
        """One gradient step on ``batch``."""
        loss, td_error = self.loss(batch)
        self._gradient_step(loss)
        return UpdateResult(float(loss.item()), td_error.to(torch.float64).cpu().numpy())


def network_inputs(env: Any, config: Any) -> tuple[tuple[int, ...], int, dict[str, Any]]:
    """What ``env``'s spaces and a run's ``config`` fix of a Q-network, shared by the
    feed-forward and the recurrent agent: the observation shape, the number of actions, and the
    keyword arguments of the input layer (the config's scale, else the observation space's)."""
    space = env.observation_space
    layer = {
        "input_scale": config.input_scale if config.input_scale is not None else input_scale(space),
        "hidden_size": config.hidden_size,
        "input_offset": input_offset(space, config.center_input),
    }
    return tuple(int(d) for d in space.shape), int(env.action_space.n), layer


def learner_options(config: Any, device: Any) -> dict[str, Any]:
    """The learner arguments a run's ``config`` fixes, shared by both agents."""
    return {
        "lr": config.lr,
        "gamma": config.gamma,
        "optimizer": config.optimizer,
        "optimizer_options": config.optimizer_options,
        "huber_delta": config.huber_delta,
        "max_grad_norm": config.max_grad_norm,
        "device": device,
    }


def build_agent(env: Any, config: Any, device: Any) -> DQNAgent:
    """The DQN agent a run's ``config`` (a :class:`~replaycore.study.dqn.config.TrainConfig`)
    describes, for ``env``'s observation and Discrete action spaces, on ``device``: the one
    construction the trainer, the Ape-X learner and its actors share. Seed torch first."""
    shape, n_actions, layer = network_inputs(env, config)
    network = make_network(config.network, shape, n_actions, **layer)
    return DQNAgent(network, n_actions, **learner_options(config, device))
