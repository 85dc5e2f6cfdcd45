"""EEMC's user interface (thesis §4.4.2, §5.7.2): the Tk control window (:mod:`gui.app`) and
the PyBullet display window (:mod:`gui.viewer`), both driven from the Tk main thread.
No algorithm code lives here: the engine is :mod:`eemc.app`."""
