"""Built-in scenarios and the TOML scenario format: content, geometry, validation, round trip."""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenarios.builtin import (
    TARGET_SPACING_M,
    UAV_AREA_M2,
    get_scenario,
    list_builtin,
    random_scenario,
)
from scenarios.loader import (
    ScenarioError,
    dump_scenario,
    load_scenario,
    parse_scenario,
    scenario_warnings,
)
from scenarios.model import (
    MAX_COORDINATE_M,
    MAX_VALUE,
    KinematicLimits,
    Scenario,
    Target,
    UAVState,
)

# Table 1 as printed: type, number, coordinates (m), damage income, N_j.
TABLE1 = [
    ("A", 1, (70, 110, 0), 200, 2),
    ("A", 2, (110, 61, 0), 200, 2),
    ("B", 3, (160, 198, 0), 100, 1),
    ("A", 4, (23, 177, 0), 200, 2),
    ("B", 5, (139, 117, 0), 100, 1),
]
# Eq. 19, row by row.
EQ19_A = ["110000", "111100", "011110", "011101", "001010", "000101"]
EQ19_B = ["100000", "001000", "011010", "000101", "001010", "000101"]
RANDOM_SIZES = [(20, 10), (30, 10), (50, 15), (200, 20)]


def matrix_edges(rows: list[str]) -> set[tuple[int, int]]:
    """1-based edges of an adjacency matrix, diagonal ignored."""
    return {
        (i + 1, j + 1)
        for i, r in enumerate(rows)
        for j, bit in enumerate(r)
        if bit == "1" and i < j
    }


def disk_graph(scenario: Scenario, radius_m: float) -> nx.Graph:
    """Unit-disk graph on UAV ids, computed from the positions here (not by
    netsim.radio.topology)."""
    g = nx.Graph()
    g.add_nodes_from(u.id for u in scenario.uavs)
    for a in scenario.uavs:
        for b in scenario.uavs:
            if a.id < b.id and math.dist(a.position_m, b.position_m) <= radius_m:
                g.add_edge(a.id, b.id)
    return g


def disk_radius(scenario: Scenario) -> float:
    match = re.fullmatch(r"disk:(\d+(?:\.\d+)?)", scenario.topology)
    assert match, scenario.topology
    return float(match.group(1))


def assert_table2_uavs(scenario: Scenario) -> None:
    """Every UAV at 50 m altitude with Table 2's speed, heading and pitch; ids 1..N."""
    assert [u.id for u in scenario.uavs] == list(range(1, scenario.n_uavs + 1))
    for u in scenario.uavs:
        assert u.position_m[2] == 50.0
        assert (u.speed_mps, u.yaw_rad, u.pitch_rad) == (10.0, math.pi / 2, 0.0)
    assert all(t.position_m[2] == 0.0 for t in scenario.targets)


