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
`shift_spine_base` corrects the Kinect SpineBase's place relative to the hips, which sets the pelvis tilt;
`LumbarPrior` holds the lumbar near neutral, or under a raised leg at the lumbo-pelvic rhythm's flexion.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinescore.filter.hinges import chain_rows, hinge_cosine
from kinescore.filter.kernels import coordinate_update
from kinescore.filter.tuning import FilterTuning
from kinescore.model import BodyModel
from kinescore.sensors.mapping import MODEL_JOINT_CENTRES, N_JOINT_CENTRES

# A leg counts as standing while its raw hip-knee-ankle angle is within this of straight. The UI-PRMD
# Kinect reads standing knees at 4-44° (subject 2's sit-to-stand starts at 34-40°); chosen on subject 1
# (deep squat / sit-to-stand mean RMSD 17.5 / 20.2° at 45°, 19.1 / 21.2° at 60°). A planted foot's
# place follows its Kinect ankle over about CONTACT_FOLLOW_S while the leg stands.
CONTACT_STRAIGHT_RAD = math.radians(45.0)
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
        # observe_legs' inputs and scratch: None as NaN, the scalar state as floats, the rewritten centres.
        self._gate = np.nan if tuning.planted_knee_gate_m is None else float(tuning.planted_knee_gate_m)
        self._learning = np.nan if tuning.length_learning_s is None else float(tuning.length_learning_s)
        self._short_stand = np.nan if tuning.length_short_stand_s is None else float(tuning.length_short_stand_s)
        self._flags = np.zeros(2)
        self._monitored_anchored = np.ones(N_JOINT_CENTRES, dtype=np.bool_)
        self._centres = np.empty((N_JOINT_CENTRES, 3))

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

        With length_short_stand_s, a first stand shorter than length_learning_s but at least that long
        holds the lengths as it ends (the legs bend), rather than none at all.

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

        One compiled call (`observe_legs`) on this object's arrays; the returned centres are a copy
        only when an ankle was put at its foot's place.
        """
        flags = self._flags
        flags[STANDING_SINCE] = np.nan if self.standing_since is None else self.standing_since
        flags[SETTLED] = self.lengths_settled
        n_used, settle, anchored = observe_legs(
            t,
            t_previous,
            centres,
            usable,
            inferred,
            n_used,
            self.legs,
            self.planted,
            self.anchors,
            self.shanks,
            self._gate,
            self._learning,
            self._short_stand,
            flags,
            self.contact_now,
            self._monitored_anchored,
            self._centres,
        )
        since = float(flags[STANDING_SINCE])  # (NaN: not standing; a float's test, not numpy's ufunc on a scalar)
        self.standing_since = None if since != since else since
        self.lengths_settled = bool(flags[SETTLED])
        if not anchored:
            self.monitored = self.monitored_all
            return centres, n_used, settle
        # Fresh arrays for what the caller keeps (the measured centres, the monitored joints).
        self.monitored = self._monitored_anchored.copy()
        return self._centres.copy(), n_used, settle


# Slots of LegPriors._flags, the scalar state `observe_legs` reads and writes.
STANDING_SINCE, SETTLED = 0, 1


@njit(cache=True)
def observe_legs(
    t: float,
    t_previous: float,
    centres: np.ndarray,
    usable: np.ndarray,
    inferred: np.ndarray,
    n_used: int,
    legs: np.ndarray,
    planted: np.ndarray,
    anchors: np.ndarray,
    shanks: np.ndarray,
    knee_gate_m: float,
    length_learning_s: float,
    short_stand_s: float,
    flags: np.ndarray,
    contact_now: np.ndarray,
    monitored: np.ndarray,
    out_centres: np.ndarray,
) -> tuple[int, bool, bool]:
    """`LegPriors.observe` compiled, on its arrays in place: (n_used, settle, whether an ankle was put at
    its foot's place; then `out_centres` holds the measurement and `monitored` the monitored centres).
    `flags` = [standing since (NaN: not standing), lengths settled (0/1)]; `knee_gate_m`,
    `length_learning_s`: NaN for none. `usable`, `inferred` change in place as the docstring of
    `observe` says."""
    n_legs = legs.shape[0]
    straight = np.zeros(n_legs, dtype=np.bool_)
    for leg in range(n_legs):
        tracked = True
        for j in range(3):
            c = legs[leg, j]
            tracked = tracked and usable[c] and not inferred[c]
        straight[leg] = (
            tracked
            and math.pi - math.acos(hinge_cosine(centres, legs[leg, 0], legs[leg, 1], legs[leg, 2]))
            <= CONTACT_STRAIGHT_RAD
        )
    settle = False
    if straight.all():
        if np.isnan(flags[STANDING_SINCE]):
            flags[STANDING_SINCE] = t
        if flags[SETTLED] == 0.0 and not np.isnan(length_learning_s) and t - flags[STANDING_SINCE] >= length_learning_s:
            flags[SETTLED] = 1.0
            settle = True
    else:
        # A first stand too short to learn in (length_learning_s) but of at least short_stand_s: the lengths
        # learnt over it are held as the legs bend, rather than none at all.
        if (
            flags[SETTLED] == 0.0
            and not np.isnan(flags[STANDING_SINCE])
            and t_previous - flags[STANDING_SINCE] >= short_stand_s  # False when short_stand_s is NaN
        ):
            flags[SETTLED] = 1.0
            settle = True
        flags[STANDING_SINCE] = np.nan
    for c in range(contact_now.size):
        contact_now[c] = False
    if not planted.any():
        return n_used, settle, False
    weight = min(1.0, (t - t_previous) / CONTACT_FOLLOW_S)
    gated = not np.isnan(knee_gate_m)
    grounded = np.zeros(n_legs, dtype=np.bool_)
    for leg in range(n_legs):  # not above its place (a first place taken mid-step is high); NaN: not grounded
        grounded[leg] = centres[legs[leg, 2], 1] - anchors[leg, 1] <= CONTACT_LIFT_M
    step = np.empty(3)
    for leg in range(n_legs):
        if not (straight[leg] and planted[leg]):
            continue
        ankle, knee = legs[leg, 2], legs[leg, 1]
        shank = np.nan
        if gated:
            for a in range(3):
                step[a] = centres[ankle, a] - centres[knee, a]
            shank = np.sqrt(np.dot(step, step))  # as np.linalg.norm of the 3-vector (BLAS ddot)
        if not np.isfinite(anchors[leg, 0]):
            for a in range(3):
                anchors[leg, a] = centres[ankle, a]
            shanks[leg] = shank
        elif grounded[leg]:  # the foot may land at a new place, at the same height or lower
            for a in range(3):
                anchors[leg, a] += weight * (centres[ankle, a] - anchors[leg, a])
            shanks[leg] += weight * (shank - shanks[leg])
    # A foot's place constrains its leg only with its hip in view: with the body gone (a tracking gap,
    # the person left) the places alone are no measurement of the person, and the frame is a prediction.
    anchored = np.zeros(n_legs, dtype=np.bool_)
    for leg in range(n_legs):
        anchored[leg] = (
            planted[leg]
            and np.isfinite(anchors[leg, 0])
            and flags[SETTLED] != 0.0
            and (not straight[leg] or not grounded[leg])
            and usable[legs[leg, 0]]
        )
    if not anchored.any():
        return n_used, settle, False
    # The knee of an anchored leg does not restart the filter through the one-joint rules: the hip,
    # the anchor and the held lengths fix it, and the Kinect knee of a folded leg is 20-50 cm off.
    for c in range(monitored.size):
        monitored[c] = True
    for leg in range(n_legs):
        if anchored[leg]:
            contact_now[legs[leg, 2]] = True
            monitored[legs[leg, 1]] = False
    if gated:
        n_used -= leave_out_unreachable_knees(centres, usable, anchored, legs, anchors, shanks, knee_gate_m)
    out_centres[:] = centres
    for leg in range(n_legs):
        if anchored[leg]:
            ankle = legs[leg, 2]
            if not usable[ankle]:
                n_used += 1
            for a in range(3):
                out_centres[ankle, a] = anchors[leg, a]
            usable[ankle] = True
            inferred[ankle] = False
    return n_used, settle, True


@njit(cache=True)
def leave_out_unreachable_knees(
    centres: np.ndarray,
    usable: np.ndarray,
    anchored: np.ndarray,
    legs: np.ndarray,
    anchors: np.ndarray,
    shanks: np.ndarray,
    knee_gate_m: float,
) -> int:
    """Marks unusable the Kinect knee of each anchored leg that its standing shank cannot reach from the
    foot's place (off that sphere by more than knee_gate_m); how many it left out.

    Seated facing the camera, the UI-PRMD Kinect folds both legs up onto the trunk (knees 35-40 cm above
    the hips, ankles at hip height, all "tracked"): such a knee is 1.1-1.2 m from the foot on the floor,
    and followed it pulls the thigh up by 30° and more. The hip, the foot's place and the held lengths
    fix the knee's flexion without it; its side-to-side place is kept from the frames before."""
    left_out = 0
    for leg in range(legs.shape[0]):
        knee = legs[leg, 1]
        if not (anchored[leg] and usable[knee]):
            continue
        d0, d1, d2 = (
            centres[knee, 0] - anchors[leg, 0],
            centres[knee, 1] - anchors[leg, 1],
            centres[knee, 2] - anchors[leg, 2],
        )
        reach = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)  # as np.linalg.norm(axis=1): summed in order
        if abs(reach - shanks[leg]) > knee_gate_m:
            usable[knee] = False
            left_out += 1
    return left_out


