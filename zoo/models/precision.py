"""The CPU's best training and inference precision."""
import torch


def cpu_precision() -> str:
    """`bf16-mixed` where the CPU has native bfloat16 units (AVX512-BF16 / AMX: ~1.5x faster training
    here), else `32-true`; the CPU trainer's default precision (`${cpu_precision:}` in configs)."""
    fast_bf16 = torch.backends.mkldnn.is_available() and torch.cpu._is_avx512_bf16_supported()
    return "bf16-mixed" if fast_bf16 else "32-true"
