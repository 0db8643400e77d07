"""Output folders and files of the commands: checked up front, written atomically.

Every command that writes files goes through :class:`OutputFolder` (``--out DIR``)
or :func:`check_output_file` (``--html FILE``, ``bench --json FILE``):

- the place is checked before any work: an existing file where a folder is wanted
  (or a folder where a file is wanted), a path under a regular file, or a place
  that cannot be created or written is an :class:`OutputError` (a ``ValueError``)
  whose one-line message names the path;
- the command's own files left by an earlier run are removed at the start, so a
  run that fails never leaves an old file beside a new one;
- each file is written under a temporary name in the same folder and renamed
  (``os.replace``) when complete, so an interrupted write (Ctrl-C, a full disk)
  leaves no truncated file;
- an :class:`OutputFolder` holds a lock on its folder (``flock`` on the folder
  itself, no file left behind) until :meth:`OutputFolder.release` or the end of the
  process: a second run into the same folder at once is refused, naming it, instead
  of mixing one run's ``log.csv`` with the other's ``metrics.json``;
- an :class:`OutputFolder` records in :data:`MANIFEST` which command wrote there and
  which files it writes (its own, and a ``--html`` page inside the folder): the next
  run of the same command removes exactly those, and a run of another command into a
  folder that still holds one of them (or, in a folder without the record, one of
  :data:`COMMAND_FILES` of another command) is refused, naming the folder and the file:
  a folder holds one run.
"""

import contextlib
import json
import os
import tempfile
import weakref
from pathlib import Path


class OutputError(ValueError):
    """An output place that cannot be used; the message names the path."""


# The record of the run an --out folder holds: {"command": name, "files": [paths
# relative to the folder]}.
MANIFEST = ".wristdrake-outputs.json"

# The files each command that writes an --out folder always names there (a folder
# written before MANIFEST was kept is recognised by them).
COMMAND_FILES = {
    "simulate": ("log.csv", "metrics.json", "model.urdf"),
    "compare": ("compare.md", "compare.json", "compare_paths.png"),
    "reproduce": (
        "fig3_borderlines.png",
        "fig4_resolved_rate_joints.png",
        "fig5_probe_tip.png",
        "fig6_dead_band_x.png",
        "fig7_coordinated_joints.png",
        "fig8_theta4_limit_resolved_rate.png",
        "fig9_theta4_limit_coordinated.png",
        "fig10_dynamic_joint4.png",
        "report.md",
        "summary.json",
    ),
}


def _first_existing(path):
    """The nearest of ``path`` and its parents that exists (following symlinks)."""
    p = path
    while not p.exists():
        if p.parent == p:
            return p
        p = p.parent
    return p


def _ensure_dir(path, option):
    """Create folder ``path`` (with parents) or raise :class:`OutputError` naming it."""
    if not str(path).strip():
        raise OutputError(f"{option} must name a folder, got {str(path)!r}")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {str(path)!r} is an existing file, not a folder")
    base = _first_existing(path)
    if not base.is_dir():
        raise OutputError(
            f"{option} {str(path)!r} is under {str(base)!r}, which is a file, not a folder"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(
            f"{option} {str(path)!r}: cannot create the folder ({e.strerror or e})"
        ) from None
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".wristdrake-write-test-")
    except OSError as e:
        raise OutputError(
            f"{option} {str(path)!r}: cannot write in the folder ({e.strerror or e})"
        ) from None
    os.close(fd)
    os.unlink(probe)
    return path


