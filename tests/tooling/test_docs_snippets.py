"""Every ```python block of the documentation (docs/**/*.md) runs, and every command of its
shell blocks is accepted by what it calls (see "shell blocks" below).

A block runs in a fresh namespace, in a temporary working folder. A block that continues the
page's prose (it uses a ``buffer`` or ``envs`` the page speaks of) gets that context from
``CONTEXT``; a block that trains for minutes, allocates gigabytes or names a GPU runs with the
substitutions in ``SMALLER`` (sizes, steps, the device and paths only, never the calls). A
block that needs an optional package is skipped when the package is missing. Every block must
be listed here or run as is, so a new block is tested from the day it is written.
"""

from __future__ import annotations

import re
import sys

import pytest

from paths import ROOT

DOCS = ROOT / "docs"

_BUFFER = """
import numpy as np
import replaycore as rc
buffer = rc.make_buffer("{kind}", capacity=1_000, obs_shape=(4,), obs_dtype=np.float32, seed=0)
obs, next_obs = np.zeros(4, np.float32), np.ones(4, np.float32)
buffer.add(obs, 1, 0.5, next_obs, False, False)
action, reward, terminated, truncated = 1, 0.5, False, False
td_error = td_errors = np.ones(256)
"""
_PER_BUFFER, _USR_BUFFER = _BUFFER.format(kind="per"), _BUFFER.format(kind="usr")
_CLEANRL = """
import argparse
import gymnasium as gym
import numpy as np
import torch
envs = gym.vector.SyncVectorEnv([lambda: gym.make("CartPole-v1")], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
args = argparse.Namespace(buffer_size=1_000, batch_size=32)
device = "cpu"
obs, _ = envs.reset(seed=0)
actions = np.array([envs.single_action_space.sample()])
real_next_obs, rewards, terminations, truncations, infos = envs.step(actions)
q_network = torch.nn.Linear(4, 2)
"""
_SERVER = """
import numpy as np
obs = next_obs = np.zeros((4, 10, 10, 4), np.uint8)
action, reward = np.zeros(4, np.int64), np.zeros(4, np.float32)
terminated = truncated = np.zeros(4, bool)
td_error = np.ones(32)
"""

# (page, the block's first line) -> code run before it.
CONTEXT = {
    ("guide/adding.md", "buffer.add(obs, action, reward, next_obs, terminated, truncated=False)"): _PER_BUFFER,
    ("guide/adding.md", 'buffer = rc.make_buffer("uer", capacity=1_000_000,'): _PER_BUFFER,
    (
        "guide/samplers.md",
        'buffer = rc.make_buffer("usr", capacity=100_000, obs_shape=(10, 10, 4), seed=0, n_step=3,',
    ): _PER_BUFFER,
    ("guide/checkpoints.md", 'buffer.save("buffer.rcb")'): _USR_BUFFER,
    ("integrations.md", "from replaycore.sb3 import UniformStateReplayBuffer as ReplayBuffer"): _CLEANRL,
    ("integrations.md", "from replaycore.torch_output import sample_torch, batch_to_torch"): _PER_BUFFER,
    ("guide/server.md", "import numpy as np"): _SERVER,
}
# page -> (text in a block, what the test runs instead).
SMALLER = {
    "guide/adding.md": [("capacity=1_000_000", "capacity=1_000")],
    "integrations.md": [
        ("model.learn(100_000)", "model.learn(300)"),
        ("model.learn(20_000)", "model.learn(150)"),
        ("model.learn(5_000)", "model.learn(120)"),
        ("buffer_size=1_000_000", "buffer_size=1_000"),
        ('device="cuda"', 'device="cpu"'),
    ],
    "guide/server.md": [
        ("min_size_to_sample=1_000", "min_size_to_sample=4"),
        ('checkpoint_dir="/shared/replay"', 'checkpoint_dir="replay"'),
        ('device="cuda"', 'device="cpu"'),
        ("actor.run.remote(2_000)", "actor.run.remote(300)"),
        ("range(1_000)", "range(100)"),
    ],
}
# A module a block imports -> the package that provides it, for the skip message.
OPTIONAL = {"stable_baselines3": "stable_baselines3", "ray": "ray", "torch": "torch", "ale_py": "ale_py"}


def blocks() -> list[tuple[str, int, str]]:
    found = []
    for path in sorted(DOCS.rglob("*.md")):
        page = str(path.relative_to(DOCS))
        for number, code in enumerate(re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.DOTALL)):
            found.append((page, number, code))
    return found


def context_for(page: str, code: str) -> str:
    first = code.lstrip().splitlines()[0]
    matches = [setup for (on, start), setup in CONTEXT.items() if on == page and first.startswith(start)]
    return matches[0] if matches else ""


def test_every_listed_context_and_substitution_names_a_block_that_exists():
    codes = blocks()
    for page, start in CONTEXT:
        assert any(on == page and code.lstrip().startswith(start) for on, _, code in codes), (page, start)
    for page, substitutions in SMALLER.items():
        for old, _ in substitutions:
            assert any(on == page and old in code for on, _, code in codes), (page, old)


