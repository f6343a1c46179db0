"""Whole or absent: the one atomic-write helper every command writes through."""

from __future__ import annotations

import os

import pytest

from hubowalk.atomic import atomic_open, atomic_path


def test_a_finished_write_replaces_the_file_and_leaves_nothing_beside_it(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    with atomic_open(target, "w") as fh:
        fh.write("new\n")
        assert target.read_text() == "old\n"        # the old file until the end
    assert target.read_text() == "new\n"
    assert os.listdir(tmp_path) == ["out.csv"]
    assert (target.stat().st_mode & 0o777) == 0o666 & ~_umask()


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "fig.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_path(target, suffix=".png") as tmp:
            with open(tmp, "wb") as fh:
                fh.write(b"half")
            raise RuntimeError("the writer failed")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["fig.png"]


def test_a_directory_that_does_not_exist_is_an_oserror_before_any_work(tmp_path):
    with pytest.raises(OSError):
        with atomic_open(tmp_path / "no" / "x.csv", "w"):
            raise AssertionError("never reached")


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
