"""Failed logins slow down the next ones, without letting anyone lock the experimenter out.

Two counts of recent failures, in memory: per client address (waits of 1 s doubling up to
15 minutes, refused with 429 meanwhile) and per user name (each attempt held 0.25 s
doubling up to 3 s, never refused), so a flood of wrong passwords binds the attacker, not
the experimenter at another address. The rules in full: docs/design.md section 4.1 and
"app/services/login_throttle.py".
"""

from __future__ import annotations

import ipaddress
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class ThrottleRules:
    free_failures: int = 5  # failures before any slowing down
    address_first_wait_s: float = 1.0  # the wait after the first failure past the free ones [s] ...
    address_max_wait_s: float = 900.0  # ... doubling with each further failure up to this [s]
    name_first_hold_s: float = 0.25  # the hold of an attempt on a name past the free failures [s] ...
    name_max_hold_s: float = 3.0  # ... doubling up to this [s]: it slows, never locks
    forget_after_s: float = 3600.0  # a count is forgotten this long after its last failure [s]
    max_tracked: int = 10_000  # counts kept of each kind


@dataclass(frozen=True)
class Admission:
    """What :meth:`LoginThrottle.admit` decided: ``wait_s`` > 0 means refused (try again
    then); otherwise hold the attempt ``hold_s`` before checking the password. [s]"""

    wait_s: float
    hold_s: float

    @property
    def refused(self) -> bool:
        return self.wait_s > 0


@dataclass
class _Failures:
    count: int
    last: float  # monotonic time of the last one [s]


def address_key(address: str) -> str:
    """The key an address is counted under: an IPv6 address by its /64."""
    try:
        ip = ipaddress.ip_address(address)
    except ValueError:
        return address[:64]
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return str(ip.ipv4_mapped)
        return str(ipaddress.ip_network(f"{ip}/64", strict=False))
    return str(ip)


def name_key(username: str) -> str:
    return username.strip().casefold()[:100]


def _doubling(first_s: float, max_s: float, past_free: int) -> float:
    """``first_s * 2**past_free``, at most ``max_s`` (past_free >= 0)."""
    return min(max_s, first_s * 2.0 ** min(past_free, 60))


class LoginThrottle:
    """The failure counts of a server; thread-safe. ``clock``: monotonic time [s]."""

    def __init__(self, rules: ThrottleRules = ThrottleRules(),
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.rules, self._clock = rules, clock
        self._lock = threading.Lock()
        self._by_address: dict[str, _Failures] = {}
        self._by_name: dict[str, _Failures] = {}

    def admit(self, address: str, username: str) -> Admission:
        """Decide on an attempt; an admitted one counts as failed until :meth:`succeeded`."""
        r, now = self.rules, self._clock()
        a_key, n_key = address_key(address), name_key(username)
        with self._lock:
            by_address = self._current(self._by_address, a_key, now)
            if by_address is not None and by_address.count >= r.free_failures:
                ready_at = by_address.last + _doubling(r.address_first_wait_s, r.address_max_wait_s,
                                                       by_address.count - r.free_failures)
                if ready_at > now:
                    return Admission(wait_s=ready_at - now, hold_s=0.0)
            by_name = self._current(self._by_name, n_key, now)
            past_free = (by_name.count if by_name else 0) - r.free_failures
            hold = _doubling(r.name_first_hold_s, r.name_max_hold_s, past_free) if past_free >= 0 else 0.0
            self._count(self._by_address, a_key, now)
            self._count(self._by_name, n_key, now)
        return Admission(wait_s=0.0, hold_s=hold)

    def failed(self, address: str, username: str) -> None:
        """The password was wrong: the waits run from now (the attempt was counted when
        admitted; checking it took a while)."""
        now = self._clock()
        with self._lock:
            for table, key in ((self._by_address, address_key(address)), (self._by_name, name_key(username))):
                if key in table:
                    table[key].last = now

    def succeeded(self, address: str, username: str) -> None:
        """The password was right: both counts start again."""
        with self._lock:
            self._by_address.pop(address_key(address), None)
            self._by_name.pop(name_key(username), None)

    def _current(self, table: dict[str, _Failures], key: str, now: float) -> _Failures | None:
        found = table.get(key)
        if found is not None and now - found.last > self.rules.forget_after_s:
            del table[key]
            return None
        return found

    def _count(self, table: dict[str, _Failures], key: str, now: float) -> None:
        found = table.get(key)
        if found is None:
            if len(table) >= self.rules.max_tracked:
                self._make_room(table, now)
            table[key] = _Failures(1, now)
        else:
            found.count, found.last = found.count + 1, now

    def _make_room(self, table: dict[str, _Failures], now: float) -> None:
        """Forget stale counts, or else the stalest tenth."""
        stale = [k for k, f in table.items() if now - f.last > self.rules.forget_after_s]
        if not stale:
            stale = sorted(table, key=lambda k: table[k].last)[:max(1, len(table) // 10)]
        for key in stale:
            del table[key]
