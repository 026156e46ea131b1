id: arm_raise
name: Arms overhead
description: >-
  Stand facing the camera, arms along the body. Raise both arms up above the head, in front of you or
  out to the sides, hold for a moment at the top, then lower them. We watch how high the arms go
  (whichever way they are raised), how long they are held up, whether both arms rise alike, and whether
  the back arches or the trunk leans to one side.
sides: both
joints_of_interest: [shoulder_elevation_r, shoulder_elevation_l, arm_flex_r, arm_flex_l, arm_add_r, arm_add_l,
  elbow_flex_r, elbow_flex_l]
# The target is the arm's elevation (the angle between the upper arm and the trunk's downward axis),
# whichever way the arm is raised: a front raise moves arm_flex, a side raise arm_add, both raise it.
target_rom:
  shoulder_elevation_r: 150
  shoulder_elevation_l: 150
tempo: 4.0
hold_time: 1.0
reps: 10
partial_fraction: 0.6
repetition:
  signals:
    # Elevation is the same on both Euler branches of the shoulder (kinescore.model.derived), which a
    # filter may switch between with the arm overhead; mean of both arms.
    both: {coordinates: [shoulder_elevation_r, shoulder_elevation_l], combine: mean}
    left: {coordinates: [shoulder_elevation_l]}
    right: {coordinates: [shoulder_elevation_r]}
  # 25 %, not 30 %: a partial raise (a third of the usual height) must start a repetition to be reported
  # as partial; on scripted sessions the filter reads such raises 5–10° low (3 of 5 seeds missed at 30 %).
  start: {fraction: 0.25}
  end: {fraction: 0.15}
  min_duration: 0.8
  refractory: 0.3
  rest_level_deg: 15    # hanging arms: ~8° scripted, 22–27° with real Kinect shoulders (see shoulder_abduction)
compensations:
  - name: back_arch
    description: the lower back arches backwards to get the arms higher
    coordinate: lumbar_extension
    direction: positive
    threshold_deg: 10
    penalty: 10
  - name: trunk_side_lean
    description: the trunk leans to one side
    coordinate: lumbar_bending
    threshold_deg: 10
    penalty: 5
  - name: elbow_bend_right
    description: the right elbow bends
    coordinate: elbow_flex_r
    direction: positive
    threshold_deg: 30
    penalty: 5
  - name: elbow_bend_left
    description: the left elbow bends
    coordinate: elbow_flex_l
    direction: positive
    threshold_deg: 30
    penalty: 5
