"""The table models; importing this package registers every table on ``Base.metadata``."""

from app.db.models.auth import AdminUser, LoginAttempt, LoginSession
from app.db.models.samples import SAMPLE_INT_COLUMNS, SAMPLE_VALUE_COLUMNS, TrialSample
from app.db.models.study import Assignment, ConditionRun, Participant, Study
from app.db.models.trials import Event, QuestionnaireResponse, Trial

__all__ = [
    "SAMPLE_INT_COLUMNS", "SAMPLE_VALUE_COLUMNS", "AdminUser", "Assignment", "ConditionRun",
    "Event", "LoginAttempt", "LoginSession", "Participant", "QuestionnaireResponse", "Study",
    "Trial", "TrialSample",
]
