"""``python -m swarmmap.cli``: the ``swarmmap`` command."""
from . import console_main

console_main()
