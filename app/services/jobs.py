"""Background training of maps from the dashboard: ``teleop-study train`` in a child process.

A job runs the project's own command (the same that remakes the default maps) with
``--progress-jsonl``: it follows the JSON line the trainer prints after each epoch
(its ``on_epoch``), and when it is done runs ``teleop-study audit`` on the new map;
the experimenter polls :meth:`TrainingJobs.get`. Jobs run one at a time (2
cores: a second would halve both and slow the live sessions).
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

TAIL_LINES = 20  # lines of the trainer's other output kept for a failure's message


@dataclass
class Job:
    id: str
    variant: str
    data: str
    out: str
    epochs: int
    state: str = "queued"  # queued, running, done, failed
    progress: float = 0.0  # epochs done / epochs
    loss: float | None = None  # the last epoch's mean training loss
    message: str = ""
    result: dict[str, Any] = field(default_factory=dict)
    audit: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("id", "variant", "data", "out", "epochs", "state", "progress",
                                              "loss", "message", "result", "audit")}


def epoch_of(line: str) -> dict[str, Any] | None:
    """The trainer's progress line ``{"epoch": E, "epochs": N, "loss": L}``, or None for any
    other output (a warning, the final message)."""
    if not line.startswith("{"):
        return None
    try:
        value = json.loads(line)
    except ValueError:
        return None
    ok = isinstance(value, dict) and all(isinstance(value.get(k), (int, float)) for k in ("epoch", "epochs", "loss"))
    return value if ok else None


class TrainingJobs:
    def __init__(self) -> None:
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._one_at_a_time = threading.Lock()

    def submit(self, *, data: Path, variant: str, out: Path, epochs: int) -> Job:
        job = Job(uuid.uuid4().hex[:12], variant, str(data), str(out), epochs)
        with self._lock:
            self._jobs[job.id] = job
        threading.Thread(target=self._run, args=(job,), name=f"train-{job.id}", daemon=True).start()
        return job

    def get(self, job_id: str) -> Job | None:
        return self._jobs.get(job_id)

    def list(self) -> list[Job]:
        return list(self._jobs.values())

    def _run(self, job: Job) -> None:
        with self._one_at_a_time:
            job.state = "running"
            out = Path(job.out)
            report, audit = out.parent / f".{out.name}.train.json", out.parent / f".{out.name}.audit.json"
            command = [sys.executable, "-m", "app.cli.main", "train", "--data", job.data, "--variant",
                       job.variant, "--epochs", str(job.epochs), "--out", job.out, "--json", str(report),
                       "--progress-jsonl"]
            try:
                # one pipe for both streams: a full stderr pipe could not stall the trainer
                proc = subprocess.Popen(command, stderr=subprocess.STDOUT, stdout=subprocess.PIPE, text=True,
                                        bufsize=1)
                tail: list[str] = []
                assert proc.stdout is not None  # stdout=PIPE
                for line in proc.stdout:
                    epoch = epoch_of(line)
                    if epoch is None:
                        tail = [*tail, line.rstrip()][-TAIL_LINES:]
                    else:
                        job.progress, job.loss = epoch["epoch"] / max(epoch["epochs"], 1), epoch["loss"]
                if proc.wait() != 0:
                    said = [t for t in tail if t.strip()]
                    job.state, job.message = "failed", said[-1] if said else "failed"
                    return
                job.result = json.loads(report.read_text())
                done = subprocess.run([sys.executable, "-m", "app.cli.main", "audit", job.out, "--json", str(audit)],
                                      capture_output=True, text=True)
                if done.returncode == 0:
                    job.audit = json.loads(audit.read_text())
                job.state, job.progress, job.message = "done", 1.0, f"saved to {job.out}"
            except Exception as exc:  # noqa: BLE001 - reported to the experimenter
                job.state, job.message = "failed", str(exc)
            finally:
                for p in (report, audit):
                    p.unlink(missing_ok=True)
