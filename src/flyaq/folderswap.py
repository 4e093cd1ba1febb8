"""Replace a whole folder by a new version in one step that no kill can leave half-done.

A plan folder is one unit: its models, scripts, ``swarm.json`` and manifest belong together, and files left from
an earlier plan (telemetry, maps, the scripts of drones that no longer exist) must not survive next to a new one.
So the new version is built completely in a temporary folder beside the target (same file system), then:

- the target does not exist: one ``rename(2)`` puts the new folder in place;
- the target exists: one ``renameat2(..., RENAME_EXCHANGE)`` (Linux >= 3.15, through ctypes) swaps the two
  folders, and the old version, now at the temporary path, is removed. Where the system cannot exchange two
  folders (``EINVAL``/``ENOSYS``/``ENOTSUP``: another OS, or a file system without it) the replacement is refused
  with one line and nothing is touched: two plain renames would leave a moment with no folder at all.

At every instant the target path is the old version or the new one. The temporary folder
(``.<name>.flyaq-tmp-<pid>-<start>-<random>``: the owner's pid and start time are in its name, not in a file
inside, because the folder becomes the plan) is removed on every exit path: by the owner when it leaves normally or
with an exception, by a tiny watcher process when the owner is killed (SIGKILL included; the watcher holds the read
end of a pipe whose write end only the owner, and the children it forks, hold: end of file means the owner is gone),
and by the next :func:`remove_stale` of that target when even the watcher was killed.

>>> with StagedFolder(Path("plan")) as staged:      # doctest: +SKIP
...     write_everything_into(staged.path)
...     staged.commit()                              # one exchange; the old plan is removed
"""

from __future__ import annotations

import atexit
import ctypes
import errno
import os
import platform
import re
import secrets
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

from .errors import FlyaqError

__all__ = ["StagedFolder", "exchange", "exchange_unsupported", "remove_stale", "staging_prefix", "os_error_line",
           "link_copy", "TMP_TAG"]

TMP_TAG = ".flyaq-tmp-"
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
# renameat2's system call number where libc has no wrapper (glibc < 2.28)
_SYS_RENAMEAT2 = {"x86_64": 316, "aarch64": 276, "arm64": 276, "i686": 353, "i386": 353, "armv7l": 382,
                  "ppc64le": 357, "s390x": 347, "riscv64": 276}
_UNSUPPORTED = {errno.EINVAL, errno.ENOSYS, getattr(errno, "ENOTSUP", -1), getattr(errno, "EOPNOTSUPP", -1)}
# the watcher: wait for end of file on the pipe (the owner and its forked children are gone), then remove the
# temporary folder, which holds either the unfinished new version or, after the exchange, the old one
_WATCHER = ("import os, shutil, sys\n"
            "fd = int(sys.argv[1])\n"
            "while True:\n"
            "    try:\n"
            "        if not os.read(fd, 4096):\n"
            "            break\n"
            "    except InterruptedError:\n"
            "        pass\n"
            "shutil.rmtree(sys.argv[2], ignore_errors=True)\n")


def _renameat2():
    """libc's ``renameat2`` (or the raw system call), or None where there is neither."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None
    args = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn = getattr(libc, "renameat2", None)
    if fn is not None:
        fn.argtypes, fn.restype = args, ctypes.c_int
        return fn
    number, syscall = _SYS_RENAMEAT2.get(platform.machine()), getattr(libc, "syscall", None)
    if number is None or syscall is None:
        return None
    syscall.restype = ctypes.c_long
    return lambda *a: syscall(ctypes.c_long(number), *(t(v) for t, v in zip(args, a)))


def exchange(a, b):
    """Swap the folders at paths ``a`` and ``b`` atomically (both must exist); OSError on failure (ENOSYS where
    the system has no ``renameat2``)."""
    fn = _renameat2()
    if fn is None:
        raise OSError(errno.ENOSYS, os.strerror(errno.ENOSYS), str(a), None, str(b))
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(a), None, str(b))


def exchange_unsupported(exc: OSError) -> bool:
    """Whether ``exc`` (from :func:`exchange`) says the system or file system cannot exchange folders."""
    return exc.errno in _UNSUPPORTED


def _start_time(pid) -> str:
    """The start time of process ``pid`` in clock ticks since boot ("0" where /proc does not say): with the pid
    it names one process, whose pid may later be reused by another."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[19].decode()
    except (OSError, IndexError, ValueError):
        return "0"


