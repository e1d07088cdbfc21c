"""Access tokens: generated here, shown once, stored only as their sha256 hash.

The tokens are ``secrets.token_urlsafe(32)`` (256 random bits), so a plain,
unsalted sha256 is the right hash: nobody can guess a preimage, and the hash
can be looked up by an index. (Passwords, which people choose, get argon2
instead; see :mod:`app.storage.admins`.)
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

#: bytes of randomness in a token (its text is about 43 characters)
TOKEN_BYTES = 32


def new_token() -> str:
    """A fresh URL-safe token of 256 random bits."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def hash_token(token: str) -> str:
    """The sha256 hex digest (64 characters) under which ``token`` is stored."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def verify_token(token: str, token_hash: str) -> bool:
    """Whether ``token`` hashes to ``token_hash``, compared in constant time."""
    return hmac.compare_digest(hash_token(token).encode("ascii"), token_hash.encode("ascii"))
