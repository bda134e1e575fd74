# Minutes on a laptop CPU: CI and smoke tests. Tiny trunk (6x6 tokens), 4 demo frames at
# 48 px; a higher lr than the paper's so that a 150-step run visibly learns.
preset: quick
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
  root: data/metaworld-small
  generate_preset: small
  num_workers: 0
  val_samples: 16
