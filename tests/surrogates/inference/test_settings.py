"""InferenceSettings: how a field row runs its surrogate (cache suffix, report words, flags)."""

import argparse

import pytest

from surrogates.inference.settings import InferenceSettings


def test_every_setting_has_its_own_cache_suffix_and_the_defaults_none():
    assert InferenceSettings(cpu_kernels=True).cache_suffix() == ""
    suffixes = [
        InferenceSettings(device="cuda:0", cpu_kernels=True),
        InferenceSettings(precision="bf16-mixed", cpu_kernels=True),
        InferenceSettings(cpu_kernels=False),
        InferenceSettings(impose_slices=True, cpu_kernels=True),
        InferenceSettings(symmetry=("z",), cpu_kernels=True),
        InferenceSettings(symmetry=("z", "y"), cpu_kernels=True),
    ]
    keys = [s.cache_suffix() for s in suffixes]
    assert keys == ["-cuda0-fp32", "-bf16-mixed", "-plain-torch", "-slices", "-mirrorz", "-mirrory-mirrorz"]


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match=r"eval.precision='16': expected"):
        InferenceSettings(precision="16")
    with pytest.raises(ValueError, match=r"eval.symmetry=\['x'\]: unknown plane"):
        InferenceSettings(symmetry=["x"])


def test_the_report_words_name_what_changes_the_field():
    assert InferenceSettings().changes() == []
    words = InferenceSettings(precision="bf16-mixed", impose_slices=True, symmetry=("z",)).changes()
    assert words == [
        "the generators under bf16-mixed autocast",
        "each volume's axis planes set to its slice model's (eval.impose_slices)",
    ]  # the mirror planes are said by the report with the conditions they held at


def test_flags_round_trip_and_bad_ones_are_named():
    ap = argparse.ArgumentParser()
    InferenceSettings.add_flags(ap)
    s = InferenceSettings.from_flags(ap.parse_args(["--impose-slices", "--symmetry", "z, y"]))
    assert s == InferenceSettings("cpu", "32", True, ("y", "z"))
    assert InferenceSettings.from_flags(ap.parse_args([])) == InferenceSettings()
    with pytest.raises(ValueError, match=r"--symmetry=\['x'\]: unknown plane"):
        InferenceSettings.from_flags(ap.parse_args(["--symmetry", "x"]))
