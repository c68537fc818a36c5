"""The controller checker's refusals and verdicts, pinned exactly.

Each known-bad input is one edit of a valid controller and is refused
with its whole rendered message (file, key, value, fix), so a changed
word, key, bound or truncation shows. Bounds are tested at the bound and
one past it.
"""

import copy
import json
from fractions import Fraction

import pytest

from certify.check.controller import (MAX_GRID, MAX_INPUTS, parse_certify, read_controller)
from certify.check.errors import FormatError

F = Fraction
LONG = "x" * 50                       # repr longer than the 40 characters shown
SHOWN = repr(LONG)[:40]
B62 = 1 << 62

# A valid certify controller: 1-D, cells 50..150 of spacing 1/10, two inputs.
BASE = {"format": "certify-controller/1", "node": "G1.odd", "class": "odd",
        "payload_sha256": "ab12", "states": ["x"], "inputs": ["u"],
        "grid": {"eta": ["1/10"], "first": [50], "count": [101]},
        "input_values": [["0"], ["1"]],
        "winning": [[1, 3, [0, 1]], [5, 5, [1]]]}


def edited(path, value):
    """Return BASE with the entry at a key path replaced (or deleted)."""
    data = copy.deepcopy(BASE)
    *head, last = path
    at = data
    for k in head:
        at = at[k]
    if value is DELETE:
        del at[last]
    else:
        at[last] = value
    return data


DELETE = object()


def refusal(data, name="c.json"):
    """Return the FormatError read_controller raises for a dict or text."""
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(FormatError) as info:
        read_controller(text.encode(), name)
    return info.value


def test_the_base_controller_reads_exactly():
    c = read_controller(json.dumps(BASE).encode(), "c.json")
    assert (c.source, c.node, c.cls, c.payload_sha256) == ("certify", "G1.odd", "odd", "ab12")
    assert c.grid.eta == (F(1, 10),) and c.grid.first == (50,) and c.grid.count == (101,)
    assert c.inputs == ((F(0),), (F(1),))
    assert c.winning == {1: (0, 1), 2: (0, 1), 3: (0, 1), 5: (1,)}


def _m(key, message, value=None, fix=None):
    """Return the rendered message for c.json."""
    text = "c.json: " + (f"key '{key}': " if key else "") + message
    if value is not None:
        text += f" (value: {value})"
    if fix:
        text += f". Fix: {fix}"
    return text


INT = "expected an integer in [{}, {}]"
LIST = "expected a list of at most {} entries"
STR = "expected a string"
RUN = "a winning run is [first cell, last cell, [inputs]]"
SET = "a run allows a non-empty, sorted set of inputs"
KEYS = ("expected exactly the keys ['class', 'format', 'grid', 'input_values', 'inputs', "
        "'node', 'payload_sha256', 'states', 'winning']")
EXACT = 'expected an exact number as a "p/q" string'
EXACT_FIX = 'write rationals as strings such as "4/5"'

