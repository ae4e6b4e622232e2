"""The public descriptor interface, shared by learned and handcrafted descriptors:

    from zoo import Descriptor
    d = Descriptor.pretrained()                      # a shipped model; Descriptor.load("outputs/train/<run>") a trained
                                                     # one ([run, run]: an ensemble); Descriptor.handcrafted("fpfh")
    fa, fb = d.describe(scan_a), d.describe(scan_b)   # Scan | open3d.t PointCloud | (points, intensity)
    m = d.match(fa, fb)                               # m.a, m.b: indices into fa, fb; m.scores
    d.score(fa.descriptors[m.a], fb.descriptors[m.b])  # scores of aligned rows (= m.scores), higher = more alike

Evaluation, alignment and benchmarks use nothing else.
"""
from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import open3d as o3d
import torch

from datamodules.errors import DataError
from datamodules.keypoints import KeypointParams, sample_keypoints
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.scan import Scan, make_scan
from zoo.descriptors.matching import CANDIDATES, Pairwise, candidate_matches, top_k_matches
from zoo.descriptors.pretrained import DEFAULT, PREFIX, ModelCard, cards

ScanLike = Scan | o3d.t.geometry.PointCloud | tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Features:
    """Keypoints (K, 3) float64 in the scan's sensor frame and their descriptors (K, D) float32, from the
    descriptor named `method`; `patch` is the patch definition used (None for handcrafted)."""

    keypoints: np.ndarray
    descriptors: np.ndarray
    method: str
    patch: PatchParams | None = None

    def __len__(self) -> int:
        return len(self.keypoints)


@dataclass(frozen=True)
class Matches:
    """Correspondences: row `a[i]` of the first `Features` with row `b[i]` of the second, `scores[i]`
    (higher = better)."""

    a: np.ndarray
    b: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.a)


