"""Start-up checks of the node's command line: a bad params file is one clear line, not a trace.

rcl reads every ``--params-file`` inside ``rclpy.init``; a missing file or a YAML syntax error
there raises an ``RCLError`` whose text ends in rcl's C source locations, after rcl logged a
vague "Failed to parse global arguments". :func:`check_params_files` reads the same files first
(existence, readability, YAML syntax; the content is rcl's and the node's business) and
:func:`error_text` shortens whatever rcl still rejects to one line. No rclpy import.
"""

from __future__ import annotations

import re
from typing import Sequence

import yaml

#: rcl's ``, at /path/file.c:123`` source locations in its error strings.
_SOURCE_LOCATION = re.compile(r",? at [^,]*\.c:\d+")


class StartupError(Exception):
    """The node's command line cannot work (the message is one line for the user)."""


def params_files(args: Sequence[str]) -> list[str]:
    """Return the ``--params-file FILE`` values in the ``--ros-args ... [--]`` sections."""
    files, in_ros = [], False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def check_params_file(path: str) -> None:
    """``StartupError`` if ``path`` is missing, unreadable or not syntactically valid YAML."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise StartupError(f"params file {path}: cannot read it ({reason})") from None
    try:
        for _ in yaml.parse(text, Loader=yaml.SafeLoader):  # syntax only: rcl interprets it
            pass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown place"
        raise StartupError(f"params file {path}: YAML syntax error at {where}: "
                           f"{exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise StartupError(f"params file {path}: YAML syntax error: {exc}") from None


def check_params_files(args: Sequence[str]) -> None:
    """Check every ``--params-file`` of ``args`` (:func:`check_params_file`)."""
    for path in params_files(args):
        check_params_file(path)


def error_text(exc: BaseException) -> str:
    """One line for a start-up exception: rcl's source locations and line breaks removed."""
    return " ".join(_SOURCE_LOCATION.sub("", str(exc)).split())
