"""numba when it is there, the same functions in plain Python/numpy when not.

:func:`kernel` compiles a function with ``numba.njit(cache=True)`` (``nogil``) when numba can
be imported and ``ROLL_PREDICTOR_KERNELS`` is not ``python``; otherwise it returns the function
itself, which numpy runs with the same arithmetic (the kernels are written in the subset of
Python and numpy that numba compiles). Which one is in use is logged once, at import
(``roll_predictor.kernels``), and is :data:`COMPILED`.

Cache: numba writes its compiled machine code next to the source (``__pycache__``). An
installed package's directory is often not writable (a ROS install space, a system
site-packages); then the cache goes to ``$ROS_HOME/roll_predictor/numba`` (``ROS_HOME``
set), else ``$XDG_CACHE_HOME/roll_predictor/numba`` (default ``~/.cache``), unless
``NUMBA_CACHE_DIR`` is set already. Where none is writable, or the package was installed
without its sources (numba keys its cache on the ``.py`` file), the kernels compile in memory
at every start (seconds, see :func:`warm_up`).
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Callable

LOG = logging.getLogger("roll_predictor.kernels")
#: Environment variable: ``python`` selects the pure-Python kernels even where numba is there.
BACKEND_VARIABLE = "ROLL_PREDICTOR_KERNELS"
_SOURCE = Path(__file__).resolve().parent
_warm_ups: list[Callable[[], None]] = []
#: Kernels numba could not cache (logged once).
_uncached: list[str] = []


def cache_dir(environ: os._Environ | dict = os.environ) -> str | None:
    """Directory numba should cache in: None for next to the source, "" for nowhere."""
    if environ.get("NUMBA_CACHE_DIR"):
        return environ["NUMBA_CACHE_DIR"]
    if os.access(_SOURCE, os.W_OK):
        return None
    ros_home = environ.get("ROS_HOME")
    base = Path(ros_home) if ros_home else Path(
        environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "roll_predictor" / "numba"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return ""
    return str(folder) if os.access(folder, os.W_OK) else ""


def _load_numba():
    """Return numba's ``njit`` (its cache directory set) and whether it caches; None: Python."""
    if os.environ.get(BACKEND_VARIABLE, "").lower() == "python":
        LOG.warning("roll_predictor kernels: pure Python (%s=python): same results, "
                    "several times slower than compiled", BACKEND_VARIABLE)
        return None, False
    folder = cache_dir()
    if folder:
        os.environ["NUMBA_CACHE_DIR"] = folder  # read by numba at import
    try:
        from numba import njit
    except ImportError as error:
        LOG.warning("roll_predictor kernels: numba not available (%s): running them in pure "
                    "Python, same results, several times slower; install numba "
                    "(requirements.txt) for the compiled ones", error)
        return None, False
    return njit, folder != ""


_NJIT, CACHED = _load_numba()
#: Whether the kernels are compiled (numba) rather than plain Python.
COMPILED = _NJIT is not None


def kernel(function: Callable) -> Callable:
    """Compile ``function`` (cached) where numba is in use; the Python original is ``.py_func``."""
    if _NJIT is None:
        function.py_func = function
        return function
    try:
        return _NJIT(cache=CACHED, nogil=True)(function)
    except RuntimeError as error:  # no source to key a cache on (an install of .pyc only)
        if not _uncached:
            LOG.warning("roll_predictor kernels: not cached (%s): compiled in memory at every "
                        "start", error)
        _uncached.append(function.__name__)
        return _NJIT(cache=False, nogil=True)(function)


def native(values):
    """``values`` (an array) as a kernel loops over it fastest: as is compiled, else a list.

    (Pure Python indexes a list of floats about three times faster than an array.)
    """
    return values if COMPILED else values.tolist()


def on_warm_up(example: Callable[[], None]) -> Callable[[], None]:
    """Register ``example``: calls of the kernels with arguments of the types used in service."""
    _warm_ups.append(example)
    return example


def warm_up() -> float:
    """Compile (or load from the cache) every kernel now, once per process; return the seconds.

    Run before the first message: a cold cache costs seconds of compilation, a warm one tens
    of milliseconds of loading, either of which would otherwise stall the first filter step.
    The filter and the horizon call it when they are made (later calls return 0).
    """
    start = time.perf_counter()
    while _warm_ups:
        _warm_ups.pop(0)()
    return time.perf_counter() - start
