"""The database: engine and sessions (:class:`Database`), table models, migrations.

Writes go through :mod:`app.storage`, never straight to these models from a route.
"""

from app.db.base import Base, utcnow
from app.db.engine import Database, normalise_url

__all__ = ["Base", "Database", "normalise_url", "utcnow"]
