"""Protocols for the experimenter: check one's text before a study is made of it."""

from __future__ import annotations

from fastapi import APIRouter

from app import storage
from app.api.deps import CtxDep, CurrentAdmin
from app.api.schemas import ProtocolCheckIn, ProtocolCheckOut, ProtocolProblemOut
from app.services.protocol_check import check_protocol
from app.services.protocols import protocol_text
from study_protocol import bundled_protocols

router = APIRouter(prefix="/api/admin/protocols", tags=["admin: protocols"])


@router.post("/check", response_model=ProtocolCheckOut)
def check(body: ProtocolCheckIn, ctx: CtxDep, _: CurrentAdmin) -> ProtocolCheckOut:
    """Check a bundled protocol (``protocol``) or a protocol file's text (``protocol_yaml``)
    as making a study of it would: 200 with every problem (line, field, message), or with a
    preview of the plan. Nothing is stored."""
    if (body.protocol is None) == (body.protocol_yaml is None):
        raise storage.InvalidValueError("give either protocol (a bundled name) or protocol_yaml")
    if body.protocol is not None and body.protocol not in bundled_protocols():
        raise storage.InvalidValueError(f"protocol must be a bundled protocol ({', '.join(bundled_protocols())}); "
                                        "send a protocol file's text as protocol_yaml")
    text = protocol_text(body.protocol)[1] if body.protocol is not None else body.protocol_yaml
    assert text is not None  # one of the two was given (checked above)
    result = check_protocol(text, conditions=ctx.conditions, max_steps=ctx.settings.max_protocol_steps)
    return ProtocolCheckOut(ok=result.ok, preview=result.preview,
                            errors=[ProtocolProblemOut(line=p.line, field=p.field, message=p.message)
                                    for p in result.problems])
