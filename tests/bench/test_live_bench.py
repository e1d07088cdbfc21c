"""``teleop-study bench live``: the process sampler on a process of known behaviour, and a short run against a
server it starts (the figures are the machine's: only their presence and sanity are checked)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from bench.procstat import ProcessSampler, cpu_seconds, rss_bytes

#: a process of known behaviour: a second with one core busy, then 64 MB of fresh
#: anonymous pages touched and held
WORKER = """
import mmap, time
end = time.monotonic() + 1.0
while time.monotonic() < end:
    pass
blob = mmap.mmap(-1, 64 * 2 ** 20)
blob[::4096] = b"x" * len(blob[::4096])
time.sleep(1.5)
"""


def test_the_sampler_sees_a_process_work_and_its_memory():
    """Sampled from outside, as bench live samples the server: a process of its own, so
    neither this test's threads (the GIL) nor its other children (a browser of an earlier
    test, whose memory comes and goes) are in the figures. A CI run saw the tree of the
    test process itself keep the same RSS to the byte across the 64 MB."""
    worker = subprocess.Popen([sys.executable, "-c", WORKER])
    sampler = ProcessSampler(worker.pid, interval_s=0.2).start()
    assert worker.wait(timeout=30) == 0
    samples = sampler.stop()  # it ended when the worker did
    assert len(samples.times) >= 5  # about 12 at 0.2 s over 2.5 s
    assert max(samples.cpu_pct) > 50.0 and min(samples.cpu_pct) >= 0.0
    assert max(samples.rss) - samples.rss[0] > 50 * 2 ** 20
    s = samples.summary()
    assert s["rss_growth_pct"] > 0 and s["cpu_pct_max"] > 50
    assert cpu_seconds(os.getpid()) > 0.0 and rss_bytes(os.getpid()) > 2 ** 20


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
        # the dashboard's copies of a worker's statistics are up to a second old at each end of
        # the 4 s run: the ticks between them cover 2 s or more, the rate is on their own clock
        assert s["ticks"] >= 0.5 * 60 * 2 and s["rate_hz"] > 30
        assert s["client_fps"] > 10 and s["input_to_flush_p99_ms"] > 0
        assert s["inputs_per_s"] > 30 and not s["errors"]
    assert run["median"]["server"]["cpu_pct_median"] > 1 and run["median"]["server"]["rss_mb_start"] > 100
    assert run["sample_writer"]["state"] == "ok" and run["sample_writer"]["written"] > 0
    assert set(run["meets"]) == {"rate_hz", "missed_pct", "input_to_flush_p99_ms", "client_fps", "rss_growth_pct"}
