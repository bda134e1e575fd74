# robosuite pick-place data presets (awda data robosuite --preset NAME).
# Keys: fields of awda.data.config.GenerationConfig; unset keys keep the code defaults.
# Shared by all presets (YAML anchors): the gripper opening is the finger gap mapped to
# [0, 1] (0 = closed on nothing; the thinnest hold, the Sawyer on the cereal box, 0.21),
# and the arm moves 5 cm per action unit, so the TS line gain is 1 / 0.05.
common: &common
  max_frames: 31
  steps_after_success: 5
  mining: {closed_on_nothing: 0.1}
  synth: {gain: 20.0, tolerance: 0.01, max_steps_per_point: 100, max_steps: 300}
presets:
  quick:  # CI and smoke tests
    <<: *common
    image_size: 64
    per_task: {train: 1, val: 1, eval: 1, synth: 1}
  small:  # development
    <<: *common
    image_size: 112
    per_task: {train: 6, val: 2, eval: 4, synth: 3}
  medium:  # what the shipped pick-place model was trained on (2-core box, ~25 min)
    <<: *common
    image_size: 112
    per_task: {train: 30, val: 3, eval: 10, synth: 20}
  cpu:  # the issue's full set: 100 trajectories per task per robot
    <<: *common
    image_size: 112
    per_task: {train: 100, val: 10, eval: 100, synth: 100}
  paper:  # the paper used 240x320; square frames here
    <<: *common
    image_size: 224
    per_task: {train: 100, val: 10, eval: 100, synth: 100}
