"""``run.device``: parsed and refused by name, resolved when a run starts, and checkpoints
of CPU tensors only (they load where there is no GPU). Runs on the CPU: on a machine
without CUDA the refusals are tested too."""

from __future__ import annotations

import subprocess
import sys
from collections import OrderedDict

import pytest
import torch
from swarmnav_trainer.checkpoint import load_model, read_checkpoint
from swarmnav_trainer.config import ConfigError, TrainConfig, load_config
from swarmnav_trainer.device import CPU, resolve_device, to_cpu
from swarmnav_trainer.train import CHECKPOINT_NAME, train
from trainer_configs import tiny_config

NO_CUDA = not torch.cuda.is_available()
needs_no_cuda = pytest.mark.skipif(not NO_CUDA, reason="checks the refusal on a machine without CUDA")


@pytest.mark.parametrize("value", ["auto", "cpu", "cuda", "cuda:0", "cuda:3"])
def test_each_device_form_parses(value):
    assert load_config(None, {"run.device": value}).run.device == value


def test_the_default_is_auto():
    assert TrainConfig().run.device == "auto"


@pytest.mark.parametrize("value", ["gpu", "CUDA", "cuda:", "cuda:x", "cuda:-1", "cpu:0", "", 0, None])
def test_a_bad_device_is_refused_naming_run_device(value):
    with pytest.raises(ConfigError, match=r"^run\.device: "):
        load_config(None, {"run.device": value})


def test_auto_resolves_to_cuda_only_where_there_is_one():
    assert resolve_device("auto") == (torch.device("cuda") if torch.cuda.is_available() else CPU)
    assert resolve_device("cpu") == CPU


@needs_no_cuda
@pytest.mark.parametrize("value", ["cuda", "cuda:1"])
def test_cuda_without_cuda_is_refused_clearly(value):
    with pytest.raises(ConfigError, match=rf"^run\.device: '{value}', but CUDA is not available here .*cpu"):
        resolve_device(value)


@needs_no_cuda
def test_a_cuda_run_without_cuda_writes_nothing(tmp_path):
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError, match=r"run\.device"):
        train(tiny_config(device="cuda"), run_dir, progress=False, max_updates=1)
    assert not run_dir.exists()


@needs_no_cuda
def test_the_command_refuses_cuda_with_status_2(tmp_path):
    command = [sys.executable, "-m", "swarmnav_trainer.cli.train", "--run.device", "cuda"]
    done = subprocess.run([*command, "--run-dir", str(tmp_path / "run")], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert "run.device: 'cuda', but CUDA is not available" in done.stderr
    assert not (tmp_path / "run").exists()


def test_to_cpu_keeps_cpu_values_as_they_are():
    state = OrderedDict(w=torch.ones(2))
    state._metadata = {"": {"version": 1}}  # as a module's state_dict() carries
    adam = {0: {"exp_avg": torch.zeros(3), "step": torch.tensor(1.0)}}
    nested = {"state": adam, "param_groups": [{"lr": 1, "params": (0,)}]}
    assert to_cpu(state) is state and to_cpu(nested) is nested
    meta = OrderedDict(w=torch.ones(2), v=torch.empty(2, device="meta"))  # a tensor off the CPU
    meta._metadata = state._metadata
    with pytest.raises(NotImplementedError):  # a meta tensor has no data to copy: it is moved
        to_cpu(meta)


def _only_cpu_storages(storage, location):
    assert location == "cpu", f"a tensor saved on {location}"
    return storage


def test_a_cpu_learner_trains_and_its_checkpoint_needs_no_gpu(server_address, tmp_path):
    """Two updates with run.device: cpu, the same as with auto here (no CUDA), and a
    checkpoint of CPU tensors that loads onto the CPU and the meta device alike."""
    cpu_run, auto_run = tmp_path / "cpu", tmp_path / "auto"
    config = tiny_config(device="cpu", checkpoint_every=2)
    config.ppo.buffer_size, config.ppo.epochs = 128, 1
    result = train(config, cpu_run, [server_address], progress=False, max_updates=2)
    assert result.updates == 2
    path = cpu_run / CHECKPOINT_NAME
    payload = torch.load(path, map_location=_only_cpu_storages, weights_only=False)
    assert payload["config"]["run"]["device"] == "cpu" and payload["update"] == 2
    meta = torch.load(path, map_location=torch.device("meta"), weights_only=False)
    assert {t.device.type for t in meta["model"].values()} == {"meta"}
    model, loaded = load_model(read_checkpoint(path))  # what swarmnav-eval and the policies do
    assert loaded.run.device == "cpu" and {p.device for p in model.parameters()} == {CPU}
    if NO_CUDA:  # auto is the CPU here: the same weights, bit for bit
        config.run.device = "auto"
        train(config, auto_run, [server_address], progress=False, max_updates=2)
        auto = read_checkpoint(auto_run / CHECKPOINT_NAME)["model"]
        assert all(torch.equal(tensor, auto[name]) for name, tensor in payload["model"].items())


def test_a_checkpoint_trained_on_cuda_is_read_on_a_cpu_machine(server_address, tmp_path):
    """Its config says cuda; reading it (eval, export, tables) does not ask for CUDA."""
    config = tiny_config(device="cpu")
    config.ppo.buffer_size, config.ppo.epochs = 128, 1
    train(config, tmp_path, [server_address], progress=False, max_updates=1)
    payload = read_checkpoint(tmp_path / CHECKPOINT_NAME)
    payload["config"]["run"]["device"] = "cuda"
    model, loaded = load_model(payload)
    assert loaded.run.device == "cuda" and next(model.parameters()).device == CPU