def _alive(pid: int, start: str) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's process: alive
    return start == "0" or _start_time(pid) in ("0", start)


def staging_prefix(target: Path) -> str:
    """The name prefix of every temporary folder made for ``target``."""
    return f".{target.name}{TMP_TAG}"


_OWNER = re.compile(r"(\d+)-(\d+)-[0-9a-f]+")


def remove_stale(target: Path) -> list[Path]:
    """Remove the temporary folders beside ``target`` whose owner is dead (killed runs whose watcher died too);
    return them. Folders of a live owner (a transform running now) are left alone."""
    parent, prefix, removed = target.parent, staging_prefix(target), []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        owner = _OWNER.fullmatch(entry.name[len(prefix):])
        if owner is None or _alive(int(owner[1]), owner[2]):
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        removed.append(Path(entry.path))
    return removed


def os_error_line(exc: OSError, where: Path, staged: Path | None = None) -> str:
    """One line for an OSError of the write or swap phase: the path (a path inside the temporary folder is named
    as the file it becomes in ``where``) and the system's reason."""
    name = exc.filename if exc.filename is not None else where
    name = str(os.fsdecode(name)) if isinstance(name, bytes) else str(name)
    if staged is not None and name.startswith(str(staged)):
        name = str(where) + name[len(str(staged)):]
    reason = os.strerror(exc.errno) if exc.errno else (exc.strerror or str(exc))
    return f"{name}: cannot write the plan: {reason}; nothing replaced"


def _unremovable(folder: Path):
    """The first folder under ``folder`` (itself included) whose entries this process may not delete, or None:
    checked before the exchange, which must not leave an old version that cannot be removed."""
    for dirpath, dirnames, _ in os.walk(folder, onerror=None):
        if not os.access(dirpath, os.W_OK | os.X_OK):
            return Path(dirpath)
        dirnames[:] = [d for d in dirnames if not os.path.islink(os.path.join(dirpath, d))]
    return None


_EXITING = []  # watchers told to exit, not yet reaped


@atexit.register
def _reap_watchers():
    for watcher in _EXITING:
        try:
            watcher.wait(timeout=2)
        except subprocess.TimeoutExpired:
            pass


