"""Result files are written under a temporary name and renamed when complete, so a file under its final
name is never half-written."""
import os
from contextlib import contextmanager
from pathlib import Path

from .master import CosimError


@contextmanager
def atomic_open(path, mode="w", **kwargs):
    """open() for writing to `path` via `.path.partial`; CosimError (one line) if it cannot be written."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise CosimError(f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
