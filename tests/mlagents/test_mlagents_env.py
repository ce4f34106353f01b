"""swarmnav-mlagents-env driven by the real, unmodified mlagents_envs 0.28.0 (no mocks).

Each test runs `mlagents_driver.py` in the test venv, where mlagents_envs starts our command (as
a Unity player) or connects to one started by hand (as to the Unity Editor), and
asserts on what the public API showed.
"""

from __future__ import annotations

import math
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mlagents_driver import _describe_file
from mlagents_helpers import free_port, processes_mentioning
from swarmnav_server.mlagents import side_channels as sc
from swarmnav_server.mlagents.proto import training_analytics_pb2, unity_message_pb2, unity_to_external_pb2
from swarmnav_server.mlagents.settings import EnvSettings, apply_parameter
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.scenario import builtin_scenarios

R = RewardConfig()
ARRIVAL = R.arrival + R.navigation + R.step  # a0 in the step that arrived
COLLISION = R.collision + R.navigation + R.step
EXIT_WAIT_S = 30.0
DRIVER = Path(__file__).with_name("mlagents_driver.py")


def _log(folder: Path) -> str:
    return "\n".join(p.read_text(errors="replace") for p in sorted(folder.glob("*.log")))


def _start_by_hand(env_command: str, port: int, log: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [env_command, "--mlagents-port", str(port), "-logFile", str(log), "--connect-timeout", "120", *args],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _wait_exit(process: subprocess.Popen, log: Path) -> int:
    try:
        return process.wait(timeout=EXIT_WAIT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=10)
        raise AssertionError(f"the env did not exit within {EXIT_WAIT_S} s:\n{log.read_text()}") from None


def test_our_messages_have_mlagents_envs_field_numbers_and_types(run_driver):
    theirs = run_driver("descriptors")
    ours: dict = {}
    for module in (unity_message_pb2, unity_to_external_pb2, training_analytics_pb2):
        pending, seen = [module.DESCRIPTOR], set()
        while pending:
            file = pending.pop()
            if file.name in seen or not file.name.startswith("communicator_objects/"):
                continue
            seen.add(file.name)
            ours.update(_describe_file(file))
            pending.extend(file.dependencies)
    not_on_the_wire = {  # demonstration files and legacy messages
        f"communicator_objects.{name}"
        for name in ("AgentInfoActionPairProto", "DemonstrationMetaProto", "EngineConfigurationProto",
                     "CustomResetParametersProto")
    }  # fmt: skip
    assert set(ours) == set(theirs) - not_on_the_wire
    for name, fields in ours.items():
        assert fields == theirs[name], name


def test_unity_environment_launches_steps_and_closes_the_env(run_driver, env_command, tmp_path):
    port = free_port()
    facts = run_driver(
        "launched", file_name=env_command, port=port, log_folder=str(tmp_path), steps=300, new_agents=7,
        new_worlds=2,
        env_args=["--scenario", "basic", "--agents", "20", "--seed", "3", "--stats", "on",
                  "-screen-width", "84"],
    )  # fmt: skip
    log = _log(tmp_path)
    assert facts["spec"] == {
        "behaviors": ["Navigator?team=0"],
        "observations": [{"name": "default", "shape": [96], "dims": [1], "type": 0}],
        "continuous": 0,
        "branches": [6],
    }, log
    assert facts["first_count"] == 20
    a0 = facts["a0"]
    assert a0["decision_counts"] == [20] * 300  # every agent decides every step
    assert a0["ids_in_order"] and a0["terminal_subset"]
    rewards = a0["terminal_rewards"]
    arrived = [r for r in rewards if math.isclose(r, ARRIVAL, abs_tol=1e-6)]
    collided = [r for r in rewards if math.isclose(r, COLLISION, abs_tol=1e-6)]
    assert arrived and collided and len(arrived) + len(collided) == len(rewards), rewards
    assert not any(a0["interrupted"])
    a0_reward = R.navigation + R.step  # a decision after a0; 0 for an agent that starts a trial
    assert all(r == 0.0 or math.isclose(r, a0_reward, rel_tol=1e-6) for r in a0["decision_rewards"])
    assert a0["masks"] == [[False] * 6]
    stats = facts["stats"]
    ended = len(rewards)
    assert len(stats["Swarmnav/Success Rate"]) == ended
    assert sum(stats["Swarmnav/Success Rate"]) == len(arrived)
    assert sum(stats["Swarmnav/Collision Rate"]) == len(collided)
    assert sum(stats["Swarmnav/Timeout Rate"]) == 0
    assert len(stats["Swarmnav/EDP"]) == len(arrived) and all(e > -0.1 for e in stats["Swarmnav/EDP"])
    assert facts["stats_aggregations"] == [sc.AVERAGE]
    # EnvironmentParametersChannel: agents, worlds and max_trial_steps at the next reset.
    assert facts["count_after_parameters"] == 2 * 7
    short = facts["short_trials"]
    assert short["decision_counts"] == [14] * 30 and short["ids_in_order"]
    assert short["interrupted"] == [True] * 14  # a1 (stay) for 30 steps: all time out at 25
    assert all(math.isclose(r, R.step, abs_tol=1e-6) for r in short["terminal_rewards"])
    assert facts["count_after_refused"] == 14 and "too many for mlagents_envs; keeping" in log
    assert "'no_such_parameter' ignored" in log
    assert "ignored arguments: -screen-width 84" in log
    assert facts["close_timing"]["close_seconds"] < 15 and log.rstrip().endswith("closed"), log
    assert processes_mentioning(str(tmp_path)) == []


def test_pure_rl_masks_a0_everywhere(run_driver, env_command, tmp_path):
    port = free_port()
    facts = run_driver(
        "pure_rl", file_name=env_command, port=port, steps=100,
        env_args=["--agents", "10", "--mask-a0", "--obs-preset", "paper",
                  "-logFile", str(tmp_path / "env.log")],
    )  # fmt: skip
    assert facts["legal"]["masks"] == [[True, False, False, False, False, False]]
    assert facts["legal"]["decision_counts"] == [10] * 100
    assert facts["after_a0"]["decision_counts"] == [10, 10]
    log = _log(tmp_path)
    assert "replaced by a1 (stay)" in log and log.rstrip().endswith("closed"), log


def test_velocity_mode_has_two_continuous_actions(run_driver, env_command, tmp_path):
    port = free_port()
    facts = run_driver(
        "velocity", file_name=env_command, port=port, steps=5,
        env_args=["--agents", "8", "--action-mode", "velocity", "--seed", "4",
                  "-logFile", str(tmp_path / "env.log")],
    )  # fmt: skip
    log = _log(tmp_path)
    assert facts["spec"]["continuous"] == 2 and facts["spec"]["branches"] == [], log
    assert facts["mask_is_none"]
    assert facts["ongoing"] > 0 and facts["nearer"]  # v0 along the path direction: toward the goal
    assert facts["count_after_nan"] == 8
    assert "1 action(s) without 2 finite continuous actions were replaced by (0, 0)" in log
    assert log.rstrip().endswith("closed"), log


def test_editor_mode_env_started_by_hand(run_driver, env_command, tmp_path):
    port = free_port()
    log = tmp_path / "env.log"
    process = _start_by_hand(env_command, port, log, "--scenario", "cross_road", "--agents", "40",
                             "--obs-preset", "paper")  # fmt: skip
    try:
        facts = run_driver("editor", port=port, steps=30)
    finally:
        code = _wait_exit(process, log)
    assert code == 0, log.read_text()
    assert facts["spec"]["observations"][0] == {"name": "paper", "shape": [90], "dims": [1], "type": 0}
    assert facts["a0"]["decision_counts"] == [40] * 30
    assert facts["a0"]["terminal_rewards"]  # trials ended, and no stats came with them:
    assert facts["mlagents_warnings"] == []  # --stats auto: no stats to a script that did not ask
    text = log.read_text()
    assert "StatsSideChannel messages off (--stats auto)" in text
    assert "the trainer closed the environment (status 400)" in text


def test_env_exits_cleanly_when_the_trainer_dies(mlagents_python, env_command, tmp_path):
    port = free_port()
    log = tmp_path / "env.log"
    process = _start_by_hand(env_command, port, log, "--agents", "3")
    try:
        driver = subprocess.run(
            [str(mlagents_python), str(DRIVER), "abandon", f'{{"port": {port}}}'],
            capture_output=True, text=True, timeout=180,
        )  # fmt: skip
        assert driver.returncode == -signal.SIGKILL and '"reset": true' in driver.stdout, driver.stderr
    finally:
        code = _wait_exit(process, log)
    assert code == 0, log.read_text()
    assert "the trainer closed the connection" in log.read_text()


def test_sigterm_while_waiting_for_a_trainer_exits_0(env_command, tmp_path):
    log = tmp_path / "env.log"
    process = _start_by_hand(env_command, free_port(), log, "--agents", "3")
    deadline = time.monotonic() + 120
    while "dialing the trainer" not in (log.read_text() if log.exists() else ""):
        assert time.monotonic() < deadline and process.poll() is None, log.read_text()
        time.sleep(0.1)
    process.send_signal(signal.SIGTERM)
    assert _wait_exit(process, log) == 0
    assert "SIGTERM received" in log.read_text()


def test_no_trainer_or_bad_settings_exit_1(env_command, tmp_path):
    log = tmp_path / "env.log"
    quick = [env_command, "--mlagents-port", str(free_port()), "-logFile", str(log)]
    result = subprocess.run([*quick, "--agents", "3", "--connect-timeout", "1"], timeout=120)
    assert result.returncode == 1
    assert "no ML-Agents trainer listening" in log.read_text()
    result = subprocess.run([*quick, "--scenario", "no-such-scenario.yaml"], timeout=120)
    assert result.returncode == 1
    result = subprocess.run([*quick, "--agents", "5000"], timeout=120)
    assert result.returncode == 1 and "too many for mlagents_envs" in log.read_text()


def test_side_channel_bytes_of_mlagents_envs_parse(run_driver):
    written = run_driver("channels")
    assert written["parameters_channel"] == str(sc.ENVIRONMENT_PARAMETERS)
    assert written["engine_channel"] == str(sc.ENGINE_CONFIGURATION)
    parsed = [sc.parse_environment_parameter(bytes.fromhex(m)) for m in written["parameters"]]
    assert parsed[0] == sc.FloatParameter("agents", 12.0)
    assert parsed[1] == sc.SamplerParameter("sensor_range", 7, "uniform", (10.0, 30.0))
    assert parsed[2].kind == "gaussian" and parsed[2].seed == 8
    ranges = (100.0, 150.0, 300.0, 400.0)
    assert parsed[3] == sc.SamplerParameter("arena_size", 9, "multirange_uniform", ranges)
    engine = dict(sc.parse_engine_configuration(bytes.fromhex(m)) for m in written["engine"])
    assert engine["screen_resolution"] == (84, 84) and engine["time_scale"] == (20.0,)
    import numpy as np

    rng = np.random.default_rng(7)
    settings = EnvSettings(builtin_scenarios()["basic"], None, 1, 0, WorldConfig())
    for _ in range(20):
        for parameter in parsed:
            value = parameter.value if isinstance(parameter, sc.FloatParameter) else parameter.draw(rng)
            settings = apply_parameter(settings, parameter.key, value)
        assert settings.agents == 12 and 10 <= settings.config.ray_range <= 30
        size = settings.scenario.arena_size
        assert 100 <= size <= 150 or 300 <= size <= 400


@pytest.mark.parametrize(
    "key, value, reason",
    [("agents", 2.5, "integer"), ("worlds", 0, "integer"), ("seed", -1, "integer"),
     ("speed", -1.0, "speed"), ("mask_a0", 0.5, "0 or 1"),
     ("mask_blocked_moves", 2, "mask_blocked_moves: must be 0 or 1"),
     ("mask_contact_moves", -1, "mask_contact_moves: must be 0 or 1"),
     ("ray_count", 9, "not a swarmnav parameter"),
     ("action_mode", 1, "not a swarmnav parameter"),
     ("agent_radius", 1e300, "agent_radius: must be at most"),  # overflowed the World before
     ("reward_arrival", 1e308, "rewards.arrival: must be in")],
)  # fmt: skip
def test_parameters_refused_with_their_reason(key, value, reason):
    from swarmnav_server.mlagents.settings import ParameterError

    settings = EnvSettings(builtin_scenarios()["basic"], None, 1, 0, WorldConfig())
    with pytest.raises(ParameterError, match=reason):
        apply_parameter(settings, key, value)


def test_stats_go_to_mlagents_learn_only_by_default():
    from swarmnav_server.mlagents.player import is_mlagents_trainer

    assert is_mlagents_trainer("0.28.0")  # mlagents-learn's TrainingAnalyticsSideChannel
    assert not is_mlagents_trainer("Custom")  # mlagents_envs' default analytics channel


def test_discrete_masks_are_refused_as_parameters_in_velocity_mode():
    from swarmnav_server.mlagents.settings import ParameterError

    settings = EnvSettings(builtin_scenarios()["basic"], None, 1, 0, WorldConfig(action_mode="velocity"))
    with pytest.raises(ParameterError, match="^mask_a0: mask_a0: masks discrete actions"):
        apply_parameter(settings, "mask_a0", 1.0)


def test_parameters_map_to_settings():
    settings = EnvSettings(builtin_scenarios()["basic"], None, 1, 0, WorldConfig())
    for key, value in [("agents", 30), ("worlds", 2), ("seed", 5), ("sensor_range", 12.5),
                       ("max_trial_steps", 99), ("mask_a0", 1), ("reward_collision", -1.0),
                       ("mask_blocked_moves", 1), ("mask_contact_moves", 1)]:  # fmt: skip
        settings = apply_parameter(settings, key, float(value))
    assert (settings.agents, settings.worlds, settings.seed) == (30, 2, 5)
    config = settings.config
    assert (config.ray_range, config.max_trial_steps, config.mask_a0) == (12.5, 99, True)
    assert config.mask_blocked_moves and config.mask_contact_moves
    assert config.rewards.collision == -1.0 and config.rewards.arrival == 1.0
