"""The C allocator kept from handing freed memory back (zoo.allocator), in a process of its own."""
import json
import platform
import subprocess
import sys

import pytest

from tests.conftest import REPO

# glibc's own account (mallinfo2) of a 64 MiB tensor: bytes in mmapped blocks while it lives, and the heap's
# size after it is freed and after a second one is freed, before and after keep_freed_memory().
SCRIPT = """
import ctypes, json
import torch
from zoo.allocator import keep_freed_memory

class Info(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                     "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Info

def account():
    heap = libc.mallinfo2().arena
    x = torch.ones(16 << 20)
    mapped = libc.mallinfo2().hblkhd
    del x
    freed = libc.mallinfo2().arena
    torch.ones(16 << 20)
    return {"mapped": mapped, "kept": freed - heap, "regrown": libc.mallinfo2().arena - freed}

default = account()
print(json.dumps({"default": default, "accepted": keep_freed_memory(), "kept": account()}))
"""
MIB64 = 64 << 20


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's; elsewhere nothing is changed")
def test_a_freed_block_stays_in_the_heap_for_the_next_one():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True)
    if "mallinfo2" in out.stderr:
        pytest.skip("glibc older than 2.33 has no mallinfo2")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["default"]["mapped"] >= MIB64 and result["default"]["kept"] < MIB64 // 2  # mapped, then unmapped
    assert result["accepted"]
    kept = result["kept"]
    assert kept["mapped"] < MIB64 and kept["kept"] > MIB64 // 2  # from the heap (grown by it), which keeps it
    assert kept["regrown"] == 0  # the next tensor reuses it
