"""What every entry point shares: the output contract."""
import json

from zoo.app import write_outputs


def test_metrics_json_is_valid_json_with_null_for_values_not_computed(tmp_path, capsys):
    write_outputs(tmp_path, {"a": 1, "b": float("nan"), "c": 0.5, "d": float("inf")}, "# report\n")
    assert json.loads((tmp_path / "metrics.json").read_text()) == {"a": 1, "b": None, "c": 0.5, "d": None}
    assert (tmp_path / "report.md").read_text() == "# report\n" and "# report" in capsys.readouterr().out
