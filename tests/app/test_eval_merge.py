"""``teleop-study eval merge``: a grid run in parts, joined, is the grid run at once."""

from __future__ import annotations

import json

import pytest

from app.cli.main import main

pytestmark = pytest.mark.slow


def _regression(robottasks9, tmp_path, variants: str, out: str, *extra: str) -> list[str]:
    return ["eval", "regression", "--data", str(robottasks9), "--tasks", "pouring", "--seeds", "2",
            "--epochs", "2", "--maps", str(tmp_path / "maps"), "--variants", variants,
            "--json", str(tmp_path / out), *extra]


def test_parts_joined_give_the_table_of_one_run(robottasks9, tmp_path, capsys):
    assert main(_regression(robottasks9, tmp_path, "scl", "part-scl.json")) == 0
    assert main(_regression(robottasks9, tmp_path, "ae", "part-ae.json")) == 0
    assert main(_regression(robottasks9, tmp_path, "scl,ae", "whole.json")) == 0  # the same maps, reused
    for experiment, part in (("linearity", "lin-ae.json"), ("simteleop", "sim-ae.json")):
        assert main(["eval", experiment, "--data", str(robottasks9), "--tasks", "pouring", "--variants", "ae",
                     "--seeds", "2" if experiment == "linearity" else "1", "--epochs", "2",
                     "--maps", str(tmp_path / "maps"), "--norms", "0.5", "1",
                     *(["--actions", "8", "--trajectories", "1"] if experiment == "simteleop" else []),
                     "--plot", str(tmp_path / f"{experiment}.png"), "--json", str(tmp_path / part)]) == 0
    capsys.readouterr()
    out = tmp_path / "joined"
    parts = [str(tmp_path / p) for p in ("part-ae.json", "part-scl.json", "lin-ae.json", "sim-ae.json")]
    assert main(["eval", "merge", *parts, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "regression: 2 task x variant cells from 2 parts" in printed and "| Task | SCL | AE |" in printed
    joined = json.loads((out / "regression.json").read_text())
    whole = json.loads((tmp_path / "whole.json").read_text())
    assert list(joined["tasks"]["pouring"]) == ["scl", "ae"]  # the paper's order, whatever the parts' order
    for v in ("scl", "ae"):  # Tukey's test redone across both variants, as in the whole run
        for key in ("log10_mse_per_seed", "significant_vs_best", "tukey_p_vs_best", "best"):
            assert joined["tasks"]["pouring"][v][key] == whole["tasks"]["pouring"][v][key], (v, key)
    assert joined["config"]["preprocessing"] == whole["config"]["preprocessing"]
    lin = json.loads((out / "linearity.json").read_text())
    assert lin["tasks"]["pouring"]["ae"]["latent_norms"] == [0.5, 1.0]
    assert json.loads((out / "simteleop.json").read_text())["tasks"]["pouring"]["ae"]["stick_norms"] == [0.5, 1.0]
    for png in ("regression.png", "linearity.png", "simteleop.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_parts_of_other_settings_or_given_twice_are_refused(robottasks9, tmp_path, capsys):
    assert main(_regression(robottasks9, tmp_path, "scl", "a.json")) == 0
    assert main(_regression(robottasks9, tmp_path, "ae", "b.json", "--normalise", "none")) == 0
    capsys.readouterr()
    a, b = str(tmp_path / "a.json"), str(tmp_path / "b.json")
    assert main(["eval", "merge", a, b, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{b}: its regression settings differ from {a}'s in" in err and "preprocessing" in err
    assert main(["eval", "merge", a, a, "--out", str(tmp_path / "out")]) == 2
    assert f"pouring / scl is in {a} already" in capsys.readouterr().err
    for norms, part in ((["0.5", "1"], "lin-a.json"), (["1", "2"], "lin-b.json")):  # curves over other norms
        assert main(["eval", "linearity", "--data", str(robottasks9), "--tasks", "pouring", "--seeds", "2",
                     "--epochs", "2", "--maps", str(tmp_path / "maps"), "--variants", "scl" if part == "lin-a.json"
                     else "ae", "--norms", *norms, "--plot", str(tmp_path / "lin.png"),
                     "--json", str(tmp_path / part)]) == 0
    capsys.readouterr()
    assert main(["eval", "merge", str(tmp_path / "lin-a.json"), str(tmp_path / "lin-b.json"),
                 "--out", str(tmp_path / "out")]) == 2
    assert "linearity settings differ" in (err := capsys.readouterr().err) and "norms" in err
    (tmp_path / "c.json").write_text("{not json")
    assert main(["eval", "merge", str(tmp_path / "c.json"), "--out", str(tmp_path / "out")]) == 2
    assert "cannot read it as JSON" in capsys.readouterr().err
