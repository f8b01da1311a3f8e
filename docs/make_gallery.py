"""Regenerate README's gallery: run each recipe (short settings where the default takes minutes) and copy
one figure of each into ``docs/gallery/``.

    python docs/make_gallery.py            # ~7 minutes on 2 cores
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GALLERY = ROOT / "docs" / "gallery"
# (recipe, its arguments, the figures it writes, the gallery's names for them)
FIGURES = [
    ("a2c_cartpole", ["--no-progress", "--video", "1"], "learning_curve.png video.gif",
     "a2c_learning_curve.png a2c_cartpole.gif"),
    (
        "a2c_cartpole",
        ["--env-id", "Pendulum-v1", "--no-progress"],
        "learning_curve.png",
        "a2c_pendulum_learning_curve.png",
    ),
    ("dqn_cartpole", ["--no-progress"], "learning_curve.png", "dqn_learning_curve.png"),
    ("policy_comparison", [], "return_distributions.png", "policy_return_distributions.png"),
    ("returns_discounting", [], "returns_by_gamma.png", "returns_by_gamma.png"),
    ("epsilon_decay", [], "returns_and_epsilon.png", "epsilon_decay.png"),
    ("sample_size", [], "power_curve.png", "power_curve.png"),
    ("qmaze_tabular", ["--sizes", "15", "--video"], "size15/greedy_path.png size15/video.gif",
     "qmaze_greedy_path.png qmaze_15.gif"),
    ("reinforce_linear", ["--seeds", "2", "--no-progress"], "episode_returns.png", "reinforce_episode_returns.png"),
    (
        "compare_algorithms",
        ["--seeds", "3", "--frames", "40000"],
        "sample_efficiency.png",
        "compare_sample_efficiency.png",
    ),
]  # fmt: skip


def main() -> None:
    GALLERY.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for recipe, args, figures, names in FIGURES:
            out = Path(tmp) / Path(names.split()[0]).stem
            print(f"+ python recipes/{recipe}.py {' '.join(args)}", flush=True)
            subprocess.run(
                [sys.executable, str(ROOT / "recipes" / f"{recipe}.py"), *args, "--out", str(out)],
                check=True,
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
            )
            for figure, name in zip(figures.split(), names.split(), strict=True):
                found = out / figure
                if not found.exists():
                    found = next(out.rglob(Path(figure).name))
                shutil.copyfile(found, GALLERY / name)
    print(f"gallery written to {GALLERY}")


if __name__ == "__main__":
    main()
