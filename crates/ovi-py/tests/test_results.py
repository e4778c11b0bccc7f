"""read_runs over runs.jsonl files."""

import builtins
import json

import pytest

import ovi


def test_read_runs(tmp_path, monkeypatch):
    a = tmp_path / "a"
    b = tmp_path / "b" / "c"
    a.mkdir()
    b.mkdir(parents=True)
    recs = [{"env": "CartPole-v1", "algo": "ovi", "seed": s, "return": 10.0 * s} for s in range(3)]
    (a / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs[:2]) + '{"env": "Cart')
    (b / "runs.jsonl").write_text(json.dumps(recs[2]) + "\n")
    df = ovi.read_runs(tmp_path)
    assert len(df) == 3
    assert sorted(df["seed"]) == [0, 1, 2]
    assert df["return"].sum() == 30.0
    real_import = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    rows = ovi.read_runs(a / "runs.jsonl")
    assert isinstance(rows, list) and [r["seed"] for r in rows] == [0, 1]


def test_read_runs_bad_input(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        ovi.read_runs(tmp_path / "missing")
    (tmp_path / "runs.jsonl").write_text('{"a": 1}\nnot json\n{"a": 2}\n')
    with pytest.raises(ValueError, match="runs.jsonl:2"):
        ovi.read_runs(tmp_path)
