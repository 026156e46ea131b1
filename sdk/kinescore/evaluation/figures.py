"""PNG figures of the evaluation (matplotlib, Agg): angles vs reference (paper Fig. 4), segment lengths
over time (Fig. 5), SPM paired t-tests of the absolute errors (Fig. 6)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from kinescore.exercise.derived import ALL_DERIVED  # noqa: E402
from kinescore.model import BodyModel  # noqa: E402
from kinescore.reference.angles import derived_series  # noqa: E402
from kinescore.tuning.datasets import PairedTrial  # noqa: E402


def _angle(params: np.ndarray, model: BodyModel, name: str) -> np.ndarray:
    if name in ALL_DERIVED:
        return derived_series(params, model.coordinate_names, name, ALL_DERIVED)
    return params[:, model.index(name)]


def _save(fig: plt.Figure, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def angles_figure(
    path: Path,
    trial: PairedTrial,
    estimates: dict[str, list[np.ndarray]],
    kinect_own: dict[str, np.ndarray],
    model: BodyModel,
    joints: Sequence[str],
) -> None:
    """Fig. 4: each joint of interest over one repetition: reference, CEKF optimal and classical, Kinect's own."""
    cols = min(3, len(joints))
    rows = int(np.ceil(len(joints) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    t = trial.times - trial.times[0]
    for ax, joint in zip(axes.flat, joints, strict=False):
        ax.plot(t, np.degrees(trial.reference_angle(joint)), "k", lw=2, label="reference (Vicon + MKO)")
        ax.plot(t, np.degrees(_angle(estimates["optimal"][0], model, joint)), "tab:blue", label="CEKF optimal")
        ax.plot(
            t, np.degrees(_angle(estimates["classical"][0], model, joint)), "tab:green", ls="--", label="CEKF classical"
        )
        if joint in kinect_own:
            ax.plot(t, np.degrees(kinect_own[joint]), "tab:orange", ls=":", label="Kinect's own")
        ax.set_title(joint, fontsize=9)
        ax.set_xlabel("s")
        ax.set_ylabel("deg")
    for ax in list(axes.flat)[len(joints) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{trial.name}: joint angles against the reference", fontsize=10)
    _save(fig, path)


def lengths_figure(path: Path, trial: PairedTrial, estimate: np.ndarray, model: BodyModel) -> None:
    """Fig. 5: the CEKF's segment lengths over one repetition, the reference's constant lengths dashed."""
    fig, ax = plt.subplots(figsize=(7, 4))
    t = trial.times - trial.times[0]
    colours = plt.cm.tab20(np.linspace(0, 1, model.n_lengths))
    for k, name in enumerate(model.length_names):
        ax.plot(t, estimate[:, model.n_coords + k], color=colours[k], label=name)
        ax.axhline(trial.reference.lengths[k], color=colours[k], ls="--", lw=0.8)
    ax.set_xlabel("s")
    ax.set_ylabel("m")
    ax.legend(fontsize=6, ncol=3)
    ax.set_title(f"{trial.name}: CEKF segment lengths (solid) and reference lengths (dashed)", fontsize=9)
    _save(fig, path)


def spm_figure(path: Path, curves: dict[str, tuple[np.ndarray, np.ndarray, Any]]) -> None:
    """Fig. 6: per joint, mean ± SD of |error| (optimal, classical) over the cycle, and SPM{t} with t*."""
    fig, axes = plt.subplots(2, len(curves), figsize=(3.6 * len(curves), 5.5), squeeze=False)
    x = np.linspace(0, 100, 101)
    for k, (joint, (a, b, inference)) in enumerate(curves.items()):
        top, bottom = axes[0, k], axes[1, k]
        for data, colour, label in ((a, "tab:green", "optimal"), (b, "tab:blue", "classical")):
            mean, sd = data.mean(axis=0), data.std(axis=0, ddof=1)
            top.plot(x, mean, color=colour, label=label)
            top.fill_between(x, mean - sd, mean + sd, color=colour, alpha=0.25)
        top.set_title(f"|error| {joint}", fontsize=9)
        top.set_ylabel("deg")
        z, zstar = np.asarray(inference.z), float(inference.zstar)
        bottom.plot(x, z, "k", lw=2)
        bottom.axhline(zstar, color="r", ls="--")
        bottom.axhline(-zstar, color="r", ls="--")
        bottom.fill_between(x, z, zstar, where=z > zstar, color="0.7")
        bottom.fill_between(x, z, -zstar, where=z < -zstar, color="0.7")
        bottom.set_xlabel("% of the repetition")
        bottom.set_ylabel("SPM{t}")
    axes[0, 0].legend(fontsize=7)
    _save(fig, path)
