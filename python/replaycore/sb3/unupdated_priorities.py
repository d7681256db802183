"""A one-time warning for a prioritized buffer that is sampled but never given priorities.

SB3's own algorithms (its DQN, SAC, TD3) never call ``update_priorities``: with one of
replaycore's prioritized buffers every priority then stays at its initial value and sampling is
uniform, with importance weights all 1, while the class name says otherwise.
"""

from __future__ import annotations

import warnings

# Sampling calls with no ``update_priorities`` call before the warning: well past any warm-up
# that samples before its first update, and reached within the first few thousand steps of a
# run that trains every step.
SAMPLES_BEFORE_WARNING = 1000


class UnupdatedPrioritiesWarning(UserWarning):
    """A prioritized replaycore buffer was sampled many times and its priorities never updated."""


class UnupdatedPriorities:
    """Counts a prioritized buffer's sampling calls until its first priority update, and warns
    once when ``SAMPLES_BEFORE_WARNING`` calls pass without one."""

    def __init__(self, buffer_name: str) -> None:
        self.buffer_name = buffer_name
        self.samples = 0
        self.updated = False
        self.warned = False

    def sampled(self) -> None:
        if self.updated or self.warned:
            return
        self.samples += 1
        if self.samples >= SAMPLES_BEFORE_WARNING:
            self.warned = True
            warnings.warn(
                f"{self.buffer_name}: sampled {self.samples} times and its priorities never updated, so it samples "
                "uniformly with every importance weight 1; stock stable-baselines3 algorithms do not call "
                "update_priorities: use replaycore.sb3.DQN, which weights the loss and updates them, or call "
                "replay_buffer.update_priorities(samples.indices, td_errors) after each gradient step",
                UnupdatedPrioritiesWarning,
                stacklevel=4,  # the caller of sample(): sample -> _samples -> sampled
            )

    def updated_priorities(self) -> None:
        self.updated = True
