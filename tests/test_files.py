import os
import stat

import pytest

from eemc.files import atomic_path, atomic_write


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError):
        with atomic_write(target) as handle:
            handle.write("half")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_uses_normal_permissions(tmp_path):
    target = tmp_path / "out.json"
    with atomic_write(target) as handle:
        handle.write("{}")
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_atomic_path_keeps_suffix_and_renames(tmp_path):
    target = tmp_path / "clip.gif"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".gif" and tmp.parent == tmp_path
        tmp.write_bytes(b"GIF89a")
    assert target.read_bytes() == b"GIF89a"
    assert [p.name for p in tmp_path.iterdir()] == ["clip.gif"]
