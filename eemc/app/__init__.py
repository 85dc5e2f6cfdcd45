"""The live EEMC application without its windows (thesis §4.4, §5.5, §5.7.2).

Dependencies run one way, top to bottom:

- :mod:`eemc.app.config` -- :class:`~eemc.app.config.LiveConfig`, the session's settings;
- :mod:`eemc.app.sources` -- what ``--mocap`` can load (a motion, a BVH, a policy run file);
- :mod:`eemc.app.messages` -- the typed messages in and out of the engine;
- :mod:`eemc.app.worker` -- the synthesis thread (model loading, one edit at a time);
- :mod:`eemc.app.characters` -- the kinematic and the policy character, on
  :mod:`eemc.sim.playback`'s scene;
- :mod:`eemc.app.engine` -- :class:`~eemc.app.engine.LiveEngine`, the display thread's
  engine, and its one :class:`~eemc.app.engine.Phase`;
- :mod:`eemc.app.headless` -- :func:`~eemc.app.headless.run_headless`, a session
  without windows.

The windows are :mod:`gui` (Tk and the PyBullet display); nothing here imports tkinter.
"""
