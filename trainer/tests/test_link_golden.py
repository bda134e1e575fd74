"""The Python mirror against the golden vectors that awda-schema (Rust) writes."""

import json
from pathlib import Path

import pytest
import tomllib

from awda.link import decode_frame, encode_frame, limits
from awda.link.manifest import Manifest, read_manifest, write_manifest
from awda.link.messages import MESSAGE
from awda.link.profile import profile_to_toml, read_profile, write_profile

GOLDEN = Path(__file__).resolve().parents[2] / "tests" / "golden" / "schema"
DESCRIPTION = json.loads((GOLDEN / "messages.json").read_text())
CASES = DESCRIPTION["messages"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_encoding_the_description_gives_the_stored_bytes(case):
    msg = MESSAGE.from_json(case["message"])
    stored = (GOLDEN / case["file"]).read_bytes()
    assert encode_frame(msg) == stored
    assert stored.hex() == case["frame_hex"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_decoding_the_stored_bytes_gives_the_message(case):
    msg = decode_frame((GOLDEN / case["file"]).read_bytes())
    assert msg == MESSAGE.from_json(case["message"])
    assert MESSAGE.to_json(msg) == case["message"]


def test_every_message_kind_is_covered():
    kinds = {next(iter(c["message"])) for c in CASES}
    assert len(kinds) == DESCRIPTION["limits"]["message_kinds"] == len(MESSAGE.variants)


def test_limits_match_rust():
    assert DESCRIPTION["protocol_version"] == limits.PROTOCOL_VERSION
    for key, value in DESCRIPTION["limits"].items():
        if key != "message_kinds":
            assert getattr(limits, key.upper()) == value, key


def test_manifest_reads_and_writes_like_rust(tmp_path):
    golden = json.loads((GOLDEN / "manifest.json").read_text())
    manifest = read_manifest(GOLDEN / "manifest.json")
    assert manifest.to_dict() == golden
    write_manifest(tmp_path / "m.json", manifest)
    assert json.loads((tmp_path / "m.json").read_text()) == golden


def test_manifest_refuses_bad_files(tmp_path):
    golden = json.loads((GOLDEN / "manifest.json").read_text())
    for broken in (
        {**golden, "schema_version": 99},
        {k: v for k, v in golden.items() if k != "camera"},
        {**golden, "surprise": 1},
        {**golden, "model_id": "x" * 65},
    ):
        (tmp_path / "bad.json").write_text(json.dumps(broken))
        with pytest.raises(ValueError, match="bad.json"):
            read_manifest(tmp_path / "bad.json")
    assert Manifest.from_dict(golden) == read_manifest(GOLDEN / "manifest.json")


def test_profile_reads_and_writes_like_rust(tmp_path):
    golden = tomllib.loads((GOLDEN / "robot_profile.toml").read_text())
    shipped = read_profile(GOLDEN.parents[2] / "profiles" / "metaworld-sawyer.toml")
    assert read_profile(GOLDEN / "robot_profile.toml") == shipped
    assert tomllib.loads(profile_to_toml(shipped)) == golden
    write_profile(tmp_path / "p.toml", shipped)
    assert read_profile(tmp_path / "p.toml") == shipped


def test_profile_older_than_the_support_fields_loads_with_defaults(tmp_path):
    text = (GOLDEN.parents[2] / "profiles" / "metaworld-sawyer.toml").read_text()
    keep = ("support_fraction", "support_band", "max_component_fraction")
    old = "\n".join(line for line in text.splitlines() if not line.startswith(keep))
    (tmp_path / "old.toml").write_text(old + "\n")
    depth = read_profile(tmp_path / "old.toml").depth
    assert (depth.support_fraction, depth.max_component_fraction) == (0.0, 1.0)
    assert depth.support_band == pytest.approx(0.01)


def test_a_manifest_from_before_attributes_from_reads_as_the_papers_timing():
    from awda.link.manifest import AttributeTiming

    golden = json.loads((GOLDEN / "manifest.json").read_text())
    older = {k: v for k, v in golden.items() if k != "attributes_from"}
    assert Manifest.from_dict(older).attributes_from is AttributeTiming.END
    start = Manifest.from_dict({**golden, "attributes_from": "start"})
    assert start.attributes_from is AttributeTiming.START
    assert start.to_dict()["attributes_from"] == "start"
