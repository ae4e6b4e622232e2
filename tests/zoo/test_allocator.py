"""The C allocator kept from handing freed memory back (zoo.cli.allocator), in a process of its own."""
import json
import platform
import subprocess
import sys

import pytest

from tests.conftest import REPO

# glibc's own account (mallinfo2) of 24 tensors of 64 MiB, one after the other: the most bytes in mmapped
# blocks while one lives, how much the heap grew over all 24 and over the last 8, before and after
# keep_freed_memory(). Where in the heap a freed block lands varies from process to process, so the first
# ones may each grow it; the growth stops. (Whether glibc also stops trimming the heap's top is left to its
# accepting the setting: the blocks freed here need not lie at the top.)
SCRIPT = """
import ctypes, json
import torch
from zoo.cli.allocator import keep_freed_memory

class Info(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                     "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Info

def account():
    before = libc.mallinfo2()
    mapped, heap = 0, []
    for _ in range(24):
        x = torch.ones(16 << 20)
        mapped = max(mapped, libc.mallinfo2().hblkhd - before.hblkhd)
        del x
        heap.append(libc.mallinfo2().arena - before.arena)
    return {"mapped": mapped, "grown": heap[-1], "grown_late": heap[-1] - heap[-9]}

default = account()
print(json.dumps({"default": default, "accepted": keep_freed_memory(), "kept": account()}))
"""
MIB64 = 64 << 20


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's; elsewhere nothing is changed")
def test_freed_blocks_stay_in_the_heap_for_the_next_ones():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True)
    if "mallinfo2" in out.stderr:
        pytest.skip("glibc older than 2.33 has no mallinfo2")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["default"]["mapped"] >= MIB64 and result["default"]["grown"] < MIB64 // 2  # mapped, unmapped
    assert result["accepted"]
    kept = result["kept"]
    assert kept["mapped"] < MIB64  # from the heap instead
    assert kept["grown"] > MIB64 // 2 and kept["grown_late"] < MIB64  # which keeps them for the next ones
