"""The evaluation loop end to end against the fake runtime (oracle mode, short episodes):
results JSONL, resume, summary, pictures, and a runtime killed mid-episode."""

from __future__ import annotations

import json
from pathlib import Path

from awda.eval.evaluate import evaluate
from awda.eval.results import read_rows
from awda.eval.runtime_process import DEFAULT_PROFILE


def _eval(out: Path, runtime: str, episodes: int, video_every: int = 0) -> dict:
    return evaluate(
        models=[],
        oracle=True,
        tasks=["button-press-v3"],
        episodes=episodes,
        seed=0,
        workers=1,
        out=out,
        data_root=None,
        runtime=runtime,
        profile=str(DEFAULT_PROFILE),
        max_steps=40,
        image_size=64,
        oracle_iters=10,
        timeouts={"step": 3.0},
        log=lambda _s: None,
        video_every=video_every,
    )


def test_loop_results_resume_summary_pictures(tmp_path, fake_runtime, monkeypatch):
    monkeypatch.setenv("FAKE_FAULT", "kill:5")  # every runtime dies at step 5
    out = tmp_path / "eval"
    summary = _eval(out, fake_runtime, 1)
    rows = read_rows(out / "episodes.jsonl")
    assert len(rows) == 1
    r = rows[0]
    assert r["failure"] == "runtime_crash" and r["steps"] == 5 and not r["success"]
    assert len(r["plan"]) == 5 and r["oracle_loss"] is not None
    assert r["expert"]["success"] and (out / r["picture"]).exists()
    assert summary["oracle"]["tasks"]["button-press-v3"]["episodes"] == 1

    monkeypatch.setenv("FAKE_FAULT", "")
    summary = _eval(out, fake_runtime, 2, video_every=10)  # resumes: only episode 1 runs
    rows = read_rows(out / "episodes.jsonl")
    assert [x["episode"] for x in rows] == [0, 1]
    assert rows[1]["failure"] in ("ran_out_of_steps", "target_not_reached", None)
    assert rows[1]["steps"] > 5 and rows[1]["trace"]
    data = json.loads((out / "summary.json").read_text())
    assert data["summary"]["oracle"]["episodes"] == 2
    md = (out / "summary.md").read_text()
    assert "button-press-v3" in md and "0.48" in md and "v2" in md
    index = (out / "pictures" / "index.md").read_text()
    assert "[png]" in index and "[gif]" in index and (out / rows[1]["video"]).exists()
    assert "video" not in rows[0]


def test_bad_profile_with_workers_is_an_error_not_a_hang(tmp_path, fake_runtime):
    """A worker pool replaces a worker whose set-up raises, forever: the profile the
    workers would reject must be rejected before the pool starts."""
    import pytest

    from awda.eval.episodes import EpisodeSpec
    from awda.eval.runner import RunSettings, run_episodes

    bad = tmp_path / "bad.toml"
    bad.write_text(Path(DEFAULT_PROFILE).read_text().replace("[grasp]", "[grasp]\nnope = 1"))
    s = RunSettings(
        runtime=fake_runtime,
        profile=str(bad),
        model=None,
        model_id="oracle",
        mode="oracle",
        image_size=64,
        out=str(tmp_path / "out"),
    )
    spec = EpisodeSpec("button-press-v3", 0, 0, None, None)
    with pytest.raises(ValueError, match="not a valid robot profile"):
        run_episodes([spec], s, workers=2, on_row=lambda _r: None)


def test_a_folder_resumes_only_with_the_runtime_and_profile_that_ran_it(tmp_path, fake_runtime):
    import pytest

    from awda.eval.evaluate import check_setup
    from awda.eval.results import append_row

    out = tmp_path / "eval"
    out.mkdir()
    check_setup(out, fake_runtime, DEFAULT_PROFILE)
    other = tmp_path / "other.toml"
    other.write_text(Path(DEFAULT_PROFILE).read_text() + "\n# changed\n")
    check_setup(out, fake_runtime, str(other))  # no episodes yet: the new setup is taken
    row = {"model": "oracle", "mode": "oracle", "task": "reach-v3", "episode": 0}
    append_row(out / "episodes.jsonl", row)
    check_setup(out, fake_runtime, str(other))  # the same setup resumes
    with pytest.raises(ValueError, match="another profile"):
        check_setup(out, fake_runtime, DEFAULT_PROFILE)
    rebuilt = tmp_path / "awda-run-rebuilt"
    rebuilt.write_bytes(Path(fake_runtime).read_bytes() + b"\n")
    with pytest.raises(ValueError, match="another runtime: pass a new --out"):
        check_setup(out, str(rebuilt), str(other))
