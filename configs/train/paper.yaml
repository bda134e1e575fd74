# The paper's settings, for a GPU: ResNet-18 from scratch (or model.trunk_weights: a
# user-supplied ResNet-18 state dict) at 224 px, 10 demo frames, AdamW 5e-4, batch 30,
# 500K iterations.
preset: paper
steps: 500000
batch_size: 30
lr: 5.0e-4
threads: 8
device: auto
log_every: 50
val_every: 5000
ckpt_every: 5000
keep_checkpoints: 10
model:
  trunk: resnet18
  trunk_weights: null
  image_size: 224
  frames: 10
  attn_dim: 128
  attn_heads: 4
data:
  root: data/metaworld-paper
  generate_preset: paper
  num_workers: 8
  cache_mb: 20000
  val_samples: 200