class StagedFolder:
    """A new version of the folder ``target`` built at :attr:`path` (beside it) and swapped in by
    :meth:`commit`; leaving the ``with`` block removes the temporary folder whatever happened.

    ``mode``: the new folder's permission bits (default: those of a new folder, 0777 less the umask).
    ``lock_name``: a file in the target that a process using the folder holds with ``flock`` (``flyaq simulate``'s
    run lock): the replacement is refused while it is held, and it is held by this process through the swap."""

    def __init__(self, target, *, mode=None, lock_name=None):
        target = Path(target)
        # a link to a folder: the plan is replaced where the link points (the link itself stays)
        self.target = Path(os.path.realpath(target)) if target.is_symlink() and target.is_dir() else target
        self.mode = mode
        self.lock_name = lock_name
        self.path = None
        self.committed = False
        self._watcher = None
        self._pipe = None

    def __enter__(self):
        parent = self.target.parent
        parent.mkdir(parents=True, exist_ok=True)
        pid = os.getpid()
        self.path = parent / f"{staging_prefix(self.target)}{pid}-{_start_time(pid)}-{secrets.token_hex(4)}"
        self._start_watcher()
        try:
            os.mkdir(self.path, 0o777)
            if self.mode is not None:
                os.chmod(self.path, self.mode)
        except OSError as exc:
            self._stop_watcher()
            raise OSError(exc.errno, exc.strerror, str(parent)) from None  # the user's folder, not our name
        except BaseException:
            self._stop_watcher()
            raise
        return self

    def _start_watcher(self):
        # started before the folder exists: a kill at any later instant finds a watcher that removes it
        read_end, write_end = os.pipe()  # both close-on-exec: only the watcher gets the read end
        try:
            self._watcher = subprocess.Popen(
                [sys.executable, "-I", "-S", "-c", _WATCHER, str(read_end), str(self.path)], pass_fds=(read_end,),
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True)  # not stopped by the terminal's Ctrl-C or hang-up meant for the owner
        except OSError:
            os.close(write_end)
            self._watcher = None  # no watcher (no process left): remove_stale cleans up after a kill
        else:
            self._pipe = write_end
        finally:
            os.close(read_end)

    def _stop_watcher(self):
        # end of file tells the watcher to remove a folder that is gone already, and to exit; not waited for (its
        # start-up is most of the ~70 ms it lives): reaped by a later call, or at exit
        if self._pipe is not None:
            os.close(self._pipe)
            self._pipe = None
        if self._watcher is not None:
            _EXITING.append(self._watcher)
            self._watcher = None
        _EXITING[:] = [w for w in _EXITING if w.poll() is None]

    def commit(self):
        """Put the complete new version in place: one rename, or one exchange followed by removing the old
        version. FlyaqError (nothing replaced) when the old version could not be removed or the system cannot
        exchange folders; other OSErrors propagate (nothing replaced)."""
        target = self.target
        if not os.path.lexists(target):
            os.rename(self.path, target)
            self.committed = True
            return
        stuck = _unremovable(target)
        if stuck is not None:
            raise FlyaqError(f"{stuck}: cannot remove the earlier version of {target} here "
                             f"({os.strerror(errno.EACCES)}); nothing replaced")
        with self._locked(target):
            try:
                exchange(self.path, target)
            except OSError as exc:
                if exchange_unsupported(exc):
                    raise FlyaqError(f"{target}: cannot be replaced atomically here (exchanging two folders: "
                                     f"{os.strerror(exc.errno)}); remove it or choose a new folder; nothing "
                                     f"replaced") from None
                raise
        self.committed = True
        _remove_tree(self.path)  # the old version

    @contextmanager
    def _locked(self, target):
        path = None if self.lock_name is None else target / self.lock_name
        if path is None or not path.is_file():
            yield
            return
        import fcntl

        with open(path, "rb") as fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FlyaqError(f"{target}: in use by another flyaq process (it holds {self.lock_name}); wait "
                                 f"for it to end; nothing replaced") from None
            yield

    def __exit__(self, *exc):
        try:
            if self.path is not None:
                _remove_tree(self.path)
        finally:
            self._stop_watcher()
        return False


def link_copy(src: Path, dst: Path, skip=()):
    """Give the existing folder ``dst`` the entries of ``src`` except the top-level names ``skip``: files as hard
    links (the bytes are not copied; a copy where the file system has no hard links), sub-folders recursively,
    symbolic links as links. Used to build the next version of a folder of which only some files change."""
    for entry in os.scandir(src):
        if entry.name in skip:
            continue
        to = os.path.join(dst, entry.name)
        if entry.is_symlink():
            os.symlink(os.readlink(entry.path), to)
        elif entry.is_dir():
            os.mkdir(to)
            shutil.copymode(entry.path, to)
            link_copy(Path(entry.path), Path(to))
        elif entry.is_file():
            try:
                os.link(entry.path, to)
            except OSError as exc:
                if exc.errno not in (errno.EPERM, errno.EXDEV, errno.EMLINK, errno.ENOTSUP, errno.EOPNOTSUPP):
                    raise
                shutil.copy2(entry.path, to)


def _remove_tree(path: Path):
    shutil.rmtree(path, ignore_errors=True)
