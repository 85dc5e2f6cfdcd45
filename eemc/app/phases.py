"""Where a live session is: the one :class:`Phase` the engine keeps about its animation, and
the moves between phases (thesis §4.4.2, §5.5).

:class:`eemc.app.engine.LiveEngine` moves through them; the state line shows each as an
:class:`~eemc.app.messages.Animation` (:data:`ANIMATION`).
"""
from __future__ import annotations

from enum import Enum

from eemc.app.messages import Animation


class Phase(Enum):
    """Where a session is: the one state the engine keeps about its animation."""

    LOADING = "loading"
    """The models load (a motion file may already play meanwhile)."""
    FAILED = "failed"
    """The models could not be loaded: the character stands in its first pose."""
    FIRST_PLAY = "first play"
    """The first play-through: the baseline the classifier reads as a whole (§5.5)."""
    LOOPING = "looping"
    """Played through once (a loop, or a policy's reference cycle): edits are possible."""
    FINISHED = "finished"
    """A clip that does not loop holds its last pose."""
    REPLAYING = "replaying"
    """That clip plays again from its start, with an edit."""
    FELL_IN_FIRST_PLAY = "fell in first play"
    """The policy character fell before its first cycle ended (it gets up again)."""
    FELL_LOOPING = "fell looping"
    """The policy character fell after its first cycle (it gets up again)."""


PLAYED_THROUGH = {Phase.LOOPING, Phase.FINISHED, Phase.REPLAYING, Phase.FELL_LOOPING}
"""Phases after one full play-through: edits are possible."""
PASS_END = {Phase.FIRST_PLAY: Phase.LOOPING, Phase.FELL_IN_FIRST_PLAY: Phase.FELL_LOOPING}
"""The end of the first play-through (a loop, a policy's reference cycle) moves on to ..."""
FALL = {Phase.FIRST_PLAY: Phase.FELL_IN_FIRST_PLAY, Phase.LOOPING: Phase.FELL_LOOPING}
"""A fall in a phase moves to ..."""
GET_UP = {fallen: standing for standing, fallen in FALL.items()}
"""Getting up (a new episode) returns to the phase of the fall."""
ANIMATION = {Phase.LOADING: Animation.LOADING, Phase.FAILED: Animation.LOADING,
             Phase.FIRST_PLAY: Animation.FIRST_PLAY, Phase.LOOPING: Animation.LOOPING,
             Phase.FINISHED: Animation.FINISHED, Phase.REPLAYING: Animation.REPLAYING,
             Phase.FELL_IN_FIRST_PLAY: Animation.FELL, Phase.FELL_LOOPING: Animation.FELL}
"""Phase -> what the state line says of the animation."""
