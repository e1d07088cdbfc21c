"""The ``teleop-study`` commands as a user runs them, on RoboTasks9 and synthetic data."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from app.cli.main import main
from tests.conftest import REPO

pytestmark = pytest.mark.slow


def test_help_lists_the_sub_commands():
    out = subprocess.run([sys.executable, "-m", "app.cli.main", "--help"], capture_output=True, text=True)
    assert out.returncode == 0
    for cmd in ("train", "eval", "audit", "bench"):
        assert cmd in out.stdout


def test_train_then_audit(robottasks9, tmp_path):
    out, report = tmp_path / "map", tmp_path / "train.json"
    assert main(["train", "--data", str(robottasks9), "--task", "pouring", "--variant", "noah",
                 "--epochs", "2", "--seeds", "2", "--out", str(out), "--json", str(report)]) == 0
    r = json.loads(report.read_text())
    assert r["variant"] == "noah" and len(r["seeds"]) == 2
    assert r["validation_mse"] == min(s["validation_mse"] for s in r["seeds"])
    audit_json = tmp_path / "audit.json"
    assert main(["audit", str(out), "--json", str(audit_json)]) == 0
    a = json.loads(audit_json.read_text())
    assert a["oddness_error"] == 0.0 and a["drift"] == 0.0  # NOAH is odd by construction
    assert 0 <= a["monotonicity_violation_rate"] <= 1 and a["lipschitz_stick_max"] > 0
    assert a["states"] == 450  # the test split of pouring


def test_train_reports_each_epoch_as_a_json_line(robottasks9, tmp_path, capsys):
    assert main(["train", "--data", str(robottasks9), "--task", "pouring", "--variant", "scl",
                 "--epochs", "3", "--out", str(tmp_path / "map"), "--progress-jsonl"]) == 0
    captured = capsys.readouterr()
    lines = [json.loads(line) for line in captured.out.splitlines() if line.startswith("{")]
    assert [line["epoch"] for line in lines] == [1, 2, 3] and {line["epochs"] for line in lines} == {3}
    assert all(line["loss"] > 0 for line in lines)
    assert "epoch/s" not in captured.err and "it/s" not in captured.err  # no progress bar beside them


def test_eval_regression_json_and_markdown(robottasks9, tmp_path):
    js, md, png = tmp_path / "reg.json", tmp_path / "table.md", tmp_path / "table.png"
    assert main(["eval", "regression", "--data", str(robottasks9), "--tasks", "pouring", "scoop",
                 "--variants", "scl,noah", "--seeds", "2", "--epochs", "2",
                 "--json", str(js), "--markdown", str(md), "--plot", str(png)]) == 0
    r = json.loads(js.read_text())
    assert r["plot"] == str(png) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert r["config"]["seeds"] == 2 and r["config"]["tasks"] == ["pouring", "scoop"]
    for task in ("pouring", "scoop"):
        for v in ("scl", "noah"):
            cell = r["tasks"][task][v]
            assert len(cell["log10_mse_per_seed"]) == 2
            assert cell["log10_mse_mean"] == pytest.approx(np.mean(cell["log10_mse_per_seed"]))
            assert isinstance(cell["significant_vs_best"], bool)
    table = md.read_text()
    assert "| Task | SCL | NOAH |" in table and "| pouring |" in table


def test_eval_regression_resumes_from_its_maps_folder(robottasks9, tmp_path, capsys):
    """A grid run in parts: a later run reuses the maps the first trained (same
    scores, no training) and trains only what is new (a variant, a seed); other
    settings train again."""
    maps = tmp_path / "maps"
    common = ["eval", "regression", "--data", str(robottasks9), "--tasks", "pouring", "--seeds", "2",
              "--epochs", "2", "--maps", str(maps)]
    assert main([*common, "--variants", "scl", "--json", str(tmp_path / "a.json")]) == 0
    assert (maps / "pouring" / "scl" / "seed1" / "map.json").is_file()
    capsys.readouterr()
    assert main([*common, "--variants", "scl,noah", "--json", str(tmp_path / "b.json")]) == 0
    err = capsys.readouterr().err
    assert "scl: 2 of 2 maps reused" in err and "noah: " not in err
    a = json.loads((tmp_path / "a.json").read_text())["tasks"]["pouring"]
    b = json.loads((tmp_path / "b.json").read_text())["tasks"]["pouring"]
    assert b["scl"]["log10_mse_per_seed"] == a["scl"]["log10_mse_per_seed"]
    assert len(b["noah"]["log10_mse_per_seed"]) == 2
    three = [*common[:7], "3", *common[8:]]
    assert main([*three, "--variants", "scl", "--json", str(tmp_path / "c.json")]) == 0
    assert "scl: 2 of 3 maps reused" in capsys.readouterr().err
    c = json.loads((tmp_path / "c.json").read_text())["tasks"]["pouring"]["scl"]["log10_mse_per_seed"]
    assert c[:2] == a["scl"]["log10_mse_per_seed"] and len(c) == 3
    assert (maps / "pouring" / "scl" / "seed2" / "map.json").is_file()
    before = (maps / "pouring" / "scl" / "seed0" / "map.json").read_text()
    assert main([*common[:-4], "--epochs", "3", "--maps", str(maps), "--variants", "scl"]) == 0
    assert "reused" not in capsys.readouterr().err
    assert json.loads((maps / "pouring" / "scl" / "seed0" / "map.json").read_text())["training"]["epochs"] == 3
    assert before != (maps / "pouring" / "scl" / "seed0" / "map.json").read_text()


def test_eval_linearity_and_simteleop_write_json_and_png(robottasks9, tmp_path):
    js, png = tmp_path / "lin.json", tmp_path / "lin.png"
    assert main(["eval", "linearity", "--data", str(robottasks9), "--tasks", "pouring",
                 "--variants", "scl,ae", "--epochs", "2", "--seeds", "2", "--norms", "0.5", "2",
                 "--study-maps", str(REPO / "maps" / "noah"),
                 "--json", str(js), "--plot", str(png)]) == 0
    out = json.loads(js.read_text())
    lin = out["tasks"]["pouring"]
    assert lin["scl"]["cosine_mean"] == pytest.approx([1.0, 1.0], abs=1e-6)  # SCL is linear
    assert lin["ae"]["latent_norms"] == [0.5, 2.0] and lin["ae"]["seeds"] == 2  # the paper's axis, over seeds
    assert len(lin["ae"]["cosine_mean_per_seed"]) == 2 and len(lin["ae"]["cosine_std_over_seeds"]) == 2
    where = lin["ae"]["data_latents"]
    assert 0 < where["median"] <= where["p95"]
    study = out["study_maps"][str(REPO / "maps" / "noah")]  # a bundled map, on its own demonstrations' test split
    assert study["variant"] == "noah" and 0 < study["data_latents"]["median"] <= study["data_latents"]["p95"]
    assert all(-1 <= c <= 1 for c in study["cosine_mean"])
    assert png.stat().st_size > 10_000
    assert main(["eval", "linearity", "--data", str(robottasks9), "--tasks", "pouring", "--variants", "scl",
                 "--epochs", "2", "--seeds", "1", "--axis", "stick", "--json", str(js), "--plot", str(png)]) == 0
    stick = json.loads(js.read_text())["tasks"]["pouring"]["scl"]
    assert stick["stick_norms"][0] == pytest.approx(0.1) and "latent_norms" not in stick
    js, png = tmp_path / "sim.json", tmp_path / "sim.png"
    assert main(["eval", "simteleop", "--data", str(robottasks9), "--tasks", "pouring",
                 "--variants", "noah", "--epochs", "2", "--norms", "1", "--actions", "16",
                 "--trajectories", "1", "--json", str(js), "--plot", str(png)]) == 0
    sim = json.loads(js.read_text())["tasks"]["pouring"]["noah"]
    assert set(sim) >= {"nonlinear", "linearised"} and sim["nonlinear"]["distance_mean"][0] >= 0
    assert png.exists()


def test_a_study_map_on_other_demonstrations_than_its_own_is_refused(robottasks9, tmp_path, capsys):
    import shutil

    folder = tmp_path / "lab" / "noah"
    shutil.copytree(REPO / "maps" / "noah", folder)
    meta = json.loads((folder / "map.json").read_text())
    meta["data"]["source"] = "gone/demos.npz"  # not there: the demonstrations beside the map are read
    (folder / "map.json").write_text(json.dumps(meta))
    with np.load(REPO / "maps" / "demos.npz") as demos:
        changed = {k: demos[k] for k in demos.files}
    changed["joint_positions"] = changed["joint_positions"] + 1e-3
    np.savez(tmp_path / "lab" / "demos.npz", **changed)
    assert main(["eval", "linearity", "--data", str(robottasks9), "--tasks", "pouring", "--variants", "scl",
                 "--epochs", "1", "--seeds", "1", "--study-maps", str(folder),
                 "--json", str(tmp_path / "l.json"), "--plot", str(tmp_path / "l.png")]) == 2
    err = capsys.readouterr().err
    assert "is not the data the map was trained on" in err and str(folder) in err


def test_bad_input_gives_a_clear_error_and_exit_code(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path / "none.npy"), "--variant", "ae", "--out",
                 str(tmp_path / "m")]) == 2
    assert "demonstration data not found" in capsys.readouterr().err
    assert main(["audit", str(tmp_path / "nomap")]) == 2
    assert "no map folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--data", "x.npy", "--variant", "vae", "--out", "m"])
    assert "known variants: ae, ae_loss, noah, noah_loss, scl" in capsys.readouterr().err
