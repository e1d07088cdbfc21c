"""The login throttle's rules on a clock of its own: waits per address grow and are capped,
holds per user name are bounded and never refuse, counts are forgotten and bounded in number."""

from __future__ import annotations

from app.services.login_throttle import LoginThrottle, ThrottleRules, address_key


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def fail(throttle: LoginThrottle, address: str, name: str = "admin"):
    admission = throttle.admit(address, name)
    if not admission.refused:
        throttle.failed(address, name)
    return admission


def test_an_address_waits_1_2_4_s_up_to_15_minutes():
    clock = Clock()
    throttle = LoginThrottle(clock=clock)
    assert all(not fail(throttle, "10.0.0.1", "x").refused for _ in range(5))
    waits = []
    for _ in range(12):
        admission = throttle.admit("10.0.0.1", "x")
        waits.append(admission.wait_s)
        clock.now += admission.wait_s
        fail(throttle, "10.0.0.1", "x")
    assert waits[:4] == [1, 2, 4, 8] and max(waits) == 900


def test_a_name_is_only_held_and_never_for_more_than_3_s():
    throttle = LoginThrottle(clock=Clock())
    holds = [fail(throttle, f"10.0.{i}.1").hold_s for i in range(40)]  # a new address each time
    assert holds[:5] == [0] * 5 and holds[5:9] == [0.25, 0.5, 1, 2] and max(holds) == 3
    right = throttle.admit("192.0.2.1", "admin")
    assert not right.refused and right.hold_s == 3
    throttle.succeeded("192.0.2.1", "admin")
    assert throttle.admit("192.0.2.2", "ADMIN ").hold_s == 0  # a success starts the name again


def test_concurrent_attempts_count_before_they_are_checked():
    throttle = LoginThrottle(clock=Clock())
    admitted = [throttle.admit("10.0.0.1", "admin") for _ in range(8)]  # none answered yet
    assert [a.refused for a in admitted] == [False] * 5 + [True] * 3


def test_counts_are_forgotten_and_bounded():
    clock = Clock()
    throttle = LoginThrottle(ThrottleRules(max_tracked=100), clock=clock)
    for _ in range(5):
        fail(throttle, "10.0.0.1")
    assert throttle.admit("10.0.0.1", "admin").refused
    clock.now += 3601
    assert not throttle.admit("10.0.0.1", "admin").refused
    for i in range(1000):
        fail(throttle, f"10.1.{i // 250}.{i % 250}", name=f"user{i}")
    assert len(throttle._by_address) <= 100 and len(throttle._by_name) <= 100


def test_an_ipv6_client_counts_by_its_64():
    assert address_key("2001:db8::1") == address_key("2001:db8::ffff:1") == "2001:db8::/64"
    assert address_key("::ffff:10.0.0.1") == "10.0.0.1" and address_key("10.0.0.1") == "10.0.0.1"
