"""The C allocator kept from handing freed memory back (zoo.allocator), in a process of its own."""
import platform
import subprocess
import sys

import pytest

from tests.conftest import REPO

# Page faults of filling a 64 MiB tensor after one like it was freed, before and after keep_freed_memory().
SCRIPT = """
import resource
import torch
from zoo.allocator import keep_freed_memory

def refill_faults():
    torch.ones(16 << 20)  # 64 MiB, freed at once
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    torch.ones(16 << 20)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

default = refill_faults()
kept = keep_freed_memory()
print(default, kept, refill_faults())
"""


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's; elsewhere nothing is changed")
def test_a_freed_block_is_reused_instead_of_mapped_again():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, check=True)
    default, kept, after = out.stdout.split()
    pages = (64 << 20) // 4096
    assert int(default) > pages // 2  # glibc maps the block afresh: a fault per page on first touch
    assert kept == "True"
    assert int(after) < pages // 20
