"""The participant's page in a real browser: start to first frame, stale input, render and send rates.

``teleop-study bench client`` drives Debian's chromium (headless, software WebGL, through
Playwright) through a participant's page against a server it starts on loopback, the 3-D
view rendering and a virtual gamepad's stick moving (:mod:`bench.client_page`), with and
without CPU throttling. ``at`` measures a commit instead of this checkout and
``reference`` a second one side by side, each from a temporary ``git worktree``.
What each figure measures: docs/performance.md, "bench/client.py".
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from app.live.sinks import FLAG_STALE_INPUT
from app.pilot.admin import AdminAPI
from app.pilot.server import LocalServer
from bench.client_page import SCENE_SHARE, VIEWPORT, WEBGL_RENDERER, measure_participant

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
TARGETS = {"first_frame_2_s": 0.5, "stale_pct_throttled": 5.0, "render_fps": 20.0}
METRICS = (  # key, label, digits
    ("first_frame_1_s", "start -> first frame, trial 1 [s]", 2),
    ("first_frame_2_s", "start -> first frame, trial 2 [s]", 2),
    ("stale_pct", "stale-input samples, trial 2 [%]", 1),
    ("stale_after_frame_pct", "  after its first scene frame [%]", 1),
    ("render_fps", "view render rate, trial 2 [frames/s]", 1),
    ("send_rate_hz", "input send rate, trial 2 [msg/s]", 1),
)


@dataclass
class CodeTree:
    """Code to measure: this checkout, or a commit in a temporary worktree."""

    label: str
    root: Path
    commit: str
    worktree: bool
    dirty: list[str] = field(default_factory=list)  # changed files of app/ and frontend/ (this checkout)
    app_file: str = ""

    @property
    def env(self) -> dict[str, str]:
        return {"PYTHONPATH": str(self.root)} if self.worktree else {}

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "commit": self.commit, "worktree": self.worktree, "dirty": self.dirty,
                "app_file": self.app_file}


def _git(*args: str, retries: int = 10) -> str:
    for attempt in range(retries):
        r = subprocess.run(["git", "-C", str(REPO), *args], check=False, capture_output=True, text=True)
        if r.returncode == 0:
            return r.stdout.rstrip("\n")
        if "index.lock" not in r.stderr or attempt == retries - 1:
            raise RuntimeError(f"git {' '.join(args)}: {r.stderr.strip()}")
        time.sleep(1.0)
    raise AssertionError("unreachable")


@contextlib.contextmanager
def code_tree(ref: str | None, tmp: Path, name: str) -> Iterator[CodeTree]:
    """This checkout (``ref`` None) or a detached worktree of ``ref`` under ``tmp``, removed after."""
    if ref is None:
        dirty = _git("status", "--porcelain", "--", "app", "frontend", "study_protocol").splitlines()
        yield CodeTree("this checkout", REPO, _git("rev-parse", "HEAD"), False, [d[3:] for d in dirty])
        return
    sha = _git("rev-parse", "--verify", f"{ref}^{{commit}}")
    path = tmp / f"tree-{name}-{sha[:10]}"
    _git("worktree", "add", "--detach", str(path), sha)
    try:
        yield CodeTree(f"{ref} ({sha[:10]})" if ref != sha else sha[:10], path, sha, True)
    finally:
        try:
            _git("worktree", "remove", "--force", str(path))
        except RuntimeError:
            shutil.rmtree(path, ignore_errors=True)
            _git("worktree", "prune")


def _child_env(tree: CodeTree) -> dict[str, str]:
    env = dict(tree.env)
    menagerie = REPO.parent / "shared" / "menagerie"
    if "MENAGERIE_ROOT" not in os.environ and menagerie.is_dir():
        env["MENAGERIE_ROOT"] = str(menagerie)
    return env


def check_import(tree: CodeTree, cwd: Path) -> str:
    """Which ``app`` the tree's processes import (RuntimeError if not the tree's own)."""
    r = subprocess.run([sys.executable, "-c", "import app; print(app.__file__)"], cwd=cwd, capture_output=True,
                       text=True, env={**os.environ, **_child_env(tree)}, check=True)
    app_file = r.stdout.strip()
    if not Path(app_file).resolve().is_relative_to(tree.root.resolve()):
        raise RuntimeError(f"{tree.label}: python imports app from {app_file}, not from the tree")
    return app_file


def client_protocol(tree: CodeTree, first_trial_s: float, seconds: float) -> str:
    """The tree's short protocol with two trials in each condition: ``first_trial_s``, ``seconds``."""
    data = yaml.safe_load((tree.root / "study_protocol" / "protocols" / "short.yaml").read_text())
    data["name"] = "bench-client"
    data["description"] = f"browser benchmark: trials of {first_trial_s:g} s and {seconds:g} s"
    data["trials"] = [{"kind": "training", "duration_s": float(first_trial_s)},
                      {"kind": "test", "duration_s": float(seconds)}]
    return yaml.safe_dump(data, sort_keys=False)


