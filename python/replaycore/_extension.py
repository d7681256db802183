"""Loads the compiled core, failing loudly with a hint when it is missing."""

try:
    from replaycore import _core
except ImportError as error:  # pragma: no cover - exercised only on broken installs
    raise ImportError(
        "replaycore's compiled extension (replaycore._core) could not be imported. "
        "Install the package with `pip install .` from the repository root, which builds the "
        "C++ core; importing from a source checkout without building it does not work. "
        f"Original error: {error}"
    ) from error

__all__ = ["_core"]
