"""What every entry point shares: the output contract and typed config values."""
import json

import pytest
from omegaconf import OmegaConf

from datamodules.errors import DataError
from zoo.app import config_params, write_outputs
from zoo.objects import ObjectParams
from zoo.registration import RegistrationParams


def test_metrics_json_is_valid_json_with_null_for_values_not_computed(tmp_path, capsys):
    write_outputs(tmp_path, {"a": 1, "b": float("nan"), "c": 0.5, "d": float("inf")}, "# report\n")
    assert json.loads((tmp_path / "metrics.json").read_text()) == {"a": 1, "b": None, "c": 0.5, "d": None}
    assert (tmp_path / "report.md").read_text() == "# report\n" and "# report" in capsys.readouterr().out


def test_config_values_are_converted_to_their_field_types_or_name_their_key():
    params = config_params(RegistrationParams, OmegaConf.create({"top_k": "3", "mutual": "false"}), "registration")
    assert params.top_k == 3 and params.mutual is False and params.min_distance == 10.0
    objects = config_params(ObjectParams, OmegaConf.create({"classes": ["car", "pole"]}), "objects")
    assert objects.classes == ("car", "pole")
    with pytest.raises(DataError, match=r"^registration.top_k: Value 'abc' of type 'str' could not be converted"):
        config_params(RegistrationParams, OmegaConf.create({"top_k": "abc"}), "registration")
    with pytest.raises(DataError, match=r"^objects.colour: Key 'colour' not in 'ObjectParams'"):
        config_params(ObjectParams, OmegaConf.create({"colour": 1}), "objects")
    with pytest.raises(DataError, match="registration.top_k=0: must be >= 1"):  # the dataclass's own checks still run
        config_params(RegistrationParams, OmegaConf.create({"top_k": 0}), "registration")
