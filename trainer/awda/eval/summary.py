"""Success tables: per task and per report group of each family (for Meta-World easy /
hard / all / sweep-into), mean ± standard error, beside the paper's numbers
(docs/METHOD.md); a group none of whose tasks ran is left out of the tables. With one
checkpoint the error is over episodes; with several it is over the checkpoints' means, as
the paper reports it."""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from awda.families import registry
from awda.link.manifest import write_atomic

# Report groups, the paper's numbers and their caveats come from the families: each
# group is shown when any of its tasks ran.
GROUPS: dict[str, tuple[str, ...]] = registry.report_groups()
PAPER: dict[str, dict[str, float]] = registry.paper_numbers()
CAVEATS: tuple[tuple[str, str], ...] = registry.caveats()


def mean_se(values: list[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (sample std / sqrt(n); 0 for n < 2)."""
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    mu = sum(values) / n
    if n < 2:
        return mu, 0.0
    var = sum((v - mu) ** 2 for v in values) / (n - 1)
    return mu, math.sqrt(var / n)


def _group_over_episodes(per_task: dict[str, list[float]], tasks: tuple[str, ...]) -> tuple:
    """Mean of task means; error combined from the tasks' errors (independent episodes)."""
    stats = [mean_se(per_task[t]) for t in tasks if per_task.get(t)]
    if len(stats) < len(tasks):
        return float("nan"), float("nan")
    mu = sum(s[0] for s in stats) / len(stats)
    return mu, math.sqrt(sum(s[1] ** 2 for s in stats)) / len(stats)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """{mode: {tasks: {task: {...}}, groups: {...}, failures: {...}, checkpoints: [...]}}."""
    out: dict[str, Any] = {}
    by_mode: dict[str, list] = defaultdict(list)
    for r in rows:
        by_mode[r["mode"]].append(r)
    for mode, rs in sorted(by_mode.items()):
        models = sorted({r["model"] for r in rs})
        # per model, per task: 0/1 successes
        succ: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
        for r in rs:
            succ[r["model"]][r["task"]].append(float(bool(r["success"])))
        tasks = sorted({r["task"] for r in rs})
        entry: dict[str, Any] = {"checkpoints": models, "tasks": {}, "groups": {}}
        over = "episodes" if len(models) == 1 else "checkpoints"
        entry["error_over"] = over
        for t in tasks:
            if over == "episodes":
                mu, se = mean_se(succ[models[0]][t])
            else:
                mu, se = mean_se([mean_se(succ[m][t])[0] for m in models if succ[m][t]])
            n = sum(len(succ[m][t]) for m in models)
            entry["tasks"][t] = {"mean": mu, "se": se, "episodes": n}
        for g, members in GROUPS.items():
            if over == "episodes":
                mu, se = _group_over_episodes(succ[models[0]], members)
            else:
                vals = [_group_over_episodes(succ[m], members)[0] for m in models]
                mu, se = mean_se([v for v in vals if not math.isnan(v)])
            entry["groups"][g] = {"mean": mu, "se": se, "paper": PAPER.get(g)}
        entry["per_checkpoint"] = {
            m: {g: _group_over_episodes(succ[m], members)[0] for g, members in GROUPS.items()}
            for m in models
        }
        entry["failures"] = dict(Counter(r["failure"] or "success" for r in rs))
        entry["episodes"] = len(rs)
        entry["grasps_redone"] = _redone(rs)
        entry["detail"] = {t: _task_detail([r for r in rs if r["task"] == t]) for t in tasks}
        steps = [r["steps"] for r in rs if r["success"]]
        entry["mean_steps_success"] = sum(steps) / len(steps) if steps else None
        out[mode] = entry
    return out


def _runtime_count(row: dict[str, Any], key: str) -> int:
    """A count from the runtime's episode summary (0 where the record has none)."""
    return (row.get("summary") or {}).get(key, 0)


def _median(values: Iterable[float | None]) -> float | None:
    """The upper median of the values that are not None; None when there are none."""
    v = sorted(x for x in values if x is not None)
    return v[len(v) // 2] if v else None


def _task_detail(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One task's episodes: median steps of the successes, failures by reason, primitives
    aborted, the oracle's median fit loss (oracle rows), the scripted expert's successes
    in the same variations (and this policy's among those), the first failure's picture."""
    expert = [r for r in rows if (r.get("expert") or {}).get("success")]
    failed = [r for r in rows if not r["success"]]
    return {
        "median_steps": _median(r["steps"] for r in rows if r["success"]),
        "failures": dict(Counter(r["failure"] for r in failed)),
        "aborts": sum(_runtime_count(r, "aborts") for r in rows),
        "fit_loss": _median(r.get("oracle_loss") for r in rows),
        "fit_cm": _median(r.get("oracle_fit_cm") for r in rows),
        "expert": [len(expert), len(rows), sum(bool(r["success"]) for r in expert)],
        "picture": next((r["picture"] for r in failed if r.get("picture")), None),
    }


def _detail_lines(mode: str, detail: dict[str, dict[str, Any]]) -> list[str]:
    """The per-task table of one mode: why its episodes failed, and where to look."""
    lines = [
        "",
        f"Per task, {mode}: median steps of successes, failures, primitives aborted, "
        "median oracle fit loss and fit error (cm: 95th percentile of the expert path's "
        "distance to the plan's polyline), the expert's successes in the same variations (this "
        "policy's successes among them), first failing episode's picture",
        "",
        "| task | steps | failures | aborts | fit loss | fit cm | expert | picture |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for t, d in sorted(detail.items()):
        fails = ", ".join(f"{k} {v}" for k, v in sorted(d["failures"].items())) or "-"
        fit = "-" if d["fit_loss"] is None else f"{d['fit_loss']:.3f}"
        cm = "-" if d["fit_cm"] is None else f"{d['fit_cm']:.1f}"
        pic = f"[png]({d['picture']})" if d["picture"] else "-"
        steps = "-" if d["median_steps"] is None else str(d["median_steps"])
        ok, n, both = d["expert"]
        expert = f"{ok}/{n} ({both}/{ok})"
        row = f"| {t} | {steps} | {fails} | {d['aborts']} | {fit} | {cm} | {expert} | {pic} |"
        lines.append(row)
    return lines


def _redone(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Grasps the runtime redid (closed on nothing, or slipped), the episodes with any,
    and how many of those still succeeded (older records have no count: 0)."""
    counts = [(_runtime_count(r, "retries"), bool(r["success"])) for r in rows]
    return {
        "grasps": sum(n for n, _ in counts),
        "episodes": sum(1 for n, _ in counts if n),
        "succeeded": sum(1 for n, ok in counts if n and ok),
    }


def _fmt(mu: float, se: float) -> str:
    return "n/a" if math.isnan(mu) else f"{mu:.2f} ± {se:.2f}"


def _shown_groups(summary: dict[str, Any]) -> list[str]:
    """Groups with a member task in some mode (a Meta-World run shows no pick-place row)."""
    tasks = {t for m in summary.values() for t in m["tasks"]}
    return [g for g, members in GROUPS.items() if tasks & set(members)]


def to_markdown(summary: dict[str, Any], meta: dict[str, Any] | None = None) -> str:
    lines = ["# Held-out evaluation", ""]
    shown = _shown_groups(summary)
    for k, v in (meta or {}).items():
        lines.append(f"- {k}: {v}")
    modes = sorted(summary)
    if meta:
        lines.append("")
    lines += ["| task | " + " | ".join(modes) + " |", "|---|" + "---|" * len(modes)]
    tasks = sorted({t for m in modes for t in summary[m]["tasks"]})
    for t in tasks:
        cells = []
        for m in modes:
            s = summary[m]["tasks"].get(t)
            cells.append(f"{_fmt(s['mean'], s['se'])} (n={s['episodes']})" if s else "")
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| group | " + " | ".join(modes) + " | paper AWDA Full-1 | T-OSIL | OSVI-WM |",
        "|---|" + "---|" * (len(modes) + 3),
    ]
    for g in shown:
        cells = [
            _fmt(summary[m]["groups"][g]["mean"], summary[m]["groups"][g]["se"]) for m in modes
        ]
        p = PAPER.get(g) or {}
        paper = [f"{p[k]:g}" if k in p else "-" for k in ("awda_full1", "t_osil", "later_best")]
        lines.append(f"| {g} | " + " | ".join(cells + paper) + " |")
    for m in modes:
        per = summary[m].get("per_checkpoint", {})
        if len(per) > 1:
            lines += [
                "",
                f"{m}, per checkpoint:",
                "",
                "| checkpoint | " + " | ".join(shown) + " |",
                "|---|" + "---|" * len(shown),
            ]
            for ck, groups in per.items():
                cells = ["n/a" if math.isnan(groups[g]) else f"{groups[g]:.2f}" for g in shown]
                lines.append(f"| {ck} | " + " | ".join(cells) + " |")
    caveats = [c for g, c in CAVEATS if g in shown]
    lines += ["", *caveats, "", "Failure reasons:", ""]
    for m in modes:
        f = summary[m]["failures"]
        redone = summary[m].get("grasps_redone", {})
        again = (
            f"; grasps redone {redone['grasps']} in {redone['episodes']} episodes "
            f"({redone['succeeded']} of them succeeded)"
            if redone.get("grasps")
            else ""
        )
        lines.append(
            f"- {m} (errors over {summary[m]['error_over']}): "
            + ", ".join(f"{k} {v}" for k, v in sorted(f.items()))
            + again
        )
    for m in modes:
        lines += _detail_lines(m, summary[m].get("detail", {}))
    return "\n".join(lines) + "\n"


def write_summary(out: Path, rows: list[dict[str, Any]], meta: dict[str, Any]) -> dict:
    summary = summarise(rows)
    write_atomic(
        out / "summary.json",
        (json.dumps({"meta": meta, "summary": summary}, indent=1) + "\n").encode(),
    )
    write_atomic(out / "summary.md", to_markdown(summary, meta).encode())
    return summary
