"""The synth `kinect` preset's calibration, written from a fitted Kinect error model (kinescore.reference.kinect_error).

    python -m kinescore.reference.kinect_preset UI-PRMD-ROOT --subject 1 --out calibration.json [--json fit.json]

writes sdk/kinescore/synth/kinect_uiprmd_s01.json: per joint centre the tables kinescore.synth.kinect_model
applies (model frame, metres), and every kept repetition's offsets of all 15 centres together.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kinescore.reference.kinect_error import JointErrorModel, fit_error_model, load_trials

MIRROR = np.array([1.0, 1.0, -1.0])  # a right-side error seen on the left: Z (to the right) changes sign


def preset_calibration(model: dict[str, JointErrorModel], source: str) -> dict[str, object]:
    """The synth `kinect` preset's tables from a fitted model: per joint centre, model frame, metres.

    Left and right legs are averaged (Z mirrored): the fit of each side alone is noisy at the deep knots.
    Both arms take the right arm's fit (mirrored for the left): in UI-PRMD only the right arm is raised
    on its own (m07-m10); the left arm's elevation comes from the squats and lunges only, where its
    errors go with the legs'. Offsets use the robust SD (a few repetitions with gross failures inflate
    the plain one). The jitter is the still-frame residual; the residual's growth with the pose (SD per
    knot above the first knot's) is added to it in quadrature.
    """

    def joint_table(m: JointErrorModel, sign: np.ndarray) -> dict[str, np.ndarray]:
        extra = np.sqrt(np.maximum(m.noise_sd_by_knot_m**2 - m.noise_sd_by_knot_m[0] ** 2, 0.0))
        return {
            "bias_m": m.bias_m * sign,
            "offset_mean_m": m.offset_mean_m * sign,
            "offset_sd_m": m.offset_robust_sd_m,
            "jitter_sd_m": m.jitter_sd_m,
            "jitter_tau_s": np.array([float(np.mean(m.jitter_tau_s))]),
            "extra_sd_m": extra,
        }

    joints: dict[str, dict[str, Any]] = {}
    for joint, m in model.items():
        side = "Right" if joint.endswith("Right") else "Left" if joint.endswith("Left") else None
        if side is None:
            table = joint_table(m, np.ones(3))
        else:
            part = joint[: -len(side)]
            right = joint_table(model[f"{part}Right"], np.ones(3))
            if part in ("Shoulder", "Elbow", "Wrist"):
                table = right
            else:
                left = joint_table(model[f"{part}Left"], MIRROR)
                table = {key: 0.5 * (right[key] + left[key]) for key in right}
            if side == "Left":
                table = {key: (v * MIRROR if key in ("bias_m", "offset_mean_m") else v) for key, v in table.items()}
        joints[joint] = {
            "pose_variable": m.pose_variable,
            "knots_deg": m.knots_deg.tolist(),
            **{key: np.round(v, 4).tolist() for key, v in table.items()},
        }
        joints[joint]["jitter_tau_s"] = joints[joint]["jitter_tau_s"][0]
    return {
        "source": source,
        "frame": "model (X forward, Y up, Z right), metres",
        "joints": joints,
        "session_offsets_m": session_offsets(model),
    }


# A repetition whose constant is this many robust SDs from the median on any joint and axis is a gross
# failure of that repetition's alignment or tracking, not an offset a session would have.
GROSS_OFFSET_SDS = 5.0


def session_offsets(model: dict[str, JointErrorModel]) -> list[dict[str, list[float]]]:
    """Every repetition's constants of all 15 centres together: the offsets a scripted session draws as one.

    The constants of one repetition are strongly related across joints (a knee offset forward goes with
    its ankle's: the leg is where it is, more or less). Drawn independently per joint from their SDs,
    they made standing knees of 40-70° raw flexion in scripted sessions where UI-PRMD's first frames
    read 4-27° (medians per movement); drawing a whole real repetition keeps that relation. Repetitions
    missing a joint, or with a gross constant (GROSS_OFFSET_SDS), are left out.
    """
    joints = list(model)
    constants = np.stack([model[j].constants_m for j in joints], axis=1)  # (n_trials, n_joints, 3)
    median = np.nanmedian(constants, axis=0)
    robust = np.stack([model[j].offset_robust_sd_m for j in joints])
    with np.errstate(invalid="ignore"):
        gross = (np.abs(constants - median) > GROSS_OFFSET_SDS * np.maximum(robust, 1e-3)).any(axis=(1, 2))
    keep = np.isfinite(constants).all(axis=(1, 2)) & ~gross
    return [
        {joint: np.round(constants[k, i], 4).tolist() for i, joint in enumerate(joints)} for k in np.flatnonzero(keep)
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """python -m kinescore.reference.kinect_preset UI-PRMD-ROOT --subject 1 [--out calibration.json] [--json fit.json]"""
    import argparse
    import json

    parser = argparse.ArgumentParser(description="fit the Kinect error model on one UI-PRMD subject")
    parser.add_argument("root", type=Path)
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--out", type=Path, help="write the synth preset's calibration here")
    parser.add_argument("--json", type=Path, help="write the whole fit here")
    args = parser.parse_args(argv)
    trials = load_trials(args.root, args.subject)
    model = fit_error_model(trials)
    swapped = float(np.concatenate([t.swapped for t in trials]).mean())
    print(
        f"s{args.subject:02d}: {len(trials)} repetitions, {sum(t.errors.shape[0] for t in trials)} frames, swapped {swapped:.3f}"
    )
    if args.json:
        args.json.write_text(json.dumps({j: m.to_json() for j, m in model.items()}, indent=1))
    if args.out:
        source = f"UI-PRMD s{args.subject:02d}, {len(trials)} repetitions (m01-m10, correct and incorrect), kinescore.reference.kinect_error"
        args.out.write_text(json.dumps(preset_calibration(model, source), indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
