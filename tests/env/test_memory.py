"""keep_freed_memory: freed large blocks are reused instead of faulted in again."""

import subprocess
import sys

import pytest

_CHILD = """
import resource, sys
import numpy as np
from uavcover.env.memory import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
def step():  # what a training step does: several temporaries of a few MB, then all freed
    xs = [np.ones(250_000) for _ in range(8)]  # 8 x 2 MB, touched in full
    del xs
step()
before = faults()
for _ in range(20):
    step()
print(faults() - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt: Linux only")
def test_kept_memory_is_not_faulted_in_again() -> None:
    runs = {
        mode: int(
            subprocess.run(
                [sys.executable, "-c", _CHILD, mode], capture_output=True, text=True, check=True
            ).stdout
        )
        for mode in ("default", "keep")
    }
    # 20 rounds of 16 MB are about 78,000 pages: by default glibc hands the freed top of
    # the heap back to the kernel after each round, and the next faults it in anew
    assert runs["default"] > 50_000
    assert runs["keep"] < 2_000
