"""EEMC: the Emotionally Expressive Motion Controller.

Reads the emotion (Pleasure, Arousal, Dominance) a walking or running
humanoid3d character expresses and edits its motion towards another emotion.
Imports run one way, down the layers of docs/architecture.md (base -> motion
data -> features -> models -> synthesis -> simulation -> motion learning
(spacetime) -> reports -> application -> front end (gui)); tests/test_layers.py
checks every import.
"""

__version__ = "0.1.0"
