"""Marker-based reference for UI-PRMD: Vicon markers -> model joint centres, Kinect/Vicon alignment, R from data,
and the check of the reference fit (three-point angles, UI-PRMD's own Vicon angles)."""

from kinescore.reference.align import Alignment, AlignmentError, align_repetitions, rigid_register, time_normalise
from kinescore.reference.frames import FacingError, facing_forward_lab, lab_to_model, trial_lab_to_model
from kinescore.reference.joint_centres import (
    JointCentreError,
    JointCentres,
    SubjectParameters,
    joint_centres,
    vicon_joint_centres_model,
)
from kinescore.reference.markers import (
    VICON_MARKERS,
    MarkerFileError,
    MarkerTrial,
    fill_gaps,
    read_vicon_markers,
)
from kinescore.reference.pairs import load_pair, trial_paths
from kinescore.reference.quality import ReferenceQuality, reference_quality
from kinescore.reference.r_from_data import ErrorDistribution, error_distribution, r_from_alignments
from kinescore.reference.three_point import three_point_angles
from kinescore.reference.vicon_angles import VICON_ANGLE_COLUMNS, read_vicon_angles

__all__ = [
    "VICON_ANGLE_COLUMNS",
    "VICON_MARKERS",
    "Alignment",
    "AlignmentError",
    "ErrorDistribution",
    "FacingError",
    "JointCentreError",
    "JointCentres",
    "MarkerFileError",
    "MarkerTrial",
    "ReferenceQuality",
    "SubjectParameters",
    "align_repetitions",
    "error_distribution",
    "facing_forward_lab",
    "fill_gaps",
    "joint_centres",
    "lab_to_model",
    "load_pair",
    "r_from_alignments",
    "read_vicon_angles",
    "read_vicon_markers",
    "reference_quality",
    "rigid_register",
    "three_point_angles",
    "time_normalise",
    "trial_lab_to_model",
    "trial_paths",
    "vicon_joint_centres_model",
]
