"""The training loop: sample, (ADM), forward, soft-DTW, AdamW step; validate; checkpoint."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import torch
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from awda.data.storage import TrajectoryStore
from awda.model.demo_path import displacement
from awda.model.net import WaypointNet, count_parameters, select_head
from awda.model.waypoints import project
from awda.train import ddp
from awda.train.adm import asymmetric_demo_mixup
from awda.train.averaging import WeightAverage, lr_factor
from awda.train.checkpoint import load_latest, save_checkpoint
from awda.train.config import Config, save_config
from awda.train.logs import RunLogger
from awda.train.loss import (
    batch_point_loss,
    delta_loss,
    heatmap_loss,
    scene_loss,
    waypoint_loss,
)
from awda.train.memory import keep_freed_memory
from awda.train.metrics import evaluate
from awda.train.samples import FixedPairs, StepBatches, TrainPairs, open_stores


def _init_depth(model: WaypointNet, data: TrainPairs) -> None:
    """Start the w outputs at the data's mean camera depth."""
    s = [data[i] for i in range(8)]
    cam = torch.stack([x["camera"] for x in s])
    xyz = torch.stack([x["target"][:, :3] for x in s]).double()
    model.init_depth(project(xyz, cam)[..., 2].mean().item())


def _check(cfg: Config) -> None:
    """Settings that only make sense together."""
    if cfg.frames_first_minutes and cfg.model.readout != "demo_path":
        raise ValueError("frames_first_minutes trains the demo_path readout's frame head")
    if cfg.model.readout == "demo_path" and cfg.augment.enabled and not cfg.augment.shared_geometry:
        raise ValueError(
            "the demo_path readout reads demo points in o1's camera: set augment.shared_geometry"
        )


def step_loss(
    net: torch.nn.Module,
    batch: dict[str, torch.Tensor],
    demo: torch.Tensor,
    obs: torch.Tensor,
    cfg: Config,
) -> tuple[torch.Tensor, torch.Tensor, dict[str, float]]:
    """Forward (bf16 autocast if set) and the loss in fp32/fp64: (loss, per-set, extras)."""
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
        out = net(demo, obs, everything=True)  # through DDP's forward when distributed
    pred = select_head(out["plan"].float(), batch["head"])
    loss, sets = waypoint_loss(pred, batch["camera"], batch["start"], batch["target"], cfg.loss)
    extras: dict[str, float] = {}
    if "points" in out:
        aux, dist = batch_point_loss(out["points"], batch, cfg.loss)
        extras = {"sdtw": loss.item(), "point_loss": aux.item(), "point_err_m": dist.mean().item()}
        loss = loss + aux
    if "delta" in out:
        moved = delta_loss(
            select_head(out["delta"], batch["head"]), batch["delta"], batch["delta_known"]
        )
        extras["delta_l1"] = moved.item()
        loss = loss + cfg.loss.delta_weight * moved
    if "scene" in out:
        aux, extras["scene_l1_m"] = _scene_term(out["scene"], batch, cfg)
        loss = loss + aux
    if "points" in out:
        aux, extras["heat_kl"] = _heatmap_term(out, batch, cfg)
        loss = loss + aux
    if "object_maps" in out:
        aux, extras["objects_kl"] = _objects_term(out, batch, cfg)
        loss = loss + aux
    return loss, sets, extras


def _scene_term(
    scene: torch.Tensor, batch: dict[str, torch.Tensor], cfg: Config
) -> tuple[torch.Tensor, float]:
    """MovedHead's supervision: its points (metres) and the displacement they imply."""
    at = scene_loss(scene, batch["camera"], batch["scene_xyz"], batch["scene_known"])
    moved = delta_loss(displacement(scene), batch["delta"], batch["delta_known"])
    return cfg.loss.scene_weight * at + cfg.loss.delta_weight * moved, at.item()


