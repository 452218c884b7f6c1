"""A sweep's chunks: on Dask (a 2-worker LocalCluster), saved as they finish, resumed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from linetrack_analysis.cli import SWEEP_CHUNKS, main
from linetrack_analysis.numeric import chunks, sweep
from linetrack_analysis.numeric.scenario import paper_scenario

GRID = {
    "K1": {"values": [0.1]},
    "K2": {"min": 0.5, "max": 10.0, "count": 4, "spacing": "log"},
    "K3": {"values": [2.0, 10.0]},
    "s": {"values": [0.5, 1.0]},
    "integration": {"validate": 2, "chunk": 3},
}  # 16 loops in 6 chunks


def _toml(d: dict) -> str:
    lines = []
    for table, keys in d.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory):
    g = tmp_path_factory.mktemp("grid") / "g.toml"
    g.write_text(_toml(GRID))
    return g


@pytest.fixture(scope="module")
def in_process(tmp_path_factory, grid_file):
    out = tmp_path_factory.mktemp("here")
    assert main(["sweep", "--grid", str(grid_file), "--out", str(out)]) == 0
    return (out / "sweep.csv").read_bytes()


def test_a_two_worker_local_cluster_gives_the_same_csv(tmp_path, grid_file, in_process, capsys):
    out = tmp_path / "dask"
    args = ["sweep", "--grid", str(grid_file), "--out", str(out), "--json"]
    assert main([*args, "--scheduler", "local:2"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["closed_loops"] == 16  # stdout holds only the JSON
    assert (out / "sweep.csv").read_bytes() == in_process
    assert not (out / SWEEP_CHUNKS).exists()  # done: nothing left to resume


def test_an_interrupted_sweep_resumes_with_only_the_missing_chunks(
    tmp_path, grid_file, in_process, monkeypatch
):
    out = tmp_path / "run"
    real = sweep.chunk_metrics
    calls = []

    def interrupted(*args):
        if len(calls) == 4:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(sweep, "chunk_metrics", interrupted)
    assert main(["sweep", "--grid", str(grid_file), "--out", str(out)]) == 130
    assert not (out / "sweep.csv").exists()
    assert len(list((out / SWEEP_CHUNKS).glob("chunk-*.npz"))) == 4

    calls.clear()

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(sweep, "chunk_metrics", counted)
    assert main(["sweep", "--grid", str(grid_file), "--out", str(out), "--resume"]) == 0
    assert len(calls) == 2  # 6 chunks, 4 already done
    assert (out / "sweep.csv").read_bytes() == in_process


def test_chunks_of_other_inputs_are_not_reused(tmp_path, monkeypatch):
    grid = sweep.grid_from_dict(GRID)
    folder = tmp_path / "c"
    first = sweep.run_sweep(grid, paper_scenario(), chunk_folder=folder)
    assert len(list(folder.glob("chunk-*.npz"))) == 6
    calls = []
    real = sweep.chunk_metrics
    monkeypatch.setattr(sweep, "chunk_metrics", lambda *a: calls.append(1) or real(*a))
    again = sweep.run_sweep(grid, paper_scenario(), chunk_folder=folder, resume=True)
    assert calls == []
    for key in ("settling_time", "overshoot_y", "outcome"):
        assert np.array_equal(first.rows[key], again.rows[key], equal_nan=key != "outcome")
    other = sweep.grid_from_dict({**GRID, "integration": {**GRID["integration"], "rtol": 1e-9}})
    sweep.run_sweep(other, paper_scenario(), chunk_folder=folder, resume=True)
    assert len(calls) == 6  # another tolerance: every chunk again


@pytest.mark.parametrize("value", ["local:0", "local", "local:two", "not an address"])
def test_a_bad_scheduler_exits_2_and_writes_nothing(tmp_path, grid_file, value, capsys):
    out = tmp_path / "never"
    assert main(["sweep", "--grid", str(grid_file), "--out", str(out), "--scheduler", value]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and repr(value) in err
    assert not out.exists()


def test_scheduler_values():
    assert chunks.parse_scheduler("local:3") == ("local", 3)
    assert chunks.parse_scheduler("10.1.2.3:8786") == ("address", "10.1.2.3:8786")
    assert chunks.parse_scheduler("localhost:8786") == ("address", "localhost:8786")
    with pytest.raises(chunks.SchedulerError, match="local:N"):
        chunks.parse_scheduler("local:-1")


def test_an_unreachable_scheduler_exits_2_and_writes_nothing(tmp_path, grid_file, capsys):
    out = tmp_path / "never"
    args = ["sweep", "--grid", str(grid_file), "--out", str(out), "--scheduler", "127.0.0.1:9"]
    assert main(args) == 2
    assert "cannot reach" in capsys.readouterr().err
    assert not out.exists()


def test_the_resume_key_follows_the_defaults(tmp_path, monkeypatch):
    from linetrack_analysis import defaults

    grid = sweep.grid_from_dict(GRID)
    folder = tmp_path / "c"
    sweep.run_sweep(grid, paper_scenario(), chunk_folder=folder)
    calls = []
    real = sweep.chunk_metrics
    monkeypatch.setattr(sweep, "chunk_metrics", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setitem(defaults.defaults, "batch.dop853_tolerance_factor", 0.02)
    sweep.run_sweep(grid, paper_scenario(), chunk_folder=folder, resume=True)
    assert len(calls) == 6  # another integration setting: nothing reused
