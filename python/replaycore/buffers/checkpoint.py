"""Loading checkpoints and pickles back into the right buffer class.

The functions live beside the buffer class (``buffers/base.py``), which pickles through
``from_bytes``; pickles written by earlier releases name ``replaycore.buffers.checkpoint.from_bytes``,
which is this one.
"""

from replaycore.buffers.base import from_bytes, load

__all__ = ["from_bytes", "load"]
