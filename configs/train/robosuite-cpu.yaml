# The pick-place family (robosuite): the cpu preset's model on the Panda's trajectories.
# Data first (not generated here): awda data robosuite --split all --origin both
#   --preset cpu --out data/robosuite   (writes data/robosuite/{sawyer,panda})
# The paper pairs Sawyer demos with Panda targets; the trainer reads demo and target
# from one root today, so this preset trains Panda->Panda pairs until it can take the
# demos from data/robosuite/sawyer (see docs/BENCHMARKS.md, pick-and-place).
# The paper used 240x320 frames; 96 px squares are what 2 CPU cores can train.
preset: robosuite-cpu
steps: 1200
batch_size: 30
lr: 5.0e-4
threads: 2
log_every: 10
val_every: 250
ckpt_every: 250
model:
  trunk: conv
  trunk_channels: [32, 64, 96, 128]
  trunk_extra: 0
  image_size: 96
  frames: 10
data:
  root: data/robosuite/panda
  generate_preset: null
  num_workers: 1
  val_samples: 60
