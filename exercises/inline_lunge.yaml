# UI-PRMD m03 (Vakanski et al. 2018): inline lunge, one foot in front of the other.
id: inline_lunge
name: Inline lunge
description: >-
  Stand facing the camera with one foot in front of the other on a line, hands on the hips or holding a
  stick behind the back. Lower the body by bending both knees until the back knee nears the floor, then
  rise back up. We watch how deep both knees bend, and whether the trunk leans forward or sideways or a
  knee falls inwards.
sides: both
joints_of_interest: [knee_angle_r, knee_angle_l, hip_flexion_r, hip_flexion_l, lumbar_extension]
# Both knees bend in a lunge (UI-PRMD s01-s02, Vicon: front knee 50-100°, back knee 15-110°); the mean
# of both is counted, whichever leg is in front.
target_rom:
  knee_angle_r: 80
  knee_angle_l: 80
tempo: 3.0
# Tempo against the person's own: after 3 counted repetitions the target is the median of their durations,
# within 15 %. Chosen on UI-PRMD s01 (the rule raised the correct-vs-incorrect score AUC of 9 of its 10
# movements; the two subjects' correct repetitions of one movement differ in pace up to 1.6x, and an
# incorrect version is often slower or faster than that person's correct one).
tempo_own_reps: 3
tempo_tolerance: 0.15
reps: 10
partial_fraction: 0.6
repetition:
  signals:
    both: {coordinates: [knee_angle_r, knee_angle_l], combine: mean}
  start: {fraction: 0.3}
  end: {fraction: 0.15}
  min_duration: 0.8
  refractory: 0.3
  # Split stance: the knees rest slightly bent.
  rest_level_deg: 10
# Compensations against the person's own: after 3 counted repetitions a compensation is flagged when its
# excursion exceeds the median of theirs by threshold_deg (the filter reads a secondary joint of one
# person differently from another's). The threshold is 1.2 x the largest such excess over UI-PRMD s01's
# 7 other correct repetitions through the CEKF (HEAD a928327), at least 4 deg (the noise floor).
compensation_own_reps: 3
compensations:
  - name: trunk_forward_lean
    description: the trunk bends forward
    coordinate: lumbar_extension
    direction: negative
    threshold_deg: 4
    penalty: 10
  - name: trunk_side_lean
    description: the trunk leans to one side
    coordinate: lumbar_bending
    threshold_deg: 4
    penalty: 10
  - name: knee_valgus_right
    description: the right knee falls inwards
    coordinate: hip_adduction_r
    direction: positive
    threshold_deg: 14
    penalty: 5
  - name: knee_valgus_left
    description: the left knee falls inwards
    coordinate: hip_adduction_l
    direction: positive
    threshold_deg: 21
    penalty: 5
