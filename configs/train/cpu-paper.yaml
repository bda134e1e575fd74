# The paper's readout (spatial softmax + MLP on o1's attended tokens) on the small conv
# trunk: the `cpu` preset before the demo-path readout replaced it (docs/BENCHMARKS.md).
preset: cpu-paper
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
  generate_preset: hour
  num_workers: 1
  val_samples: 60
