"""Writing an edit to disk: the edited motion and its record (thesis §4.3, §5.7.1).

What ``python -m eemc synthesize`` writes, and what the control window's File > Save
edited motion writes:

- the motion, by the output's suffix: DeepMimic JSON (``.json``/``.txt``,
  :func:`eemc.motion.save_motion`) or BVH (``.bvh``); a BVH whose source was a BVH on
  another rig goes back onto that rig, its units and axes
  (:func:`eemc.rig_export.export_like`), otherwise on the humanoid3d skeleton
  (:func:`eemc.export.export_motion_bvh`);
- its record ``NAME.synthesis.json`` beside it (target, method, pace, timings, settings;
  :func:`eemc.synthesis.synthesizer.save_synthesis_record`).

Both are checked before any work and written all or nothing (temporaries renamed into
place together, :func:`eemc.files.atomic_path`).
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path

from eemc.errors import InputError

MOTION_OUTPUTS = (".json", ".txt", ".bvh")
"""Suffixes an edited motion can be written with."""


def check_edit_output(output: str | os.PathLike, source: str | os.PathLike | None = None,
                      guarded: tuple | None = None) -> Path:
    """``output`` if the edit and its record can be written there; checked before the work.

    Neither may overwrite ``source``; ``guarded`` replaces it for the motion (``synthesize
    --overwrite-input`` passes none).

    Raises:
        InputError: an unknown suffix, a folder, a missing or unwritable folder, an input.
    """
    from eemc.files import check_output
    from eemc.synthesis.synthesizer import synthesis_record_path

    output = Path(output)
    if output.suffix.lower() not in MOTION_OUTPUTS:
        raise InputError(f"unknown output type {output.suffix or '(none)'}; expected .json "
                         "(DeepMimic) or .bvh", output)
    check_output(output, "the output", (), (source,) if guarded is None else guarded)
    check_output(synthesis_record_path(output), "the record", (), (source,))
    return output


def source_rig(source: str | os.PathLike, output: str | os.PathLike, humanoid: bool = False):
    """The source's own BVH when the edit goes back onto its rig (a ``.bvh`` output of a BVH
    source that is not humanoid3d-shaped, unless ``humanoid``), else None."""
    if humanoid or Path(output).suffix.lower() != ".bvh" or Path(source).suffix.lower() != ".bvh":
        return None
    from eemc.bvh import read_bvh
    from eemc.export import is_humanoid_bvh

    bvh = read_bvh(source)
    return None if is_humanoid_bvh(bvh) else bvh


def record_extra(source: str | os.PathLike, output: str | os.PathLike, emotion: str | None,
                 reading) -> dict:
    """The fields an edit's record adds to the synthesis record: the source, the output, the
    preset asked for (None for a PAD) and the classifier's reading of the edited motion
    (a :class:`eemc.classifier.PadPrediction`, or None without a classifier)."""
    return {"input": str(source), "output": str(output), "emotion": emotion,
            "predicted_pad": None if reading is None else [float(v) for v in reading.pad],
            "predicted_emotion": None if reading is None else reading.emotion}


def write_edit(result, output: str | os.PathLike, stack: contextlib.ExitStack, *,
               source: str | os.PathLike, rig=None, extra: dict | None = None) -> Path:
    """Write ``result`` (a :class:`~eemc.synthesis.synthesizer.SynthesisResult`) and its
    record to temporaries that ``stack`` renames into place when it closes without an
    error (so that a caller can add files of its own to the same all-or-nothing group).

    ``rig``: from :func:`source_rig` (the edit goes back onto it); ``source`` names it
    in errors.  Returns the record's path.
    """
    from eemc.files import atomic_path
    from eemc.synthesis.synthesizer import save_synthesis_record, synthesis_record_path

    output = Path(output)
    record = synthesis_record_path(output)
    motion_tmp = stack.enter_context(atomic_path(output))
    record_tmp = stack.enter_context(atomic_path(record))
    if rig is not None:
        from eemc.bvh import write_bvh
        from eemc.rig_export import export_like

        write_bvh(export_like(result.motion, rig, source).bvh, motion_tmp)
    elif output.suffix.lower() == ".bvh":
        from eemc.export import export_motion_bvh

        export_motion_bvh(result.motion, motion_tmp)
    else:
        from eemc.motion import save_motion

        save_motion(result.motion, motion_tmp)
    save_synthesis_record(result, record_tmp, extra=extra)
    return record


def save_edit(result, output: str | os.PathLike, *, source: str | os.PathLike,
              extra: dict | None = None, humanoid: bool = False) -> Path:
    """:func:`write_edit` on its own: the edited motion of ``source`` (on ``source``'s rig
    for a BVH, unless ``humanoid``) and its record, all or nothing.  Returns the record's
    path.

    Raises:
        InputError: the output cannot be written, or the source is not what was edited.
    """
    output = check_edit_output(output, source)
    rig = source_rig(source, output, humanoid)
    with contextlib.ExitStack() as stack:
        return write_edit(result, output, stack, source=source, rig=rig, extra=extra)
