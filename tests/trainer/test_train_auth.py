"""`swarmnav-train --token-file --tls-ca`: training against a secured server; the token
never reaches the run directory."""

from __future__ import annotations

import json
import secrets
from collections.abc import Callable
from pathlib import Path

import pytest
from swarmnav.credentials import TOKEN_ENV, TOKEN_FILE_ENV
from swarmnav_server.service import SimulatorServer
from swarmnav_server.service.auth import Tokens
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.train import CHECKPOINT_NAME
from tls_certs import make_pki
from trainer_configs import tiny_config

TOKEN = secrets.token_urlsafe(32)


@pytest.fixture(autouse=True)
def _no_token_env(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(TOKEN_FILE_ENV, raising=False)
    monkeypatch.delenv(TOKEN_ENV, raising=False)


@pytest.fixture
def setup(make_server: Callable[..., SimulatorServer], tmp_path: Path):
    pki = make_pki(tmp_path / "pki")
    server = make_server(tls_cert=str(pki.cert), tls_key=str(pki.key), tokens=Tokens([TOKEN], "test"))
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN + "\n", encoding="utf-8")
    token_file.chmod(0o600)
    config = tmp_path / "tiny.yaml"
    config.write_text(json.dumps(tiny_config(total_steps=512).to_dict()), encoding="utf-8")
    base = ["--config", str(config), "--env", server.address, "--no-progress"]
    return server, pki, token_file, base


def test_training_against_a_secured_server_keeps_the_token_out_of_the_run(setup, tmp_path: Path) -> None:
    server, pki, token_file, base = setup
    run_dir = tmp_path / "run"
    args = [*base, "--run-dir", str(run_dir), "--token-file", str(token_file), "--tls-ca", str(pki.ca)]
    assert train_cli.main(args) == 0
    assert (run_dir / CHECKPOINT_NAME).is_file()
    for path in run_dir.rglob("*"):
        if path.is_file():
            assert TOKEN.encode() not in path.read_bytes(), path
            assert str(token_file).encode() not in path.read_bytes(), path
    assert len(server.sessions) == 0  # every session closed


def test_the_env_token_works_too(setup, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _, pki, token_file, base = setup
    monkeypatch.setenv(TOKEN_FILE_ENV, str(token_file))
    tls = ("--tls-ca", str(pki.ca), "--tls-server-name", "localhost")
    args = [*base, "--run-dir", str(tmp_path / "run"), *tls]
    assert train_cli.main(args) == 0


def test_no_token_or_a_bad_one_fails_clearly(setup, tmp_path: Path, capsys) -> None:
    _, pki, token_file, base = setup
    assert train_cli.main([*base, "--run-dir", str(tmp_path / "a"), "--tls-ca", str(pki.ca)]) == 1
    assert "UNAUTHENTICATED" in capsys.readouterr().err
    missing = tmp_path / "missing"
    run_dir = tmp_path / "b"
    assert train_cli.main([*base, "--run-dir", str(run_dir), "--token-file", str(missing)]) == 2
    assert f"token_file {missing}: cannot read it" in capsys.readouterr().err
    assert not run_dir.exists()  # refused before anything was written
    assert train_cli.main([*base, "--run-dir", str(run_dir), "--tls-server-name", "localhost"]) == 2
    assert "--tls-server-name: needs --tls-ca" in capsys.readouterr().err
