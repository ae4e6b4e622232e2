"""Extraction of one sequence: keypoints -> tracks -> one patch per observation, window by window."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from datamodules.keypoints import KeypointParams, select_keypoints
from datamodules.patches import PatchExtractor, PatchParams
from datamodules.scans.sequence import ScanSequence
from datamodules.tracks import TrackParams, track, true_match

EXTRACTION_VERSION = 2  # part of the cache key: bump when extraction output changes


@dataclass
class Extraction:
    """The observations of one sequence, `tracks.frames` consecutive rows per track (one per window frame)."""

    patches: np.ndarray  # (P, 2 x scales, R, R) uint8
    track: np.ndarray  # (P,) int64, local to the sequence
    frame: np.ndarray  # (P,) int32
    world: np.ndarray  # (P, 3) float32, the observation's point in the world
    stats: dict = field(default_factory=dict)


def extract_sequence(seq: ScanSequence, keypoints: KeypointParams, tracks: TrackParams,
                     patch: PatchParams, progress=None) -> Extraction:
    """Track keypoints through every window of `seq` and cut the patches of all observations."""
    windows = tracks.windows(seq.poses, seq.name)
    parts, n_keypoints, n_tracks, agree, offset = [], 0, 0, [], 0
    for frames in (progress(windows) if progress else windows):
        scans = [seq[f] for f in frames]
        extractors = [PatchExtractor(s.points, s.intensity, patch) for s in scans]
        keys = select_keypoints(scans[0].points, extractors[0], keypoints)
        observed = track(scans, keys, tracks.radius)  # (K, frames)
        n_keypoints += len(keys)
        n_tracks += len(observed)
        if scans[0].surface is not None and len(observed):
            agree.append(np.stack([true_match(scans[0], s, observed[:, 0], observed[:, i + 1], tracks.radius)
                                   for i, s in enumerate(scans[1:])], 1).mean(axis=1))
        patches = np.stack([ex.patches(s.points[observed[:, i]])[0]
                            for i, (ex, s) in enumerate(zip(extractors, scans))], axis=1)
        world = np.stack([s.world_points[observed[:, i]] for i, s in enumerate(scans)], axis=1)
        k = len(observed)
        parts.append((patches.reshape(k * tracks.frames, *patches.shape[2:]),
                      np.repeat(np.arange(k) + offset, tracks.frames),
                      np.tile(np.asarray(frames), k).astype(np.int32),
                      world.reshape(-1, 3).astype(np.float32)))
        offset += k
    res = patch.resolution
    empties = [np.zeros((0, patch.code_channels, res, res), np.uint8), np.zeros(0, np.int64), np.zeros(0, np.int32),
               np.zeros((0, 3), np.float32)]
    arrays = [np.concatenate([p[i] for p in parts]) if parts else empty for i, empty in enumerate(empties)]
    stats = {"frames": len(seq), "windows": len(windows), "keypoints": n_keypoints, "tracks": n_tracks}
    if agree:
        stats["exact_agreement"] = float(np.concatenate(agree).mean())
    return Extraction(*arrays, stats=stats)