def _check_replaceable(path, option):
    """Refuse a ``path`` that exists and is not a regular file (a folder, a device, ...)."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option}: {str(path)!r} is a folder where the command writes a file")
    if path.exists() and not path.is_file():
        raise OutputError(f"{option}: {str(path)!r} exists and is not a regular file")


def _remove(path, option):
    """Remove the regular file ``path`` if it is there (anything else there is an error)."""
    path = Path(path)
    _check_replaceable(path, option)
    try:
        path.unlink(missing_ok=True)
    except OSError as e:
        raise OutputError(
            f"{option}: cannot remove the earlier {str(path)!r} ({e.strerror or e})"
        ) from None


def check_output_file(path, *, option, remove=True):
    """Check that ``path`` can be written as a file and (with ``remove``) remove what is there.

    The parent folder is created. Returns the path.

    Raises:
        OutputError: ``path`` is a folder, is under a regular file, or its
            folder cannot be created or written.
    """
    if not str(path).strip():
        raise OutputError(f"{option} must name a file, got {str(path)!r}")
    path = Path(path)
    if path.is_dir():
        raise OutputError(
            f"{option} {str(path)!r} is a folder; name a file in it "
            f"(e.g. {str(path / _example_name(option))!r})"
        )
    if str(path).endswith(os.sep) or not path.name:
        raise OutputError(f"{option} {str(path)!r} must name a file")
    base = _first_existing(path.parent)
    if not base.is_dir():
        raise OutputError(
            f"{option} {str(path)!r} is under {str(base)!r}, which is a file, not a folder"
        )
    _ensure_dir(path.parent, option)
    _check_replaceable(path, option)
    if remove:
        _remove(path, option)
    return path


def _recorded_run(folder):
    """(command, [recorded files]) of the run :data:`MANIFEST` in ``folder`` records, or
    None (no record, or one that cannot be read)."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
        command, files = data["command"], [f for f in data["files"] if isinstance(f, str)]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return command, [f for f in files if _inside(f)]


def _inside(name):
    """Whether the relative path ``name`` names a file inside its folder."""
    p = Path(name)
    return bool(name) and not p.is_absolute() and ".." not in p.parts


def check_not_in_a_run_folder(path, *, option):
    """Refuse the file ``path`` (a page written outside the command's own ``--out``) when
    its folder holds a command's run: a file that :data:`MANIFEST` records there, or one
    of :data:`COMMAND_FILES` (other than ``path`` itself).

    Raises:
        OutputError: naming the file, the folder and the run's file.
    """
    path = Path(path)
    folder = path.parent
    candidates = [(command, n) for command, names in COMMAND_FILES.items() for n in names]
    recorded = _recorded_run(folder)
    if recorded is not None:
        candidates = [(recorded[0], n) for n in recorded[1]] + candidates
    for command, name in candidates:
        other = folder / name
        if other.exists() and other.resolve() != path.resolve():
            raise OutputError(
                f"{option} {str(path)!r} is in {str(folder)!r}, which holds the output of "
                f"'wristdrake {command}' ({name!r}); a folder holds one run: write it into "
                f"--out or another folder"
            )


