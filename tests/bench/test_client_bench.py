"""``teleop-study bench client``: a short run in chromium against a server it starts (the figures
are the machine's: only their presence and sanity are checked)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.client_page import (
    BINDING,
    PAGE_PROBE,
    FrameLog,
    Trial,
    steady_draws,
    trial_figures,
)


def test_a_scene_frame_is_the_first_with_enough_draw_calls_after_start():
    # (window, start, end [ms], draws): an empty view, a half-loaded one, then the scene
    trial = Trial("c1.trial1", click_ms=1000.0, end_ms=11000.0,
                  frames=[(1, 1100, 1200, 2), (1, 1500, 1600, 60), (1, 2900, 3000, 100)]
                  + [(1, t - 10, t, 101) for t in range(3100, 11000, 100)])
    figures = trial_figures(trial, threshold=0.8 * 101)
    assert figures["first_frame_s"] == pytest.approx(2.0)
    assert figures["render_fps"] == pytest.approx(80 / 8.0, rel=0.05)
    assert trial_figures(trial, threshold=None)["first_frame_s"] is None


def test_the_steady_view_is_calibrated_on_the_last_frames_when_a_slow_renderer_draws_few():
    slow = Trial("c1.trial2", click_ms=0.0, end_ms=30000.0,
                 frames=[(0, t - 10, t, 177) for t in (2000, 9000, 16000, 23000)] + [(0, 23990, 24000, 60)])
    assert steady_draws(slow) == 177  # no frame in the last 5 s: the last 5 frames
    fast = Trial("c1.trial2", click_ms=0.0, end_ms=10000.0, frames=[(0, t - 10, t, 100 + t // 1000)
                                                                    for t in range(100, 10000, 100)])
    assert steady_draws(fast) == pytest.approx(107, abs=1)  # the last 5 s
    assert steady_draws(Trial("c1.trial2", click_ms=0.0, end_ms=1.0)) is None


def test_the_probe_wraps_draw_calls_frames_and_the_gamepad():
    for name in ("drawElements", "drawArrays", "drawElementsInstanced", "requestAnimationFrame",
                 "getGamepads", "#start-trial", f"window.{BINDING}(", "pagehide"):
        assert name in PAGE_PROBE
    assert "window.top.__" not in PAGE_PROBE  # a cross-site frame cannot reach the top window's data


def test_frames_from_every_window_arrive_through_the_binding_in_order_of_their_end():
    class Context:
        def expose_binding(self, name, callback):
            self.bindings = {name: callback}

    context = Context()
    log = FrameLog(context)
    send = context.bindings[BINDING]
    send({"frame": None}, "frame:view-1", [100, 150, 177, 300, 350, 177])  # (start, end, draws) flat
    send({"frame": None}, "top:page", [120, 130, 2])
    send({"frame": None}, "frame:view-1", [400, 450, 178, 500])  # an incomplete triple is dropped
    assert log.windows == {"frame:view-1": 0, "top:page": 1}
    assert log.between(130, 450) == [(1, 120.0, 130.0, 2), (0, 100.0, 150.0, 177), (0, 300.0, 350.0, 177),
                                      (0, 400.0, 450.0, 178)]
    assert log.between(151, 349) == []


@pytest.mark.slow
def test_a_short_client_run_reports_sane_figures(tmp_path: Path, capsys):
    from app.cli.main import main
    from bench.client import CHROMIUM

    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    report = tmp_path / "client.json"
    assert main(["bench", "client", "--first-trial", "6", "--seconds", "5", "--throttle", "1",
                 "--json", str(report)]) == 0
    out = capsys.readouterr().out
    for label in ("start -> first frame, trial 1", "start -> first frame, trial 2", "stale-input samples",
                  "view render rate", "input send rate"):
        assert label in out
    result = json.loads(report.read_text())
    assert "reference" not in result and result["measured"]["app_file"]
    (run,) = result["measured"]["runs"]
    assert run["error"] is None, run["error"]
    assert run["throttle"] == 1 and run["steady_draws"] > 10  # the robot and the table are many meshes
    assert run["windows"] >= 1 and isinstance(run["out_of_process_frames"], list)
    first, second = run["trials"]
    assert first["first_frame_s"] is not None and 0 < first["first_frame_s"] < first["seconds"]
    assert second["first_frame_s"] is not None and 0 < second["first_frame_s"] < second["seconds"]
    assert second["samples"] > 0.5 * 60 * 5 and 0.0 <= second["stale_share"] <= 1.0
    assert second["send_rate_hz"] > 0 and second["inputs"] > 0 and second["frames"] > 0
    median = result["measured"]["median"]["x1"]
    assert median["first_frame_2_s"] == second["first_frame_s"] and 0 <= median["stale_pct"] <= 100
