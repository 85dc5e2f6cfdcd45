"""EEMC: the Emotionally Expressive Motion Controller.

Reads the emotion (Pleasure, Arousal, Dominance) a walking or running
humanoid3d character expresses and edits its motion towards another emotion.
Package layers, in dependency order: rotations/humanoid/motion (data) ->
bvh/retarget (formats) -> features -> models -> synthesis -> sim.
"""

__version__ = "0.1.0"