@dataclass
class Side:
    """One tree's server during the run, and what was measured against it."""

    tree: CodeTree
    work: Path
    server: LocalServer
    runs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def db_url(self) -> str:
        return f"sqlite:///{self.work / 'bench.db'}"


def start_side(tree: CodeTree, work: Path, first_trial_s: float, seconds: float) -> Side:
    work.mkdir(parents=True, exist_ok=True)
    protocol = work / "bench-client.yaml"
    protocol.write_text(client_protocol(tree, first_trial_s, seconds))
    cwd = tree.root if tree.worktree else work  # a worktree's server runs inside it
    tree.app_file = check_import(tree, cwd)
    server = LocalServer(f"sqlite:///{work / 'bench.db'}", cwd, protocol=str(protocol), env=_child_env(tree))
    side = Side(tree, work, server)
    server.start()
    return side


def export(side: Side) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(trials, samples) of the side's database, written by the tree's own ``teleop-study export``."""
    out = side.work / "export"
    cwd = side.tree.root if side.tree.worktree else side.work
    r = subprocess.run([sys.executable, "-m", "app.cli.main", "export", "--db", side.db_url, "--out", str(out),
                        "--no-progress"], cwd=cwd, env={**os.environ, **_child_env(side.tree)},
                       check=False, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{side.tree.label}: the export failed: {r.stderr[-800:]}")
    return pd.read_csv(out / "trials.csv"), pd.read_csv(out / "samples.csv")


def stale_figures(run: dict[str, Any], trials: pd.DataFrame, samples: pd.DataFrame) -> None:
    """Add each trial's stored samples and their stale-input share to ``run``'s trials."""
    for index, trial in enumerate(run["trials"], start=1):
        mine = samples[(samples["participant_id"] == run["participant"]) & (samples["position"] == 1)
                       & (samples["trial_index"] == index)]
        row = trials[(trials["participant_id"] == run["participant"]) & (trials["position"] == 1)
                     & (trials["trial_index"] == index)]
        stale = (mine["flags"].astype(int) & FLAG_STALE_INPUT) != 0
        trial["samples"] = len(mine)
        trial["stale_share"] = float(stale.mean()) if len(mine) else None
        trial["stale_share_after_first_frame"] = None
        if len(mine) and len(row) and trial["first_frame_at_ms"] is not None:
            started = pd.Timestamp(row["started_at"].iloc[-1])
            started = started.tz_localize("UTC") if started.tzinfo is None else started
            cut_s = trial["first_frame_at_ms"] / 1e3 - started.timestamp()
            later = stale[mine["t"] >= cut_s]
            trial["stale_share_after_first_frame"] = float(later.mean()) if len(later) else None


def run_figures(run: dict[str, Any]) -> dict[str, float | None]:
    """The table's figures of one run. A trial that did not end keeps its first frame (found
    before the give-up); its other figures are not judged (None)."""
    trials = run["trials"]
    first_frame = [t["first_frame_s"] for t in trials] + [None, None]
    second = trials[1] if len(trials) > 1 and not trials[1]["error"] else {}
    def pct(v: float | None) -> float | None:
        return None if v is None else 100.0 * v
    return {"first_frame_1_s": first_frame[0], "first_frame_2_s": first_frame[1],
            "stale_pct": pct(second.get("stale_share")),
            "stale_after_frame_pct": pct(second.get("stale_share_after_first_frame")),
            "render_fps": second.get("render_fps"), "send_rate_hz": second.get("send_rate_hz")}


def _median(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else None


def summarise(runs: list[dict[str, Any]], throttles: tuple[float, ...]) -> dict[str, dict[str, float | None]]:
    """Medians over the repeats, per throttling rate (keys "x1", "x4")."""
    out = {}
    for rate in throttles:
        figures = [run_figures(r) for r in runs if r["throttle"] == rate]
        out[f"x{rate:g}"] = {key: _median([f[key] for f in figures]) for key, _, _ in METRICS}
    return out


def _browser(playwright):
    if not Path(CHROMIUM).exists():
        raise SystemExit(f"teleop-study bench client needs {CHROMIUM} (apt-get install chromium)")
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])


def measure(sides: list[Side], *, throttles: tuple[float, ...], repeats: int, trial_s: tuple[float, float],
            viewport: tuple[int, int]) -> dict:
    """Every (repeat, throttle, side) run, alternating the sides; returns the browser's identity."""
    from playwright.sync_api import sync_playwright

    about: dict[str, Any] = {}
    with sync_playwright() as p:
        for _ in range(repeats):
            for rate in throttles:
                for side in sides:
                    browser = _browser(p)
                    try:
                        if not about:
                            page = browser.new_page()
                            about = {"chromium": browser.version, "webgl": page.evaluate(WEBGL_RENDERER)}
                            page.close()
                        with AdminAPI(side.server.url, side.server.admin_password) as admin:
                            who = admin.enrol(admin.studies()[0]["id"])
                        print(f"  {side.tree.label}: CPU x{rate:g}, participant {who['code']} ...", flush=True)
                        run = measure_participant(browser, side.server.url, who["link"], who["token"],
                                                  throttle=rate, trial_s=trial_s, viewport=viewport)
                        run["participant"] = who["code"]
                        side.runs.append(run)
                    finally:
                        browser.close()
    return about


