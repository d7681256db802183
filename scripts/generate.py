"""Writes what is derived from the two tables: the samplers (``replaycore.SAMPLERS``,
python/replaycore/buffers/registry.py) and the options (``replaycore.buffers.options.OPTIONS``,
the core's ``kOptions``).

    python scripts/generate.py          # rewrite every generated region
    python scripts/generate.py --check  # exit 1, naming the stale files, when a region is not current

Each file keeps its hand-written text; the generator owns only the lines between a
``BEGIN GENERATED: <region>`` marker and the next ``END GENERATED`` marker (``#`` comments in
Python and YAML, ``<!-- -->`` in Markdown), and writes them at the marker's indentation.
tests/tooling/test_generated.py runs the check.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Callable

from replaycore._extension import _core
from replaycore.buffers.options import OPTIONS
from replaycore.buffers.prioritized import PrioritizedReplay
from replaycore.buffers.registry import SAMPLERS, SamplerRow

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"^(?P<indent>\s*)(?:#|<!--) BEGIN GENERATED: (?P<region>[\w-]+)")
END = re.compile(r"^\s*(?:#|<!--) END GENERATED")

# Options every sampler reads, which the tables state once rather than on every row.
EVERY = tuple(name for name, option in OPTIONS.items() if set(option.samplers) == set(_core.SAMPLERS))
PER_OPTIONS = tuple(name for name in PrioritizedReplay.option_names() if name not in EVERY)


def _shown(name: str) -> str:
    """An option's default as the library states it (sampler names by their short name)."""
    row = next(row for row in SAMPLERS if name in row.cls.option_names())
    value = row.cls.shown_defaults.get(name, OPTIONS[name].default)
    return f'"{value}"' if isinstance(value, str) else repr(value).replace("e-0", "e-")


def _own_options(row: SamplerRow) -> tuple[str, ...]:
    return tuple(name for name in row.cls.option_names() if name not in EVERY)


def _option_list(row: SamplerRow, defaults: bool) -> str:
    """The options a row reads beyond every buffer's: PER's named once as "PER's"."""
    own = _own_options(row)
    shown = [f"`{name}={_shown(name)}`" if defaults else f"`{name}`" for name in own]
    if row.cls is not PrioritizedReplay and set(PER_OPTIONS) <= set(own):
        shown = ["PER's"] + [s for name, s in zip(own, shown) if name not in PER_OPTIONS]
    return ", ".join(shown)


def _keyed(row: SamplerRow) -> bool:
    """Whether the sampler draws by state key, so takes an ``encoder``."""
    return row.cls.draws_by_state()


def _sb3_name(row: SamplerRow) -> str:
    return f"{row.cls.__name__}Buffer"


def _sorted_modules() -> list[SamplerRow]:
    return sorted(SAMPLERS, key=lambda row: row.cls.__module__)


# -- Python ------------------------------------------------------------------------------
def stub_options() -> list[str]:
    kinds = {"real": "_Float", "integer": "_Int", "choice": "str"}
    lines = []
    for name, option in OPTIONS.items():
        default = f'"{option.default}"' if isinstance(option.default, str) else repr(option.default)
        lines.append(f"{name}: {kinds[option.type]} = {default},")
    return lines


def buffer_imports() -> list[str]:
    return [f"from {row.cls.__module__} import {row.cls.__name__}" for row in _sorted_modules()]


def class_names() -> list[str]:
    return [f'"{row.cls.__name__}",' for row in SAMPLERS]


def package_imports() -> list[str]:
    return ["from replaycore.buffers import (", *[f"    {row.cls.__name__}," for row in SAMPLERS], ")", ""]


def sb3_classes() -> list[str]:
    lines: list[str] = []
    for row in SAMPLERS:
        options = [f"``{name}``" for name in _own_options(row)] + (["``encoder``"] if _keyed(row) else [])
        doc = f"{row.label} (:class:`replaycore.{row.cls.__name__}`): {row.summary}"
        doc += f"; options {', '.join(options)}." if options else "."
        if row.prioritized:
            doc += " Use :class:`replaycore.sb3.DQN` to weight the loss and update priorities."
        lines += ["", "", f"class {_sb3_name(row)}(ReplaycoreReplayBuffer):"]
        lines += _docstring(doc, indent=4, width=120)
        lines += ["", f"    replaycore_class = {row.cls.__name__}"]
    lines += ["", "", "_CLASSES: dict[str, type[ReplaycoreReplayBuffer]] = {"]
    lines += [f'    "{row.name}": {_sb3_name(row)},' for row in SAMPLERS]
    lines += ["}"]
    return lines[2:]  # the region starts after two blank lines of its own


def _docstring(text: str, indent: int, width: int) -> list[str]:
    pad = " " * indent
    words, lines, line = text.split(), [], pad + '"""'
    for word in words:
        if len(line) + 1 + len(word) > width - 3 and line.strip() != '"""':
            lines.append(line)
            line = pad + word
        else:
            line += ("" if line.endswith('"""') else " ") + word
    lines.append(line + '"""')
    return lines


