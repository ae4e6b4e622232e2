"""The `Descriptor` API's speed: `describe` throughput on one HDL-64E scan (patches and network apart, the
extraction's share, the network's share of this CPU's matmul peak), a whole scan's `describe` at one
sampling radius, and `match` of N x M keypoints — the metric head's factorised all-pairs scores against the
naive head call on every concatenated pair (the baseline, same run, same precision), hinge and FPFH beside
them."""
from __future__ import annotations

import numpy as np
import torch
from omegaconf import DictConfig

from datamodules.keypoints import uniform_sample
from zoo.benchmarks.inference import flops_per_patch, matmul_peak
from zoo.benchmarks.patches import _scan
from zoo.benchmarks.timing import timed
from zoo.descriptors.base import Descriptor, Features
from zoo.descriptors.learned import LearnedDescriptor
from zoo.models.checkpoints import default_data_info
from zoo.models.module import DescriptorModule


def untrained(backbone: str, head: str, **options) -> LearnedDescriptor:
    """An untrained model with the default data description (speed does not depend on the weights);
    `options`: of `LearnedDescriptor`."""
    torch.manual_seed(0)
    module = DescriptorModule({"name": backbone}, {"name": head}, data=default_data_info())
    return LearnedDescriptor(module, f"{backbone}+{head}", **options)


def naive_top1(d: LearnedDescriptor, a: torch.Tensor, b: torch.Tensor, block: int = 65536) -> torch.Tensor:
    """Best row of `b` for each row of `a` by the head's own score on all N*M concatenated pairs."""
    ia, ib = torch.cartesian_prod(torch.arange(len(a)), torch.arange(len(b))).T
    with torch.no_grad(), d.autocast():
        scores = torch.cat([d.module.head.score(a[i], b[j]).float() for i, j in zip(ia.split(block), ib.split(block))])
    return scores.view(len(a), len(b)).argmax(1)


def run(cfg: DictConfig, data: DictConfig) -> tuple[dict[str, float], str]:
    points, intensity, what = _scan(cfg)
    keys = points[uniform_sample(points, cfg.keypoint_radius)].astype(np.float64)
    keys = keys[np.random.default_rng(0).choice(len(keys), min(cfg.keypoints, len(keys)), replace=False)]
    options = {"compile": cfg.compile, "backend": cfg.backend}
    d = Descriptor.load(cfg.ckpt, **options) if cfg.ckpt else untrained(cfg.backbone, cfg.head, **options)
    d.describe((points, intensity), keys[:64])  # JIT and oneDNN warm-up
    patch_s, codes = timed(lambda: d.patches(points, intensity, keys), cfg.repeats)
    net_s, descriptors = timed(lambda: d.embed_codes(codes), cfg.repeats)  # = describe(scan, keys), timed apart
    whole = points[uniform_sample(points, cfg.whole_scan)].astype(np.float64)
    whole_s = timed(lambda: d.describe((points, intensity), whole), cfg.repeats)[0]
    peak, flops = matmul_peak(torch.float32 if d.precision == "fp32" else torch.bfloat16), flops_per_patch(d.module)
    n = cfg.match_size
    fa = Features(keys[:n], descriptors[:n], d.identity)
    fb = Features(keys[-n:], descriptors[-n:], d.identity)
    d.match(Features(fa.keypoints[:8], fa.descriptors[:8], d.identity), fb, exact=True)
    fast_s, fast = timed(lambda: d.match(fa, fb, mutual=False, exact=True))
    a, b = torch.from_numpy(fa.descriptors), torch.from_numpy(fb.descriptors)
    naive_s, naive = timed(lambda: naive_top1(d, a, b))
    same = float((naive.numpy() == fast.b).mean())
    exact = LearnedDescriptor(d.module, d.identity, precision="fp32")  # the same weights in fp32
    same_fp32 = float((naive_top1(exact, a, b).numpy() == exact.match(fa, fb, mutual=False, exact=True).b).mean())
    others = {}
    for name, other in (("hinge", untrained(cfg.backbone, "hinge")), ("FPFH", Descriptor.handcrafted("fpfh"))):
        g = other.describe((points, intensity), np.r_[fa.keypoints, fb.keypoints])
        ga, gb = (Features(g.keypoints[s], g.descriptors[s], g.method) for s in (slice(0, n), slice(n, None)))
        others[name] = timed(lambda: other.match(ga, gb))[0]
    k = len(keys)
    metrics = {"api/describe/keypoints": k, "api/describe/patches_per_s": k / patch_s,
               "api/describe/network_per_s": k / net_s, "api/describe/keypoints_per_s": k / (patch_s + net_s),
               "api/describe/patches_share": patch_s / (patch_s + net_s),
               "api/describe/network_share_of_peak": flops * k / net_s / peak,
               "api/describe/whole_scan_keypoints": len(whole), "api/describe/whole_scan_s": whole_s,
               "api/match/factorised_s": fast_s, "api/match/naive_s": naive_s,
               "api/match/speedup": naive_s / fast_s, "api/match/same_top1": same,
               "api/match/same_top1_fp32": same_fp32,
               **{f"api/match/{name}_s": s for name, s in others.items()}}
    weights = f"checkpoint `{cfg.ckpt}`" if cfg.ckpt else "untrained weights"
    report = (f"## Descriptor API ({what}, {len(points):,} points; {d.name}, precision {d.precision}, "
              f"{weights})\n\n"
              f"describe {k:,} keypoints: patches {k / patch_s:,.0f}/s ({1e3 * patch_s:.0f} ms), network "
              f"{k / net_s:,.0f}/s ({1e3 * net_s:.0f} ms), together {k / (patch_s + net_s):,.0f} keypoints/s; "
              f"patches {100 * patch_s / (patch_s + net_s):.0f} % of the time; the network's "
              f"{flops / 1e6:.1f} MFLOP a patch at {flops * k / net_s / 1e9:.0f} GFLOP/s, "
              f"{100 * flops * k / net_s / peak:.0f} % of this CPU's {d.precision} matmul peak ({peak / 1e9:.0f} "
              f"GFLOP/s, same run; plan: {d.plan})\n\n"
              f"describe the whole scan, keypoints every {cfg.whole_scan} m ({len(whole):,}): {whole_s:.2f} s\n\n"
              f"| match {n} x {n} | seconds | vs naive |\n|---|---|---|\n"
              f"| metric head, naive all-pairs head call (baseline) | {naive_s:.3f} | 1.00x |\n"
              f"| metric head, factorised, streaming top-1 | {fast_s:.3f} | {naive_s / fast_s:.2f}x faster |\n"
              + "".join(f"| {name}, exact Euclidean nearest neighbours (mutual) | {s:.3f} | |\n"
                        for name, s in others.items())
              + f"\nfactorised and naive top-1 matches agree on {100 * same_fp32:.2f} % of the rows in fp32 and "
              f"{100 * same:.2f} % in {d.precision} (rounding reorders near ties)\n")
    return metrics, report
