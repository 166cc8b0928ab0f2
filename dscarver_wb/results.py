"""Result folders written whole or not at all.

A command that writes several files (programs, setup sheet, report, document) builds them in a
staging folder beside the result folder (same file system), flushes them to disk, checks them,
and only then puts them in place in one step: the staging folder and the previous result are
exchanged atomically (Linux renameat2 RENAME_EXCHANGE; a plain rename where there was none), and
the previous result is removed afterwards. A failed, interrupted or killed run leaves the
previous result as it was (and at most a stale staging folder, removed by the next run).

A DSCarver result folder holds a manifest (MANIFEST: format, files) naming every file the run
wrote. Files of an earlier result that the new one does not contain go with it; files DSCarver
did not write are never touched: a non-empty folder without a manifest is refused unless the
user forces it, and then the new files are put in beside the others one by one (each replaced
atomically, the manifest last), in that run and every later one into that folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import shutil
import tempfile

from .core.errors import InputError

MANIFEST = ".dscarver-result.json"
FORMAT = "dscarver-result/1"
STAGING_PREFIX = ".dscarver-staging-"
SYSTEM_TREES = ("/proc", "/sys", "/dev")
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


class WriteError(InputError):
    """The results could not be written (a full disk, a broken file system); nothing was changed."""


def _system_tree(path: str) -> bool:
    real = os.path.realpath(path)
    return any(real == root or real.startswith(root + os.sep) for root in SYSTEM_TREES)


def check_file_target(path: str, option: str) -> None:
    """A file a command will write (--png, --save, sample-model's OUT): its folder exists and is
    writable, and it is not a folder itself. Checked before any computation."""
    path = os.path.abspath(path)
    folder = os.path.dirname(path)
    if _system_tree(path):
        raise InputError(f"{option} {path} is in a system folder", None, "write it into a folder of your own")
    if os.path.isdir(path):
        raise InputError(f"{option} {path} is a folder, not a file", None, "give a file name")
    if not os.path.isdir(folder):
        raise InputError(f"the folder of {option} {path} does not exist", None, f"create {folder} first")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"the folder of {option} {path} is not writable", None,
                         "choose a folder you may write to")


def manifest_files(folder: str) -> list | None:
    """The files the DSCarver result in `folder` names, or None when it holds no result."""
    try:
        with open(os.path.join(folder, MANIFEST)) as handle:
            data = json.load(handle)
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("files"), list):
        return None
    return [name for name in data["files"] if isinstance(name, str) and os.sep not in name]


class ResultFolder:
    """The folder `target` a command writes its results into (see the module doc)."""

    def __init__(self, target: str, force: bool = False, option: str = "--out"):
        self.target = os.path.abspath(target)
        self.parent = os.path.dirname(self.target)
        self.force, self.option = force, option

    def check(self) -> None:
        """Refuse, before any computation, a target that cannot take a result."""
        t = self.target
        if _system_tree(t):
            raise InputError(f"{self.option} {t} is in a system folder", None, "give a folder of your own")
        if os.path.exists(t) and not os.path.isdir(t):
            raise InputError(f"{self.option} {t} is a file, not a folder", None,
                             "give a folder for the programs, sheet, report and document")
        existing = os.path.isdir(t)
        where = t if existing else self.parent
        if not os.path.isdir(where):
            raise InputError(f"the folder above {self.option} {t} does not exist", None, f"create {where} first")
        if not os.access(self.parent, os.W_OK | os.X_OK) or (existing and not os.access(t, os.W_OK | os.X_OK)):
            raise InputError(f"{self.option} {t} is not writable", None, "choose a folder you may write to")
        if existing and manifest_files(t) is None and not self.force:
            others = sorted(os.listdir(t))
            if others:
                shown = ", ".join(others[:5]) + (f" and {len(others) - 5} more" if len(others) > 5 else "")
                raise InputError(f"{self.option} {t} holds files DSCarver did not write ({shown})", None,
                                 "give an empty or new folder (its results are replaced as a whole "
                                 "there), or add --force to write beside them")
        self._remove_stale()

    def _remove_stale(self) -> None:
        """Staging folders a killed run left beside the target; only DSCarver's own files are in
        them, but check: anything else stays."""
        for name in os.listdir(self.parent) if os.path.isdir(self.parent) else []:
            if not name.startswith(STAGING_PREFIX + os.path.basename(self.target) + "-"):
                continue
            path = os.path.join(self.parent, name)
            try:
                pid = int(name.rsplit("-", 2)[-2])
            except (ValueError, IndexError):
                continue
            if pid != os.getpid() and _alive(pid):
                continue
            shutil.rmtree(path, ignore_errors=True)

    @contextlib.contextmanager
    def staging(self):
        """A fresh staging folder beside the target; removed again if anything fails in it."""
        os.makedirs(self.parent, exist_ok=True)
        stage = tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}{os.path.basename(self.target)}-{os.getpid()}-",
                                 dir=self.parent)
        os.chmod(stage, _user_mode(0o777))    # a folder like any the user makes (mkdtemp's is private)
        try:
            yield stage
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise

    def commit(self, stage: str, files: list) -> None:
        """Put the staged `files` in place as the result (see the module doc); `stage` is gone
        afterwards."""
        write_manifest(stage, files)
        _sync_folder(stage)
        if self._foreign_files():
            self._commit_beside(stage, files)
            return
        if not os.path.exists(self.target):
            os.rename(stage, self.target)
        elif _exchange(stage, self.target):
            shutil.rmtree(stage, ignore_errors=True)      # the previous result, now under the staging name
        else:                                             # no atomic exchange here: two renames
            aside = stage + ".old"
            os.rename(self.target, aside)
            os.rename(stage, self.target)
            shutil.rmtree(aside, ignore_errors=True)
        _sync_folder(self.parent)

    def _foreign_files(self) -> list:
        """Files in the target that no DSCarver result named: the user's own (also after a run
        forced in beside them had left a manifest there)."""
        if not os.path.isdir(self.target):
            return []
        ours = set(manifest_files(self.target) or []) | {MANIFEST}
        return [name for name in os.listdir(self.target) if name not in ours]

    def _commit_beside(self, stage: str, files: list) -> None:
        """--force into a folder with files of others: each of ours replaced atomically, the
        manifest last; others never touched."""
        old = manifest_files(self.target) or []
        for name in files:
            os.replace(os.path.join(stage, name), os.path.join(self.target, name))
        os.replace(os.path.join(stage, MANIFEST), os.path.join(self.target, MANIFEST))
        for name in set(old) - set(files):
            with contextlib.suppress(FileNotFoundError):
                os.remove(os.path.join(self.target, name))
        shutil.rmtree(stage, ignore_errors=True)
        _sync_folder(self.target)


def _user_mode(mode: int) -> int:
    """`mode` under the process's umask: what a plain open() or mkdir() would give."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def write_manifest(folder: str, files: list) -> None:
    write_text(os.path.join(folder, MANIFEST), json.dumps({"format": FORMAT, "files": sorted(files)}, indent=2))


