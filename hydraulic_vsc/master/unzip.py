"""Unzipping FMUs and SSP archives without letting a member land outside the target folder (zip slip)."""
import atexit
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from .errors import CosimError


def unzip(path, folder, what):
    """Extract the archive `path` into `folder`; CosimError naming `what` ("an SSP archive", "plant's FMU")
    if it is not a zip file or a member is absolute, climbs with '..', or has a backslash or a drive."""
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as e:
        raise CosimError(f"{path} is not a readable {what} ({e})") from None
    with archive:
        for member in archive.namelist():
            p = PurePosixPath(member)
            if p.is_absolute() or ".." in p.parts or "\\" in member or ":" in member:
                raise CosimError(f"{path}: refusing member {member!r}, which points outside the archive")
        archive.extractall(folder)
    return folder


def unzip_to_temp(path, prefix, what):
    """unzip() into a fresh temporary folder named with `prefix`, removed when the process exits."""
    folder = Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, folder, True)
    return unzip(path, folder, what)
