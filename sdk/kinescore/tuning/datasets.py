"""Tuning trials from a data set: scripted sessions (truth as the reference), or UI-PRMD (Kinect vs Vicon).

UI-PRMD: every correct repetition of one subject and movement with Kinect and Vicon positions under a
data set root (kinescore.sensors.readers.uiprmd_layout knows where) is a trial: the Kinect recording
is what the filter sees, the reference is the whole-trial kinematic
optimisation of the same model on the Vicon markers (`kinescore.reference.angles`), moved onto the
Kinect clock with the offset and the Kinect time scale of `align_repetitions` (the Kinect frames are
re-timed onto the Vicon's time base: some UI-PRMD Kinect files hold far fewer frames than 30 Hz over
the repetition; kinect_t = vicon_t + offset; the scale bounded by the files' durations) and linearly interpolated at the Kinect frames; Kinect frames outside the Vicon repetition get NaN (they are left
out of the cost and the metrics). The same alignments give R from data (the paper's Fig. 3); both
use the marker-based centres with the model-consistent SpineBase (`reference.angles`).

The classical tuning (eq. 6-7, De Groote et al. 2008) is here too: σ² per coordinate from the
amplitude and cut-off frequency of the reference trajectories.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kinescore.exercise import Profile
from kinescore.exercise.derived import ALL_DERIVED
from kinescore.exercise.profile import MeasurementNoise, TuningProfile
from kinescore.filter import FilterTuning
from kinescore.filter.noise import frequency_content, sigma2_from_frequency
from kinescore.filter.tuning import GROUP_OF_COORDINATE, AxisValues, AxisVariances
from kinescore.model import BodyModel
from kinescore.reference import Alignment, align_repetitions, r_from_alignments
from kinescore.reference.angles import ReferenceAngles, derived_series, reference_angles, vicon_reference_centres
from kinescore.sensors import read_recording, recording_measurement
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES
from kinescore.sensors.readers.uiprmd_layout import check_root, parse_repetition, repetitions, uiprmd_movement
from kinescore.terminal import Track, no_progress
from kinescore.tuning.optimal import TuningTrial, angle_columns

# How much longer a UI-PRMD Kinect repetition may really have lasted than its frames at 30 Hz say
# (reference.align_repetitions): subject 1's shoulder movements hold 1.4-2.1x too few frames. Never
# shorter: a Kinect v2 delivers at most 30 frames a second (searched down to 0.7, the squats chose
# 0.90-0.98, fitting the folded Kinect legs rather than the clock, and read 3° worse).
KINECT_TIME_SCALES = (1.0, 2.5)
# ... and within this fraction of the files' duration ratio (Vicon duration / Kinect frames at 30 Hz),
# the ratio itself when the correlation has no peak inside (reference.align_repetitions): both files
# are cut from the same performance of one repetition, so the whole Kinect file should overlap the
# Vicon one. Unbounded, 4 of s01's 10 correct shoulder extensions (pooled correlation 0.5-0.75, the
# side-on subject's occluded left wrist jumping) took 2.0-2.5 where the durations say 1.16-1.24, the
# correlation rising all the way to the limit. The cut points do differ: where the correlation is
# unambiguous (r > 0.95, 20 files) its scale reaches 1.36 x the ratio (m07_s01_e01: 1.50 for 1.10,
# that Vicon file starting mid-rise), hence 0.4. Unbounded where the durations are refuted (at their
# ratio the files do not overlap as wholes: align.MAX_DURATION_OFFSET; all ten m09 s01 pairs).
KINECT_DURATION_TOLERANCE = 0.4


def align_kinect_to_vicon(
    kinect: np.ndarray, vicon: np.ndarray, kinect_rate_hz: float, vicon_rate_hz: float
) -> Alignment:
    """`align_repetitions` of one UI-PRMD pair with the Kinect time scale searched within its bounds."""
    return align_repetitions(
        kinect,
        vicon,
        kinect_rate_hz,
        vicon_rate_hz,
        time_scales=KINECT_TIME_SCALES,
        duration_tolerance=KINECT_DURATION_TOLERANCE,
    )


def tuned_joints(profile: Profile) -> tuple[str, ...]:
    """What the tuning minimises over: the exercise's joints of interest and its target joints (rotations)."""
    joints = list(profile.exercise.joints_of_interest) + [j for j in profile.exercise.target_rom]
    return tuple(dict.fromkeys(j for j in joints if not j.startswith("pelvis_t")))


