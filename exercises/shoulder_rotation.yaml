# UI-PRMD m09 (Vakanski et al. 2018): standing shoulder internal-external rotation.
id: shoulder_rotation
name: Shoulder internal-external rotation
description: >-
  Stand facing the camera, one arm raised out to the side to shoulder height, elbow bent at a right
  angle with the forearm pointing up. Keeping the upper arm still, turn the forearm forward and down,
  then back up; then the other arm (or all repetitions of one arm first: each side is counted on its
  own). We watch how far the forearm turns, whether the upper arm stays at shoulder height, and whether
  the trunk leans.
sides: alternating
joints_of_interest: [forearm_elevation_r, forearm_elevation_l, arm_rot_r, arm_rot_l, shoulder_elevation_r,
  shoulder_elevation_l, elbow_flex_r, elbow_flex_l]
# The forearm's direction against the trunk (kinescore.exercise.derived): with the upper arm abducted 90°
# the humerus rotation is what turns it, and unlike arm_rot it has no Euler singularity there
# (UI-PRMD s01-s02, Vicon: forearm from ~155° (up) to ~85° (forward), 60-80° of motion).
target_rom:
  forearm_elevation_r: 70
  forearm_elevation_l: 70
tempo: 3.0
# Tempo against the person's own: after 3 counted repetitions the target is the median of their durations,
# within 15 %. Chosen on UI-PRMD s01 (the rule raised the correct-vs-incorrect score AUC of 9 of its 10
# movements; the two subjects' correct repetitions of one movement differ in pace up to 1.6x, and an
# incorrect version is often slower or faster than that person's correct one).
tempo_own_reps: 3
tempo_tolerance: 0.15
reps: 5                # per side
partial_fraction: 0.6
repetition:
  signals:
    # Turning the forearm forward and down lowers its elevation from the upright start.
    left: {coordinates: [-forearm_elevation_l], target_deg: 70}
    right: {coordinates: [-forearm_elevation_r], target_deg: 70}
  start: {fraction: 0.3}
  end: {fraction: 0.15}
  # 1 s, chosen on s01: between its m09 repetitions the forearm sags 25-33 deg from upright for 0.9 s and
  # back (Vicon too), reported as a partial at 0.8 s (3 of 5 continuous sessions not exact); its correct
  # rotations take 1.3-1.8 s.
  min_duration: 1.0
  refractory: 0.3
  rest_level_deg: -150  # forearm pointing up (the signal is minus its elevation)
  rest_tolerance_deg: 40
# Compensations against the person's own: after 3 counted repetitions a compensation is flagged when its
# excursion exceeds the median of theirs by threshold_deg (the filter reads a secondary joint of one
# person differently from another's). The threshold is 1.2 x the largest such excess over UI-PRMD s01's
# 7 other correct repetitions through the CEKF (HEAD a928327), at least 4 deg (the noise floor).
compensation_own_reps: 3
# The upper arm's drop is judged on the rotating arm (limb: moving) by its level: how far below the person's
# own usual lowest elevation it goes, not how far it falls from where this repetition started. On UI-PRMD's
# Vicon the level tells correct from incorrect (s01: lowest elevation >= 81.2 deg in every correct rotation,
# <= 79.7 in every incorrect one) where the fall from the start does not (s01's correct rotations fall
# 8-17 deg, its incorrect ones 1-6 mostly); s02's correct e08 starts 6-8 deg higher than the others and
# falls back to their usual level (Vicon -8.1, CEKF -12.8 from its start), which the fall flagged. Rule on
# the CEKF's level (H3, session 10, HEAD 4f427e0): s01's correct excess at most 2.9 -> 4 (the floor).
compensations:
  - name: upper_arm_drop_right
    description: the right upper arm drops below shoulder height
    coordinate: shoulder_elevation_r
    direction: negative
    threshold_deg: 4
    penalty: 5
    limb: moving
    measure: level
  - name: upper_arm_drop_left
    description: the left upper arm drops below shoulder height
    coordinate: shoulder_elevation_l
    direction: negative
    threshold_deg: 4
    penalty: 5
    limb: moving
    measure: level
  - name: trunk_side_lean
    description: the trunk leans to one side
    coordinate: lumbar_bending
    threshold_deg: 4
    penalty: 5
