"""The regression set's cheapest cases give today the documents stored in bench/regression/,
and its comparison names the first place where two documents differ."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import regression


@pytest.mark.parametrize("name", regression.CHEAP_CASES)
def test_a_cheap_case_gives_its_stored_document(name: str) -> None:
    stored = json.loads(regression.stored_path(name).read_text())
    today = regression.run_case(name)
    assert regression.first_difference(stored, today) is None
    assert today["end_reason"] == stored["end_reason"]


def test_every_case_has_a_stored_document_and_the_set_covers_what_it_promises() -> None:
    assert len(regression.CASES) >= 20
    assert all(regression.stored_path(name).exists() for name in regression.CASES)
    options = " ".join(regression.CASES.values())
    for needed in (
        "dcsdm-vector",
        "cbaa",
        "aloha",
        "slotted-aloha",
        "csma",
        "--kill",
        "--no-restrike",
        "--cut",
        "--jam",
        "swarmB",
        "--loss",
        "--export",
    ):
        assert needed in options
    assert any("--protocol" not in case for case in regression.CASES.values())  # dcsdm


def test_the_first_difference_is_named_by_its_json_path() -> None:
    stored = {"a": 1, "messages": {"tx": 3, "rx": [1, 2, 3]}, "z": True}
    assert regression.first_difference(stored, json.loads(json.dumps(stored))) is None
    changed = {"a": 1, "messages": {"tx": 3, "rx": [1, 5, 3]}, "z": True}
    assert regression.first_difference(stored, changed) == "$.messages.rx[1]"
    shorter = {"a": 1, "messages": {"tx": 3, "rx": [1, 2]}, "z": True}
    assert regression.first_difference(stored, shorter) == "$.messages.rx[2]"
    added = {**stored, "new": 0}
    assert regression.first_difference(stored, added) == "$.new"
    # 1 and 1.0 and True compare equal in Python; a document that changes type differs.
    assert regression.first_difference(stored, {**stored, "a": 1.0}) == "$.a"
    assert regression.first_difference(stored, {**stored, "z": 1}) == "$.z"


def test_check_exits_non_zero_on_a_difference(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    name = "swarmB-cbaa"
    document = json.loads(regression.stored_path(name).read_text())
    document["messages"]["transmissions"] += 1
    (tmp_path / f"{name}.json").write_text(json.dumps(document))
    monkeypatch.setattr(regression, "STORE", tmp_path)
    assert regression.main(["--check", "--only", name]) == 1
    assert f"{name}: differs at $.messages.transmissions" in capsys.readouterr().out


def test_wall_clock_keys_are_stripped_at_any_depth(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(regression, "WALL_CLOCK_KEYS", frozenset({"wall_s"}))
    document = {"wall_s": 1.5, "waves": [{"wall_s": 0.2, "start_s": 4.5}], "end_time_s": 3}
    assert regression.strip_wall_clock(document) == {"waves": [{"start_s": 4.5}], "end_time_s": 3}


def test_no_stored_document_holds_a_wall_clock_key() -> None:
    def keys(value: object) -> set[str]:
        if isinstance(value, dict):
            return set(value).union(*(keys(v) for v in value.values()))
        if isinstance(value, list):
            return set().union(*(keys(v) for v in value))
        return set()

    for name in regression.CASES:
        found = keys(json.loads(regression.stored_path(name).read_text()))
        assert not {key for key in found if "wall" in key}, name
