"""Task names from a command line, as the families spell them."""

from __future__ import annotations

from awda.families import registry


def test_a_bare_metaworld_name_gets_its_suffix_and_others_stay() -> None:
    assert registry.normalise("button-press") == "button-press-v3"
    assert registry.normalise("button-press-v3") == "button-press-v3"
    assert registry.normalise("pp-can-bin2") == "pp-can-bin2"
    assert "pp-can-bin2" in registry.all_tasks()
