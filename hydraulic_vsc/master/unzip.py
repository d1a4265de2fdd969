"""Unzipping FMUs and SSP archives without letting a member land outside the target folder (zip slip), into
temporary folders of the project's own.

Every process unzips under one folder, <system temp>/hydraulic-vsc-<uid>/<pid>-XXXX/ (its session folder),
and holds an flock on the folder's LOCK file for as long as it lives; it removes the folder when it exits.
A process killed outright cannot, so each process, at its first unzip, removes the session folders whose
lock is free: the kernel drops a dead process's locks (SIGKILL included), while a live one's, another test
session's or sweep's, stays held. A folder still being made (a hidden name, .<pid>-XXXX, until its lock is
taken) goes only when no process has the pid in its name. Nothing is judged by age.
"""
import atexit
import hashlib
import os
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path, PurePosixPath

from .errors import CosimError

try:
    import fcntl
except ImportError:   # not POSIX: no lock and no pid check, so no folder is ever taken for dead
    fcntl = None

LOCK = "LOCK"
_SESSION = {}   # pid -> (this process's session folder, the open lock file's descriptor)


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
        try:
            archive.extractall(folder)
        except (zipfile.BadZipFile, zlib.error, EOFError) as e:
            raise CosimError(f"{path} is a corrupt archive: {_damage(e)}") from None
    return folder


_DIGESTS = {}   # (path, size, time stamp) -> the digest of the file's bytes
_WHOLE = set()  # digests of the archives whose every member has passed its CRC check in this process


def digest(path):
    """A digest of the file's bytes, read again only when its size or time stamp changes."""
    stat = os.stat(path)
    mark = (str(path), stat.st_size, stat.st_mtime_ns)
    if mark not in _DIGESTS:
        _DIGESTS[mark] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _DIGESTS[mark]


def check_archive(path, what):
    """CosimError (one line, naming the member) unless every member of the zip archive `path` decompresses
    to its recorded CRC-32: a byte changed after the archive was made. Checked once per content (digest) in
    a process, so a sweep's runs, which open the same FMUs again and again, pay nothing for it."""
    path = Path(path)
    if path.is_dir():
        raise CosimError(f"{path} is a folder, not an {what} file (a zip archive)")
    if not path.is_file():   # a device or a FIFO would be read for ever
        raise CosimError(f"{what} file not found: {path}")
    whole = digest(path)
    if whole in _WHOLE:
        return
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                try:
                    with archive.open(info) as member:
                        while member.read(1 << 20):
                            pass
                except (zipfile.BadZipFile, zlib.error, EOFError) as e:
                    raise CosimError(f"{path} is a corrupt archive: member {info.filename} "
                                     f"{_damage(e, named=True)}") from None
    except (OSError, zipfile.BadZipFile) as e:
        raise CosimError(f"{path} is not a readable {what} ({e})") from None
    _WHOLE.add(whole)


def _damage(error, named=False):
    text = str(error)
    if text.startswith("Bad CRC-32"):
        return "fails its CRC check (changed since the archive was made)" if named else \
            text.replace("Bad CRC-32 for file", "member") + " fails its CRC check (changed since the archive was made)"
    return f"cannot be decompressed ({text})" if named else f"a member cannot be decompressed ({text})"


def unzip_to_temp(path, prefix, what):
    """unzip() into a fresh folder named with `prefix` in this process's session folder."""
    return unzip(path, Path(tempfile.mkdtemp(prefix=prefix, dir=session_folder())), what)


def root():
    """The folder all session folders of this user go in."""
    return Path(tempfile.gettempdir()) / f"hydraulic-vsc-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


def session_folder():
    """This process's session folder, made at the first call (after removing the dead processes' ones)."""
    pid = os.getpid()
    if pid not in _SESSION:   # first call, or a forked child: a folder of its own
        base = root()
        try:
            base.mkdir(mode=0o700, exist_ok=True)
            remove_stale(base)
            # made under a hidden name and locked before it gets its own, so that no cleaner ever finds
            # it with its lock free
            hidden = Path(tempfile.mkdtemp(prefix=f".{pid}-", dir=base))
            fd = os.open(hidden / LOCK, os.O_CREAT | os.O_RDWR, 0o600)
            if fcntl is not None:
                fcntl.flock(fd, fcntl.LOCK_EX)   # a new file: no one else holds it
            folder = hidden.with_name(hidden.name[1:])
            os.rename(hidden, folder)
        except OSError as e:
            raise CosimError(f"cannot make a temporary folder under {base}: {e.strerror}") from None
        _SESSION.clear()
        _SESSION[pid] = (folder, fd)
        atexit.register(_remove_own, pid)
    return _SESSION[pid][0]


def _remove_own(pid):
    if pid == os.getpid() and pid in _SESSION:
        folder, fd = _SESSION.pop(pid)
        shutil.rmtree(folder, ignore_errors=True)
        os.close(fd)


def remove_stale(base):
    """Remove the session folders under `base` whose process is dead; return how many went."""
    removed = 0
    for entry in os.scandir(base):
        pid = entry.name.lstrip(".").partition("-")[0]
        if not entry.is_dir(follow_symlinks=False) or not pid.isdigit() or int(pid) == os.getpid():
            continue
        being_made = entry.name.startswith(".")   # its process had not locked it yet
        held = (None if _alive(int(pid)) else -1) if being_made else _owner_dead(Path(entry.path), int(pid))
        if held is not None:
            shutil.rmtree(entry.path, ignore_errors=True)
            removed += 1
            if held >= 0:
                os.close(held)
    return removed


def _owner_dead(folder, pid):
    """None if the process that made `folder` may be alive; else the descriptor of its lock file, locked
    here so that no other cleaner races for the folder (-1 if it has none and no process has its pid)."""
    try:
        fd = os.open(folder / LOCK, os.O_RDWR)
    except FileNotFoundError:
        return None if _alive(pid) else -1
    except OSError:
        return None
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        elif _alive(pid):
            raise BlockingIOError
    except OSError:
        os.close(fd)
        return None
    return fd


def _alive(pid):
    if os.name != "posix":   # Windows' os.kill(pid, 0) would end the process: count it as alive
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
