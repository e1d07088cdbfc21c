"""Single-blind: while a learned map drives the arm, nothing the participant receives (the
status messages, the viser scene's node names and strings) names the map, its variant or
its file."""

from __future__ import annotations

import asyncio
import re
import threading
import time

import pytest

from app.live import Condition, SessionRuntime
from app.sim.viewer.wire import FrameLog, watch
from tests.app.live.conftest import StickFeeder

# every condition id and paper name of the action maps, in any case
BLIND_WORDS = {"scl", "ae", "ae_loss", "aeloss", "noah", "noah_loss", "noahloss", "hypernetwork", "autoencoder",
               "linear", "loss", "variant", "map"}


def words(texts) -> set[str]:
    return {w.lower() for text in texts for w in re.split(r"[^A-Za-z0-9]+", str(text)) if w} | \
           {w.lower() for text in texts for w in re.split(r"[^A-Za-z0-9_]+", str(text)) if w}


def strings_in(value) -> set[str]:
    if isinstance(value, dict):
        return set().union(*(strings_in(k) | strings_in(v) for k, v in value.items())) if value else set()
    if isinstance(value, (list, tuple)):
        return set().union(*(strings_in(v) for v in value)) if value else set()
    return {str(value)} if value is not None else set()


@pytest.mark.slow  # trains a map
def test_a_map_driven_session_names_no_map(noah_map):
    assert noah_map.variant == "noah"
    secret = {str(v) for v in noah_map.meta.values() if isinstance(v, str)}  # fingerprints, file names...
    with SessionRuntime(name="blind") as runtime:
        log = FrameLog()
        connected = threading.Event()

        async def viewer() -> None:
            ready = asyncio.Event()
            task = asyncio.create_task(watch(f"ws://127.0.0.1:{runtime.port}", 2.0, log, ready))
            await ready.wait()
            connected.set()
            await task

        thread = threading.Thread(target=lambda: asyncio.run(viewer()), daemon=True)
        thread.start()
        assert connected.wait(10)
        runtime.start_trial(11, 30, Condition("action_map", action_map=noah_map, speed_gain=1.0)).result(2)
        channel = runtime.open_input()
        statuses = []
        with StickFeeder(channel, lambda t: (0.9, -0.4)) as page:
            for i in range(12):
                page.buttons["mode"] = i // 4  # the mode button does nothing with a map
                statuses.append(runtime.status_message())
                time.sleep(0.1)
        thread.join(10)
        channel.close()
    assert "link7" in log.posed_leaves  # the map moved the arm on the page
    assert all(set(s) == {"type", "t_left", "subtasks", "mode", "latency_ms", "running", "paused", "clock", "last_end",
                                     "waiting_for", "arm"}
               for s in statuses)
    assert all(s["mode"] is None and s["running"] for s in statuses)
    received = set().union(*(strings_in(s) for s in statuses)) | log.strings | log.node_names
    assert not words(received) & BLIND_WORDS, words(received) & BLIND_WORDS
    assert not {s for s in received for x in secret if x and x in s}
    # no GUI element: only the placement of viser's (empty, minimised) control panel
    assert {t for t in log.types if t.startswith("Gui")} <= {"GuiSetPanelPositionMessage", "GuiSetPanelWidthMessage",
                                                              "GuiSetPanelHeightMessage", "GuiSetPanelCollapsedMessage"}


@pytest.mark.parametrize("mode, label", [("translate_xy", "translate XY"), ("rotate_roll_pitch", "rotate roll/pitch"),
                                         (None, None)])
def test_modes_are_shown_by_neutral_labels(mode, label):
    from app.live import mode_label

    assert mode_label(mode) == label
