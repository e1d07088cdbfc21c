"""The session state machine: pure functions from (plan, state, action) to a new state.

A session walks the steps of its :class:`SessionPlan` in order, through the actions
``consent``, ``start_trial``, ``finish_trial``, ``interrupt_trial`` (a crash: the trial
runs again as the next attempt), ``submit_questionnaire``, ``finish`` and ``withdraw``.
Steps cannot be skipped, repeated or gone back to; a forbidden action raises
:class:`TransitionError`. States are immutable, and :func:`replay` rebuilds one from the
stored events. Each action's rule: docs/design.md, "study_protocol/session.py".
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, Literal, get_args

from pydantic import Field, ValidationError, model_validator

from study_protocol.errors import ProtocolError, TransitionError
from study_protocol.plan import SessionPlan, StepKind
from study_protocol.schema import Frozen, raise_rule_errors

Action = Literal["consent", "start_trial", "finish_trial", "interrupt_trial",
                 "submit_questionnaire", "finish", "withdraw"]
ACTIONS: tuple[str, ...] = get_args(Action)
Status = Literal["active", "withdrawn", "complete"]

_STEP_KIND: dict[str, StepKind] = {
    "consent": "consent", "start_trial": "trial", "finish_trial": "trial", "interrupt_trial": "trial",
    "submit_questionnaire": "questionnaire", "finish": "final",
}


class SessionState(Frozen):
    """Where a session is.

    ``step`` is the id of the current step (for a withdrawn session, the step it
    was withdrawn at; ``None`` once complete). On a trial step, ``attempt`` counts
    the attempts started so far and ``running`` says whether the latest one runs.
    """

    status: Status = "active"
    step: str | None = "consent"
    attempt: int = Field(0, ge=0, strict=True)
    running: bool = Field(False, strict=True)

    @model_validator(mode="after")
    def _consistent(self) -> SessionState:
        errors: list[tuple[tuple[str | int, ...], str, object]] = []
        if (self.status == "complete") != (self.step is None):
            errors.append((("step",), "a complete session has no current step, any other has one", self.step))
        if self.running and (self.status != "active" or self.attempt == 0):
            errors.append((("running",), "only an active session with a started attempt runs a trial",
                           self.running))
        raise_rule_errors("SessionState", errors)
        return self

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict; :meth:`from_dict` reads it back."""
        return self.model_dump(mode="json")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], plan: SessionPlan | None = None) -> SessionState:
        """Read a dict made by :meth:`to_dict`; with ``plan``, also check the state fits it.

        Raises ProtocolError if it does not."""
        try:
            state = cls.model_validate(data)
        except ValidationError as exc:
            raise ProtocolError("invalid session state: " + "; ".join(
                f"{'.'.join(map(str, e['loc'])) or 'state'}: {e['msg']}"
                for e in exc.errors(include_url=False))) from None
        if plan is not None and state.step is not None:
            step = plan.step(state.step)
            if state.attempt and step.kind != "trial":
                raise ProtocolError(f"invalid session state: attempt {state.attempt} at {step.id!r}, "
                                    f"which is a {step.kind} step, not a trial")
        return state

    @property
    def terminal(self) -> bool:
        """True once the session is withdrawn or complete."""
        return self.status != "active"


class Event(Frozen):
    """One stored action: ``{"action": "start_trial", "step": "c1.trial1"}``."""

    action: Action
    step: str | None = None


def start_session(plan: SessionPlan) -> SessionState:
    """The state of a new session: at its first step (consent)."""
    return SessionState(step=plan.steps[0].id)


def describe(plan: SessionPlan, state: SessionState) -> str:
    """Where the session is, in words: ``at 'c1.trial2' (trial, attempt 1 running)``."""
    if state.status == "complete":
        return "complete"
    if state.status == "withdrawn":
        return f"withdrawn at {state.step!r}"
    step = plan.step(state.step)  # type: ignore[arg-type]
    if step.kind != "trial":
        return f"at {step.id!r} ({step.kind})"
    if state.attempt == 0:
        return f"at {step.id!r} (trial, not started)"
    return f"at {step.id!r} (trial, attempt {state.attempt} {'running' if state.running else 'interrupted'})"


def allowed_actions(plan: SessionPlan, state: SessionState) -> tuple[str, ...]:
    """The actions allowed now (each for the current step)."""
    if state.terminal:
        return ()
    kind = plan.step(state.step).kind  # type: ignore[arg-type]
    own: tuple[str, ...]
    if kind == "trial":
        own = ("finish_trial", "interrupt_trial") if state.running else ("start_trial",)
    else:
        own = tuple(a for a, k in _STEP_KIND.items() if k == kind)
    return own + ("withdraw",)