@pytest.mark.parametrize("page, number, code", blocks(), ids=[f"{page}#{number}" for page, number, _ in blocks()])
def test_the_block_runs(page, number, code, tmp_path, monkeypatch):
    for module, package in OPTIONAL.items():
        if re.search(rf"^\s*(import|from) {module}\b", code, flags=re.MULTILINE) or (
            module == "ale_py" and "make_atari_env" in code
        ):
            pytest.importorskip(package)
    if "stable_baselines3" in code or "replaycore.sb3" in code:
        pytest.importorskip("stable_baselines3")
    if "minatar" in code or 'make_env("breakout"' in code:
        pytest.importorskip("minatar")
    context = context_for(page, code)
    for old, new in SMALLER.get(page, []):
        code = code.replace(old, new)
    monkeypatch.chdir(tmp_path)
    ray = None
    if "import ray" in code:
        ray = pytest.importorskip("ray")
        code = code.replace("ray.init()", "ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)")
    try:
        namespace: dict = {}
        exec(compile(context, f"{page} (context)", "exec"), namespace)
        exec(compile(code, f"docs/{page} block {number}", "exec"), namespace)
    finally:
        if ray is not None and ray.is_initialized():
            ray.shutdown()


# -- shell blocks ------------------------------------------------------------------------------
# A ```bash (or untagged) block runs for hours or installs packages, so each of its commands is
# run up to the point where it would start working: a `replaycore` command is parsed by the
# command line itself, a `python -m MODULE` or `python FILE.py` runs until its argument parser
# has accepted the arguments, a `pip install` names extras the package has, a `bash FILE` names a
# file that exists. Commands of other tools (cmp, git) are named in OTHER_TOOLS.
OTHER_TOOLS = {"cmp"}
NOT_OURS = {"pytest"}  # python -m pytest: its own options, run by the test suite itself


class _Parsed(Exception):
    """Raised in place of a script's work once its arguments parsed."""


def shell_commands() -> list[tuple[str, str]]:
    """(page, command) for every command line of the docs' shell blocks: continuation lines
    joined, comments and environment assignments dropped, ``a && b`` split."""
    found = []
    for path in sorted(DOCS.rglob("*.md")):
        page = str(path.relative_to(DOCS))
        blocks_ = re.findall(r"^```(\w*)\n(.*?)^```", path.read_text(), flags=re.DOTALL | re.MULTILINE)
        for language, code in blocks_:
            if language not in ("", "bash", "sh", "shell"):
                continue
            for line in code.replace("\\\n", " ").splitlines():
                for command in re.split(r"&&|;", re.sub(r"(^|\s)#.*", "", line)):
                    command = re.sub(r"^(\w+=\S+\s+)+", "", command.strip())
                    if command:
                        found.append((page, command))
    return found


def _extras() -> set[str]:
    text = (ROOT / "pyproject.toml").read_text()
    section = text[text.index("[project.optional-dependencies]") :].split("\n[", 1)[0]
    return set(re.findall(r"^([\w-]+) = ", section, flags=re.MULTILINE))


def _parse_only(run, argv: list[str], monkeypatch) -> None:
    """Runs ``run`` (a script or module as ``__main__``, with ``argv``, in the repository's
    root, where the docs' paths start) until its argument parser accepted the arguments; an
    argument it refuses fails the test. A script that reads ``sys.argv`` itself runs to its end
    (bench.report, which prints a table)."""
    import argparse
    import sys

    parse_args = argparse.ArgumentParser.parse_args

    def parse_then_stop(parser, args=None, namespace=None):
        raise _Parsed(parse_args(parser, args, namespace))

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_then_stop)
    monkeypatch.setattr(sys, "argv", argv)
    monkeypatch.syspath_prepend(str(ROOT))
    monkeypatch.chdir(ROOT)
    try:
        run()
    except _Parsed:
        pass


@pytest.mark.parametrize("page, command", shell_commands(), ids=[f"{p}: {c[:60]}" for p, c in shell_commands()])
def test_the_shell_command_is_accepted(page, command, monkeypatch):
    import runpy
    import shlex

    words = shlex.split(command)
    tool, args = words[0], words[1:]
    if tool == "replaycore" or words[:3] == ["python", "-m", "replaycore"]:
        from replaycore.study.cli import build_parser

        argv = args if tool == "replaycore" else words[3:]
        build_parser().parse_args(argv)  # SystemExit(2), naming the argument, when it does not parse
    elif tool == "python" and args[0] == "-m":
        module = args[1]
        if module in NOT_OURS:
            return
        if module.startswith("bench."):
            pytest.importorskip("torch")
        # runpy runs a fresh copy of the module as __main__; one an earlier test imported would
        # stay beside it (runpy warns so), so it is set aside for the test and restored after.
        monkeypatch.delitem(sys.modules, module, raising=False)
        _parse_only(
            lambda: runpy.run_module(module, run_name="__main__", alter_sys=True), [module, *args[2:]], monkeypatch
        )
    elif tool == "python":
        script = ROOT / args[0]
        assert script.is_file(), f"{page}: {args[0]} does not exist"
        _parse_only(lambda: runpy.run_path(str(script), run_name="__main__"), [str(script), *args[1:]], monkeypatch)
    elif tool == "pip":
        assert args[0] == "install", command
        for spec in args[1:]:
            extras = re.fullmatch(r"(?:\.|replaycore)\[([\w,-]+)\]", spec)
            if extras:
                assert set(extras.group(1).split(",")) <= _extras(), f"{page}: {spec} names an extra the package lacks"
    elif tool == "bash":
        assert (ROOT / args[0]).is_file(), f"{page}: {args[0]} does not exist"
    else:
        assert tool in OTHER_TOOLS, f"{page}: {command!r} runs a tool this test does not know"