SPINE_BASE, HIP_RIGHT, HIP_LEFT = (MODEL_JOINT_CENTRES.index(n) for n in ("SpineBase", "HipRight", "HipLeft"))


def hip_line(centres: np.ndarray) -> tuple[float, float, float] | None:
    """The hip line's horizontal components (HipRight − HipLeft along the model's X and Z) and their length,
    the body frame's right direction (forward = up × right); None when it is too short to give one. Scalar
    arithmetic: it runs every frame, and numpy's per-call overhead on 3-vectors was ~20x this."""
    right_x = float(centres[HIP_RIGHT, 0] - centres[HIP_LEFT, 0])
    right_z = float(centres[HIP_RIGHT, 2] - centres[HIP_LEFT, 2])
    width = math.hypot(right_x, right_z)
    return None if width < 1e-6 else (right_x, right_z, width)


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
    line = hip_line(centres)
    if line is None:
        return centres
    right_x, right_z, width = line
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
    (in squats and sit-to-stand the reference lumbar moves by an SD of 7-14°).

    With `lumbar_rhythm` the value held is not neutral under a raised leg: a straight leg raised in front pulls the
    pelvis back (the hamstrings; the lumbo-pelvic rhythm, Bohannon, Gajdosik & LeVeau 1985, "Relationship of pelvic
    and thigh motions during unilateral and bilateral hip flexion", Phys Ther 65:1501), and the lumbar flexes as
    much while the trunk stays upright. UI-PRMD s01's Vicon reference (its own Vicon/Angles agree: the standing hip
    at -14..-18° at the top) has the lumbar at 0.23° of flexion per degree between the thighs, residual RMS 2.0°;
    the Kinect's hips do not show the tilt (docs/filter.md, "The raised leg tilts the pelvis back")."""

    def __init__(self, kin: BodyModel, tuning: FilterTuning) -> None:
        if tuning.lumbar_prior_sd_deg is None:
            raise ValueError("LumbarPrior needs tuning.lumbar_prior_sd_deg (None turns the prior off)")
        try:
            self.lumbar = kin.index("lumbar_extension")
        except KeyError as error:
            raise ValueError(f"lumbar_prior_sd_deg needs a model with lumbar_extension: {error}") from None
        self.variance = float(np.radians(tuning.lumbar_prior_sd_deg) ** 2)
        self.rhythm = 0.0 if tuning.lumbar_rhythm is None else float(tuning.lumbar_rhythm)
        self.hips = (kin.index("hip_flexion_r"), kin.index("hip_flexion_l")) if self.rhythm else (0, 0)

    def update(self, x: np.ndarray, p: np.ndarray) -> None:
        """In place on the posterior (x, P): H = the lumbar extension's unit row, measured 0, or with the
        lumbo-pelvic rhythm (FilterTuning.lumbar_rhythm) at -rhythm × |hip_flexion_r - hip_flexion_l| of the
        posterior. The hips' difference is the two thighs' angle in the pelvis's sagittal plane, which the
        pelvis's own tilt does not change, so the target does not chase the tilt it moves."""
        target = 0.0
        if self.rhythm:
            right, left = self.hips
            target = -self.rhythm * abs(float(x[right] - x[left]))
        coordinate_update(x, p, self.lumbar, target, self.variance)
