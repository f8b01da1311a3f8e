"""Watch the agent: a greedy episode of T steps is a GIF of T + 1 frames, for a gymnasium env and the maze."""

import pytest
import torch
from PIL import Image
from tensordict.nn import TensorDictModule

from pipeline.analysis.video import AGENT, maze_frames, record_episodes, write_gif
from pipeline.envs.maze.layout import layout_from_text
from tests.conftest import read_json, run_recipe


def gif_frames(path) -> int:
    """A GIF's frames as written: Pillow merges identical neighbours into one longer frame, so count time."""
    im = Image.open(path)
    durations = []
    for k in range(im.n_frames):
        im.seek(k)
        durations.append(im.info["duration"])
    return round(sum(durations) / min(durations)) if len(set(durations)) > 1 else im.n_frames


class PushLeft(torch.nn.Module):
    def forward(self, observation):
        return torch.zeros(observation.shape[:-1], dtype=torch.int64)


def test_a_cartpole_episode_is_its_steps_plus_one_frames(tmp_path):
    policy = TensorDictModule(PushLeft(), in_keys=["observation"], out_keys=["action"])  # the pole falls in ~10
    steps = record_episodes("CartPole-v1", policy, tmp_path / "v.gif", 2, seed=0)
    assert len(steps) == 2 and all(5 < s < 40 for s in steps)
    assert gif_frames(tmp_path / "v.gif") == sum(steps) + 2
    assert Image.open(tmp_path / "v.gif").size[0] == 300


def test_the_maze_frames_follow_the_path_with_a_trail():
    layout = layout_from_text(["#####", "#...#", "###.#", "#..O#", "#####"])
    path = [6, 7, 8, 13, 18]  # along the corridor to the exit
    frames = maze_frames(layout, path, cell=1)
    assert frames.shape == (5, 5, 5, 3)
    for k, s in enumerate(path):
        r, c = divmod(s, 5)
        assert tuple(frames[k, r, c]) == AGENT
        assert all(tuple(frames[k][divmod(p, 5)]) != AGENT for p in path[:k])  # the trail is not the agent


def test_a_written_gif_keeps_every_frame(tmp_path):
    layout = layout_from_text(["#####", "#...#", "###.#", "#..O#", "#####"])
    frames = maze_frames(layout, [6, 7, 7, 7, 8], cell=4)  # a stay: identical neighbours
    assert write_gif(frames, tmp_path / "m.gif") == 5 and gif_frames(tmp_path / "m.gif") == 5


@pytest.mark.parametrize("recipe", ["a2c_cartpole"])
def test_a_learners_video_is_its_last_models_greedy_episode(tmp_path, recipe):
    out = tmp_path / "run"
    args = ["--num-envs", "4", "--frames", "1000", "--eval-every", "0", "--eval-episodes", "2", "--test-episodes", "2"]
    run_recipe(recipe, *args, "--hidden", "16", "--no-progress", "--video", "1", "--out", str(out))
    video = read_json(out / "summary.json")["video"]
    assert video["file"] == "video.gif" and gif_frames(out / "video.gif") == video["steps"][0] + 1


def test_the_mazes_video_is_its_greedy_episode(tmp_path):
    out = tmp_path / "maze"
    run_recipe("qmaze_tabular", "--sizes", "9", "--episodes", "100", "--no-progress", "--video", "--out", str(out))
    path_cells = (out / "size9" / "maze.txt").read_text().count("*")
    assert gif_frames(out / "size9" / "video.gif") >= path_cells >= 1
