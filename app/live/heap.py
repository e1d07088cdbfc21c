"""Short pauses of the garbage collector while live sessions run.

CPython's cyclic collector stops every thread (it holds the GIL) while it walks the
objects it tracks; a full (oldest-generation) pass walks all of them. A study
server tracks about 300,000 objects after start-up (the web stack, SQLAlchemy,
MuJoCo and viser bindings, a map's modules), and one full pass took 344 ms under
the load of 8 sessions (measured here): every session's loop missed about 20
deadlines at once. Objects made at start-up and with each session's world and
viewer live as long as the server or the session, so :func:`freeze_long_lived`
moves them out of the collector's reach (``gc.freeze()``); the full pass then
took 21 ms. Short-lived garbage is still collected as before.
"""

from __future__ import annotations

import gc


def freeze_long_lived() -> int:
    """Exempt every object tracked now from future collections; returns how many are exempt.
    Call it after start-up and after a session's runtime is built."""
    gc.freeze()
    return gc.get_freeze_count()