def _heatmap_term(
    heads: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], cfg: Config
) -> tuple[torch.Tensor, float]:
    """The heatmaps' dense supervision (`heatmap_loss`): the tool in every frame and, with
    MovedHead, its four points; NaN in the log and no term when the weight is 0."""
    if not cfg.loss.heatmap_weight:
        return torch.zeros(()), float("nan")
    tcp = torch.cat((batch["demo_tcp"], batch["start"].unsqueeze(1)), 1)
    ones = torch.ones(tcp.shape[0])
    kl = heatmap_loss(heads["point_maps"], tcp, batch["camera"], ones)
    if "scene_maps" in heads:
        at = heatmap_loss(
            heads["scene_maps"], batch["scene_xyz"], batch["camera"], batch["scene_known"]
        )
        kl = kl + at
    return cfg.loss.heatmap_weight * kl, kl.item()


def _objects_term(
    heads: dict[str, torch.Tensor], batch: dict[str, torch.Tensor], cfg: Config
) -> tuple[torch.Tensor, float]:
    """The object heatmaps' supervision: every object kind in demo frame 0 and o1."""
    kl = heatmap_loss(
        heads["object_maps"], batch["objects_xyz"], batch["camera"], batch["objects_known"]
    )
    return cfg.loss.objects_weight * kl, kl.item()


def frames_loss(
    model: WaypointNet, batch: dict[str, torch.Tensor], cfg: Config
) -> tuple[torch.Tensor, torch.Tensor, dict[str, float]]:
    """The frames-first phase: the trunk and frame head alone on the clean demo frames and
    o1, supervised by the recorded tool points and grip (no attention, no plan)."""
    frames = torch.cat((batch["demo"], batch["obs"].unsqueeze(1)), 1).float() / 255.0
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
        heads = model.frame_heads(frames)
    loss, dist = batch_point_loss(heads["points"], batch, cfg.loss)
    nan = float("nan")  # no plan in this phase; the same keys keep the log's columns
    extras = {"sdtw": nan, "point_loss": loss.item(), "point_err_m": dist.mean().item()}
    extras["delta_l1"] = nan
    if "scene" in heads:
        aux, extras["scene_l1_m"] = _scene_term(heads["scene"], batch, cfg)
        loss = loss + aux
    aux, extras["heat_kl"] = _heatmap_term(heads, batch, cfg)
    loss = loss + aux
    if "object_maps" in heads:
        aux, extras["objects_kl"] = _objects_term(heads, batch, cfg)
        loss = loss + aux
    return loss, torch.full((5,), nan), extras


def _own_generator(cfg: Config) -> torch.Generator:
    """Loaders draw their worker seed from this, not from the global RNG, so creating one
    (validation, resuming) leaves dropout's random stream, and so resuming, exact."""
    return torch.Generator().manual_seed(cfg.seed)


def _one_thread(_worker: int) -> None:
    # A loader worker runs small per-sample ops; intra-op threads there only fight the
    # training process for the cores (10-30x slower augmentation measured on 2 busy cores).
    torch.set_num_threads(1)


def _loader(ds: torch.utils.data.Dataset, cfg: Config, **kw: Any) -> torch.utils.data.DataLoader:
    workers = cfg.data.num_workers
    return torch.utils.data.DataLoader(
        ds,
        num_workers=workers,
        persistent_workers=workers > 0,
        generator=_own_generator(cfg),
        worker_init_fn=_one_thread,
        prefetch_factor=2 if workers else None,
        **kw,
    )


def validation_loaders(
    store: TrajectoryStore, cfg: Config, demo_store: TrajectoryStore | None = None
) -> dict[str, torch.utils.data.DataLoader]:
    """`val` (held-out variations of training tasks) and `eval` (held-out tasks, monitoring
    only: nothing is selected by it)."""
    out = {}
    for split in ("val", "eval"):
        ds = FixedPairs(store, cfg, split, cfg.data.val_samples, demo_store=demo_store)
        if len(ds):
            out[split] = torch.utils.data.DataLoader(
                ds, batch_size=cfg.batch_size, generator=_own_generator(cfg)
            )
    return out


