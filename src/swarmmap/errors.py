"""Exception classes shared by every swarmmap module.

Input problems raise a subclass of both :class:`SwarmmapError` and :class:`ValueError`;
the CLI turns them into one line on stderr and exit code 2, writing nothing.
"""
from __future__ import annotations


class SwarmmapError(Exception):
    """Base class of every error swarmmap raises on purpose."""


class ScenarioError(SwarmmapError, ValueError):
    """A scenario file or option is invalid: names ``section.key``, the value and what is expected."""


class DomainError(SwarmmapError, ValueError):
    """A domain (built-in name, polygons, ROS map or image) cannot be built."""


class LogFormatError(SwarmmapError, ValueError):
    """A pose log or other input table is malformed (missing column, NaN, bad covariance)."""


class RunDirError(SwarmmapError, ValueError):
    """An output directory cannot be used (non-empty without ``--force``, or a missing input)."""
