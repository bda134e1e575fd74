"""Training throughput of a preset: samples/s, s/step, data loading vs forward/backward.

Usage: .venv/bin/python bench/train_throughput.py --preset cpu [--data data/metaworld-small]
       [--batch 30] [--steps 3] [--threads 2] [--set key=value ...] [--profile]
       [--init RUN/checkpoints/step_N.pt] [--malloc keep|glibc] [--denormals flush|keep]
       [--cold] [--compile]
Data loading is timed on its own (one batch built in the main process, as one loader worker
does it), then forward + backward + AdamW step on prepared batches, so the two costs are
separated even though a run overlaps them with `data.num_workers` >= 1.
"""

from __future__ import annotations

import argparse
import platform
import resource
import time

import torch


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--preset", default="cpu")
    p.add_argument("--data", default="data/metaworld-small")
    p.add_argument("--batch", type=int, default=None, help="default: the preset's")
    p.add_argument(
        "--steps", type=int, default=3, help="timed steps (after one warm-up)"
    )
    p.add_argument("--threads", type=int, default=2)
    p.add_argument(
        "--set", action="append", default=[], help="config override key=value"
    )
    p.add_argument(
        "--profile", action="store_true", help="torch.profiler's top operators"
    )
    p.add_argument(
        "--malloc",
        choices=("glibc", "keep"),
        default="keep",
        help="keep: freed memory stays in the process, as `awda train` sets it "
        "(awda.train.memory); glibc: the C library's defaults",
    )
    p.add_argument(
        "--init",
        default=None,
        help="a run's checkpoint: time its weights and optimiser state, not a fresh net",
    )
    p.add_argument(
        "--denormals",
        choices=("flush", "keep"),
        default="flush",
        help="flush: subnormal floats count as zero, as `awda train` sets it",
    )
    p.add_argument(
        "--cold",
        action="store_true",
        help="no cache warming: quicker, and the data figure includes decoding",
    )
    p.add_argument(
        "--compile",
        action="store_true",
        help="torch.compile the network (inductor); its compile time is reported",
    )
    a = p.parse_args()
    torch.set_flush_denormal(a.denormals == "flush")
    torch.set_num_threads(a.threads)
    if a.malloc == "keep":
        from awda.train.memory import keep_freed_memory

        keep_freed_memory()

    from awda.data.storage import TrajectoryStore
    from awda.model.net import WaypointNet, count_parameters
    from awda.train.adm import asymmetric_demo_mixup
    from awda.train.config import load_config
    from awda.train.loop import step_loss
    from awda.train.samples import TrainPairs

    over = (
        [f"data.root={a.data}"] + ([f"batch_size={a.batch}"] if a.batch else []) + a.set
    )
    cfg = load_config(a.preset, over).resolved()
    data = TrainPairs(TrajectoryStore(cfg.data.root), cfg)
    b = cfg.batch_size
    collate = torch.utils.data.default_collate

    def batch(step: int) -> dict:
        return collate([data[step * b + i] for i in range(b)])

    # decoded once: in a run the loader's cache is warm after a while (--cold: not)
    for e in (
        [] if a.cold else data.synth + [e for es in data.tasks.values() for e in es]
    ):
        data.cache.get(e)
    torch.set_num_threads(1)  # as in a loader worker (awda.train.loop._one_thread)
    t0 = time.perf_counter()
    batches = [batch(s) for s in range(a.steps + 1)]
    data_s = (time.perf_counter() - t0) / (a.steps + 1)
    torch.set_num_threads(a.threads)

    model = WaypointNet(cfg.model)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr)
    if a.init:
        from awda.train.checkpoint import load_checkpoint

        state = load_checkpoint(a.init)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optim"])

    net = torch.compile(model) if a.compile else model

    def step(x: dict) -> None:  # the training loop's own step (awda.train.loop)
        demo, obs = asymmetric_demo_mixup(
            x["demo"].float() / 255, x["obs"].float() / 255, 1.0
        )
        loss, _, _ = step_loss(net, x, demo, obs, cfg)
        opt.zero_grad()
        loss.backward()
        opt.step()

    t0 = time.perf_counter()
    step(batches[0])  # warm-up (and with --compile, the compilation)
    warm_s = time.perf_counter() - t0
    t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    for x in batches[1:]:
        step(x)
    compute_s = (time.perf_counter() - t0) / a.steps
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    user, kernel = r1.ru_utime - r0.ru_utime, r1.ru_stime - r0.ru_stime
    faults = (r1.ru_minflt - r0.ru_minflt) / a.steps
    m = cfg.model
    if a.profile:
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as prof:
            step(batches[1])
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=12))
    print(
        f"preset {a.preset} {' '.join(a.set)}: {m.trunk} trunk, {m.readout} readout, "
        f"bf16 {cfg.bf16}, {m.image_size} px, T = {m.frames}, "
        f"{count_parameters(model) / 1e6:.2f} M params, batch {b}, {a.threads} threads, "
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}"
    )
    print(f"first step    {warm_s:7.2f} s (compiled: {a.compile})")
    print(
        f"data loading  {data_s:7.2f} s/batch ({b / data_s:6.1f} samples/s, one process)"
    )
    print(f"fwd+bwd+step  {compute_s:7.2f} s/step  ({b / compute_s:6.1f} samples/s)")
    print(
        f"  CPU time in the kernel {kernel / max(user + kernel, 1e-9):.0%}, "
        f"{faults:,.0f} page faults per step (malloc: {a.malloc}, "
        f"denormals: {a.denormals}, weights: {a.init or 'fresh'})"
    )
    seq = data_s + compute_s
    print(f"sequential    {seq:7.2f} s/step  ({b / seq:6.1f} samples/s)")
    print(
        f"overlapped    {max(data_s, compute_s):7.2f} s/step  "
        f"({b / max(data_s, compute_s):6.1f} samples/s, data in a worker on another core)"
    )


if __name__ == "__main__":
    main()
