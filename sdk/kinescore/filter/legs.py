"""The physical priors of the legs: segment lengths held once learnt, planted feet, the Kinect's knee bend.

A person's segment lengths do not change during a session, and in most exercises the feet stay on the
floor; the Kinect, though, is worst exactly where a squat folds the legs (its ankles rise, its knees
wander 20-50 cm). While both legs stand straight the filter learns the lengths; after
`length_learning_s` of that it holds them (ConstrainedEKF collapses their covariance), and from then
on the ankle of a planted leg that the Kinect cannot be believed for is measured at its foot's place
(docs/filter.md, "Real Kinect legs"), and its Kinect knee left out if the leg's shank cannot reach it from
there (seated, the Kinect folds the legs up onto the trunk: docs/filter.md, "Real Kinect legs, round 3").
`LegPriors` keeps that state for one filter and rewrites each frame's measurement accordingly (the knees'
bend, measured as the raw hip-knee-ankle angle, is filter.hinges.knee_angles).
`shift_spine_base` corrects the Kinect SpineBase's place relative to the hips, which sets the pelvis tilt.
"""

from __future__ import annotations

import math

import numpy as np

from kinescore.filter.hinges import chain_rows, raw_hinge_angles
from kinescore.filter.kernels import coordinate_update
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, N_JOINT_CENTRES

# A leg counts as standing while its raw hip-knee-ankle angle is within this of straight. The UI-PRMD
# Kinect reads standing knees at 4-44° (subject 2's sit-to-stand starts at 34-40°); chosen on subject 1
# (deep squat / sit-to-stand mean RMSD 17.5 / 20.2° at 45°, 19.1 / 21.2° at 60°). A planted foot's
# place follows its Kinect ankle over about CONTACT_FOLLOW_S while the leg stands.
CONTACT_STRAIGHT_RAD = np.radians(45.0)
# A Kinect ankle more than this above its foot's place is not believed for a planted foot (at the end of
# a UI-PRMD squat the Kinect ankles are still 10-20 cm up while the raw knees read 30-44°).
CONTACT_LIFT_M = 0.1
CONTACT_FOLLOW_S = 0.2
LEG_SIDES = ("Right", "Left")


def leg_rows() -> np.ndarray:
    """(2, 3) the (hip, knee, ankle) joint-centre rows of the right and the left leg."""
    return chain_rows(("Hip", "Knee", "Ankle"))


