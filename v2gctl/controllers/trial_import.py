"""A plugin's first import, in a child process: an import that crashes the interpreter (a
segfault in an extension module, ``os._exit``) must not take v2gctl down with it.

Only third-party modules are tried (the built-ins are imported directly, keeping start-up
fast); the answer is cached per module and ``sys.path``. An import that merely raises is left to
the real import, whose error message is better.
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys

#: Seconds a plugin's trial import in a child process may take.
IMPORT_TIMEOUT_S = 120
_SURVIVED = "v2gctl: trial import done"
_TRIAL = (
    "import importlib, sys\n"
    "try:\n    importlib.import_module(sys.argv[1])\n"
    "except BaseException:\n    pass\n"  # an exception is reported by the real import
    f"print({_SURVIVED!r}, flush=True)\n"
)


def _built_in(module: str) -> bool:
    return module == "v2gctl" or module.startswith("v2gctl.")


def crash_on_import(module: str) -> str:
    """Why importing third-party ``module`` would take the process down ("" if it would not)."""
    if _built_in(module) or module in sys.modules:
        return ""
    return _trial_import(module, tuple(sys.path))


@functools.cache
def _trial_import(module: str, path: tuple[str, ...]) -> str:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p)}
    try:
        child = subprocess.run(
            [sys.executable, "-c", _TRIAL, module],
            capture_output=True,
            text=True,
            timeout=IMPORT_TIMEOUT_S,
            env=env,
            stdin=subprocess.DEVNULL,
        )
    except subprocess.TimeoutExpired:
        return f"importing {module} did not finish in {IMPORT_TIMEOUT_S} s"
    except OSError:
        return ""  # no child process here: import it in-process as before
    if _SURVIVED in child.stdout:
        return ""
    if child.returncode < 0:
        try:
            how = signal.Signals(-child.returncode).name
        except ValueError:
            how = f"signal {-child.returncode}"
        return f"importing {module} crashed the Python process ({how})"
    return f"importing {module} ended the Python process (exit status {child.returncode})"
