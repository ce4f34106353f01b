"""Scenario lookup shared by the commands: a built-in name or a YAML file."""

from __future__ import annotations

from ..sim.scenario import Scenario, builtin_scenarios, load_scenario


def resolve_scenario(name: str) -> Scenario:
    scenarios = builtin_scenarios()
    return scenarios[name] if name in scenarios else load_scenario(name)
