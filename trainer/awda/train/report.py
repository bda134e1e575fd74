"""`awda report RUN`: the offline figures of a run beside two policies that need no model.

On fixed, unaugmented pairs of the validation split (new variations of training tasks)
and of the eval pool (held-out tasks, monitoring only), for the newest checkpoint:
- the interaction point's error: median, within 5 and 10 cm, split into the image-plane
  error (px at the model's input size) and the depth error (cm along the optical axis);
- the same for "copy-demo" (the demo's own interaction point, as if the new scene were
  the demo's) and "mean plan" (one point for every input: the training targets' mean);
- the plan spread: how far the predicted points spread across pairs against the ground
  truth's; a model that ignores its inputs spreads ~0 cm (the collapse seen before);
- the demo-path readout's per-frame tool-point error.
It writes RUN/report.md and RUN/learning_curve.png (validation figures against minutes).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

import torch

WITHIN = (0.05, 0.10)


def spread_cm(points: torch.Tensor) -> float:
    """Root-mean-square distance of [N, 3] points from their mean, in cm."""
    return 100.0 * (points - points.mean(0)).norm(dim=-1).pow(2).mean().sqrt().item()


def point_errors(
    pred: torch.Tensor, gt: torch.Tensor, camera: torch.Tensor, size: int
) -> dict[str, float]:
    """Errors of predicted points [N, 3] against gt [N, 3]: metres, px and depth."""
    from awda.model.waypoints import project

    err = (pred - gt).norm(dim=-1)
    p = project(pred.double().unsqueeze(1), camera)[:, 0]
    g = project(gt.double().unsqueeze(1), camera)[:, 0]
    px = ((p[:, :2] - g[:, :2]) * size / 2).norm(dim=-1)
    out = {"median_cm": 100 * err.median().item()}
    out |= {f"within_{int(w * 100)}cm": (err < w).float().mean().item() for w in WITHIN}
    out["image_px"] = px.median().item()
    dw = p[:, 2] - g[:, 2]
    out["depth_cm"] = 100 * dw.abs().median().item()
    # signed: a plan that sits too near the camera as a whole shows here, not in the median
    out["depth_bias_cm"] = 100 * dw.mean().item()
    out["spread_cm"] = spread_cm(pred)
    return out


@torch.no_grad()
def split_figures(model: Any, cfg: Any, split: str, pairs: int, mean_point: torch.Tensor) -> dict:
    """{policy: figures} on `pairs` fixed pairs of `split`."""
    from awda.model.net import select_head
    from awda.model.waypoints import SETS
    from awda.train.loss import batch_point_loss, to_robot_frame
    from awda.train.metrics import predicted_interaction, tool_depth_error
    from awda.train.samples import FixedPairs, open_stores

    store, demos = open_stores(cfg)
    ds = FixedPairs(store, cfg, split, pairs, demo_store=demos)
    if not len(ds):
        return {}
    loader = torch.utils.data.DataLoader(ds, batch_size=cfg.batch_size)
    preds, gts, copies, cams, frame_err, frame_dw = [], [], [], [], [], []
    for batch in loader:
        out = model(batch["demo"].float() / 255.0, batch["obs"].float() / 255.0, everything=True)
        plan = select_head(out["plan"], batch["head"])
        a, b = SETS[-1]
        pts = to_robot_frame(plan[:, a:b], batch["camera"])
        # where the plan grasps: the waypoint before the first "on" one under the paper's
        # timing, that waypoint itself with `attr_from: start`
        preds.append(predicted_interaction(pts, before_on=cfg.loss.attr_from == "end"))
        gts.append(batch["interaction"])
        copies.append(batch["demo_interaction"])
        cams.append(batch["camera"])
        if "points" in out:
            _, dist = batch_point_loss(out["points"], batch, cfg.loss)
            frame_err.append(dist[:, :-1].flatten())
            frame_dw.append(tool_depth_error(out["points"], batch).flatten())
    gt, cam, size = torch.cat(gts), torch.cat(cams), cfg.model.image_size
    figures = {
        "model": point_errors(torch.cat(preds), gt, cam, size),
        "copy-demo": point_errors(torch.cat(copies), gt, cam, size),
        "mean plan": point_errors(mean_point.expand_as(gt), gt, cam, size),
        "ground truth": {"spread_cm": spread_cm(gt)},
    }
    if frame_err:
        e, dw = torch.cat(frame_err), torch.cat(frame_dw)
        figures["model"]["demo_tool_point_median_cm"] = 100 * e.median().item()
        figures["model"]["demo_tool_depth_median_cm"] = 100 * dw.abs().median().item()
        figures["model"]["demo_tool_depth_bias_cm"] = 100 * dw.mean().item()
    figures["pairs"] = len(ds)
    return figures


def training_mean_point(cfg: Any, pairs: int = 200) -> torch.Tensor:
    """The mean interaction point of the training split's targets (the mean-plan policy)."""
    from awda.train.samples import FixedPairs, interaction_point, open_stores

    store, demos = open_stores(cfg)
    ds = FixedPairs(store, cfg, "train", pairs, demo_store=demos)
    points = torch.stack([torch.from_numpy(interaction_point(store.load(t))) for _, t in ds.pairs])
    return points.mean(0)


