"""Output files: no overwrite without force, clear errors, nothing half-written."""

from __future__ import annotations

import os

import pytest

from slipmj.outputs import (
    OutputError,
    atomic_output,
    check_output_path,
    partial_path,
    prepare_output_dir,
    write_text,
)


def test_refuses_to_overwrite_without_force(tmp_path):
    target = tmp_path / "run.csv"
    target.write_text("old")
    with pytest.raises(OutputError, match=r"exists; pass --force"):
        write_text(target, "new")
    assert target.read_text() == "old"
    write_text(target, "new", force=True)
    assert target.read_text() == "new"


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(OutputError, match=r"does not exist; create it first"):
        check_output_path(tmp_path / "nope" / "run.mp4")


def test_a_folder_is_not_a_file(tmp_path):
    with pytest.raises(OutputError, match="is a folder"):
        check_output_path(tmp_path)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root may write into any folder, so 'unwritable' cannot be staged")
def test_unwritable_folder_is_a_clear_error(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="not writable"):
            check_output_path(folder / "x.mcap")
    finally:
        folder.chmod(0o700)


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "video.mp4"
    with pytest.raises(RuntimeError), atomic_output(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("encoder died")
    assert list(tmp_path.iterdir()) == []


def test_failed_log_keeps_its_readable_partial(tmp_path):
    target = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError), atomic_output(target, keep_partial=True) as tmp:
        assert tmp == partial_path(target)
        tmp.write_bytes(b"prefix")
        raise RuntimeError("killed")
    assert not target.exists()
    assert partial_path(target).read_bytes() == b"prefix"


def test_success_renames_onto_target(tmp_path):
    target = tmp_path / "run.mcap"
    with atomic_output(target, keep_partial=True) as tmp:
        tmp.write_bytes(b"done")
    assert target.read_bytes() == b"done"
    assert not partial_path(target).exists()


def test_prepare_output_dir(tmp_path):
    made = prepare_output_dir(tmp_path / "out")
    assert made.is_dir()
    assert prepare_output_dir(made) == made  # existing folder is fine
    with pytest.raises(OutputError, match=r"its parent .* does not exist"):
        prepare_output_dir(tmp_path / "a" / "b")
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a folder"):
        prepare_output_dir(tmp_path / "file")