def sb3_imports() -> list[str]:
    return [
        "from replaycore.sb3.buffers import (  # noqa: E402",
        *[f"    {_sb3_name(row)}," for row in SAMPLERS],
        ")",
        "",
    ]


def sb3_class_names() -> list[str]:
    return [f'"{_sb3_name(row)}",' for row in SAMPLERS]


# -- Markdown ----------------------------------------------------------------------------
def readme_samplers() -> list[str]:
    lines = ["| name | class | samples |", "|---|---|---|"]
    return lines + [f"| `{row.name}` | `{row.cls.__name__}` | {row.draws} |" for row in SAMPLERS]


def readme_options() -> list[str]:
    lines = ["| option | default | taken by |", "|---|---|---|"]
    for name, option in OPTIONS.items():
        takers = [row.name for row in SAMPLERS if row.core in option.samplers]
        taken = "every buffer" if name in EVERY else ", ".join(takers)
        lines.append(f"| `{name}` | `{_shown(name)}` | {taken} |")
    return lines


def guide_samplers() -> list[str]:
    lines = ["| name | class | draws | options (defaults) |", "|---|---|---|---|"]
    lines += [
        f"| `{row.name}` | `{row.cls.__name__}` | {row.draws} | {_option_list(row, defaults=True) or '—'} |"
        for row in SAMPLERS
    ]
    every = ", ".join(f"`{name}={_shown(name)}`" for name in EVERY)
    return lines + [
        "",
        *_wrap(f"Every buffer also takes `track_states=True`, {every} ([n-step returns](#n-step-returns)).", 96),
    ]


def integrations_samplers() -> list[str]:
    lines = ["| replaycore buffer | SB3 / CleanRL class (`replaycore.sb3`) | extra options |", "|---|---|---|"]
    for row in SAMPLERS:
        options = ", ".join(filter(None, [_option_list(row, defaults=False), "`encoder`" if _keyed(row) else ""]))
        lines.append(f"| `{row.cls.__name__}` ({row.label}) | `{_sb3_name(row)}` | {options or '—'} |")
    return lines


def home_samplers() -> list[str]:
    names = []
    for row in SAMPLERS:
        words = re.findall(r"[A-Z][a-z]+", row.cls.__name__.removesuffix("Replay"))
        names.append(f"{' '.join(words).lower()} ({row.label})")
    return _wrap(f"The samplers: {', '.join(names[:-1])} and {names[-1]} replay.", width=96)


def _wrap(text: str, width: int) -> list[str]:
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    return lines + [line]


def reference_buffers() -> list[str]:
    lines: list[str] = []
    for row in SAMPLERS:
        lines += [f"::: replaycore.{row.cls.__name__}", ""]
    return lines[:-1]


def reference_sb3() -> list[str]:
    return [f"- {_sb3_name(row)}" for row in SAMPLERS]


# path -> region -> lines
REGIONS: dict[str, dict[str, Callable[[], list[str]]]] = {
    "python/replaycore/_core.pyi": {"options": stub_options},
    "python/replaycore/buffers/__init__.py": {"imports": buffer_imports, "names": class_names},
    "python/replaycore/__init__.py": {"imports": package_imports, "names": class_names},
    "python/replaycore/sb3/buffers.py": {"imports": package_imports, "classes": sb3_classes},
    "python/replaycore/sb3/__init__.py": {"imports": sb3_imports, "names": sb3_class_names},
    "README.md": {"samplers": readme_samplers, "options": readme_options},
    "docs/guide/samplers.md": {"samplers": guide_samplers},
    "docs/integrations.md": {"samplers": integrations_samplers},
    "docs/index.md": {"samplers": home_samplers},
    "docs/reference/buffers.md": {"samplers": reference_buffers},
    "docs/reference/sb3.md": {"samplers": reference_sb3},
}


def rendered(path: str, text: str) -> str:
    """``text`` with each generated region of ``path`` rewritten; ValueError for a missing or
    unknown region."""
    regions = REGIONS[path]
    lines, out, seen = text.splitlines(keepends=True), [], set()
    i = 0
    while i < len(lines):
        out.append(lines[i])
        mark = MARK.match(lines[i])
        i += 1
        if not mark:
            continue
        region = mark.group("region")
        if region not in regions:
            raise ValueError(f"{path}: unknown generated region {region!r}")
        while i < len(lines) and not END.match(lines[i]):
            i += 1
        if i == len(lines):
            raise ValueError(f"{path}: region {region!r} has no END GENERATED line")
        indent = mark.group("indent")
        out += [(indent + line).rstrip() + "\n" for line in regions[region]()]
        seen.add(region)
    missing = set(regions) - seen
    if missing:
        raise ValueError(f"{path}: no generated region {', '.join(sorted(missing))}")
    return "".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a region is not current")
    args = parser.parse_args(argv)
    stale = []
    for path in REGIONS:
        file = ROOT / path
        text = file.read_text(encoding="utf-8")
        new = rendered(path, text)
        if new != text:
            stale.append(path)
            if not args.check:
                file.write_text(new, encoding="utf-8")
    if args.check and stale:
        print("not current (run python scripts/generate.py):", *stale, sep="\n  ", file=sys.stderr)
        return 1
    for path in stale:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