def synthetic_trials(profile: Profile, seeds: tuple[int, ...] = (101, 102, 103), reps: int = 4) -> list[TuningTrial]:
    """Scripted sessions of the profile's exercise (paper-like Kinect noise), their truth as the reference."""
    from kinescore.synth import synthesize

    joints = tuned_joints(profile)
    trials = []
    for seed in seeds:
        result = synthesize(profile.id, reps=reps, seed=seed, noise="paper", variant=profile.tuning.model_variant)
        times, centres, states = recording_measurement(result.recording.frames)
        truth = result.truth
        reference = angle_columns(truth.coordinate_names, joints)(truth.params[:, : truth.n_coords])
        trials.append(TuningTrial(f"synth:{profile.id}:seed{seed}", times, centres, states, reference, joints))
    return trials


# ------------------------------------------------------------------------------------------- UI-PRMD


@dataclass(eq=False)
class PairedTrial:
    """One UI-PRMD repetition: the Kinect recording, the Vicon reference on the Kinect clock, the alignment.

    reference_params: (n_kinect, n_params) the reference's parameters at the Kinect frames (NaN outside
    the Vicon repetition); kinect_angles: the Kinect angles file next to the positions, if there is one;
    vicon_centres: the (n_vicon, 15, 3) model-frame centres the reference was fitted to (for its check,
    `kinescore.reference.quality`).
    """

    name: str
    times: np.ndarray
    centres: np.ndarray
    states: np.ndarray
    reference: ReferenceAngles
    reference_params: np.ndarray
    alignment: Alignment
    kinect_positions: Path
    kinect_angles: Path | None
    vicon_centres: np.ndarray | None = None

    def reference_angle(self, name: str) -> np.ndarray:
        """(n_kinect,) a coordinate or derived angle of the reference at the Kinect frames; NaN for an angle
        the reference's model variant does not have."""
        names = self.reference.coordinate_names
        if name in names:
            return self.reference_params[:, names.index(name)]
        if name in ALL_DERIVED and set(ALL_DERIVED[name][0]) <= set(names):
            return derived_series(self.reference_params, names, name, ALL_DERIVED)
        return np.full(self.times.size, np.nan)

    def tuning_trial(self, joints: Sequence[str]) -> TuningTrial:
        reference = np.column_stack([self.reference_angle(j) for j in joints])
        return TuningTrial(f"uiprmd:{self.name}", self.times, self.centres, self.states, reference, tuple(joints))


def uiprmd_repetitions(root: str | Path, movement: str, subject: int) -> list[str]:
    """Trial names (mMM_sSS_eEE) of the correct repetitions with both Kinect and Vicon positions under root."""
    return [r.name for r in repetitions(check_root(root), movement, subject)]


def load_paired_trial(root: str | Path, name: str, model: BodyModel) -> PairedTrial:
    """One repetition (e.g. "m01_s01_e01") as a PairedTrial."""
    repetition = parse_repetition(name)
    kinect_path = repetition.path(root, "Kinect", "positions")
    vicon_path = repetition.path(root, "Vicon", "positions")
    recording = read_recording(kinect_path, format="uiprmd")
    times, centres, states = recording_measurement(recording.frames)
    kinect_rate = float(recording.rate_hz or 30.0)
    vicon_centres, vicon_rate = vicon_reference_centres(str(vicon_path))
    reference = reference_angles(model, vicon_centres, vicon_rate)
    alignment = align_kinect_to_vicon(centres, vicon_centres, kinect_rate, vicon_rate)
    # The Kinect's frames on the Vicon's time base: the filter then steps with the real frame interval.
    times = times[0] + alignment.kinect_time_scale * (times - times[0])
    vicon_clock = (times - times[0]) - alignment.offset_s
    inside = (vicon_clock >= reference.times[0]) & (vicon_clock <= reference.times[-1])
    params = np.full((times.size, reference.params.shape[1]), np.nan)
    for col in range(reference.params.shape[1]):
        good = np.isfinite(reference.params[:, col])
        if good.sum() >= 2:
            params[inside, col] = np.interp(vicon_clock[inside], reference.times[good], reference.params[good, col])
    # The reference's shoulders on the anatomical Euler branch, as the filter reports them (a fit's
    # branch follows its own warm start; both branches are the same arm).
    params = model.anatomical_shoulders(params)
    angles_path = repetition.find(root, "Kinect", "angles")
    return PairedTrial(
        name, times, centres, states, reference, params, alignment, kinect_path, angles_path, vicon_centres
    )


