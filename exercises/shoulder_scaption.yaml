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
# The elbows are judged on the hanging arm only (limb: still): the raised arm's elbow bends 2-9 deg on the
# Vicon in correct and incorrect raises alike (UI-PRMD s01, s02), and the CEKF reads it bending 12-38 deg,
# drifting up along a set (s02's correct e07-e09 flagged against their own first 3). The raised arm is
# judged on how high it goes (limb: moving, measure: level: beyond the person's own usual top): s01's
# incorrect raises go over shoulder height (Vicon 98-114 deg against 72-94 for the correct ones; s02: 2 of
# 10 incorrect at 101-104). Rule (H3, session 10, HEAD 4f427e0, s01's correct excess at most 5.7) -> 6.8.
# UI-PRMD raises the right arm only: the left arm's thresholds are the right's, mirrored.
  - name: elbow_bend_right
    description: the right elbow bends while the left arm is raised
    coordinate: elbow_flex_r
    direction: positive
    threshold_deg: 4
    penalty: 5
    limb: still
  - name: elbow_bend_left
    description: the left elbow bends while the right arm is raised
    coordinate: elbow_flex_l
    direction: positive
    threshold_deg: 4
    penalty: 5
    limb: still
  - name: arm_high_right
    description: the right arm goes higher than usual, over shoulder height
    coordinate: shoulder_elevation_r
    direction: positive
    threshold_deg: 6.8
    penalty: 5
    limb: moving
    measure: level
  - name: arm_high_left
    description: the left arm goes higher than usual, over shoulder height
    coordinate: shoulder_elevation_l
    direction: positive
    threshold_deg: 6.8
    penalty: 5
    limb: moving
    measure: level
