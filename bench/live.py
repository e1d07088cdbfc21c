"""Live load: N participant sessions at once against a real server, measured as a lab sees it.

Without ``url`` it starts ``teleop-study serve`` on loopback and enrols N participants;
each simulated page (:mod:`bench.live_client`) runs a trial with 60 Hz stick input and
watches its viser view. Measured after a warm-up: each session's loop rate, missed
deadlines and input-to-flush latency (from the server), frames per second per viser
client, and the server's CPU and memory. More: docs/performance.md, "bench/live.py".
"""

from __future__ import annotations

import asyncio
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import yaml

from app.pilot.admin import AdminAPI
from app.pilot.server import LocalServer
from bench.live_client import Page, PageLoad
from bench.noise import WakeupProbe
from bench.procstat import ProcessSampler, ProcessSamples, cpu_seconds

TARGETS = {"sessions": 8, "rate_hz": 60.0, "missed_pct": 1.0, "input_to_flush_p99_ms": 10.0, "client_fps": 55.0,
           "rss_growth_pct": 5.0}
FIND_MAX_STEPS = (1, 2, 4, 6, 8, 10, 12, 14, 16)
MEMORY_JUDGED_AFTER_S = 300.0  # shorter runs show start-up growth, not a leak
PASSWORD_ENV = "TELEOP_STUDY_ADMIN_PASSWORD"


def bench_protocol(trial_s: float) -> str:
    """The short protocol with one training trial of ``trial_s`` [s] per condition."""
    from app.services.protocols import protocol_text

    data = yaml.safe_load(protocol_text("short")[1])
    data["name"] = "bench-live"
    data["description"] = f"live load benchmark: one {trial_s:g} s training trial per condition"
    data["trials"] = [{"kind": "training", "duration_s": float(trial_s)}]
    return yaml.safe_dump(data, sort_keys=False)


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


async def _drive(url: str, admin: AdminAPI, loads: list[PageLoad], warmup_s: float, seconds: float,
                 poll_s: float) -> dict[str, Any]:
    async with httpx.AsyncClient(base_url=url, timeout=60.0) as http:
        phases = np.random.default_rng(len(loads)).random(len(loads))  # seeded: runs comparable
        pages = [Page(url, load, phase=float(phase)) for load, phase in zip(loads, phases)]
        try:
            await asyncio.gather(*(p.open(http) for p in pages))
            stop = asyncio.Event()
            senders = [asyncio.create_task(p.run(stop)) for p in pages]
            await asyncio.wait_for(asyncio.gather(*(load.replay_done.wait() for load in loads)), 60.0)
            await asyncio.to_thread(admin.live)  # the server asks each worker for its statistics now:
            await asyncio.sleep(max(warmup_s, 1.5))  # the first poll below finds them (a copy <= 1 s old)
            first, t0 = await asyncio.to_thread(admin.live), time.monotonic()
            polls = [first]
            while (left := t0 + seconds - time.monotonic()) > 0:
                await asyncio.sleep(min(poll_s, left))
                polls.append(await asyncio.to_thread(admin.live))
            t1 = time.monotonic()
            stop.set()
            await asyncio.gather(*senders)
        finally:
            await asyncio.gather(*(p.close() for p in pages))
    return {"t0": t0, "t1": t1, "polls": polls}


def _session_results(loads: list[PageLoad], drive: dict[str, Any]) -> list[dict[str, Any]]:
    t0, t1, polls = drive["t0"], drive["t1"], drive["polls"]
    by_poll = [{s["participant_id"]: s for s in poll["sessions"]} for poll in polls]
    out = []
    for load in loads:
        seen = [p[load.participant_id] for p in by_poll
                if load.participant_id in p and "ticks" in p[load.participant_id]["stats"]]
        first, last = seen[0]["stats"], seen[-1]["stats"]
        ticks = last["ticks"] - first["ticks"]
        missed = last["missed"] - first["missed"]
        skipped = last["skipped"] - first["skipped"]
        later = [s["stats"] for s in seen[1:]] or [last]
        out.append({
            "participant_id": load.participant_id,
            # the copies of the statistics are up to a poll old: their own clock, not the poll's
            "rate_hz": ticks / max(last["last_tick_s"] - first["last_tick_s"], 1e-9),
            "missed_pct": 100.0 * (missed + skipped) / max(ticks + skipped, 1),
            "missed": missed, "skipped": skipped, "ticks": ticks,
            "tick_p50_ms": _median([s["tick_p50_ms"] for s in later]),
            "tick_p99_ms": _median([s["tick_p99_ms"] for s in later]),
            "input_to_flush_p50_ms": _median([s["input_to_flush_p50_ms"] for s in later]),
            "input_to_flush_p99_ms": _median([s["input_to_flush_p99_ms"] for s in later]),
            "input_to_flush_p99_worst_ms": max((s["input_to_flush_p99_ms"] or 0.0) for s in later),
            "client_fps": load.fps(t0, t1),
            "inputs_per_s": load.inputs_sent / max(t1 - t0, 1e-9),  # over the whole run, roughly
            "errors": load.errors[:5], "loop_errors": last.get("loop_errors", {}),
        })
    return out


