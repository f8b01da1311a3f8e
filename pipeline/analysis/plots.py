"""Figures more than one recipe draws: metric-against-hyperparameter panels and curves with a band."""

from __future__ import annotations

import matplotlib.pyplot as plt
import torch


def scatter_panels(rows: list[dict], key: str, metrics: tuple[str, ...], columns: int = 5):
    """One scatter panel per metric of ``rows`` against ``rows[i][key]``; returns the figure."""
    n_rows = -(-len(metrics) // columns)
    fig, axes = plt.subplots(n_rows, columns, figsize=(3.6 * columns, 3 * n_rows), squeeze=False)
    for ax, m in zip(axes.flatten(), metrics, strict=False):
        ax.scatter([r[key] for r in rows], [r[m] for r in rows], s=12)
        ax.set(xlabel=key, title=m)
    return fig


def band_plot(
    curves: list[tuple[list, list]], *, xlabel: str, ylabel: str, title: str = "", ax=None, label: str | None = None
):
    """The mean of several ``(x, y)`` curves (cut to the shortest) with their min-max band; returns the figure."""
    fig, ax = plt.subplots(figsize=(7, 4)) if ax is None else (ax.figure, ax)
    n = min(len(c[0]) for c in curves)
    x = torch.tensor(curves[0][0][:n], dtype=torch.float64)
    y = torch.tensor([c[1][:n] for c in curves], dtype=torch.float64)
    ax.plot(x, y.mean(0), label=label or f"mean over {len(curves)} seeds")
    ax.fill_between(x, y.min(0).values, y.max(0).values, alpha=0.3, label="min-max over seeds")
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.legend()
    return fig


def learning_curve(record, title: str):
    """A training record's episode returns and greedy evaluations against frames, with its reward threshold; returns
    the figure (``record``: a :class:`~pipeline.algos.record.TrainingRecord`)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    if record.episode_frames:
        ax.plot(record.episode_frames, record.episode_returns, ".", ms=2, alpha=0.3, label="training episodes")
    if record.evals:
        ax.plot([e["frames"] for e in record.evals], [e["mean"] for e in record.evals], "o-", label="greedy evaluation")
    if record.threshold is not None:
        ax.axhline(record.threshold, color="gray", ls=":", label="reward threshold")
    ax.set(xlabel="frames", ylabel="return", title=title)
    ax.legend()
    return fig
