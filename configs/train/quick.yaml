# Minutes on a laptop CPU: CI and smoke tests. Tiny trunk, 4 demo frames at 48 px.
preset: quick
steps: 60
batch_size: 8
threads: 1
log_every: 5
val_every: 30
ckpt_every: 30
model:
  trunk: conv
  trunk_channels: [16, 32, 32, 32]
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
