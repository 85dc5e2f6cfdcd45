"""Saving the edit a live session shows (the control window's File > Save edited motion).

The same files as ``python -m eemc synthesize`` (:mod:`eemc.synthesis.edit_files`): the
edited motion at its intensity and on its own clock (DeepMimic JSON, or BVH -- on the
source's own rig for a BVH source on another rig) and its record ``NAME.synthesis.json``
with the classifier's reading of the edit.  The paths are checked at once, on the
display thread; the writing (a rig export and a classification take a second) runs in a
short-lived thread that posts :class:`~eemc.app.messages.EditSaved` or a
:class:`~eemc.app.messages.Failure`.
"""
from __future__ import annotations

import os
import queue
import threading

from eemc.app.messages import EditSaved, Failure
from eemc.errors import InputError


def preset_named(pad) -> str | None:
    """The preset emotion whose PAD ``pad`` is (a preset button's), or None."""
    from eemc.emotions import PRESETS

    return next((name for name, value in PRESETS.items()
                 if all(abs(a - b) < 1e-9 for a, b in zip(value, pad))), None)


def save_in_background(result, source: str | os.PathLike, output: str | os.PathLike,
                       regressor, outbox: queue.Queue) -> threading.Thread:
    """Write ``result`` (a :class:`~eemc.synthesis.synthesizer.SynthesisResult` of ``source``'s
    motion) to ``output`` and its record, in a thread; report on ``outbox``.

    Raises:
        InputError: at once, when the output cannot be written (nothing is started).
    """
    from eemc.synthesis.edit_files import check_edit_output, save_edit

    output = check_edit_output(output, source)

    def save() -> None:
        try:
            from eemc.classifier import classify_motion
            from eemc.synthesis.edit_files import record_extra

            reading = None if regressor is None else classify_motion(regressor,
                                                                     result.motion).final
            extra = record_extra(source, output, preset_named(result.target_pad), reading)
            record = save_edit(result, output, source=source, extra=extra)
        except (InputError, OSError) as exc:
            outbox.put(Failure(f"cannot save the edit: {exc}"))
            return
        outbox.put(EditSaved(str(output), str(record)))

    thread = threading.Thread(target=save, name="eemc-live-save", daemon=True)
    thread.start()
    return thread


def saving_refused(mode: str, has_edit: bool) -> str | None:
    """Why there is nothing to save, or None."""
    if mode == "physics":
        return ("a policy character's edit is made frame by frame in the simulation: there "
                "is no edited motion file to save (open a motion file to save edits)")
    if not has_edit:
        return "no edit to save: choose an emotion and Confirm first"
    return None

