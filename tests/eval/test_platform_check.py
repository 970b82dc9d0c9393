"""The platform fingerprint a remote worker compares with the driver's, and the pins in it."""

from __future__ import annotations

from pathlib import Path

import pytest

from hypertasr.io.platform import (
    PINNED_ENV,
    UNSET,
    PlatformMismatch,
    check_fingerprint,
    code_hash,
    fingerprint,
    fingerprint_differences,
    pinned_env,
    read_stage_pins,
)

ROOT = Path(__file__).resolve().parents[2]


def test_the_pinned_names_are_the_stage_commands_pins():
    assert sorted(PINNED_ENV) == sorted(read_stage_pins(ROOT / "dvc.yaml"))


def test_the_pins_travel_with_their_values(stage_pins, monkeypatch):
    assert pinned_env() == stage_pins
    monkeypatch.delenv("MKL_CBWR")
    assert "MKL_CBWR" not in pinned_env()
    assert fingerprint()["env MKL_CBWR"] == UNSET


def test_the_fingerprint_holds_the_class_the_lock_and_every_pin():
    fp = fingerprint()
    assert {"machine", "isa", "cpu_vendor", "lock_sha256", "code_sha256", "python"} <= set(fp)
    assert {f"env {k}" for k in PINNED_ENV} <= set(fp)
    assert len(fp["lock_sha256"]) == 64  # this checkout's requirements.lock was found


def test_the_code_hash_sees_a_changed_source_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.py").write_text("x = 1\n")
    before = code_hash(tmp_path)
    (tmp_path / "sub" / "m.py").write_text("x = 2\n")
    assert code_hash(tmp_path) != before and len(before) == 64


def test_differences_name_each_item():
    a = {"cpu_vendor": "GenuineIntel", "isa": "avx2", "lock_sha256": "x"}
    b = {"cpu_vendor": "AuthenticAMD", "isa": "avx2", "lock_sha256": "y"}
    assert fingerprint_differences(a, b) == ["cpu_vendor: driver 'GenuineIntel', worker 'AuthenticAMD'",
                                             "lock_sha256: driver 'x', worker 'y'"]
    assert fingerprint_differences(a, dict(a)) == []


def test_a_process_refuses_a_driver_of_another_platform(stage_pins, monkeypatch):
    driver = fingerprint()
    check_fingerprint(driver, "here")  # the same platform: no error
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    with pytest.raises(PlatformMismatch, match=r"^here refuses to run.*env OMP_NUM_THREADS: driver '1', worker '4'$"):
        check_fingerprint(driver, "here")
