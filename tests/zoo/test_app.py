"""What every entry point shares: the output contract and one clear line for bad input."""
import json

import pytest
from omegaconf import OmegaConf

from zoo.cli.app import clean_errors, write_outputs


def test_metrics_json_is_valid_json_with_null_for_values_not_computed(tmp_path, capsys):
    write_outputs(tmp_path, {"a": 1, "b": float("nan"), "c": 0.5, "d": float("inf")}, "# report\n")
    assert json.loads((tmp_path / "metrics.json").read_text()) == {"a": 1, "b": None, "c": 0.5, "d": None}
    assert (tmp_path / "report.md").read_text() == "# report\n" and "# report" in capsys.readouterr().out


def test_a_mandatory_value_not_given_names_its_key(capsys):
    cfg = OmegaConf.create({"data": {"root": "???"}})
    with pytest.raises(SystemExit) as exit_:
        clean_errors(lambda: cfg.data.root)()
    assert exit_.value.code == 2
    assert capsys.readouterr().err == "error: data.root: no value given; set it (data.root=...)\n"
