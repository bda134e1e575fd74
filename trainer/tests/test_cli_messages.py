"""Every `awda` command's common mistakes end in a one-line message saying what is
missing and how to make it, with a failure status and never a Python traceback."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "metaworld-cpu.onnx"


def _run(args: list[str], cwd: Path, env: dict[str, str] | None = None) -> tuple[int, str]:
    full = {k: v for k, v in os.environ.items() if k not in ("AWDA_RUN", "AWDA_DEBUG")}
    full["PYTHONPATH"] = str(REPO / "trainer")
    full.update(env or {})
    out = subprocess.run(
        [sys.executable, "-m", "awda.cli", *args],
        cwd=cwd,
        env=full,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return out.returncode, out.stdout + out.stderr


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("cli")
    (d / "empty").mkdir()
    fake = d / "awda-run"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    shutil.copy(MODEL, d / "no-manifest.onnx")
    return d


# (name, arguments with {w} for the work folder, env, fragments the message must hold)
CASES = [
    (
        "eval: the obvious first command, without an eval pool",
        "eval --model {model} --tasks heldout --out {w}/out/x --runtime {w}/awda-run",
        ["no eval pool at data/metaworld-small", "awda data metaworld --split eval"],
    ),
    (
        "eval: a model that is not there",
        "eval --model {w}/missing.onnx --tasks heldout --out {w}/out/x --runtime {w}/awda-run",
        ["no model at", "missing.onnx", "make train"],
    ),
    (
        "eval: a model without its manifest",
        "eval --model {w}/no-manifest.onnx --tasks heldout --out {w}/out/x --runtime {w}/awda-run",
        ["no manifest", "no-manifest.onnx.manifest.json", "awda export"],
    ),
    (
        "eval: an unknown task",
        "eval --model {model} --tasks button-pres --out {w}/out/x --runtime {w}/awda-run",
        ["unknown task 'button-pres-v3'", "button-press-v3"],
    ),
    (
        "eval: awda-run not built",
        "eval --model {model} --tasks heldout --out {w}/out/x --runtime {w}/missing/awda-run",
        ["awda-run", "cargo build --release -p awda-run"],
    ),
    (
        "eval: a training run without checkpoints",
        "eval --run {w}/empty --checkpoints 1 --tasks heldout --out {w}/out/x"
        " --runtime {w}/awda-run",
        ["no checkpoints", "awda train"],
    ),
    (
        "demo: a model that is not there",
        "demo --model {w}/missing.onnx --out {w}/out/demo",
        ["no model", "make train"],
    ),
    (
        "golden: a model that is not there",
        "golden --model {w}/missing.onnx",
        ["no model", "missing.onnx"],
    ),
    (
        "predict: a model that is not there",
        "predict --model {w}/missing.onnx --demo {w}/d --image {w}/i.png --camera {w}/c.json"
        " --out {w}/out/p --runtime {w}/awda-run",
        ["no model at", "missing.onnx"],
    ),
    (
        "predict: a demo that is not there",
        "predict --model {model} --demo {w}/d --image {w}/i.png --camera {w}/c.json"
        " --out {w}/out/p --runtime {w}/awda-run",
        ["no demo", "/d"],
    ),
    (
        "export: a run folder that is not there",
        "export --run {w}/no-run",
        ["no training run at", "awda train"],
    ),
    (
        "train: an unknown preset",
        "train --preset bogus --run-dir {w}/run",
        ["no training preset 'bogus'"],
    ),
    (
        "data check: a root that is not there",
        "data check {w}/no-data",
        ["no data set at", "awda data metaworld"],
    ),
    (
        "data remine: a root that is not there",
        "data remine {w}/no-data",
        ["no data set at"],
    ),
    (
        "data metaworld: an unknown task",
        "data metaworld --split train --tasks rech --out {w}/data",
        ["unknown task 'rech'", "reach-v3"],
    ),
    (
        "viz data: a root that is not there",
        "viz data {w}/no-data --out {w}/out/v",
        ["no data set at"],
    ),
    (
        "link dump: a file that is not there",
        "link dump {w}/no-stream.bin",
        ["no-stream.bin"],
    ),
]


@pytest.mark.parametrize(("name", "args", "fragments"), CASES, ids=[c[0] for c in CASES])
def test_a_common_mistake_gets_a_message_not_a_traceback(
    work: Path,
    name: str,
    args: str,
    fragments: list[str],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from awda.cli import main

    monkeypatch.chdir(work)  # relative defaults (data/metaworld-small) are absent here
    monkeypatch.delenv("AWDA_RUN", raising=False)
    monkeypatch.delenv("AWDA_DEBUG", raising=False)
    code = main(args.format(w=work, model=MODEL).split())  # an exception fails the test
    out = capsys.readouterr()
    text = out.out + out.err
    assert code != 0, f"{name}: exit status 0\n{text}"
    for f in fragments:
        assert f in text, f"{name}: {f!r} not in:\n{text}"


@pytest.mark.parametrize("case", [0, 4], ids=["eval without an eval pool", "awda-run not built"])
def test_the_real_command_prints_no_traceback(work: Path, case: int) -> None:
    name, args, fragments = CASES[case]
    code, text = _run(args.format(w=work, model=MODEL).split(), cwd=work)
    assert "Traceback" not in text, f"{name}:\n{text}"
    assert code == 2, f"{name}: exit status {code}\n{text}"
    for f in fragments:
        assert f in text, f"{name}: {f!r} not in:\n{text}"
