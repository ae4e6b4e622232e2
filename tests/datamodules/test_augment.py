"""Training-time augmentation: known patches in, the known change out."""
from dataclasses import replace

import pytest
import torch

from datamodules.augment import AugmentParams, _shift, augment
from datamodules.errors import DataError
from datamodules.patches import EMPTY

CHANNELS = ("depth", "intensity")


def _block(n: int = 64, r: int = 64) -> torch.Tensor:
    """n patches, empty but for a 10 x 20 block at rows 20-29, columns 30-49: depth 0.5, intensity 0.4."""
    x = torch.full((n, 2, r, r), EMPTY)
    x[:, 0, 20:30, 30:50], x[:, 1, 20:30, 30:50] = 0.5, 0.4
    return x


@pytest.fixture(autouse=True)
def seeded():
    torch.manual_seed(0)


OFF = AugmentParams(dropout=0.0, range_noise=0.0, intensity_gain=0.0, jitter=0.0)


def test_no_augmentation_leaves_patches_untouched():
    assert not OFF.active and AugmentParams().active  # the defaults are the training recipe
    x = _block()
    assert torch.equal(augment(x, CHANNELS, OFF, (1.6,)), x)


def test_a_shift_moves_the_image_by_whole_voxels_and_empties_what_it_uncovers():
    x = _block(2)
    moved = _shift(x, torch.tensor([[3, -5], [-25, 0]]))
    assert torch.equal(moved[0, :, 23:33, 25:45], x[0, :, 20:30, 30:50])
    assert (moved[0] != EMPTY).sum() == (x[0] != EMPTY).sum()
    assert (moved[1, :, :5, 30:50] != EMPTY).all() and (moved[1] != EMPTY).sum() == 2 * 5 * 20  # 5 rows left in view
    assert (_shift(x, torch.tensor([[64, 0], [0, -200]])) == EMPTY).all()  # moved out of view
    assert _shift(x[:0], torch.zeros(0, 2, dtype=torch.long)).shape == (0, 2, 64, 64)


def test_jitter_shifts_within_its_range_and_offsets_depth():
    x = _block()
    out = augment(x, CHANNELS, replace(OFF, jitter=0.1), (1.6,))  # 0.1 m = 4 voxels of 0.025 m
    for patch in out:
        rows, cols = torch.nonzero(patch[1] != EMPTY, as_tuple=True)
        assert abs(int(rows.min()) - 20) <= 4 and abs(int(cols.min()) - 30) <= 4
        assert len(rows) == 10 * 20  # 4 voxels at most: the block stays inside
        depth = patch[0][patch[0] != EMPTY]
        assert torch.allclose(depth, depth[0]) and abs(float(depth[0]) - 0.5) <= 0.1 / 1.6 + 1e-6
        assert torch.all(patch[1][patch[1] != EMPTY] == 0.4)
    assert len({float(p[0][p[0] != EMPTY][0]) for p in out}) > 10  # each patch its own draw


def test_dropout_empties_both_channels_of_up_to_its_share():
    x = _block(256)
    out = augment(x, CHANNELS, replace(OFF, dropout=0.4), (1.6,))
    assert torch.equal(out[:, 0] == EMPTY, out[:, 1] == EMPTY)
    kept = (out[:, 0] != EMPTY).sum((1, 2)).float() / 200
    assert kept.min() >= 0.6 - 0.12 and kept.max() <= 1.0
    assert abs(float(kept.mean()) - 0.8) < 0.03  # shares drawn uniformly in [0, 0.4]
    assert torch.all(out[out != EMPTY] == x[out != EMPTY])  # kept voxels keep their values


def test_range_noise_and_intensity_gain():
    x = _block(64)
    noisy = augment(x, CHANNELS, replace(OFF, range_noise=0.02), (1.6,))
    change = (noisy[:, 0] - x[:, 0])[x[:, 0] != EMPTY]
    assert abs(float(change.std()) - 0.02 / 1.6) < 0.001 and abs(float(change.mean())) < 0.001
    assert torch.equal(noisy[:, 1], x[:, 1])
    gained = augment(x, CHANNELS, replace(OFF, intensity_gain=0.5), (1.6,))
    gain = gained[:, 1, 25, 40] / 0.4
    assert gain.min() >= 0.5 and gain.max() <= 1.5 and gain.std() > 0.1
    assert torch.equal(gained[:, 0], x[:, 0])
    one = augment(x[:, 1:], ("intensity",), replace(OFF, intensity_gain=0.5, range_noise=0.02), (1.6,))
    assert torch.equal(one == EMPTY, x[:, 1:] == EMPTY)  # an intensity-only patch has no depth to disturb


@pytest.mark.parametrize("key, value", [("dropout", 1.0), ("range_noise", -0.1), ("intensity_gain", 1.0),
                                        ("jitter", float("nan"))])
def test_bad_values_name_the_key(key, value):
    with pytest.raises(DataError, match=rf"data\.augment\.{key}"):
        AugmentParams(**{key: value})


def test_the_scales_of_a_patch_share_the_keypoints_move_and_gain():
    x = torch.cat([_block(64), _block(64)], 1)  # a 1.6 m and a 3.2 m scale holding the same block
    out = augment(x, CHANNELS, replace(OFF, jitter=0.1, intensity_gain=0.5), (1.6, 3.2))
    for patch in out:
        (r0, c0), (r1, c1) = ([int(i.min()) for i in torch.nonzero(patch[k] != EMPTY, as_tuple=True)] for k in (1, 3))
        moved = torch.tensor([r0 - 20, c0 - 30])
        assert moved.abs().max() <= 4 and [r1 - 20, c1 - 30] == torch.round(moved / 2).tolist()  # half the voxels
        d0, d1 = float(patch[0][patch[0] != EMPTY][0]), float(patch[2][patch[2] != EMPTY][0])
        assert (d0 - 0.5) * 1.6 == pytest.approx((d1 - 0.5) * 3.2, abs=1e-5)  # the same offset in metres
        assert torch.all(patch[1][patch[1] != EMPTY] == patch[3][patch[3] != EMPTY][0])  # the same gain
    assert torch.equal(augment(x, CHANNELS, OFF, (1.6, 3.2)), x)
