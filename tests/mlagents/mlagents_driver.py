"""Drives swarmnav-mlagents-env with the real mlagents_envs 0.28.0, public API only.

Runs inside the test venv (.venv-mlagents: mlagents-envs, protobuf 3.20.3), never in the
project's venv. ``python mlagents_driver.py MODE JSON_ARGS`` prints one JSON object of what it
saw on its last stdout line; the tests in this folder assert on it.

Modes:
  launched     UnityEnvironment(file_name=...): reset, steps of a0, a parameter change, close
  pure_rl      the same with --mask-a0: masks seen, legal random actions, one illegal a0
  velocity     --action-mode velocity: the continuous spec, steps along the path, a NaN action
  editor       UnityEnvironment(file_name=None, base_port=...) against a running env
  abandon      editor mode, then the trainer dies without closing (SIGKILL of itself)
  descriptors  the communicator_objects messages of mlagents_envs, field by field
  channels     the bytes mlagents_envs' own channels write for some parameters
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import time

import numpy as np

TIMEOUT_WAIT = 120  # UnityEnvironment(timeout_wait=...): a cold numba cache compiles first


def _env(**kwargs):
    from mlagents_envs.environment import UnityEnvironment

    return UnityEnvironment(timeout_wait=TIMEOUT_WAIT, **kwargs)


def _channels():
    from mlagents_envs.side_channel.engine_configuration_channel import EngineConfigurationChannel
    from mlagents_envs.side_channel.environment_parameters_channel import EnvironmentParametersChannel
    from mlagents_envs.side_channel.stats_side_channel import StatsSideChannel

    return StatsSideChannel(), EnvironmentParametersChannel(), EngineConfigurationChannel()


def _spec_facts(env) -> dict:
    names = list(env.behavior_specs)
    spec = env.behavior_specs[names[0]]
    return {
        "behaviors": names,
        "observations": [
            {"name": o.name, "shape": list(o.shape), "dims": [d.value for d in o.dimension_property],
             "type": o.observation_type.value}
            for o in spec.observation_specs
        ],
        "continuous": spec.action_spec.continuous_size,
        "branches": list(spec.action_spec.discrete_branches),
    }


def _steps(env, name, count, choose) -> dict:
    """``count`` steps with ``choose(decision_steps)`` actions; what the lists held."""
    from mlagents_envs.base_env import ActionTuple

    facts = {"decision_counts": [], "ids_in_order": True, "terminal_subset": True,
             "terminal_rewards": [], "interrupted": [], "decision_rewards": [], "masks": set()}
    for _ in range(count):
        decisions, _ = env.get_steps(name)
        env.set_actions(name, ActionTuple(discrete=choose(decisions)))
        env.step()
        decisions, terminals = env.get_steps(name)
        ids = decisions.agent_id.tolist()
        facts["decision_counts"].append(len(ids))
        facts["ids_in_order"] &= ids == sorted(ids) and len(set(ids)) == len(ids)
        facts["terminal_subset"] &= set(terminals.agent_id.tolist()) <= set(ids)
        facts["terminal_rewards"] += terminals.reward.tolist()
        facts["interrupted"] += terminals.interrupted.tolist()
        facts["decision_rewards"] += sorted(set(np.round(decisions.reward, 7).tolist()))
        facts["masks"] |= {tuple(row) for row in decisions.action_mask[0].tolist()}
    facts["decision_rewards"] = sorted(set(facts["decision_rewards"]))
    facts["masks"] = sorted(facts["masks"])
    return facts


def _a0(decisions):
    return np.zeros((len(decisions), 1), dtype=np.int32)


def launched(args: dict) -> dict:
    stats, parameters, engine = _channels()
    env = _env(file_name=args["file_name"], base_port=args["port"] - 1, worker_id=1, no_graphics=True,
               log_folder=args["log_folder"], additional_args=args["env_args"],
               side_channels=[stats, parameters, engine])  # fmt: skip
    with _closing(env) as timing:
        return {**_launched(env, args, stats, parameters, engine), "close_timing": timing}


def _launched(env, args, stats, parameters, engine) -> dict:
    engine.set_configuration_parameters(time_scale=20.0, width=84, height=84)
    env.reset()
    facts = {"spec": _spec_facts(env)}
    name = facts["spec"]["behaviors"][0]
    facts["first_count"] = len(env.get_steps(name)[0])
    facts["a0"] = _steps(env, name, args["steps"], _a0)
    received = stats.get_and_reset_stats()
    facts["stats"] = {key: [v for v, _ in values] for key, values in received.items()}
    facts["stats_aggregations"] = sorted({a.value for values in received.values() for _, a in values})
    parameters.set_float_parameter("agents", float(args["new_agents"]))
    parameters.set_float_parameter("worlds", float(args["new_worlds"]))
    parameters.set_float_parameter("max_trial_steps", 25.0)
    parameters.set_float_parameter("no_such_parameter", 1.0)  # logged and ignored
    env.reset()
    facts["count_after_parameters"] = len(env.get_steps(name)[0])
    facts["short_trials"] = _steps(env, name, 30, lambda d: np.full((len(d), 1), 1, dtype=np.int32))
    parameters.set_float_parameter("agents", 5000.0)  # too many for one message: refused
    env.reset()
    facts["count_after_refused"] = len(env.get_steps(name)[0])
    return facts


@contextlib.contextmanager
def _closing(env):
    """close() at the end, on an error too: a trainer that raised without closing hangs at
    exit (its gRPC worker thread waits on the pipe, and the interpreter joins it first).
    Yields a dict that gets ``close_seconds``, how long close() took (it waits for the
    env's process to exit)."""
    timing: dict = {}
    try:
        yield timing
    finally:
        started = time.monotonic()
        env.close()
        timing["close_seconds"] = time.monotonic() - started


def pure_rl(args: dict) -> dict:
    rng = np.random.default_rng(0)

    def legal(decisions):
        allowed = ~decisions.action_mask[0]
        return np.array([[rng.choice(np.flatnonzero(row))] for row in allowed], dtype=np.int32)

    env = _env(file_name=args["file_name"], base_port=args["port"], additional_args=args["env_args"])
    with _closing(env):
        env.reset()
        name = list(env.behavior_specs)[0]
        facts = {"legal": _steps(env, name, args["steps"], legal)}
        facts["after_a0"] = _steps(env, name, 2, _a0)  # a0 anyway: replaced by a1, the env goes on
    return facts


def velocity(args: dict) -> dict:
    """Continuous actions (vx, vy): each agent's observed path direction, then random ones,
    then one NaN entry (replaced by (0, 0), the env goes on)."""
    from mlagents_envs.base_env import ActionTuple

    env = _env(file_name=args["file_name"], base_port=args["port"], additional_args=args["env_args"])
    path, distance = slice(93, 95), 92  # the default preset's path_direction and goal_distance
    with _closing(env):
        env.reset()
        facts = {"spec": _spec_facts(env)}
        name = facts["spec"]["behaviors"][0]
        spec = env.behavior_specs[name]
        start, _ = env.get_steps(name)
        facts["mask_is_none"] = start.action_mask is None
        before = start.obs[0][:, distance].copy()
        ended: set[int] = set()
        for _ in range(args["steps"]):
            decisions, _ = env.get_steps(name)
            env.set_actions(name, ActionTuple(continuous=decisions.obs[0][:, path].astype(np.float32)))
            env.step()
            ended |= set(env.get_steps(name)[1].agent_id.tolist())
        after = env.get_steps(name)[0].obs[0][:, distance]
        ongoing = [i for i in range(len(before)) if i not in ended]
        facts["ongoing"] = len(ongoing)
        facts["nearer"] = all(after[i] < before[i] for i in ongoing)
        for _ in range(3):
            env.set_actions(name, spec.action_spec.random_action(len(env.get_steps(name)[0])))
            env.step()
        nan = np.zeros((len(env.get_steps(name)[0]), 2), dtype=np.float32)
        nan[0, 0] = np.nan
        env.set_actions(name, ActionTuple(continuous=nan))
        env.step()
        facts["count_after_nan"] = len(env.get_steps(name)[0])
    return facts


def editor(args: dict) -> dict:
    import logging

    warnings: list[str] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = lambda record: warnings.append(record.getMessage())
    logging.getLogger("mlagents_envs").addHandler(handler)
    env = _env(file_name=None, base_port=args["port"])
    with _closing(env):
        env.reset()
        facts = {"spec": _spec_facts(env)}
        name = facts["spec"]["behaviors"][0]
        facts["a0"] = _steps(env, name, args["steps"], _a0)
    facts["mlagents_warnings"] = warnings
    return facts


def abandon(args: dict) -> dict:
    env = _env(file_name=None, base_port=args["port"])
    env.reset()
    env.step()
    print(json.dumps({"reset": True}), flush=True)
    os.kill(os.getpid(), signal.SIGKILL)  # no close(): the env must notice by itself
    return {}


def descriptors(args: dict) -> dict:
    import importlib
    import pkgutil

    import mlagents_envs.communicator_objects as package

    out = {}
    for module_info in pkgutil.iter_modules(package.__path__):
        if module_info.name.endswith("_pb2"):
            module = importlib.import_module(f"{package.__name__}.{module_info.name}")
            out.update(_describe_file(module.DESCRIPTOR))
    return out


def _describe_file(file_descriptor) -> dict:
    """Every message and enum of a file: full name → fields (number, type, label, type name)."""
    out = {}

    def repeated(field) -> bool:  # protobuf 7 dropped `label`, 3.20 has no `is_repeated`
        return field.is_repeated if hasattr(field, "is_repeated") else field.label == 3

    def message(descriptor):
        out[descriptor.full_name] = {
            f.name: [f.number, f.type, repeated(f), f.message_type.full_name if f.message_type else
                     f.enum_type.full_name if f.enum_type else ""]
            for f in descriptor.fields
        }  # fmt: skip
        for nested in descriptor.nested_types:
            message(nested)
        for enum in descriptor.enum_types:
            out[enum.full_name] = {v.name: v.number for v in enum.values}

    for descriptor in file_descriptor.message_types_by_name.values():
        message(descriptor)
    for enum in file_descriptor.enum_types_by_name.values():
        out[enum.full_name] = {v.name: v.number for v in enum.values}
    for service in file_descriptor.services_by_name.values():
        out[service.full_name] = {
            m.name: [m.input_type.full_name, m.output_type.full_name] for m in service.methods
        }
    return out


def channels(args: dict) -> dict:
    _, parameters, engine = _channels()
    parameters.set_float_parameter("agents", 12.0)
    parameters.set_uniform_sampler_parameters("sensor_range", 10.0, 30.0, 7)
    parameters.set_gaussian_sampler_parameters("speed", 1.0, 0.1, 8)
    parameters.set_multirangeuniform_sampler_parameters("arena_size", [(100.0, 150.0), (300.0, 400.0)], 9)
    engine.set_configuration_parameters(width=84, height=84, quality_level=1, time_scale=20.0,
                                        target_frame_rate=-1, capture_frame_rate=60)  # fmt: skip
    return {
        "parameters": [m.hex() for m in parameters.message_queue],
        "engine": [m.hex() for m in engine.message_queue],
        "parameters_channel": str(parameters.channel_id),
        "engine_channel": str(engine.channel_id),
    }


MODES = {f.__name__: f for f in (launched, pure_rl, velocity, editor, abandon, descriptors, channels)}

if __name__ == "__main__":
    mode, raw = sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "{}"
    print(json.dumps(MODES[mode](json.loads(raw))), flush=True)
