"""Summary statistics, failure reasons and the results file."""

from __future__ import annotations

import json
import math

import numpy as np

from awda.eval.expert import Reference
from awda.eval.outcome import failure_reason
from awda.eval.results import append_row, done_keys, read_rows, repair_tail
from awda.eval.summary import mean_se, summarise, to_markdown


def _row(model: str, task: str, ep: int, ok: bool) -> dict:
    return {
        "model": model,
        "mode": "model",
        "task": task,
        "episode": ep,
        "success": ok,
        "steps": 10,
        "failure": None if ok else "ran_out_of_steps",
    }


def test_mean_se():
    mu, se = mean_se([1, 0, 1, 0])
    assert mu == 0.5 and math.isclose(se, math.sqrt((4 * 0.25 / 3) / 4))
    assert mean_se([1.0]) == (1.0, 0.0)


def test_errors_over_episodes_then_over_checkpoints():
    rows = [_row("a", "button-press-v3", i, i % 2 == 0) for i in range(4)]
    rows += [_row("a", "pick-place-wall-v3", i, True) for i in range(4)]
    s = summarise(rows)["model"]
    assert s["error_over"] == "episodes"
    assert s["tasks"]["button-press-v3"]["mean"] == 0.5
    easy = s["groups"]["easy"]
    assert easy["mean"] == 0.75 and easy["paper"]["awda_full1"] == 0.66
    assert math.isnan(s["groups"]["hard"]["mean"])
    rows += [_row("b", "button-press-v3", i, True) for i in range(4)]
    rows += [_row("b", "pick-place-wall-v3", i, True) for i in range(4)]
    s = summarise(rows)["model"]
    assert s["error_over"] == "checkpoints"
    bp = s["tasks"]["button-press-v3"]
    assert bp["mean"] == 0.75 and math.isclose(bp["se"], 0.25)
    assert s["per_checkpoint"]["b"]["easy"] == 1.0
    md = to_markdown(summarise(rows))
    assert "easy" in md and "per checkpoint" in md
    assert "| pick-place |" not in md  # no pick-place task ran


def test_pick_place_group_beside_the_paper():
    rows = [_row("a", "pp-can-bin2", i, i < 3) for i in range(4)]
    rows += [_row("a", "pp-can-bin3", i, i < 1) for i in range(4)]
    s = summarise(rows)["model"]
    pp = s["groups"]["pick-place"]
    assert pp["mean"] == 0.5 and pp["paper"] == {"awda_full1": 1.00, "t_osil": 0.10}
    md = to_markdown(summarise(rows))
    assert "| pick-place | 0.50 ± " in md and "| easy |" not in md and "robosuite" in md


def test_results_file_appends_resumes_and_survives_a_torn_line(tmp_path):
    path = tmp_path / "episodes.jsonl"
    append_row(path, _row("a", "t", 0, True))
    with open(path, "a") as f:
        f.write('{"model": "a", "mo')  # killed mid-write
    assert repair_tail(path) == ['{"model": "a", "mo']
    append_row(path, _row("a", "t", 1, False))
    assert [r["episode"] for r in read_rows(path)] == [0, 1]
    assert done_keys(path) == {("a", "model", "t", 0), ("a", "model", "t", 1)}
    # the torn line is gone from the file, not just skipped when read
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and all(json.loads(line) for line in lines)


def test_a_torn_line_left_inside_the_file_is_dropped_and_its_episode_reruns(tmp_path):
    path = tmp_path / "episodes.jsonl"
    append_row(path, _row("a", "t", 0, True))
    with open(path, "a") as f:
        f.write('{"model": "a", "mode": "model", "task": "t", "epi\n')  # an old repair
    append_row(path, _row("a", "t", 2, True))
    assert len(repair_tail(path)) == 1
    assert [json.loads(line)["episode"] for line in path.read_text().splitlines()] == [0, 2]
    assert repair_tail(path) == []  # nothing left to repair


def _ref(grasps: bool) -> Reference:
    tcp = np.linspace([0, 0.6, 0.2], [0, 0.8, 0.02], 20)
    attr = np.zeros((20, 1), np.uint8)
    if grasps:
        attr[10:] = 1
    return Reference(tcp=tcp, attributes=attr, success=True, object_start=np.array([0, 0.7, 0.02]))


def test_failure_reasons():
    ref = _ref(True)
    far = np.tile([0.3, 0.4, 0.3], (5, 1))
    obj = np.tile([0, 0.7, 0.02], (5, 1))
    assert failure_reason(True, far, obj, ref) is None
    assert failure_reason(False, far, obj, ref, "runtime_hang") == "runtime_hang"
    assert failure_reason(False, far, obj, ref) == "target_not_reached"
    near = np.tile(ref.interaction_point(), (5, 1))
    assert failure_reason(False, near, obj, ref) == "grasp_failed"
    lifted = obj.copy()
    lifted[2, 2] = 0.15  # lifted, then back on the table away from the fingers
    tcp = near.copy()
    tcp[3:] += [0, 0, 0.2]
    assert failure_reason(False, tcp, lifted, ref) == "object_dropped"
    assert failure_reason(False, near, obj, _ref(False)) == "target_not_reached"
    assert failure_reason(False, np.tile(_ref(False).tcp[-1], (5, 1)), obj, _ref(False)) == (
        "ran_out_of_steps"
    )


def test_repeated_episodes_count_once(tmp_path):
    from awda.eval.results import unique_rows

    path = tmp_path / "episodes.jsonl"
    for ok in (True, False):
        append_row(path, _row("a", "t", 0, ok))
    rows = unique_rows(path)
    assert len(rows) == 1 and rows[0]["success"] is True


def test_redone_grasps_are_counted_from_the_runtime_summaries():
    rows = [_row("a", "pick-place-wall-v3", i, i != 1) for i in range(3)]
    rows[0]["summary"] = {"retries": 2}
    rows[1]["summary"] = {"retries": 1}
    rows[2]["summary"] = {"aborts": 0}  # a record from before the count: none
    s = summarise(rows)
    assert s["model"]["grasps_redone"] == {"grasps": 3, "episodes": 2, "succeeded": 1}
    assert "grasps redone 3 in 2 episodes (1 of them succeeded)" in to_markdown(s)


def test_the_per_task_table_says_why_and_links_the_first_failure():
    rows = [_row("oracle", "sweep-v3", i, i == 0) for i in range(3)]
    for i, r in enumerate(rows):
        r.update(mode="oracle", steps=100 + i, oracle_loss=0.1 * i, picture=f"pictures/{i}.png")
        r["oracle_fit_cm"] = 1.0 + i
        r["summary"] = {"aborts": 1}
        r["expert"] = {"success": i < 2}  # the expert failed the third variation too
    rows[2]["failure"] = "object_dropped"
    s = summarise(rows)
    d = s["oracle"]["detail"]["sweep-v3"]
    assert d["median_steps"] == 100 and d["aborts"] == 3 and d["picture"] == "pictures/1.png"
    assert d["failures"] == {"ran_out_of_steps": 1, "object_dropped": 1}
    assert math.isclose(d["fit_loss"], 0.1)
    assert d["expert"] == [2, 3, 1]
    text = to_markdown(s)
    why = "object_dropped 1, ran_out_of_steps 1"
    row = f"| sweep-v3 | 100 | {why} | 3 | 0.100 | 2.0 | 2/3 (1/2) | [png](pictures/1.png) |"
    assert row in text
