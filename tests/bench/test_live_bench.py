"""``teleop-study bench live``: the process sampler on this process, and a short run against a
server it starts (the figures are the machine's: only their presence and sanity are checked)."""

from __future__ import annotations

import json
import mmap
import os
import time

import pytest

from bench.procstat import ProcessSampler, cpu_seconds, rss_bytes


def test_the_sampler_sees_this_process_work_and_its_memory():
    sampler = ProcessSampler(os.getpid(), interval_s=0.2).start()
    end = time.monotonic() + 1.0
    x = 0
    while time.monotonic() < end:  # about one core busy
        x += 1
    # 64 MB of fresh anonymous pages, touched: more resident whatever the heap kept
    # from earlier tests (a bytearray could reuse freed heap pages already resident)
    blob = mmap.mmap(-1, 64 * 2 ** 20)
    blob[::4096] = b"x" * len(blob[::4096])
    time.sleep(1.0)  # idle: the sampler runs freely (the busy loop above holds the GIL)
    samples = sampler.stop()
    assert len(samples.times) >= 5  # about 10 at 0.2 s over 2 s
    assert max(samples.cpu_pct) > 50.0 and min(samples.cpu_pct) >= 0.0
    assert samples.rss[-1] - samples.rss[0] > 50 * 2 ** 20
    s = samples.summary()
    assert s["rss_growth_pct"] > 0 and s["cpu_pct_max"] > 50
    assert cpu_seconds(os.getpid()) > 1.0 and rss_bytes(os.getpid()) > 2 ** 20
    blob.close()


@pytest.mark.slow
def test_a_short_live_load_run_reports_every_figure(tmp_path, capsys):
    from app.cli.main import main

    report = tmp_path / "live.json"
    assert main(["bench", "live", "--sessions", "2", "--seconds", "4", "--warmup", "2", "--json", str(report)]) == 0
    out = capsys.readouterr().out
    for label in ("missed deadlines", "input -> frame flush p99", "viser pose frames/s per client",
                  "server CPU", "server RSS growth"):
        assert label in out
    run = json.loads(report.read_text())["runs"][0]
    assert run["sessions"] == 2 and len(run["per_session"]) == 2
    for s in run["per_session"]:
        assert s["ticks"] > 0.5 * 60 * 4 and s["client_fps"] > 10 and s["input_to_flush_p99_ms"] > 0
        assert s["inputs_per_s"] > 30 and not s["errors"]
    assert run["median"]["server"]["cpu_pct_median"] > 1 and run["median"]["server"]["rss_mb_start"] > 100
    assert run["sample_writer"]["state"] == "ok" and run["sample_writer"]["written"] > 0
    assert set(run["meets"]) == {"rate_hz", "missed_pct", "input_to_flush_p99_ms", "client_fps", "rss_growth_pct"}
