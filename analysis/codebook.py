"""The tidy CSV files of an export (docs/design.md section 5) and their codebook.

One row per observation, snake_case columns. :data:`TABLES` lists every file's
columns with type, unit and meaning; :func:`write_codebook` writes them as
``codebook.csv`` (columns ``file, column, type, unit, meaning``) beside the data.

Types: ``string``; ``integer``; ``number`` (decimal, ``.`` as separator);
``boolean`` (``1``/``0``); ``datetime`` (ISO 8601 in UTC); ``json`` (a JSON
object as text). An empty cell is a missing value. A text cell that would
start with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return is written with
a leading ``'`` so that a spreadsheet shows it instead of running it.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Column:
    """One column of a tidy file: ``type`` as in the module docstring, ``unit`` ("" if none)."""

    name: str
    type: str
    unit: str
    meaning: str


def _c(name: str, type_: str, unit: str, meaning: str) -> Column:
    return Column(name, type_, unit, meaning)


_PID = _c("participant_id", "string", "", "pseudonymous participant code (P001, P002, ...)")
_COND = _c("condition", "string", "", "condition (mapping) id: ms, noah, ae_loss, scl or another "
                                      "id of the protocol")
_POS = _c("position", "integer", "", "place of the condition in the participant's order (1 = first)")
_TRIAL = _c("trial_index", "integer", "", "trial number within the condition (1-based, protocol "
                                          "order: training trials first)")
_ATTEMPT = _c("attempt", "integer", "", "attempt at this trial (2 = repeated after an interruption)")
#: the last column of every file but participants.csv (there, ``status`` says it)
_WITHDRAWN = _c("withdrawn", "boolean", "", "the participant withdrew from the study (rows of "
                                           "withdrawn participants are exported only with "
                                           "--include-withdrawn)")

PARTICIPANTS: tuple[Column, ...] = (
    _PID,
    _c("enrolment_index", "integer", "", "0 for the first participant enrolled"),
    _c("status", "string", "", "enrolled, active, completed or withdrawn"),
    _c("withdrawn_at", "datetime", "UTC", "when the participant withdrew (empty otherwise)"),
    _c("condition_order", "string", "", "condition ids in the order the participant met them, "
                                        "separated by spaces"),
    _c("assignment_method", "string", "", "how the order was drawn: latin_square or random"),
    _c("latin_square_row", "integer", "", "row of the Latin square (latin_square only)"),
    _c("assignment_seed", "integer", "", "seed of the random order (random only)"),
    _c("withdrawal_reason", "string", "", "why the participant withdrew, as the experimenter or "
                                          "the participant's page gave it (free text; empty: "
                                          "not withdrawn or no reason given)"),
)

TRIALS: tuple[Column, ...] = (
    _PID, _COND, _POS, _TRIAL,
    _c("trial_kind", "string", "", "training or test"),
    _c("duration_s", "number", "s", "how long the trial's clock ran: its active time, pauses "
                                    "and the wait for the participant's page left out"),
    _c("resets", "integer", "count", "times the participant reset the robot to its start pose"),
    _c("grab", "boolean", "", "the cup was grabbed"),
    _c("pour", "boolean", "", "the contents were poured into the container"),
    _c("dispose", "boolean", "", "the cup was thrown into the bin"),
    _c("outcome", "string", "", "final outcome: the experimenter's override if any, else the "
                                "automatic one; full, no_pour, partial or none"),
    _c("status", "string", "", "completed, interrupted (server stopped), aborted (withdrawal) or "
                               "running; the analysis uses completed trials only"),
    _ATTEMPT,
    _c("step_id", "string", "", "protocol step of the trial (c2.trial3 = position 2, trial 3)"),
    _c("gripper_toggles", "integer", "count", "times the gripper was opened or closed"),
    _c("grab_s", "number", "s", "time from the trial's start to the grab (empty: not achieved)"),
    _c("pour_s", "number", "s", "time from the trial's start to the pour (empty: not achieved)"),
    _c("dispose_s", "number", "s", "time from the trial's start to the disposal (empty: not "
                                   "achieved)"),
    _c("outcome_automatic", "string", "", "the outcome the subtask detectors gave"),
    _c("outcome_overridden", "boolean", "", "an experimenter corrected the outcome"),
    _c("override_note", "string", "", "the experimenter's reason for the correction (free text)"),
    _c("started_at", "datetime", "UTC", "when the trial started"),
    _c("paused_s", "number", "s", "time the trial's clock was held after it started: the "
                                  "experimenter's pauses and the participant's page away (hidden, "
                                  "reloading, no view or controller); empty: not measured"),
    _c("waited_s", "number", "s", "time the trial waited for the participant's page (the 3-D view "
                                  "shown and a controller working) before its clock started"),
    _c("ended_at", "datetime", "UTC", "when the trial ended (empty: still running); for an "
                                      "interrupted trial, when the restarted server found it "
                                      "stopped, later than it really stopped"),
    _c("mode_switches", "integer", "count", "times the participant switched the controlled axes "
                                            "with the mode button (mode-switching conditions; 0 "
                                            "under an action map): the trial's mode events"),
    _WITHDRAWN,
)

QUESTIONNAIRE: tuple[Column, ...] = (
    _PID, _COND, _POS,
    _c("instrument", "string", "", "nasa_tlx or likert"),
    _c("item", "string", "", "nasa_tlx: mental, physical, temporal, performance, effort, "
                             "frustration; likert: intuitive, precise, smoothness, undo, control"),
    _c("value", "number", "points", "the rating: nasa_tlx 0-100 (high = more workload; for "
                                    "performance, high = failure), likert 1-7 (7 = strongly "
                                    "agree)"),
    _WITHDRAWN,
)

EVENTS: tuple[Column, ...] = (
    _PID,
    _c("time", "datetime", "UTC", "when it happened"),
    _c("kind", "string", "", "what happened (session, reset, trial_interrupted, outcome_override, "
                             "withdrawn, clock_start (the trial's clock started: payload waited_s), "
                             "pause and resume (payload reason: experimenter or page; t, the trial "
                             "time; paused_s so far), page_warning (payload kind render_fps or "
                             "stale_input, value, limit), session_closed (the live session was "
                             "closed: payload reason, trial_id of a trial it ended), link_reissued "
                             "(the participant got a new link; the old one stopped working), ...)"),
    _c("condition", "string", "", "condition of the event's trial (empty: not about a trial)"),
    _c("position", "integer", "", "position of that condition"),
    _c("trial_index", "integer", "", "trial number of the event's trial"),
    _c("attempt", "integer", "", "attempt of the event's trial"),
    _c("payload", "json", "", "details of the event; names of experimenters and network "
                              "addresses are removed"),
    _WITHDRAWN,
)

#: the value columns of a sample, in the order the database stores them
SAMPLE_VALUES: tuple[Column, ...] = (
    _c("t", "number", "s", "time since the trial started"),
    _c("stick_x", "number", "1", "stick x axis, -1 to 1"),
    _c("stick_y", "number", "1", "stick y axis, -1 to 1"),
    _c("buttons", "integer", "bit mask", "button presses applied in this step: bit0 (1) gripper "
                                         "(opened or closed), bit1 (2) reset (the arm starts back "
                                         "to its start pose), bit2 (4) mode (under an action map a "
                                         "mode press switches nothing); several presses of one "
                                         "button in a step set its bit once; no other bit is used"),
    *(_c(f"q{i}", "number", "rad", f"position of joint {i}") for i in range(1, 8)),
    *(_c(f"qd_cmd{i}", "number", "rad/s", f"commanded velocity of joint {i}") for i in range(1, 8)),
    *(_c(f"ee_{a}", "number", "m", f"end-effector position {a}, world frame") for a in "xyz"),
    *(_c(f"ee_q{a}", "number", "1", f"end-effector orientation, unit quaternion component {a}")
      for a in "wxyz"),
    *(_c(f"cup_{a}", "number", "m", f"cup position {a}, world frame; empty on a real robot (no "
                                      "simulated cup)") for a in "xyz"),
    *(_c(f"cup_q{a}", "number", "1", f"cup orientation, unit quaternion component {a}; empty on a "
                                     "real robot") for a in "wxyz"),
    _c("flags", "integer", "bit mask", "state of the control loop after this step: bit0 (1) the "
                                       "arm is moving back to its start pose after a reset (the "
                                       "stick is ignored meanwhile), bit1 (2) the gripper is "
                                       "commanded closed, bit2 (4) the input was stale (no input "
                                       "from the page for over 0.25 s, or the page hidden: the stick "
                                       "counted as centred); no other bit is used"),
)
SAMPLE_VALUE_NAMES: tuple[str, ...] = tuple(c.name for c in SAMPLE_VALUES)

SAMPLE_KEYS: tuple[Column, ...] = (
    _PID, _COND, _POS, _TRIAL, _ATTEMPT,
    _c("seq", "integer", "", "number of the sample within its trial (0, 1, 2, ... at 60 Hz)"),
)
#: the columns of ``samples.csv`` after its value columns
SAMPLE_TAIL: tuple[Column, ...] = (_WITHDRAWN,)


def sample_columns(value_names: Sequence[str] = SAMPLE_VALUE_NAMES) -> tuple[Column, ...]:
    """The columns of ``samples.csv`` for these value columns (undocumented ones say so)."""
    known = {c.name: c for c in SAMPLE_VALUES}
    values = tuple(known.get(n, _c(n, "number", "", "(not documented)")) for n in value_names)
    return SAMPLE_KEYS + values + SAMPLE_TAIL


#: the tidy files and their columns (samples.csv: :func:`sample_columns`)
TABLES: dict[str, tuple[Column, ...]] = {
    "participants": PARTICIPANTS,
    "trials": TRIALS,
    "questionnaire": QUESTIONNAIRE,
    "events": EVENTS,
    "samples": sample_columns(),
}


def names(columns: Iterable[Column]) -> list[str]:
    """The column names."""
    return [c.name for c in columns]


def write_codebook(folder: str | Path, tables: dict[str, tuple[Column, ...]] | None = None) -> Path:
    """Write ``codebook.csv`` (file, column, type, unit, meaning) into ``folder``; returns its path."""
    path = Path(folder) / "codebook.csv"
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["file", "column", "type", "unit", "meaning"])
        for file, columns in (tables or TABLES).items():
            for c in columns:
                writer.writerow([f"{file}.csv", c.name, c.type, c.unit, c.meaning])
    return path
