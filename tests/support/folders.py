"""A folder no file can be written in, for the tests of the writable-folder check.

Where permissions apply the folder's mode refuses new files (``Permission denied``). Root writes
through any mode, so there the temporary-file probe of
:func:`twin.scenario.tomlio.check_writable_folder` is answered for that folder as a read-only
mount answers it (``EROFS``, ``Read-only file system``); every other folder is left alone.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path


def read_only_folder(folder: Path, monkeypatch) -> str:
    """Create ``folder`` so that no file can be made in it; the reason the check will give."""
    import twin.scenario.tomlio as tomlio

    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() != 0:
        return os.strerror(errno.EACCES)
    real = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kwargs):
        if dir is not None and os.path.realpath(dir) == os.path.realpath(folder):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tomlio.tempfile, "mkstemp", mkstemp)
    return os.strerror(errno.EROFS)
