"""The study protocol as data and pure logic.

The protocol file schema and its loader, counterbalancing, the session plan and
state machine, and the questionnaire instruments with their scoring. Imports
only pydantic and PyYAML; the only I/O is :func:`load_protocol` reading a file.
"""

from study_protocol.counterbalance import (
    Assignment,
    assign,
    check_assignment,
    latin_square_orders,
    williams_square,
)
from study_protocol.errors import (
    AssignmentError,
    Issue,
    ProtocolError,
    ProtocolFileError,
    ResponseError,
    TransitionError,
)
from study_protocol.instruments import (
    INSTRUMENTS,
    LIKERT,
    NASA_TLX,
    Instrument,
    Item,
    get_instrument,
    known_instruments,
    validate_response,
)
from study_protocol.loading import (
    bundled_protocols,
    field_line,
    load_protocol,
    parse_protocol,
    protocol_from_dict,
)
from study_protocol.outcomes import OUTCOMES, classify_outcome
from study_protocol.plan import SessionPlan, Step, build_plan, step_count
from study_protocol.schema import ClockRules, Condition, Protocol, TrialSpec
from study_protocol.session import (
    ACTIONS,
    Event,
    SessionState,
    allowed_actions,
    apply,
    apply_event,
    consent,
    describe,
    finish,
    finish_trial,
    interrupt_trial,
    replay,
    start_session,
    start_trial,
    submit_questionnaire,
    withdraw,
)
from study_protocol.tlx import (
    TLX_PAIR_IDS,
    TLX_PAIRS,
    pair_id,
    tlx_raw_score,
    tlx_weighted_score,
    tlx_weights,
)
from study_protocol.words import SUBTASK_TEXT, SUBTASKS, Subtask

__all__ = [
    "ACTIONS", "INSTRUMENTS", "LIKERT", "NASA_TLX", "OUTCOMES", "SUBTASKS", "SUBTASK_TEXT", "TLX_PAIRS",
    "TLX_PAIR_IDS",
    "Assignment", "AssignmentError", "Condition", "Event", "Instrument", "Issue", "Item",
    "ClockRules", "Protocol", "ProtocolError", "ProtocolFileError", "ResponseError", "SessionPlan",
    "SessionState", "Step", "Subtask", "TransitionError", "TrialSpec",
    "allowed_actions", "apply", "apply_event", "assign", "build_plan", "bundled_protocols",
    "check_assignment", "classify_outcome", "consent", "describe", "field_line", "finish", "finish_trial",
    "get_instrument",
    "interrupt_trial", "known_instruments", "latin_square_orders", "load_protocol",
    "pair_id", "parse_protocol", "protocol_from_dict", "replay", "start_session",
    "start_trial", "step_count", "submit_questionnaire", "tlx_raw_score", "tlx_weighted_score",
    "tlx_weights", "validate_response", "williams_square", "withdraw",
]