def judge(summary: dict[str, Any], seconds: float) -> dict[str, bool | None]:
    """Which targets the medians over the sessions meet (None: not judged)."""
    growth = summary["server"].get("rss_growth_pct")
    return {
        "rate_hz": summary["rate_hz"] >= TARGETS["rate_hz"] * (1 - TARGETS["missed_pct"] / 100),
        "missed_pct": summary["missed_pct"] <= TARGETS["missed_pct"],
        "input_to_flush_p99_ms": (summary["input_to_flush_p99_ms"] is not None
                                  and summary["input_to_flush_p99_ms"] <= TARGETS["input_to_flush_p99_ms"]),
        "client_fps": summary["client_fps"] >= TARGETS["client_fps"],
        "rss_growth_pct": (None if growth is None or seconds < MEMORY_JUDGED_AFTER_S
                           else growth <= TARGETS["rss_growth_pct"]),
    }


def run_once(sessions: int, seconds: float, *, url: str | None = None, pid: int | None = None,
             warmup_s: float = 5.0, poll_s: float = 5.0, workdir: str | Path | None = None,
             ray: str | None = None) -> dict[str, Any]:
    """One load run of ``sessions`` pages for ``seconds`` [s]; returns the figures. ray: the
    server started here runs the sessions on that Ray cluster (then the server's CPU and
    memory figures leave out the workers, which are the cluster's processes)."""
    if sessions < 1 or seconds <= 0:
        raise ValueError("sessions must be at least 1 and seconds positive")
    with tempfile.TemporaryDirectory(prefix="teleop-bench-live-") as tmp:
        work = Path(workdir or tmp)
        server: LocalServer | None = None
        password: str | None
        if url is None:
            protocol = work / "bench-live.yaml"
            protocol.write_text(bench_protocol(seconds + warmup_s + 30.0))
            server = LocalServer(f"sqlite:///{work / 'bench.db'}", work, protocol=str(protocol),
                                 env={"TELEOP_STUDY_RAY_ADDRESS": ray} if ray else None).start()
            url, pid, password = server.url, server.pid, server.admin_password
        else:
            password = os.environ.get(PASSWORD_ENV)
            if not password:
                raise SystemExit(f"--url needs the experimenter's password in {PASSWORD_ENV} to enrol participants")
        sampler = ProcessSampler(pid).start() if pid is not None else None
        probe = WakeupProbe().start()
        own_cpu0, wall0 = cpu_seconds(os.getpid()), time.monotonic()
        try:
            with AdminAPI(url, password) as admin:
                study = admin.studies()[0]
                loads = [PageLoad(e["id"], e["token"]) for e in (admin.enrol(study["id"]) for _ in range(sessions))]
                drive = asyncio.run(_drive(url, admin, loads, warmup_s, seconds, poll_s))
        finally:
            samples = sampler.stop() if sampler is not None else ProcessSamples()
            probe.stop()
            own_cpu = 100.0 * (cpu_seconds(os.getpid()) - own_cpu0) / (time.monotonic() - wall0)
            if server is not None:
                server.stop()
    per_session = _session_results(loads, drive)
    measured = samples.between(drive["t0"], drive["t1"] + 1.0)
    medians = {key: _median([s[key] for s in per_session])
               for key in ("rate_hz", "missed_pct", "input_to_flush_p50_ms", "input_to_flush_p99_ms",
                           "client_fps", "tick_p50_ms", "tick_p99_ms")}
    worst = {"rate_hz": min(s["rate_hz"] for s in per_session),
             "missed_pct": max(s["missed_pct"] for s in per_session),
             "input_to_flush_p50_ms": max((s["input_to_flush_p50_ms"] or 0.0) for s in per_session),
             "input_to_flush_p99_ms": max(s["input_to_flush_p99_worst_ms"] for s in per_session),
             "client_fps": min(s["client_fps"] for s in per_session),
             "tick_p50_ms": max((s["tick_p50_ms"] or 0.0) for s in per_session),
             "tick_p99_ms": max((s["tick_p99_ms"] or 0.0) for s in per_session)}
    server_stats: dict[str, float | int | None] = measured.summary() if pid is not None else {}
    summary: dict[str, Any] = {**medians, "server": server_stats}
    if sampler is not None:
        server_stats["processes"] = sampler.processes  # the server and its session workers
    if (cpu := server_stats.get("cpu_pct_median")) is not None and (rate := medians["rate_hz"]):  # all its processes
        server_stats["cpu_ms_per_session_tick"] = round(10.0 * cpu / (sessions * rate), 3)
    writer = drive["polls"][-1]["sample_writer"]
    result = {"sessions": sessions, "seconds": drive["t1"] - drive["t0"], "warmup_s": warmup_s, "ray": ray,
              "median": summary, "worst": worst, "per_session": per_session,
              "meets": judge(summary, seconds), "sample_writer": writer,
              "bench_client_cpu_pct": round(own_cpu, 1),
              "machine_noise": probe.summary(drive["t0"], drive["t1"]),
              "machine": {"cpus": os.cpu_count(), "load_average": os.getloadavg()},
              "server_series": {"t": [t - drive["t0"] for t in samples.times], "cpu_pct": samples.cpu_pct,
                                "rss_mb": [r / 2 ** 20 for r in samples.rss]}}
    result["ok"] = all(v is not False for v in result["meets"].values())
    return result


