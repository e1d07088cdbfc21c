"""Williams Latin squares, the assignment of orders to participants, and its serialisation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from itertools import permutations
from pathlib import Path

import pytest

from study_protocol import (
    Assignment,
    AssignmentError,
    ProtocolError,
    assign,
    check_assignment,
    latin_square_orders,
    parse_protocol,
    williams_square,
)

from .helpers import BASE

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7])
def test_williams_square_is_a_balanced_latin_square(n):
    rows = williams_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    assert all(sorted(row) == list(range(n)) for row in rows)
    per_position = len(rows) // n
    for pos in range(n):
        assert Counter(row[pos] for row in rows) == {c: per_position for c in range(n)}


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7])
def test_williams_square_balances_ordered_neighbours(n):
    rows = williams_square(n)
    pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(n - 1))
    expected = 1 if n % 2 == 0 else 2
    assert pairs == {(a, b): expected for a in range(n) for b in range(n) if a != b}


def test_three_conditions_give_the_six_orders():
    rows = williams_square(3)
    assert len(rows) == 6 and set(rows) == set(permutations(range(3)))


def test_small_and_bad_sizes():
    assert williams_square(0) == ((),) and williams_square(1) == ((0,),)
    assert williams_square(2) == ((0, 1), (1, 0))
    for bad in (-1, 2.0, True):
        with pytest.raises(ProtocolError, match="whole number of conditions"):
            williams_square(bad)


def test_orders_keep_the_first_condition_fixed():
    p = parse_protocol(BASE)
    assert latin_square_orders(p) == (("ms", "noah", "scl"), ("ms", "scl", "noah"))


def test_participant_k_gets_row_k_mod_rows():
    p = parse_protocol(BASE)
    orders = latin_square_orders(p)
    for k in range(7):
        a = assign(p, k)
        assert (a.method, a.row, a.seed, a.participant_index) == ("latin_square", k % 2, None, k)
        assert a.order == orders[k % 2]


def test_random_assignment_is_seeded_and_valid():
    p = parse_protocol(BASE + "counterbalancing: random\nseed: 7\n")
    orders = [assign(p, k) for k in range(40)]
    assert all(a.method == "random" and a.seed == 7 and a.row is None for a in orders)
    assert all(a.order[0] == "ms" and sorted(a.order) == ["ms", "noah", "scl"] for a in orders)
    assert {a.order for a in orders} == {("ms", "noah", "scl"), ("ms", "scl", "noah")}
    assert [assign(p, k) for k in range(40)] == orders
    other = parse_protocol(BASE + "counterbalancing: random\nseed: 8\n")
    assert [assign(other, k).order for k in range(40)] != [a.order for a in orders]


def test_random_assignment_is_the_same_in_another_process():
    code = ("from study_protocol import assign, load_protocol\n"
            "p = load_protocol('default').model_copy(update={'counterbalancing': 'random', 'seed': 3})\n"
            "print([assign(p, k).order for k in range(12)])\n")
    runs = {subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": seed}).stdout for seed in ("1", "2")}
    assert len(runs) == 1


def test_assign_refuses_a_bad_index():
    p = parse_protocol(BASE)
    for bad in (-1, 1.0, True, "3"):
        with pytest.raises(AssignmentError, match="participant_index must be a whole number"):
            assign(p, bad)


def test_assignment_round_trips_through_json():
    p = parse_protocol(BASE)
    for a in (assign(p, 3), assign(p.model_copy(update={"counterbalancing": "random"}), 5)):
        data = json.loads(json.dumps(a.to_dict()))
        assert Assignment.from_dict(data) == a


@pytest.mark.parametrize("data, fragment", [
    ({"participant_index": 0, "order": ["ms"], "method": "latin_square"}, "has a row and no seed"),
    ({"participant_index": 0, "order": ["ms"], "method": "random", "row": 1}, "has a seed and no row"),
    ({"participant_index": 0, "order": ["ms", "ms"], "method": "latin_square", "row": 0}, "appears twice"),
    ({"participant_index": -1, "order": ["ms"], "method": "latin_square", "row": 0}, "participant_index"),
    ({"participant_index": 0, "order": [], "method": "latin_square", "row": 0}, "order"),
    ({"participant_index": 0, "order": ["ms"], "method": "coin", "row": 0}, "method"),
    ({"participant_index": 0, "order": ["ms"], "method": "latin_square", "row": 0, "x": 1}, "Extra inputs"),
])
def test_bad_assignment_dicts(data, fragment):
    with pytest.raises(AssignmentError, match="invalid assignment") as info:
        Assignment.from_dict(data)
    assert fragment in str(info.value)


def test_an_assignment_is_a_mapping():
    with pytest.raises(AssignmentError, match="must be a mapping"):
        Assignment.from_dict(["ms"])


def test_check_assignment_against_the_protocol():
    p = parse_protocol(BASE)
    check_assignment(p, assign(p, 1))
    with pytest.raises(AssignmentError, match="does not match the protocol's conditions ms, noah, scl"):
        check_assignment(p, Assignment(participant_index=0, order=("ms", "noah"),
                                       method="latin_square", row=0))
    with pytest.raises(AssignmentError, match="starts with 'noah', but the protocol fixes 'ms' first"):
        check_assignment(p, Assignment(participant_index=0, order=("noah", "ms", "scl"),
                                       method="latin_square", row=0))
