"""Metrics print as the documents write them: AP in per cent, bytes as whole numbers."""

from latcoop.core.console import format_metric


def test_ap_in_per_cent_bytes_whole_and_the_rest_to_four_decimals():
    assert format_metric("test/ap@0.5", 0.75983) == "76.0 %"
    assert format_metric("val/ap@0.7/0-10m", 0.4) == "40.0 %"
    assert format_metric("test/bytes_per_message", 131072.0) == "131,072"
    assert format_metric("test/frames", 672.0) == "672"
    assert format_metric("test/skill_moving", 0.31649) == "0.3165"