# (id, key path, new value, key, message, value shown)
CASES = [
    ("format-long", ["format"], LONG, "format", "not a certify-controller/1 file", SHOWN),
    ("format-missing", ["format"], DELETE, "format", "not a certify-controller/1 file", "None"),
    ("keys-extra", ["extra"], 1, None, KEYS,
     "['class', 'extra', 'format', 'grid', 'input_values', 'inputs', 'node', "
     "'payload_sha256', 'states', 'winning']"),
    ("keys-missing", ["states"], DELETE, None, KEYS,
     "['class', 'format', 'grid', 'input_values', 'inputs', 'node', 'payload_sha256', "
     "'winning']"),
    ("node-int", ["node"], 5, "node", STR, "5"),
    ("node-201", ["node"], "n" * 201, "node", STR, repr("n" * 201)[:40]),
    ("class-list", ["class"], [LONG], "class", STR, repr([LONG])[:40]),
    ("sha-none", ["payload_sha256"], None, "payload_sha256", STR, "None"),
    ("grid-list", ["grid"], [1], "grid", "grid is {eta, first, count}", None),
    ("grid-keys", ["grid", "count"], DELETE, "grid", "grid is {eta, first, count}", None),
    ("grid-extra", ["grid", "x"], 1, "grid", "grid is {eta, first, count}", None),
    ("eta-not-list", ["grid", "eta"], LONG, "grid.eta", LIST.format(8), SHOWN),
    ("eta-dict", ["grid", "eta"], {"1": 1}, "grid.eta", LIST.format(8), "{'1': 1}"),
    ("eta-9", ["grid", "eta"], ["1"] * 9, "grid.eta", LIST.format(8),
     repr(["1"] * 9)[:40]),
    ("eta-true", ["grid", "eta"], [True], "grid.eta", EXACT, "True"),
    ("first-not-list", ["grid", "first"], LONG, "grid.first", LIST.format(8), SHOWN),
    ("first-9", ["grid", "first"], [0] * 9, "grid.first", LIST.format(8), repr([0] * 9)),
    ("first-str", ["grid", "first"], [LONG], "grid.first", INT.format(-B62, B62), SHOWN),
    ("first-low", ["grid", "first"], [-B62 - 1], "grid.first", INT.format(-B62, B62),
     str(-B62 - 1)),
    ("first-high", ["grid", "first"], [B62 + 1], "grid.first", INT.format(-B62, B62),
     str(B62 + 1)),
    ("count-not-list", ["grid", "count"], 3, "grid.count", LIST.format(8), "3"),
    ("count-9", ["grid", "count"], [1] * 9, "grid.count", LIST.format(8), repr([1] * 9)),
    ("count-0", ["grid", "count"], [0], "grid.count", INT.format(1, MAX_GRID), "0"),
    ("count-true", ["grid", "count"], [True], "grid.count", INT.format(1, MAX_GRID), "True"),
    ("count-str", ["grid", "count"], ["3"], "grid.count", INT.format(1, MAX_GRID), "'3'"),
    ("count-high", ["grid", "count"], [MAX_GRID + 1], "grid.count", INT.format(1, MAX_GRID),
     str(MAX_GRID + 1)),
    ("inputs-not-list", ["inputs"], LONG, "inputs", LIST.format(64), SHOWN),
    ("inputs-65", ["inputs"], ["u"] * 65, "inputs", LIST.format(64), repr(["u"] * 65)[:40]),
    ("values-not-list", ["input_values"], LONG, "input_values", LIST.format(MAX_INPUTS),
     SHOWN),
    ("values-row", ["input_values"], [LONG], "input_values", LIST.format(64), SHOWN),
    ("values-bad", ["input_values"], [["1/0"]], "input_values", "zero denominator", "1/0"),
    ("values-none", ["input_values"], [[None]], "input_values", EXACT, "None"),
    ("values-empty", ["input_values"], [], "input_values",
     f"a controller has 1 to {MAX_INPUTS} inputs", None),
    ("values-width", ["input_values"], [["0"], ["1", "2"]], "input_values",
     "input values must be distinct vectors of one length", None),
    ("values-repeat", ["input_values"], [["0"], ["0/3"]], "input_values",
     "input values must be distinct vectors of one length", None),
    ("states-not-list", ["states"], LONG, "states", LIST.format(8), SHOWN),
    ("states-two", ["states"], ["x", "y"], "states", "one grid dimension per state", None),
    ("states-none", ["states"], [], "states", "one grid dimension per state", None),
    ("winning-not-list", ["winning"], LONG, "winning", LIST.format(MAX_GRID), SHOWN),
    ("run-dict", ["winning"], [{"a": 1, "b": 2, "c": 3}], "winning", RUN,
     "{'a': 1, 'b': 2, 'c': 3}"),
    ("run-short", ["winning"], [[1, 2]], "winning", RUN, "[1, 2]"),
    ("run-long", ["winning"], [[1, 2, [0], LONG]], "winning", RUN,
     repr([1, 2, [0], LONG])[:40]),
    ("run-negative", ["winning"], [[-1, 0, [0]]], "winning", INT.format(0, 100), "-1"),
    ("run-past", ["winning"], [[101, 101, [0]]], "winning", INT.format(0, 100), "101"),
    ("run-overlap", ["winning"], [[1, 3, [0]], [3, 4, [0]]], "winning", INT.format(4, 100),
     "3"),
    ("run-back", ["winning"], [[1, 3, [0]], [2, 4, [0]]], "winning", INT.format(4, 100),
     "2"),
    ("run-hi-below", ["winning"], [[5, 4, [0]]], "winning", INT.format(5, 100), "4"),
    ("run-hi-past", ["winning"], [[100, 101, [0]]], "winning", INT.format(100, 100), "101"),
    ("run-hi-str", ["winning"], [[1, LONG, [0]]], "winning", INT.format(1, 100), SHOWN),
    ("run-inputs-not-list", ["winning"], [[1, 1, LONG]], "winning", LIST.format(2), SHOWN),
    ("run-inputs-3", ["winning"], [[1, 1, [0, 1, 1]]], "winning", LIST.format(2),
     "[0, 1, 1]"),
    ("run-input-past", ["winning"], [[1, 1, [2]]], "winning", INT.format(0, 1), "2"),
    ("run-input-negative", ["winning"], [[1, 1, [-1]]], "winning", INT.format(0, 1), "-1"),
    ("run-empty", ["winning"], [[1, 1, []]], "winning", SET, "[1, 1, []]"),
    ("run-unsorted", ["winning"], [[1, 1, [1, 0]]], "winning", SET, "[1, 1, [1, 0]]"),
    ("run-repeat", ["winning"], [[1, 1, [1, 1]]], "winning", SET, "[1, 1, [1, 1]]"),
    ("run-empty-long", ["winning"], [[10, 99, []]], "winning", SET,
     "[10, 99, []]"),
]


