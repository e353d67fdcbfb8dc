"""Exception classes shared by every swarmmap module.

Input problems raise a subclass of both :class:`SwarmmapError` and :class:`ValueError`;
the CLI turns them into one line on stderr and exit code 2, writing nothing.

The library speaks of its own Python parameters: :class:`ParameterError` names the parameter
(``start``, ``swarm.start_positions_m[3]``, ``radius``), the value and what is expected. The layers
that know where a value came from rename it: the scenario loader to its ``section.key``
(:func:`swarmmap.config.scenario_keys`), the CLI to its ``--flag``.
"""
from __future__ import annotations

import contextlib
import re


class SwarmmapError(Exception):
    """Base class of every error swarmmap raises on purpose."""


class ScenarioError(SwarmmapError, ValueError):
    """A scenario file or option is invalid: names ``section.key``, the value and what is expected."""


class DomainError(SwarmmapError, ValueError):
    """A domain (built-in name, polygons, ROS map or image) cannot be built."""


class LogFormatError(SwarmmapError, ValueError):
    """A pose log or other input table is malformed (missing column, NaN, bad covariance, no rows)."""


class RunDirError(SwarmmapError, ValueError):
    """An output directory cannot be used (non-empty without ``force``, or a missing input)."""


def shown(value) -> str:
    """``repr(value)`` cut to 80 characters, for one-line messages."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class ParameterError(SwarmmapError, ValueError):
    """A library function's argument is invalid.

    Parameters
    ----------
    param : the parameter's name as the caller wrote it, possibly with attributes and indices
        (``"swarm.start_positions_m[3]"``); :meth:`renamed` replaces it.
    value : the offending value (shown with ``repr``), or None to show none.
    expected : what a valid value is, or the problem, as a phrase.
    """

    def __init__(self, param: str, value, expected: str):
        self.param, self.value, self.expected = param, value, expected
        super().__init__(self.message(param))

    @property
    def root(self) -> str:
        """The leading name of :attr:`param` (``"swarm"`` of ``"swarm.start_positions_m[3]"``)."""
        return re.split(r"[.\[]", self.param, maxsplit=1)[0]

    def message(self, name: str) -> str:
        """The one-line message with ``name`` in place of the parameter."""
        if self.value is None:
            return f"{name}: {self.expected}"
        return f"{name} = {shown(self.value)}: expected {self.expected}"

    def renamed(self, names: dict[str, str] | str, cls: type[SwarmmapError] | None = None) -> SwarmmapError:
        """The same error naming the value as the caller knows it.

        ``names`` maps a root parameter to its outside name (``{"start": "--start"}``: the root is
        replaced, the rest of the path kept), or is a prefix for every parameter
        (``"field"``: ``radius`` becomes ``field.radius``). Returns a ``cls`` (default
        :class:`ParameterError`) carrying the new name.
        """
        if isinstance(names, str):
            name = f"{names}.{self.param}"
        else:
            outside = names.get(self.root)
            name = self.param if outside is None else outside + self.param[len(self.root):]
        if cls is None or cls is ParameterError:
            return ParameterError(name, self.value, self.expected)
        return cls(self.message(name))


@contextlib.contextmanager
def renamed_parameters(names: dict[str, str] | str, cls: type[SwarmmapError] | None = None):
    """Re-raise a :class:`ParameterError` from inside as :meth:`ParameterError.renamed` gives it: the
    scenario loader names scenario keys with it, the CLI its flags."""
    try:
        yield
    except ParameterError as exc:
        raise exc.renamed(names, cls) from None
