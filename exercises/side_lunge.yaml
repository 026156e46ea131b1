# UI-PRMD m04 (Vakanski et al. 2018): side lunge.
id: side_lunge
name: Side lunge
description: >-
  Stand facing the camera, feet together. Step out to one side and bend that knee, keeping the other
  leg straight, then push back to standing; then the other side (or all repetitions of one side first:
  each side is counted on its own). We watch how deep the lunging knee and hip bend, whether both sides
  do alike, and whether the trunk leans forward or sideways.
sides: alternating
joints_of_interest: [knee_angle_r, knee_angle_l, hip_flexion_r, hip_flexion_l, hip_adduction_r, hip_adduction_l]
target_rom:
  knee_angle_r: 80
  knee_angle_l: 80
  hip_flexion_r: 80
  hip_flexion_l: 80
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
    # The lunging knee bends more than the other (UI-PRMD s01-s02, Vicon: 80-115° against 25-50°): their
    # difference tells the side, and a squat (both knees alike) is not a lunge of either side.
    right: {coordinates: [knee_angle_r, -knee_angle_l], combine: sum, target_deg: 50}
    left: {coordinates: [knee_angle_l, -knee_angle_r], combine: sum, target_deg: 50}
  start: {fraction: 0.3}
  end: {fraction: 0.15}
  min_duration: 0.8
  refractory: 0.3
# Compensations against the person's own: after 3 counted repetitions a compensation is flagged when its
# excursion exceeds the median of theirs by threshold_deg (the filter reads a secondary joint of one
# person differently from another's). The threshold is 1.2 x the largest such excess over UI-PRMD s01's
# 7 other correct repetitions through the CEKF (HEAD 4f427e0), at least 4 deg (the noise floor).
compensation_own_reps: 3
compensations:
  - name: trunk_forward_lean
    description: the trunk bends forward
    coordinate: lumbar_extension
    direction: negative
    threshold_deg: 13.4
    penalty: 10
  # The trunk's sideways tilt in the room (pelvis list + lumbar bending), not the lumbar's bending alone:
  # in a lunge the pelvis lists and the lumbar bends back to keep the trunk upright (UI-PRMD's Vicon,
  # correct lunges s01/s02: thorax tilt ROM 5.3/9.3 deg, pelvis list against lumbar bending 11.4/14.0),
  # and the incorrect lunges tilt the thorax (s02's Vicon 13.6 deg). Through the CEKF s01's correct
  # repetitions go 4.6-9.7 deg beyond their own first 3, the incorrect 4.0-54 (7 of 9 beyond 11.6); on
  # the lumbar's bending alone 0.6 against -0.2-4.7 deg, the 4 deg floor catching 1 of 9.
  - name: trunk_side_lean
    description: the trunk leans to one side
    coordinate: trunk_side_tilt
    threshold_deg: 11.6
    penalty: 5
