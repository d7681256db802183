"""State encoders: how observations become the state keys that USR, USAR and TER group by.

* :class:`RandomProjection` (default): ``hash(round(P x, decimals))`` with ``P`` a seeded
  Gaussian ``(dim, features)`` matrix of standard deviation ``1/sqrt(dim)``, as in the TER code.
* :class:`ExactHash`: a 64-bit hash of the observation's bytes, for discrete observations.

Both are implemented in C++. An encoder binds to one observation size on first use; a buffer
with another observation size then raises ``ValueError``. Share one encoder between buffers to
get comparable keys.
"""

from replaycore._extension import _core

StateEncoder = _core.StateEncoder
RandomProjection = _core.RandomProjection
ExactHash = _core.ExactHash

__all__ = ["StateEncoder", "RandomProjection", "ExactHash"]