def assert_random_layout(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The targets in the ``random`` field, the UAVs in the block south of it and centred
    on it (``scenarios.builtin``); returns the (x, y) of the targets and of the UAVs."""
    side_m = TARGET_SPACING_M * math.sqrt(scenario.n_targets)
    block_m = math.sqrt(scenario.n_uavs * UAV_AREA_M2)
    t_xy = np.array([t.position_m[:2] for t in scenario.targets])
    u_xy = np.array([u.position_m[:2] for u in scenario.uavs])
    assert t_xy.min() >= 0 and t_xy.max() <= side_m + 0.05
    assert u_xy[:, 1].max() <= 0 and u_xy[:, 1].min() >= -block_m - 0.05
    assert abs(u_xy[:, 0].mean() - side_m / 2) < block_m / 4
    return t_xy, u_xy


# --------------------------------------------------------------------------- paper, swarms


def test_paper_has_table1_targets_and_table2_uavs():
    s = get_scenario("paper")
    assert s.name == "paper" and s.n_uavs == 20
    assert [(t.kind, t.id, t.position_m, t.value, t.required) for t in s.targets] == TABLE1
    assert_table2_uavs(s)
    # Documented layout: a line abreast at y = 0, 10 m apart, south of every target.
    assert [u.position_m[:2] for u in s.uavs] == [(10.0 * k, 0.0) for k in range(20)]
    assert min(t.position_m[1] for t in s.targets) > 0


def test_paper_topology_is_connected_and_multi_hop():
    s = get_scenario("paper")
    g = disk_graph(s, disk_radius(s))
    assert nx.is_connected(g)
    assert nx.diameter(g) >= 3


def test_swarmA_layout_realises_eq19_A_as_a_unit_disk_graph():
    s = get_scenario("swarmA")
    assert s.topology == "swarmA" and s.n_uavs == 6
    assert_table2_uavs(s)
    assert [t.position_m for t in s.targets] == [row[2] for row in TABLE1]
    # The documented margins: the same graph for every radius between 31 m and 50 m.
    for radius_m in (31.0, 32.0, 40.0, 50.0):
        assert set(disk_graph(s, radius_m).edges) == matrix_edges(EQ19_A)


def test_swarmB_is_swarmA_with_eq19_B_links():
    a, b = get_scenario("swarmA"), get_scenario("swarmB")
    assert b.topology == "swarmB" and b.name == "swarmB"
    assert b.uavs == a.uavs and b.targets == a.targets
    assert matrix_edges(EQ19_B) < matrix_edges(EQ19_A)  # B is A with links lost
    for s in (a, b):
        assert sum(t.required for t in s.targets) == 8 and s.scarce


# --------------------------------------------------------------------------- random


@pytest.mark.parametrize(("n_uavs", "n_targets"), RANDOM_SIZES)
def test_random_sizes_kinds_and_regions(n_uavs, n_targets):
    s = get_scenario(f"random:{n_uavs}x{n_targets}")
    assert s == random_scenario(n_uavs, n_targets, 0)
    assert s.name == f"random:{n_uavs}x{n_targets}:0"
    assert (s.n_uavs, s.n_targets) == (n_uavs, n_targets)
    assert_table2_uavs(s)
    assert [t.id for t in s.targets] == list(range(1, n_targets + 1))
    kinds = {t.kind: (t.value, t.required) for t in s.targets}
    assert kinds == {"A": (200.0, 2), "B": (100.0, 1)}
    assert sum(t.kind == "A" for t in s.targets) == math.ceil(n_targets / 2)
    t_xy, u_xy = assert_random_layout(s)
    assert np.allclose(np.round(np.r_[t_xy, u_xy], 1), np.r_[t_xy, u_xy], atol=1e-9, rtol=0)


def test_random_is_reproducible_and_seed_sensitive():
    assert get_scenario("random:30x10:7") == get_scenario("random:30x10:7")
    assert get_scenario("random:30x10:7").name == "random:30x10:7"
    assert get_scenario("random:30x10:7").uavs != get_scenario("random:30x10:8").uavs
    assert get_scenario("random:30x10").uavs == get_scenario("random:30x10:0").uavs


def test_random_default_disk_keeps_the_swarm_connected_most_of_the_time():
    connected, diameters = 0, []
    for seed in range(40):
        s = random_scenario(20, 10, seed)
        g = disk_graph(s, disk_radius(s))
        if nx.is_connected(g):
            connected += 1
            diameters.append(nx.diameter(g))
    assert connected >= 34  # measured 98 % over 200 seeds
    assert max(diameters) >= 3  # multi-hop, not a complete graph


def test_random_pairs_are_mostly_but_not_all_feasible():
    from netsim.flight.engagement import compute_engagement

    feasible = np.concatenate(
        [compute_engagement(random_scenario(20, 10, seed)).feasible for seed in range(5)]
    )
    assert 0.8 <= feasible.mean() < 1.0
    for seed in range(5):
        e = compute_engagement(random_scenario(20, 10, seed))
        assert (e.feasible.sum(axis=0) >= e.required).all()


@pytest.mark.parametrize(
    ("name", "field"),
    [
        ("random:0x5", "n_uavs"),
        ("random:5x0", "n_targets"),
        ("random:5x", "random:NUxNT"),
        ("random", "random:NUxNT"),
        ("random:5x5:-1", "random:NUxNT"),
        ("paper:2", "takes no parameters"),
        ("nosuch", "unknown scenario 'nosuch' (built-ins: paper, swarmA, swarmB"),
        ("scarce", "expected scarce:NUxNT or scarce:NUxNT:SEED"),
        ("constrained:5x", "expected constrained:NUxNT"),
        ("scarce:0x5", "scarce scenario n_uavs: must be an integer >= 1, got 0"),
        ("constrained:100000x1", "has 100000 UAVs; at most 5000 are supported"),
    ],
)
def test_bad_builtin_names(name, field):
    with pytest.raises(ScenarioError, match=re.escape(field)):
        get_scenario(name)


def test_registry_lists_every_builtin_with_a_description():
    entries = list_builtin()
    assert [e.name for e in entries] == [
        "paper",
        "swarmA",
        "swarmB",
        "random",
        "scarce",
        "constrained",
    ]
    assert all(e.description for e in entries)
    for e in entries:
        for example in e.examples:
            assert get_scenario(example).n_uavs >= 1


def test_random_scenario_rejects_bad_arguments():
    for args in [(0, 3, 0), (3, 0, 0), (3, 3, -1), (3.0, 3, 0), (True, 3, 0)]:
        with pytest.raises(ScenarioError):
            random_scenario(*args)


# --------------------------------------------------------------------------- round trip

BUILTIN_NAMES = ["paper", "swarmA", "swarmB"] + [f"random:{u}x{t}:3" for u, t in RANDOM_SIZES]


@pytest.mark.parametrize("name", BUILTIN_NAMES)
def test_dump_then_load_is_identity_for_builtins(name, tmp_path):
    s = get_scenario(name)
    assert parse_scenario(dump_scenario(s)) == s
    path = tmp_path / "s.toml"
    path.write_text(dump_scenario(s), encoding="utf-8")
    assert load_scenario(path) == s
    assert get_scenario(str(path)) == s
    assert scenario_warnings(s) == []


def test_dump_writes_every_model_field():
    doc = tomllib.loads(dump_scenario(get_scenario("swarmA")))
    names = {f.name for f in dataclasses.fields(Scenario)} - {"uavs", "targets", "limits"}
    assert set(doc) == {"scenario", "limits", "uav", "target"}
    assert set(doc["scenario"]) == names
    assert set(doc["limits"]) == {f.name for f in dataclasses.fields(KinematicLimits)}
    assert set(doc["uav"][0]) == {f.name for f in dataclasses.fields(UAVState)}
    assert set(doc["target"][0]) == {f.name for f in dataclasses.fields(Target)}


finite = st.floats(allow_nan=False, allow_infinity=False)
label = st.text(min_size=1, max_size=12).filter(str.strip)
ids = st.lists(st.integers(1, 10**6), min_size=1, max_size=4, unique=True).map(sorted)


@st.composite
def scenarios(draw) -> Scenario:
    a_max = draw(st.floats(0.1, 100.0))
    v_min = draw(st.floats(0.1, 50.0))
    v_max = v_min + draw(st.floats(0.1, 100.0))
    limits = KinematicLimits(
        max_turn_rate_radps=draw(st.floats(1e-3, 10.0)),
        max_pitch_rate_radps=draw(st.floats(1e-3, 10.0)),
        accel_min_mps2=-a_max * draw(st.floats(0.01, 0.99)),
        accel_max_mps2=a_max,
        max_dive_rad=draw(st.floats(1e-3, math.pi / 2)),
        v_min_mps=v_min,
        v_max_mps=v_max,
    )
    coordinate = st.floats(-MAX_COORDINATE_M, MAX_COORDINATE_M)
    position = st.tuples(coordinate, coordinate, coordinate)
    uavs = tuple(
        UAVState(
            id=i,
            position_m=draw(position),
            speed_mps=min(v_max, v_min + draw(st.floats(0, 1)) * (v_max - v_min)),
            yaw_rad=draw(finite),
            pitch_rad=0.0,
        )
        for i in draw(ids)
    )
    targets = tuple(
        Target(
            id=j,
            position_m=draw(position),
            kind=draw(label),
            value=draw(st.floats(0, MAX_VALUE, exclude_min=True)),
            required=draw(st.integers(1, 50)),
        )
        for j in draw(ids)
    )
    return Scenario(
        name=draw(label),
        uavs=uavs,
        targets=targets,
        limits=limits,
        detonation_multiple=draw(st.floats(1.0, 1e6)),
        cost_per_m=draw(st.floats(0.0, 1e6)),
        topology=draw(label),
        description=draw(st.text(max_size=30)),
    )


@settings(max_examples=60, deadline=None)
@given(scenarios())
def test_dump_then_load_is_identity_for_any_valid_scenario(s):
    assert parse_scenario(dump_scenario(s)) == s


def test_strings_with_quotes_controls_and_unicode_survive():
    s = dataclasses.replace(
        get_scenario("swarmA"), description='a "b" \\ c\nd\te\x00\x7f\r é ✈', name="x'y"
    )
    assert parse_scenario(dump_scenario(s)) == s


# --------------------------------------------------------------------------- loading

MINIMAL = """
[[uav]]
id = 1
position_m = [0, 0, 50]

[[target]]
id = 1
position_m = [0, 100, 0]
kind = "A"
value = 200
required = 1
"""


def test_missing_optional_fields_take_the_model_defaults(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(MINIMAL, encoding="utf-8")
    expected = Scenario(
        name="tiny",
        uavs=(UAVState(id=1, position_m=(0.0, 0.0, 50.0)),),
        targets=(Target(id=1, position_m=(0.0, 100.0, 0.0), kind="A", value=200.0, required=1),),
    )
    assert load_scenario(path) == expected
    loaded = load_scenario(path)
    assert isinstance(loaded.uavs[0].position_m[0], float)
    assert isinstance(loaded.targets[0].value, float)


def test_items_are_sorted_by_id():
    text = MINIMAL.replace("id = 1\nposition_m = [0, 0, 50]", "id = 5\nposition_m = [0, 0, 50]")
    text += "\n[[uav]]\nid = 2\nposition_m = [9, 0, 50]\n"
    s = parse_scenario(text, default_name="t")
    assert [u.id for u in s.uavs] == [2, 5]
    assert s.uavs[0].position_m == (9.0, 0.0, 50.0)


def test_name_is_required_without_a_file_stem():
    with pytest.raises(ScenarioError, match=r"scenario\.name: missing"):
        parse_scenario(MINIMAL)
    assert parse_scenario('[scenario]\nname = "n"\n' + MINIMAL).name == "n"


def three_uavs(speed3: str = "10.0", extra_uav3: str = "", head: str = "", limits: str = "") -> str:
    """A valid document whose third UAV and sections can be altered."""
    uavs = (
        "".join(f"[[uav]]\nid = {i}\nposition_m = [{10 * i}, 0, 50]\n" for i in (1, 2))
        + f"[[uav]]\nid = 3\nposition_m = [30, 0, 50]\nspeed_mps = {speed3}\n{extra_uav3}\n"
    )
    target = '[[target]]\nid = 1\nposition_m = [0, 100, 0]\nkind = "A"\nvalue = 200\nrequired = 2\n'
    return f'[scenario]\nname = "t"\n{head}\n[limits]\n{limits}\n{uavs}{target}'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        # the brief's example, exactly
        (three_uavs("-1"), "uav[3].speed_mps: must be a positive number, got -1"),
        (three_uavs("0"), "uav[3].speed_mps: must be a positive number, got 0"),
        (three_uavs('"fast"'), "uav[3].speed_mps: must be a number, got 'fast'"),
        (three_uavs("true"), "uav[3].speed_mps: must be a number, got true"),
        (three_uavs("nan"), "uav[3].speed_mps: must be a finite number, got nan"),
        (three_uavs("40"), "uav[3].speed_mps: must lie within [v_min_mps, v_max_mps] = [5, 30]"),
        (three_uavs(extra_uav3="sped_mps = 3"), "uav[3]: unknown key 'sped_mps'"),
        (three_uavs(extra_uav3="pitch_rad = 0.1"), "uav[3].pitch_rad: must be 0 (level flight"),
        (
            three_uavs(extra_uav3="yaw_rad = inf"),
            "uav[3].yaw_rad: must be a finite number, got inf",
        ),
        (three_uavs(head="colour = 1"), "scenario: unknown key 'colour'"),
        (three_uavs(head="detonation_multiple = 0.5"), "scenario.detonation_multiple: must be"),
        (three_uavs(head="cost_per_m = -1"), "scenario.cost_per_m: must be a number in [0, 1e+06]"),
        (
            three_uavs(head="cost_per_m = 1e300"),
            "scenario.cost_per_m: must be a number in [0, 1e+06]",
        ),
        (
            three_uavs().replace("[30, 0, 50]", "[1e308, 0, 50]"),
            "uav[3].position_m[x]: must be a coordinate within +-1e+06 m, got 1e+308",
        ),
        (
            three_uavs().replace("required = 2", "required = 99999999999999999999"),
            "target[1].required: must be an integer in [1, 5000]",
        ),
        (
            three_uavs().replace("value = 200", "value = 1e308"),
            "target[1].value: must be a positive",
        ),
        (three_uavs(head="topology = 3"), "scenario.topology: must be a non-empty string, got 3"),
        (three_uavs(head='topology = " "'), "scenario.topology: must be a non-empty string"),
        (three_uavs(head="description = []"), "scenario.description: must be a string, got an arr"),
        (three_uavs(limits="max_turn_rate = 1"), "limits: unknown key 'max_turn_rate'"),
        (three_uavs(limits="v_max_mps = -inf"), "limits.v_max_mps: must be a finite number"),
        (three_uavs(limits="accel_min_mps2 = 5"), "limits.accel_min_mps2: must be a negative"),
        (three_uavs(limits="accel_min_mps2 = -12"), "limits.accel_min_mps2: Eq. 9 needs"),
        (three_uavs(limits="v_min_mps = 40"), "limits.v_max_mps: must exceed v_min_mps = 40"),
        (
            three_uavs(limits="max_dive_rad = 2"),
            "limits.max_dive_rad: must be an angle in (0, pi/2]",
        ),
        (three_uavs() + "[extra]\n", "unknown top-level key 'extra'"),
        (three_uavs().replace("id = 2", "id = 1"), "uav[2].id: duplicate id 1 (also uav[1])"),
        (three_uavs().replace("id = 3", "id = 1.5"), "uav[3].id: must be an integer >= 1, got 1.5"),
        (three_uavs().replace("id = 3", "id = 0"), "uav[3].id: must be an integer >= 1, got 0"),
        (
            three_uavs().replace("[30, 0, 50]", "[30, 0]"),
            "uav[3].position_m: must be an array of 3",
        ),
        (
            three_uavs().replace("[30, 0, 50]", "[30, nan, 50]"),
            "uav[3].position_m[y]: must be a fin",
        ),
        (three_uavs().replace("[30, 0, 50]", '"here"'), "uav[3].position_m: must be an array of 3"),
        (
            three_uavs().replace("required = 2", "required = 0"),
            "target[1].required: must be an int",
        ),
        (three_uavs().replace("value = 200", "value = 0"), "target[1].value: must be a positive"),
        (three_uavs().replace("value = 200", "value = -5"), "target[1].value: must be a positive"),
        (three_uavs().replace("value = 200", "value = nan"), "target[1].value: must be a finite"),
        (three_uavs().replace('kind = "A"', 'kind = ""'), "target[1].kind: must be a non-empty"),
        (three_uavs().replace('kind = "A"\n', ""), "target[1].kind: missing"),
        (
            three_uavs().replace("id = 1\nposition_m = [0, 100", "position_m = [0, 100"),
            "target[1].id: missing",
        ),
        (
            three_uavs()
            + '[[target]]\nid = 1\nposition_m = [0, 0, 0]\nkind = "B"\nvalue = 1\nrequired = 1\n',
            "target[2].id: duplicate id 1",
        ),
        (three_uavs().split("[[target]]")[0], "target: at least one [[target]] table is required"),
        ('[scenario]\nname = "t"\nuav = []\n', "scenario: unknown key 'uav'"),
        ("uav = []\n", "uav: at least one [[uav]] table is required"),
        ("[uav]\nid = 1\n", "uav: must be an array of tables ([[uav]]), got a table"),
        ("scenario = 3\n" + three_uavs().split("\n", 2)[2], "scenario: must be a table, got 3"),
    ],
)
def test_bad_input_is_one_clear_line_naming_the_field(text, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="bad.toml", default_name="bad")
    text_of_error = str(info.value)
    assert text_of_error.startswith("bad.toml: ")
    assert message in text_of_error
    assert "\n" not in text_of_error


def test_malformed_toml_reports_line_and_column():
    with pytest.raises(ScenarioError, match=r"bad\.toml: invalid TOML: .*line 3, column"):
        parse_scenario('[scenario]\nname = "t"\nspeed = = 3\n', source="bad.toml")


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        get_scenario(str(tmp_path / "nope.toml"))
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(binary)
    assert issubclass(ScenarioError, ValueError)


def test_error_names_the_file_path(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(three_uavs("-1"), encoding="utf-8")
    with pytest.raises(ScenarioError, match=re.escape(f"{path}: uav[3].speed_mps")):
        get_scenario(str(path))


# --------------------------------------------------------------------------- warnings


def test_warnings_flag_unfillable_targets_and_unreachable_detonation_speed():
    text = three_uavs().replace("required = 2", "required = 4")
    s = parse_scenario(text)
    assert scenario_warnings(s) == [
        "target 1 needs 4 UAVs but the scenario has 3; it can never be destroyed"
    ]
    fast = dataclasses.replace(s, detonation_multiple=4.0)  # 4 x 10 m/s > v_max 30 m/s
    warnings = scenario_warnings(fast)
    assert len(warnings) == 4
    assert warnings[1].startswith("uav 1: detonation speed 40 m/s exceeds v_max_mps = 30")


def test_paths_are_told_apart_from_builtin_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("paper").write_text(dump_scenario(get_scenario("swarmA")), encoding="utf-8")
    assert get_scenario("paper").name == "paper"  # the built-in wins
    assert get_scenario("./paper").name == "swarmA"  # a path says so
