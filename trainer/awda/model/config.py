"""Typed model settings; the named presets live in configs/train/*.yaml."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class ModelConfig:
    """Everything that fixes the network's shape (and so the exported graph)."""

    trunk: str = "conv"  # "conv" (small, CPU) or "resnet18" (the paper's)
    # conv trunk: one stride-2 3x3 conv + BN + ReLU per entry, then `trunk_extra` stride-1
    # convs in each of the last stages (finer features at the same map size).
    trunk_channels: list[int] = field(default_factory=lambda: [32, 64, 96, 128])
    trunk_extra: int = 1
    trunk_weights: str | None = None  # optional state dict for the resnet18 trunk
    image_size: int = 96  # H = W of demo frames and observation
    frames: int = 10  # T demo frames (bracket sampling)
    attn_layers: int = 2
    attn_heads: int = 4
    attn_dim: int = 128  # q/k/v width, split over the heads
    # The authors' code scales logits by sqrt(C) (trunk channels); "head" uses sqrt(head dim).
    attn_scale: str = "channels"
    dropout: float = 0.2
    hidden: int = 256
    heads: int = 2  # 2: task-driven head 0 + synthesized head 1; 1: single-head ablation
    attributes: int = 1  # k
    waypoints: int = 15  # the 1..5 sets
    # "paper": spatial softmax + MLP on o1's tokens; "demo_path": the tool's path read
    # from the demo frames, mixed per waypoint and corrected from o1 (model/demo_path.py).
    readout: str = "paper"
    # demo_path only: how the object's and goal's displacement demo -> o1 is found. "mlp":
    # regressed from o1's attended tokens; "moved": soft-argmax heatmaps over demo frame 0,
    # o1 and their difference (model/demo_path.py `MovedHead`).
    displacement: str = "mlp"
    # "moved" only: a learnt gate (0..1) per move, so a move the heatmaps cannot see (an
    # invisible goal site) shrinks towards the demo's own path instead of adding noise.
    displacement_gate: bool = False
    # "moved" only: tell the head which object the demo handled. Where the demo's tool
    # first holds something (its frame head's own reading) becomes a blob over demo frame
    # 0 and that spot's features a descriptor compared with o1's: with several objects
    # that all move between the scenes (pick-place), "what moved" alone is ambiguous.
    moved_cue: bool = False
    # demo_path only: K > 0 adds a heatmap per object kind over demo frame 0 and o1 (K the
    # scene's object count, pick-place's four), supervised by where every object stands
    # (`loss.objects_weight`): the features learn what each object looks like, which the
    # moved head's cue compares across the two scenes. Training only: not in the graph.
    object_maps: int = 0
    # object_maps and "moved" only: the kind that moved most between the demo's first and
    # last frames is the demo's object; its maps in demo frame 0 and o1 give MovedHead's
    # "object then" and "object now" (model/object_maps.py). The maps are then in the graph.
    object_select: bool = False
    # "moved" only: outside training, the plan is moved so that the runtime expects each
    # set's first grasp at MovedHead's "object now" (model/grasp_snap.py). No weights: a
    # rule on the outputs.
    grasp_at_object: bool = False
    # Where the runtime expects a grasp's object: the loss's `attr_from`, copied here by
    # TrainConfig.resolved() when the rule is on. Not a setting of its own.
    grasp_timing: str = "start"
    # Fixed (not data-derived) so held-out tasks can never leak into them.
    mean: list[float] = field(default_factory=lambda: [0.485, 0.456, 0.406])
    std: list[float] = field(default_factory=lambda: [0.229, 0.224, 0.225])
