# UI-PRMD m10 (Vakanski et al. 2018): standing shoulder scaption (raise in the scapular plane).
id: shoulder_scaption
name: Shoulder scaption
description: >-
  Stand facing the camera, arms along the body, thumbs up. Raise one arm in front of you and slightly out
  to the side (about 30° from straight ahead, the plane of the shoulder blade) up to shoulder height, then
  lower it; then the other arm (or all repetitions of one arm first: each side is counted on its own). We
  watch how high the arm rises, and whether the trunk leans, the back arches or the elbow bends.
sides: alternating
joints_of_interest: [shoulder_elevation_r, shoulder_elevation_l, arm_flex_r, arm_flex_l, arm_add_r, arm_add_l,
  elbow_flex_r, elbow_flex_l]
target_rom:
  shoulder_elevation_r: 90
  shoulder_elevation_l: 90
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
    left: {coordinates: [shoulder_elevation_l]}
    right: {coordinates: [shoulder_elevation_r]}
  start: {fraction: 0.25}
  end: {fraction: 0.15}
  min_duration: 0.8
  refractory: 0.3
  rest_level_deg: 15    # hanging arms, as shoulder_abduction
# Compensations against the person's own: after 3 counted repetitions a compensation is flagged when its
# excursion exceeds the median of theirs by threshold_deg (the filter reads a secondary joint of one
# person differently from another's). The threshold is 1.2 x the largest such excess over UI-PRMD s01's
# 7 other correct repetitions through the CEKF (HEAD a928327), at least 4 deg (the noise floor).
compensation_own_reps: 3
compensations:
  - name: trunk_side_lean
    description: the trunk leans to one side
    coordinate: lumbar_bending
    threshold_deg: 4
    penalty: 10
  - name: back_arch
    description: the lower back arches backwards
    coordinate: lumbar_extension
    direction: positive
    threshold_deg: 4
    penalty: 5
  - name: elbow_bend_right
    description: the right elbow bends
    coordinate: elbow_flex_r
    direction: positive
    threshold_deg: 5
    penalty: 5
  - name: elbow_bend_left
    description: the left elbow bends
    coordinate: elbow_flex_l
    direction: positive
    threshold_deg: 4
    penalty: 5
