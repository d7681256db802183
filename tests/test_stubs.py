"""The hand-written stubs python/replaycore/_core.pyi against the compiled module.

mypy's stubtest checks that every class, method and property exists on both sides (and
nothing extra); pybind11 methods carry no introspectable signature, so a second test reads the
signature pybind11 writes on each method's first docstring line and compares parameter names,
order and defaults with the stub's.
"""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

import replaycore
from replaycore import _core

PACKAGE_ROOT = Path(replaycore.__file__).resolve().parent.parent
STUB = Path(replaycore.__file__).resolve().parent / "_core.pyi"


def test_stub_file_and_py_typed_ship_with_the_package():
    assert STUB.is_file() and (STUB.parent / "py.typed").is_file()


def test_stubtest_finds_no_drift(tmp_path):
    pytest.importorskip("mypy.stubtest", reason="mypy is not installed")
    env = {**os.environ, "PYTHONPATH": str(PACKAGE_ROOT), "MYPYPATH": str(PACKAGE_ROOT)}
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "--strict-type-check-only", "--concise", "replaycore._core"],
        cwd=tmp_path,  # keeps mypy's cache out of the repository
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def split_top_level(text):
    """Splits at commas outside brackets: 'a: x[int, str], b: int' -> ['a: x[int, str]', 'b: int']."""
    parts, depth, start = [], 0, 0
    for i, char in enumerate(text):
        if char in "[(":
            depth += 1
        elif char in "])":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append(text[start:i].strip())
            start = i + 1
    if text[start:].strip():
        parts.append(text[start:].strip())
    return parts


def runtime_parameters(function):
    """(name, default or None) of each parameter in pybind11's 'name(a: T, b: T = 3) -> R' line."""
    first_line = function.__doc__.strip().splitlines()[0]
    inside = first_line[first_line.index("(") + 1:first_line.rindex(") ->")]
    parameters = []
    for part in split_top_level(inside):
        name, _, annotation_and_default = part.partition(":")
        default = annotation_and_default.split(" = ", 1)[1] if " = " in annotation_and_default else None
        parameters.append((name.strip(), default))
    return [p for p in parameters if p[0] != "self"]


def stub_methods():
    """(class name, method name, [(parameter, default source or None)]) for every stub method
    that is not a property and has a fixed signature."""
    tree = ast.parse(STUB.read_text())
    for node in tree.body:
        if not isinstance(node, ast.ClassDef) or node.name.startswith("_"):
            continue
        for item in node.body:
            if not isinstance(item, ast.FunctionDef):
                continue
            decorators = {ast.unparse(d) for d in item.decorator_list}
            if "property" in decorators or any(d.endswith(".setter") for d in decorators) or item.args.vararg:
                continue
            arguments = item.args.posonlyargs + item.args.args
            defaults = [None] * (len(arguments) - len(item.args.defaults)) + [ast.unparse(d) for d in item.args.defaults]
            parameters = [(a.arg, d) for a, d in zip(arguments, defaults) if a.arg != "self"]
            yield node.name, item.name, parameters


STUBBED = list(stub_methods())


def test_the_stub_declares_methods_to_compare():
    assert {(cls, name) for cls, name, _ in STUBBED} >= {("ReplayCore", "add_batch"), ("RandomProjection", "__init__")}


@pytest.mark.parametrize("cls, name, stub_parameters", STUBBED, ids=[f"{c}.{n}" for c, n, _ in STUBBED])
def test_stub_parameters_match_the_binding(cls, name, stub_parameters):
    runtime = runtime_parameters(getattr(getattr(_core, cls), name))
    assert [p for p, _ in stub_parameters] == [p for p, _ in runtime]
    for (parameter, stub_default), (_, runtime_default) in zip(stub_parameters, runtime):
        assert (stub_default is None) == (runtime_default is None), parameter
        if stub_default is not None:
            assert ast.literal_eval(stub_default) == ast.literal_eval(runtime_default), parameter
