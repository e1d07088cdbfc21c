"""Synthetic study data with effects you choose, written as an export's tidy CSV folder.

For tests, the dashboard's demo and examples: ``write_synthetic_study(folder,
SyntheticStudy(tlx_shift={"ms": 20}))`` makes mode switching 20 TLX points
more demanding than the maps; with the defaults there is no effect at all. The
design is the paper's: mode switching first, the other conditions in a Williams
Latin square, two training and two test trials each, NASA-TLX and Likert after
each condition. The files are written by the export's own writer and codebook.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from analysis.codebook import TABLES, names, write_codebook
from analysis.csv_cells import TidyWriter
from analysis.errors import ConfigError, OutputError
from analysis.labels import PAPER_ORDER
from study_protocol import LIKERT, NASA_TLX, classify_outcome, williams_square

_T0 = datetime(2026, 1, 5, 9, 0, tzinfo=UTC)
_WAYPOINTS = np.array([[0.45, 0.0, 0.45], [0.55, -0.25, 0.12], [0.55, 0.05, 0.3],
                       [0.25, 0.4, 0.25]])  # home, cup, container, bin [m]
_TRIALS = (("training", 120.0), ("training", 120.0), ("test", 180.0), ("test", 180.0))


@dataclass(frozen=True)
class SyntheticStudy:
    """What to generate. Shifts are per condition id; a condition not named has no shift.

    tlx_shift: TLX points added to every item (more workload). likert_shift:
    scale points added to every Likert item. subtask_p: probability of each
    subtask in a test trial (default 0.6). learning: how much lower that
    probability is in training trials. position_shift: TLX points added per
    position after the first. withdrawn: extra participants who withdrew after
    their first condition (their rows are written, as an export with
    ``--include-withdrawn`` would). missing: (participant code, condition,
    instrument) responses left out. samples_per_trial: samples (at 60 Hz) of
    each trial's end-effector path.
    """

    participants: int = 15
    conditions: tuple[str, ...] = PAPER_ORDER
    tlx_shift: Mapping[str, float] = field(default_factory=dict)
    likert_shift: Mapping[str, float] = field(default_factory=dict)
    subtask_p: Mapping[str, float] = field(default_factory=dict)
    learning: float = 0.0
    position_shift: float = 0.0
    person_sd_tlx: float = 12.0
    noise_sd_tlx: float = 8.0
    person_sd_likert: float = 0.8
    noise_sd_likert: float = 0.7
    withdrawn: int = 0
    missing: tuple[tuple[str, str, str], ...] = ()
    samples_per_trial: int = 120
    seed: int = 0

    def __post_init__(self) -> None:
        if self.participants < 1 or len(self.conditions) < 1:
            raise ConfigError("a synthetic study needs at least one participant and condition")
        for c, p in self.subtask_p.items():
            if not 0 <= p <= 1 or not 0 <= p - self.learning <= 1:
                raise ConfigError(f"subtask probability of {c} must stay within 0 and 1")


#: the paper's direction of effect, for demos: mode switching more demanding, maps alike
PAPER_LIKE = SyntheticStudy(tlx_shift={"ms": 18.0}, likert_shift={"ms": -1.5},
                            subtask_p={"ms": 0.45, "noah": 0.7, "ae_loss": 0.65, "scl": 0.7},
                            learning=0.15)


def _orders(spec: SyntheticStudy) -> list[tuple[str, ...]]:
    first, rest = spec.conditions[0], spec.conditions[1:]
    if not rest:
        return [(first,)]
    return [(first, *(rest[i] for i in row)) for row in williams_square(len(rest))]


def write_synthetic_study(folder: str | Path, spec: SyntheticStudy = SyntheticStudy()) -> Path:
    """Write participants.csv, trials.csv, questionnaire.csv, events.csv, samples.csv and
    codebook.csv of a synthetic study into ``folder``; returns the folder."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create {folder}: {exc.strerror or exc}") from exc
    rng = np.random.default_rng(spec.seed)
    orders = _orders(spec)
    writers = {n: TidyWriter(folder / f"{n}.csv", names(TABLES[n])) for n in TABLES}
    ok = False
    try:
        for k in range(spec.participants + spec.withdrawn):
            _participant(writers, spec, rng, k, orders[k % len(orders)],
                         withdrawn=k >= spec.participants)
        ok = True
    finally:
        for w in writers.values():
            w.close(ok)
    write_codebook(folder)
    return folder


