"""The storage layer: every write to the database goes through these keyword-only functions.

Each function takes a SQLAlchemy ``Session`` first (from ``Database.session()``,
or the request's ``SessionDep``), commits its own writes (inside a
:func:`transaction` block it only stages them, and the block commits them all
at once), and raises a
:class:`~app.storage.errors.StorageError` subclass with a message a person can
act on. :class:`SampleWriter` is the exception: it owns its connections and
writes the control loop's samples from a background thread.
"""

from app.db.enums import Outcome, ParticipantStatus, TrialKind, TrialStatus
from app.storage._common import transaction
from app.storage.admins import (
    admin_by_session_token,
    authenticate_admin,
    count_failed_logins,
    create_admin,
    create_login_session,
    end_login_session,
    ensure_admin,
    record_login_attempt,
)
from app.storage.errors import (
    ConflictError,
    DatabaseURLError,
    DuplicateSubmissionError,
    InvalidTokenError,
    InvalidValueError,
    MigrationError,
    NotFoundError,
    ParticipantWithdrawnError,
    SamplesNotWrittenError,
    StorageError,
    TrialStateError,
)
from app.storage.events import NewEvent, add_event, add_events, list_events
from app.storage.participants import (
    ConditionPlan,
    condition_run,
    condition_runs,
    enrol_participant,
    finish_condition,
    get_participant,
    list_participants,
    lock_participant,
    participant_by_code,
    participant_by_token,
    participant_code,
    rotate_token,
    set_participant_status,
    start_condition,
    withdraw,
)
from app.storage.questionnaires import (
    has_submitted,
    list_questionnaires,
    save_questionnaire,
    submitted_answers,
)
from app.storage.samples import (
    SAMPLE_COLUMNS,
    Sample,
    SampleWriter,
    WriterState,
    WriterStatus,
    count_samples,
    iter_samples,
)
from app.storage.studies import create_study, get_study, list_studies, study_by_name
from app.storage.tokens import hash_token, new_token, verify_token
from app.storage.trials import (
    finish_trial,
    get_trial,
    list_trials,
    mark_interrupted_trials,
    override_outcome,
    running_trial,
    start_trial,
    study_trials,
)

__all__ = [
    "SAMPLE_COLUMNS",
    "ConditionPlan", "ConflictError", "DatabaseURLError", "DuplicateSubmissionError",
    "InvalidTokenError", "InvalidValueError", "MigrationError", "NewEvent", "NotFoundError",
    "Outcome", "ParticipantStatus", "ParticipantWithdrawnError", "Sample", "SampleWriter",
    "SamplesNotWrittenError", "StorageError", "TrialKind", "TrialStateError", "TrialStatus",
    "WriterState", "WriterStatus", "add_event", "add_events", "admin_by_session_token",
    "authenticate_admin", "condition_run", "condition_runs", "count_failed_logins",
    "count_samples", "create_admin", "create_login_session", "create_study", "end_login_session",
    "enrol_participant", "ensure_admin", "finish_condition", "finish_trial", "get_participant",
    "get_study", "get_trial", "has_submitted", "hash_token", "iter_samples", "list_events",
    "list_participants", "list_questionnaires", "lock_participant", "list_studies", "list_trials",
    "mark_interrupted_trials", "new_token", "override_outcome", "participant_by_code",
    "participant_by_token", "participant_code", "record_login_attempt", "rotate_token",
    "running_trial", "save_questionnaire", "set_participant_status", "start_condition",
    "start_trial", "study_by_name", "study_trials", "submitted_answers", "transaction", "verify_token",
    "withdraw",
]
