# `make train`: the `hour` data set, then 60 minutes of training on 2 cores. The demo-path
# readout (model/demo_path.py): the tool's path read out of the demo frames (supervised by
# the recorded states), mixed per waypoint, moved by the object's / goal's displacement
# (dense heatmaps over demo frame 0, o1 and their difference; supervised by the recorded
# object and goal positions) and corrected from o1. The first 10 minutes train the frame head alone; "object in
# gripper" is weighted up (held frames are ~13 % of all). One crop/translate for demo and
# o1, no flips, bf16 autocast. Two attributes, "object in gripper" and "hand closed" (k = 2:
# docs/BENCHMARKS.md, "A second attribute in the model"). The paper's readout on this trunk:
# `cpu-paper`.
preset: cpu
steps: 100000
minutes: 60
batch_size: 30
lr: 5.0e-4
# The weights' moving average: in a 72-minute 1-thread run (1340 steps) the raw weights
# scored 0.24 held out and the average 0.56; in two 780-step runs the average lost 0.11
# and 0.055 (it lags a model still improving fast). So neither is exported blindly: after
# training both run 20 episodes on each of the probe's ten training tasks (seed 1, not
# the reported probe's 0) and the one with more successes is exported (train/select.py;
# it needs `awda-run`, which `make train` builds). docs/BENCHMARKS.md, "averaged weights".
ema: 0.995
select_episodes: 20
threads: 2
bf16: auto  # native bf16 only (AVX-512 bf16 or AMX); fp32 elsewhere
frames_first_minutes: 10
adm_prob: 0.5  # half the samples clean: the frame head sees unblended frames too
log_every: 10
val_every: 250
ckpt_every: 250
model:
  trunk: conv
  trunk_channels: [32, 64, 96, 128]
  trunk_extra: 0
  image_size: 96
  frames: 10
  readout: demo_path
  displacement: moved
  attributes: 2
augment:
  shared_geometry: true
  flip_h: 0.0
  flip_v: 0.0
data:
  root: data/metaworld
  generate_preset: hour
  num_workers: 1
  # the whole `hour` set decoded is ~4.2 GB: held in the loader, a batch costs 0.27 s
  # instead of 0.64 s of the other core (docs/BENCHMARKS.md, "Training throughput")
  cache_mb: 5000
  val_samples: 60
loss:
  grip_weight: 1.0
  grip_pos_weight: 3.0
  delta_weight: 2.0
  scene_weight: 2.0
