"""Fixtures the test modules share."""

import pytest


@pytest.fixture
def one_torch_thread():
    """Torch on one thread for the test, as `train` and the sweep's workers run it (their
    default --threads 1), restored after: runs compared value for value must share a thread
    count, since float sums differ in their last digits between thread counts."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
