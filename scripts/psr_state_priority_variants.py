"""Measures PSR's state-priority alternatives (mean, sum, max of the state's priorities) in the
offline study, with a numpy emulation of the sampler (not the library's C++ PSR, which is
mean only): stratified state draws with P(s) ∝ q_s^alpha, a uniform transition of the state,
weights (|S| P(s))^-beta / max. "emu-mean" checks the emulation against the real "psr".

    python scripts/psr_state_priority_variants.py ENV [SEED]   (docs/analysis.md, Prioritized state replay)
"""

import sys
from types import SimpleNamespace

import numpy as np

from replaycore.study.analysis import study
from replaycore.study.analysis.study import StudyConfig, prepare_env, run_sampler


class EmulatedPSR:
    def __init__(self, real, mode, alpha=0.6, beta=0.4, eps=1e-6, seed=0):
        self.real, self.mode, self.alpha, self.beta, self.eps = real, mode, alpha, beta, eps
        self.has_priorities = True
        n = real.total_added
        self.index = np.arange(n)
        self.keys = real.state_keys(self.index)
        self.actions = real.get(self.index).action
        self.uniq, self.sid = np.unique(self.keys, return_inverse=True)
        self.order = np.argsort(self.sid, kind="stable")
        self.size = np.bincount(self.sid)
        self.start = np.concatenate([[0], np.cumsum(self.size)[:-1]])
        self.p = np.ones(n)  # every transition entered at the running maximum, 1.0
        self.rng = np.random.default_rng(seed)
        self.counts = np.zeros(n, np.int64)

    def _q(self):
        if self.mode == "max":
            return np.maximum.reduceat(self.p[self.order], self.start)
        total = np.bincount(self.sid, self.p, minlength=self.uniq.size)
        return total / self.size if self.mode == "mean" else total

    def sample(self, batch_size):
        leaf = self._q() ** self.alpha
        prob = leaf / leaf.sum()
        cum = np.cumsum(prob)
        u = (np.arange(batch_size) + self.rng.random(batch_size)) / batch_size
        s = np.minimum(np.searchsorted(cum, u * cum[-1], side="right"), prob.size - 1)
        pick = self.order[self.start[s] + np.floor(self.rng.random(batch_size) * self.size[s]).astype(np.int64)]
        np.add.at(self.counts, pick, 1)
        weight = (prob[s] / prob.min()) ** -self.beta
        return SimpleNamespace(index=pick, weight=weight.astype(np.float32))

    def update_priorities(self, index, td):
        self.p[np.asarray(index)] = np.abs(td) + self.eps

    def state_keys(self, index):
        return self.keys[np.asarray(index)]

    def replay_keys(self, kind):
        return self.uniq if kind == "state" else None

    def replay_counts(self, kind):
        if kind == "transition":
            return self.counts
        if kind == "state":
            return np.bincount(self.sid, self.counts, minlength=self.uniq.size).astype(np.int64)
        pair = self.sid.astype(np.int64) * (int(self.actions.max()) + 1) + self.actions
        _, pid = np.unique(pair, return_inverse=True)
        return np.bincount(pid, self.counts).astype(np.int64)


real_fill = study.fill_buffer


def fill(prepared, sampler, seed):
    if sampler.startswith("emu-"):
        return EmulatedPSR(real_fill(prepared, "usr", seed), sampler[4:], seed=seed)
    return real_fill(prepared, sampler, seed)


study.fill_buffer = fill
for mode in ("mean", "sum", "max"):
    study.STUDY_SAMPLERS[f"emu-{mode}"] = ("usr", {})

env = sys.argv[1]
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
config = StudyConfig(transitions=50_000, batches=5_000, batch_size=64, seed=seed)
prepared = prepare_env(env, config)
print(f"{env} seed {seed}: {config}")
print("| sampler | T | S | SA | to 50% | goal | value err. |")
print("|---|---|---|---|---|---|---|")
for sampler in ("usr", "psr", "emu-mean", "emu-sum", "emu-max"):
    r = run_sampler(prepared, sampler, config)
    to50 = r.batches_to_goal_rate(0.5)
    goal = r.goal_rate[-1]
    print(
        f"| {sampler} | {r.stats['transition'].normalized_entropy:.3f} | {r.stats['state'].normalized_entropy:.3f} | "
        f"{r.stats['state_action'].normalized_entropy:.3f} | {to50 if to50 is not None else 'never'} | "
        f"{goal:.2f} | {r.value_error[-1]:.3f} |",
        flush=True,
    )
