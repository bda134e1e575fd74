"""CI's outcome checks (`python -m awda.eval.checks`) on made-up results rows: each
check passes the good row and names what is wrong with a bad one."""

from __future__ import annotations

import copy

import pytest

from awda.eval import results
from awda.eval.checks import check_rows, contains_in_order, main, primitive_sequence

WORKSPACE = ([-0.5, 0.35, 0.0], [0.5, 1.0, 0.45])


def _row(episode: int = 0) -> dict:
    return {
        "model": "oracle",
        "mode": "oracle",
        "task": "pick-place-wall-v3",
        "episode": episode,
        "success": True,
        "failure": None,
        "steps": 120,
        "plan": [
            {"position": [0.0, 0.6, 0.2], "attributes": 0, "clamped": False},
            {"position": [0.1, 0.7, 0.02], "attributes": 1, "clamped": False},
            {"position": [0.2, 0.8, 0.3], "attributes": 0, "clamped": False},
        ],
        "trace": [
            ["Move", 0, "Running", 0, 10],
            ["Hold", 0, "Holding:depth", 10, 1],
            ["Grasp", 1, "Running", 11, 60],
            ["Carry", 2, "Running", 71, 20],
            ["Release", 2, "Running", 91, 20],
        ],
    }


def _check(rows: list[dict], **kw) -> list[str]:
    return check_rows(rows, kw.pop("episodes", len(rows)), workspace=WORKSPACE, **kw)


def test_sequences() -> None:
    assert primitive_sequence(_row()) == ["Move", "Grasp", "Carry", "Release"]
    assert contains_in_order(["Move", "Grasp", "Carry", "Release"], ["Grasp", "Release"])
    assert not contains_in_order(["Release", "Move", "Grasp"], ["Grasp", "Release"])
    assert not contains_in_order(["Move", "Grasp"], ["Grasp", "Release"])


def test_a_good_row_passes() -> None:
    assert _check([_row(0), _row(1)], success=True, primitives=["Grasp", "Release"]) == []


def _bad(change) -> dict:  # noqa: ANN001
    r = copy.deepcopy(_row())
    change(r)
    return r


@pytest.mark.parametrize(
    "row,kw,says",
    [
        (_bad(lambda r: r.update(failure="runtime_crash", success=False)), {}, "fault"),
        (_bad(lambda r: r.update(failure="bridge_error", success=False)), {}, "fault"),
        (
            _bad(lambda r: r.update(failure="grasp_failed", success=False)),
            {"success": True},
            "failed",
        ),
        (_bad(lambda r: r["trace"].pop()), {"primitives": ["Grasp", "Release"]}, "lack"),
        (_bad(lambda r: r["plan"][1]["position"].__setitem__(2, -0.05)), {}, "outside"),
        (_bad(lambda r: r["plan"][2]["position"].__setitem__(0, 0.6)), {}, "outside"),
        (_bad(lambda r: r["plan"][0].update(clamped=True)), {"unclamped": True}, "clamped"),
        (_bad(lambda r: r.update(plan=[])), {}, "no plan"),
    ],
)
def test_a_bad_row_is_named(row, kw, says) -> None:
    problems = _check([row], **kw)
    assert len(problems) == 1 and says in problems[0], problems


def test_what_is_no_failure_unless_asked() -> None:
    row = _bad(lambda r: r.update(failure="target_not_reached", success=False))
    assert _check([row]) == []  # a failed task, without --success
    assert _check([_bad(lambda r: r["plan"][0].update(clamped=True))]) == []  # clamped inside


def test_the_episode_count() -> None:
    assert "1 episodes, expected 2" in _check([_row()], episodes=2)[0]


def test_command_line(tmp_path, capsys) -> None:
    for r in (_row(0), _row(1)):
        results.append_row(tmp_path / "episodes.jsonl", r)
    argv = [str(tmp_path), "--episodes", "2", "--success", "--primitives", "Grasp,Release"]
    assert main(argv + ["--workspace", "profiles/metaworld-sawyer.toml"]) == 0
    assert "checks passed" in capsys.readouterr().out
    assert main([str(tmp_path), "--episodes", "3"]) == 1
    assert main(argv[:3] + ["--primitives", "Release,Grasp"]) == 1
    assert "lack Release -> Grasp" in capsys.readouterr().err
