"""The kernels' place in numba's cache, and their build in the background (issue 20).

Compiling every kernel into an empty cache takes about 50 s (minutes on a loaded
machine); loading them from the cache about 1.5 s. So ``backend="auto"`` does not make
the first process of a new installation wait: when the cache does not hold this build of
the kernels yet, :func:`may_load` starts **one** detached build in the background
(``python -m skicarve.analyses.warm_up --background``, niced) and answers False, so that
this call runs the numpy code; later calls look for the build's stamp (at most once a
second) and switch to the kernels when it is there. ``backend="numba"`` never waits for
the background: it compiles in its own process, as before.

The files, in the folder numba caches the kernels in (:func:`cache_dir`):

- ``skicarve-kernels.ready``: written by a completed warm-up
  (:func:`skicarve.analyses.warm_up.warm_up`, in the background or by ``skicarve
  warm-up``), holding :func:`build_key`: a hash of every kernel source, numba's version
  file, Python's version and skicarve's version. Another key (a new release, a numba
  upgrade, an edited kernel) counts as a cold cache.
- ``skicarve-kernels.lock``: held (``flock``) by the one running build, through the
  descriptor it inherits from the process that started it; the operating system
  releases it when the build ends or dies, so a dead build's lock never blocks; a build
  that hangs is stopped after :data:`MAX_BUILD_S`.
- ``skicarve-kernels.failed``: a build that failed for this key (then ``"auto"`` keeps
  the numpy code and says so once; ``skicarve warm-up`` shows why and clears it).
- ``skicarve-kernels.log``: the background builds' output.
- ``skicarve-kernels.keys``: the key of each kernel module with the sources it inlines
  (:func:`module_keys`). numba checks only a kernel's own file before using its cache,
  not the modules whose functions it inlines (a stale cached ``groove_assemble``
  returned NaN after ``groove_section.py`` changed): :func:`clear_stale`, run by
  :func:`skicarve.solvers._kernels.load`, deletes the cache of every module whose key
  changed.

``SKICARVE_BACKGROUND_COMPILE=0`` turns the background build off (``"auto"`` then
compiles in its own process, as before; the test suite sets it). Where numba cannot
write a cache at all (no writable folder among ``NUMBA_CACHE_DIR``, the package's
``__pycache__`` and the user's cache folder) a build could not be kept, so ``"auto"``
runs the numpy code and says so once; ``backend="numba"`` still compiles in-process.
Without ``fcntl`` (Windows) there is no background build: ``"auto"`` compiles in-process.

Nothing here imports numba.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # (hashlib, json, re, subprocess, ...: imported where used, off the start-up path)
    import subprocess
    from collections.abc import Callable

logger = logging.getLogger(__name__)

#: The environment variable that turns the background build off ("0").
ENV_VAR = "SKICARVE_BACKGROUND_COMPILE"
#: The environment variable through which a background build inherits the lock.
LOCK_FD_VAR = "SKICARVE_BUILD_LOCK_FD"
STAMP, LOCK, FAILED, LOG, KEYS = (f"skicarve-kernels.{s}" for s in ("ready", "lock", "failed", "log", "keys"))
#: The background build's command (run with the lock's descriptor inherited).
BUILD_COMMAND = [sys.executable, "-m", "skicarve.analyses.warm_up", "--background"]
#: Seconds between two looks for the stamp while a build runs.
CHECK_INTERVAL = 1.0
#: A background build still running after this many seconds stops itself.
MAX_BUILD_S = 3600

_KERNEL_DIR = os.path.dirname(os.path.abspath(__file__))
#: A relative import at the top of a module: ``from <dots><module> import <names>``.
_IMPORT = r"^from\s+(\.+)([\w.]*)\s+import\s+(\([^)]*\)|[^\n]*)"


def background_enabled() -> bool:
    """Whether ``"auto"`` builds in the background (not ``SKICARVE_BACKGROUND_COMPILE=0``;
    a platform with ``fcntl``)."""
    import importlib.util

    return os.environ.get(ENV_VAR, "").strip() != "0" and importlib.util.find_spec("fcntl") is not None


def _resolve(path: str, dots: str, module: str, names: str) -> list[str]:
    """The source files of ``from <dots><module> import <names>`` in the file ``path``."""
    import re

    base = os.path.dirname(path)
    for _ in range(len(dots) - 1):
        base = os.path.dirname(base)
    target = os.path.join(base, *module.split(".")) if module else base
    if os.path.isfile(target + ".py"):
        return [target + ".py"]
    out = [os.path.join(target, "__init__.py")] if os.path.isdir(target) else []
    for name in re.findall(r"\w+", names):  # (from . import name: a submodule or a name)
        if os.path.isfile(os.path.join(target, name + ".py")):
            out.append(os.path.join(target, name + ".py"))
    return [p for p in out if os.path.isfile(p)]


@functools.cache
def module_keys() -> dict[str, str]:
    """Per kernel module (file stem): a hash of its source and of every source it imports
    from, transitively (the functions numba inlines, the constants it bakes in)."""
    import hashlib
    import re

    pattern = re.compile(_IMPORT, re.M)
    deps: dict[str, list[str]] = {}
    src: dict[str, bytes] = {}
    todo = [os.path.join(_KERNEL_DIR, f) for f in sorted(os.listdir(_KERNEL_DIR)) if f.endswith(".py")]
    todo = [p for p in todo if not p.endswith("stamp.py")]  # (this file: no kernel)
    kernel_files = list(todo)
    while todo:
        p = todo.pop()
        if p in src:
            continue
        with open(p, "rb") as fh:
            src[p] = fh.read()
        deps[p] = [q for m in pattern.finditer(src[p].decode("utf-8")) for q in _resolve(p, *m.groups())]
        todo.extend(deps[p])
    out = {}
    for p in kernel_files:
        seen, stack = set(), [p]
        while stack:
            q = stack.pop()
            if q not in seen:
                seen.add(q)
                stack.extend(deps[q])
        h = hashlib.sha256()
        for q in sorted(seen):
            h.update(os.path.relpath(q, _KERNEL_DIR).encode() + b"\0" + src[q])
        out[os.path.basename(p)[:-3]] = h.hexdigest()
    return out


@functools.cache
def build_key() -> str | None:
    """The key of this build of the kernels (module docstring), or None without numba."""
    import hashlib
    import importlib.util
    import json

    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return None
    h = hashlib.sha256()
    version = os.path.join(spec.submodule_search_locations[0], "_version.py")
    if os.path.isfile(version):  # (numba's own version file: cheaper than its metadata)
        with open(version, "rb") as fh:
            h.update(fh.read())
    pkg = sys.modules.get("skicarve")
    h.update(f"{getattr(pkg, '__version__', '?')} {sys.version} {sys.platform}".encode())
    h.update(json.dumps(module_keys(), sort_keys=True).encode())
    return h.hexdigest()


def _user_cache() -> str:
    """numba's user-wide cache folder (``appdirs.user_cache_dir("numba")``)."""
    if sys.platform == "darwin":
        return os.path.expanduser("~/Library/Caches/numba")
    if sys.platform == "win32":
        return os.path.join(os.environ.get("LOCALAPPDATA", os.path.expanduser("~")), "numba", "Cache")
    return os.path.join(os.getenv("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "numba")


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


def cache_dir() -> Path | None:
    """The folder numba caches the kernels in, by numba's own order (its cache locators):
    ``NUMBA_CACHE_DIR``, the kernels' ``__pycache__``, the user's cache folder; None when
    none of them can be written."""
    import hashlib

    sub = os.path.basename(_KERNEL_DIR) + "_" + hashlib.sha1(_KERNEL_DIR.encode()).hexdigest()
    user = os.environ.get("NUMBA_CACHE_DIR", "")
    candidates = [os.path.join(user, sub)] if user else []
    candidates += [os.path.join(_KERNEL_DIR, "__pycache__"), os.path.join(_user_cache(), sub)]
    for c in candidates:
        if _writable(c):
            return Path(c)
    return None


def _read(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None


def is_ready(folder: Path | None = None) -> bool:
    """Whether a completed warm-up of this build of the kernels stamped ``folder``
    (:func:`cache_dir` by default)."""
    folder = cache_dir() if folder is None else folder
    key = build_key()
    return folder is not None and key is not None and _read(folder / STAMP) == key


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, path)  # (atomic: a reader sees the old file or the whole new one)


def mark_ready() -> Path | None:
    """Stamp the cache: every kernel is compiled into it (called by a completed warm-up);
    returns the stamp's path, or None where nothing can be cached."""
    folder, key = cache_dir(), build_key()
    if folder is None or key is None:
        return None
    _write(folder / STAMP, key)
    (folder / FAILED).unlink(missing_ok=True)
    return folder / STAMP


def clear_stale() -> list[str]:
    """Delete numba's cache files of every kernel module whose :func:`module_keys` entry
    changed since the last call (so a kernel that inlines an edited module is compiled
    afresh); returns the modules cleared."""
    import json

    folder = cache_dir()
    if folder is None:
        return []
    keys = module_keys()
    try:
        old = json.loads((folder / KEYS).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {}
    changed = sorted(m for m, k in keys.items() if old.get(m) != k)
    if not changed:
        return []
    try:
        for m in changed:
            for f in list(folder.glob(f"{m}.*.nbi")) + list(folder.glob(f"{m}.*.nbc")):
                f.unlink(missing_ok=True)
        _write(folder / KEYS, json.dumps(keys, sort_keys=True))
    except OSError as exc:  # (numba then still checks each kernel's own file)
        logger.warning("could not clear the stale kernel cache in %s: %s", folder, exc)
        return []
    logger.debug("cleared numba's cache of the changed kernel modules %s", changed)
    return changed


class _State:
    """This process's view of the background build."""

    ready = False
    next_check = 0.0
    said: set[str] = set()
    build: subprocess.Popen | None = None


def _say(what: str, level: int, msg: str, *args) -> None:
    if what not in _State.said:
        _State.said.add(what)
        logger.log(level, msg, *args)


def may_load() -> bool:
    """Whether ``backend="auto"`` may load the kernels now (module docstring): True when
    the cache holds them (or the background build is off, or numba is missing: then
    :func:`~skicarve.solvers._kernels.load` decides); else False, after starting the
    background build if none runs. Cheap: one look at the stamp a second at most."""
    if _State.ready:
        return True
    now = time.monotonic()
    if now < _State.next_check:
        return False
    _State.next_check = now + CHECK_INTERVAL
    if not background_enabled() or build_key() is None:
        _State.ready = True
        return True
    folder = cache_dir()
    if folder is None:
        _State.next_check = math.inf
        _say(
            "nocache",
            logging.WARNING,
            "numba cannot cache the compiled kernels here (no writable NUMBA_CACHE_DIR, "
            "package __pycache__ or ~/.cache/numba): backend 'auto' runs the numpy code; "
            "set NUMBA_CACHE_DIR to a writable folder, or pass backend='numba' to compile "
            "them in this process (about a minute)",
        )
        return False
    if is_ready(folder):
        _State.ready = True
        return True
    if _State.build is not None and _State.build.poll() is None:
        return False  # (ours is still running)
    outcome = start_build(folder)
    if outcome == "failed":
        _State.next_check = math.inf
        _say(
            "failed",
            logging.WARNING,
            "the background build of the compiled kernels failed (%s): backend 'auto' runs "
            "the numpy code; run 'skicarve warm-up' to build them and see why",
            folder / LOG,
        )
        return False
    if outcome == "ready":
        _State.ready = True
        return True
    _say(
        "building",
        logging.INFO,
        "the compiled kernels are being built in the background (about a minute, once per "
        "installation; log: %s); the numpy code runs meanwhile",
        folder / LOG,
    )
    return False


def start_build(folder: Path) -> str:
    """Start the background build unless one runs: ``"started"``, ``"running"`` (another
    process's build holds the lock), ``"ready"`` or ``"failed"`` (for this key)."""
    import fcntl
    import subprocess

    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return "running"
        if is_ready(folder):  # (a build that ended since the last look)
            return "ready"
        if _read(folder / FAILED) == build_key():
            return "failed"
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {time.time():.0f}\n".encode())
        env = dict(os.environ, **{LOCK_FD_VAR: str(fd), ENV_VAR: "0"})
        with open(folder / LOG, "ab") as log:
            _State.build = subprocess.Popen(
                BUILD_COMMAND,
                pass_fds=(fd,),
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        return "started"
    finally:
        os.close(fd)  # (the build holds the lock through its inherited descriptor)


def run_build(build: Callable[[], bool], *, wait: bool = False) -> int:
    """The build's side: holds the lock (inherited from the process that started this
    background build, or taken here: when another build holds it, wait for it if
    ``wait``, else return 0 at once), runs ``build`` (True when every kernel compiled) and
    stamps the cache, or records the failure; returns the exit status. A background
    build (an inherited lock) lowers its priority and stops after :data:`MAX_BUILD_S`."""
    import importlib.util
    import signal

    folder = cache_dir()
    if folder is None:
        logger.error("numba cannot cache the kernels here (no writable cache folder): nothing to keep")
        return 1
    fd_text = os.environ.pop(LOCK_FD_VAR, "")
    if fd_text:
        fd = int(fd_text)
        if hasattr(signal, "alarm"):
            signal.alarm(MAX_BUILD_S)  # (a hung build must not hold the lock for ever)
        try:
            os.nice(10)  # (the foreground work goes first)
        except (AttributeError, OSError):
            pass
    elif importlib.util.find_spec("fcntl") is not None:
        import fcntl

        fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            if not wait:
                logger.info("another build of the kernels is running")
                return 0
            logger.info("waiting for the build of the kernels that is running (%s)", folder / LOG)
            fcntl.flock(fd, fcntl.LOCK_EX)
    else:
        fd = -1
    t0 = time.perf_counter()
    try:
        ok = build()
        error = "" if ok else "the kernels did not build (see above)"
    except Exception as exc:  # recorded, so that no process starts the same build again
        error = f"{type(exc).__name__}: {exc}"
    key = build_key() or "?"
    if error:
        logger.error("background build of the kernels failed: %s", error)
        _write(folder / FAILED, key)
        return 1
    mark_ready()
    logger.info("kernels ready in %.1f s; stamp %s", time.perf_counter() - t0, folder / STAMP)
    if fd >= 0:
        os.close(fd)
    return 0
