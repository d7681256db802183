"""A recurrent DQN with R2D2's essentials (Kapturowski et al., 2019) on any replaycore buffer
but TER: learns from ``buffer.sample_sequences(B, length, burn_in)``.

One update on sequences of ``T = burn_in + length`` steps, from each sequence's initial state
(zeros, or the actor's state stored with its first step):

1. the observations ``z = (obs_0, next_obs_0, ..., next_obs_{T-1})`` (``T + 1``; inside an
   episode ``next_obs_j`` is ``obs_{j+1}``, and at its last step it is the final observation a
   truncation bootstraps from) are unrolled by both networks; the first ``burn_in`` steps
   without gradients (R2D2's burn-in), only to bring the state up to date;
2. targets ``y_t`` are :func:`~replaycore.study.dqn.sequence_targets.n_step_sequence_targets`
   for the ``length`` trained steps: n-step double Q (the online network picks the bootstrap
   action, the target network values it) with value rescaling;
3. the loss is the Huber loss of ``Q(z_t, a_t) - y_t`` over the trained steps whose ``mask``
   is true, each sequence weighted by its importance weight, divided by the number of such
   steps. The TD errors go back as sequence priorities
   (``update_sequence_priorities(start, td, mask, eta=0.9)``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn

from replaycore.batch import SequenceBatch
from replaycore.study.dqn.agent import learner_options, network_inputs
from replaycore.study.dqn.online_target import OnlineTargetNetworks
from replaycore.study.dqn.recurrent_network import RecurrentQNetwork
from replaycore.study.dqn.sequence_targets import n_step_sequence_targets

PRIORITY_ETA = 0.9  # R2D2's eta of the sequence priority eta max|td| + (1 - eta) mean|td| (section 2)


class SequenceUpdateResult(NamedTuple):
    loss: float
    td_error: np.ndarray  # float64 (B, length), Q(z_t, a_t) - y_t of the trained steps
    mask: np.ndarray  # bool (B, length): the trained steps that count


class RecurrentDQNAgent(OnlineTargetNetworks):
    """Holds the online and target recurrent networks and the optimiser."""

    online: RecurrentQNetwork
    target: RecurrentQNetwork

    def __init__(
        self,
        network: RecurrentQNetwork,
        n_actions: int,
        *,
        lr: float,
        gamma: float,
        n_step: int,
        burn_in: int,
        optimizer: str = "adam",
        optimizer_options: dict[str, Any] | None = None,
        huber_delta: float = 1.0,
        max_grad_norm: float | None = None,
        value_rescaling: bool = True,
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
        self.n_step = int(n_step)
        self.burn_in = int(burn_in)
        self.huber_delta = float(huber_delta)
        self.value_rescaling = bool(value_rescaling)

    @property
    def state_shape(self) -> tuple[int, int]:
        """The shape of one recurrent state, (2, lstm_size): h and c."""
        return (2, self.online.lstm_size)

    # -- acting ---------------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """The state at an episode's start: zeros, float32 (2, lstm_size)."""
        return np.zeros(self.state_shape, dtype=np.float32)

    def act(
        self, obs: np.ndarray, state: np.ndarray, epsilon: float, rng: np.random.Generator
    ) -> tuple[int, np.ndarray]:
        """Epsilon-greedy action and the state after ``obs``. The network always runs (the state
        must follow every observation); ``rng`` draws one uniform number, and a random action
        only when exploring, as :meth:`DQNAgent.act` does."""
        with torch.inference_mode():
            q, after = self.online(
                torch.as_tensor(obs, device=self.device)[None, None],
                torch.as_tensor(state, device=self.device)[None],
            )
        next_state = after[0].cpu().numpy()
        if rng.random() < epsilon:
            return int(rng.integers(self.n_actions)), next_state
        return int(q[0, 0].argmax().item()), next_state

    # -- learning -------------------------------------------------------------------------
    def loss(
        self, sequences: SequenceBatch, initial_state: np.ndarray | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The loss of ``sequences`` (``burn_in + length`` steps each), the TD errors (B, length)
        of its trained steps and their mask; ``initial_state`` (B, 2, lstm_size) starts every
        row (None: zeros). No step is taken."""
        device, burn_in = self.device, self.burn_in
        obs = torch.as_tensor(sequences.obs, device=device)
        next_obs = torch.as_tensor(sequences.next_obs, device=device)
        observations = torch.cat((obs[:, :1], next_obs), dim=1)  # (B, T + 1, ...)
        batch, steps = obs.shape[:2]
        if not 0 <= burn_in < steps:
            raise ValueError(f"sequences: expected more than burn_in={burn_in} steps per row, got {steps}")
        if initial_state is None:
            start = self.online.initial_state(batch, device)
        else:
            start = torch.as_tensor(initial_state, device=device, dtype=torch.float32)
        with torch.no_grad():
            target_q, _ = self.target(observations, start)
            online_start = start
            if burn_in:
                _, online_start = self.online(observations[:, :burn_in], start)
        online_q, _ = self.online(observations[:, burn_in:], online_start)  # (B, length + 1, A)
        action = torch.as_tensor(sequences.action, device=device)[:, burn_in:].to(torch.int64)
        q = online_q[:, :-1].gather(2, action.unsqueeze(2)).squeeze(2)
        mask = torch.as_tensor(sequences.mask, device=device)[:, burn_in:]
        with torch.no_grad():
            greedy = online_q.argmax(dim=2, keepdim=True)
            bootstrap = target_q[:, burn_in:].gather(2, greedy).squeeze(2)
            target = n_step_sequence_targets(
                torch.as_tensor(sequences.reward, device=device)[:, burn_in:],
                torch.as_tensor(sequences.terminated, device=device)[:, burn_in:],
                torch.as_tensor(sequences.truncated, device=device)[:, burn_in:],
                mask,
                bootstrap,
                gamma=self.gamma,
                n_step=self.n_step,
                value_rescaling=self.value_rescaling,
            )
        td_error = q - target
        elementwise = nn.functional.huber_loss(q, target, reduction="none", delta=self.huber_delta)
        weight = torch.as_tensor(sequences.weight, device=device).to(torch.float32).unsqueeze(1)
        counted = mask.to(torch.float32)
        loss = (weight * counted * elementwise).sum() / counted.sum().clamp(min=1.0)
        return loss, td_error.detach(), mask

    def update(self, sequences: SequenceBatch, initial_state: np.ndarray | None = None) -> SequenceUpdateResult:
        """One gradient step on ``sequences``."""
        loss, td_error, mask = self.loss(sequences, initial_state)
        self._gradient_step(loss)
        return SequenceUpdateResult(
            float(loss.item()), td_error.to(torch.float64).cpu().numpy(), mask.cpu().numpy().astype(bool)
        )


def build_recurrent_agent(env: Any, config: Any, device: Any) -> RecurrentDQNAgent:
    """The recurrent agent a run's ``config`` (``agent="r2d2"``) describes, for ``env``'s
    observation and Discrete action spaces, on ``device``. Seed torch first."""
    shape, n_actions, layer = network_inputs(env, config)
    network = RecurrentQNetwork(config.network, shape, n_actions, lstm_size=config.lstm_size, **layer)
    return RecurrentDQNAgent(
        network,
        n_actions,
        n_step=config.n_step,
        burn_in=config.burn_in,
        **learner_options(config, device),
    )
