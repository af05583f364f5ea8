"""Error types that the CLI turns into one-line messages and documented exit codes.

Exit codes (also in the README):

* 0 - success
* 1 - the run succeeded but ``--fail-on-violation`` found a violation hour
* 2 - usage or configuration error (bad option, file, bus, controller, policy)
* 3 - the power flow could not be solved (hour, load multiplier and setpoints named)
* 4 - a plugin or other runtime failure
"""

from __future__ import annotations


class V2GError(Exception):
    """Base class: a failure the user can act on, reported without a traceback."""

    exit_code = 4


class ConfigError(V2GError):
    """A bad option value or input file; the message names the value and what is valid."""

    exit_code = 2


class SolveError(V2GError):
    """OpenDSS did not converge even after the recovery steps."""

    exit_code = 3


class PluginError(V2GError):
    """A controller plugin could not be loaded or broke its contract."""

    exit_code = 4
