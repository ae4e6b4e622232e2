"""Parameter dataclasses from config nodes: values typed, or one error naming the key."""
import pytest
from omegaconf import OmegaConf

from datamodules.errors import DataError
from datamodules.params import config_params
from zoo.evaluation.objects import ObjectParams
from zoo.registration.motion import RansacParams
from zoo.registration.pair import RegistrationParams


def test_config_values_are_converted_to_their_field_types_or_name_their_key():
    root = OmegaConf.create({"thr": "0.5", "registration": {"top_k": "3", "mutual": "false", "min_distance": 10},
                             "ransac": {"threshold": "${thr}", "edge_length": None}, "objects": {"classes": ["car"]}})
    params = config_params(RegistrationParams, root.registration, "registration")
    assert params.top_k == 3 and params.mutual is False and type(params.min_distance) is float
    ransac = config_params(RansacParams, root.ransac, "ransac")
    assert ransac.threshold == 0.5 and ransac.edge_length is None  # interpolation resolved, Optional kept
    assert config_params(ObjectParams, root.objects, "objects").classes == ("car",)
    bad = OmegaConf.create({"registration": {"top_k": "abc"}, "ransac": {"edge_length": "abc", "seed": "${nope}"},
                            "objects": {"colour": 1}, "none": None})
    with pytest.raises(DataError, match=r"^registration\.top_k: Value 'abc' of type 'str' could not be converted"):
        config_params(RegistrationParams, bad.registration, "registration")
    with pytest.raises(DataError, match=r"^ransac\.seed: Interpolation key 'nope' not found"):
        config_params(RansacParams, bad.ransac, "ransac")
    with pytest.raises(DataError, match=r"^objects\.colour: unknown key; choose from source, classes"):
        config_params(ObjectParams, bad.objects, "objects")
    with pytest.raises(DataError, match=r"^ransac: expected a mapping of threshold, iterations"):
        config_params(RansacParams, bad.none, "ransac")
    with pytest.raises(DataError, match=r"registration\.top_k=0: must be >= 1"):  # the dataclass's own checks run
        config_params(RegistrationParams, OmegaConf.create({"top_k": 0}), "registration")
    from_dict = config_params(RegistrationParams, {"top_k": "2"}, "registration")  # as Hydra's instantiate passes it
    assert from_dict.top_k == 2
    with pytest.raises(DataError, match=r"^registration\.top_k: Value 'abc' of type 'str' could not be converted"):
        config_params(RegistrationParams, {"top_k": "abc"}, "registration")
