"""Experiment and benchmark results: printed as JSON, written only when asked."""

import json

from omni_robot.results import emit_json


def test_result_is_printed_and_written_when_a_path_is_given(tmp_path, capsys):
    path = tmp_path / 'r.json'
    emit_json({'rms_m': 0.5, 'runs': [1, 2]}, str(path))
    assert json.loads(capsys.readouterr().out) == {'rms_m': 0.5, 'runs': [1, 2]}
    assert json.loads(path.read_text()) == {'rms_m': 0.5, 'runs': [1, 2]}


def test_without_a_path_nothing_is_written(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    emit_json({'a': 1}, None)
    assert json.loads(capsys.readouterr().out) == {'a': 1}
    assert list(tmp_path.iterdir()) == []