def uiprmd_trials(
    root: str | Path, exercise_id: str, subject: int, model: BodyModel, track: Track = no_progress
) -> list[PairedTrial]:
    """All correct repetitions of one subject for the exercise's UI-PRMD movement (`track`: their reference fits)."""
    movement = uiprmd_movement(exercise_id)
    names = uiprmd_repetitions(root, movement, subject)
    if not names:
        raise FileNotFoundError(
            f"{root}: no {movement} repetitions of subject {subject} with Kinect and Vicon positions"
        )
    return [load_paired_trial(root, n, model) for n in track(names, f"reference fits, subject {subject}")]


def model_joints(joints: Sequence[str], model: BodyModel) -> tuple[str, ...]:
    """The joints of the model variant (coordinates, and derived angles of its coordinates): eq. 8's targets."""
    names = set(model.coordinate_names)
    return tuple(j for j in joints if j in names or (j in ALL_DERIVED and set(ALL_DERIVED[j][0]) <= names))


def measurement_noise_from_data(trials: Sequence[PairedTrial]) -> tuple[MeasurementNoise, dict[str, object]]:
    """R from data (Fig. 3) in the model frame (X forward, Y up, Z right of the subject), and the raw statistics.

    per_joint: each joint centre's variance of (registered Kinect - Vicon); variance: their mean over
    joints; bias: the per-axis mean over joints (near zero: the registration's translation takes it out).
    """
    distribution = r_from_alignments([t.alignment for t in trials])
    var, mean = distribution.per_axis_var_m2, distribution.per_axis_mean_m
    noise = MeasurementNoise(
        variance=AxisVariances(x=float(var[0]), y=float(var[1]), z=float(var[2])),
        per_joint={
            joint: (float(vx), float(vy), float(vz))
            for joint, (vx, vy, vz) in zip(MODEL_JOINT_CENTRES, distribution.per_joint_var_m2, strict=True)
        },
        bias=AxisValues(x=float(mean[0]), y=float(mean[1]), z=float(mean[2])),
    )
    return noise, distribution.as_dict()


def with_measurement_noise(tuning: TuningProfile, noise: MeasurementNoise) -> TuningProfile:
    return tuning.model_copy(update={"r": noise})


def classical_tuning(trials: Sequence[PairedTrial], base: FilterTuning, dt: float | None = None) -> FilterTuning:
    """Eq. 6-7: σ² of every coordinate from its reference trajectories (FFT amplitude and 99 % power cut-off).

    A and ω_max come from the reference at its own rate (the Vicon's 100 Hz: a 2 s repetition at the
    Kinect's 30 Hz has too few samples for a cut-off); Δt in eq. 7 is the filter's step (the Kinect
    frame interval, median over trials, unless given). Per coordinate: the median over trials.
    """
    if not trials:
        raise ValueError("classical tuning needs at least one trial")
    dt = dt or float(np.median([np.median(np.diff(t.times)) for t in trials]))
    names = trials[0].reference.coordinate_names
    per_coordinate: dict[str, float] = {}
    for col, name in enumerate(names):
        if name not in GROUP_OF_COORDINATE:
            continue
        values = []
        for trial in trials:
            series = trial.reference.params[:, col]
            series = series[np.isfinite(series)]
            if series.size >= 8:
                amplitude, omega = frequency_content(series, float(np.diff(trial.reference.times[:2])[0]))
                values.append(sigma2_from_frequency(amplitude, omega, dt))
        if values:
            per_coordinate[name] = max(float(np.median(values)), 1e-12)
    return base.model_copy(update={"sigma2_per_coordinate": per_coordinate})