def run(seconds: float = 30.0, *, first_trial_s: float = 20.0, throttles: tuple[float, ...] = (1.0, 4.0),
        repeats: int = 1, at: str | None = None, reference: str | None = None,
        viewport: tuple[int, int] = VIEWPORT) -> dict[str, Any]:
    """``teleop-study bench client``: the figures of this checkout (or of commit ``at``), and of
    ``reference`` when given, per CPU throttling rate; prints the table."""
    if seconds <= 0 or first_trial_s <= 0 or repeats < 1 or not throttles or min(throttles) < 1:
        raise ValueError("seconds and first_trial_s must be positive, repeats at least 1, throttles >= 1")
    tmp = Path(tempfile.mkdtemp(prefix="teleop-bench-client-"))
    sides: list[Side] = []
    load_start = os.getloadavg()
    try:
        with contextlib.ExitStack() as stack:
            trees = [stack.enter_context(code_tree(at, tmp, "measured"))]
            if reference is not None:
                trees.append(stack.enter_context(code_tree(reference, tmp, "reference")))
            for i, tree in enumerate(trees):
                sides.append(start_side(tree, tmp / f"side{i}", first_trial_s, seconds))
                stack.callback(sides[-1].server.stop)
            print(f"bench client: {', '.join(s.tree.label for s in sides)}; trials of {first_trial_s:g} s "
                  f"and {seconds:g} s", flush=True)
            try:
                about = measure(sides, throttles=throttles, repeats=repeats, trial_s=(first_trial_s, seconds),
                                viewport=viewport)
            except Exception:
                for side in sides:
                    print(f"--- {side.tree.label}: the end of its server's log\n{side.server.log_tail(60)}",
                          flush=True)
                raise
            for side in sides:
                side.server.stop()
                trials, samples = export(side)
                for r in side.runs:
                    stale_figures(r, trials, samples)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {"seconds": seconds, "first_trial_s": first_trial_s, "throttles": list(throttles),
              "repeats": repeats, "viewport": list(viewport), "scene_share": SCENE_SHARE, "targets": TARGETS, **about,
              "machine": {"cpus": os.cpu_count(), "load_average_start": load_start, "load_average": os.getloadavg()},
              "measured": {**sides[0].tree.to_dict(), "runs": sides[0].runs,
                           "median": summarise(sides[0].runs, throttles)}}
    if len(sides) > 1:
        result["reference"] = {**sides[1].tree.to_dict(), "runs": sides[1].runs,
                               "median": summarise(sides[1].runs, throttles)}
        result["ratios"] = {rate: {k: ratio(v, result["reference"]["median"][rate][k]) for k, v in m.items()}
                            for rate, m in result["measured"]["median"].items()}
    print_table(result)
    return result


def ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def print_table(r: dict[str, Any]) -> None:
    m, ref = r["measured"], r.get("reference")
    print(f"\nbench client: chromium {r.get('chromium')}, WebGL {r.get('webgl')}")
    print(f"trials of {r['first_trial_s']:g} s and {r['seconds']:g} s in a {r['viewport'][0]}x{r['viewport'][1]} "
          f"window, median of {r['repeats']} run(s); "
          f"a scene frame has >= {100 * r['scene_share']:.0f}% of the steady view's draw calls; "
          f"load average {r['machine'].get('load_average_start', [0.0])[0]:.2f} at the start, "
          f"{r['machine']['load_average'][0]:.2f} at the end, on {r['machine']['cpus']} cpus")
    dirty = f" with uncommitted changes in {', '.join(m['dirty'][:4])}{' ...' * (len(m['dirty']) > 4)}"
    print(f"measured: {m['label']}{dirty if m['dirty'] else ''}" + (f"; reference: {ref['label']}" if ref else ""))
    width = 11
    head = f"{'CPU throttling':<38s}"
    sub = f"{'measure':<38s}"
    for rate in m["median"]:
        head += "  " + f"{rate + (' (headline)' if rate == 'x4' else ''):>{width + 6 + (2 * width if ref else 0)}s}"
        sub += "  " + (f"{'measured':>{width + 6}s}{'reference':>{width}s}{'ratio':>{width}s}" if ref
                       else f"{'':>{width + 6}s}")
    print(head)
    if ref:
        print(sub)
    for key, label, digits in METRICS:
        line = f"{label:<38s}"
        for rate, values in m["median"].items():
            line += "  " + f"{_fmt(values[key], digits):>{width + 6}s}"
            if ref:
                line += f"{_fmt(ref['median'][rate][key], digits):>{width}s}"
                line += f"{_fmt(ratio(values[key], ref['median'][rate][key]), 2):>{width}s}"
        print(line)
    for side in (m, ref) if ref else (m,):
        for i, run in enumerate(side["runs"]):
            if run.get("error"):
                print(f"  {side['label']}, CPU x{run['throttle']:g}, run {i + 1}: {run['error']}")
    print(f"  targets (issue 14): trial 2 first frame <= {TARGETS['first_frame_2_s']} s; stale input <= "
          f"{TARGETS['stale_pct_throttled']:g}% at CPU x4 (the headline); render rate >= {TARGETS['render_fps']:g}"
          " frames/s")