def train(cfg: Config, run_dir: str | Path, init: str | Path | None = None) -> dict[str, Any]:
    """Train (or resume) `cfg` in `run_dir`; returns the last metrics. DDP under torchrun.

    `init`: a checkpoint whose weights a new run starts from (fine-tuning with other
    settings; the optimiser and the step count start afresh). Ignored when resuming.
    """
    # subnormals as zero while training only: the flag is the thread's floating-point
    # state, and code run after (hypothesis' float strategies, a user's) needs IEEE floats
    torch.set_flush_denormal(True)
    try:
        return _train(cfg, Path(run_dir), init)
    finally:
        torch.set_flush_denormal(False)


def _train(cfg: Config, run_dir: Path, init: str | Path | None) -> dict[str, Any]:
    _check(cfg)
    dist = ddp.setup(cfg.device)
    if dist.world > 1 and cfg.frames_first_minutes:
        raise ValueError("frames_first_minutes runs without DDP's gradient sync: one process")
    torch.set_num_threads(cfg.threads)
    # large activations reuse freed pages instead of faulting in fresh ones (~10 % of a
    # step on the Zen 5 box: docs/BENCHMARKS.md "Training throughput")
    keep_freed_memory()
    torch.manual_seed(cfg.seed + dist.rank)
    store, demo_store = open_stores(cfg)
    data = TrainPairs(store, cfg, demo_store)
    model = WaypointNet(cfg.model)
    state = load_latest(run_dir / "checkpoints")
    step, elapsed = 0, 0.0  # elapsed: training seconds of earlier invocations
    if state is not None:
        if state.get("resume_key") != cfg.resume_key():
            raise ValueError(f"{run_dir} holds a run of another config; use a new --run-dir")
        model.load_state_dict(state["model"])
        torch.set_rng_state(state["rng"])
        step = state["step"]
        elapsed = state.get("elapsed_s", 0.0)
    elif init is not None:
        model.load_state_dict(torch.load(init, map_location="cpu", weights_only=True)["model"])
    else:
        _init_depth(model, data)
    # On the device before the optimiser exists, so its loaded state lands there too.
    model.to(dist.device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    if state is not None:
        opt.load_state_dict(state["optim"])
    ema = WeightAverage(model, cfg.ema) if cfg.ema else None
    if ema and state is not None:
        ema.load_state_dict(state["ema"])
    slow = WeightAverage(model, cfg.ema_slow) if cfg.ema_slow else None
    if slow and state is not None and "ema_slow" in state:
        slow.load_state_dict(state["ema_slow"])
    judged = ema.module if ema else model  # what validation sees and export ships
    net: torch.nn.Module = model
    if dist.world > 1:
        ids = [dist.device.index] if dist.device.type == "cuda" else None
        net = DistributedDataParallel(model, device_ids=ids)
    logger = None
    if dist.main:
        run_dir.mkdir(parents=True, exist_ok=True)
        save_config(cfg, run_dir / "config.yaml")
        logger = RunLogger(run_dir, resume_step=step)
        head = f"run {run_dir}: {count_parameters(model) / 1e6:.2f} M params, "
        head += f"{data.summary()['tasks']} tasks, " + ("bf16" if cfg.bf16 else "fp32") + ", "
        print(head + (f"resuming at step {step}" if step else f"{len(data.synth)} TS trajectories"))
    val = validation_loaders(store, cfg, demo_store) if dist.main else {}
    batches = iter(
        _loader(data, cfg, batch_sampler=StepBatches(step, cfg.batch_size, dist.rank, dist.world))
    )
    bar = tqdm(total=cfg.steps, initial=step, disable=not dist.main, unit="step", smoothing=0.05)
    metrics: dict[str, Any] = {}
    if logger and step == 0:  # the untrained baseline, so every curve has its start
        for split, loader in val.items():
            logger.log(split, 0, evaluate(judged, loader, cfg.loss, dist.device))
    t_data = t_step = 0.0
    budget = cfg.minutes * 60 if cfg.minutes else float("inf")
    t_start = time.perf_counter() - elapsed
    # Decided once: a check at each step's top could end the run between the step that
    # missed the budget and the next, with no last validation or checkpoint.
    spent = elapsed >= budget  # resumed with the budget spent
    while step < cfg.steps and not spent:
        t0 = time.perf_counter()
        batch = {k: v.to(dist.device) for k, v in next(batches).items()}
        t1 = time.perf_counter()
        if time.perf_counter() - t_start < cfg.frames_first_minutes * 60:
            loss, sets, extras = frames_loss(model, batch, cfg)
        else:
            demo, obs = batch["demo"].float() / 255.0, batch["obs"].float() / 255.0
            if cfg.adm:  # seeded by the step, so a resumed run mixes the same way
                gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + step * 97 + dist.rank)
                demo, obs = asymmetric_demo_mixup(demo, obs, cfg.adm_prob, gen)
            loss, sets, extras = step_loss(net, batch, demo, obs, cfg)
        progress = max(step / cfg.steps, (time.perf_counter() - t_start) / budget)
        for group in opt.param_groups:
            group["lr"] = cfg.lr * lr_factor(progress, cfg.lr_decay, cfg.lr_floor)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        for average in (ema, slow):
            if average:
                average.update(model, step)
        step += 1
        t_data, t_step = t_data + t1 - t0, t_step + time.perf_counter() - t1
        bar.update(1)
        # the budget ends the run like the last step: log, validate, checkpoint
        last = step == cfg.steps or time.perf_counter() - t_start >= budget
        if logger and (step % cfg.log_every == 0 or last):
            n = cfg.log_every if step % cfg.log_every == 0 else step % cfg.log_every
            row = {
                "loss": loss.item(),
                **{f"set{k + 1}": v.item() for k, v in enumerate(sets)},
                "data_s": t_data / n,
                "compute_s": t_step / n,
                "samples_per_s": n * cfg.batch_size * dist.world / (t_data + t_step),
                "ts_share": (batch["head"] == 1).float().mean().item(),
                "minutes": (time.perf_counter() - t_start) / 60,
                "lr": opt.param_groups[0]["lr"],
                **extras,
            }
            logger.log("train", step, row)
            bar.set_postfix(loss=f"{row['loss']:.3f}", sps=f"{row['samples_per_s']:.1f}")
            metrics["train"], t_data, t_step = row, 0.0, 0.0
        if logger and (step % cfg.val_every == 0 or last):
            for split, loader in val.items():
                picture = run_dir / "pictures" / f"{split}_{step:08d}.png"
                metrics[split] = evaluate(judged, loader, cfg.loss, dist.device, picture)
                logger.log(split, step, metrics[split])
            bar.write(
                f"step {step}: "
                + ", ".join(
                    f"{s} sdtw {m['soft_dtw']:.3f} in10cm {m['within_10cm']:.2f}"
                    for s, m in metrics.items()
                    if s in val
                )
            )
        if dist.main and (step % cfg.ckpt_every == 0 or last):
            save_checkpoint(
                run_dir / "checkpoints",
                step,
                {
                    "step": step,
                    "model": model.state_dict(),
                    "optim": opt.state_dict(),
                    **({"ema": ema.state_dict()} if ema else {}),
                    **({"ema_slow": slow.state_dict()} if slow else {}),
                    "rng": torch.get_rng_state(),
                    "config": cfg.to_dict(),
                    "config_hash": cfg.hash(),
                    "resume_key": cfg.resume_key(),
                    "data": data.summary(),
                    "metrics": metrics,
                    "elapsed_s": time.perf_counter() - t_start,
                },
                cfg.keep_checkpoints,
            )
        if last:
            break
    bar.close()
    if logger:
        logger.close()
    ddp.cleanup()
    return metrics