def learning_curve(run: Path, out: Path, before_on: bool = True) -> None:
    """PNG: val/eval interaction point within 10 cm (solid; the waypoint before the first
    "on" with `before_on`, else that waypoint) and soft-DTW / 2 (thin) against training
    minutes; drawn with Pillow (no plotting library in the pins)."""
    from PIL import Image, ImageDraw

    minutes = _minutes_by_step(run / "train.csv")
    series = {}
    for split, colour in (("val", (30, 100, 200)), ("eval", (220, 90, 30))):
        rows = _rows(run / f"{split}.csv")
        x = [minutes.get(int(r["step"]), 0.0) for r in rows]
        key = "within_10cm_before_on" if before_on else "within_10cm"
        series[split] = (colour, x, [float(r[key]) for r in rows])
        series[f"{split} sdtw/2"] = (colour, x, [float(r["soft_dtw"]) / 2 for r in rows])
    w, h, pad = 640, 360, 48
    img = Image.new("RGB", (w, h), "white")
    d = ImageDraw.Draw(img)
    xmax = max([max(x, default=0.0) for _, x, _ in series.values()] + [1.0])
    d.rectangle((pad, pad // 2, w - pad // 2, h - pad), outline="black")

    def xy(x: float, y: float) -> tuple[float, float]:
        y = min(max(y, 0.0), 1.0)
        return pad + (w - 1.5 * pad) * x / xmax, h - pad - (h - 1.5 * pad) * y

    for k in range(6):
        d.text((4, xy(0, k / 5)[1] - 6), f"{k / 5:.1f}", fill="black")
        d.text((xy(xmax * k / 5, 0)[0] - 8, h - pad + 6), f"{xmax * k / 5:.0f}", fill="black")
    for name, (colour, x, y) in series.items():
        if len(x) > 1:
            d.line(
                [xy(a, b) for a, b in zip(x, y, strict=True)],
                fill=colour,
                width=1 if "sdtw" in name else 3,
            )
    d.text(
        (pad + 6, pad // 2 + 4),
        "within 10 cm (thick), soft-DTW/2 (thin): val blue, eval orange",
        fill="black",
    )
    d.text((w // 2 - 40, h - 18), "training minutes", fill="black")
    img.save(out)


def _rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def _minutes_by_step(path: Path) -> dict[int, float]:
    out = {0: 0.0}
    for r in _rows(path):
        if r.get("minutes"):
            out[int(r["step"])] = float(r["minutes"])
    return out


FIELDS = [
    ("median_cm", "median (cm)", "{:.1f}"),
    ("within_5cm", "within 5 cm", "{:.2f}"),
    ("within_10cm", "within 10 cm", "{:.2f}"),
    ("image_px", "image (px)", "{:.1f}"),
    ("depth_cm", "depth (cm)", "{:.1f}"),
    ("depth_bias_cm", "depth mean (cm, + too deep)", "{:+.1f}"),
    ("spread_cm", "spread (cm)", "{:.1f}"),
]


def to_markdown(
    run: Path, ckpt: Path, step: int, figures: dict[str, dict], weights: str = "raw"
) -> str:
    """The report as Markdown tables, one per split."""
    from awda.train.select import selection_line

    head = f"checkpoint `{ckpt.name}` (step {step}, {weights} weights)"
    chosen = selection_line(run, step)
    lines = [f"# Report: {run}", "", head, ""] + ([chosen, ""] if chosen else [])
    for split, fig in figures.items():
        if not fig:
            continue
        lines += [f"## {split}: interaction point on {fig['pairs']} fixed pairs", ""]
        lines += ["| policy | " + " | ".join(h for _, h, _ in FIELDS) + " |"]
        lines += ["|---|" + "---|" * len(FIELDS)]
        for policy in ("model", "copy-demo", "mean plan", "ground truth"):
            vals = fig[policy]
            cells = [fmt.format(vals[k]) if k in vals else "" for k, _, fmt in FIELDS]
            lines.append(f"| {policy} | " + " | ".join(cells) + " |")
        if "demo_tool_point_median_cm" in fig["model"]:
            lines += [
                "",
                f"demo frames' tool point (read by the model): median error "
                f"{fig['model']['demo_tool_point_median_cm']:.1f} cm; its depth: median "
                f"|error| {fig['model']['demo_tool_depth_median_cm']:.1f} cm, "
                f"mean {fig['model']['demo_tool_depth_bias_cm']:+.1f} cm "
                "(+ = too deep)",
            ]
        lines.append("")
    lines += ["![learning curve](learning_curve.png)", ""]
    return "\n".join(lines)


def write_report(
    run: str | Path,
    checkpoint: str | Path | None = None,
    pairs: int = 120,
    weights: str = "auto",
    out: str | Path | None = None,
) -> Path:
    """Evaluate the run's newest (or given) checkpoint, with `weights` as export takes
    them (train/select.py); writes `out` (default <run>/report.md) and returns its path."""
    from awda.model.net import WaypointNet
    from awda.train.averaging import run_weights
    from awda.train.checkpoint import list_checkpoints
    from awda.train.config import load_config
    from awda.train.select import resolve_weights

    run = Path(run)
    cfg = load_config(str(run / "config.yaml")).resolved()
    ckpt = Path(checkpoint) if checkpoint else list_checkpoints(run / "checkpoints")[-1]
    state = torch.load(ckpt, map_location="cpu", weights_only=True)
    model = WaypointNet(cfg.model)
    weights = resolve_weights(run, state, weights)
    model.load_state_dict(run_weights(state, weights))
    model.eval()
    mean_point = training_mean_point(cfg)
    figures = {s: split_figures(model, cfg, s, pairs, mean_point) for s in ("val", "eval")}
    learning_curve(run, run / "learning_curve.png", before_on=cfg.loss.attr_from == "end")
    path = Path(out) if out else run / "report.md"
    path.write_text(to_markdown(run, ckpt, int(state["step"]), figures, weights))
    return path


def cmd_report(args: argparse.Namespace) -> int:
    path = write_report(args.run, args.checkpoint, args.pairs, args.weights, args.out)
    print(path.read_text())
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `awda report`."""
    p = subparsers.add_parser("report", help="offline figures of a run beside no-model baselines")
    p.add_argument("run", help="training run folder")
    p.add_argument("--checkpoint", default=None, help="default: the newest")
    from awda.train.averaging import WEIGHTS

    p.add_argument("--weights", choices=WEIGHTS, default="auto")
    p.add_argument("--out", default=None, help="default: <run>/report.md")
    p.add_argument("--pairs", type=int, default=120, help="fixed pairs per split")
    p.set_defaults(func=cmd_report)
