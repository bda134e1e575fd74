# The pick-place family (robosuite): Sawyer demonstrations paired with Panda targets,
# as in the paper; the cpu preset's model. Data first (not generated here):
#   awda data robosuite --split all --origin both --preset medium --out data/robosuite
# (writes data/robosuite/{sawyer,panda}; Sawyer TS trajectories are not used).
# The paper used 240x320 frames; 96 px squares are what 2 CPU cores can train.
preset: robosuite-cpu
steps: 1200
batch_size: 30
lr: 5.0e-4
threads: 2
log_every: 10
val_every: 250
ckpt_every: 200
model:
  trunk: conv
  trunk_channels: [32, 64, 96, 128]
  trunk_extra: 0
  image_size: 96
  frames: 10
data:
  root: data/robosuite/panda
  demo_root: data/robosuite/sawyer
  generate_preset: null
  num_workers: 1
  val_samples: 60
