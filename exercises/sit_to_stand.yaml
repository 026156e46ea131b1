id: sit_to_stand
name: Sit to stand
description: >-
  Sit on a chair facing the camera, feet flat on the floor, arms crossed on the chest. Stand up fully,
  then sit back down: that is one repetition (starting standing, sitting down and standing up again is one
  too). Counting starts once the person has sat or stood still for a moment. We watch how fully the knees and hips straighten, whether both legs work alike, whether the
  knees fall inwards and whether the trunk leans to one side.
sides: both
joints_of_interest: [knee_angle_r, knee_angle_l, hip_flexion_r, hip_flexion_l, lumbar_extension]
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
reps: 5
partial_fraction: 0.6
repetition:
  signals:
    # Standing up straightens the knees: the signal is minus the mean knee flexion.
    both: {coordinates: [-knee_angle_r, -knee_angle_l], combine: mean}
  start: {fraction: 0.3}
  end: {fraction: 0.15}
  min_duration: 1.0
  refractory: 0.3
  rest_level_deg: -90   # seated: knees bent about 90°
  rest_tolerance_deg: 25
  # ... or standing (UI-PRMD m05 starts and ends each repetition standing: sit down, stand up).
  rest_at_either_end: true
# Compensations against the person's own: after 3 counted repetitions a compensation is flagged when its
# excursion exceeds the median of theirs by threshold_deg (the filter reads a secondary joint of one
# person differently from another's). The threshold is 1.2 x the largest such excess over UI-PRMD s01's
# 7 other correct repetitions through the CEKF (HEAD 882ab80), at least 4 deg (the noise floor).
compensation_own_reps: 3
compensations:
  - name: trunk_side_lean
    description: the trunk leans to one side to push up
    coordinate: lumbar_bending
    threshold_deg: 12
    penalty: 10
  - name: knee_valgus_right
    description: the right knee falls inwards
    coordinate: hip_adduction_r
    direction: positive
    threshold_deg: 4
    penalty: 5
  - name: knee_valgus_left
    description: the left knee falls inwards
    coordinate: hip_adduction_l
    direction: positive
    threshold_deg: 42
    penalty: 5