@pytest.mark.parametrize("path, value, key, message, shown",
                         [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_bad_field_is_refused_naming_key_and_value(path, value, key, message, shown):
    err = refusal(edited(path, value))
    fix = EXACT_FIX if message == EXACT else None
    value = None if err.value is None else str(err.value)
    assert (err.file, err.key, err.message, value) == ("c.json", key, message, shown)
    assert str(err) == _m(key, message, shown, fix)


def test_bounds_at_the_limit_are_accepted():
    ok = [(["node"], "n" * 200), (["class"], ""), (["grid", "first"], [-B62]),
          (["grid", "first"], [B62]), (["grid", "count"], [6]),
          (["winning"], [[0, 0, [0]], [100, 100, [0, 1]]]), (["winning"], []),
          (["input_values"], [["7"], ["8"]])]
    for path, value in ok:
        c = read_controller(json.dumps(edited(path, value)).encode())
        assert c.source == "certify"
    tiny = edited(["grid", "count"], [1])
    tiny["winning"] = [[0, 0, [1]]]
    assert read_controller(json.dumps(tiny).encode()).winning == {0: (1,)}
    c = read_controller(json.dumps(edited(["winning"], [[0, 0, [0]], [1, 100, [1]]])).encode())
    assert sorted(c.winning) == list(range(101)) and c.winning[0] == (0,)
    # One input, and 64 input components.
    one = edited(["input_values"], [["3/7"]])
    one["winning"] = [[4, 4, [0]]]
    c = read_controller(json.dumps(one).encode())
    assert c.inputs == ((F(3, 7),),) and c.winning == {4: (0,)}
    wide = edited(["inputs"], [f"u{k}" for k in range(64)])
    wide["input_values"] = [[str(k) for k in range(64)], ["0"] * 64]
    c = read_controller(json.dumps(wide).encode())
    assert c.inputs[0] == tuple(F(k) for k in range(64))
    # 64 + 1 components is refused at the row, before the widths are compared.
    wide["input_values"][0].append("0")
    err = refusal(wide)
    assert (err.key, err.message) == ("input_values", LIST.format(64))


def test_the_largest_alphabet_is_accepted_and_one_more_refused():
    data = edited(["input_values"], [[str(k)] for k in range(MAX_INPUTS)])
    data["winning"] = [[0, 0, [MAX_INPUTS - 1]]]
    c = read_controller(json.dumps(data).encode())
    assert len(c.inputs) == MAX_INPUTS and c.winning == {0: (MAX_INPUTS - 1,)}
    data["input_values"].append(["-1"])
    err = refusal(data)
    assert (err.key, err.message) == ("input_values", LIST.format(MAX_INPUTS))


LONG_FLOAT = "0.123456789012345678901234567890123"


@pytest.mark.parametrize("literal, shown", [(LONG_FLOAT, LONG_FLOAT[:30]), ("NaN", "NaN"),
                                            ("-Infinity", "-Infinity"), ("1e5", "1e5")])
def test_floats_are_refused_with_the_literal(literal, shown):
    text = json.dumps(BASE).replace('"1/10"', literal)
    err = refusal(text)
    assert (err.key, err.value) == (None, shown)
    assert str(err) == (f"c.json: controller files carry no floats (value: {shown}). "
                        'Fix: write rationals as "p/q" strings')


def test_unreadable_json_is_refused():
    err = refusal('{"a": ' + "[" * 100_000)
    assert str(err) == "c.json: controller JSON nested too deeply"
    err = refusal('{"format": }')
    assert str(err).startswith("c.json: not valid JSON: Expecting value: line 1 column 12")
    assert err.message.startswith("not valid JSON: ")


def test_a_top_level_non_object_names_itself():
    with pytest.raises(FormatError) as info:
        parse_certify("[1, 2]")
    assert (info.value.key, info.value.value) == ("format", "[1, 2]")
    assert str(info.value) == "key 'format': not a certify-controller/1 file (value: [1, 2])"
    with pytest.raises(FormatError) as info:
        parse_certify(json.dumps([LONG]))
    assert info.value.value == repr([LONG])[:40]


def test_many_unknown_keys_show_twelve():
    data = dict(BASE, **{f"k{i}": 0 for i in range(6)})
    err = refusal(data)
    assert err.value == sorted(data)[:12] and len(err.value) == 12
