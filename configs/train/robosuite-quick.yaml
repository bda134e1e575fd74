# Smoke test of training on pick-place data (the quick preset's tiny model).
# Data: awda data robosuite --split all --origin both --preset small --out data/robosuite-small
# Sawyer demonstrations, Panda targets (the paper's pairing).
preset: robosuite-quick
steps: 150
batch_size: 8
lr: 2.0e-3
threads: 1
log_every: 5
val_every: 75
ckpt_every: 75
model:
  trunk: conv
  trunk_channels: [16, 32, 32]
  trunk_extra: 0
  image_size: 48
  frames: 4
  attn_dim: 32
  hidden: 64
data:
  root: data/robosuite-small/panda
  demo_root: data/robosuite-small/sawyer
  generate_preset: null
  num_workers: 0
  val_samples: 16
