import os
import stat

import pytest

from lfg.fileio import atomic_output, atomic_write


def test_atomic_write_gives_normal_permissions(tmp_path):
    p = atomic_write(tmp_path / "a.txt", lambda tmp: tmp.write_text("hi"))
    assert p.read_text() == "hi"
    mode = stat.S_IMODE(os.stat(p).st_mode)
    assert mode & 0o044  # readable by group/others under a usual umask, unlike mkstemp's 0600


def test_failure_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), atomic_output(tmp_path / "b.bin") as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
