# Meta-World data generation presets (awda data metaworld --preset NAME).
# Keys: fields of awda.data.config.GenerationConfig; unset keys keep the code defaults.
presets:
  quick:  # CI and smoke tests: small images, few trajectories
    image_size: 64
    max_frames: 31
    per_task: {train: 3, val: 1, eval: 2, synth: 2}
  cpu:  # the default: 112 px, the full-size set of the paper's code
    image_size: 112
    max_frames: 31
    per_task: {train: 100, val: 10, eval: 100, synth: 100}
  hour:  # `make train`'s set: sized so data + a 60-minute run fit a session on 2 cores
    image_size: 112
    max_frames: 31
    per_task: {train: 40, val: 5, eval: 20, synth: 40}
  small:  # the early data set for model development (data/metaworld-small)
    image_size: 112
    max_frames: 31
    per_task: {train: 6, val: 2, eval: 4, synth: 3}
  paper:  # the paper's image size
    image_size: 224
    max_frames: 31
    per_task: {train: 100, val: 10, eval: 100, synth: 100}
