"""Access tokens are stored hashed and verified in constant time."""

from __future__ import annotations

import hashlib
import hmac

import sqlalchemy as sa

from app import storage
from app.storage import tokens


def test_tokens_are_long_random_and_hashed_with_sha256():
    token = storage.new_token()
    assert len(token) >= 43 and token != storage.new_token()
    assert storage.hash_token(token) == hashlib.sha256(token.encode()).hexdigest()
    assert storage.verify_token(token, storage.hash_token(token))
    assert not storage.verify_token(token + "x", storage.hash_token(token))


def test_verification_compares_in_constant_time(monkeypatch):
    calls = []
    real = hmac.compare_digest

    def spy(a, b):
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(tokens.hmac, "compare_digest", spy)
    token = storage.new_token()
    assert storage.verify_token(token, storage.hash_token(token))
    assert len(calls) == 1


def test_participant_lookup_verifies_in_constant_time(monkeypatch, session, enrolled):
    participant, token = enrolled
    calls = []
    real = hmac.compare_digest
    monkeypatch.setattr(tokens.hmac, "compare_digest", lambda a, b: calls.append(1) or real(a, b))
    assert storage.participant_by_token(session, token=token).id == participant.id
    assert calls == [1]


def test_no_token_is_stored_in_plain_text(database, session, study, plan):
    """Dump every text cell of every table: neither kind of token appears."""
    _, participant_token = storage.enrol_participant(session, study_id=study.id, plan=plan)
    admin = storage.create_admin(session, username="anna", password="correct horse battery")
    _, login_token = storage.create_login_session(session, admin_id=admin.id)
    dump = []
    with database.engine.connect() as connection:
        for table in sa.inspect(database.engine).get_table_names():
            dump += [str(v) for row in connection.execute(sa.text(f"SELECT * FROM {table}"))
                     for v in row]
    text = "\n".join(dump)
    assert storage.hash_token(participant_token) in text  # the dump does see the hashes
    assert participant_token not in text
    assert login_token not in text
    assert "correct horse battery" not in text