def scan_arrays(scan: ScanLike) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3) float32, intensity (N,) in [0, 1]) of a scan, its non-finite points dropped."""
    if isinstance(scan, Scan):
        points, intensity = scan.points, scan.intensity
    elif isinstance(scan, o3d.t.geometry.PointCloud):
        if "positions" not in scan.point:
            raise DataError("describe: the point cloud has no positions")
        scan = scan.cpu()
        points = scan.point.positions.numpy()
        if "intensity" in scan.point:
            intensity = scan.point.intensity.numpy()
        else:
            warnings.warn("describe: the point cloud has no 'intensity' attribute; using 0", stacklevel=4)
            intensity = np.zeros(len(points), np.float32)
    elif isinstance(scan, tuple) and len(scan) == 2:
        points, intensity = np.asarray(scan[0]), np.asarray(scan[1])
        if points.ndim != 2 or points.shape[1] != 3:
            raise DataError(f"describe: points must be (N, 3), got shape {points.shape}")
    else:
        raise DataError(f"describe: expected a Scan, an open3d.t PointCloud or (points, intensity), "
                        f"got {type(scan).__name__}")
    scan = make_scan(points, intensity, np.eye(4), "unknown", "describe: scan")
    return scan.points, scan.intensity


def check_keypoints(keypoints: np.ndarray) -> np.ndarray:
    """(K, 3) float64 keypoint positions, or one clear error."""
    keys = np.asarray(keypoints, np.float64)
    if keys.ndim != 2 or keys.shape[1] != 3:
        raise DataError(f"describe: keypoints must be (K, 3) positions in the sensor frame, got shape {keys.shape}")
    if not np.isfinite(keys).all():
        raise DataError("describe: keypoints contain non-finite values")
    return keys


def warn_far(points: np.ndarray, keypoints: np.ndarray, margin: float) -> None:
    """Warn where keypoints lie more than `margin` (the descriptor's support) outside the scan's extent:
    they describe nothing, as keypoints given in another frame than the scan's do."""
    outside = np.maximum(points.min(0) - keypoints, keypoints - points.max(0)).max(1)
    far = outside > margin
    if far.any():
        warnings.warn(f"describe: {far.sum()} of {len(keypoints)} keypoints lie more than {margin:g} m outside the "
                      f"scan's extent (up to {outside.max():.1f} m): they describe empty space; give keypoints in "
                      "the scan's sensor frame, on its points", stacklevel=4)


class Descriptor(ABC):
    """A local descriptor for LiDAR scans: `describe` keypoints, `score` aligned pairs, `match` two sets."""

    name: str            # display name, e.g. 'DenseNet+MetricHead' or 'FPFH'
    size: int            # descriptor length D
    identity: str        # what `Features.method` holds; `match` refuses features of another identity
    keypoint_params: KeypointParams  # how `describe(scan)` samples keypoints ...
    sampling_patch: PatchParams      # ... and the cube its `min_points` are counted in
    patch: PatchParams | None = None  # the patch definition of a learned descriptor
    match_block: int = 1024          # rows of each side per block of all-pairs scores in `match`
    exact_matching: bool = True      # whether `match` scores all pairs by default (else candidates only)
    candidates: int = CANDIDATES     # nearest descriptors of the other side each one's candidates are

    kinds: ClassVar[dict[str, type[Descriptor]]] = {}  # subclasses by kind (`class X(Descriptor, kind=...)`)

    def __init_subclass__(cls, kind: str | None = None, **kwargs):
        super().__init_subclass__(**kwargs)
        if kind is not None:
            Descriptor.kinds[kind] = cls

    @staticmethod
    def load(path: str | Path | Sequence[str | Path], device: str | None = None, keypoints: dict | None = None,
             precision: str | None = None, compile: bool = False, backend: str | None = None,
             workers: int | None = None, batch: int | None = None) -> Descriptor:
        """A trained descriptor from a `.ckpt`, a run directory (or its `checkpoints/`), a multirun
        directory with one run, or a shipped model (`pretrained:NAME`); a list of them loads an `Ensemble`
        (`zoo.descriptors.ensemble`: descriptors side by side, scores summed; the options below apply to every
        member, keypoints are sampled as the first member samples them). `keypoints` overrides fields of the
        recorded sampling that `describe(scan)` uses ({"radius": 0.5}). How the network runs defaults to this
        machine's fastest way (`zoo.descriptors.inference.inference_plan`): `precision` 'bf16' | 'fp32' (bf16
        where the CPU has bfloat16 units); `compile`: through `torch.compile` (seconds once per process);
        `backend` 'torch' | 'onnxruntime'; `workers`: threads embedding batches side by side; `batch`: patches
        per network call."""
        options = {"keypoints": keypoints, "precision": precision, "compile": compile, "backend": backend,
                   "workers": workers, "batch": batch}
        if isinstance(path, Sequence) and not isinstance(path, str):
            return Descriptor.kinds["ensemble"]([Descriptor.load(p, device, **options) for p in path])
        return Descriptor.kinds["learned"].from_checkpoint(path, device, **options)

    @staticmethod
    def pretrained(name: str | None = None, **options) -> Descriptor:
        """A model shipped with the package (`Descriptor.list_pretrained()`; None: the default one), with the
        options of `load`."""
        return Descriptor.load(f"{PREFIX}{name or DEFAULT}", **options)

    @staticmethod
    def list_pretrained() -> list[ModelCard]:
        """The model cards of the shipped models (`python -m zoo.pretrained` prints them)."""
        return list(cards().values())

    @staticmethod
    def handcrafted(name: str, radius: float = 1.6, keypoints: KeypointParams | dict | None = None) -> Descriptor:
        """FPFH, SHOT or 3DSC (`zoo.registry.HANDCRAFTED`) within `radius`; `keypoints`: the sampling that
        `describe(scan)` uses (default: `KeypointParams()`, the default data config's)."""
        return Descriptor.kinds["handcrafted"](name, radius, keypoints)

    def describe(self, scan: ScanLike, keypoints: np.ndarray | None = None, turns: int = 0) -> Features:
        """Descriptors of `keypoints` (K, 3) in the scan's sensor frame; None samples them as the training
        data does (uniform sampling, `min_points` in the cube). `turns`: quarter turns added to the patch frame
        (a `scene`-frame model's frame is defined up to one; see `describe_turns`); handcrafted descriptors
        ignore it."""
        return self._features(scan, keypoints, (turns,))[0]

    def describe_turns(self, scan: ScanLike, keypoints: np.ndarray | None = None, turns: Sequence[int] = range(4)
                       ) -> list[Features]:
        """`describe` at each of `turns`, the keypoints sampled and the scan's cells and normals built once (an
        ensemble member of another patch definition builds its own). The scene frame of a scan turned by any
        yaw equals the unturned scan's at one of four quarter turns, so describing one scan of a pair at all
        four and keeping the one that registers finds their headings."""
        return self._features(scan, keypoints, turns)

    def _features(self, scan: ScanLike, keypoints: np.ndarray | None, turns: Sequence[int]) -> list[Features]:
        points, intensity = scan_arrays(scan)
        extractor = PatchExtractor(points, intensity, self.sampling_patch)  # sampling's cells and normals, reused
        keys = self.sample(points, intensity, extractor) if keypoints is None else check_keypoints(keypoints)
        if keypoints is not None and len(keys):
            warn_far(points, keys, max(self.sampling_patch.cubes))
        if keypoints is None and not len(keys):
            kp = self.keypoint_params
            warnings.warn(f"describe: no keypoint of this {len(points)}-point scan has min_points={kp.min_points} "
                          f"points in its {self.sampling_patch.cube_size} m cube; pass keypoints=, or accept "
                          "fewer points per cube, e.g. keypoints={'min_points': 20} when loading", stacklevel=3)

        def at(turn: int) -> Features:
            descriptors = (self._describe(extractor.turned(turn), keys) if len(keys)
                           else np.zeros((0, self.size), np.float32))
            return Features(keys, np.asarray(descriptors, np.float32), self.identity, self.patch)

        distinct = [t % 4 if self.patch is not None else 0 for t in turns]  # handcrafted: no patch frame to turn
        described = {t: at(t) for t in dict.fromkeys(distinct)}
        return [described[t] for t in distinct]

    def score(self, da: np.ndarray | torch.Tensor, db: np.ndarray | torch.Tensor, block: int = 8192) -> np.ndarray:
        """(K,) scores of row i of `da` with row i of `db` (higher = more alike)."""
        da, db = (x.detach().cpu().float().contiguous() if isinstance(x, torch.Tensor)
                  else torch.as_tensor(np.ascontiguousarray(x, np.float32)) for x in (da, db))
        if da.shape != db.shape or da.ndim != 2 or da.shape[1] != self.size:
            raise DataError(f"score: need two (K, {self.size}) arrays of {self.name} descriptors, "
                            f"got {tuple(da.shape)} and {tuple(db.shape)}")
        with torch.no_grad():
            return torch.cat([self._score(a, b).float() for a, b in zip(da.split(block), db.split(block))]
                             + [torch.zeros(0)]).numpy()

    def match(self, fa: Features, fb: Features, mutual: bool = True, top_k: int = 1, exact: bool | None = None
              ) -> Matches:
        """For each keypoint of `fa`, its `top_k` best keypoints of `fb`; `mutual` keeps a pair only if each
        side is among the other's `top_k` best. `exact`: over all pairs, or (False) over each descriptor's
        `candidates` nearest of the other side, scored by this descriptor (`zoo.descriptors.matching`);
        None: `exact_matching`, all pairs for Euclidean descriptors, candidates for a learned metric."""
        for f in (fa, fb):
            if not isinstance(f, Features) or f.method != self.identity:
                got = f.method if isinstance(f, Features) else type(f).__name__
                raise DataError(f"match: features from {got!r}, but this descriptor is {self.identity!r}; "
                                "describe both scans with the descriptor that matches them")
        if top_k < 1:
            raise DataError(f"match: top_k={top_k}; must be >= 1")
        if not isinstance(self.candidates, int) or self.candidates < top_k:
            raise DataError(f"match: candidates={self.candidates}; give each descriptor at least top_k={top_k} "
                            "candidates")
        a, b = (torch.from_numpy(np.ascontiguousarray(f.descriptors)) for f in (fa, fb))
        with torch.no_grad():
            if self.exact_matching if exact is None else exact:
                ia, ib, scores = top_k_matches(self.pairwise, a, b, top_k, mutual, self.match_block)
            else:
                ia, ib, scores = candidate_matches(self._pair_scores, a, b, self.candidates, top_k, mutual)
        return Matches(ia.numpy(), ib.numpy(), scores.float().numpy())

    def sample(self, points: np.ndarray, intensity: np.ndarray, extractor: PatchExtractor | None = None) -> np.ndarray:
        """Keypoints sampled as the training data does: uniform sampling, then at least `min_points`
        points in the cube of `sampling_patch` (`extractor`: this scan's, of `sampling_patch`, to reuse)."""
        return sample_keypoints(points, intensity, self.sampling_patch, self.keypoint_params, extractor)

    @abstractmethod
    def _describe(self, extractor: PatchExtractor, keypoints: np.ndarray) -> np.ndarray:
        """(K, size) descriptors of K >= 1 keypoints of the scan held by `extractor` (its points and intensity,
        and the cells and normals built so far for its patch definition, `extractor.params`: implementations
        that cut patches of another definition build their own)."""

    @abstractmethod
    def _score(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """(K,) scores of aligned rows."""

    def _pair_scores(self, a: torch.Tensor, b: torch.Tensor, ia: torch.Tensor, ib: torch.Tensor) -> torch.Tensor:
        """(P,) scores of the pairs (a[ia], b[ib])."""
        return self._score(a[ia], b[ib])

    @property
    @abstractmethod
    def pairwise(self) -> Pairwise:
        """All-pairs scores of two blocks of descriptors."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.identity})"
