"""One module per ``python -m eemc`` verb (see :mod:`eemc.cli`)."""