def write_text(path: str, text: str) -> None:
    """Write `text` to `path` and flush it to the disk (a full disk raises here, not later)."""
    with open(path, "w") as out:
        out.write(text)
        out.flush()
        os.fsync(out.fileno())


def sync_file(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _sync_folder(path: str) -> None:
    with contextlib.suppress(OSError):
        sync_file(path)


def _exchange(a: str, b: str) -> bool:
    """Swap the paths a and b in one step (renameat2 RENAME_EXCHANGE); False where the system
    cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), b)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def folder_size(path: str) -> int:
    total = 0
    for root, _, names in os.walk(path):
        for name in names:
            with contextlib.suppress(OSError):
                total += os.path.getsize(os.path.join(root, name))
    return total


def disk_full(error: OSError) -> bool:
    return error.errno in (errno.ENOSPC, errno.EDQUOT)


def free_bytes(folder: str) -> int:
    try:
        stats = os.statvfs(folder)
    except OSError:
        return 0
    return stats.f_bavail * stats.f_frsize


def full_disk_error(folder: str, written: int, kept: int = 0) -> WriteError:
    """The message for a full disk: how much the new result needed at least (what was written
    when the disk ran out), beside the previous result kept until the new one is complete."""
    beside = f" beside the previous result's {kept / 1e6:.1f} MB" if kept else ""
    free = free_bytes(folder) + written     # the partial result is removed again
    return WriteError(f"the disk is full: the new result needs more than {written / 1e6:.1f} MB{beside}, and "
                      f"{free / 1e6:.1f} MB are free", folder,
                      "free some space (or give --out on another disk) and run it again; the previous "
                      "result is unchanged")


def nearly_full(folder: str, margin: int = 1 << 20) -> bool:
    """Less than `margin` bytes free: a write that failed without saying why ran out of space."""
    return free_bytes(folder) < margin


@contextlib.contextmanager
def replaced_file(path: str):
    """A temporary path beside `path` to write one file to; on success it replaces `path` in one
    step, on failure it is removed and `path` stays as it was."""
    path = os.path.abspath(path)
    stem, suffix = os.path.splitext(os.path.basename(path))
    handle, temporary = tempfile.mkstemp(prefix=f".{stem}-", suffix=suffix, dir=os.path.dirname(path))
    os.close(handle)
    os.remove(temporary)    # a name only: a writer finding the file would keep a backup (FreeCAD's .FCStd1)
    try:
        yield temporary
        sync_file(temporary)
        os.chmod(temporary, _user_mode(0o666))     # mkstemp's files are private
        os.replace(temporary, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.remove(temporary)
        if disk_full(exc):
            raise full_disk_error(os.path.dirname(path), 0) from None
        raise WriteError(f"cannot write {path}: {exc.strerror}", path, "check the disk and the folder") from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(temporary)
        raise
