"""The TensorBoard tags a user sees: each learner's run read back and held to README's namespace table, no
internal key (a loop counter such as ``_finished``) among them."""

import re

from pipeline.run.logger import read_events
from tests.conftest import ROOT, run_recipe

NAMESPACES = ("train", "loss", "eval", "time", "test")


def documented_tags() -> set[str]:
    """The tags README's TensorBoard section lists (`ns/name`, the maze's as `ns/size<N>/name`)."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## TensorBoard") :]
    section = section[: section.index("\n## ", 1)]
    pattern = "`((?:" + "|".join(NAMESPACES) + r")/[\w<>/]+)`"
    return set(re.findall(pattern, section))


def logged_tags(run_dir) -> dict[str, set[str]]:
    events = read_events(run_dir)
    return {"scalars": set(events["scalars"]), "histograms": set(events["histograms"]), "texts": set(events["texts"])}


def check(tags: set[str], documented: set[str]) -> None:
    generic = {re.sub(r"/size\d+/", "/size<N>/", t) for t in tags}
    assert all(t.split("/", 1)[0] in NAMESPACES for t in tags), sorted(tags)
    assert not [t for t in tags if t.startswith("_") or "/_" in t], sorted(tags)
    assert generic <= documented, sorted(generic - documented)


def test_readme_lists_the_namespaces():
    documented = documented_tags()
    assert {t.split("/", 1)[0] for t in documented} == set(NAMESPACES)
    assert {"train/episode_return", "loss/actor", "eval/mean_return", "time/fps", "test/mean_return"} <= documented


A2C = ["--frames", "1600", "--num-envs", "4", "--eval-every", "800", "--eval-episodes", "2", "--test-episodes", "3"]


def test_a2c_logs_the_documented_tags(tmp_path):
    """A frame budget (the old ``_finished`` counter leaked under it) and an entropy bonus (its two tags)."""
    out = tmp_path / "a2c"
    run_recipe("a2c_cartpole", *A2C, "--hidden", "8", "--entropy-coef", "0.01", "--no-progress", "--out", str(out))
    tags = logged_tags(out)
    check(tags["scalars"], documented_tags())
    expected = {
        *("train/episode_return", "train/episodes", "train/reward_variance", "train/advantage_mean"),
        *("train/advantage_std", "train/grad_norm", "train/lr", "train/entropy"),
        *("loss/actor", "loss/critic", "loss/entropy", "loss/total", "eval/mean_return", "eval/min_return"),
        *("time/wall", "time/fps", "test/mean_return", "test/best_model_mean_return"),
    }
    assert tags["scalars"] == expected, sorted(tags["scalars"] ^ expected)
    assert tags["texts"] == {"metadata/text_summary"} and not tags["histograms"]


def test_reinforce_logs_the_documented_tags(tmp_path):
    out = tmp_path / "reinforce"
    run_recipe(
        "reinforce_linear",
        *("--frames", "600", "--seeds", "1", "--batch-episodes", "4", "--eval-every", "300"),
        *("--eval-episodes", "2", "--test-episodes", "3", "--cpus", "1", "--no-progress", "--out", str(out)),
    )
    runs = {p.parent.name: logged_tags(p.parent)["scalars"] for p in out.rglob("tb") if "seed" in p.parent.name}
    runs = {name: tags for name, tags in runs.items() if tags}  # the run's own events, not its job's text
    assert set(runs) == {"with_baseline_seed0", "without_baseline_seed0"}, set(runs)
    for name, tags in runs.items():
        check(tags, documented_tags())
        assert {"loss/actor", "loss/total", "eval/mean_return", "test/mean_return", "time/fps"} <= tags
        assert ("loss/critic" in tags) == name.startswith("with_") and "loss/entropy" not in tags


def test_the_maze_logs_the_documented_tags(tmp_path):
    out = tmp_path / "maze"
    run_recipe(
        "qmaze_tabular",
        *("--sizes", "7", "--episodes", "30", "--num-envs", "5", "--compile", "off", "--fused-steps", "64"),
        *("--out", str(out)),
    )
    tags = logged_tags(out)["scalars"]
    check(tags, documented_tags())
    assert {"train/size7/episode_return", "loss/size7/td_error", "eval/size7/greedy_success_rate"} <= tags
