"""initial schema: studies, participants, trials, events, questionnaires, samples, admin logins

Revision ID: 0001
Revises:
Create Date: 2026-12-12
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0001'
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

#: the float columns of a sample after stick and buttons (frozen here: a migration never imports the models)
_SAMPLE_FLOATS = (
    *(f"q{i}" for i in range(1, 8)),
    *(f"qd_cmd{i}" for i in range(1, 8)),
    "ee_x", "ee_y", "ee_z", "ee_qw", "ee_qx", "ee_qy", "ee_qz",
    "cup_x", "cup_y", "cup_z", "cup_qw", "cup_qx", "cup_qy", "cup_qz",
)


def upgrade() -> None:
    op.create_table('admin_users',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('username', sa.String(length=100), nullable=False),
    sa.Column('password_hash', sa.String(length=255), nullable=False),
    sa.Column('is_active', sa.Boolean(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_admin_users')),
    sa.UniqueConstraint('username', name=op.f('uq_admin_users_username'))
    )
    op.create_table('login_attempts',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('username', sa.String(length=100), nullable=False),
    sa.Column('client', sa.String(length=64), nullable=False),
    sa.Column('attempted_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('succeeded', sa.Boolean(), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_login_attempts'))
    )
    op.create_index(op.f('ix_login_attempts_client_attempted_at'), 'login_attempts', ['client', 'attempted_at'])
    op.create_index(op.f('ix_login_attempts_username_attempted_at'), 'login_attempts', ['username', 'attempted_at'])
    op.create_table('studies',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('protocol_name', sa.String(length=200), nullable=False),
    sa.Column('protocol_yaml', sa.Text(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_studies')),
    sa.UniqueConstraint('name', name=op.f('uq_studies_name'))
    )
    op.create_table('login_sessions',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('admin_id', sa.Integer(), nullable=False),
    sa.Column('token_hash', sa.String(length=64), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('expires_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('ended_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['admin_id'], ['admin_users.id'], name=op.f('fk_login_sessions_admin_id_admin_users')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_login_sessions')),
    sa.UniqueConstraint('token_hash', name=op.f('uq_login_sessions_token_hash'))
    )
    op.create_index(op.f('ix_login_sessions_admin_id'), 'login_sessions', ['admin_id'])
    op.create_table('participants',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('study_id', sa.Integer(), nullable=False),
    sa.Column('code', sa.String(length=32), nullable=False),
    sa.Column('token_hash', sa.String(length=64), nullable=False),
    sa.Column('enrolment_index', sa.Integer(), nullable=False),
    sa.Column('status', sa.Enum('enrolled', 'active', 'completed', 'withdrawn', name='participant_status', native_enum=False, create_constraint=True), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('withdrawn_at', sa.DateTime(timezone=True), nullable=True),
    sa.CheckConstraint('enrolment_index >= 0', name=op.f('ck_participants_enrolment_index_non_negative')),
    sa.ForeignKeyConstraint(['study_id'], ['studies.id'], name=op.f('fk_participants_study_id_studies')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_participants')),
    sa.UniqueConstraint('study_id', 'code', name=op.f('uq_participants_study_id_code')),
    sa.UniqueConstraint('study_id', 'enrolment_index', name=op.f('uq_participants_study_id_enrolment_index')),
    sa.UniqueConstraint('token_hash', name=op.f('uq_participants_token_hash'))
    )
    op.create_index(op.f('ix_participants_study_id'), 'participants', ['study_id'])
    op.create_table('assignments',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('participant_id', sa.Integer(), nullable=False),
    sa.Column('condition_order', sa.JSON(), nullable=False),
    sa.Column('method', sa.String(length=32), nullable=False),
    sa.Column('latin_square_row', sa.Integer(), nullable=True),
    sa.Column('seed', sa.BigInteger(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['participant_id'], ['participants.id'], name=op.f('fk_assignments_participant_id_participants')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_assignments')),
    sa.UniqueConstraint('participant_id', name=op.f('uq_assignments_participant_id'))
    )
    op.create_table('condition_runs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('participant_id', sa.Integer(), nullable=False),
    sa.Column('condition_id', sa.String(length=64), nullable=False),
    sa.Column('position', sa.Integer(), nullable=False),
    sa.Column('label', sa.String(length=64), nullable=False),
    sa.Column('started_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
    sa.CheckConstraint('position >= 1', name=op.f('ck_condition_runs_position_positive')),
    sa.ForeignKeyConstraint(['participant_id'], ['participants.id'], name=op.f('fk_condition_runs_participant_id_participants')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_condition_runs')),
    sa.UniqueConstraint('participant_id', 'condition_id', name=op.f('uq_condition_runs_participant_id_condition_id')),
    sa.UniqueConstraint('participant_id', 'position', name=op.f('uq_condition_runs_participant_id_position'))
    )
    op.create_index(op.f('ix_condition_runs_participant_id'), 'condition_runs', ['participant_id'])
    op.create_table('questionnaire_responses',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('participant_id', sa.Integer(), nullable=False),
    sa.Column('condition_id', sa.String(length=64), nullable=False),
    sa.Column('instrument', sa.String(length=32), nullable=False),
    sa.Column('answers', sa.JSON(), nullable=False),
    sa.Column('submitted_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['participant_id', 'condition_id'], ['condition_runs.participant_id', 'condition_runs.condition_id'], name='fk_questionnaire_responses_condition_run'),
    sa.ForeignKeyConstraint(['participant_id'], ['participants.id'], name=op.f('fk_questionnaire_responses_participant_id_participants')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_questionnaire_responses')),
    sa.UniqueConstraint('participant_id', 'condition_id', 'instrument', name='uq_questionnaire_responses_once')
    )
    op.create_table('trials',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('condition_run_id', sa.Integer(), nullable=False),
    sa.Column('step_id', sa.String(length=64), nullable=False),
    sa.Column('trial_index', sa.Integer(), nullable=False),
    sa.Column('kind', sa.Enum('training', 'test', name='trial_kind', native_enum=False, create_constraint=True), nullable=False),
    sa.Column('attempt', sa.Integer(), nullable=False),
    sa.Column('started_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('ended_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('duration_s', sa.Double(), nullable=True),
    sa.Column('status', sa.Enum('running', 'completed', 'interrupted', 'aborted', name='trial_status', native_enum=False, create_constraint=True), nullable=False),
    sa.Column('resets', sa.Integer(), nullable=False),
    sa.Column('gripper_toggles', sa.Integer(), nullable=False),
    sa.Column('grab_s', sa.Double(), nullable=True),
    sa.Column('pour_s', sa.Double(), nullable=True),
    sa.Column('dispose_s', sa.Double(), nullable=True),
    sa.Column('outcome', sa.Enum('full', 'no_pour', 'partial', 'none', name='outcome', native_enum=False, create_constraint=True), nullable=True),
    sa.Column('override_outcome', sa.Enum('full', 'no_pour', 'partial', 'none', name='override_outcome', native_enum=False, create_constraint=True), nullable=True),
    sa.Column('override_by', sa.String(length=100), nullable=True),
    sa.Column('override_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('override_note', sa.Text(), nullable=True),
    sa.CheckConstraint('attempt >= 1', name=op.f('ck_trials_attempt_positive')),
    sa.CheckConstraint('resets >= 0 AND gripper_toggles >= 0', name=op.f('ck_trials_counts_non_negative')),
    sa.ForeignKeyConstraint(['condition_run_id'], ['condition_runs.id'], name=op.f('fk_trials_condition_run_id_condition_runs')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_trials')),
    sa.UniqueConstraint('condition_run_id', 'step_id', 'attempt', name=op.f('uq_trials_condition_run_id_step_id_attempt'))
    )
    op.create_index(op.f('ix_trials_condition_run_id'), 'trials', ['condition_run_id'])
    op.create_index(op.f('ix_trials_status'), 'trials', ['status'])
    op.create_table('events',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('participant_id', sa.Integer(), nullable=False),
    sa.Column('trial_id', sa.Integer(), nullable=True),
    sa.Column('time', sa.DateTime(timezone=True), nullable=False),
    sa.Column('kind', sa.String(length=64), nullable=False),
    sa.Column('payload', sa.JSON(), nullable=False),
    sa.ForeignKeyConstraint(['participant_id'], ['participants.id'], name=op.f('fk_events_participant_id_participants')),
    sa.ForeignKeyConstraint(['trial_id'], ['trials.id'], name=op.f('fk_events_trial_id_trials')),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_events'))
    )
    op.create_index(op.f('ix_events_participant_id_time'), 'events', ['participant_id', 'time'])
    op.create_index(op.f('ix_events_trial_id'), 'events', ['trial_id'])
    op.create_table('samples',
    sa.Column('trial_id', sa.Integer(), autoincrement=False, nullable=False),
    sa.Column('seq', sa.Integer(), autoincrement=False, nullable=False),
    sa.Column('t', sa.Double(), nullable=False),
    sa.Column('stick_x', sa.Double(), nullable=False),
    sa.Column('stick_y', sa.Double(), nullable=False),
    sa.Column('buttons', sa.Integer(), nullable=False),
    *(sa.Column(name, sa.Double(), nullable=False) for name in _SAMPLE_FLOATS),
    sa.Column('flags', sa.Integer(), nullable=False),
    sa.ForeignKeyConstraint(['trial_id'], ['trials.id'], name=op.f('fk_samples_trial_id_trials'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('trial_id', 'seq', name=op.f('pk_samples'))
    )
    op.create_index(op.f('ix_samples_trial_id_t'), 'samples', ['trial_id', 't'])


def downgrade() -> None:
    op.drop_index(op.f('ix_samples_trial_id_t'), table_name='samples')
    op.drop_table('samples')
    op.drop_index(op.f('ix_events_trial_id'), table_name='events')
    op.drop_index(op.f('ix_events_participant_id_time'), table_name='events')
    op.drop_table('events')
    op.drop_index(op.f('ix_trials_status'), table_name='trials')
    op.drop_index(op.f('ix_trials_condition_run_id'), table_name='trials')
    op.drop_table('trials')
    op.drop_table('questionnaire_responses')
    op.drop_index(op.f('ix_condition_runs_participant_id'), table_name='condition_runs')
    op.drop_table('condition_runs')
    op.drop_table('assignments')
    op.drop_index(op.f('ix_participants_study_id'), table_name='participants')
    op.drop_table('participants')
    op.drop_index(op.f('ix_login_sessions_admin_id'), table_name='login_sessions')
    op.drop_table('login_sessions')
    op.drop_table('studies')
    op.drop_index(op.f('ix_login_attempts_username_attempted_at'), table_name='login_attempts')
    op.drop_index(op.f('ix_login_attempts_client_attempted_at'), table_name='login_attempts')
    op.drop_table('login_attempts')
    op.drop_table('admin_users')