def _fmt(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def print_table(r: dict[str, Any]) -> None:
    m, w, ok, srv = r["median"], r["worst"], r["meets"], r["median"]["server"]
    mark = lambda key: {True: "ok", False: "MISSED", None: ""}[ok.get(key)]  # noqa: E731
    print(f"\nlive load: {r['sessions']} sessions, {r['seconds']:.0f} s measured after {r['warmup_s']:g} s "
          f"warm-up; load average {r['machine']['load_average'][0]:.2f} on {r['machine']['cpus']} cpus")
    print(f"{'measure':<38s} {'median':>9s} {'worst':>9s}  {'target':<12s}")
    rows = [("loop rate [Hz]", m["rate_hz"], w["rate_hz"], ">= 59.4", "rate_hz", 2),
            ("missed deadlines [%]", m["missed_pct"], w["missed_pct"], "<= 1", "missed_pct", 2),
            ("loop tick work p50 [ms]", m["tick_p50_ms"], w["tick_p50_ms"], "", None, 2),
            ("loop tick work p99 [ms]", m["tick_p99_ms"], w["tick_p99_ms"], "", None, 2),
            ("input -> frame flush p50 [ms]", m["input_to_flush_p50_ms"], w["input_to_flush_p50_ms"], "", None, 2),
            ("input -> frame flush p99 [ms]", m["input_to_flush_p99_ms"], w["input_to_flush_p99_ms"], "<= 10",
             "input_to_flush_p99_ms", 2),
            ("viser pose frames/s per client", m["client_fps"], w["client_fps"], ">= 55", "client_fps", 1)]
    for label, med, worst, target, key, digits in rows:
        print(f"{label:<38s} {_fmt(med, digits):>9s} {_fmt(worst, digits):>9s}  {target:<12s} "
              f"{mark(key) if key else ''}")
    if srv:
        print(f"{'server CPU [% of one core]':<38s} {_fmt(srv['cpu_pct_median']):>9s} "
              f"{_fmt(srv['cpu_pct_max']):>9s}  (max; {srv.get('processes', 1)} processes: the server and "
              "its session workers)")
        print(f"{'  of which the server process':<38s} {_fmt(srv.get('root_cpu_pct_median')):>9s}")
        judged = "" if ok.get("rss_growth_pct") is not None else f"(judged on runs >= {MEMORY_JUDGED_AFTER_S:g} s)"
        print(f"{'server RSS growth [%]':<38s} {_fmt(srv['rss_growth_pct'], 2):>9s} {'':>9s}  {'<= 5':<12s} "
              f"{mark('rss_growth_pct')}{judged}")
        print(f"  RSS {srv['rss_mb_start']} MB at the start, {srv['rss_mb_end']} MB at the end, "
              f"max {srv['rss_mb_max']} MB; CPU per session per tick {srv.get('cpu_ms_per_session_tick')} ms")
    noise = r["machine_noise"]
    print(f"  machine noise: {noise['late_half_period_pct']}% of 60 Hz wake-ups of an idle thread were more "
          f"than 8 ms late (p99 {noise['p99_ms']} ms, max {noise['max_ms']} ms): a floor under missed deadlines")
    print(f"  load generator's own CPU: {r['bench_client_cpu_pct']:.0f}% of one core (same machine)")
    writer = r["sample_writer"]
    print(f"  sample writer: {writer['state']}, {writer['written']} written, {writer['pending']} pending")
    print("  => " + ("meets the targets" if r["ok"] else "MISSES targets: "
                     + ", ".join(k for k, v in ok.items() if v is False)))


def run(sessions: int, seconds: float, *, url: str | None = None, pid: int | None = None,
        find_max: bool = False, warmup_s: float = 5.0, ray: str | None = None) -> dict[str, Any]:
    """``teleop-study bench live``: one run, or with ``find_max`` runs of 1, 2, 4, 6, 8...
    sessions until one misses a target; returns every run and the largest N that met them.
    ray: the server it starts runs its sessions on this Ray cluster (``TELEOP_STUDY_RAY_ADDRESS``)."""
    if not find_max:
        result = run_once(sessions, seconds, url=url, pid=pid, warmup_s=warmup_s, ray=ray)
        print_table(result)
        return {"targets": TARGETS, "runs": [result]}
    runs, best = [], 0
    for n in FIND_MAX_STEPS:
        result = run_once(n, seconds, url=url, pid=pid, warmup_s=warmup_s, ray=ray)
        print_table(result)
        runs.append(result)
        if not result["ok"]:
            break
        best = n
    print(f"\nlargest number of sessions that met the targets: {best}")
    return {"targets": TARGETS, "runs": runs, "max_sessions": best}