def _participant(writers: dict[str, TidyWriter], spec: SyntheticStudy, rng: np.random.Generator,
                 k: int, order: tuple[str, ...], withdrawn: bool) -> None:
    code = f"P{k + 1:03d}"
    start = _T0 + timedelta(days=k)
    writers["participants"].write({
        "participant_id": code, "enrolment_index": k,
        "status": "withdrawn" if withdrawn else "completed",
        "withdrawn_at": start + timedelta(minutes=20) if withdrawn else None,
        "condition_order": " ".join(order), "assignment_method": "latin_square",
        "latin_square_row": k % max(1, len(_orders(spec))), "assignment_seed": None})
    tlx_person = rng.normal(0.0, spec.person_sd_tlx)
    likert_person = rng.normal(0.0, spec.person_sd_likert)
    for position, condition in enumerate(order, start=1):
        if withdrawn and position > 1:
            return
        for index, (kind, duration) in enumerate(_TRIALS, start=1):
            _trial(writers, spec, rng, code, condition, position, index, kind, duration,
                   start + timedelta(minutes=15 * position + 4 * index))
        shift = spec.tlx_shift.get(condition, 0.0) + spec.position_shift * (position - 1)
        answers = {
            NASA_TLX.id: {i: _on_scale(50 + tlx_person + shift + rng.normal(0, spec.noise_sd_tlx),
                                       NASA_TLX.minimum, NASA_TLX.maximum, NASA_TLX.step)
                          for i in NASA_TLX.item_ids},
            LIKERT.id: {i: _on_scale(4 + likert_person + spec.likert_shift.get(condition, 0.0)
                                     + rng.normal(0, spec.noise_sd_likert),
                                     LIKERT.minimum, LIKERT.maximum, LIKERT.step)
                        for i in LIKERT.item_ids},
        }
        for instrument, items in answers.items():
            if (code, condition, instrument) in spec.missing:
                continue
            for item, value in items.items():
                writers["questionnaire"].write({
                    "participant_id": code, "condition": condition, "position": position,
                    "instrument": instrument, "item": item, "value": value})


def _on_scale(value: float, low: int, high: int, step: int) -> int:
    return int(np.clip(round(value / step) * step, low, high))


def _trial(writers: dict[str, TidyWriter], spec: SyntheticStudy, rng: np.random.Generator,
           code: str, condition: str, position: int, index: int, kind: str, duration: float,
           started: datetime) -> None:
    p = spec.subtask_p.get(condition, 0.6) - (spec.learning if kind == "training" else 0.0)
    grab = bool(rng.random() < p)
    pour = grab and bool(rng.random() < p)
    dispose = grab and bool(rng.random() < p)
    grab_s = float(rng.uniform(15, 60)) if grab else None
    pour_s = grab_s + float(rng.uniform(10, 40)) if pour and grab_s is not None else None
    dispose_s = (max(grab_s, pour_s or 0.0) + float(rng.uniform(10, 40))
                 if dispose and grab_s is not None else None)
    resets = int(rng.poisson(1.5 * (1.0 - p)))
    outcome = classify_outcome(grab, pour, dispose)
    writers["trials"].write({
        "participant_id": code, "condition": condition, "position": position,
        "trial_index": index, "trial_kind": kind, "duration_s": duration, "resets": resets,
        "grab": grab, "pour": pour, "dispose": dispose, "outcome": outcome,
        "status": "completed", "attempt": 1, "step_id": f"c{position}.trial{index}",
        "gripper_toggles": 2 * int(grab), "grab_s": grab_s, "pour_s": pour_s,
        "dispose_s": dispose_s, "outcome_automatic": outcome, "outcome_overridden": False,
        "override_note": None, "started_at": started})
    for r in range(resets):
        writers["events"].write({
            "participant_id": code, "time": started + timedelta(seconds=10.0 * (r + 1)),
            "kind": "reset", "condition": condition, "position": position, "trial_index": index,
            "attempt": 1, "payload": '{"source": "button"}'})
    _samples(writers["samples"], spec, rng, code, condition, position, index)


def _samples(writer: TidyWriter, spec: SyntheticStudy, rng: np.random.Generator, code: str,
             condition: str, position: int, index: int) -> None:
    n = spec.samples_per_trial
    if n <= 0:
        return
    s = np.linspace(0.0, len(_WAYPOINTS) - 1, n)
    base = np.array([np.interp(s, np.arange(len(_WAYPOINTS)), _WAYPOINTS[:, a]) for a in range(3)]).T
    wobble = 0.01 * (1 + spec.conditions.index(condition))
    path = base + np.cumsum(rng.normal(0, wobble / np.sqrt(n), size=(n, 3)), axis=0)
    keys = {"participant_id": code, "condition": condition, "position": position,
            "trial_index": index, "attempt": 1}
    for seq in range(n):
        writer.write({**keys, "seq": seq, "t": seq / 60.0, "stick_x": 0.0, "stick_y": 0.0,
                      "buttons": 0, **{f"q{i}": 0.0 for i in range(1, 8)},
                      **{f"qd_cmd{i}": 0.0 for i in range(1, 8)},
                      "ee_x": float(path[seq, 0]), "ee_y": float(path[seq, 1]),
                      "ee_z": float(path[seq, 2]), "ee_qw": 1.0, "ee_qx": 0.0, "ee_qy": 0.0,
                      "ee_qz": 0.0, "cup_x": 0.0, "cup_y": 0.0, "cup_z": 0.0, "cup_qw": 1.0,
                      "cup_qx": 0.0, "cup_qy": 0.0, "cup_qz": 0.0, "flags": 0})
