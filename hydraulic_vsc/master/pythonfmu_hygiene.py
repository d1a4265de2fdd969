"""Undoing what instantiating a pythonfmu FMU does to this process's imports.

pythonfmu's binary puts the FMU's resources folder in front of sys.path at every instantiation and never
takes it off (after 1000 runs every import scans 2000 folders), and imports the FMU's script and packages
into sys.modules, which all FMUs of a process share. Around each instantiation (`entering`, `left`):
- sys.path gets back what it had: entries into the unzipped folder go, so nothing grows from run to run;
- while an instance lives, a finder on sys.meta_path serves its folder's top-level names, so an import the
  FMU makes later (inside do_step, say) still finds its own modules;
- a module of one of the folder's names that was loaded from anywhere else (another FMU with the same
  module names, the same model unzipped to another folder, a user's module) leaves sys.modules first, so
  the FMU imports its own code, never a stale copy; a user's module so shadowed comes back after the
  instantiation; the folder's modules are kept, and put back at its next instantiation, so a sweep's runs
  do not import them again. (A module the FMU first imports later, in do_step, stays in sys.modules: taking
  the FMU's modules out when its instance is freed made libcosim's in-process pythonfmu instances crash.)
- the finder serves a name to code that is not the FMU's only during the instantiation (pythonfmu's C++
  imports the script), so a user's module of the same name is found as usual at any other time.
Only folders with a resources/ subfolder are touched: for an FMU without Python this is a no-op.
The project's own FMUs need only the sys.path part: each carries its code as a package named after a digest
of its sources and imports it from its own folder (hydraulic_vsc/build.py), so they run side by side in any
host (tests/test_plain_host.py, without this module). The rest is for other tools' pythonfmu FMUs, which
commonly share module names (every one carries a `pythonfmu` package; scripts and helpers are named alike).
What two FMUs with the same module names, alive at once, import after their instantiation is the one
sys.modules entry (the first import is served from the importer's own folder).
"""
import importlib.machinery
import os
import sys
from collections import OrderedDict

_NAMES = {}          # resources folder -> the top-level module names it provides
_KEPT = {}           # resources folder -> {module name: module} loaded from it
_LIVE = OrderedDict()   # resources folder -> live instances; the most recently instantiated last
_INSTANTIATING = [None]   # the resources folder between entering() and left()


def top_level_names(folder):
    """The module names a resources folder provides: its .py files, extension modules and package folders,
    and the script named in pythonfmu's slavemodule.txt."""
    names = set()
    suffixes = tuple(importlib.machinery.all_suffixes())
    for entry in os.scandir(folder):
        stem = entry.name.partition(".")[0]
        if entry.is_dir() and entry.name.isidentifier() and entry.name != "__pycache__":
            names.add(entry.name)
        elif entry.is_file() and entry.name.endswith(suffixes) and stem.isidentifier():
            names.add(stem)
    try:
        with open(os.path.join(folder, "slavemodule.txt")) as f:
            names.add(f.readline().strip())
    except OSError:
        pass
    return frozenset(names)


def _loaded_from(module, folder):
    prefix = folder + os.sep
    places = [getattr(module, "__file__", None), *(getattr(module, "__path__", None) or ())]
    return any(isinstance(p, str) and p.startswith(prefix) for p in places)


def _of(names):
    """The names in sys.modules of modules and submodules whose top-level name is in `names`."""
    return [k for k in list(sys.modules) if k.partition(".")[0] in names]


class _LiveFolders:
    """A meta path finder for the top-level modules of the live instances' folders: the folder of the code
    that imports, else the most recently instantiated one that has the name. Submodules are found through
    their package's __path__ and need nothing of sys.path."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if path is not None:
            return None
        having = [folder for folder in reversed(_LIVE) if name in _NAMES[folder]]
        if not having:
            return None
        frame = sys._getframe(1)
        while frame is not None:
            here = frame.f_code.co_filename
            for folder in having:
                if here.startswith(folder + os.sep):
                    return importlib.machinery.PathFinder.find_spec(name, [folder])
            frame = frame.f_back
        # no code of an FMU asks: only the instantiation's own imports (the script, from pythonfmu's C++) are
        # served, so a user's module of the same name is found as usual at any other time
        if _INSTANTIATING[0] in having:
            return importlib.machinery.PathFinder.find_spec(name, [_INSTANTIATING[0]])
        return None


def entering(unzipped):
    """Call before instantiating the FMU unzipped in `unzipped`; returns the token for left()."""
    folder = os.path.join(os.path.abspath(unzipped), "resources")
    if not os.path.isdir(folder):
        return None
    if folder not in _NAMES:
        _NAMES[folder] = top_level_names(folder)
    removed = {name: sys.modules.pop(name) for name in _of(_NAMES[folder])
               if not _loaded_from(sys.modules[name], folder)}
    sys.modules.update(_KEPT.get(folder, {}))
    _INSTANTIATING[0] = folder
    # the folder being instantiated is the most recent: its names are its own, whatever else lives
    _LIVE[folder] = _LIVE.get(folder, 0)
    _LIVE.move_to_end(folder)
    if _LiveFolders not in sys.meta_path:
        at = sys.meta_path.index(importlib.machinery.PathFinder) \
            if importlib.machinery.PathFinder in sys.meta_path else len(sys.meta_path)
        sys.meta_path.insert(at, _LiveFolders)
    return folder, list(sys.path), removed


def left(token, instantiated):
    """Call after the instantiation, whether it succeeded (`instantiated`) or not; returns the token for
    released(), None if there is nothing to release."""
    if token is None:
        return None
    folder, path, removed = token
    _INSTANTIATING[0] = None
    inside = os.path.dirname(folder) + os.sep
    sys.path[:] = [p for p in sys.path if p in path or not os.path.abspath(p).startswith(inside)]
    _KEPT[folder] = {k: sys.modules[k] for k in _of(_NAMES[folder]) if _loaded_from(sys.modules[k], folder)}
    # the modules of the user's that the instantiation shadowed come back (another FMU folder's stay out:
    # that folder puts them back itself at its next instantiation)
    sys.modules.update({name: module for name, module in removed.items()
                        if not any(_loaded_from(module, other) for other in _NAMES)})
    if not instantiated:
        if not _LIVE[folder]:   # no live instance of its own: entering() put it there for the instantiation
            del _LIVE[folder]
        return None
    _LIVE[folder] += 1
    return folder


def released(folder):
    """Call when the instance that left() returned `folder` for is freed."""
    if folder is None or folder not in _LIVE:
        return
    _LIVE[folder] -= 1
    if not _LIVE[folder]:
        del _LIVE[folder]

