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
# (recipe, its arguments, the figure it writes, the gallery's name for it)
FIGURES = [
    ("a2c_cartpole", ["--no-progress"], "learning_curve.png", "a2c_learning_curve.png"),
    (
        "a2c_cartpole",
        ["--env-id", "Pendulum-v1", "--no-progress"],
        "learning_curve.png",
        "a2c_pendulum_learning_curve.png",
    ),
    ("policy_comparison", [], "return_distributions.png", "policy_return_distributions.png"),
    ("returns_discounting", [], "returns_by_gamma.png", "returns_by_gamma.png"),
    ("epsilon_decay", [], "returns_and_epsilon.png", "epsilon_decay.png"),
    ("sample_size", [], "power_curve.png", "power_curve.png"),
    ("qmaze_tabular", ["--sizes", "15"], "size15/greedy_path.png", "qmaze_greedy_path.png"),
    ("reinforce_linear", ["--seeds", "2", "--no-progress"], "episode_returns.png", "reinforce_episode_returns.png"),
    (
        "compare_algorithms",
        ["--seeds", "3", "--frames", "40000"],
        "sample_efficiency.png",
        "compare_sample_efficiency.png",
    ),
]


def main() -> None:
    GALLERY.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for recipe, args, figure, name in FIGURES:
            out = Path(tmp) / Path(name).stem
            print(f"+ python recipes/{recipe}.py {' '.join(args)}", flush=True)
            subprocess.run(
                [sys.executable, str(ROOT / "recipes" / f"{recipe}.py"), *args, "--out", str(out)],
                check=True,
                cwd=ROOT,
                stdout=subprocess.DEVNULL,
            )
            found = out / figure
            if not found.exists():
                found = next(out.rglob(Path(figure).name))
            shutil.copyfile(found, GALLERY / name)
    print(f"gallery written to {GALLERY}")


if __name__ == "__main__":
    main()