class LegPriors:
    """One filter's learnt-lengths and foot-contact state (FilterTuning.length_learning_s, foot_contact)."""

    def __init__(self, tuning: FilterTuning) -> None:
        self.length_learning_s = tuning.length_learning_s
        # Lengths learnt since the last full start, then held; feet anchored then.
        self.lengths_settled = False
        # (hip, knee, ankle) rows of both legs; which of them are planted, and where those feet stand
        # (NaN until seen standing); since when both legs have been straight without a break.
        self.legs = leg_rows()
        self.planted = np.array([side.lower() in tuning.foot_contact for side in LEG_SIDES])
        self.anchors = np.full((len(LEG_SIDES), 3), np.nan)
        # Each planted leg's Kinect knee-ankle distance while it stands (NaN until seen), and how far a Kinect
        # knee may be from the sphere of that radius around the foot's place (None: no test).
        self.shanks = np.full(len(LEG_SIDES), np.nan)
        self.knee_gate_m = tuning.planted_knee_gate_m
        self.standing_since: float | None = None
        # Joint centres whose own innovation may restart the filter (kernels.update), and the ankles
        # measured at their foot's place in this frame (R = contact_sd_m² there).
        self.monitored_all = np.ones(N_JOINT_CENTRES, dtype=np.bool_)
        self.monitored = self.monitored_all
        self.contact_now = np.zeros(N_JOINT_CENTRES, dtype=np.bool_)

    def forget(self) -> None:
        """A full start (maybe another person): lengths to learn again, no foot placed."""
        self.lengths_settled = False
        self.anchors[:] = np.nan
        self.shanks[:] = np.nan
        self.standing_since = None
        self.contact_now[:] = False
        self.monitored = self.monitored_all

    def observe(
        self,
        t: float,
        t_previous: float,
        centres: np.ndarray,
        usable: np.ndarray,
        inferred: np.ndarray,
        n_used: int,
    ) -> tuple[np.ndarray, int, bool]:
        """This frame's measurement with the priors applied: (centres, n_used, whether to hold the
        lengths from now on); `usable` and `inferred` are updated in place.

        A leg is standing while its raw hip-knee-ankle angle is within CONTACT_STRAIGHT_RAD of straight
        (all three centres tracked). Once both legs have stood for length_learning_s without a break,
        the lengths are held: a person walking in, or starting mid-squat, does not fix lengths learnt
        from a bent leg. A planted foot's place follows its Kinect ankle while that leg is straight and
        that ankle is within CONTACT_LIFT_M of its height (an average over ~CONTACT_FOLLOW_S: the person
        may shuffle between repetitions) and stays put otherwise; once the lengths are held, the ankle
        of a planted leg that is bent, or whose Kinect ankle is raised or missing, is measured at that
        place, with contact_sd_m, instead of where the Kinect puts it (the Kinect ankle of a folded leg
        is where it is worst). A straight leg is measured as it comes: near full extension the knee
        angle that the hip, the ankle and the lengths give is ill-conditioned (a length 2 cm long reads
        a standing knee 30° bent), and there the Kinect knee is good.
        """
        legs = self.legs
        ankle = centres[legs[:, 2]]
        tracked = usable[legs].all(axis=1) & ~inferred[legs].any(axis=1)
        with np.errstate(invalid="ignore"):
            straight = tracked & (raw_hinge_angles(centres, legs) <= CONTACT_STRAIGHT_RAD)  # NaN compares False
        settle = False
        if straight.all():
            since = t if self.standing_since is None else self.standing_since
            self.standing_since = since
            learning = self.length_learning_s
            if not self.lengths_settled and learning is not None and t - since >= learning:
                self.lengths_settled = settle = True
        else:
            self.standing_since = None
        if not self.planted.any():
            return centres, n_used, settle
        weight = min(1.0, (t - t_previous) / CONTACT_FOLLOW_S)
        # Height of each Kinect ankle above its foot's place (NaN where either is unknown).
        lift = ankle[:, 1] - self.anchors[:, 1]
        with np.errstate(invalid="ignore"):
            grounded = lift <= CONTACT_LIFT_M  # not above the place (a first place taken mid-step is high)
        raised = ~grounded  # above the place, or no Kinect ankle at all
        gated = self.knee_gate_m is not None
        for leg in np.flatnonzero(straight & self.planted):
            shank = float(np.linalg.norm(ankle[leg] - centres[legs[leg, 1]])) if gated else np.nan
            if not np.isfinite(self.anchors[leg, 0]):
                self.anchors[leg] = ankle[leg]
                self.shanks[leg] = shank
            elif grounded[leg]:  # the foot may land at a new place, at the same height or lower
                self.anchors[leg] += weight * (ankle[leg] - self.anchors[leg])
                self.shanks[leg] += weight * (shank - self.shanks[leg])
        known = np.isfinite(self.anchors[:, 0])
        # A foot's place constrains its leg only with its hip in view: with the body gone (a tracking gap,
        # the person left) the places alone are no measurement of the person, and the frame is a prediction.
        hip_seen = usable[legs[:, 0]]
        anchored = self.planted & known & self.lengths_settled & (~straight | raised) & hip_seen
        self.contact_now[:] = False
        self.monitored = self.monitored_all
        if not anchored.any():
            return centres, n_used, settle
        rows = legs[anchored, 2]
        self.contact_now[rows] = True
        # The knee of an anchored leg does not restart the filter through the one-joint rules: the hip,
        # the anchor and the held lengths fix it, and the Kinect knee of a folded leg is 20-50 cm off.
        self.monitored = self.monitored_all.copy()
        self.monitored[legs[anchored, 1]] = False
        if gated:
            n_used -= self._leave_out_unreachable_knees(centres, usable, anchored)
        centres = centres.copy()
        n_used += int((~usable[rows]).sum())
        centres[rows] = self.anchors[anchored]
        usable[rows] = True
        inferred[rows] = False
        return centres, n_used, settle

    def _leave_out_unreachable_knees(self, centres: np.ndarray, usable: np.ndarray, anchored: np.ndarray) -> int:
        """Marks unusable the Kinect knee of each anchored leg that its standing shank cannot reach from the
        foot's place (off that sphere by more than knee_gate_m); how many it left out.

        Seated facing the camera, the UI-PRMD Kinect folds both legs up onto the trunk (knees 35-40 cm above
        the hips, ankles at hip height, all "tracked"): such a knee is 1.1-1.2 m from the foot on the floor,
        and followed it pulls the thigh up by 30° and more. The hip, the foot's place and the held lengths
        fix the knee's flexion without it; its side-to-side place is kept from the frames before."""
        knees = self.legs[:, 1]
        reach = np.linalg.norm(centres[knees] - self.anchors, axis=1)
        with np.errstate(invalid="ignore"):
            unreachable = anchored & usable[knees] & (np.abs(reach - self.shanks) > self.knee_gate_m)
        usable[knees[unreachable]] = False
        return int(unreachable.sum())


