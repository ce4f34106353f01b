"""`resolve_scenario`: a built-in name or a YAML file; anything else names the built-in ones."""

from __future__ import annotations

import shutil

import pytest
from swarmnav_server.sim.policies import make_policy
from swarmnav_server.sim.scenario import ScenarioError, builtin_scenarios, resolve_scenario, scenarios_dir


def test_a_builtin_name_and_a_file_both_resolve(tmp_path):
    assert resolve_scenario("four_wall") == builtin_scenarios()["four_wall"]
    copy = tmp_path / "mine.yaml"
    shutil.copy(scenarios_dir() / "basic.yaml", copy)
    assert resolve_scenario(str(copy)).source == str(copy)


@pytest.mark.parametrize("name", ["basik", "nowhere/basic.yaml"])
def test_an_unknown_name_lists_the_builtin_scenarios(name):
    with pytest.raises(ScenarioError) as refused:
        resolve_scenario(name)
    message = str(refused.value)
    assert f"unknown scenario {name!r}" in message and "Errno" not in message
    assert all(known in message for known in builtin_scenarios())


def test_an_unknown_policy_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown policy 'navigat' \(known: navigate, random, orca\)"):
        make_policy("navigat")
