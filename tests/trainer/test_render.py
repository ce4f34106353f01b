"""`swarmnav-eval --render`: episodes recorded from the World and drawn to GIF or PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from swarmnav_server.sim.metrics import Outcome
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World
from swarmnav_trainer.cli import eval as eval_cli
from swarmnav_trainer.policies import builtin_policy
from swarmnav_trainer.render import record, render

pytestmark = pytest.mark.timeout(120)
CHECKPOINT = Path(__file__).resolve().parents[2] / "checkpoints" / "basic-hybrid-4fc.pt"


def test_an_episode_holds_the_worlds_states_and_trial_ends():
    scenario = builtin_scenarios()["circle_transport"]
    episode = record(builtin_policy("navigate"), scenario, agents=20, steps=120, world=1, worlds=2, seed=3)
    assert episode.positions.shape == (120, 20, 2) and episode.actions.shape == (120, 20)
    assert (episode.actions == 0).all()
    world = World(scenario, agent_count=20, world_count=2, seed=3)  # the same run again
    world.reset()
    for _ in range(120):
        world.step(np.zeros(40, np.int64))
    np.testing.assert_allclose(episode.positions[-1], world.positions[1], atol=1e-4)
    np.testing.assert_allclose(episode.headings[-1], world.headings[1], atol=1e-5)
    np.testing.assert_allclose(episode.goals[-1], world.goals[20:], atol=1e-4)
    # Everyone meets in the centre and collides there.
    assert len(episode.ends) > 0 and set(episode.ends["outcome"]) <= {int(o) for o in Outcome}
    assert (episode.ends["outcome"] == Outcome.COLLIDED_AGENT).any()
    assert "world 1" in episode.title


def test_record_refuses_a_world_that_is_not_there():
    with pytest.raises(ValueError, match="--render-world"):
        record(builtin_policy("navigate"), builtin_scenarios()["basic"], 5, 3, world=2, worlds=2)


def test_a_gif_has_one_frame_per_rendered_step_and_a_png_is_one_frame(tmp_path):
    scenario = builtin_scenarios()["four_wall"]
    episode = record(builtin_policy("random", seed=1), scenario, agents=30, steps=12)
    gif = render(episode, tmp_path / "e.gif", fps=10, every=2, dpi=40)
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == 6
        assert image.info["duration"] == 100  # 10 fps
    png = render(episode, tmp_path / "e.png", dpi=40)
    with Image.open(png) as image:
        assert image.format == "PNG" and image.size[0] > 100
    with pytest.raises(ValueError, match=r"\.gif or \.png"):
        render(episode, tmp_path / "e.mp4")


def test_the_command_renders_a_builtin_policy(tmp_path, capsys):
    out = tmp_path / "basic.gif"
    args = ["--policy", "navigate", "--scenario", "basic", "--agents", "15", "--render", str(out),
            "--render-steps", "8", "--render-fps", "8", "--render-dpi", "40"]  # fmt: skip
    assert eval_cli.main(args) == 0
    assert f"rendered 8 steps of navigate · basic · N=15 to {out}" in capsys.readouterr().out
    with Image.open(out) as image:
        assert image.n_frames == 8


def test_the_command_renders_the_committed_checkpoint(tmp_path):
    out = tmp_path / "hybrid.png"
    args = ["--checkpoint", str(CHECKPOINT), "--scenario", "circle_transport", "--render", str(out),
            "--render-steps", "5", "--render-dpi", "40"]  # fmt: skip
    assert eval_cli.main(args) == 0 and out.stat().st_size > 1000


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--render", "x.mp4"], "must end in .gif or .png"),
        (["--render", "x.gif", "--render-world", "1"], "[0, 1)"),
        (["--render", "x.gif", "--trials", "2000"],  # the default value, given: still refused
         "--render draws one episode of --render-steps steps instead of the test protocol, so it takes "
         "no --trials: drop them, or --render"),
        (["--render", "x.gif", "--tri", "5", "--out", "x.d", "--agents", "4,8"],
         "takes no --trials, --out, --agents with several counts: drop them"),
    ],
)
def test_the_command_refuses_bad_render_options(tmp_path, capsys, extra, message):
    args = ["--policy", "navigate", "--agents", "4", "--render-steps", "2", *extra]
    args = [str(tmp_path / a) if a.startswith("x.") else a for a in args]
    assert eval_cli.main(args) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written
