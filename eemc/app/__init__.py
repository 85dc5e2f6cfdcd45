"""The live EEMC application without its windows (thesis §4.4, §5.5, §5.7.2).

Dependencies run one way, top to bottom:

- :mod:`eemc.app.config` -- :class:`~eemc.app.config.LiveConfig`, the session's settings;
- :mod:`eemc.app.models` -- the classifier's regressor and every synthesis method's model
  (loaded on first use);
- :mod:`eemc.app.messages` -- the typed messages in and out of the engine;
- :mod:`eemc.app.sources` -- what ``--mocap`` and File > Open load (a motion, a BVH, a
  policy run file);
- :mod:`eemc.app.worker` -- the synthesis thread (model loading, one edit at a time);
- :mod:`eemc.app.reading` -- the LMA extractor and the classifier fed the frames shown,
  and the recordings;
- :mod:`eemc.app.saving` -- writing the edit shown (what ``synthesize`` writes);
- :mod:`eemc.app.characters` -- the kinematic and the policy character, on
  :mod:`eemc.sim.playback`'s scene, with a reference that can be shown or hidden;
- :mod:`eemc.app.phases` -- the one :class:`~eemc.app.phases.Phase` of a session;
- :mod:`eemc.app.engine` -- :class:`~eemc.app.engine.LiveEngine`, the display thread's
  engine and the controls the window calls;
- :mod:`eemc.app.headless` -- :func:`~eemc.app.headless.run_headless`, a session
  without windows.

The windows are :mod:`gui` (Tk and the PyBullet display); nothing here imports tkinter.
"""
