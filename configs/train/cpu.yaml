# `make train`: about an hour on 2 cores with the data generation (docs/BENCHMARKS.md).
# Small conv trunk at 96 px -> 6x6 tokens per frame, the paper's attention and readout.
preset: cpu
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
  root: data/metaworld
  generate_preset: cpu
  num_workers: 1
  val_samples: 60
