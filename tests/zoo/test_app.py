"""What every entry point shares: the output contract and typed config values."""
import json

import pytest
from omegaconf import OmegaConf

from datamodules.errors import DataError
from zoo.app import clean_errors, config_params, write_outputs
from zoo.alignment import RansacParams
from zoo.objects import ObjectParams
from zoo.registration import RegistrationParams


def test_metrics_json_is_valid_json_with_null_for_values_not_computed(tmp_path, capsys):
    write_outputs(tmp_path, {"a": 1, "b": float("nan"), "c": 0.5, "d": float("inf")}, "# report\n")
    assert json.loads((tmp_path / "metrics.json").read_text()) == {"a": 1, "b": None, "c": 0.5, "d": None}
    assert (tmp_path / "report.md").read_text() == "# report\n" and "# report" in capsys.readouterr().out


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


def test_a_mandatory_value_not_given_names_its_key(capsys):
    cfg = OmegaConf.create({"data": {"root": "???"}})
    with pytest.raises(SystemExit) as exit_:
        clean_errors(lambda: cfg.data.root)()
    assert exit_.value.code == 2
    assert capsys.readouterr().err == "error: data.root: no value given; set it (data.root=...)\n"
