# The pick-place family (robosuite): Sawyer demonstrations paired with Panda targets,
# as in the paper. The Meta-World `cpu` model and schedule (demo-path readout, "what
# moved" head, two attributes, averaged weights) on the family's `medium`
# data, made with the view along the bins (families/pick_place/camera.py). Data first:
#   awda data robosuite --split all --origin both --preset medium --out data/robosuite
# (writes data/robosuite/{sawyer,panda}; Sawyer TS trajectories are not used).
# The paper used 240x320 frames; 96 px squares are what 2 CPU cores can train.
# The closed-loop choice between the average and the raw weights runs on Meta-World's
# probe tasks, so it is off here: the average is exported.
preset: robosuite-cpu
steps: 100000
# 40: the shipped model's length (seeds 0 and 1: 0.81 and 0.71 closed loop); seed 0 trained
# on to 60 minutes scored 0.73 (docs/BENCHMARKS.md, session 33)
minutes: 40
batch_size: 30
lr: 5.0e-4
ema: 0.995
select_episodes: 0
threads: 2
bf16: auto
frames_first_minutes: 10
adm_prob: 0.5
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
  # four objects all move between two scenes: the head is told which one the demo took
  moved_cue: true
  attributes: 2
  # a heatmap per object kind; the kind that moved during the demo is the demo's object,
  # and its maps give the object's place then and now (docs/BENCHMARKS.md, session 32)
  object_maps: 4
  object_select: true
  # outside training the grasp waypoint goes on the chosen kind's "object now": 0.55 -> 0.81
  # closed loop for the same weights (docs/BENCHMARKS.md, session 33)
  grasp_at_object: true
augment:
  shared_geometry: true
  shared_colour: true
  flip_h: 0.0
  flip_v: 0.0
data:
  root: data/robosuite/panda
  demo_root: data/robosuite/sawyer
  generate_preset: null
  num_workers: 1
  cache_mb: 5000
  val_samples: 60
loss:
  attr_from: start  # the grasp is the first "on" waypoint; the manifest tells the runtime
  grip_weight: 1.0
  grip_pos_weight: 3.0
  delta_weight: 2.0
  scene_weight: 2.0