def apply(plan: SessionPlan, state: SessionState, action: str, step_id: str | None = None) -> SessionState:
    """The state after ``action`` on step ``step_id``; TransitionError if it is not allowed.

    ``step_id`` may be left out for ``withdraw`` (it then means the current step).
    """
    def refuse(reason: str) -> TransitionError:
        what = f"{action} {step_id!r}" if step_id is not None else action
        return TransitionError(f"cannot {what}: {reason}; the session is {describe(plan, state)}",
                               action=action, step=step_id, current=state.step)

    if action not in ACTIONS:
        raise refuse(f"unknown action; actions: {', '.join(ACTIONS)}")
    if state.status == "complete":
        raise refuse("nothing happens after completion")
    if state.status == "withdrawn":
        raise refuse("nothing happens after withdrawal")
    if step_id is not None and step_id != state.step:
        if step_id not in plan.step_ids:
            raise refuse("the plan has no such step")
        if plan.index(step_id) < plan.index(state.step):  # type: ignore[arg-type]
            raise refuse("that step is already done and cannot be taken again")
        raise refuse(f"steps are taken in order, and {state.step!r} is not done yet")
    if action == "withdraw":
        return state.model_copy(update={"status": "withdrawn", "running": False})
    if step_id is None:
        raise refuse("name the step the action is for")
    here = plan.index(step_id)
    kind, wanted = plan.steps[here].kind, _STEP_KIND[action]
    if kind != wanted:
        raise refuse(f"it is a {kind} step, and {action} is for a {wanted} step")
    if action == "start_trial":
        if state.running:
            raise refuse(f"attempt {state.attempt} is already running")
        return state.model_copy(update={"attempt": state.attempt + 1, "running": True})
    if action in ("finish_trial", "interrupt_trial") and not state.running:
        raise refuse("no attempt of this trial is running")
    if action == "interrupt_trial":
        return state.model_copy(update={"running": False})
    return _advance(plan, here)


def _advance(plan: SessionPlan, here: int) -> SessionState:
    if here + 1 < len(plan.steps):
        return SessionState(step=plan.steps[here + 1].id)
    return SessionState(status="complete", step=None)


def apply_event(plan: SessionPlan, state: SessionState, event: Event) -> SessionState:
    """:func:`apply` for a stored :class:`Event`."""
    return apply(plan, state, event.action, event.step)


def replay(plan: SessionPlan, events: Iterable[Event | Mapping[str, Any]]) -> SessionState:
    """Rebuild a session's state from its events, oldest first.

    Events may be :class:`Event` objects or mappings with ``action`` and ``step``
    (other keys, such as a timestamp, are ignored). A bad event raises
    TransitionError (or ProtocolError if malformed) naming its 0-based index.
    """
    state = start_session(plan)
    for i, raw in enumerate(events):
        if isinstance(raw, Event):
            event = raw
        else:
            try:
                event = Event.model_validate({"action": raw["action"], "step": raw.get("step")})
            except (KeyError, TypeError, AttributeError, ValidationError) as exc:
                raise ProtocolError(f"event {i} is not a valid event ({raw!r}): {exc}") from None
        try:
            state = apply_event(plan, state, event)
        except TransitionError as exc:
            raise TransitionError(f"event {i}: {exc}", action=exc.action, step=exc.step,
                                  current=exc.current) from None
    return state


def consent(plan: SessionPlan, state: SessionState) -> SessionState:
    """The participant gave consent."""
    return apply(plan, state, "consent", "consent")


def start_trial(plan: SessionPlan, state: SessionState, step_id: str) -> SessionState:
    """Start the next attempt of trial ``step_id`` (``state.attempt`` is its number)."""
    return apply(plan, state, "start_trial", step_id)


def finish_trial(plan: SessionPlan, state: SessionState, step_id: str) -> SessionState:
    """The running attempt of trial ``step_id`` completed; go to the next step."""
    return apply(plan, state, "finish_trial", step_id)


def interrupt_trial(plan: SessionPlan, state: SessionState, step_id: str) -> SessionState:
    """The running attempt of ``step_id`` ended early (a crash); the trial is retried."""
    return apply(plan, state, "interrupt_trial", step_id)


def submit_questionnaire(plan: SessionPlan, state: SessionState, step_id: str) -> SessionState:
    """Questionnaire ``step_id`` was answered (validate the answers with ``validate_response``)."""
    return apply(plan, state, "submit_questionnaire", step_id)


def finish(plan: SessionPlan, state: SessionState) -> SessionState:
    """The participant left the final page: the session is complete."""
    return apply(plan, state, "finish", "final")


def withdraw(plan: SessionPlan, state: SessionState) -> SessionState:
    """The participant withdrew (or the experimenter withdrew them): terminal."""
    return apply(plan, state, "withdraw")
