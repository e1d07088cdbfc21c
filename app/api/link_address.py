"""Where participants' links point, and what the experimenter should know about it.

A link is made on ``TELEOP_STUDY_PUBLIC_URL`` when it is set (the address participants
reach: a host name behind a proxy, the lab machine's address with HTTPS), otherwise on
the address the dashboard was opened on. Two things make a link useless to a
participant, and the dashboard warns of both:

- a loopback address (``127.0.0.1``, ``localhost``): only this machine can open it;
- plain ``http://`` on any other host: the page is not a secure context, and browsers
  give the Gamepad API only to secure contexts, so the participant's pad never shows.
"""

from __future__ import annotations

import ipaddress
from urllib.parse import urlsplit

from starlette.requests import Request

from app.config import Settings

LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain"})


def link_base(request: Request, settings: Settings) -> str:
    """The base of participant links, without a trailing slash."""
    if settings.public_url is not None:
        return str(settings.public_url).rstrip("/")
    return str(request.base_url).rstrip("/")


def participant_link(request: Request, settings: Settings, token: str) -> str:
    return f"{link_base(request, settings)}/p/{token}"


def is_loopback(host: str) -> bool:
    host = host.strip("[]").lower()
    if host in LOOPBACK_NAMES or host.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def link_warnings(base: str) -> list[dict[str, str]]:
    """What is wrong with links on ``base`` for participants on other machines: a list of
    {kind: loopback|insecure, message}, empty when nothing is."""
    parts = urlsplit(base)
    host = parts.hostname or ""
    if is_loopback(host):
        return [{"kind": "loopback", "message": (
            f"Participant links point at {host}, a loopback address: only this computer can open them. "
            "Set TELEOP_STUDY_PUBLIC_URL to the address participants reach (see the README, "
            "\"Public address and HTTPS\").")}]
    if parts.scheme != "https":
        return [{"kind": "insecure", "message": (
            f"Participant links use plain http on {host}: their page is not a secure context there, and "
            "browsers give gamepads only to secure contexts, so the participant's controller will not "
            "work. Serve over HTTPS (TELEOP_STUDY_TLS_CERTFILE and _KEYFILE, or a reverse proxy) and set "
            "TELEOP_STUDY_PUBLIC_URL to the https:// address.")}]
    return []
