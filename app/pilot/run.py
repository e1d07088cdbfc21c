"""A pilot study: N scripted participants through the whole protocol against one server.

:func:`run_pilot` creates a study with the protocol (or uses a fresh server's empty
default study of that protocol), enrols the participants, runs them concurrently
(one thread each, at most ``concurrency`` at once) and summarises, per condition,
what the experimenter's API reports of their trials. Questionnaires are answered
from a seeded :class:`~app.pilot.answers.QuestionnaireModel`; the stick follows
via-points of the demonstrations (:class:`~app.pilot.steering.ViaPointSteering`) or
pushes constantly.
"""

from __future__ import annotations

import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from app.config import PROJECT_ROOT
from app.pilot.admin import AdminAPI
from app.pilot.answers import QuestionnaireModel
from app.pilot.participant import ScriptedParticipant
from app.pilot.steering import ConstantSteering, Steering, ViaPointSteering, hand_via_points
from study_protocol import SUBTASKS

DEMOS = PROJECT_ROOT / "maps" / "demos.npz"
OUTCOMES = ("full", "no_pour", "partial", "none")


@dataclass(frozen=True)
class PilotConfig:
    """participants: how many; protocol: a bundled name or a YAML file; seed: answers and
    dither; steering: ``via`` (demonstration via-points, seen in the 3-D view) or
    ``constant``; demos: the demonstration file of the via-points; concurrency: at most
    this many at once (the server runs at most 16 live sessions)."""

    participants: int
    protocol: str = "short"
    seed: int = 0
    steering: Literal["via", "constant"] = "via"
    demos: Path = DEMOS
    concurrency: int = 8
    via_every: int = 6  # demonstration samples between via-points


def _study(admin: AdminAPI, protocol: str) -> dict:
    from app.services.protocols import protocol_text

    name, text = protocol_text(protocol)
    studies = admin.studies()
    fresh = [s for s in studies if s["protocol_name"] == name and s["participants"] == 0]
    if fresh:
        return fresh[0]
    label = time.strftime("%Y-%m-%d %H:%M:%S")
    return admin.create_study(f"pilot {label} ({name})", protocol_yaml=text)


def _steerings(config: PilotConfig) -> list[Steering]:
    if config.steering == "constant":
        return [ConstantSteering() for _ in range(config.participants)]
    from app.sim.demo_file import read_demo_file
    from app.sim.scene import SceneConfig, build_spec

    trajectories, _ = read_demo_file(config.demos)
    complete = [t for t in trajectories if t.complete] or trajectories
    model = build_spec(SceneConfig()).compile()
    out: list[Steering] = []
    for i in range(config.participants):
        demo = complete[(config.seed + i) % len(complete)]
        points = hand_via_points(demo.joint_positions, demo.gripper, config.via_every, model)
        out.append(ViaPointSteering(points, seed=config.seed * 1000 + i))
    return out


def summarise(trials_by_participant: dict[int, list[dict]]) -> dict[str, dict[str, Any]]:
    """Per condition: completed trials, their outcomes, how often each subtask was done,
    mean resets and gripper presses (interrupted or aborted attempts are counted apart)."""
    out: dict[str, dict[str, Any]] = {}
    for trials in trials_by_participant.values():
        for t in trials:
            c = out.setdefault(t["condition_id"], {"trials": 0, "not_completed": 0, "outcomes": Counter(),
                                                   **dict.fromkeys(SUBTASKS, 0), "resets": 0,
                                                   "gripper_toggles": 0})
            if t["status"] != "completed":
                c["not_completed"] += 1
                continue
            c["trials"] += 1
            c["outcomes"][t["override_outcome"] or t["outcome"] or "none"] += 1
            for s in SUBTASKS:
                c[s] += t[f"{s}_s"] is not None
            c["resets"] += t["resets"]
            c["gripper_toggles"] += t["gripper_toggles"]
    for c in out.values():
        c["outcomes"] = {o: c["outcomes"].get(o, 0) for o in OUTCOMES}
    return out


def run_pilot(url: str, password: str, config: PilotConfig, log=print) -> dict[str, Any]:
    """Run the pilot against the server at ``url`` (the experimenter's ``password``)."""
    if config.participants < 1:
        raise ValueError("a pilot needs at least one participant")
    model = QuestionnaireModel(seed=config.seed)
    with AdminAPI(url, password) as admin:
        study = _study(admin, config.protocol)
        labels = {c["label"]: c["id"] for c in study["conditions"]}
        steerings = _steerings(config)
        enrolled = [admin.enrol(study["id"]) for _ in range(config.participants)]
        log(f"pilot: study {study['id']} ({study['name']}), {len(enrolled)} participants enrolled")

        def one(i: int) -> dict[str, Any]:
            def answer(instrument: dict, step: dict) -> dict[str, int]:
                return model.answer(i, labels.get(step.get("label"), step.get("label") or "?"), instrument)

            p = ScriptedParticipant(url, enrolled[i]["token"], steering=steerings[i], answer=answer)
            started = time.monotonic()
            try:
                final = p.run()
                result = {"status": final["status"], "error": None}
            except Exception as exc:  # noqa: BLE001 - reported per participant
                result = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            finally:
                p.close()
            log(f"pilot: participant {enrolled[i]['id']} ({enrolled[i]['code']}): {result['status']} "
                f"after {time.monotonic() - started:.0f} s" + (f" - {result['error']}" if result["error"] else ""))
            return {"participant_id": enrolled[i]["id"], "code": enrolled[i]["code"],
                    "condition_order": enrolled[i]["condition_order"], **result}

        with ThreadPoolExecutor(max(1, min(config.concurrency, config.participants, 16))) as pool:
            results = list(pool.map(one, range(config.participants)))
        trials = {r["participant_id"]: admin.trials(r["participant_id"]) for r in results}
    return {"study_id": study["id"], "study": study["name"], "protocol": config.protocol, "seed": config.seed,
            "steering": config.steering, "participants": results, "conditions": summarise(trials)}


def print_summary(result: dict[str, Any]) -> None:
    done = sum(r["status"] == "complete" for r in result["participants"])
    print(f"\npilot study {result['study_id']} ({result['study']}): {done} of {len(result['participants'])} "
          f"participants complete; steering: {result['steering']}")
    print(f"{'condition':<10s} {'trials':>6s} " + " ".join(f"{o:>8s}" for o in OUTCOMES)
          + f" {'grab':>5s} {'pour':>5s} {'dispose':>7s} {'resets':>6s} {'gripper':>7s} {'other':>5s}")
    for cid, c in sorted(result["conditions"].items()):
        print(f"{cid:<10s} {c['trials']:>6d} " + " ".join(f"{c['outcomes'][o]:>8d}" for o in OUTCOMES)
              + f" {c['grab']:>5d} {c['pour']:>5d} {c['dispose']:>7d} {c['resets']:>6d} {c['gripper_toggles']:>7d}"
              f" {c['not_completed']:>5d}")
    print("(trials: completed trials; outcomes and subtasks counted over them; other: interrupted or aborted "
          "attempts)")