def _example_name(option):
    return "bench.json" if "json" in option else "run.html"


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def temporary_path(path):
    """Yield a temporary path for ``path``; it is renamed to ``path`` when the block ends.

    The temporary file has ``path``'s name, in a fresh hidden folder beside it
    (same file system, so the rename is atomic). The caller writes it by name
    (``savefig``, say). When the block raises (``KeyboardInterrupt`` included),
    the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    folder = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    tmp = folder / path.name
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
        with contextlib.suppress(OSError):
            folder.rmdir()


@contextlib.contextmanager
def atomic_open(path, mode="w"):
    """Open a temporary file beside ``path``; it becomes ``path`` only when the block ends."""
    with temporary_path(path) as tmp:
        with open(tmp, mode) as f:
            yield f


def write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path, "w") as f:
        f.write(text)
    return Path(path)


def _lock_folder(path, option):
    """Lock folder ``path`` for this run (an exclusive ``flock`` on the folder, not
    waited for); returns the function that unlocks it (once; later calls do nothing).

    Raises:
        OutputError: another run holds the folder.
    """
    try:
        import fcntl
    except ImportError:  # no flock on this system: no lock (the other rules still hold)
        return lambda: None
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise OutputError(
            f"{option} {str(path)!r} is in use by another run writing there; wait for it "
            f"to end or choose another folder"
        ) from None
    held = [fd]

    def release():
        if held:
            os.close(held.pop())  # closing the folder's descriptor drops the lock

    return release


class OutputFolder:
    """The ``--out`` folder of one command run.

    Args:
        path: the folder (created with its parents).
        files: names of the files this command writes there; those left by an
            earlier run are removed now (with ``clear``) or by :meth:`clear`.
        command: the command's name (``"simulate"``, ...), recorded in :data:`MANIFEST`;
            a folder holding another command's files is refused.
        option: the option's name, for messages.
        clear: remove them now; pass False to check other outputs first (and name them
            with :meth:`add_file`).

    Raises:
        OutputError: naming the path (and, for a folder of another command's run, the
            file).
    """

    def __init__(self, path, files, *, command, option="--out", clear=True):
        self.option = option
        self.command = command
        self.path = _ensure_dir(path, option)
        self._release = _lock_folder(self.path, option)
        weakref.finalize(self, self._release)
        self.files = tuple(files)
        self._extra = []
        self._written = []
        self._recorded = False
        try:
            self._earlier = self._earlier_files()
            for name in self.files:
                _check_replaceable(self.path / name, option)
        except BaseException:
            self._release()
            raise
        if clear:
            self.clear()

    def _refuse(self, other, name):
        raise OutputError(
            f"{self.option} {str(self.path)!r} holds the output of 'wristdrake {other}' "
            f"({name!r}); a folder holds one run: choose another folder, or remove that "
            f"output first"
        )

    def _earlier_files(self):
        """The files (relative paths) of this command's earlier run recorded in
        :data:`MANIFEST`; refuses a folder that holds another command's output."""
        record = self.path / MANIFEST
        if record.is_file():
            try:
                data = json.loads(record.read_text(encoding="utf-8"))
                other, files = data["command"], data["files"]
                if not isinstance(other, str) or not all(isinstance(f, str) for f in files):
                    raise TypeError("not a command and a list of names")
            except (OSError, ValueError, KeyError, TypeError) as e:
                raise OutputError(
                    f"{self.option} {str(self.path)!r}: cannot read its record of an earlier "
                    f"run, {str(record)!r} ({e}); remove it if the folder holds nothing of a run"
                ) from None
            files = [f for f in files if _inside(f)]
            if other != self.command:
                for name in files:
                    if (self.path / name).exists():
                        self._refuse(other, name)
                return []
            return files
        for other, names in COMMAND_FILES.items():
            if other == self.command:
                continue
            for name in names:
                if name not in self.files and (self.path / name).exists():
                    self._refuse(other, name)
        return []

    def add_file(self, path):
        """Count ``path`` (a file another writer makes, e.g. a ``--html`` page) among
        this run's files when it is inside the folder (recorded; removed by the next
        run of this command). Call before :meth:`clear`. Returns whether it is inside."""
        try:
            rel = Path(path).resolve().relative_to(self.path.resolve())
        except ValueError:
            return False
        if str(rel) not in self.files and str(rel) not in self._extra:
            self._extra.append(str(rel))
        return True

    def release(self):
        """Let another run use the folder (at the latest when this object goes)."""
        self._release()

    def clear(self):
        """Remove this command's files left in the folder by an earlier run (its own
        names and the files its record lists), then record this run's."""
        for name in dict.fromkeys(self.files + tuple(self._earlier)):
            _remove(self.path / name, self.option)
        record = {"command": self.command, "files": list(self.files) + self._extra}
        write_text(self.path / MANIFEST, json.dumps(record, indent=1) + "\n")
        self._recorded = True

    def __truediv__(self, name):
        return self.path / name

    def write_text(self, name, text):
        """Write ``text`` to the file ``name`` atomically; returns its path."""
        with self.open(name) as f:
            f.write(text)
        return self.path / name

    @contextlib.contextmanager
    def open(self, name, mode="w"):
        """Open the file ``name`` for writing; it appears only when complete."""
        with atomic_open(self.path / name, mode) as f:
            yield f
        self._written.append(self.path / name)

    @contextlib.contextmanager
    def temporary_path(self, name):
        """A temporary path that becomes the file ``name`` when the block ends."""
        with temporary_path(self.path / name) as tmp:
            yield tmp
        self._written.append(self.path / name)

    def mark_written(self, name):
        """Count the file ``name`` (written by another writer) as this run's."""
        self._written.append(self.path / name)

    def discard(self):
        """Remove the files written so far in this run (after a failure), and its record."""
        for p in self._written:
            with contextlib.suppress(OSError):
                p.unlink()
        self._written = []
        if self._recorded:
            with contextlib.suppress(OSError):
                (self.path / MANIFEST).unlink()
            self._recorded = False