SPINE_BASE, HIP_RIGHT, HIP_LEFT = (MODEL_JOINT_CENTRES.index(n) for n in ("SpineBase", "HipRight", "HipLeft"))


def shift_spine_base(centres: np.ndarray, usable: np.ndarray, shift_m: tuple[float, float]) -> np.ndarray:
    """`centres` with the SpineBase moved by (forward, up) `shift_m` in the body frame: forward is the
    horizontal normal of the hip line (the model frame's X when the hips face the camera), up the model's Y.

    The pelvis tilt is seen only through the hips' place relative to the SpineBase (4 cm forward): on the
    UI-PRMD Kinect, standing, the hip midpoint is 1.1 cm less forward and 0.6 cm higher relative to the
    SpineBase than on the Vicon (s01, 60 files), ~15° of pelvis tilt that the lumbar took up one for one
    (docs/filter.md, "Real Kinect legs, round 2"). Unchanged if a hip or the SpineBase is not usable.
    """
    if not (usable[SPINE_BASE] and usable[HIP_RIGHT] and usable[HIP_LEFT]):
        return centres
    # Scalar arithmetic: it runs every frame, and numpy's per-call overhead on 3-vectors was ~20x this.
    right_x = float(centres[HIP_RIGHT, 0] - centres[HIP_LEFT, 0])
    right_z = float(centres[HIP_RIGHT, 2] - centres[HIP_LEFT, 2])
    width = math.hypot(right_x, right_z)
    if width < 1e-6:
        return centres
    forward = shift_m[0] / width  # forward = UP x right, normalised
    shifted = centres.copy()
    shifted[SPINE_BASE, 0] += forward * right_z
    shifted[SPINE_BASE, 1] += shift_m[1]
    shifted[SPINE_BASE, 2] -= forward * right_x
    return shifted


class LumbarPrior:
    """The neutral-lumbar prior (FilterTuning.lumbar_prior_sd_deg): each update also measures lumbar_extension = 0
    with that SD, a scalar Kalman update (a soft constraint as a pseudo-measurement, as filter.hinges).

    The pelvis tilt is seen only through the Kinect hips' place relative to its SpineBase, a 4 cm lever that the
    Kinect gets wrong by a centimetre or two (13-35° of tilt, docs/filter.md), while the trunk's inclination is
    tracked within 2-7°. Held near neutral, the lumbar leaves the trunk's lean to the pelvis and so to hip flexion
    (in squats and sit-to-stand the reference lumbar moves by an SD of 7-14°)."""

    def __init__(self, kin: BodyModel, tuning: FilterTuning) -> None:
        if tuning.lumbar_prior_sd_deg is None:
            raise ValueError("LumbarPrior needs tuning.lumbar_prior_sd_deg (None turns the prior off)")
        try:
            self.lumbar = kin.index("lumbar_extension")
        except KeyError as error:
            raise ValueError(f"lumbar_prior_sd_deg needs a model with lumbar_extension: {error}") from None
        self.variance = float(np.radians(tuning.lumbar_prior_sd_deg) ** 2)

    def update(self, x: np.ndarray, p: np.ndarray) -> None:
        """In place on the posterior (x, P): H = the lumbar extension's unit row, measured 0."""
        coordinate_update(x, p, self.lumbar, 0.0, self.variance)
