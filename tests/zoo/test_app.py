"""What every entry point shares: the output contract and one clear line for bad input."""
import json
import subprocess

import pytest
from omegaconf import OmegaConf

from tests.conftest import REPO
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


def test_provenance_names_the_command_the_commit_and_the_machine(tmp_path):
    write_outputs(tmp_path, {}, "")
    record = json.loads((tmp_path / "provenance.json").read_text())
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
    assert record["commit"] == (head.stdout.strip() if head.returncode == 0 else None)
    assert record["command"] and record["machine"] and record["date"].startswith("20")
